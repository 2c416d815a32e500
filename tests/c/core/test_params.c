/* test_params.c - defaults, derived numbers, whole-set validation, descriptor table. */
#include "core_test_util.h"

static void test_params_defaults_valid_and_table_i(void **state)
{
    (void)state;
    pcw_params_t p = default_params();
    const char *why = NULL;
    assert_int_equal(pcw_params_validate(&p, &why), PCW_OK);
    assert_near(pcw_params_wheel_load(&p), 310.49, 0.01, 1, "Q");
    assert_near(pcw_params_patch_radius(&p) * 1000.0f, 9.226, 0.001, 1, "patch radius mm");
    float tl[8];
    pcw_params_torque_limits(&p, tl);
    for (int i = 0; i < 4; i++) {
        assert_near(tl[2 * i], 10.25, 0.01, 1, "T_lim roll = mu Q r");
        assert_near(tl[2 * i + 1], 3.73, 0.01, 1, "T_lim steer = mu Q b");
    }
    p.tau_roll_max = 5.0f;
    p.tau_steer_max = 1.0f;
    pcw_params_torque_limits(&p, tl);
    assert_true(tl[0] == 5.0f && tl[1] == 1.0f); /* actuator limit wins when smaller */
    p = default_params();
    p.payload_mass = 200.0f;
    assert_near(pcw_params_wheel_load(&p), 310.49 + 50 * 9.81, 0.02, 1, "Q with payload");
}

static void test_params_descriptor_defaults_match_struct(void **state)
{
    (void)state;
    pcw_params_t p = default_params();
    const size_t n = pcw_params_count();
    assert_true(n * sizeof(float) == sizeof(pcw_params_t));
    for (size_t i = 0; i < n; i++) {
        pcw_param_desc_t d;
        float v;
        assert_int_equal(pcw_params_describe(i, &d), PCW_OK);
        assert_int_equal(pcw_params_get(&p, i, &v), PCW_OK);
        assert_true(d.name != NULL && d.unit != NULL && d.min <= d.max);
        assert_near(v, d.def, 1e-6, fabs(d.def), d.name);
        assert_true(v >= d.min && v <= d.max);
        size_t idx = 99;
        assert_int_equal(pcw_params_find(d.name, &idx), PCW_OK);
        assert_int_equal(idx, i); /* names unique */
    }
    pcw_param_desc_t d;
    assert_int_equal(pcw_params_describe(n, &d), PCW_ERR_ARG);
    size_t idx;
    assert_int_equal(pcw_params_find("no_such_param", &idx), PCW_ERR_ARG);
}

/* Every field, pushed out of its range (both sides), made NaN and inf: validate rejects it with a
 * reason naming the field, and set() refuses it leaving the struct untouched. */
static void test_params_validate_rejects_each_bad_field(void **state)
{
    (void)state;
    const size_t n = pcw_params_count();
    for (size_t i = 0; i < n; i++) {
        pcw_param_desc_t d;
        assert_int_equal(pcw_params_describe(i, &d), PCW_OK);
        const float span = fmaxf(d.max - d.min, 1e-3f);
        const float bad[4] = {d.min - 0.01f * span - 1e-6f, d.max + 0.01f * span + 1e-6f, NAN, INFINITY};
        for (int k = 0; k < 4; k++) {
            pcw_params_t p = default_params();
            pcw_params_t before = p;
            const pcw_status_t sst = pcw_params_set(&p, i, bad[k]);
            assert_int_equal(sst, k < 2 ? PCW_ERR_RANGE : PCW_ERR_NONFINITE);
            assert_memory_equal(&p, &before, sizeof(p));
            /* write it behind set()'s back: validate must catch it */
            unsigned char *raw = (unsigned char *)&p;
            size_t off = 0;
            /* find the field's offset: the only float that changes when set to a legal probe */
            pcw_params_t probe = default_params();
            assert_int_equal(pcw_params_set(&probe, i, d.min == d.def ? d.max : d.min), PCW_OK);
            for (off = 0; off < sizeof(p); off += sizeof(float))
                if (memcmp(raw + off, (unsigned char *)&probe + off, sizeof(float)) != 0)
                    break;
            assert_true(off < sizeof(p));
            memcpy(raw + off, &bad[k], sizeof(float));
            const char *why = NULL;
            assert_int_equal(pcw_params_validate(&p, &why), PCW_ERR_INVALID_PARAMS);
            assert_non_null(why);
            assert_non_null(strstr(why, d.name));
        }
    }
    assert_int_equal(pcw_params_validate(NULL, NULL), PCW_ERR_ARG);
}

static void test_params_cross_field_rules(void **state)
{
    (void)state;
    const char *why;
    pcw_params_t p = default_params();
    p.b = 0.15f; /* in range, but >= h / 2 */
    assert_int_equal(pcw_params_validate(&p, &why), PCW_ERR_INVALID_PARAMS);
    assert_non_null(strstr(why, "b"));
    p = default_params();
    p.beta[1] = p.beta[0] + 0.01f; /* steering axes 2 mm apart */
    assert_int_equal(pcw_params_validate(&p, &why), PCW_ERR_INVALID_PARAMS);
    assert_non_null(strstr(why, "beta"));
    p = default_params();
    p.ki[1] = 5000.0f; /* > kp kv = 2000: unstable */
    assert_int_equal(pcw_params_validate(&p, &why), PCW_ERR_INVALID_PARAMS);
    assert_non_null(strstr(why, "ki"));
    p = default_params();
    p.kv[2] = 0.0f;
    p.ki[2] = 0.0f;
    assert_int_equal(pcw_params_validate(&p, &why), PCW_ERR_INVALID_PARAMS);
    assert_non_null(strstr(why, "kv"));
    /* a legal change validates, and set/get round trip */
    p = default_params();
    size_t idx;
    assert_int_equal(pcw_params_find("payload_mass", &idx), PCW_OK);
    assert_int_equal(pcw_params_set(&p, idx, 150.0f), PCW_OK);
    float v;
    assert_int_equal(pcw_params_get(&p, idx, &v), PCW_OK);
    assert_true(v == 150.0f && p.payload_mass == 150.0f);
    assert_int_equal(pcw_params_validate(&p, &why), PCW_OK);
    assert_int_equal(pcw_params_set(NULL, idx, 1.0f), PCW_ERR_ARG);
    assert_int_equal(pcw_params_set(&p, 1000, 1.0f), PCW_ERR_ARG);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_params_defaults_valid_and_table_i),
        cmocka_unit_test(test_params_descriptor_defaults_match_struct),
        cmocka_unit_test(test_params_validate_rejects_each_bad_field),
        cmocka_unit_test(test_params_cross_field_rules),
    };
    return cmocka_run_group_tests_name("params", tests, NULL, NULL);
}
