/*
 * test_app_param.c - the parameter service over CAN: COUNT, GET, DESCRIBE, SET only in IDLE,
 * invalid values refused with nothing changed, whole-set validation, valid sets applied.
 */
#include <math.h>
#include <string.h>

#include "app_test_util.h"

static int setup(void **state)
{
    tu_fx_t *fx = tu_new(NULL);
    fx->plant_on = true;
    fx->hb_on = true;
    tu_cycles(fx, 3);
    *state = fx;
    return 0;
}

static int teardown(void **state)
{
    tu_free(*state);
    return 0;
}

/* One request over CAN; returns the response (asserting exactly one arrived and echoes). The
 * host keeps the DBC's minimum gap between requests (control cycles run meanwhile). */
static struct pcw_can_ctrl_param_response_t request(tu_fx_t *fx, uint8_t op, uint8_t field,
                                                    uint8_t index, float value)
{
    tu_param_gap(fx);
    const uint32_t n0 = fx->param_resp_count;
    tu_param(fx, op, field, index, value);
    tu_step(fx);
    assert_int_equal(fx->param_resp_count, n0 + 1u);
    assert_int_equal(fx->param_resp.op, op);
    assert_int_equal(fx->param_resp.index, index);
    assert_int_equal(fx->param_resp.field, field);
    return fx->param_resp;
}

static void snapshot(const tu_fx_t *fx, float *v)
{
    for (uint32_t i = 0; i < pcw_app_param_count(); i++) {
        assert_int_equal(pcw_app_param_get(&fx->app, i, &v[i]), PCW_APP_PARAM_OK);
    }
}

static void assert_unchanged(const tu_fx_t *fx, const float *v)
{
    float now[256];
    snapshot(fx, now);
    for (uint32_t i = 0; i < pcw_app_param_count(); i++) {
        if (!(now[i] == v[i])) {
            fail_msg("parameter %s changed: %g -> %g", pcw_app_param_name(i), v[i], now[i]);
        }
    }
}

static void test_app_param_count_and_names(void **state)
{
    tu_fx_t *fx = *state;
    const uint32_t n = pcw_app_param_count();
    assert_int_equal(n, pcw_params_count() + 14u);
    assert_true(n <= 256u); /* Index is 8 bits */
    const struct pcw_can_ctrl_param_response_t r = request(fx, PCW_APP_PARAM_OP_COUNT, 0, 0, 0.0f);
    assert_int_equal(r.result, PCW_APP_PARAM_OK);
    assert_true(r.value == (float)n);
    for (uint32_t i = 0; i < n; i++) {
        assert_non_null(pcw_app_param_name(i));
        assert_non_null(pcw_app_param_unit(i));
        for (uint32_t j = 0; j < i; j++) {
            assert_true(strcmp(pcw_app_param_name(i), pcw_app_param_name(j)) != 0);
        }
    }
    assert_null(pcw_app_param_name(n));
}

/* GET of every index equals the DESCRIBE default (nothing was changed), and lies in [min, max]. */
static void test_app_param_get_describe_defaults(void **state)
{
    tu_fx_t *fx = *state;
    for (uint32_t i = 0; i < pcw_app_param_count(); i++) {
        const float v = request(fx, PCW_APP_PARAM_OP_GET, 0, (uint8_t)i, 0.0f).value;
        assert_int_equal(fx->param_resp.result, PCW_APP_PARAM_OK);
        const float lo = request(fx, PCW_APP_PARAM_OP_DESCRIBE, 1, (uint8_t)i, 0.0f).value;
        const float hi = request(fx, PCW_APP_PARAM_OP_DESCRIBE, 2, (uint8_t)i, 0.0f).value;
        const float def = request(fx, PCW_APP_PARAM_OP_DESCRIBE, 3, (uint8_t)i, 0.0f).value;
        assert_int_equal(fx->param_resp.result, PCW_APP_PARAM_OK);
        if (!(v == def && lo <= v && v <= hi)) {
            fail_msg("%s: value %g default %g range [%g, %g]", pcw_app_param_name(i), v, def, lo,
                     hi);
        }
    }
    assert_int_equal(tu_counters(fx).rx_rejects, 0);
    /* DESCRIBE of VALUE is not a descriptor field. */
    assert_int_equal(request(fx, PCW_APP_PARAM_OP_DESCRIBE, 0, 0, 0.0f).result,
                     PCW_APP_PARAM_BAD_OP);
}

static void test_app_param_set_valid_applied(void **state)
{
    tu_fx_t *fx = *state;
    const uint32_t i_mu = tu_param_index("mu");
    struct pcw_can_ctrl_param_response_t r = request(fx, PCW_APP_PARAM_OP_SET, 0, (uint8_t)i_mu, 0.5f);
    assert_int_equal(r.result, PCW_APP_PARAM_OK);
    assert_true(r.value == 0.5f);
    pcw_params_t p;
    pcw_app_get_params(&fx->app, &p);
    assert_true(p.mu == 0.5f);
    /* An application entry: the host timeout, in ms. */
    const uint32_t i_to = tu_param_index("app_host_timeout");
    r = request(fx, PCW_APP_PARAM_OP_SET, 0, (uint8_t)i_to, 400.0f);
    assert_int_equal(r.result, PCW_APP_PARAM_OK);
    pcw_app_cfg_t cfg;
    pcw_app_get_cfg(&fx->app, &cfg);
    assert_int_equal(cfg.host_timeout_us, 400000u);
    assert_int_equal(tu_counters(fx).rx_rejects, 0);
}

static void test_app_param_set_outside_idle_refused(void **state)
{
    tu_fx_t *fx = *state;
    tu_command(fx, PCW_APP_CMD_ENABLE, 1, 1, 1);
    tu_cycle(fx);
    assert_int_equal(tu_state(fx), PCW_APP_STATE_ENABLED);
    float v[256];
    snapshot(fx, v);
    const pcw_app_counters_t before = tu_counters(fx);
    const struct pcw_can_ctrl_param_response_t r =
        request(fx, PCW_APP_PARAM_OP_SET, 0, (uint8_t)tu_param_index("mu"), 0.5f);
    assert_int_equal(r.result, PCW_APP_PARAM_REJECTED_STATE);
    assert_true(r.value == 0.6f); /* echoes the value in force */
    assert_unchanged(fx, v);
    assert_int_equal(tu_counters(fx).rejects[PCW_APP_REJ_NOT_ALLOWED],
                     before.rejects[PCW_APP_REJ_NOT_ALLOWED] + 1u);
    assert_int_equal(tu_state(fx), PCW_APP_STATE_ENABLED);
    /* GET is fine in any state. */
    assert_int_equal(request(fx, PCW_APP_PARAM_OP_GET, 0, 0, 0.0f).result, PCW_APP_PARAM_OK);
    /* In FAULT too: refused. */
    tu_command(fx, PCW_APP_CMD_ESTOP, 0, 0, 0);
    tu_step(fx);
    assert_int_equal(request(fx, PCW_APP_PARAM_OP_SET, 0, (uint8_t)tu_param_index("mu"), 0.5f).result,
                     PCW_APP_PARAM_REJECTED_STATE);
    assert_unchanged(fx, v);
}

/* Every index at one past each end of its range (panda-style sweep): BAD_VALUE, nothing changed;
 * at the limits themselves, the value alone is acceptable (OK or INVALID_SET by a cross rule). */
static void test_app_param_range_sweep(void **state)
{
    tu_fx_t *fx = *state;
    float v[256];
    snapshot(fx, v);
    for (uint32_t i = 0; i < pcw_app_param_count(); i++) {
        float lo;
        float hi;
        assert_int_equal(pcw_app_param_describe(i, PCW_APP_PARAM_FIELD_MIN, &lo), PCW_APP_PARAM_OK);
        assert_int_equal(pcw_app_param_describe(i, PCW_APP_PARAM_FIELD_MAX, &hi), PCW_APP_PARAM_OK);
        const float below = lo - fmaxf(fabsf(lo) * 0.01f, 1.0f);
        const float above = hi + fmaxf(fabsf(hi) * 0.01f, 1.0f);
        assert_int_equal(request(fx, PCW_APP_PARAM_OP_SET, 0, (uint8_t)i, below).result,
                         PCW_APP_PARAM_BAD_VALUE);
        assert_int_equal(request(fx, PCW_APP_PARAM_OP_SET, 0, (uint8_t)i, above).result,
                         PCW_APP_PARAM_BAD_VALUE);
        assert_unchanged(fx, v);
    }
    assert_int_equal(tu_counters(fx).rejects[PCW_APP_REJ_OUT_OF_RANGE],
                     2u * pcw_app_param_count());
}

static void test_app_param_non_integral_refused(void **state)
{
    tu_fx_t *fx = *state;
    float v[256];
    snapshot(fx, v);
    assert_int_equal(
        request(fx, PCW_APP_PARAM_OP_SET, 0, (uint8_t)tu_param_index("app_drive_timeout"), 2.5f).result,
        PCW_APP_PARAM_BAD_VALUE);
    assert_unchanged(fx, v);
}

/* Values fine alone, invalid together: the copy fails validation and nothing is committed. */
static void test_app_param_whole_set_validation(void **state)
{
    tu_fx_t *fx = *state;
    float v[256];
    snapshot(fx, v);
    /* stop_decel 1.0 m/s^2 needs plan_margin * mu * g >= 1: mu = 0.1 gives 0.78. */
    assert_int_equal(request(fx, PCW_APP_PARAM_OP_SET, 0, (uint8_t)tu_param_index("mu"), 0.1f).result,
                     PCW_APP_PARAM_INVALID_SET);
    assert_unchanged(fx, v);
    /* A 50 ms period with the 250 ms host timeout is fine... */
    assert_int_equal(
        request(fx, PCW_APP_PARAM_OP_SET, 0, (uint8_t)tu_param_index("app_control_period"), 50000.0f)
            .result,
        PCW_APP_PARAM_OK);
    snapshot(fx, v);
    /* ...but then 10 drive-timeout cycles would let a drive be silent for 500 ms. */
    assert_int_equal(
        request(fx, PCW_APP_PARAM_OP_SET, 0, (uint8_t)tu_param_index("app_drive_timeout"), 10.0f).result,
        PCW_APP_PARAM_INVALID_SET);
    assert_int_equal(tu_info(fx).refusal, PCW_APP_REFUSE_DRIVE_TIMEOUT);
    assert_unchanged(fx, v);
    /* Lowering stop_decel first makes the low mu acceptable: order matters, never half-applied. */
    assert_int_equal(
        request(fx, PCW_APP_PARAM_OP_SET, 0, (uint8_t)tu_param_index("app_stop_decel"), 0.5f).result,
        PCW_APP_PARAM_OK);
    assert_int_equal(request(fx, PCW_APP_PARAM_OP_SET, 0, (uint8_t)tu_param_index("mu"), 0.1f).result,
                     PCW_APP_PARAM_OK);
}

/* A committed period change takes effect: CtrlInfo reports it and ticks follow it. */
static void test_app_param_period_change_applies(void **state)
{
    tu_fx_t *fx = *state;
    assert_int_equal(
        request(fx, PCW_APP_PARAM_OP_SET, 0, (uint8_t)tu_param_index("app_control_period"), 4000.0f)
            .result,
        PCW_APP_PARAM_OK);
    const uint32_t t0 = tu_counters(fx).ticks;
    for (int i = 0; i < 100; i++) {
        tu_drive_states(fx);
        tu_step(fx);
        fx->now_us += 2000u;
    }
    const uint32_t dt = tu_counters(fx).ticks - t0;
    assert_true(dt >= 49u && dt <= 51u);
    tu_cycles(fx, 600);
    assert_int_equal(fx->info.control_period, 4000);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test_setup_teardown(test_app_param_count_and_names, setup, teardown),
        cmocka_unit_test_setup_teardown(test_app_param_get_describe_defaults, setup, teardown),
        cmocka_unit_test_setup_teardown(test_app_param_set_valid_applied, setup, teardown),
        cmocka_unit_test_setup_teardown(test_app_param_set_outside_idle_refused, setup, teardown),
        cmocka_unit_test_setup_teardown(test_app_param_range_sweep, setup, teardown),
        cmocka_unit_test_setup_teardown(test_app_param_non_integral_refused, setup, teardown),
        cmocka_unit_test_setup_teardown(test_app_param_whole_set_validation, setup, teardown),
        cmocka_unit_test_setup_teardown(test_app_param_period_change_applies, setup, teardown),
    };
    return cmocka_run_group_tests_name("app_param", tests, NULL, NULL);
}
