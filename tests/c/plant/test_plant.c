/* test_plant.c - the C plant's own contract (argument checks, physical invariants, drives, floor),
 * built with ASan + UBSan. Its agreement with the Python plant is tests/python/test_plant_c.py. */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#include <cmocka.h>

#include "pcw_plant.h"

/* Table I (pcwsim.plant.PlantParams defaults), loads m_total g / 4, p from the patch formula. */
static pcw_plant_params_t table1(double mu)
{
    const double deg = 3.141592653589793 / 180.0;
    pcw_plant_params_t p = {
        .r = 0.055, .b = 0.020, .h = 0.219,
        .beta = {45.0 * deg, 135.0 * deg, 225.0 * deg, 315.0 * deg},
        .m_wheel = 0.65, .m_fork = 2.0, .m_base = 29.0,
        .f_o = 0.06, .mu_o = 0.4, .p_patch = 0.009226,
        .eps_slip = 1e-3, .eps_roll = 1e-2, .eps_turn = 1e-2, .slip_threshold = 1e-2,
        .dt = 2e-4, .max_iter = 16u, .tol = 1e-2,
    };
    for (int i = 0; i < 4; i++) {
        p.mu[i] = mu;
        p.q_load[i] = (0.65 + 2.0 + 29.0) * 9.81;
    }
    return p;
}

static uint64_t rng_state = 88172645463325252u;
static double urand(double lo, double hi)
{
    rng_state ^= rng_state << 13;
    rng_state ^= rng_state >> 7;
    rng_state ^= rng_state << 17;
    return lo + (hi - lo) * (double)(rng_state >> 11) * 0x1.0p-53;
}

static void test_plant_rejects_bad_arguments(void **state)
{
    (void)state;
    static pcw_plant_t p;
    pcw_plant_params_t prm = table1(0.6);
    assert_int_equal(pcw_plant_init(NULL, &prm), PCW_ERR_ARG);
    assert_int_equal(pcw_plant_init(&p, NULL), PCW_ERR_ARG);
    pcw_plant_params_t bad = prm;
    bad.dt = 0.0;
    assert_int_equal(pcw_plant_init(&p, &bad), PCW_ERR_RANGE);
    bad = prm;
    bad.max_iter = 0u;
    assert_int_equal(pcw_plant_init(&p, &bad), PCW_ERR_RANGE);
    bad = prm;
    bad.mu[2] = -0.1;
    assert_int_equal(pcw_plant_init(&p, &bad), PCW_ERR_RANGE);
    bad = prm;
    bad.h = NAN;
    assert_int_equal(pcw_plant_init(&p, &bad), PCW_ERR_NONFINITE);
    bad = prm;
    bad.load_tau = -0.01;
    assert_int_equal(pcw_plant_init(&p, &bad), PCW_ERR_RANGE);
    bad = prm;
    bad.load_transfer = 2u;
    assert_int_equal(pcw_plant_init(&p, &bad), PCW_ERR_RANGE);
    bad = prm;
    bad.tol = INFINITY;
    assert_int_equal(pcw_plant_init(&p, &bad), PCW_ERR_NONFINITE);
    assert_int_equal(pcw_plant_init(&p, &prm), PCW_OK);

    /* a refused call changes nothing */
    const double g[8] = {1.0, 0.5, 1.0, 0.5, 1.0, 0.5, 1.0, 0.5};
    assert_int_equal(pcw_plant_advance(&p, g, 10u), PCW_OK);
    static pcw_plant_t before;
    memcpy(&before, &p, sizeof p);
    double gbad[8] = {0};
    gbad[3] = NAN;
    assert_int_equal(pcw_plant_step(&p, gbad), PCW_ERR_NONFINITE);
    assert_int_equal(pcw_plant_step(&p, NULL), PCW_ERR_ARG);
    const double mu_bad[4] = {0.6, -1.0, 0.6, 0.6}, q[4] = {300.0, 300.0, 300.0, 300.0};
    assert_int_equal(pcw_plant_set_ground(&p, mu_bad, q), PCW_ERR_RANGE);
    const double nu_bad[PCW_PLANT_NU] = {NAN};
    const double z[4] = {0.0};
    assert_int_equal(pcw_plant_reset(&p, z, z, z, nu_bad, 0.0), PCW_ERR_NONFINITE);
    const pcw_plant_patch_t inverted = {1.0, 0.0, 0.0, 1.0, 0.1};
    assert_int_equal(pcw_plant_set_floor(&p, &inverted, 1u), PCW_ERR_RANGE);
    assert_int_equal(pcw_plant_set_floor(&p, &inverted, PCW_PLANT_MAX_PATCHES + 1u), PCW_ERR_ARG);
    assert_memory_equal(&p, &before, sizeof p);
    pcw_plant_truth_t tr;
    assert_int_equal(pcw_plant_truth(&p, NULL), PCW_ERR_ARG);
    assert_int_equal(pcw_plant_truth(&p, &tr), PCW_OK);
}

/* Torques re-drawn every 2 ms far beyond the friction limits: dissipation never decreases, the
 * energy account closes, and the contact force stays within 1 / (1 - tol) of the friction
 * circle once the IRLS has converged (a step's force uses the weights of its last iterate,
 * which moved by less than tol). max_iter = 64 here: with the default 16 about 9 % of these
 * steps stop unconverged and the force overshoots the circle by up to 5 % (the same in the
 * Python plant). */
static void test_plant_stick_slip_invariants(void **state)
{
    (void)state;
    static pcw_plant_t p;
    pcw_plant_params_t prm = table1(0.3);
    prm.max_iter = 64u;
    assert_int_equal(pcw_plant_init(&p, &prm), PCW_OK);
    const double e0 = pcw_plant_energy(&p);
    double g[8] = {0};
    double wd = 0.0, max_ratio = 0.0;
    for (int k = 0; k < 5000; k++) {
        if (k % 10 == 0) {
            for (int j = 0; j < 8; j++) {
                g[j] = (j % 2 == 0) ? urand(-12.0, 12.0) : urand(-4.0, 4.0);
            }
        }
        assert_int_equal(pcw_plant_step(&p, g), PCW_OK);
        assert_true(p.work_diss >= wd);
        wd = p.work_diss;
        pcw_plant_truth_t tr;
        assert_int_equal(pcw_plant_truth(&p, &tr), PCW_OK);
        for (int i = 0; i < 4; i++) {
            max_ratio = fmax(max_ratio, tr.friction_ratio[i]);
        }
    }
    assert_true(max_ratio <= 1.0 / (1.0 - prm.tol));
    assert_true(max_ratio > 0.9); /* the torques really were beyond the limits */
    const double e1 = pcw_plant_energy(&p);
    const double bal = (e1 - e0) - (p.work_motor - p.work_diss);
    assert_true(fabs(bal) <= 1e-3 * (fabs(p.work_motor) + p.work_diss));
    assert_true(p.t > 0.999 && p.t < 1.001);
}

static void test_plant_frictionless_coasting_conserves_energy(void **state)
{
    (void)state;
    static pcw_plant_t p;
    pcw_plant_params_t prm = table1(0.0);
    prm.f_o = 0.0;
    prm.mu_o = 0.0;
    assert_int_equal(pcw_plant_init(&p, &prm), PCW_OK);
    const double pose[3] = {0.0, 0.0, 0.0}, phi[4] = {0.3, -0.2, 0.1, 0.5}, rho[4] = {0};
    const double nu[PCW_PLANT_NU] = {0.5, -0.2, 0.8, 1.0, -2.0, 0.5, 0.0, 3.0, 1.0, -4.0, 2.0};
    assert_int_equal(pcw_plant_reset(&p, pose, phi, rho, nu, 0.0), PCW_OK);
    const double e0 = pcw_plant_energy(&p);
    const double g[8] = {0};
    assert_int_equal(pcw_plant_advance(&p, g, 10000u), PCW_OK);
    assert_true(fabs(pcw_plant_energy(&p) - e0) < 1e-3 * e0);
}

static void test_drives_saturation_watchdog_fault_encoders(void **state)
{
    (void)state;
    static pcw_plant_t p;
    pcw_plant_params_t prm = table1(0.6);
    assert_int_equal(pcw_plant_init(&p, &prm), PCW_OK);
    pcw_drives_cfg_t cfg = {.roll_limit = 20.0, .steer_limit = 10.0, .timeout_s = 0.010,
                            .angle_res = 1e-4, .vel_res = 2e-3, .angle_range = 3.2767,
                            .vel_range = 65.534, .seed = 7u};
    pcw_drives_t d;
    pcw_drives_cfg_t bad = cfg;
    bad.timeout_s = 0.0;
    assert_int_equal(pcw_drives_init(&d, &bad), PCW_ERR_RANGE);
    assert_int_equal(pcw_drives_init(&d, &cfg), PCW_OK);
    double out[8];
    pcw_drives_torque(&d, p.t, out);
    for (int j = 0; j < 8; j++) {
        assert_true(out[j] == 0.0); /* disabled before the first command */
    }
    const double g[8] = {25.0, -12.0, 1.0, 2.0, -30.0, 3.0, 4.0, 11.0};
    double gn[8];
    memcpy(gn, g, sizeof gn);
    gn[5] = INFINITY;
    assert_int_equal(pcw_drives_command(&d, &p, gn, 0xFu), PCW_ERR_NONFINITE);
    assert_int_equal(d.n_saturated, 0u);
    assert_int_equal(pcw_drives_command(&d, &p, g, 0x5u), PCW_OK); /* wheels 1 and 3 */
    assert_int_equal(d.n_saturated, 3u);
    pcw_drives_torque(&d, p.t, out);
    assert_true(out[0] == 20.0 && out[1] == -10.0 && out[4] == -20.0 && out[5] == 3.0);
    assert_true(out[2] == 0.0 && out[7] == 0.0);
    assert_int_equal(pcw_drives_advance(&d, &p, 25u), PCW_OK); /* 5 ms */
    pcw_drives_meas_t m;
    assert_int_equal(pcw_drives_measure(&d, &p, &m), PCW_OK);
    assert_int_equal(m.status[0], PCW_DRIVE_STATUS_OK);
    assert_int_equal(m.status[1], PCW_DRIVE_STATUS_DISABLED);
    for (int i = 0; i < 4; i++) {
        assert_true(fabs(m.roll_vel[i] / 2e-3 - rint(m.roll_vel[i] / 2e-3)) < 1e-9);
        assert_true(fabs(m.steer_angle[i] - p.phi[i]) <= 0.5e-4 + 1e-12);
    }
    assert_int_equal(pcw_drives_advance(&d, &p, 30u), PCW_OK); /* 11 ms since the command */
    pcw_drives_torque(&d, p.t, out);
    assert_true(out[0] == 0.0 && out[5] == 0.0);
    assert_int_equal(pcw_drives_measure(&d, &p, &m), PCW_OK);
    assert_int_equal(m.status[0], PCW_DRIVE_STATUS_DISABLED);
    assert_int_equal(pcw_drives_command(&d, &p, g, 0xFu), PCW_OK);
    d.fault[2] = 1u;
    pcw_drives_torque(&d, p.t, out);
    assert_true(out[4] == 0.0 && out[5] == 0.0 && out[6] == 4.0);
    assert_int_equal(pcw_drives_measure(&d, &p, &m), PCW_OK);
    assert_int_equal(m.status[2], PCW_DRIVE_STATUS_FAULT);
}

static void test_drives_noise_is_standard_normal_and_seeded(void **state)
{
    (void)state;
    pcw_drives_cfg_t cfg = {.roll_limit = 20.0, .steer_limit = 10.0, .timeout_s = 0.010,
                            .angle_res = 1e-4, .vel_res = 2e-3, .angle_range = 3.2767,
                            .vel_range = 65.534, .seed = 123u};
    pcw_drives_t a, b;
    assert_int_equal(pcw_drives_init(&a, &cfg), PCW_OK);
    assert_int_equal(pcw_drives_init(&b, &cfg), PCW_OK);
    const int n = 200000;
    double s = 0.0, s2 = 0.0, s4 = 0.0;
    for (int k = 0; k < n; k++) {
        const double x = pcw_drives_normal(&a);
        assert_true(x == pcw_drives_normal(&b));
        s += x;
        s2 += x * x;
        s4 += x * x * x * x;
    }
    const double mean = s / n, var = s2 / n - mean * mean;
    assert_true(fabs(mean) < 5.0 / sqrt((double)n));
    assert_true(fabs(var - 1.0) < 5.0 * sqrt(2.0 / n));
    assert_true(fabs(s4 / n - 3.0) < 0.1); /* kurtosis of a normal */
    cfg.seed = 124u;
    assert_int_equal(pcw_drives_init(&b, &cfg), PCW_OK);
    assert_true(pcw_drives_normal(&a) != pcw_drives_normal(&b));
}

/* A robot rolling along +x onto a low-friction strip: each wheel switches when its own contact
 * point enters, and back to the base mu behind it. */
static void test_floor_patch_switches_each_wheel_at_its_contact_point(void **state)
{
    (void)state;
    static pcw_plant_t p;
    pcw_plant_params_t prm = table1(0.6);
    prm.f_o = 0.0;
    prm.mu_o = 0.0;
    assert_int_equal(pcw_plant_init(&p, &prm), PCW_OK);
    /* rolling at 1 m/s in x, wheels pointing along x: phi_i = beta_i */
    const double pose[3] = {0.0, 0.0, 0.0}, rho[4] = {0};
    double phi[4], nu[PCW_PLANT_NU] = {1.0};
    for (int i = 0; i < 4; i++) {
        phi[i] = prm.beta[i];
        nu[7 + i] = 1.0 / prm.r;
    }
    assert_int_equal(pcw_plant_reset(&p, pose, phi, rho, nu, 0.0), PCW_OK);
    const pcw_plant_patch_t strip = {0.3, -1.0, 0.4, 1.0, 0.05};
    assert_int_equal(pcw_plant_set_floor(&p, &strip, 1u), PCW_OK);
    const double g[8] = {0};
    int seen[4] = {0};
    for (int k = 0; k < 5000; k++) {
        assert_int_equal(pcw_plant_step(&p, g), PCW_OK);
        for (int i = 0; i < 4; i++) {
            const double x = p.x + cos(p.th) * p.pwx[i] - sin(p.th) * p.pwy[i];
            /* mu is looked up at the start of the step: at the previous position */
            const double xprev = x - 1.0 * prm.dt * 1.5;
            if (x > 0.3 + 1e-3 && xprev < 0.4 - 1e-3 && p.mu[i] == 0.05) {
                seen[i] = 1;
            }
            if (x < 0.3 - 1e-3 || x > 0.4 + 1e-3) {
                assert_true(p.mu[i] == 0.6);
            }
        }
    }
    assert_true(p.x > 0.5);
    for (int i = 0; i < 4; i++) {
        assert_int_equal(seen[i], 1);
    }
}

/* Load transfer: the loads carry the weight, pushing forward unloads the front wheels, and
 * explicit loads stop it (the Python plant's behaviour, tests/python/test_plant_load_transfer.py
 * and test_plant_c.py check the numbers). */
static void test_plant_load_transfer(void **state)
{
    (void)state;
    static pcw_plant_t p;
    pcw_plant_params_t prm = table1(0.6);
    prm.load_transfer = 1u;
    prm.z_base = 0.157;
    prm.z_fork = 0.08;
    prm.load_tau = 0.01;
    assert_int_equal(pcw_plant_init(&p, &prm), PCW_OK);
    /* every wheel rolling along +x (phi = beta): positive roll torques push it forward */
    double phi[4];
    for (int i = 0; i < 4; i++) {
        phi[i] = prm.beta[i];
    }
    const double z[PCW_PLANT_NU] = {0.0};
    assert_int_equal(pcw_plant_reset(&p, z, phi, z, z, 0.0), PCW_OK);
    const double push[8] = {3.0, 0.0, 3.0, 0.0, 3.0, 0.0, 3.0, 0.0};
    assert_int_equal(pcw_plant_advance(&p, push, 500u), PCW_OK);
    static pcw_plant_truth_t tr;
    assert_int_equal(pcw_plant_truth(&p, &tr), PCW_OK);
    assert_true(tr.twist[0] > 0.1);
    const double w = p.m_all * 9.81;
    double sum = 0.0;
    for (int i = 0; i < 4; i++) {
        sum += tr.wheel_load[i];
        if (cos(prm.beta[i]) > 0.0) { /* front (x > 0) */
            assert_true(tr.wheel_load[i] < prm.q_load[i] - 20.0);
        } else {
            assert_true(tr.wheel_load[i] > prm.q_load[i] + 20.0);
        }
    }
    assert_true(fabs(sum - w) < 1e-6 * w);
    /* explicit loads: they stay */
    const double mu[4] = {0.6, 0.6, 0.6, 0.6}, q[4] = {300.0, 320.0, 320.0, 300.0};
    assert_int_equal(pcw_plant_set_ground(&p, mu, q), PCW_OK);
    assert_int_equal(pcw_plant_advance(&p, push, 100u), PCW_OK);
    assert_int_equal(pcw_plant_truth(&p, &tr), PCW_OK);
    for (int i = 0; i < 4; i++) {
        assert_true(tr.wheel_load[i] == q[i]);
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_plant_rejects_bad_arguments),
        cmocka_unit_test(test_plant_load_transfer),
        cmocka_unit_test(test_plant_stick_slip_invariants),
        cmocka_unit_test(test_plant_frictionless_coasting_conserves_energy),
        cmocka_unit_test(test_drives_saturation_watchdog_fault_encoders),
        cmocka_unit_test(test_drives_noise_is_standard_normal_and_seeded),
        cmocka_unit_test(test_floor_patch_switches_each_wheel_at_its_contact_point),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
