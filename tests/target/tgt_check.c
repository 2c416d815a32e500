/* tgt_check.c - see tgt_check.h. */
#include "tgt_check.h"

#include <math.h>
#include <stdint.h>

#include "semihost.h"

#define TGT_MAX_REPORTS 30u

static uint32_t s_checks;
static uint32_t s_failed;

static void fail_head(const char *what)
{
    ++s_failed;
    if (s_failed <= TGT_MAX_REPORTS) {
        sh_puts("FAIL ");
        sh_puts(what);
    }
}

void tgt_check_near(const char *what, float got, float want, float tol)
{
    ++s_checks;
    if (!(fabsf(got - want) <= tol)) { /* also catches NaN */
        fail_head(what);
        if (s_failed <= TGT_MAX_REPORTS) {
            sh_puts(": got ");
            sh_put_f32(got);
            sh_puts(" want ");
            sh_put_f32(want);
            sh_puts(" tol ");
            sh_put_f32(tol);
            sh_puts("\n");
        }
    }
}

void tgt_check_true(const char *what, bool ok)
{
    ++s_checks;
    if (!ok) {
        fail_head(what);
        if (s_failed <= TGT_MAX_REPORTS) {
            sh_puts("\n");
        }
    }
}

void tgt_check_status(const char *what, pcw_status_t rc)
{
    ++s_checks;
    if (rc != PCW_OK) {
        fail_head(what);
        if (s_failed <= TGT_MAX_REPORTS) {
            sh_puts(": ");
            sh_puts(pcw_status_str(rc));
            sh_puts("\n");
        }
    }
}

int tgt_check_summary(const char *name)
{
    sh_puts(name);
    sh_puts(": ");
    sh_put_u32(s_checks);
    sh_puts(" checks, ");
    sh_put_u32(s_failed);
    sh_puts(" failed\n");
    return s_failed > 99u ? 99 : (int)s_failed;
}
