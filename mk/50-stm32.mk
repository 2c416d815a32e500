# STM32F405 board port: cross build, size/heap/stack checks, flashing; QEMU Cortex-M4 tests and
# the instruction-count benchmark (tests/target).
#
# make firmware     build/stm32f405/pcw_fw.{elf,bin,hex,map}, size report, heap check, image check
#                   (vector table, memory map), worst-case stack report against the budget
# make flash        write pcw_fw.bin to the board (STM32_FLASH_TOOL=st-flash|openocd)
# make test-target  host tests of the bxCAN calculations and of the stack check; in QEMU mps2-an386
#                   (Cortex-M4F, semihosting): the core on MATH.md values, identities and the numpy
#                   golden vectors, and the application through a planned move
# make bench-m4     instructions per pcw_ctrl_step and per pcw_app_step in QEMU (-icount shift=0),
#                   cycle estimate from the instruction mix, image size; the core at -O2 and -O3
#                   -> out/bench.json
# make bench-board  the board's bench image (pcw_bench.bin): pcw_ctrl_step in DWT cycles, reported
#                   over CAN (CtrlDiag page STEP_CYCLES); built and checked here, flashed with
#                   make flash-bench
# make profile-m4   instructions per function (inclusive, exclusive) of one control step, from
#                   QEMU's trace (PROFILE_SCENARIOS=1 nominal, 2 limited, 4 MTN)

STM_DIR    := firmware/ports/stm32f405
STM_OUT    := $(BUILD)/stm32f405
STM_CC     := arm-none-eabi-gcc
STM_OBJCOPY := arm-none-eabi-objcopy
STM_SIZE   := arm-none-eabi-size
STM_NM     := arm-none-eabi-nm
STM_OBJDUMP := arm-none-eabi-objdump
STM_ARCH   := -mcpu=cortex-m4 -mthumb -mfpu=fpv4-sp-d16 -mfloat-abi=hard
# Board configuration of the portable code (see firmware/ports/stm32f405/README.md). Empty by
# default: the planner's work per control cycle (PCW_CFG_TRAJ_BUDGET) is the core's default, 24
# units, sized for this board (pcw_traj.h has the measurement), so host, SIL and board agree.
STM_CFG    ?=
# -fno-tree-switch-conversion: GCC would turn a switch of calls into a table of function pointers
# (an indirect call), which the stack analysis cannot bound; a jump table keeps every edge direct.
STM_CFLAGS := $(CWARN) $(STM_ARCH) -g -ffunction-sections -fdata-sections -fno-common \
              -fno-tree-switch-conversion -fstack-usage -fcallgraph-info=su $(STM_CFG)
# Optimisation: the application, ports and protocol code at -O2; the control core (the per-cycle
# math) at STM_CORE_OPT. `make bench` builds the core at both -O2 and -O3 and prints the control
# step's instructions and the image size of each: the evidence for the choice
# (firmware/core/README.md, "Cost").
STM_OPT      := -O2
STM_CORE_OPT ?= -O3
STM_INC    := -I$(STM_DIR) -I$(STM_OUT)/gen -Ifirmware/port -Ifirmware/core/include $(BASE_INC) \
              -Ifirmware/app/include -Iprotocol/c -I$(BUILD)/gen
STM_LDFLAGS := $(STM_ARCH) -nostartfiles --specs=nano.specs -Wl,--gc-sections \
               -Wl,--no-warn-rwx-segments -Wl,-T,$(STM_DIR)/stm32f405.ld
STM_LIBS   := -lm -lc -lgcc
# Main stack (bytes): must match PCW_STACK_SIZE in stm32f405.ld; the worst case must fit.
STM_STACK_BUDGET := 8192
# Symbols that mean a heap got linked.
STM_HEAP_RE := malloc|free|calloc|realloc|_sbrk|_sbrk_r|_malloc_r|_free_r|_calloc_r|_realloc_r|memalign|_memalign_r|aligned_alloc|posix_memalign|__malloc_av_|_malloc_trim_r|valloc|pvalloc|_malloc_usable_size_r

STM_CORE_SRC  := $(wildcard firmware/core/src/*.c)
STM_APP_SRC   := $(wildcard firmware/app/src/*.c)
STM_PROTO_SRC := $(BUILD)/gen/pcw_can.c protocol/c/pcw_e2e.c
# The main loop needs the application's API; until it exists only the objects are built.
STM_HAVE_APP  := $(wildcard firmware/app/include/pcw/pcw_app.h)
STM_PORT_SRC  := $(filter-out $(if $(STM_HAVE_APP),,$(STM_DIR)/main.c),$(wildcard $(STM_DIR)/*.c))
STM_SRC       := $(STM_PORT_SRC) $(if $(STM_HAVE_APP),firmware/port/pcw_runner.c) $(STM_CORE_SRC) \
                 $(STM_APP_SRC) $(STM_PROTO_SRC)
STM_OBJ       := $(patsubst %.c,$(STM_OUT)/obj/%.o,$(patsubst $(BUILD)/%,%,$(STM_SRC)))
STM_ELF       := $(STM_OUT)/pcw_fw.elf
STM_RX_IDS_H  := $(STM_OUT)/gen/pcw_rx_ids.h

.PHONY: firmware flash firmware-objs
ALL_TARGETS += firmware
TEST_STEPS  += firmware

$(STM_RX_IDS_H): protocol/pcw.dbc $(STM_DIR)/tools/gen_rx_ids.py | $(VENV_STAMP)
	@mkdir -p $(@D)
	@$(PY) $(STM_DIR)/tools/gen_rx_ids.py $< $@

# Rebuild every object when the flags change (the file is rewritten only if they differ).
STM_FLAGS_FILE := $(STM_OUT)/cflags.txt
.PHONY: stm-flags-check
stm-flags-check:
	@mkdir -p $(STM_OUT)
	@echo '$(STM_CC) $(STM_CFLAGS) $(STM_INC) opt $(STM_OPT) core $(STM_CORE_OPT)' | cmp -s - $(STM_FLAGS_FILE) || \
	  echo '$(STM_CC) $(STM_CFLAGS) $(STM_INC) opt $(STM_OPT) core $(STM_CORE_OPT)' > $(STM_FLAGS_FILE)
$(STM_FLAGS_FILE): stm-flags-check

$(STM_OUT)/obj/%.o: %.c $(STM_RX_IDS_H) $(STM_FLAGS_FILE) | $(BUILD)/gen/pcw_can.h $(BUILD)/gen/pcw_wire.h $(CANOPEN_CFG_H)
	@mkdir -p $(@D)
	$(STM_CC) $(STM_CFLAGS) $(STM_OPT) $(STM_INC) -MMD -MP -c $< -o $@

# the control core at its own level (the more specific pattern wins)
$(STM_OUT)/obj/firmware/core/src/%.o: firmware/core/src/%.c $(STM_FLAGS_FILE)
	@mkdir -p $(@D)
	$(STM_CC) $(STM_CFLAGS) $(STM_CORE_OPT) $(STM_INC) -MMD -MP -c $< -o $@

$(STM_OUT)/obj/gen/%.o: $(BUILD)/gen/%.c $(BUILD)/gen/pcw_can.h $(STM_FLAGS_FILE)
	@mkdir -p $(@D)
	$(STM_CC) $(STM_CFLAGS) $(STM_OPT) $(STM_INC) -MMD -MP -c $< -o $@

-include $(STM_OBJ:.o=.d)

firmware-objs: $(STM_OBJ)

# The checks every board image passes: no heap symbol, the vector table and memory map
# (check_image.py), the worst-case stack against the budget (stack_report.py).
# $(call stm_image_checks,ELF,OBJECTS,STACK_REPORT)
define stm_image_checks
@heap=$$($(STM_NM) $(1) | awk '{print $$NF}' | grep -xE '$(STM_HEAP_RE)' || true); \
	  if [ -n "$$heap" ]; then echo "FAIL: heap symbols linked into $(1): $$heap"; exit 1; fi; \
	  echo "heap check: no allocator symbol linked"
	@python3 $(STM_DIR)/tools/check_image.py --objdump $(STM_OBJDUMP) $(1)
	@python3 $(STM_DIR)/tools/stack_report.py --elf $(1) --objdump $(STM_OBJDUMP) \
	  --budget $(STM_STACK_BUDGET) --out $(3) $(2:.o=.ci)
endef

ifneq ($(STM_HAVE_APP),)
$(STM_ELF): $(STM_OBJ) $(STM_DIR)/stm32f405.ld
	$(STM_CC) $(STM_LDFLAGS) -Wl,-Map=$(STM_OUT)/pcw_fw.map -o $@ $(STM_OBJ) $(STM_LIBS)

$(STM_OUT)/pcw_fw.bin: $(STM_ELF)
	$(STM_OBJCOPY) -O binary $< $@
$(STM_OUT)/pcw_fw.hex: $(STM_ELF)
	$(STM_OBJCOPY) -O ihex $< $@

firmware: $(STM_ELF) $(STM_OUT)/pcw_fw.bin $(STM_OUT)/pcw_fw.hex
	@$(STM_SIZE) -A -x $(STM_ELF) | grep -E '^(section|\.isr_vector|\.text|\.ARM|\.data|\.bss|\.stack|\.ccm_bss)' > $(STM_OUT)/size.txt
	@$(STM_SIZE) $(STM_ELF) | tee -a $(STM_OUT)/size.txt
	$(call stm_image_checks,$(STM_ELF),$(STM_OBJ),$(STM_OUT)/stack.txt)
else
firmware: firmware-objs
	@echo "firmware: firmware/app/include/pcw/pcw_app.h not there yet: objects built, elf not linked"
endif

# Flashing (needs a board and a probe; cannot run here). st-flash from the Debian package
# stlink-tools, or OpenOCD with an ST-LINK/V2.
STM32_FLASH_TOOL ?= st-flash
# $(call stm_flash,ELF,BIN)
ifeq ($(STM32_FLASH_TOOL),openocd)
stm_flash = openocd -f interface/stlink.cfg -f target/stm32f4x.cfg -c "program $(1) verify reset exit"
else
stm_flash = st-flash --reset write $(2) 0x08000000
endif
flash: firmware
	$(call stm_flash,$(STM_ELF),$(STM_OUT)/pcw_fw.bin)

# ---- Target verification in QEMU (tests/target) ------------------------------------------------
# The core is linked from the very objects of the firmware build (same compiler and flags).
TGT_DIR     := tests/target
TGT_OUT     := $(BUILD)/target
QEMU_ARM    := qemu-system-arm
QEMU_TIMEOUT := 120
QEMU_RUN    := timeout --foreground -k 5 $(QEMU_TIMEOUT) $(QEMU_ARM) -M mps2-an386 -nographic \
               -monitor none -serial none -semihosting-config enable=on,target=native \
               -icount shift=0 -kernel
TGT_CFLAGS  := $(CWARN) $(STM_ARCH) -O2 -g -ffunction-sections -fdata-sections -fno-common $(STM_CFG)
TGT_INC     := -I$(TGT_DIR) -Ifirmware/core/include $(BASE_INC) -Ifirmware/app/include -Iprotocol/c -I$(BUILD)/gen
TGT_LDFLAGS := $(STM_ARCH) -nostartfiles --specs=nano.specs -Wl,--gc-sections \
               -Wl,--no-warn-rwx-segments -Wl,-T,$(TGT_DIR)/mps2/mps2_an386.ld
TGT_RT_OBJ  := $(TGT_OUT)/obj/startup_mps2.o $(TGT_OUT)/obj/semihost.o
STM_CORE_OBJ := $(patsubst %.c,$(STM_OUT)/obj/%.o,$(STM_CORE_SRC))

$(TGT_OUT)/obj/startup_mps2.o: $(TGT_DIR)/mps2/startup_mps2.c $(TGT_DIR)/semihost.h $(STM_FLAGS_FILE)
	@mkdir -p $(@D)
	$(STM_CC) $(TGT_CFLAGS) $(TGT_INC) -MMD -MP -c $< -o $@
$(TGT_OUT)/obj/%.o: $(TGT_DIR)/%.c $(TGT_DIR)/semihost.h $(STM_FLAGS_FILE)
	@mkdir -p $(@D)
	$(STM_CC) $(TGT_CFLAGS) $(TGT_INC) -MMD -MP -c $< -o $@
-include $(wildcard $(TGT_OUT)/obj/*.d)

$(TGT_OUT)/bench_m4.elf: $(TGT_OUT)/obj/bench_m4.o $(TGT_OUT)/obj/bench_step.o $(TGT_RT_OBJ) $(STM_CORE_OBJ) \
                         $(TGT_DIR)/mps2/mps2_an386.ld
	$(STM_CC) $(TGT_LDFLAGS) -o $@ $(filter %.o,$^) $(STM_LIBS)

.PHONY: bench-m4 test-target test-target-host test-target-qemu
BENCH_STEPS += bench-m4
# The core at the other optimisation level too (objects, bench images and a board image with it),
# so that bench-m4 prints both: instructions, the cycle estimate and the image size.
STM_ALT_OPT      := $(if $(filter -O3,$(STM_CORE_OPT)),-O2,-O3)
TGT_ALT_OUT      := $(TGT_OUT)/core$(STM_ALT_OPT)
STM_ALT_CORE_OBJ := $(patsubst firmware/core/src/%.c,$(TGT_ALT_OUT)/%.o,$(STM_CORE_SRC))
$(TGT_ALT_OUT)/%.o: firmware/core/src/%.c $(STM_FLAGS_FILE)
	@mkdir -p $(@D)
	$(STM_CC) $(STM_CFLAGS) $(STM_ALT_OPT) $(STM_INC) -MMD -MP -c $< -o $@
-include $(wildcard $(TGT_ALT_OUT)/*.d)
$(TGT_OUT)/bench_m4_alt.elf: $(TGT_OUT)/obj/bench_m4.o $(TGT_OUT)/obj/bench_step.o $(TGT_RT_OBJ) $(STM_ALT_CORE_OBJ)
	$(STM_CC) $(TGT_LDFLAGS) -o $@ $(filter %.o,$^) $(STM_LIBS)
$(TGT_OUT)/bench_m4_prof_alt.elf: $(TGT_OUT)/obj/bench_m4_prof.o $(TGT_OUT)/obj/bench_step.o $(TGT_RT_OBJ) \
                                  $(STM_ALT_CORE_OBJ)
	$(STM_CC) $(TGT_LDFLAGS) -o $@ $(filter %.o,$^) $(STM_LIBS)
$(STM_OUT)/pcw_fw_core_alt.elf: $(filter-out $(STM_CORE_OBJ),$(STM_OBJ)) $(STM_ALT_CORE_OBJ) $(STM_DIR)/stm32f405.ld
	$(STM_CC) $(STM_LDFLAGS) -Wl,-Map=$(@:.elf=.map) -o $@ $(filter %.o,$^) $(STM_LIBS)
TGT_PROF := python3 $(TGT_DIR)/profile_m4.py --nm $(STM_NM)

bench-m4: $(TGT_OUT)/bench_m4.elf $(TGT_OUT)/bench_m4_prof.elf $(TGT_OUT)/test_app_m4.elf \
          $(TGT_OUT)/bench_m4_alt.elf $(TGT_OUT)/bench_m4_prof_alt.elf firmware $(STM_OUT)/pcw_fw_core_alt.elf
	@mkdir -p $(OUT)
	@$(QEMU_RUN) $< > $(TGT_OUT)/bench_m4.txt 2>&1 && rc=0 || rc=$$?; cat $(TGT_OUT)/bench_m4.txt; \
	  if [ $$rc -ne 0 ]; then echo "FAIL: bench_m4 exited with $$rc"; exit 1; fi
	@$(QEMU_RUN) $(TGT_OUT)/test_app_m4.elf > $(TGT_OUT)/test_app_m4.txt 2>&1 && rc=0 || rc=$$?; \
	  grep '^BENCH\|^app:' $(TGT_OUT)/test_app_m4.txt; grep '^BENCH' $(TGT_OUT)/test_app_m4.txt >> $(TGT_OUT)/bench_m4.txt; \
	  if [ $$rc -ne 0 ]; then echo "FAIL: test_app_m4 exited with $$rc"; exit 1; fi
	@$(TGT_PROF) --json $(TGT_OUT)/profile_m4.json \
	  $(filter-out -kernel,$(QEMU_RUN)) -- $(TGT_OUT)/bench_m4_prof.elf 30 > $(TGT_OUT)/profile_m4.txt
	@tail -2 $(TGT_OUT)/profile_m4.txt
	@$(QEMU_RUN) $(TGT_OUT)/bench_m4_alt.elf > $(TGT_OUT)/bench_m4_alt.txt 2>&1 || \
	  { cat $(TGT_OUT)/bench_m4_alt.txt; echo "FAIL: bench_m4 with the core at $(STM_ALT_OPT)"; exit 1; }
	@$(TGT_PROF) --json $(TGT_OUT)/profile_m4_alt.json \
	  $(filter-out -kernel,$(QEMU_RUN)) -- $(TGT_OUT)/bench_m4_prof_alt.elf 30 > $(TGT_OUT)/profile_m4_alt.txt
	@python3 $(TGT_DIR)/bench_merge.py $(TGT_OUT)/bench_m4.txt $(TGT_OUT)/profile_m4.json $(OUT)/bench.json \
	  --core-opt=$(STM_CORE_OPT) --elf $(STM_ELF) --alt-opt=$(STM_ALT_OPT) \
	  --alt-bench $(TGT_OUT)/bench_m4_alt.txt --alt-profile $(TGT_OUT)/profile_m4_alt.json \
	  --alt-elf $(STM_OUT)/pcw_fw_core_alt.elf --size $(STM_SIZE)

# Per-function profile of the control step from QEMU's trace: instructions inclusive and
# exclusive per call of pcw_ctrl_step, and of its heaviest call (also used by bench-m4 for the
# cycle estimate). make profile-m4 profiles the nominal scenario; PROFILE_SCENARIOS=2 the limited
# one (4: MTN, 7: all three, 8: the exact allocation alone).
$(TGT_OUT)/obj/bench_m4_prof.o: $(TGT_DIR)/bench_m4.c $(TGT_DIR)/semihost.h $(STM_FLAGS_FILE)
	@mkdir -p $(@D)
	$(STM_CC) $(TGT_CFLAGS) $(TGT_INC) -DBENCH_STEPS=40u -DBENCH_SCENARIOS=7u -MMD -MP -c $< -o $@
$(TGT_OUT)/bench_m4_prof.elf: $(TGT_OUT)/obj/bench_m4_prof.o $(TGT_OUT)/obj/bench_step.o $(TGT_RT_OBJ) $(STM_CORE_OBJ)
	$(STM_CC) $(TGT_LDFLAGS) -o $@ $(filter %.o,$^) $(STM_LIBS)
PROFILE_SCENARIOS ?= 1
$(TGT_OUT)/bench_m4_prof_s$(PROFILE_SCENARIOS).elf: $(TGT_DIR)/bench_m4.c $(TGT_OUT)/obj/bench_step.o $(TGT_RT_OBJ) \
                                                   $(STM_CORE_OBJ)
	$(STM_CC) $(TGT_CFLAGS) $(TGT_INC) -DBENCH_STEPS=40u -DBENCH_SCENARIOS=$(PROFILE_SCENARIOS)u -DALLOC_CASES=16u \
	  -c $< -o $(TGT_OUT)/obj/bench_m4_prof_s$(PROFILE_SCENARIOS).o
	$(STM_CC) $(TGT_LDFLAGS) -o $@ $(TGT_OUT)/obj/bench_m4_prof_s$(PROFILE_SCENARIOS).o \
	  $(TGT_OUT)/obj/bench_step.o $(TGT_RT_OBJ) $(STM_CORE_OBJ) $(STM_LIBS)
.PHONY: profile-m4
profile-m4: $(TGT_OUT)/bench_m4_prof_s$(PROFILE_SCENARIOS).elf
	@$(TGT_PROF) --worst $(filter-out -kernel,$(QEMU_RUN)) -- $< 40 | tee $(TGT_OUT)/profile_m4_s$(PROFILE_SCENARIOS).txt

# ---- make test-target ---------------------------------------------------------------------------
TEST_STEPS += test-target
TGT_HOST_BIN := $(BUILD)/host/tests/test_stm32_can_calc

$(TGT_HOST_BIN): $(TGT_DIR)/host/test_stm32_can_calc.c $(STM_DIR)/pcw_stm32_can_calc.c \
                 $(STM_DIR)/pcw_stm32_can_calc.h $(STM_RX_IDS_H) $(CANOPEN_CFG_H)
	@mkdir -p $(@D)
	$(HOSTCC) $(HOST_CFLAGS) -I$(STM_DIR) -I$(STM_OUT)/gen -I$(BUILD)/gen -Ifirmware/core/include $(BASE_INC) -o $@ \
	  $(TGT_DIR)/host/test_stm32_can_calc.c $(STM_DIR)/pcw_stm32_can_calc.c -lcmocka

# Self-test image of the checks: recursion and an indirect call (tests/target/selftest).
TGT_SELFTEST_ELF := $(TGT_OUT)/selftest_recursive.elf
$(TGT_SELFTEST_ELF): $(TGT_DIR)/selftest/recursive.c $(TGT_RT_OBJ)
	@mkdir -p $(TGT_OUT)/obj/selftest
	$(STM_CC) $(TGT_CFLAGS) -fcallgraph-info=su -c $< -o $(TGT_OUT)/obj/selftest/recursive.o
	$(STM_CC) $(TGT_LDFLAGS) -o $@ $(TGT_OUT)/obj/selftest/recursive.o $(TGT_RT_OBJ) $(STM_LIBS)

# The bxCAN driver's pure parts on the host; the firmware checks must fail where they should:
# the stack check on an exceeded budget, on recursion and on an indirect call, the image check on
# an image that is not laid out for the STM32F405.
test-target-host: $(TGT_HOST_BIN) firmware bench-board-image $(TGT_SELFTEST_ELF)
	@$(TGT_HOST_BIN)
	@if python3 $(STM_DIR)/tools/stack_report.py --elf $(STM_ELF) --objdump $(STM_OBJDUMP) \
	     --budget 256 $(STM_OBJ:.o=.ci) > /dev/null; then \
	  echo "FAIL: stack_report.py accepted a 256-byte budget"; exit 1; fi
	@out=$$(python3 $(STM_DIR)/tools/stack_report.py --elf $(TGT_SELFTEST_ELF) \
	     --objdump $(STM_OBJDUMP) --budget 65536 $(TGT_OUT)/obj/selftest/recursive.ci) && \
	  { echo "FAIL: stack_report.py accepted recursion and an indirect call"; exit 1; } || true; \
	  echo "$$out" | grep -q "recursion: walk -> walk" && echo "$$out" | grep -q "indirect call" || \
	  { echo "FAIL: stack_report.py did not name the recursion and the indirect call: $$out"; exit 1; }
	@if python3 $(STM_DIR)/tools/check_image.py --objdump $(STM_OBJDUMP) $(TGT_SELFTEST_ELF) \
	     > /dev/null; then echo "FAIL: check_image.py accepted a non-STM32F405 image"; exit 1; fi
	@echo "check self-tests: stack_report.py rejects an exceeded budget, recursion and an indirect call; check_image.py rejects a foreign image"

test-target: test-target-host test-target-qemu

$(TGT_OUT)/obj/test_core_m4.o: $(TGT_DIR)/test_core_m4.c $(TGT_DIR)/tgt_check.h $(TGT_DIR)/semihost.h \
                               $(STM_FLAGS_FILE)
	@mkdir -p $(@D)
	$(STM_CC) $(TGT_CFLAGS) $(TGT_INC) -MMD -MP -c $< -o $@

# The reference's shared golden vectors: $(GEN_VECTORS) (build/gen/pcw_vectors.h) from
# mk/15-reference.mk, the file the host tests use.
$(TGT_OUT)/obj/test_ref_vectors_m4.o: $(TGT_DIR)/test_ref_vectors_m4.c $(GEN_VECTORS) $(STM_FLAGS_FILE)
	@mkdir -p $(@D)
	$(STM_CC) $(TGT_CFLAGS) $(TGT_INC) -I$(dir $(GEN_VECTORS)) -MMD -MP -c $< -o $@

TGT_CORE_TEST_OBJ := $(TGT_OUT)/obj/test_core_m4.o $(TGT_OUT)/obj/tgt_check.o \
                     $(TGT_OUT)/obj/test_ref_vectors_m4.o
$(TGT_OUT)/test_core_m4.elf: $(TGT_CORE_TEST_OBJ) $(TGT_RT_OBJ) $(STM_CORE_OBJ) $(TGT_DIR)/mps2/mps2_an386.ld
	$(STM_CC) $(TGT_LDFLAGS) -o $@ $(filter %.o,$^) $(STM_LIBS)

# The application with the core and the protocol code: the firmware's objects minus the board.
STM_APP_OBJ := $(patsubst %.c,$(STM_OUT)/obj/%.o,$(STM_APP_SRC)) $(STM_OUT)/obj/gen/pcw_can.o \
               $(STM_OUT)/obj/protocol/c/pcw_e2e.o
$(TGT_OUT)/obj/test_app_m4.o: $(BUILD)/gen/pcw_can.h $(BUILD)/gen/pcw_wire.h $(CANOPEN_CFG_H)
$(TGT_OUT)/test_app_m4.elf: $(TGT_OUT)/obj/test_app_m4.o $(TGT_OUT)/obj/tgt_check.o $(TGT_RT_OBJ) \
                            $(STM_APP_OBJ) $(STM_CORE_OBJ) $(TGT_DIR)/mps2/mps2_an386.ld
	$(STM_CC) $(TGT_LDFLAGS) -o $@ $(filter %.o,$^) $(STM_LIBS)

# Exit code = failed checks; a fault or a hang (timeout) fails as well.
TGT_QEMU_TESTS := test_core_m4 $(if $(STM_HAVE_APP),test_app_m4)
test-target-qemu: $(patsubst %,$(TGT_OUT)/%.elf,$(TGT_QEMU_TESTS))
	@for t in $(TGT_QEMU_TESTS); do \
	  $(QEMU_RUN) $(TGT_OUT)/$$t.elf > $(TGT_OUT)/$$t.txt 2>&1 && rc=0 || rc=$$?; \
	  grep -v '^BENCH ' $(TGT_OUT)/$$t.txt; \
	  if [ $$rc -ne 0 ]; then echo "FAIL: $$t in QEMU exited with $$rc"; exit 1; fi; \
	done

# ---- The board's bench image: the control step in CPU cycles (DWT), over CAN --------------------
# make bench-board   build/stm32f405/pcw_bench.{elf,bin,hex} (tests/target/bench_board.c with the
#                    firmware's core, CAN driver and clock objects) and the firmware image's checks;
#                    make flash-bench writes it. On the board it reports CtrlDiag page STEP_CYCLES.
STM_BENCH_ELF := $(STM_OUT)/pcw_bench.elf
STM_BENCH_OBJ := $(STM_OUT)/obj/$(TGT_DIR)/bench_board.o $(STM_OUT)/obj/$(TGT_DIR)/bench_step.o \
                 $(filter-out $(STM_OUT)/obj/$(STM_DIR)/main.o,$(patsubst %.c,$(STM_OUT)/obj/%.o,$(STM_PORT_SRC))) \
                 $(STM_CORE_OBJ) $(STM_OUT)/obj/gen/pcw_can.o $(STM_OUT)/obj/protocol/c/pcw_e2e.o
$(STM_BENCH_ELF): $(STM_BENCH_OBJ) $(STM_DIR)/stm32f405.ld
	$(STM_CC) $(STM_LDFLAGS) -Wl,-Map=$(@:.elf=.map) -o $@ $(STM_BENCH_OBJ) $(STM_LIBS)
$(STM_OUT)/pcw_bench.bin: $(STM_BENCH_ELF)
	$(STM_OBJCOPY) -O binary $< $@
$(STM_OUT)/pcw_bench.hex: $(STM_BENCH_ELF)
	$(STM_OBJCOPY) -O ihex $< $@

.PHONY: bench-board-image bench-board flash-bench
bench-board-image: $(STM_BENCH_ELF) $(STM_OUT)/pcw_bench.bin $(STM_OUT)/pcw_bench.hex
	@$(STM_SIZE) $(STM_BENCH_ELF)
	$(call stm_image_checks,$(STM_BENCH_ELF),$(STM_BENCH_OBJ),$(STM_OUT)/stack_bench.txt)
BENCH_STEPS += bench-board
bench-board: bench-board-image
	@echo "bench-board: $(STM_OUT)/pcw_bench.bin is built and checked, not run (no board here)."
	@echo "  On the board: make flash-bench, then read CtrlDiag page STEP_CYCLES"
	@echo "  (StepCyclesNominal, StepCyclesWorst: DWT cycles of pcw_ctrl_step) with"
	@echo "  .venv/bin/pcwtool monitor, or candump can0,1F0:7FF; flash the firmware back with make flash."
flash-bench: bench-board-image
	$(call stm_flash,$(STM_BENCH_ELF),$(STM_OUT)/pcw_bench.bin)
