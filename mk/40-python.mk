# Python tests (pytest): reference model, protocol, tools, plant, SIL.
# Fragments whose libraries the Python tests load add them as prerequisites: `test-python: lib`.
.PHONY: test-python
TEST_STEPS += test-python
# make test is reproducible wherever it runs (CI or not): hypothesis derandomized (profile "ci");
# plain `pytest` draws fresh examples (conftest.py), which is where new corner cases are found.
test-python: venv
	@HYPOTHESIS_PROFILE=$${HYPOTHESIS_PROFILE:-ci} $(PYTEST) tests/python
