# pcw: firmware and tooling for a four-caster omnidirectional robot.
# `make demo` and `make test` are the two commands of the README; both install what they need.
# Each area of the project keeps its rules in mk/<area>.mk; this file only ties them together.

.DEFAULT_GOAL := all
.SUFFIXES:
SHELL := /bin/bash
.SHELLFLAGS := -eu -o pipefail -c

include mk/common.mk
include $(filter-out mk/common.mk,$(sort $(wildcard mk/*.mk)))

.PHONY: all test demo bench hil firmware clean help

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

help:
	@echo "make demo      set up, build, run the paper's simulations in SIL (out/paper/)"
	@echo "make test      set up, build, run every test (C, sanitizers, Python, target, HIL)"
	@echo "make bench     benchmarks; numbers printed and written to out/bench.json"
	@echo "make hil       HIL run over vcan (inside a VM where the kernel has no CAN)"
	@echo "make firmware  cross-build build/stm32f405/pcw_fw.elf"
	@echo "make flash     flash the board (st-flash or openocd)"
	@echo "make deps      install Debian packages; make venv: the Python environment"
