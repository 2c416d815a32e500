# CAN protocol: C code generated from protocol/pcw.dbc, the E2E helper, their tests.
#
# build/gen/pcw_can.[ch]      cantools generate_c_source (build output, never committed)
# build/gen/pcw_wire.h        every other wire number of the DBC (protocol/gen_wire.py)
# build/host/libpcw_can.so    generated code + pcw_e2e, for the ctypes round-trip tests
# build/arm/protocol/*.o      the same sources cross-compiled for the Cortex-M4F (a build check)
# test-protocol               cmocka test of pcw_e2e (plain and under ASan/UBSan), plus the
#                             cross-compile check

PROTO_DBC      := protocol/pcw.dbc
PROTO_GEN_DIR  := $(BUILD)/gen
PROTO_GEN_C    := $(PROTO_GEN_DIR)/pcw_can.c
PROTO_GEN_H    := $(PROTO_GEN_DIR)/pcw_can.h
PROTO_WIRE_H   := $(PROTO_GEN_DIR)/pcw_wire.h
PROTO_E2E_SRC  := protocol/c/pcw_e2e.c
PROTO_E2E_HDR  := protocol/c/pcw_e2e.h
# pcw_status_t comes from the base layer (firmware/base), not from the core.
PROTO_INC      := -Iprotocol/c -I$(PROTO_GEN_DIR) $(BASE_INC)
PROTO_HOST_DIR := $(BUILD)/host/protocol
PROTO_ARM_DIR  := $(BUILD)/arm/protocol
PROTO_SO       := $(BUILD)/host/libpcw_can.so
PROTO_TEST_BIN := $(BUILD)/host/tests/test_e2e
ARM_CC         ?= arm-none-eabi-gcc
PROTO_ARM_FLAGS := $(CWARN) -O2 -mcpu=cortex-m4 -mthumb -mfpu=fpv4-sp-d16 -mfloat-abi=hard \
                   -ffunction-sections -fdata-sections

# Code-generation options, all explicit: single precision, round to nearest when scaling (the
# default truncation turns 20.475 N.m into raw 4094 in float), plain struct fields (no bit fields,
# so the ctypes tests can mirror the structs), every message (the firmware, the simulated drives
# and the tests all use the one file; --node would drop the other side's messages).
PROTO_CANTOOLS_FLAGS := --use-float --use-round --database-name pcw_can

.PHONY: protocol protocol-gen protocol-arm test-protocol
ALL_TARGETS += protocol
TEST_STEPS  += test-protocol
test-python: $(PROTO_SO) $(PROTO_WIRE_H)

protocol: $(PROTO_SO) $(PROTO_HOST_DIR)/pcw_can.o $(PROTO_HOST_DIR)/pcw_e2e.o $(PROTO_WIRE_H)
protocol-gen: $(PROTO_GEN_C) $(PROTO_GEN_H) $(PROTO_WIRE_H)

$(PROTO_GEN_C) $(PROTO_GEN_H) &: $(PROTO_DBC) | $(VENV_STAMP)
	@mkdir -p $(PROTO_GEN_DIR)
	@$(VENV)/bin/cantools generate_c_source $(PROTO_CANTOOLS_FLAGS) -o $(PROTO_GEN_DIR) $(PROTO_DBC) >/dev/null
	@touch $(PROTO_GEN_C) $(PROTO_GEN_H)

# The generator rewrites the file only when its content changes.
$(PROTO_WIRE_H): $(PROTO_DBC) protocol/gen_wire.py | $(VENV_STAMP)
	@mkdir -p $(PROTO_GEN_DIR)
	@$(PY) protocol/gen_wire.py $(PROTO_DBC) $@

$(PROTO_HOST_DIR)/pcw_can.o: $(PROTO_GEN_C) $(PROTO_GEN_H)
	@mkdir -p $(@D)
	$(HOSTCC) $(HOST_CFLAGS) $(PROTO_INC) -c $< -o $@

$(PROTO_HOST_DIR)/pcw_e2e.o: $(PROTO_E2E_SRC) $(PROTO_E2E_HDR) $(BASE_HDR)
	@mkdir -p $(@D)
	$(HOSTCC) $(HOST_CFLAGS) $(PROTO_INC) -c $< -o $@

$(PROTO_SO): $(PROTO_HOST_DIR)/pcw_can.o $(PROTO_HOST_DIR)/pcw_e2e.o
	@mkdir -p $(@D)
	$(HOSTCC) -shared -o $@ $^ -lm

$(PROTO_ARM_DIR)/%.o: $(PROTO_GEN_DIR)/%.c $(PROTO_GEN_H)
	@mkdir -p $(@D)
	$(ARM_CC) $(PROTO_ARM_FLAGS) $(PROTO_INC) -c $< -o $@

$(PROTO_ARM_DIR)/pcw_e2e.o: $(PROTO_E2E_SRC) $(PROTO_E2E_HDR)
	@mkdir -p $(@D)
	$(ARM_CC) $(PROTO_ARM_FLAGS) $(PROTO_INC) -c $< -o $@

protocol-arm: $(PROTO_ARM_DIR)/pcw_can.o $(PROTO_ARM_DIR)/pcw_e2e.o

$(PROTO_TEST_BIN): tests/c/protocol/test_e2e.c $(PROTO_HOST_DIR)/pcw_e2e.o $(PROTO_E2E_HDR)
	@mkdir -p $(@D)
	$(HOSTCC) $(HOST_CFLAGS) $(PROTO_INC) -o $@ $< $(PROTO_HOST_DIR)/pcw_e2e.o -lcmocka

# The same test under AddressSanitizer and UndefinedBehaviorSanitizer (aborts on the first report).
PROTO_SAN_FLAGS := -fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer
$(PROTO_TEST_BIN)-san: tests/c/protocol/test_e2e.c $(PROTO_E2E_SRC) $(PROTO_E2E_HDR)
	@mkdir -p $(@D)
	$(HOSTCC) $(CWARN) -O1 -g $(PROTO_SAN_FLAGS) $(PROTO_INC) -o $@ $< $(PROTO_E2E_SRC) -lcmocka

test-protocol: $(PROTO_TEST_BIN) $(PROTO_TEST_BIN)-san protocol-arm $(PROTO_SO)
	@$(PROTO_TEST_BIN)
	@$(PROTO_TEST_BIN)-san
