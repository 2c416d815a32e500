# Static analysis: cppcheck with the MISRA C:2012 addon (tests/lint/lint.py).
#
# Scope: all of firmware/ (core, app, base, the port runner, the Linux, SIL and STM32F405 ports,
# the FFI) and protocol/c, plus the C that cantools generates from the DBC (build/gen/pcw_can.c
# and the generated headers): it is compiled into the firmware, so it is checked; its findings
# are justified as `generated` (fixes belong to the generator). Every suppressed finding is
# justified, rule by rule, in tests/lint/misra_deviations.toml; any other finding fails.
# out/lint.json: findings (unjustified), suppressed, misra_rules_checked, the list of findings.
# build/lint/cache keeps cppcheck's per-file results between runs (unchanged files are skipped).

LINT_SRC := firmware protocol/c $(PROTO_GEN_C)
LINT_INC := firmware/base/include firmware/core/include firmware/app/include protocol/c \
            $(BUILD)/gen firmware/port firmware/ports/linux firmware/ports/sil \
            firmware/ports/stm32f405 firmware/ffi
LINT_JOBS ?= 1

.PHONY: lint
TEST_STEPS += lint

lint: $(PROTO_GEN_C) $(PROTO_GEN_H) $(PROTO_WIRE_H) $(CANOPEN_CFG_H) | $(DEPS_STAMP)
	@mkdir -p $(OUT)
	@python3 tests/lint/lint.py $(LINT_SRC) $(addprefix -I,$(LINT_INC)) --jobs $(LINT_JOBS) \
	  --deviations tests/lint/misra_deviations.toml --build $(BUILD)/lint --out $(OUT)/lint.json
	@python3 tests/lint/lint.py tests/lint/fixtures/violations.c --jobs 1 \
	  --deviations tests/lint/misra_deviations.toml --build $(BUILD)/lint-selftest \
	  --out $(BUILD)/lint-selftest/lint.json >/dev/null \
	  && { echo "FAIL: lint self-test: the violations of tests/lint/fixtures were not reported"; exit 1; } \
	  || python3 -c 'import json,sys; j=json.load(open(sys.argv[1])); r={f["rule"] for f in j["findings_list"]}; \
	    sys.exit(0 if {"misra-c2012-15.1","zerodiv"} <= r else "FAIL: lint self-test found only %s" % sorted(r))' \
	    $(BUILD)/lint-selftest/lint.json
	@echo "lint self-test: a goto and a division by zero in tests/lint/fixtures are reported"
