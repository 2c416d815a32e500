/* pcw_traj.c - 7th-order point-to-point trajectory and the bounded-work duration planner. */
#include "pcw/pcw_traj.h"

#include <float.h>
#include <math.h>
#include <string.h>

#include "pcw/pcw_ctrl.h"
#include "pcw/pcw_ground.h"
#include "pcw/pcw_kin.h"
#include "pcw/pcw_mat.h"
#include "pcw/pcw_nonslip.h"

/* max |s''(tau)| of the 7th-order profile (at tau = 0.2764) */
#define PCW_TRAJ_S2_MAX 7.5132f
/* integration step: at most this fraction of b of contact travel */
#define PCW_TRAJ_STEP_B 0.1f

void pcw_traj_profile(float tau, float *s, float *ds, float *dds, float *ddds)
{
    const float t = fminf(fmaxf(tau, 0.0f), 1.0f);
    const float t2 = t * t, t3 = t2 * t, t4 = t3 * t;
    if (s != NULL) {
        *s = t4 * (35.0f + t * (-84.0f + t * (70.0f - 20.0f * t)));
    }
    if (ds != NULL) {
        *ds = t3 * (140.0f + t * (-420.0f + t * (420.0f - 140.0f * t)));
    }
    if (dds != NULL) {
        *dds = t2 * (420.0f + t * (-1680.0f + t * (2100.0f - 840.0f * t)));
    }
    if (ddds != NULL) {
        *ddds = t * (840.0f + t * (-5040.0f + t * (8400.0f - 4200.0f * t)));
    }
}

pcw_status_t pcw_traj_init(pcw_traj_t *tr, const pcw_vec3_t *start, const pcw_vec3_t *goal,
                           float duration)
{
    if (tr == NULL || start == NULL || goal == NULL) {
        return PCW_ERR_ARG;
    }
    if (!pcw_isfinite_n(start->v, 3) || !pcw_isfinite_n(goal->v, 3) || !isfinite(duration)) {
        return PCW_ERR_NONFINITE;
    }
    if (!(duration > 0.0f)) {
        return PCW_ERR_RANGE;
    }
    tr->start = *start;
    tr->goal = *goal;
    tr->duration = duration;
    tr->kind = PCW_TRAJ_KIND_SEPTIC;
    tr->prof.n = 0;
    tr->prof.length = 0.0f;
    return PCW_OK;
}

/* Pose, velocity, acceleration along the straight path at s, s_dot, s_ddot (TOPP kind). */
static void path_eval(const pcw_traj_t *tr, float s, float sd, float sdd, pcw_vec3_t *x,
                      pcw_vec3_t *xd, pcw_vec3_t *xdd)
{
    const float il = (tr->prof.length > 0.0f) ? 1.0f / tr->prof.length : 0.0f;
    for (size_t j = 0; j < 3; j++) {
        const float dq = (tr->goal.v[j] - tr->start.v[j]) * il;
        if (x != NULL) {
            x->v[j] = (s >= tr->prof.length) ? tr->goal.v[j] : tr->start.v[j] + dq * s;
        }
        if (xd != NULL) {
            xd->v[j] = dq * sd;
        }
        if (xdd != NULL) {
            xdd->v[j] = dq * sdd;
        }
    }
}

static void septic_eval(const pcw_traj_septic_t *tr, float t, pcw_vec3_t *x, pcw_vec3_t *xd,
                        pcw_vec3_t *xdd)
{
    const float it = 1.0f / tr->duration;
    float s, ds, dds;
    pcw_traj_profile(t * it, &s, &ds, &dds, NULL);
    if (t <= 0.0f || t >= tr->duration) {
        ds = 0.0f; /* the hold outside [0, T] is exact, not a polynomial tail */
        dds = 0.0f;
    }
    for (size_t j = 0; j < 3; j++) {
        const float d = tr->goal.v[j] - tr->start.v[j];
        if (x != NULL) {
            x->v[j] = tr->start.v[j] + d * s;
        }
        if (xd != NULL) {
            xd->v[j] = d * ds * it;
        }
        if (xdd != NULL) {
            xdd->v[j] = d * dds * it * it;
        }
    }
}


pcw_status_t pcw_traj_eval(const pcw_traj_t *tr, float t, pcw_vec3_t *x, pcw_vec3_t *xd,
                           pcw_vec3_t *xdd)
{
    if (tr == NULL) {
        return PCW_ERR_ARG;
    }
    if (!isfinite(t)) {
        return PCW_ERR_NONFINITE;
    }
    if (!(tr->duration > 0.0f)) {
        return PCW_ERR_RANGE;
    }
    if (tr->kind == PCW_TRAJ_KIND_TOPP) {
        float s, sd, sdd;
        pcw_topp_profile_eval(&tr->prof, t, &s, &sd, &sdd);
        path_eval(tr, s, sd, sdd, x, xd, xdd);
        return PCW_OK;
    }
    const pcw_traj_septic_t se = {tr->start, tr->goal, tr->duration};
    septic_eval(&se, t, x, xd, xdd);
    return PCW_OK;
}

/* Base-frame twist and acceleration (with the rotating-frame term) of the trajectory at t. */
static void base_motion(const pcw_traj_septic_t *tr, float t, pcw_vec3_t *xb, pcw_vec3_t *ab, float acc_w[2])
{
    pcw_vec3_t x, v, a;
    septic_eval(tr, t, &x, &v, &a);
    const float c = cosf(x.v[2]), s = sinf(x.v[2]);
    xb->v[0] = c * v.v[0] + s * v.v[1];
    xb->v[1] = -s * v.v[0] + c * v.v[1];
    xb->v[2] = v.v[2];
    if (ab != NULL) {
        ab->v[0] = c * a.v[0] + s * a.v[1] + xb->v[2] * xb->v[1];
        ab->v[1] = -s * a.v[0] + c * a.v[1] - xb->v[2] * xb->v[0];
        ab->v[2] = a.v[2];
    }
    if (acc_w != NULL) {
        acc_w[0] = a.v[0];
        acc_w[1] = a.v[1];
    }
}

/* phi_dot_i = J_I,phi_i(phi_i) . xdot = (n . v_c) / b, v_c the base velocity at the contact */
static void phi_rates(const pcw_params_t *p, const float ps[4][2], const float phi[4],
                      const pcw_vec3_t *xb, float out[4])
{
    for (size_t i = 0; i < 4; i++) {
        const float psi = p->beta[i] - phi[i];
        const float cp = cosf(psi), sp = sinf(psi);
        const float pcx = ps[i][0] + p->b * cp;
        const float pcy = ps[i][1] + p->b * sp;
        const float vcx = xb->v[0] - xb->v[2] * pcy;
        const float vcy = xb->v[1] + xb->v[2] * pcx;
        out[i] = (-sp * vcx + cp * vcy) / p->b;
    }
}

static pcw_status_t check_begin(pcw_traj_check_t *c, const pcw_params_t *p, const pcw_vec3_t *start,
                                const pcw_vec3_t *goal, const float phi0[4], float duration,
                                bool early_exit)
{
    memset(c, 0, sizeof(*c));
    c->early_exit = early_exit;
    if (!pcw_isfinite_n(start->v, 3) || !pcw_isfinite_n(goal->v, 3) || !isfinite(duration)) {
        return PCW_ERR_NONFINITE;
    }
    if (!(duration > 0.0f)) {
        return PCW_ERR_RANGE;
    }
    c->traj.start = *start;
    c->traj.goal = *goal;
    c->traj.duration = duration;
    memcpy(c->phi, phi0, sizeof(c->phi));
    for (size_t i = 0; i < 4; i++) {
        c->ps[i][0] = p->h * cosf(p->beta[i]);
        c->ps[i][1] = p->h * sinf(p->beta[i]);
    }
    const float dx = goal->v[0] - start->v[0], dy = goal->v[1] - start->v[1];
    const float travel = sqrtf(dx * dx + dy * dy) + fabsf(goal->v[2] - start->v[2]) * (p->h + p->b);
    const float steps_f = ceilf(travel / (PCW_TRAJ_STEP_B * p->b));
    uint32_t every = 1;
    if (steps_f > (float)PCW_TRAJ_CHECKS) {
        const float e = ceilf(steps_f / (float)PCW_TRAJ_CHECKS);
        every = (e > (float)(PCW_TRAJ_MAX_STEPS / PCW_TRAJ_CHECKS)) ? (PCW_TRAJ_MAX_STEPS / PCW_TRAJ_CHECKS)
                                                                    : (uint32_t)e;
    }
    c->check_every = every;
    c->n_steps = every * PCW_TRAJ_CHECKS;
    c->running = true;
    c->passed = false;
    c->fail = PCW_TRAJ_FAIL_NONE;
    c->worst_util = 0.0f;
    /* beyond 2 b of travel per step RK2 on the swivel dynamics is unstable: refuse */
    if (travel / (float)c->n_steps > 2.0f * p->b) {
        c->running = false;
        c->fail = PCW_TRAJ_FAIL_NUMERIC;
    }
    return PCW_OK;
}

/* Records the first failing check of a candidate. */
static void note_fail(pcw_traj_check_t *c, pcw_traj_fail_t why)
{
    if (c->fail == PCW_TRAJ_FAIL_NONE) {
        c->fail = why;
    }
}

/* Every check at the current step (accel, Eq. 12, circle, torque, in that order of report);
 * all utilisations enter worst_util. Returns false if any check failed. */
static bool check_point(pcw_traj_check_t *c, const pcw_params_t *p, pcw_dist_scheme_t scheme, float t)
{
    pcw_vec3_t xb, ab;
    float accw[2];
    base_motion(&c->traj, t, &xb, &ab, accw);
    const float m = p->plan_margin;
    bool ok = true, aok = false;
    (void)pcw_nonslip_accel_check(p, accw, m, &aok);
    c->worst_util = fmaxf(c->worst_util, sqrtf(accw[0] * accw[0] + accw[1] * accw[1]) / (m * p->mu * p->g));
    if (!aok) {
        note_fail(c, PCW_TRAJ_FAIL_ACCEL);
        ok = false;
    }
    pcw_kin_t k;
    pcw_vec3_t f;
    pcw_vec8_t g;
    float q[4];
    pcw_dist_limits_t lim;
    /* the physical acceleration of the centre in B (no rotating-frame term): load transfer */
    const float acc_b[2] = {ab.v[0] - xb.v[2] * xb.v[1], ab.v[1] + xb.v[2] * xb.v[0]};
    if (pcw_kin_update(&k, p, c->phi) != PCW_OK ||
        pcw_ctrl_inverse_dynamics(p, &k, &xb, &ab, true, &f) != PCW_OK ||
        pcw_dist_particular(&k, scheme, &f, &g) != PCW_OK ||
        pcw_ground_wheel_loads(p, &k, acc_b, q) != PCW_OK ||
        pcw_nonslip_limits(p, q, &lim) != PCW_OK) {
        note_fail(c, PCW_TRAJ_FAIL_NUMERIC);
        c->worst_util = INFINITY;
        return false;
    }
    /* Eq. 12 with the wheel's own load */
    bool v12 = false;
    for (size_t i = 0; i < 4; i++) {
        const float ns[2] = {p->mu * q[i] * p->r, p->mu * q[i] * p->b};
        for (size_t a = 0; a < 2; a++) {
            v12 = v12 || fabsf(g.v[2 * i + a]) > m * ns[a];
        }
    }
    if (v12) {
        note_fail(c, PCW_TRAJ_FAIL_EQ12);
        c->worst_util = fmaxf(c->worst_util, 1.0f + FLT_EPSILON);
        ok = false;
    }
    float util[4];
    (void)pcw_nonslip_circle_util(p, q, g.v, util);
    bool vc = false;
    for (size_t i = 0; i < 4; i++) {
        c->worst_util = fmaxf(c->worst_util, util[i] / m);
        vc = vc || util[i] > m;
    }
    if (vc) {
        note_fail(c, PCW_TRAJ_FAIL_CIRCLE);
        ok = false;
    }
    bool tok = true;
    for (size_t j = 0; j < 8; j++) {
        const float u = fabsf(g.v[j]) / (m * lim.t_lim[j]);
        c->worst_util = fmaxf(c->worst_util, u);
        tok = tok && !(u > 1.0f);
    }
    if (!tok) {
        note_fail(c, PCW_TRAJ_FAIL_TORQUE);
        ok = false;
    }
    return ok;
}

/* Advances a running check by up to *budget work units. */
static void check_advance(pcw_traj_check_t *c, const pcw_params_t *p, pcw_dist_scheme_t scheme,
                          int32_t *budget)
{
    const float dt = c->traj.duration / (float)c->n_steps;
    while (c->running && *budget > 0) {
        const float t = (float)c->step * dt;
        if (c->step % c->check_every == 0u) {
            *budget -= PCW_TRAJ_CHECK_COST;
            if (!check_point(c, p, scheme, t) && (c->early_exit || c->fail == PCW_TRAJ_FAIL_NUMERIC)) {
                c->running = false;
                c->passed = false;
                return;
            }
        }
        if (c->step >= c->n_steps) {
            c->running = false;
            c->passed = (c->fail == PCW_TRAJ_FAIL_NONE);
            return;
        }
        /* RK2 (midpoint) on phi_dot = J_I,phi(phi) xdot(t) */
        pcw_vec3_t xb;
        float k1[4], k2[4], mid[4];
        base_motion(&c->traj, t, &xb, NULL, NULL);
        phi_rates(p, c->ps, c->phi, &xb, k1);
        for (size_t i = 0; i < 4; i++) {
            mid[i] = c->phi[i] + 0.5f * dt * k1[i];
        }
        base_motion(&c->traj, t + 0.5f * dt, &xb, NULL, NULL);
        phi_rates(p, c->ps, mid, &xb, k2);
        for (size_t i = 0; i < 4; i++) {
            c->phi[i] += dt * k2[i];
        }
        if (!pcw_isfinite_n(c->phi, 4)) {
            c->running = false;
            c->fail = PCW_TRAJ_FAIL_NUMERIC;
            return;
        }
        c->step++;
        *budget -= 1;
    }
}

pcw_status_t pcw_traj_check_duration(const pcw_params_t *p, pcw_dist_scheme_t scheme,
                                     const pcw_vec3_t *start, const pcw_vec3_t *goal,
                                     const float phi0[4], float duration, bool *passed,
                                     pcw_traj_fail_t *fail, float *worst_util)
{
    if (p == NULL || start == NULL || goal == NULL || phi0 == NULL || passed == NULL ||
        pcw_dist_scheme_name(scheme) == NULL) {
        return PCW_ERR_ARG;
    }
    if (!pcw_isfinite_n(phi0, 4)) {
        return PCW_ERR_NONFINITE;
    }
    pcw_traj_check_t c;
    pcw_status_t st = check_begin(&c, p, start, goal, phi0, duration, false);
    if (st != PCW_OK) {
        return st;
    }
    while (c.running) {
        int32_t budget = PCW_TRAJ_BUDGET;
        check_advance(&c, p, scheme, &budget);
    }
    *passed = c.passed;
    if (fail != NULL) {
        *fail = c.fail;
    }
    if (worst_util != NULL) {
        *worst_util = c.worst_util;
    }
    return PCW_OK;
}

/* Shortest duration the robot-level bound m mu g allows. */
static float accel_lower_bound(const pcw_params_t *p, const pcw_vec3_t *start, const pcw_vec3_t *goal)
{
    const float dx = goal->v[0] - start->v[0], dy = goal->v[1] - start->v[1];
    const float d = sqrtf(dx * dx + dy * dy);
    const float t = sqrtf(PCW_TRAJ_S2_MAX * d / (p->plan_margin * p->mu * p->g));
    return fmaxf(t, PCW_TRAJ_T_MIN);
}

pcw_status_t pcw_traj_plan_begin(pcw_traj_planner_t *pl, const pcw_params_t *p,
                                 pcw_dist_scheme_t scheme, const pcw_vec3_t *start,
                                 const pcw_vec3_t *goal, const float phi0[4],
                                 pcw_traj_request_t request, float t_request)
{
    if (pl == NULL || p == NULL || start == NULL || goal == NULL || phi0 == NULL ||
        pcw_dist_scheme_name(scheme) == NULL ||
        (request != PCW_TRAJ_REQUEST_SHORTEST && request != PCW_TRAJ_REQUEST_REJECT &&
         request != PCW_TRAJ_REQUEST_STRETCH)) {
        return PCW_ERR_ARG;
    }
    if (pl->phase != PCW_TRAJ_PHASE_IDLE && pl->phase != PCW_TRAJ_PHASE_DONE) {
        return PCW_ERR_BUSY;
    }
    if (pcw_params_validate(p, NULL) != PCW_OK) {
        return PCW_ERR_INVALID_PARAMS;
    }
    if (!pcw_isfinite_n(start->v, 3) || !pcw_isfinite_n(goal->v, 3) || !pcw_isfinite_n(phi0, 4) ||
        (request != PCW_TRAJ_REQUEST_SHORTEST && !isfinite(t_request))) {
        return PCW_ERR_NONFINITE;
    }
    if (request != PCW_TRAJ_REQUEST_SHORTEST &&
        !(t_request >= PCW_TRAJ_T_MIN && t_request <= p->plan_t_max)) {
        return PCW_ERR_RANGE;
    }
    memset(pl, 0, sizeof(*pl));
    pl->params = *p;
    pl->scheme = scheme;
    pl->request = request;
    pl->start = *start;
    pl->goal = *goal;
    memcpy(pl->phi0, phi0, sizeof(pl->phi0));
    pl->t_request = (request == PCW_TRAJ_REQUEST_SHORTEST) ? 0.0f : t_request;
    pl->lo = 0.0f;
    pl->hi = 0.0f;
    pl->phase = (request == PCW_TRAJ_REQUEST_SHORTEST) ? PCW_TRAJ_PHASE_BRACKET : PCW_TRAJ_PHASE_REQUEST;
    pl->outcome = PCW_TRAJ_OUTCOME_NONE;
    pl->status = PCW_OK;
    if (request == PCW_TRAJ_REQUEST_SHORTEST && p->plan_mode == 1.0f) {
        pcw_status_t st = pcw_topp_begin(&pl->topp, p, start, goal, phi0);
        if (st != PCW_OK) {
            return st;
        }
        pl->phase = PCW_TRAJ_PHASE_TOPP;
    }
    return PCW_OK;
}

void pcw_traj_plan_abort(pcw_traj_planner_t *pl)
{
    if (pl != NULL) {
        pl->phase = PCW_TRAJ_PHASE_IDLE;
        pl->check.running = false;
        pl->outcome = PCW_TRAJ_OUTCOME_NONE;
    }
}

/* Duration of the next candidate for the current phase. */
static float next_candidate(const pcw_traj_planner_t *pl)
{
    switch (pl->phase) {
    case PCW_TRAJ_PHASE_REQUEST:
        return pl->t_request;
    case PCW_TRAJ_PHASE_BRACKET: {
        const float lb = accel_lower_bound(&pl->params, &pl->start, &pl->goal);
        const float c = (pl->lo > 0.0f) ? fmaxf(2.0f * pl->lo, lb) : lb;
        return fminf(c, pl->params.plan_t_max);
    }
    case PCW_TRAJ_PHASE_BISECT:
        return 0.5f * (pl->lo + pl->hi);
    case PCW_TRAJ_PHASE_TOPP:
    case PCW_TRAJ_PHASE_IDLE:
    case PCW_TRAJ_PHASE_DONE:
        break;
    }
    return 0.0f;
}

static void finish(pcw_traj_planner_t *pl, pcw_traj_outcome_t outcome)
{
    pl->outcome = outcome;
    pl->phase = PCW_TRAJ_PHASE_DONE;
}

/* Consumes the verdict of the candidate just checked. */
static void on_verdict(pcw_traj_planner_t *pl, bool passed)
{
    const float t = pl->check.traj.duration;
    const bool stretch = (pl->request == PCW_TRAJ_REQUEST_STRETCH);
    switch (pl->phase) {
    case PCW_TRAJ_PHASE_REQUEST:
        if (passed) {
            pl->hi = t;
            finish(pl, PCW_TRAJ_OUTCOME_ACCEPTED);
        } else if (!stretch) {
            finish(pl, PCW_TRAJ_OUTCOME_REJECTED);
        } else {
            pl->lo = t;
            pl->phase = PCW_TRAJ_PHASE_BRACKET;
        }
        break;
    case PCW_TRAJ_PHASE_BRACKET:
        if (passed) {
            pl->hi = t;
            if (pl->lo > 0.0f) {
                pl->phase = PCW_TRAJ_PHASE_BISECT;
            } else {
                /* the lower bound itself passed: nothing shorter is allowed by m mu g */
                finish(pl, PCW_TRAJ_OUTCOME_SHORTEST);
                return;
            }
        } else if (t >= pl->params.plan_t_max) {
            finish(pl, PCW_TRAJ_OUTCOME_INFEASIBLE);
            return;
        } else {
            pl->lo = t;
        }
        break;
    case PCW_TRAJ_PHASE_BISECT:
        if (passed) {
            pl->hi = t;
        } else {
            pl->lo = t;
        }
        break;
    case PCW_TRAJ_PHASE_TOPP:
    case PCW_TRAJ_PHASE_IDLE:
    case PCW_TRAJ_PHASE_DONE:
        return;
    }
    if (pl->phase == PCW_TRAJ_PHASE_BISECT && (pl->hi - pl->lo) <= PCW_TRAJ_REL_TOL * pl->hi) {
        finish(pl, stretch ? PCW_TRAJ_OUTCOME_STRETCHED : PCW_TRAJ_OUTCOME_SHORTEST);
    }
}

pcw_status_t pcw_traj_plan_iterate(pcw_traj_planner_t *pl, bool *done)
{
    if (pl == NULL || done == NULL) {
        return PCW_ERR_ARG;
    }
    if (pl->phase == PCW_TRAJ_PHASE_IDLE) {
        *done = false;
        return PCW_ERR_NOT_READY;
    }
    pl->iterations++;
    if (pl->phase == PCW_TRAJ_PHASE_TOPP) {
        bool tdone = false;
        (void)pcw_topp_iterate(&pl->topp, PCW_TOPP_BUDGET, &tdone);
        if (tdone) {
            if (pl->topp.phase == PCW_TOPP_PHASE_DONE) {
                pl->topp_used = true;
                pl->hi = pl->topp.prof.t[pl->topp.prof.n - 1u];
                finish(pl, PCW_TRAJ_OUTCOME_SHORTEST);
            } else {
                pl->topp_fail = pl->topp.fail; /* fall back to the septic search */
                pl->phase = PCW_TRAJ_PHASE_BRACKET;
            }
        }
        *done = (pl->phase == PCW_TRAJ_PHASE_DONE);
        return pl->status;
    }
    int32_t budget = PCW_TRAJ_BUDGET;
    while (pl->phase != PCW_TRAJ_PHASE_DONE && budget > 0) {
        if (!pl->check.running) {
            const float cand = next_candidate(pl);
            pcw_status_t st = check_begin(&pl->check, &pl->params, &pl->start, &pl->goal, pl->phi0, cand, true);
            if (st != PCW_OK) {
                pl->status = st;
                finish(pl, PCW_TRAJ_OUTCOME_INFEASIBLE);
                break;
            }
            pl->candidates++;
            budget -= 1;
            if (!pl->check.running) { /* refused at begin (numeric) */
                on_verdict(pl, false);
                continue;
            }
        }
        check_advance(&pl->check, &pl->params, pl->scheme, &budget);
        if (!pl->check.running) {
            on_verdict(pl, pl->check.passed);
        }
    }
    *done = (pl->phase == PCW_TRAJ_PHASE_DONE);
    return pl->status;
}

pcw_status_t pcw_traj_plan_result(const pcw_traj_planner_t *pl, pcw_traj_plan_result_t *res)
{
    if (pl == NULL || res == NULL) {
        return PCW_ERR_ARG;
    }
    if (pl->phase != PCW_TRAJ_PHASE_DONE) {
        return PCW_ERR_NOT_READY;
    }
    memset(res, 0, sizeof(*res));
    res->outcome = pl->outcome;
    res->candidates = pl->candidates;
    res->iterations = pl->iterations;
    res->t_min = (pl->outcome == PCW_TRAJ_OUTCOME_SHORTEST || pl->outcome == PCW_TRAJ_OUTCOME_STRETCHED)
                     ? pl->hi
                     : 0.0f;
    res->topp = pl->topp_used;
    res->topp_fail = pl->topp_fail;
    if (pl->outcome == PCW_TRAJ_OUTCOME_SHORTEST || pl->outcome == PCW_TRAJ_OUTCOME_STRETCHED ||
        pl->outcome == PCW_TRAJ_OUTCOME_ACCEPTED) {
        (void)pcw_traj_init(&res->traj, &pl->start, &pl->goal, pl->hi);
        if (pl->topp_used) {
            res->traj.kind = PCW_TRAJ_KIND_TOPP;
            res->traj.prof = pl->topp.prof;
        }
    }
    return PCW_OK;
}
