# CAN application (firmware/app), the Linux SocketCAN port (pcw-fw), the SIL shared library.
#
# build/host/libpcw_app.a      application objects, strict flags
# build/host/pcw-fw            firmware as a Linux process on SocketCAN (firmware/ports/linux)
# build/host/libpcw_sil.so     app + core + protocol + SIL port, multi-instance (firmware/ports/sil)
# build/arm/app/*.o            the application cross-compiled for the Cortex-M4F (a build check)
# test-app                     cmocka tests of the application and the Linux error-frame decoder
# test-app-sanitize            the same tests with ASan + UBSan (core and protocol rebuilt with them)
# test-app-purity              no heap/stdio/OS symbol, only allowed includes, no recursion

APP_SRC      := $(sort $(wildcard firmware/app/src/*.c))
APP_HDR      := $(wildcard firmware/app/include/pcw/*.h) firmware/app/src/pcw_app_internal.h
APP_INC      := -Ifirmware/app/include -Ifirmware/core/include $(BASE_INC) -Iprotocol/c -I$(BUILD)/gen
APP_OBJDIR   := $(BUILD)/host/app
APP_OBJ      := $(patsubst firmware/app/src/%.c,$(APP_OBJDIR)/%.o,$(APP_SRC))
APP_LIB      := $(BUILD)/host/libpcw_app.a
APP_PROTO_OBJ := $(BUILD)/host/protocol/pcw_can.o $(BUILD)/host/protocol/pcw_e2e.o
APP_CORE_LIB := $(BUILD)/host/libpcw_core.a
APP_DEPS_H   := $(APP_HDR) $(BUILD)/gen/pcw_can.h $(BUILD)/gen/pcw_wire.h protocol/c/pcw_e2e.h \
                $(CANOPEN_CFG_H) \
                $(wildcard firmware/core/include/pcw/*.h) $(BASE_HDR)

# The one port runner (firmware/port/pcw_runner.c), linked by pcw-fw and the SIL library alike
# (and by the board image, mk/50-stm32.mk); it calls the linking port's pcw_port.h functions.
RUNNER_SRC   := firmware/port/pcw_runner.c
RUNNER_OBJ   := $(BUILD)/host/port/pcw_runner.o

LINUX_DIR    := firmware/ports/linux
LINUX_SRC    := $(sort $(wildcard $(LINUX_DIR)/*.c))
LINUX_OBJ    := $(patsubst $(LINUX_DIR)/%.c,$(BUILD)/host/linux/%.o,$(LINUX_SRC))
LINUX_INC    := $(APP_INC) -Ifirmware/port -I$(LINUX_DIR)
PCW_FW       := $(BUILD)/host/pcw-fw

SIL_DIR      := firmware/ports/sil
SIL_SRC      := $(sort $(wildcard $(SIL_DIR)/*.c))
SIL_OBJ      := $(patsubst $(SIL_DIR)/%.c,$(BUILD)/host/sil/%.o,$(SIL_SRC))
SIL_SO       := $(BUILD)/host/libpcw_sil.so

APP_ARM_DIR  := $(BUILD)/arm/app
APP_ARM_OBJ  := $(patsubst firmware/app/src/%.c,$(APP_ARM_DIR)/%.o,$(APP_SRC))
APP_ARM_CC   ?= arm-none-eabi-gcc
APP_ARM_FLAGS := $(CWARN) -O2 -mcpu=cortex-m4 -mthumb -mfpu=fpv4-sp-d16 -mfloat-abi=hard \
                 -ffunction-sections -fdata-sections

APP_TEST_DIR := tests/c/app
APP_TEST_COMMON := $(APP_TEST_DIR)/app_test_util.c
APP_TEST_SRC := $(sort $(wildcard $(APP_TEST_DIR)/test_app*.c))
APP_TEST_BIN := $(patsubst $(APP_TEST_DIR)/%.c,$(BUILD)/host/tests/app/%,$(APP_TEST_SRC))
CANERR_TEST_BIN := $(BUILD)/host/tests/app/test_linux_canerr
SIL_TEST_BIN := $(BUILD)/host/tests/app/test_sil
# Tests use doubles in cmocka's assert macros and literals: relax only those two warnings.
APP_TEST_CFLAGS := $(CWARN) -Wno-conversion -Wno-double-promotion -O1 -g -I$(APP_TEST_DIR) \
                   $(APP_INC) -Ifirmware/app/src

APP_SAN_FLAGS := -fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer
APP_SAN_DIR  := $(BUILD)/host-san/app
APP_SAN_CORE_SRC := $(sort $(wildcard firmware/core/src/*.c))
APP_SAN_OBJ  := $(patsubst firmware/app/src/%.c,$(APP_SAN_DIR)/app/%.o,$(APP_SRC)) \
                $(patsubst firmware/core/src/%.c,$(APP_SAN_DIR)/core/%.o,$(APP_SAN_CORE_SRC)) \
                $(APP_SAN_DIR)/protocol/pcw_can.o $(APP_SAN_DIR)/protocol/pcw_e2e.o
APP_SAN_BIN  := $(patsubst $(APP_TEST_DIR)/%.c,$(APP_SAN_DIR)/tests/%,$(APP_TEST_SRC))

APP_PUR_DIR  := $(BUILD)/host/app-purity
APP_PUR_OBJ  := $(patsubst firmware/app/src/%.c,$(APP_PUR_DIR)/%.o,$(APP_SRC))
APP_PUR_FLAGS := $(CWARN) -O2 -Wvla -Wstack-usage=4096 -fstack-usage -fcallgraph-info=su

.PHONY: app pcw-fw sil test-app test-app-sanitize test-app-purity app-arm
ALL_TARGETS += $(APP_LIB) $(PCW_FW) $(SIL_SO)
TEST_STEPS  += test-app test-app-sanitize test-app-purity
test-python: $(SIL_SO)

app: $(APP_LIB)
pcw-fw: $(PCW_FW)
sil: $(SIL_SO)

$(APP_OBJDIR)/%.o: firmware/app/src/%.c $(APP_DEPS_H)
	@mkdir -p $(@D)
	$(HOSTCC) $(HOST_CFLAGS) $(APP_INC) -c $< -o $@

$(APP_LIB): $(APP_OBJ)
	@mkdir -p $(@D)
	@rm -f $@
	ar rcs $@ $^

# ---- Linux port ---------------------------------------------------------------------------
$(RUNNER_OBJ): $(RUNNER_SRC) $(wildcard firmware/port/*.h) $(APP_DEPS_H)
	@mkdir -p $(@D)
	$(HOSTCC) $(HOST_CFLAGS) $(APP_INC) -Ifirmware/port -c $< -o $@

$(BUILD)/host/linux/%.o: $(LINUX_DIR)/%.c $(wildcard $(LINUX_DIR)/*.h) $(wildcard firmware/port/*.h) $(APP_DEPS_H)
	@mkdir -p $(@D)
	$(HOSTCC) $(HOST_CFLAGS) -D_GNU_SOURCE $(LINUX_INC) -c $< -o $@

$(PCW_FW): $(LINUX_OBJ) $(RUNNER_OBJ) $(APP_LIB) $(APP_PROTO_OBJ) $(APP_CORE_LIB)
	@mkdir -p $(@D)
	$(HOSTCC) -o $@ $(LINUX_OBJ) $(RUNNER_OBJ) $(APP_LIB) $(APP_PROTO_OBJ) $(APP_CORE_LIB) -lm

# ---- SIL shared library: only the pcw_sil_* symbols are exported --------------------------
$(BUILD)/host/sil/%.o: $(SIL_DIR)/%.c $(wildcard $(SIL_DIR)/*.h) $(wildcard firmware/port/*.h) $(APP_DEPS_H)
	@mkdir -p $(@D)
	$(HOSTCC) $(HOST_CFLAGS) $(APP_INC) -Ifirmware/port -I$(SIL_DIR) -c $< -o $@

$(SIL_SO): $(SIL_OBJ) $(RUNNER_OBJ) $(APP_OBJ) $(APP_PROTO_OBJ) $(APP_CORE_LIB) $(SIL_DIR)/pcw_sil.map
	@mkdir -p $(@D)
	$(HOSTCC) -shared -Wl,--version-script=$(SIL_DIR)/pcw_sil.map -o $@ $(SIL_OBJ) $(RUNNER_OBJ) \
	  $(APP_OBJ) $(APP_PROTO_OBJ) $(APP_CORE_LIB) -lm

# ---- cross-compile check ------------------------------------------------------------------
$(APP_ARM_DIR)/%.o: firmware/app/src/%.c $(APP_DEPS_H)
	@mkdir -p $(@D)
	$(APP_ARM_CC) $(APP_ARM_FLAGS) $(APP_INC) -c $< -o $@

app-arm: $(APP_ARM_OBJ)

# ---- tests --------------------------------------------------------------------------------
$(BUILD)/host/tests/app/test_app%: $(APP_TEST_DIR)/test_app%.c $(APP_TEST_COMMON) $(APP_TEST_DIR)/app_test_util.h $(APP_LIB) $(APP_PROTO_OBJ) $(APP_CORE_LIB)
	@mkdir -p $(@D)
	$(HOSTCC) $(APP_TEST_CFLAGS) $< $(APP_TEST_COMMON) $(APP_LIB) $(APP_PROTO_OBJ) $(APP_CORE_LIB) -lcmocka -lm -o $@

$(CANERR_TEST_BIN): $(APP_TEST_DIR)/test_linux_canerr.c $(BUILD)/host/linux/pcw_linux_canerr.o
	@mkdir -p $(@D)
	$(HOSTCC) $(APP_TEST_CFLAGS) -I$(LINUX_DIR) $< $(BUILD)/host/linux/pcw_linux_canerr.o -lcmocka -o $@

# The SIL test links the shared library itself: only its exported API is reachable.
$(SIL_TEST_BIN): $(APP_TEST_DIR)/test_sil.c $(SIL_SO) $(SIL_DIR)/pcw_sil.h $(APP_PROTO_OBJ)
	@mkdir -p $(@D)
	$(HOSTCC) $(APP_TEST_CFLAGS) -I$(SIL_DIR) $< $(APP_PROTO_OBJ) -L$(BUILD)/host -lpcw_sil \
	  -Wl,-rpath,$(abspath $(BUILD)/host) -lcmocka -lm -o $@

test-app: $(APP_TEST_BIN) $(CANERR_TEST_BIN) $(SIL_TEST_BIN) app-arm
	@set -e; for t in $(APP_TEST_BIN) $(CANERR_TEST_BIN) $(SIL_TEST_BIN); do echo "--- $$t"; $$t; done
	@echo "test-app: $(words $(APP_TEST_BIN) $(CANERR_TEST_BIN) $(SIL_TEST_BIN)) test binaries passed; app cross-compiles for the M4F"

$(APP_SAN_DIR)/app/%.o: firmware/app/src/%.c $(APP_DEPS_H)
	@mkdir -p $(@D)
	$(HOSTCC) $(CWARN) -O1 -g $(APP_SAN_FLAGS) $(APP_INC) -c $< -o $@

$(APP_SAN_DIR)/core/%.o: firmware/core/src/%.c $(wildcard firmware/core/include/pcw/*.h) $(BASE_HDR)
	@mkdir -p $(@D)
	$(HOSTCC) $(CWARN) -O1 -g $(APP_SAN_FLAGS) -Ifirmware/core/include $(BASE_INC) -c $< -o $@

$(APP_SAN_DIR)/protocol/pcw_can.o: $(BUILD)/gen/pcw_can.c $(BUILD)/gen/pcw_can.h
	@mkdir -p $(@D)
	$(HOSTCC) $(CWARN) -O1 -g $(APP_SAN_FLAGS) $(APP_INC) -c $< -o $@

$(APP_SAN_DIR)/protocol/pcw_e2e.o: protocol/c/pcw_e2e.c protocol/c/pcw_e2e.h
	@mkdir -p $(@D)
	$(HOSTCC) $(CWARN) -O1 -g $(APP_SAN_FLAGS) $(APP_INC) -c $< -o $@

$(APP_SAN_DIR)/tests/%: $(APP_TEST_DIR)/%.c $(APP_TEST_COMMON) $(APP_TEST_DIR)/app_test_util.h $(APP_SAN_OBJ)
	@mkdir -p $(@D)
	$(HOSTCC) $(APP_TEST_CFLAGS) $(APP_SAN_FLAGS) $< $(APP_TEST_COMMON) $(APP_SAN_OBJ) -lcmocka -lm -o $@

test-app-sanitize: $(APP_SAN_BIN)
	@set -e; for t in $(APP_SAN_BIN); do echo "--- $$t"; ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 $$t; done
	@echo "test-app-sanitize: $(words $(APP_SAN_BIN)) test binaries passed under ASan+UBSan"

$(APP_PUR_DIR)/%.o: firmware/app/src/%.c $(APP_DEPS_H)
	@mkdir -p $(@D)
	$(HOSTCC) $(APP_PUR_FLAGS) $(APP_INC) -c $< -o $@

test-app-purity: $(APP_PUR_OBJ)
	@python3 $(APP_TEST_DIR)/check_app_purity.py --objects $(APP_PUR_OBJ) \
	  --sources $(APP_SRC) $(APP_HDR) --layers $(APP_PUR_OBJ) --callgraph $(APP_PUR_OBJ:.o=.ci)

# Keep the sanitizer and purity objects between runs (pattern-rule intermediates otherwise).
.SECONDARY: $(APP_SAN_OBJ) $(APP_PUR_OBJ)
