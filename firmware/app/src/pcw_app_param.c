/*
 * pcw_app_param.c - the parameter service: GET / SET / DESCRIBE / COUNT by index.
 *
 * Index space: 0 .. pcw_params_count()-1 are the core's parameters (pcw_params.h descriptor
 * table, in its order); then the application's own configuration (app_table below). A SET is
 * allowed only in IDLE; it writes one value into a copy of the whole set (core parameters and
 * application configuration), validates the copy with every cross rule, and commits it only if
 * valid, so a set is never half-applied. Integer-valued entries must be given integral values.
 * Exception: the core's live parameters (pcw_params_is_live(): the actuator torque limits) may
 * also be SET while ENABLED or MOVING (same validation; the running plan keeps its limits).
 */
#include <math.h>
#include <stddef.h>

#include "pcw_app_internal.h"

typedef enum {
    APP_P_CONTROL_PERIOD = 0,
    APP_P_HOST_TIMEOUT,
    APP_P_DRIVE_TIMEOUT,
    APP_P_COUNTER_MAX_JUMP,
    APP_P_STOP_DECEL,
    APP_P_STOP_ALPHA,
    APP_P_STOP_SETTLE,
    APP_P_TRACK_ERR_MAX,
    APP_P_GOAL_STRETCH,
    APP_P_COUNT
} app_param_t;

typedef struct {
    const char *name;
    const char *unit;
    float min;
    float max;
    float def;
    bool integral;
} app_desc_t;

/* Ranges are those of pcw_app_cfg_validate(); defaults those of pcw_app_cfg_default(). */
static const app_desc_t app_table[APP_P_COUNT] = {
    [APP_P_CONTROL_PERIOD] = {"app_control_period", "us", 500.0f, 50000.0f, 2000.0f, true},
    [APP_P_HOST_TIMEOUT] = {"app_host_timeout", "ms", 10.0f, 10000.0f, 250.0f, true},
    [APP_P_DRIVE_TIMEOUT] = {"app_drive_timeout", "cycles", 1.0f, 100.0f, 3.0f, true},
    [APP_P_COUNTER_MAX_JUMP] = {"app_counter_max_jump", "-", 1.0f, 15.0f, 3.0f, true},
    [APP_P_STOP_DECEL] = {"app_stop_decel", "m/s^2", 0.05f, 5.0f, 1.0f, false},
    [APP_P_STOP_ALPHA] = {"app_stop_alpha", "rad/s^2", 0.05f, 20.0f, 2.0f, false},
    [APP_P_STOP_SETTLE] = {"app_stop_settle", "ms", 0.0f, 2000.0f, 200.0f, true},
    [APP_P_TRACK_ERR_MAX] = {"app_track_err_max", "m", 0.01f, 10.0f, 0.3f, false},
    [APP_P_GOAL_STRETCH] = {"app_goal_stretch", "-", 0.0f, 1.0f, 1.0f, true},
};

uint32_t pcw_app_param_count(void)
{
    return (uint32_t)pcw_params_count() + (uint32_t)APP_P_COUNT;
}

static float app_get(const pcw_app_cfg_t *c, app_param_t i)
{
    switch (i) {
    case APP_P_CONTROL_PERIOD:
        return (float)c->control_period_us;
    case APP_P_HOST_TIMEOUT:
        return (float)(c->host_timeout_us / 1000u);
    case APP_P_DRIVE_TIMEOUT:
        return (float)c->drive_timeout_cycles;
    case APP_P_COUNTER_MAX_JUMP:
        return (float)c->counter_max_jump;
    case APP_P_STOP_DECEL:
        return c->stop_decel;
    case APP_P_STOP_ALPHA:
        return c->stop_alpha;
    case APP_P_STOP_SETTLE:
        return (float)(c->stop_settle_us / 1000u);
    case APP_P_TRACK_ERR_MAX:
        return c->track_err_max;
    case APP_P_GOAL_STRETCH:
        return c->goal_stretch ? 1.0f : 0.0f;
    default:
        return 0.0f;
    }
}

/* Writes one value into *c; the value was already checked against the descriptor. */
static void app_put(pcw_app_cfg_t *c, app_param_t i, float v)
{
    const uint32_t u = (uint32_t)v;
    switch (i) {
    case APP_P_CONTROL_PERIOD:
        c->control_period_us = u;
        break;
    case APP_P_HOST_TIMEOUT:
        c->host_timeout_us = u * 1000u;
        break;
    case APP_P_DRIVE_TIMEOUT:
        c->drive_timeout_cycles = u;
        break;
    case APP_P_COUNTER_MAX_JUMP:
        c->counter_max_jump = u;
        break;
    case APP_P_STOP_DECEL:
        c->stop_decel = v;
        break;
    case APP_P_STOP_ALPHA:
        c->stop_alpha = v;
        break;
    case APP_P_STOP_SETTLE:
        c->stop_settle_us = u * 1000u;
        break;
    case APP_P_TRACK_ERR_MAX:
        c->track_err_max = v;
        break;
    case APP_P_GOAL_STRETCH:
        c->goal_stretch = u != 0u;
        break;
    default:
        break;
    }
}

pcw_app_param_result_t pcw_app_param_get_sm(const pcw_app_sm_t *sm, uint32_t index, float *value)
{
    if (sm == NULL || value == NULL) {
        return PCW_APP_PARAM_BAD_OP;
    }
    const size_t n_core = pcw_params_count();
    if (index < n_core) {
        return pcw_params_get(&sm->params, index, value) == PCW_OK ? PCW_APP_PARAM_OK
                                                                   : PCW_APP_PARAM_BAD_INDEX;
    }
    if (index - n_core >= APP_P_COUNT) {
        return PCW_APP_PARAM_BAD_INDEX;
    }
    *value = app_get(&sm->cfg, (app_param_t)(index - n_core));
    return PCW_APP_PARAM_OK;
}

pcw_app_param_result_t pcw_app_param_get(const pcw_app_t *app, uint32_t index, float *value)
{
    return app == NULL ? PCW_APP_PARAM_BAD_OP : pcw_app_param_get_sm(&app->sm, index, value);
}

pcw_app_param_result_t pcw_app_param_describe(uint32_t index, pcw_app_param_field_t field,
                                              float *value)
{
    if (value == NULL) {
        return PCW_APP_PARAM_BAD_OP;
    }
    float min;
    float max;
    float def;
    const size_t n_core = pcw_params_count();
    if (index < n_core) {
        pcw_param_desc_t d;
        if (pcw_params_describe(index, &d) != PCW_OK) {
            return PCW_APP_PARAM_BAD_INDEX;
        }
        min = d.min;
        max = d.max;
        def = d.def;
    } else if (index - n_core < APP_P_COUNT) {
        const app_desc_t *d = &app_table[index - n_core];
        min = d->min;
        max = d->max;
        def = d->def;
    } else {
        return PCW_APP_PARAM_BAD_INDEX;
    }
    switch (field) {
    case PCW_APP_PARAM_FIELD_MIN:
        *value = min;
        break;
    case PCW_APP_PARAM_FIELD_MAX:
        *value = max;
        break;
    case PCW_APP_PARAM_FIELD_DEFAULT:
        *value = def;
        break;
    default:
        /* DESCRIBE VALUE has no meaning without an instance; GET gives the value. */
        return PCW_APP_PARAM_BAD_OP;
    }
    return PCW_APP_PARAM_OK;
}

const char *pcw_app_param_name(uint32_t index)
{
    const size_t n_core = pcw_params_count();
    if (index < n_core) {
        pcw_param_desc_t d;
        return pcw_params_describe(index, &d) == PCW_OK ? d.name : NULL;
    }
    return index - n_core < APP_P_COUNT ? app_table[index - n_core].name : NULL;
}

const char *pcw_app_param_unit(uint32_t index)
{
    const size_t n_core = pcw_params_count();
    if (index < n_core) {
        pcw_param_desc_t d;
        return pcw_params_describe(index, &d) == PCW_OK ? d.unit : NULL;
    }
    return index - n_core < APP_P_COUNT ? app_table[index - n_core].unit : NULL;
}

pcw_app_param_result_t pcw_app_param_set_sm(pcw_app_sm_t *sm, uint32_t index, float value)
{
    if (sm == NULL) {
        return PCW_APP_PARAM_BAD_OP;
    }
    const size_t n_core = pcw_params_count();
    if (index >= pcw_app_param_count()) {
        return PCW_APP_PARAM_BAD_INDEX;
    }
    const bool live = index < n_core && pcw_params_is_live(index) &&
                      (sm->state == PCW_APP_STATE_ENABLED || sm->state == PCW_APP_STATE_MOVING);
    if (sm->state != PCW_APP_STATE_IDLE && !live) {
        return PCW_APP_PARAM_REJECTED_STATE;
    }
    if (!isfinite(value)) {
        return PCW_APP_PARAM_BAD_VALUE;
    }
    pcw_params_t p = sm->params;
    pcw_app_cfg_t c = sm->cfg;
    if (index < n_core) {
        if (pcw_params_set(&p, index, value) != PCW_OK) {
            return PCW_APP_PARAM_BAD_VALUE;
        }
    } else {
        const app_desc_t *d = &app_table[index - n_core];
        if (value < d->min || value > d->max || (d->integral && floorf(value) != value)) {
            return PCW_APP_PARAM_BAD_VALUE;
        }
        app_put(&c, (app_param_t)(index - n_core), value);
    }
    if (pcw_app_validate_all(&c, &p, NULL) != PCW_OK) {
        return PCW_APP_PARAM_INVALID_SET;
    }
    if (c.control_period_us != sm->cfg.control_period_us) {
        sm->period_changed = true;
    }
    sm->params = p;
    sm->cfg = c;
    return PCW_APP_PARAM_OK;
}

pcw_app_param_result_t pcw_app_param_set(pcw_app_t *app, uint32_t index, float value)
{
    return app == NULL ? PCW_APP_PARAM_BAD_OP : pcw_app_param_set_sm(&app->sm, index, value);
}

/* Queue one answer for TX; a full outbox counts the request as unanswered. */
static void answer(pcw_app_sm_t *sm, uint8_t op, uint8_t field, uint8_t index, float value,
                   pcw_app_param_result_t res)
{
    if (sm->n_param_out >= PCW_APP_PARAM_OUTBOX) {
        sm->param_unanswered++;
        return;
    }
    pcw_app_param_resp_t *r = &sm->param_out[sm->n_param_out++];
    r->op = op;
    r->field = field;
    r->index = index;
    r->value = value;
    r->result = (uint8_t)res;
}

pcw_app_reject_t pcw_app_param_request(pcw_app_sm_t *sm, uint8_t op, uint8_t field,
                                       uint8_t index, float value)
{
    pcw_app_param_result_t res = PCW_APP_PARAM_BAD_OP;
    pcw_app_reject_t rej = PCW_APP_REJ_NONE;
    float out = 0.0f;
    switch ((pcw_app_param_op_t)op) {
    case PCW_APP_PARAM_OP_GET:
        res = pcw_app_param_get_sm(sm, index, &out);
        break;
    case PCW_APP_PARAM_OP_SET:
        res = isfinite(value) ? pcw_app_param_set_sm(sm, index, value) : PCW_APP_PARAM_BAD_VALUE;
        (void)pcw_app_param_get_sm(sm, index, &out); /* echo the value now in force */
        break;
    case PCW_APP_PARAM_OP_DESCRIBE:
        res = pcw_app_param_describe(index, (pcw_app_param_field_t)field, &out);
        break;
    case PCW_APP_PARAM_OP_COUNT:
        out = (float)pcw_app_param_count();
        res = PCW_APP_PARAM_OK;
        break;
    default:
        break;
    }
    /* A refused SET is a rejected frame too, and so is a bad index. */
    if (op == PCW_APP_PARAM_OP_SET && !isfinite(value)) {
        rej = PCW_APP_REJ_NONFINITE;
    } else if (op == PCW_APP_PARAM_OP_SET && res != PCW_APP_PARAM_OK) {
        rej = res == PCW_APP_PARAM_REJECTED_STATE ? PCW_APP_REJ_NOT_ALLOWED
                                                   : PCW_APP_REJ_OUT_OF_RANGE;
    } else if (op != PCW_APP_PARAM_OP_SET && res == PCW_APP_PARAM_BAD_INDEX) {
        rej = PCW_APP_REJ_OUT_OF_RANGE;
    }
    answer(sm, op, field, index, out, res);
    return rej;
}
