/*
 * test_app_m4.c - the firmware's logic (application + core + generated CAN code + E2E, the very
 * objects of `make firmware`) on the Cortex-M4F in QEMU, without the board's drivers.
 *
 * A host and four drives are simulated on the frame level: heartbeats every 50 ms, drive states
 * every cycle from a kinematic plant that follows the application's reference exactly (as in
 * tests/c/app), frames built with the generated pack functions and protected with pcw_e2e.
 * Scenario: boot -> IDLE, ENABLE (MIFDC, compensation, limits) -> ENABLED, a 0.4 m / 0.2 m move
 * planned on board -> MOVING -> DONE, back in ENABLED near the goal. Every frame the application
 * sends is CRC-checked, every drive torque is within the actuator limits.
 * SysTick (with -icount shift=0) measures the instructions of every pcw_app_step(), including the
 * cycles in which the planner runs; printed as BENCH lines for bench_merge.py.
 */
#include <math.h>
#include <stdint.h>

#include "pcw/pcw_app.h"
#include "pcw/pcw_kin.h"
#include "pcw_can.h"
#include "pcw_e2e.h"
#include "semihost.h"
#include "tgt_check.h"

#define SYST_CSR (*(volatile uint32_t *)0xE000E010u)
#define SYST_RVR (*(volatile uint32_t *)0xE000E014u)
#define SYST_CVR (*(volatile uint32_t *)0xE000E018u)
#define SYST_MAX 0x00FFFFFFu
/* QEMU mps2: SysTick at 25 MHz, -icount shift=0: 1 instruction per ns -> 40 per count. The
 * benchmark calibrates this; here it is checked once against a loop of known length. */
#define CAL_ITER 100000u

static pcw_app_t s_app;
static pcw_e2e_tx_t s_tx_hb, s_tx_cmd, s_tx_goal, s_tx_drive[4];
static uint64_t s_now;
static float s_phi[4];
static float s_qd[8];
static pcw_vec3_t s_pose;
static uint32_t s_tx_frames, s_tx_bad_crc, s_torque_over, s_tlim_over;
static float s_t_lim[8];
static float s_tau_seen; /* largest |torque| commanded: the checks above are not vacuous */
static float s_tau_max[2];
static uint32_t s_step_max, s_step_plan_max, s_step_noplan_max;
static uint64_t s_step_sum;
static uint32_t s_steps;
static float s_ipt;

__attribute__((noinline)) static void spin(uint32_t n)
{
    __asm__ volatile("1: subs %0, %0, #1\n\tbne 1b" : "+r"(n) : : "cc");
}

static uint32_t ticks_between(uint32_t t0, uint32_t t1)
{
    return (t0 - t1) & SYST_MAX;
}

static void push(uint32_t id, const uint8_t *buf, uint8_t len)
{
    pcw_can_frame_t f = {0};
    f.id = id;
    f.len = len;
    for (uint8_t i = 0; i < len; ++i) {
        f.data[i] = buf[i];
    }
    tgt_check_status("pcw_app_rx_push", pcw_app_rx_push(&s_app, &f, s_now));
}

static int16_t raw_s(float v, float scale)
{
    return (int16_t)lrintf(v / scale);
}

static void send_heartbeat(void)
{
    uint8_t buf[8] = {0};
    struct pcw_can_host_heartbeat_t m = {0};
    tgt_check_true("heartbeat pack",
                   pcw_can_host_heartbeat_pack(buf, &m, 8) == PCW_CAN_HOST_HEARTBEAT_LENGTH);
    (void)pcw_e2e_tx_protect(&s_tx_hb, PCW_CAN_HOST_HEARTBEAT_FRAME_ID, buf,
                             PCW_CAN_HOST_HEARTBEAT_LENGTH);
    push(PCW_CAN_HOST_HEARTBEAT_FRAME_ID, buf, PCW_CAN_HOST_HEARTBEAT_LENGTH);
}

static void send_command(uint8_t cmd)
{
    uint8_t buf[8] = {0};
    struct pcw_can_host_command_t m = {0};
    m.command = cmd;
    m.scheme = (uint8_t)PCW_DIST_SCHEME_MIFDC;
    m.compensation = 1u;
    m.torque_limits = 1u;
    tgt_check_true("command pack",
                   pcw_can_host_command_pack(buf, &m, 8) == PCW_CAN_HOST_COMMAND_LENGTH);
    (void)pcw_e2e_tx_protect(&s_tx_cmd, PCW_CAN_HOST_COMMAND_FRAME_ID, buf,
                             PCW_CAN_HOST_COMMAND_LENGTH);
    push(PCW_CAN_HOST_COMMAND_FRAME_ID, buf, PCW_CAN_HOST_COMMAND_LENGTH);
}

static void send_goal(float x, float y, float theta, float dur)
{
    uint8_t buf[8] = {0};
    struct pcw_can_host_move_goal_t m = {0};
    m.x = raw_s(x, PCW_WIRE_HOST_MOVE_GOAL_X_SCALE);
    m.y = raw_s(y, PCW_WIRE_HOST_MOVE_GOAL_Y_SCALE);
    m.theta = raw_s(theta, PCW_WIRE_HOST_MOVE_GOAL_THETA_SCALE);
    m.duration = (uint16_t)lrintf(dur / PCW_WIRE_HOST_MOVE_GOAL_DURATION_SCALE);
    tgt_check_true("goal pack",
                   pcw_can_host_move_goal_pack(buf, &m, 8) == PCW_CAN_HOST_MOVE_GOAL_LENGTH);
    (void)pcw_e2e_tx_protect(&s_tx_goal, PCW_CAN_HOST_MOVE_GOAL_FRAME_ID, buf,
                             PCW_CAN_HOST_MOVE_GOAL_LENGTH);
    push(PCW_CAN_HOST_MOVE_GOAL_FRAME_ID, buf, PCW_CAN_HOST_MOVE_GOAL_LENGTH);
}

static void send_drive_states(void)
{
    for (size_t i = 0; i < 4u; ++i) {
        uint8_t buf[8] = {0};
        struct pcw_can_drive1_state_t m = {0};
        m.steer_angle =
            raw_s(pcw_kin_wrap_angle(s_phi[i]), PCW_WIRE_DRIVE1_STATE_STEER_ANGLE_SCALE);
        m.roll_vel = raw_s(s_qd[2u * i], PCW_WIRE_DRIVE1_STATE_ROLL_VEL_SCALE);
        m.steer_vel = raw_s(s_qd[2u * i + 1u], PCW_WIRE_DRIVE1_STATE_STEER_VEL_SCALE);
        m.drive_status = 0u; /* OK (DriveStatus value table) */
        tgt_check_true("drive pack",
                       pcw_can_drive1_state_pack(buf, &m, 8) == PCW_CAN_DRIVE1_STATE_LENGTH);
        const uint32_t id = PCW_CAN_DRIVE1_STATE_FRAME_ID + (uint32_t)i;
        (void)pcw_e2e_tx_protect(&s_tx_drive[i], id, buf, PCW_CAN_DRIVE1_STATE_LENGTH);
        push(id, buf, PCW_CAN_DRIVE1_STATE_LENGTH);
    }
}

/* raw[0..3] are joints first_joint..first_joint+3 in qa order. Limits plus half an LSB (the
 * frame's 0.005 N m resolution). */
static void check_torques(const int16_t raw[4], int first_joint)
{
    for (int j = 0; j < 4; ++j) {
        const float tau = fabsf((float)raw[j] * PCW_WIRE_DRIVE_CMD12_TORQUE_ROLL1_SCALE);
        s_tau_seen = tau > s_tau_seen ? tau : s_tau_seen;
        if (tau > s_tau_max[(first_joint + j) % 2] + 0.0025f) {
            ++s_torque_over;
        }
        if (tau > s_t_lim[first_joint + j] + 0.0025f) {
            ++s_tlim_over; /* limits on: T_lim = min(actuator, Eq. 12) must hold */
        }
    }
}

static void drain_tx(void)
{
    pcw_can_frame_t f;
    while (pcw_app_tx_pop(&s_app, &f) == PCW_OK) {
        ++s_tx_frames;
        bool ok = false;
        if (f.len < 2u || pcw_e2e_verify(f.id, f.data, f.len, &ok) != PCW_OK || !ok) {
            ++s_tx_bad_crc;
        }
        if (f.id == PCW_CAN_DRIVE_CMD12_FRAME_ID) {
            struct pcw_can_drive_cmd12_t m;
            if (pcw_can_drive_cmd12_unpack(&m, f.data, f.len) == 0) {
                const int16_t raw[4] = {m.torque_roll1, m.torque_steer1, m.torque_roll2,
                                        m.torque_steer2};
                check_torques(raw, 0);
            }
        } else if (f.id == PCW_CAN_DRIVE_CMD34_FRAME_ID) {
            struct pcw_can_drive_cmd34_t m;
            if (pcw_can_drive_cmd34_unpack(&m, f.data, f.len) == 0) {
                const int16_t raw[4] = {m.torque_roll3, m.torque_steer3, m.torque_roll4,
                                        m.torque_steer4};
                check_torques(raw, 4);
            }
        }
    }
}

/* The drives follow the reference exactly: base twist from the reference, joint rates J_I xdot. */
static void plant(float dt)
{
    pcw_app_info_t info;
    if (pcw_app_get_info(&s_app, &info) != PCW_OK) {
        return;
    }
    const bool driving = info.state == PCW_APP_STATE_ENABLED ||
                         info.state == PCW_APP_STATE_MOVING ||
                         info.state == PCW_APP_STATE_STOPPING;
    const float c = cosf(s_pose.v[2]);
    const float s = sinf(s_pose.v[2]);
    pcw_vec3_t xb = {{0.0f, 0.0f, 0.0f}};
    if (driving) {
        xb.v[0] = c * info.ref.xd.v[0] + s * info.ref.xd.v[1];
        xb.v[1] = -s * info.ref.xd.v[0] + c * info.ref.xd.v[1];
        xb.v[2] = info.ref.xd.v[2];
    }
    pcw_params_t p;
    (void)pcw_app_get_params(&s_app, &p);
    pcw_kin_t k;
    if (pcw_kin_update(&k, &p, s_phi) != PCW_OK ||
        pcw_kin_joint_rates(&k, &xb, s_qd, NULL) != PCW_OK) {
        tgt_check_true("plant kinematics", false);
        return;
    }
    for (size_t i = 0; i < 4u; ++i) {
        s_phi[i] = pcw_kin_wrap_angle(s_phi[i] + s_qd[2u * i + 1u] * dt);
    }
    (void)pcw_kin_odom_step(&s_pose, &xb, dt);
}

static void cycle(void)
{
    const uint32_t period = s_app.sm.cfg.control_period_us;
    send_drive_states();
    if (s_now % 50000u < period) {
        send_heartbeat();
    }
    const bool planning = s_app.sm.planning;
    const uint32_t t0 = SYST_CVR;
    const pcw_status_t rc = pcw_app_step(&s_app, s_now, NULL);
    const uint32_t t1 = SYST_CVR;
    tgt_check_status("pcw_app_step", rc);
    const uint32_t n = (uint32_t)((float)ticks_between(t0, t1) * s_ipt);
    s_step_max = n > s_step_max ? n : s_step_max;
    if (planning || s_app.sm.planning) {
        s_step_plan_max = n > s_step_plan_max ? n : s_step_plan_max;
    } else {
        s_step_noplan_max = n > s_step_noplan_max ? n : s_step_noplan_max;
    }
    s_step_sum += n;
    ++s_steps;
    drain_tx();
    s_now += period;
    plant((float)period * 1e-6f);
}

static bool run_until(pcw_app_state_t st, uint32_t max_cycles)
{
    for (uint32_t i = 0; i < max_cycles; ++i) {
        if (s_app.sm.state == st) {
            return true;
        }
        cycle();
    }
    return s_app.sm.state == st;
}

int main(void)
{
    SYST_CSR = 0u;
    SYST_RVR = SYST_MAX;
    SYST_CVR = 0u;
    SYST_CSR = 5u;
    while (SYST_CVR == 0u) {
    }
    uint32_t t0 = SYST_CVR;
    spin(CAL_ITER);
    uint32_t t1 = SYST_CVR;
    s_ipt = (float)(2u * CAL_ITER) / (float)ticks_between(t0, t1);
    tgt_check_near("instructions per SysTick count", s_ipt, 40.0f, 0.5f);

    pcw_app_cfg_t cfg;
    pcw_app_cfg_default(&cfg);
    tgt_check_status("pcw_app_init", pcw_app_init(&s_app, &cfg));
    pcw_params_t p;
    (void)pcw_app_get_params(&s_app, &p);
    s_tau_max[0] = p.tau_roll_max;
    s_tau_max[1] = p.tau_steer_max;
    pcw_params_torque_limits(&p, s_t_lim);
    s_now = 1000u;

    tgt_check_true("BOOT -> IDLE", run_until(PCW_APP_STATE_IDLE, 5u));
    for (int i = 0; i < 5; ++i) {
        cycle();
    }
    send_command((uint8_t)PCW_APP_CMD_ENABLE);
    tgt_check_true("ENABLE -> ENABLED", run_until(PCW_APP_STATE_ENABLED, 5u));
    send_goal(0.4f, 0.2f, 0.0f, 0.0f);
    const uint32_t steps_before = s_steps;
    tgt_check_true("goal -> MOVING", run_until(PCW_APP_STATE_MOVING, 5000u));
    const uint32_t plan_cycles = s_steps - steps_before;
    tgt_check_true("move ends (ENABLED)", run_until(PCW_APP_STATE_ENABLED, 10000u));

    pcw_app_info_t info;
    tgt_check_status("pcw_app_get_info", pcw_app_get_info(&s_app, &info));
    tgt_check_true("goal DONE", info.goal_status == PCW_APP_GOAL_DONE);
    tgt_check_true("no fault", info.fault == PCW_APP_FAULT_NONE);
    tgt_check_near("plant at goal x", s_pose.v[0], 0.4f, 0.01f);
    tgt_check_near("plant at goal y", s_pose.v[1], 0.2f, 0.01f);
    tgt_check_near("odometry = plant x", info.pose.v[0], s_pose.v[0], 0.01f);
    pcw_app_counters_t cnt;
    tgt_check_status("pcw_app_get_counters", pcw_app_get_counters(&s_app, &cnt));
    tgt_check_true("no rejected frame", cnt.rx_rejects == 0u);
    tgt_check_true("frames sent", s_tx_frames > 0u);
    tgt_check_true("every frame's E2E CRC is valid", s_tx_bad_crc == 0u);
    tgt_check_true("no torque above the actuator limits", s_torque_over == 0u);
    tgt_check_true("no torque above T_lim (limits on)", s_tlim_over == 0u);
    tgt_check_true("the move commanded torque (> 0.1 N m)", s_tau_seen > 0.1f);

    sh_puts("app: ");
    sh_put_u32(s_steps);
    sh_puts(" steps, ");
    sh_put_u32(s_tx_frames);
    sh_puts(" frames sent, move T = ");
    sh_put_f32(info.move_duration);
    sh_puts(" s, max |torque| ");
    sh_put_f32(s_tau_seen);
    sh_puts(" N m, planned in ");
    sh_put_u32(plan_cycles);
    sh_puts(" cycles\nBENCH app_plan_cycles ");
    sh_put_u32(plan_cycles);
    sh_puts("\nBENCH app_step_max ");
    sh_put_u32(s_step_max);
    sh_puts("\nBENCH app_step_planning_max ");
    sh_put_u32(s_step_plan_max);
    sh_puts("\nBENCH app_step_no_planning_max ");
    sh_put_u32(s_step_noplan_max);
    sh_puts("\nBENCH app_step_mean ");
    sh_put_u32((uint32_t)(s_step_sum / (s_steps ? s_steps : 1u)));
    sh_puts("\n");
    return tgt_check_summary("application on Cortex-M4F (QEMU mps2-an386)");
}
