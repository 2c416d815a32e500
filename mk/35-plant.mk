# The plant in C (host_sim/plant_c): the fast path of host_sim/pcwsim/plant, double precision
# host simulation code (not firmware), built with the project's strict flags.
#
# build/host/libpcw_plant.so   plant + drives, flat API (pcw_plant.h) for pcwsim.plant.cplant
# build/host/tests/plant/*     cmocka test of the API (argument checks, a run), with ASan + UBSan
# test-plant-c                 run it
# bench-plant                  plant step and Python SIL cycle, Python plant vs C plant, side
#                              by side in one run -> out/bench.json (bench/bench_sil.py)
# sweep-1000                   opt-in: 1,000 short SIL moves of the default Monte-Carlo
#                              (python -m pcwsim.sweep) on a local process pool, timed

PLANT_C_DIR  := host_sim/plant_c
PLANT_C_SRC  := $(sort $(wildcard $(PLANT_C_DIR)/src/*.c))
PLANT_C_HDR  := $(wildcard $(PLANT_C_DIR)/include/*.h $(PLANT_C_DIR)/src/*.h) $(BASE_HDR)
PLANT_C_INC  := -I$(PLANT_C_DIR)/include $(BASE_INC)
PLANT_C_OBJ  := $(patsubst $(PLANT_C_DIR)/src/%.c,$(BUILD)/host/plant_c/%.o,$(PLANT_C_SRC))
PLANT_C_SO   := $(BUILD)/host/libpcw_plant.so
PLANT_C_SAN  := -fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer
PLANT_C_TEST := $(BUILD)/host/tests/plant/test_plant

.PHONY: plant-c test-plant-c bench-plant sweep-1000
ALL_TARGETS += $(PLANT_C_SO)
TEST_STEPS  += test-plant-c
BENCH_STEPS += bench-plant
BENCH_DEPS  += $(PLANT_C_SO)
test-python: $(PLANT_C_SO)

plant-c: $(PLANT_C_SO)

$(BUILD)/host/plant_c/%.o: $(PLANT_C_DIR)/src/%.c $(PLANT_C_HDR)
	@mkdir -p $(@D)
	$(HOSTCC) $(HOST_CFLAGS) $(PLANT_C_INC) -c $< -o $@

$(PLANT_C_SO): $(PLANT_C_OBJ) $(PLANT_C_DIR)/pcw_plant.map
	@mkdir -p $(@D)
	$(HOSTCC) -shared -Wl,--version-script=$(PLANT_C_DIR)/pcw_plant.map -o $@ $(PLANT_C_OBJ) -lm

# The test compiles the sources itself, instrumented.
$(PLANT_C_TEST): tests/c/plant/test_plant.c $(PLANT_C_SRC) $(PLANT_C_HDR)
	@mkdir -p $(@D)
	$(HOSTCC) $(CWARN) -Wno-double-promotion -O1 -g $(PLANT_C_SAN) $(PLANT_C_INC) -I$(PLANT_C_DIR)/src \
	  $< $(PLANT_C_SRC) -lcmocka -lm -o $@

test-plant-c: $(PLANT_C_TEST)
	ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 $<

bench-plant: venv $(PLANT_C_SO) $(BUILD)/host/libpcw_sil.so
	@mkdir -p $(OUT)
	$(PY) bench/bench_sil.py --plant both --json $(OUT)/bench.json

SWEEP_OUT := $(OUT)/sweep
sweep-1000: venv $(PLANT_C_SO) $(BUILD)/host/libpcw_sil.so
	@mkdir -p $(SWEEP_OUT)
	$(PY) -m pcwsim.sweep --samples 1000 --seed 1 --out $(SWEEP_OUT)/sweep1000.json
