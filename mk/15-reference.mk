# Numpy reference model (host_sim/pcwsim/reference): golden vectors for the C tests, the Python
# cross-checks against the C core, and the numpy-vs-C control-step benchmark.
#
# build/gen/pcw_vectors.h   golden vectors + float32 tolerances (python -m pcwsim.reference.vectors)
# bench-core                one control step, numpy reference vs build/host/bench_core -> out/bench.json

REF_SRC     := $(wildcard host_sim/pcwsim/reference/*.py)
GEN_VECTORS := $(BUILD)/gen/pcw_vectors.h

.PHONY: vectors bench-core
ALL_TARGETS += $(GEN_VECTORS)
BENCH_STEPS += bench-core

vectors: $(GEN_VECTORS)

$(GEN_VECTORS): $(REF_SRC) $(VENV_STAMP)
	@mkdir -p $(@D)
	$(PY) -m pcwsim.reference.vectors $@

# tests/python/test_core_vs_reference.py and test_reference_vectors.py load the C core: it must
# be built, never skipped.
test-python: $(BUILD)/host/libpcw_core.so

bench-core: $(BUILD)/host/bench_core $(VENV_STAMP)
	@mkdir -p $(OUT)
	$(PY) bench/bench_step.py --c-bench $(BUILD)/host/bench_core --out $(OUT)/bench.json
