/* bench_core.c - host time of one full control step of the C core (odometry, dynamics,
 * compensation, operational-space law, MIFDC distribution with the torque-limit redistribution).
 *
 * Usage: bench_core [steps_per_batch [batches]]   (defaults 2000 x 25)
 * Prints one JSON object on stdout: {"c_step_ns": median over batches of ns per step, ...}.
 * The inputs move along the paper's trajectory (2 m x, 1 m y) with kinematically consistent joint
 * rates, so every branch a real step takes (smooth signs, redistribution) is exercised. */
#define _POSIX_C_SOURCE 199309L

#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "pcw/pcw_ctrl.h"
#include "pcw/pcw_traj.h"

#define MAX_BATCHES 200

static double now_ns(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec * 1e9 + (double)ts.tv_nsec;
}

static int cmp(const void *a, const void *b)
{
    const double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

int main(int argc, char **argv)
{
    const long steps = argc > 1 ? strtol(argv[1], NULL, 10) : 2000;
    long batches = argc > 2 ? strtol(argv[2], NULL, 10) : 25;
    if (steps <= 0 || batches <= 0) {
        fprintf(stderr, "usage: %s [steps_per_batch [batches]]\n", argv[0]);
        return 2;
    }
    if (batches > MAX_BATCHES) {
        batches = MAX_BATCHES;
    }
    pcw_params_t p;
    pcw_params_default(&p);
    const char *why = NULL;
    if (pcw_params_validate(&p, &why) != PCW_OK) {
        fprintf(stderr, "invalid parameters: %s\n", why);
        return 1;
    }
    /* a trajectory sampled once: the per-step inputs (not part of the timed work) */
    enum { N_SAMPLES = 1500 }; /* 3 s at the 2 ms control period */
    static pcw_ctrl_joints_t js[N_SAMPLES];
    static pcw_ctrl_ref_t ref[N_SAMPLES];
    pcw_traj_t tr;
    const pcw_vec3_t a = {{0, 0, 0}}, b = {{2, 1, 0}};
    pcw_traj_init(&tr, &a, &b, 3.0f);
    float phi[4] = {0.7853982f, -0.7853982f, -2.3561945f, 2.3561945f}; /* aligned with +x + y */
    for (int i = 0; i < N_SAMPLES; i++) {
        const float t = 0.002f * (float)i;
        pcw_traj_eval(&tr, t, &ref[i].x, &ref[i].xd, &ref[i].xdd);
        pcw_kin_t k;
        pcw_kin_update(&k, &p, phi);
        float qd[8];
        pcw_kin_joint_rates(&k, &ref[i].xd, qd, NULL); /* theta = 0: world = base */
        for (int w = 0; w < 4; w++) {
            js[i].q[2 * w] = 0.0f;
            js[i].q[2 * w + 1] = phi[w];
            phi[w] += qd[2 * w + 1] * 0.002f;
        }
        memcpy(js[i].qd, qd, sizeof(qd));
    }
    const pcw_ctrl_mode_t mode = {PCW_DIST_SCHEME_MIFDC, true, true};
    pcw_ctrl_state_t s;
    pcw_ctrl_out_t out;
    pcw_ctrl_init(&s);
    volatile float sink = 0.0f;
    double per[MAX_BATCHES];
    unsigned long limited_steps = 0;
    for (long bi = 0; bi < batches; bi++) {
        const double t0 = now_ns();
        for (long n = 0; n < steps; n++) {
            const int i = (int)(n % N_SAMPLES);
            if (i == 0) {
                /* the inputs replay the move: restart odometry with them (negligible cost) */
                pcw_ctrl_set_pose(&s, &ref[0].x);
            }
            if (pcw_ctrl_step(&s, &p, &js[i], &ref[i], &mode, 0.002f, &out) != PCW_OK) {
                fprintf(stderr, "pcw_ctrl_step failed\n");
                return 1;
            }
            sink += out.gamma[0];
            limited_steps += out.limited != 0u;
        }
        per[bi] = (now_ns() - t0) / (double)steps;
    }
    qsort(per, (size_t)batches, sizeof(double), cmp);
    printf("{\"c_step_ns\": %.1f, \"c_step_ns_min\": %.1f, \"c_step_ns_max\": %.1f, \"c_steps\": %ld, "
           "\"c_limited_fraction\": %.3f, \"c_sink\": %.3g}\n",
           per[batches / 2], per[0], per[batches - 1], steps * batches,
           (double)limited_steps / (double)(steps * batches), (double)sink);
    return 0;
}
