/* core_test_util.h - shared helpers of the core's cmocka tests (header-only, test code only).
 *
 * Tolerances (float32 core, quantities of order 1..100): identities that are exact in real
 * arithmetic are checked to TOL_ID relative to the scale of the operands; check values from
 * MATH.md to the digits printed there. */
#ifndef CORE_TEST_UTIL_H
#define CORE_TEST_UTIL_H

#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <cmocka.h>

#include "pcw/pcw_ctrl.h"
#include "pcw/pcw_dist.h"
#include "pcw/pcw_dyn.h"
#include "pcw/pcw_ground.h"
#include "pcw/pcw_kin.h"
#include "pcw/pcw_mat.h"
#include "pcw/pcw_nonslip.h"
#include "pcw/pcw_params.h"
#include "pcw/pcw_traj.h"
#include "pcw/pcw_types.h"

#define TOL_ID 2e-5
#define PI_D 3.14159265358979323846
#define N_RANDOM 2000

/* Deterministic xorshift64* so failures reproduce. */
typedef struct {
    uint64_t s;
} rng_t;

static inline rng_t rng_seed(uint64_t seed)
{
    rng_t r = {seed ? seed : 0x9E3779B97F4A7C15ull};
    return r;
}

static inline double rng_uniform(rng_t *r, double lo, double hi)
{
    r->s ^= r->s >> 12;
    r->s ^= r->s << 25;
    r->s ^= r->s >> 27;
    const uint64_t x = r->s * 0x2545F4914F6CDD1Dull;
    return lo + (hi - lo) * ((double)(x >> 11) / 9007199254740992.0);
}

static inline void rng_phi(rng_t *r, float phi[4])
{
    for (int i = 0; i < 4; i++) {
        phi[i] = (float)rng_uniform(r, -PI_D, PI_D);
    }
}

static inline pcw_vec3_t rng_vec3(rng_t *r, double a, double b, double c)
{
    pcw_vec3_t v = {{(float)rng_uniform(r, -a, a), (float)rng_uniform(r, -b, b), (float)rng_uniform(r, -c, c)}};
    return v;
}

static inline pcw_params_t default_params(void)
{
    pcw_params_t p;
    pcw_params_default(&p);
    return p;
}

/* |a - b| <= tol * max(1, scale) with a message naming the quantity */
#define assert_near(a, b, tol, scale, what)                                                        \
    do {                                                                                           \
        const double a_ = (double)(a), b_ = (double)(b);                                           \
        const double lim_ = (double)(tol) * fmax(1.0, (double)(scale));                            \
        if (!(fabs(a_ - b_) <= lim_)) {                                                            \
            print_error("%s: %.9g vs %.9g (|diff| %.3g > %.3g)\n", what, a_, b_, fabs(a_ - b_), lim_); \
            fail();                                                                                \
        }                                                                                          \
    } while (0)

static inline double max_abs3(const pcw_vec3_t *v)
{
    return fmax(fabs((double)v->v[0]), fmax(fabs((double)v->v[1]), fabs((double)v->v[2])));
}

#endif /* CORE_TEST_UTIL_H */
