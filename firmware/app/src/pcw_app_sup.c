/*
 * pcw_app_sup.c - E2E supervision of a cyclic stream: a window of cycles with OK / error
 * thresholds, in the manner of AUTOSAR E2E's state machine (E2E_SMCheck), plus the stream's
 * expected period. Part of the RX layer: it sees only what the RX gate saw.
 *
 * Each cycle (a control tick for the drive states, a heartbeat period for HostHeartbeat) the
 * stream's frames are summed: frames with its ID and length, accepted frames, and error frames
 * (repeated counters, wrong sequences, bad CRCs). Over the last PCW_APP_SUP_WINDOW cycles:
 *   NODATA  -> INIT     the first frame;
 *   INIT    -> VALID    at least PCW_APP_SUP_MIN_OK_INIT OK cycles and no error cycle;
 *   INIT/VALID -> INVALID  more than PCW_APP_SUP_MAX_ERR_VALID error frames (at the frame that
 *                       is one too many, not at the end of its cycle), or (once half the
 *                       window is filled) more frames than its cycles plus PCW_APP_SUP_RATE_SLACK
 *                       (faster than its period: a second sender on the ID);
 *   INVALID -> VALID    at least PCW_APP_SUP_MIN_OK_INVALID OK cycles, no error, not too fast.
 * The host session's supervisor counts the heartbeats for the rate and the failed frames of all
 * four session-bound streams as its errors (pcw_app_sup_error()), so a replayer or a foreign
 * sender gets at most PCW_APP_SUP_MAX_ERR_VALID + 1 tries before the session is closed.
 * A cycle is OK when it had an accepted frame and no error. Missing frames do not make a stream
 * INVALID: presence is the drive and host watchdogs' job. Entering INVALID is a masquerade
 * finding with its cause (the check that tripped).
 */
#include "pcw_app_internal.h"

#include <string.h>

void pcw_app_sup_init(pcw_app_sup_t *s)
{
    memset(s, 0, sizeof *s);
    s->state = PCW_APP_SUP_NODATA;
}

/* One more error frame; true when it is the one too many (the stream turns INVALID now). */
static bool count_error(pcw_app_sup_t *s, pcw_app_check_t cause)
{
    s->cur_cause = cause;
    if (s->cur_errors < UINT8_MAX) {
        s->cur_errors++;
    }
    if ((s->state == PCW_APP_SUP_INIT || s->state == PCW_APP_SUP_VALID) &&
        (uint32_t)s->sum_err + s->cur_errors > PCW_APP_SUP_MAX_ERR_VALID) {
        s->state = PCW_APP_SUP_INVALID;
        s->cause = cause;
        s->invalid_count++;
        s->invalid_pending = true;
        return true;
    }
    return false;
}

void pcw_app_sup_frame(pcw_app_sup_t *s, pcw_e2e_check_t chk)
{
    if (s->cur_frames < UINT8_MAX) {
        s->cur_frames++;
    }
    switch (chk) {
    case PCW_E2E_CHECK_OK:
    case PCW_E2E_CHECK_INITIAL:
    case PCW_E2E_CHECK_JUMP:
        if (s->cur_accepted < UINT8_MAX) {
            s->cur_accepted++;
        }
        return;
    case PCW_E2E_CHECK_REPEATED:
        (void)count_error(s, PCW_APP_CHECK_REPEATED);
        break;
    case PCW_E2E_CHECK_BAD_CRC:
        (void)count_error(s, PCW_APP_CHECK_CRC);
        break;
    default: /* wrong sequence, resync */
        (void)count_error(s, PCW_APP_CHECK_SEQUENCE);
        break;
    }
}

void pcw_app_sup_error(pcw_app_sup_t *s, pcw_app_check_t cause)
{
    (void)count_error(s, cause);
}

bool pcw_app_sup_cycle(pcw_app_sup_t *s, bool rate_check)
{
    const uint8_t slot = s->pos;
    /* leave the oldest cycle, enter the current one */
    if (s->filled == PCW_APP_SUP_WINDOW) {
        s->sum_frames = (uint16_t)(s->sum_frames - s->frames[slot]);
        s->sum_ok = (uint16_t)(s->sum_ok - s->ok[slot]);
        s->sum_err = (uint16_t)(s->sum_err - s->err[slot]);
    } else {
        s->filled++;
    }
    const bool err = s->cur_errors > 0u;
    s->frames[slot] = s->cur_frames;
    s->ok[slot] = (uint8_t)((s->cur_accepted > 0u && !err) ? 1u : 0u);
    s->err[slot] = s->cur_errors;
    s->sum_frames = (uint16_t)(s->sum_frames + s->frames[slot]);
    s->sum_ok = (uint16_t)(s->sum_ok + s->ok[slot]);
    s->sum_err = (uint16_t)(s->sum_err + s->err[slot]);
    s->pos = (uint8_t)((slot + 1u) % PCW_APP_SUP_WINDOW);
    const bool any = s->cur_frames > 0u;
    const pcw_app_check_t cause = s->cur_cause;
    s->cur_frames = 0u;
    s->cur_accepted = 0u;
    s->cur_errors = 0u;
    s->cur_cause = PCW_APP_CHECK_NONE;

    /* The rate is judged on half a window at least: a start-up burst of a few frames is not a
     * second sender (the repeated-counter and sequence errors catch a take-over sooner). */
    const bool too_fast = rate_check && s->filled >= PCW_APP_SUP_WINDOW / 2u &&
                          s->sum_frames > s->filled + PCW_APP_SUP_RATE_SLACK;
    if (s->invalid_pending) {
        s->invalid_pending = false; /* turned INVALID at a frame of this cycle: report it now */
        return true;
    }
    const bool too_many_errors = s->sum_err > PCW_APP_SUP_MAX_ERR_VALID;
    switch (s->state) {
    case PCW_APP_SUP_NODATA:
        if (any) {
            s->state = PCW_APP_SUP_INIT;
        }
        break;
    case PCW_APP_SUP_INIT:
    case PCW_APP_SUP_VALID:
        if (too_fast || too_many_errors) {
            s->state = PCW_APP_SUP_INVALID;
            s->cause = too_fast ? PCW_APP_CHECK_RATE
                                : (cause != PCW_APP_CHECK_NONE ? cause : s->last_cause);
            s->invalid_count++;
            return true;
        }
        if (s->state == PCW_APP_SUP_INIT && s->sum_ok >= PCW_APP_SUP_MIN_OK_INIT &&
            s->sum_err == 0u) {
            s->state = PCW_APP_SUP_VALID;
        }
        break;
    default: /* INVALID */
        if (!too_fast && s->sum_err == 0u && s->sum_ok >= PCW_APP_SUP_MIN_OK_INVALID) {
            s->state = PCW_APP_SUP_VALID;
            s->cause = PCW_APP_CHECK_NONE;
        }
        break;
    }
    if (cause != PCW_APP_CHECK_NONE) {
        s->last_cause = cause;
    }
    return false;
}
