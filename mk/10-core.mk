# Control core (firmware/core), its ctypes FFI (firmware/ffi), C unit tests and the benchmark.
#
# build/host/libpcw_core.a     core objects, strict flags
# build/host/libpcw_core.so    core + firmware/ffi (-fPIC) for firmware/ffi/pcwffi/core.py
# build/host/tests/core/*      cmocka tests, one binary per module (tests/c/core/test_<m>.c)
# build/host/bench_core        host benchmark of one pcw_ctrl_step (JSON on stdout)
# test-core                    run the cmocka tests
# test-core-sanitize           the same tests built with ASan + UBSan, no recovery
# test-core-purity             no heap/stdio symbols, only allowed includes, no VLAs, no
#                              recursion (cycle check on the -fcallgraph-info graph), stack <= 1.5 KiB per function

CORE_SRC      := $(sort $(wildcard firmware/core/src/*.c))
CORE_HDR      := $(wildcard firmware/core/include/pcw/*.h) $(BASE_HDR)
CORE_INC      := -Ifirmware/core/include $(BASE_INC)
CORE_OBJDIR   := $(BUILD)/host/core
CORE_OBJ      := $(patsubst firmware/core/src/%.c,$(CORE_OBJDIR)/%.o,$(CORE_SRC))
CORE_LIB      := $(BUILD)/host/libpcw_core.a
CORE_SO       := $(BUILD)/host/libpcw_core.so
FFI_SRC       := $(wildcard firmware/ffi/*.c)
FFI_OBJ       := $(patsubst firmware/ffi/%.c,$(CORE_OBJDIR)/ffi/%.o,$(FFI_SRC))
CORE_TEST_SRC := $(sort $(wildcard tests/c/core/test_*.c))
CORE_TEST_BIN := $(patsubst tests/c/core/%.c,$(BUILD)/host/tests/core/%,$(CORE_TEST_SRC))
CORE_TEST_LIBS := -lcmocka -lm

CORE_SAN_FLAGS := -fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer
CORE_SAN_DIR  := $(BUILD)/host-san
CORE_SAN_OBJ  := $(patsubst firmware/core/src/%.c,$(CORE_SAN_DIR)/core/%.o,$(CORE_SRC))
CORE_SAN_BIN  := $(patsubst tests/c/core/%.c,$(CORE_SAN_DIR)/tests/core/%,$(CORE_TEST_SRC))

CORE_PUR_DIR  := $(BUILD)/host/core-purity
CORE_PUR_OBJ  := $(patsubst firmware/core/src/%.c,$(CORE_PUR_DIR)/%.o,$(CORE_SRC))
CORE_PUR_FLAGS := $(CWARN) -O2 -Wvla -Wstack-usage=1536 -fstack-usage -fcallgraph-info=su
# Undefined symbols a core object must not reference: heap, stdio, process control.
CORE_FORBIDDEN_RE := ^(malloc|calloc|realloc|free|alloca|__builtin_alloca|_sbrk|sbrk|brk|aligned_alloc|posix_memalign|memalign|valloc|printf|fprintf|sprintf|snprintf|vprintf|vfprintf|vsprintf|vsnprintf|puts|fputs|putchar|fputc|putc|fwrite|fopen|fclose|perror|exit|abort|_exit|__printf_chk|__fprintf_chk|__sprintf_chk|__snprintf_chk|__vsnprintf_chk)$$

BENCH_CORE    := $(BUILD)/host/bench_core

.PHONY: core test-core test-core-sanitize test-core-purity core-purity-selftest
ALL_TARGETS += $(CORE_LIB) $(CORE_SO) $(BENCH_CORE)
TEST_STEPS  += test-core test-core-sanitize test-core-purity
BENCH_DEPS  += $(BENCH_CORE)
test-python: $(CORE_SO)

core: $(CORE_LIB) $(CORE_SO)

$(CORE_OBJDIR)/%.o: firmware/core/src/%.c
	@mkdir -p $(@D)
	$(HOSTCC) $(HOST_CFLAGS) $(CORE_INC) -MMD -MP -c $< -o $@

$(CORE_OBJDIR)/ffi/%.o: firmware/ffi/%.c
	@mkdir -p $(@D)
	$(HOSTCC) $(HOST_CFLAGS) $(CORE_INC) -Ifirmware/ffi -MMD -MP -c $< -o $@

$(CORE_LIB): $(CORE_OBJ)
	@mkdir -p $(@D)
	@rm -f $@
	ar rcs $@ $^

$(CORE_SO): $(CORE_OBJ) $(FFI_OBJ)
	@mkdir -p $(@D)
	$(HOSTCC) -shared -o $@ $^ -lm

$(BUILD)/host/tests/core/%: tests/c/core/%.c tests/c/core/core_test_util.h $(CORE_LIB) $(CORE_HDR)
	@mkdir -p $(@D)
	$(HOSTCC) $(HOST_CFLAGS) -Wno-conversion -Wno-double-promotion $(CORE_INC) -Itests/c/core $< $(CORE_LIB) $(CORE_TEST_LIBS) -o $@

test-core: $(CORE_TEST_BIN)
	@set -e; for t in $(CORE_TEST_BIN); do echo "--- $$t"; $$t; done
	@echo "test-core: $(words $(CORE_TEST_BIN)) test binaries passed"

# Sanitizer build: separate objects, -O1 so UBSan sees through less inlining.
$(CORE_SAN_DIR)/core/%.o: firmware/core/src/%.c
	@mkdir -p $(@D)
	$(HOSTCC) $(CWARN) -O1 -g $(CORE_SAN_FLAGS) $(CORE_INC) -MMD -MP -c $< -o $@

$(CORE_SAN_DIR)/tests/core/%: tests/c/core/%.c tests/c/core/core_test_util.h $(CORE_SAN_OBJ) $(CORE_HDR)
	@mkdir -p $(@D)
	$(HOSTCC) $(CWARN) -Wno-conversion -Wno-double-promotion -O1 -g $(CORE_SAN_FLAGS) $(CORE_INC) -Itests/c/core $< $(CORE_SAN_OBJ) $(CORE_TEST_LIBS) -o $@

test-core-sanitize: $(CORE_SAN_BIN)
	@set -e; for t in $(CORE_SAN_BIN); do echo "--- $$t"; ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 $$t; done
	@echo "test-core-sanitize: $(words $(CORE_SAN_BIN)) test binaries passed under ASan+UBSan"

$(CORE_PUR_DIR)/%.o: firmware/core/src/%.c
	@mkdir -p $(@D)
	$(HOSTCC) $(CORE_PUR_FLAGS) $(CORE_INC) -c $< -o $@

test-core-purity: $(CORE_PUR_OBJ)
	@bad=$$(for o in $(CORE_PUR_OBJ); do nm -u $$o | awk -v o=$$o '{print o": "$$NF}'; done | grep -E ': $(patsubst ^%,%,$(CORE_FORBIDDEN_RE))' || true); \
	  if [ -n "$$bad" ]; then echo "FAIL: forbidden symbols referenced by core objects:"; echo "$$bad"; exit 1; fi; \
	  echo "purity: no heap/stdio/exit symbol referenced by $(words $(CORE_PUR_OBJ)) core objects"
	@python3 tests/c/core/check_purity.py --includes $(CORE_SRC) $(CORE_HDR)
	@python3 tests/c/core/check_purity.py --callgraph $(CORE_PUR_OBJ:.o=.ci)
	@echo "purity: -Wvla and -Wstack-usage=1536 clean (build flags)"
	@$(MAKE) --no-print-directory core-purity-selftest

# The guardrails must fail on injected violations (tests/c/core/purity_fixtures).
CORE_PUR_FIX := tests/c/core/purity_fixtures
core-purity-selftest:
	@mkdir -p $(CORE_PUR_DIR)/selftest
	@$(HOSTCC) -std=c11 -O2 -c $(CORE_PUR_FIX)/bad_heap.c -o $(CORE_PUR_DIR)/selftest/bad_heap.o
	@nm -u $(CORE_PUR_DIR)/selftest/bad_heap.o | awk '{print ": "$$NF}' | grep -qE ': $(patsubst ^%,%,$(CORE_FORBIDDEN_RE))' \
	  || { echo "FAIL: purity self-test: malloc/printf not detected"; exit 1; }
	@! python3 tests/c/core/check_purity.py --includes $(CORE_PUR_FIX)/bad_heap.c >/dev/null \
	  || { echo "FAIL: purity self-test: <stdlib.h> include not detected"; exit 1; }
	@$(HOSTCC) -std=c11 -O0 -fcallgraph-info=su -c $(CORE_PUR_FIX)/bad_recursion.c -o $(CORE_PUR_DIR)/selftest/bad_recursion.o
	@! python3 tests/c/core/check_purity.py --callgraph $(CORE_PUR_DIR)/selftest/bad_recursion.ci >/dev/null \
	  || { echo "FAIL: purity self-test: recursion not detected"; exit 1; }
	@! $(HOSTCC) $(CORE_PUR_FLAGS) -c $(CORE_PUR_FIX)/bad_vla.c -o $(CORE_PUR_DIR)/selftest/bad_vla.o 2>/dev/null \
	  || { echo "FAIL: purity self-test: VLA not rejected"; exit 1; }
	@echo "purity self-test: heap/stdio symbols, foreign includes, recursion and VLAs are all caught"

# Benchmark: the core objects at -O2, no sanitizer.
$(BENCH_CORE): bench/bench_core.c $(CORE_LIB)
	@mkdir -p $(@D)
	$(HOSTCC) $(HOST_CFLAGS) $(CORE_INC) $< $(CORE_LIB) -lm -o $@

-include $(CORE_OBJ:.o=.d) $(FFI_OBJ:.o=.d) $(CORE_SAN_OBJ:.o=.d)
