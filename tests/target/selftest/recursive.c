/*
 * recursive.c - must be rejected by firmware/ports/stm32f405/tools/stack_report.py: a recursive
 * call chain and a call through a function pointer (self-test of the stack check, never run).
 */
#include <stdint.h>

volatile uint32_t selftest_sink;

__attribute__((noinline)) static uint32_t walk(uint32_t n)
{
    return n < 2u ? n : walk(n - 1u) + walk(n - 2u); /* two calls: not turned into a loop */
}

static void (*volatile selftest_hook)(void);

int main(void)
{
    selftest_sink = walk(selftest_sink);
    if (selftest_hook != 0) {
        selftest_hook();
    }
    return 0;
}
