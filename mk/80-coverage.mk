# Line and branch coverage of the firmware core, the application and the protocol helpers from
# the C tests (gcov + gcovr).
#
# build/cov/                 core, app and protocol objects built with --coverage (-O0: a line
#                            is a line), the cmocka tests of tests/c/core, tests/c/app and
#                            tests/c/protocol linked against them
# out/coverage.json          core_lines_pct, app_lines_pct, protocol_lines_pct and the branch
#                            figures, per file too (tests/coverage/report.py)
# out/coverage/index.html    gcovr's per-line HTML report
# make coverage              fails when core or app is below COV_MIN_LINES percent of lines

COV_DIR        := $(BUILD)/cov
COV_FLAGS      := $(CWARN) -O0 -g --coverage -fprofile-update=atomic
COV_MIN_LINES  ?= 95
# Areas held to COV_MIN_LINES (protocol and generated code are reported only). The app joins
# (core,app) with protocol 2 (branch cannode): its coverage tests are on branch verify.
COV_HOLD       ?= core
COV_CORE_OBJ   := $(patsubst firmware/core/src/%.c,$(COV_DIR)/core/%.o,$(CORE_SRC))
COV_APP_OBJ    := $(patsubst firmware/app/src/%.c,$(COV_DIR)/app/%.o,$(APP_SRC))
COV_PROTO_OBJ  := $(patsubst protocol/c/%.c,$(COV_DIR)/protocol/%.o,$(sort $(wildcard protocol/c/*.c)))
# The generated code is measured where the tests reach it, but not held to the target (cantools
# emits a pack/unpack/encode/decode/is_in_range set for every signal, most used only by hosts).
COV_GEN_OBJ    := $(COV_DIR)/protocol/pcw_can.o
COV_ALL_OBJ    := $(COV_CORE_OBJ) $(COV_APP_OBJ) $(COV_PROTO_OBJ) $(COV_GEN_OBJ)
COV_CORE_BIN   := $(patsubst tests/c/core/%.c,$(COV_DIR)/tests/core/%,$(CORE_TEST_SRC))
COV_APP_BIN    := $(patsubst $(APP_TEST_DIR)/%.c,$(COV_DIR)/tests/app/%,$(APP_TEST_SRC))
COV_PROTO_SRC  := $(sort $(wildcard tests/c/protocol/test_*.c))
COV_PROTO_BIN  := $(patsubst tests/c/protocol/%.c,$(COV_DIR)/tests/protocol/%,$(COV_PROTO_SRC))

.PHONY: coverage
TEST_STEPS += coverage

$(COV_DIR)/core/%.o: firmware/core/src/%.c $(CORE_HDR)
	@mkdir -p $(@D)
	$(HOSTCC) $(COV_FLAGS) $(CORE_INC) -c $< -o $@

$(COV_DIR)/app/%.o: firmware/app/src/%.c $(APP_DEPS_H)
	@mkdir -p $(@D)
	$(HOSTCC) $(COV_FLAGS) $(APP_INC) -c $< -o $@

$(COV_DIR)/protocol/%.o: protocol/c/%.c $(wildcard protocol/c/*.h) $(BASE_HDR)
	@mkdir -p $(@D)
	$(HOSTCC) $(COV_FLAGS) $(PROTO_INC) -c $< -o $@

$(COV_DIR)/protocol/pcw_can.o: $(PROTO_GEN_C) $(PROTO_GEN_H)
	@mkdir -p $(@D)
	$(HOSTCC) $(COV_FLAGS) $(PROTO_INC) -c $< -o $@

$(COV_DIR)/tests/core/%: tests/c/core/%.c tests/c/core/core_test_util.h $(COV_CORE_OBJ)
	@mkdir -p $(@D)
	$(HOSTCC) $(CWARN) -Wno-conversion -Wno-double-promotion -O1 -g --coverage $(CORE_INC) \
	  -Itests/c/core $< $(COV_CORE_OBJ) $(CORE_TEST_LIBS) -o $@

$(COV_DIR)/tests/app/%: $(APP_TEST_DIR)/%.c $(APP_TEST_COMMON) $(APP_TEST_DIR)/app_test_util.h $(COV_ALL_OBJ)
	@mkdir -p $(@D)
	$(HOSTCC) $(APP_TEST_CFLAGS) --coverage $< $(APP_TEST_COMMON) $(COV_APP_OBJ) $(COV_PROTO_OBJ) \
	  $(COV_GEN_OBJ) $(COV_CORE_OBJ) -lcmocka -lm -o $@

$(COV_DIR)/tests/protocol/%: tests/c/protocol/%.c $(COV_PROTO_OBJ) $(wildcard protocol/c/*.h)
	@mkdir -p $(@D)
	$(HOSTCC) $(HOST_CFLAGS) -Wno-conversion --coverage $(PROTO_INC) -o $@ $< $(COV_PROTO_OBJ) -lcmocka

# Counters from an earlier run are removed first: the figures are those of this run's tests.
coverage: $(COV_CORE_BIN) $(COV_APP_BIN) $(COV_PROTO_BIN) | venv
	@find $(COV_DIR) -name '*.gcda' -delete
	@set -e; for t in $(COV_CORE_BIN) $(COV_APP_BIN) $(COV_PROTO_BIN); do $$t >/dev/null 2>&1 \
	  || { echo "coverage: $$t failed"; $$t; exit 1; }; done
	@mkdir -p $(OUT)/coverage
	@gcovr -r . --object-directory $(COV_DIR) --filter 'firmware/' --filter 'protocol/c/' \
	  --filter '$(BUILD)/gen/' --exclude-unreachable-branches --exclude-throw-branches \
	  --json $(COV_DIR)/gcovr.json --html-details $(OUT)/coverage/index.html -s >/dev/null
	@python3 tests/coverage/report.py $(COV_DIR)/gcovr.json --out $(OUT)/coverage.json --hold $(COV_HOLD) \
	  --min-lines $(COV_MIN_LINES)

.SECONDARY: $(COV_ALL_OBJ)
