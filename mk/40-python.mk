# Python tests (pytest): reference model, protocol, tools, plant, SIL.
# Fragments whose libraries the Python tests load add them as prerequisites: `test-python: lib`.
.PHONY: test-python
TEST_STEPS += test-python
test-python: venv
	@$(PYTEST) tests/python
