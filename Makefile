# pcw: firmware and tooling for a four-caster omnidirectional robot.
# `make demo` and `make test` are the two commands of the README; both install what they need.
# Each area of the project keeps its rules in mk/<area>.mk; this file only ties them together.

.DEFAULT_GOAL := all
.SUFFIXES:
SHELL := /bin/bash
.SHELLFLAGS := -eu -o pipefail -c

include mk/common.mk
include $(filter-out mk/common.mk,$(sort $(wildcard mk/*.mk)))

.PHONY: all test demo bench hil serve firmware clean help

all: $(ALL_TARGETS)

# The test steps run one after the other, in the order the fragments list them.
test: deps venv
	@for step in $(TEST_STEPS); do \
	  echo "==> make $$step"; \
	  $(MAKE) --no-print-directory $$step || { echo "FAILED: make $$step"; exit 1; }; \
	done
	@echo "==> make test: all steps passed ($(TEST_STEPS))"

bench: deps venv $(BENCH_DEPS)
	@mkdir -p $(OUT)
	@for step in $(BENCH_STEPS); do $(MAKE) --no-print-directory $$step; done

clean:
	rm -rf $(BUILD) $(OUT)

# One line per test step: fragments add steps to TEST_STEPS; a step without a line here is still
# listed (by name), and tests/python/test_make.py fails until it has one. No apostrophes (shell quoting).
STEP_HELP_test-core          := cmocka tests of every core module
STEP_HELP_test-core-sanitize := the same under ASan+UBSan
STEP_HELP_test-core-purity   := no heap/stdio, allowed includes, no VLA/recursion (proven on violations)
STEP_HELP_test-protocol      := E2E CRC/counter tests, generated C for host and Cortex-M4F
STEP_HELP_test-app           := the CAN application through a mock bus: states, watchdogs, rejects
STEP_HELP_test-app-sanitize  := the same under ASan+UBSan
STEP_HELP_test-app-purity    := the same purity checks for the application
STEP_HELP_test-plant-c       := cmocka test of the plant in C (libpcw_plant.so API, a run) under ASan+UBSan
STEP_HELP_test-python        := pytest: reference model, protocol, pcwtool, pcwsim serve, plant, SIL
STEP_HELP_firmware           := the STM32F405 image with heap, image and stack checks
STEP_HELP_test-target        := test-target-host (golden vectors on the host) + test-target-qemu (Cortex-M4F)
STEP_HELP_test-hil           := pcw-fw on vcan in a small VM, python-can clients, the plant as drives
STEP_HELP_coverage           := gcovr line and branch coverage of core and app from the C tests (out/coverage.json)
STEP_HELP_lint               := cppcheck + MISRA C:2012 addon, every suppression justified (out/lint.json)

help:
	@echo "make demo      set up, build, run the paper's simulations in SIL (out/paper/); builds"
	@echo "               build/host/libpcw_core.so for pcwtool alloc/model too"
	@echo "make test      set up, build, run every test step below, in order"
	@echo "make bench     benchmarks ($(BENCH_STEPS)); numbers printed and written to out/bench.json"
	@echo "make hil       HIL run over vcan (inside a VM where the kernel has no CAN)"
	@echo "make serve     one simulated robot for many processes (pcwsim serve; pcwtool -i socketcand)"
	@echo "make firmware  cross-build build/stm32f405/pcw_fw.elf"
	@echo "make flash     flash the board (st-flash or openocd)"
	@echo "make deps      install Debian packages; make venv: the Python environment"
	@echo ""
	@echo "test steps (each alone: make <step>):"
	@$(foreach step,$(TEST_STEPS),printf '  %-20s %s\n' '$(step)' '$(STEP_HELP_$(step))';)
