/* test_mat.c - small linear algebra: factorisations, solves, singularity, const inputs. */
#include "core_test_util.h"

static pcw_mat3_t spd3(rng_t *r)
{
    /* B B^T + 0.1 E */
    pcw_mat3_t b, t, out;
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++)
            b.m[i][j] = (float)rng_uniform(r, -2, 2);
    pcw_mat3_transpose(&b, &t);
    pcw_mat3_mul(&b, &t, &out);
    for (int i = 0; i < 3; i++)
        out.m[i][i] += 0.1f;
    return out;
}

static void test_mat_chol_solve_random(void **state)
{
    (void)state;
    rng_t r = rng_seed(1);
    for (int n = 0; n < N_RANDOM; n++) {
        pcw_mat3_t a = spd3(&r), a_copy = a, l;
        pcw_vec3_t x = rng_vec3(&r, 1, 1, 1), b, y;
        pcw_mat3_mulv(&a, &x, &b);
        assert_int_equal(pcw_mat3_chol(&a, PCW_MAT_CHOL_RTOL, &l), PCW_OK);
        pcw_mat3_chol_solve(&l, &b, &y);
        pcw_vec3_t back;
        pcw_mat3_mulv(&a, &y, &back);
        for (int i = 0; i < 3; i++)
            assert_near(back.v[i], b.v[i], 1e-4, max_abs3(&b), "A y = b");
        assert_memory_equal(&a, &a_copy, sizeof(a)); /* const input untouched */
    }
}

static void test_mat_inverses_random(void **state)
{
    (void)state;
    rng_t r = rng_seed(2);
    for (int n = 0; n < N_RANDOM; n++) {
        pcw_mat3_t a = spd3(&r), ai, ag, p1, p2;
        assert_int_equal(pcw_mat3_inv_spd(&a, PCW_MAT_CHOL_RTOL, &ai), PCW_OK);
        float det;
        assert_int_equal(pcw_mat3_inv(&a, 1e-7f, &ag, &det), PCW_OK);
        pcw_mat3_mul(&a, &ai, &p1);
        pcw_mat3_mul(&a, &ag, &p2);
        double cond = 0;
        for (int i = 0; i < 3; i++)
            for (int j = 0; j < 3; j++)
                cond = fmax(cond, fabs((double)ai.m[i][j]) * 10.0);
        for (int i = 0; i < 3; i++)
            for (int j = 0; j < 3; j++) {
                assert_near(p1.m[i][j], i == j ? 1.0 : 0.0, 1e-4, cond, "A A^-1 (chol)");
                assert_near(p2.m[i][j], i == j ? 1.0 : 0.0, 1e-4, cond, "A A^-1 (adj)");
            }
        assert_true(ai.m[0][1] == ai.m[1][0]);
    }
}

static void test_mat_singular_detected(void **state)
{
    (void)state;
    pcw_mat3_t a = {{{1, 2, 3}, {2, 4, 6}, {1, 0, 1}}}, out;
    float det = 1;
    assert_int_equal(pcw_mat3_inv(&a, PCW_MAT_INV_RTOL, &out, &det), PCW_ERR_SINGULAR);
    assert_true(fabsf(det) < 1e-5f);
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++)
            assert_true(out.m[i][j] == 0.0f); /* zeroed on error */
    /* rank-2 SPD: Cholesky pivot below the tolerance */
    pcw_mat3_t s = {{{1, 1, 0}, {1, 1, 0}, {0, 0, 1}}}, l;
    assert_int_equal(pcw_mat3_chol(&s, PCW_MAT_CHOL_RTOL, &l), PCW_ERR_SINGULAR);
    /* nearly singular, tiny but well-conditioned scale is NOT singular (relative test) */
    pcw_mat3_t tiny = {{{1e-8f, 0, 0}, {0, 1e-8f, 0}, {0, 0, 1e-8f}}}; /* det 1e-24 still a normal float */
    assert_int_equal(pcw_mat3_chol(&tiny, PCW_MAT_CHOL_RTOL, &l), PCW_OK);
    assert_int_equal(pcw_mat3_inv(&tiny, PCW_MAT_INV_RTOL, &out, NULL), PCW_OK);
    pcw_mat3_t nan = {{{NAN, 0, 0}, {0, 1, 0}, {0, 0, 1}}};
    assert_int_equal(pcw_mat3_chol(&nan, PCW_MAT_CHOL_RTOL, &l), PCW_ERR_NONFINITE);
    assert_int_equal(pcw_mat3_inv(&nan, PCW_MAT_INV_RTOL, &out, NULL), PCW_ERR_NONFINITE);
    assert_int_equal(pcw_mat3_chol(NULL, PCW_MAT_CHOL_RTOL, &l), PCW_ERR_ARG);
}

static void test_mat_chol_n_all_sizes(void **state)
{
    (void)state;
    rng_t r = rng_seed(3);
    for (size_t n = 1; n <= 8; n++) {
        for (int rep = 0; rep < 200; rep++) {
            pcw_mat8_t b, a, l;
            memset(&a, 0, sizeof(a));
            for (size_t i = 0; i < 8; i++)
                for (size_t j = 0; j < 8; j++)
                    b.m[i][j] = (float)rng_uniform(&r, -1, 1);
            for (size_t i = 0; i < n; i++)
                for (size_t j = 0; j < n; j++) {
                    float s = 0;
                    for (size_t k = 0; k < 8; k++)
                        s += b.m[i][k] * b.m[j][k];
                    a.m[i][j] = s + (i == j ? 0.5f : 0.0f);
                }
            float x[8], rhs[8], y[8];
            for (size_t i = 0; i < n; i++)
                x[i] = (float)rng_uniform(&r, -1, 1);
            for (size_t i = 0; i < n; i++) {
                rhs[i] = 0;
                for (size_t j = 0; j < n; j++)
                    rhs[i] += a.m[i][j] * x[j];
            }
            assert_int_equal(pcw_mat8_chol_n(&a, n, PCW_MAT_CHOL_RTOL, &l), PCW_OK);
            pcw_mat8_chol_solve_n(&l, n, rhs, y);
            for (size_t i = 0; i < n; i++)
                assert_near(y[i], x[i], 1e-3, 1.0, "chol_n solve");
        }
    }
    pcw_mat8_t z, l;
    memset(&z, 0, sizeof(z));
    assert_int_equal(pcw_mat8_chol_n(&z, 3, PCW_MAT_CHOL_RTOL, &l), PCW_ERR_SINGULAR);
    assert_int_equal(pcw_mat8_chol_n(&z, 0, PCW_MAT_CHOL_RTOL, &l), PCW_ERR_ARG);
    assert_int_equal(pcw_mat8_chol_n(&z, 9, PCW_MAT_CHOL_RTOL, &l), PCW_ERR_ARG);
}

static void test_mat_blk8_ops_match_dense(void **state)
{
    (void)state;
    rng_t r = rng_seed(4);
    for (int rep = 0; rep < 500; rep++) {
        pcw_blk8_t a, ai;
        for (int i = 0; i < 4; i++)
            for (int j = 0; j < 2; j++)
                for (int k = 0; k < 2; k++)
                    a.b[i][j][k] = (float)rng_uniform(&r, -1, 1) + (j == k ? 2.0f : 0.0f);
        pcw_mat8_t d;
        pcw_blk8_to_mat8(&a, &d);
        pcw_vec8_t x, y1, y2, y3, y4;
        for (int i = 0; i < 8; i++)
            x.v[i] = (float)rng_uniform(&r, -1, 1);
        pcw_blk8_mulv(&a, &x, &y1);
        pcw_mat8_mulv(&d, &x, &y2);
        pcw_blk8_tmulv(&a, &x, &y3);
        for (int i = 0; i < 8; i++) {
            assert_near(y1.v[i], y2.v[i], 1e-5, 1, "blk8 mulv");
            float s = 0;
            for (int k = 0; k < 8; k++)
                s += d.m[k][i] * x.v[k];
            assert_near(y3.v[i], s, 1e-5, 1, "blk8 tmulv");
        }
        assert_int_equal(pcw_blk8_inv(&a, PCW_MAT_INV_RTOL, &ai), PCW_OK);
        pcw_blk8_mulv(&ai, &y1, &y4);
        for (int i = 0; i < 8; i++)
            assert_near(y4.v[i], x.v[i], 1e-4, 1, "blk8 inverse");
        /* 3x8 times blk8 vs dense */
        pcw_mat3x8_t m, o;
        for (int i = 0; i < 3; i++)
            for (int j = 0; j < 8; j++)
                m.m[i][j] = (float)rng_uniform(&r, -1, 1);
        pcw_mat3x8_mul_blk8(&m, &a, &o);
        for (int i = 0; i < 3; i++)
            for (int j = 0; j < 8; j++) {
                float s = 0;
                for (int k = 0; k < 8; k++)
                    s += m.m[i][k] * d.m[k][j];
                assert_near(o.m[i][j], s, 1e-5, 1, "3x8 * blk8");
            }
    }
    pcw_blk8_t sing;
    memset(&sing, 0, sizeof(sing));
    pcw_blk8_t out;
    assert_int_equal(pcw_blk8_inv(&sing, PCW_MAT_INV_RTOL, &out), PCW_ERR_SINGULAR);
}

static void test_mat_status_strings(void **state)
{
    (void)state;
    assert_string_equal(pcw_status_str(PCW_OK), "PCW_OK");
    assert_string_equal(pcw_status_str(PCW_ERR_SINGULAR), "PCW_ERR_SINGULAR");
    /* every status has a distinct name */
    for (int i = 0; i < PCW_STATUS_COUNT; i++)
        for (int j = i + 1; j < PCW_STATUS_COUNT; j++)
            assert_string_not_equal(pcw_status_str((pcw_status_t)i), pcw_status_str((pcw_status_t)j));
    assert_string_equal(pcw_status_str((pcw_status_t)99), "PCW_ERR_?");
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_mat_chol_solve_random),
        cmocka_unit_test(test_mat_inverses_random),
        cmocka_unit_test(test_mat_singular_detected),
        cmocka_unit_test(test_mat_chol_n_all_sizes),
        cmocka_unit_test(test_mat_blk8_ops_match_dense),
        cmocka_unit_test(test_mat_status_strings),
    };
    return cmocka_run_group_tests_name("mat", tests, NULL, NULL);
}
