/* semihost.c - see semihost.h. */
#include "semihost.h"

#include <math.h>

static uint32_t sh_call(uint32_t op, const void *arg)
{
    register uint32_t r0 __asm__("r0") = op;
    register const void *r1 __asm__("r1") = arg;
    __asm__ volatile("bkpt 0xab" : "+r"(r0) : "r"(r1) : "memory");
    return r0;
}

void sh_puts(const char *s)
{
    (void)sh_call(0x04u, s);
}

void sh_put_u32(uint32_t v)
{
    char buf[11];
    int n = 10;
    buf[n] = '\0';
    do {
        buf[--n] = (char)('0' + (v % 10u));
        v /= 10u;
    } while (v != 0u && n > 0);
    sh_puts(&buf[n]);
}

void sh_put_i32(int32_t v)
{
    if (v < 0) {
        sh_puts("-");
        sh_put_u32((uint32_t)(-(v + 1)) + 1u);
    } else {
        sh_put_u32((uint32_t)v);
    }
}

void sh_put_f32(float v)
{
    if (isnan(v)) {
        sh_puts("nan");
        return;
    }
    if (isinf(v)) {
        sh_puts(v < 0.0f ? "-inf" : "inf");
        return;
    }
    char buf[20];
    int n = 0;
    if (v < 0.0f) {
        buf[n++] = '-';
        v = -v;
    }
    int32_t e = 0;
    if (v != 0.0f) {
        while (v >= 10.0f) {
            v /= 10.0f;
            ++e;
        }
        while (v < 1.0f) {
            v *= 10.0f;
            --e;
        }
    }
    uint32_t m = (uint32_t)(v * 100000.0f + 0.5f); /* 6 digits: d.ddddd */
    if (m >= 1000000u) {
        m /= 10u;
        ++e;
    }
    buf[n++] = (char)('0' + m / 100000u);
    buf[n++] = '.';
    for (uint32_t d = 10000u; d > 0u; d /= 10u) {
        buf[n++] = (char)('0' + (m / d) % 10u);
    }
    buf[n++] = 'e';
    buf[n] = '\0';
    sh_puts(buf);
    sh_put_i32(e);
}

void sh_exit(int code)
{
    const uint32_t blk[2] = {0x20026u, (uint32_t)code}; /* ADP_Stopped_ApplicationExit */
    (void)sh_call(0x20u, blk);
    for (;;) {
    }
}
