# The paper's simulations (Sec. V, Fig. 5-8) and the slip scenario in SIL: `make demo`.
#
# out/paper/results.json, slip.json, *.png   written by python -m pcwsim.paper (host_sim/pcwsim)
# The SIL, interface and paper tests (tests/python/test_sil_*, test_interface_*, test_paper_*)
# run inside test-python and load the SIL library (its rule is in mk/30-app.mk).

PAPER_OUT := $(OUT)/paper
DEMO_SIL_LIB := $(BUILD)/host/libpcw_sil.so
# What pcwtool alloc/model load (the control core with firmware/ffi; its rule is in mk/10-core.mk).
DEMO_CORE_LIB := $(BUILD)/host/libpcw_core.so
# The plant in C, which the SIL runs on by default (pcwsim.sil.default_plant_backend; mk/35-plant.mk).
DEMO_PLANT_LIB := $(BUILD)/host/libpcw_plant.so

.PHONY: demo
demo: deps venv
	@echo "==> make demo: building the firmware as a SIL library ($(DEMO_SIL_LIB)), the plant in C ($(DEMO_PLANT_LIB)) and the control core for pcwtool alloc/model ($(DEMO_CORE_LIB))"
	@$(MAKE) --no-print-directory $(DEMO_SIL_LIB) $(DEMO_PLANT_LIB) $(DEMO_CORE_LIB)
	@mkdir -p $(PAPER_OUT)
	@echo "==> make demo: running the paper's simulations in SIL (python -m pcwsim.paper) into $(PAPER_OUT)/"
	$(PY) -m pcwsim.paper --out $(PAPER_OUT)
	@echo "==> make demo: done: $(PAPER_OUT)/ (figures, results.json, slip.json); also try .venv/bin/pcwtool alloc --phi 0,0,0,0 --force -100,0,0"

test-python: $(DEMO_SIL_LIB)

# SIL cycle benchmark: time per control cycle split by part, merged into out/bench.json.
.PHONY: bench-sil
BENCH_STEPS += bench-sil
BENCH_DEPS  += $(DEMO_SIL_LIB)
bench-sil: venv $(DEMO_SIL_LIB)
	@mkdir -p $(OUT)
	$(PY) -m pcwsim.sil --json $(OUT)/bench.json
