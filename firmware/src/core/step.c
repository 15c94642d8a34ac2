/*
 * The pure step function: see wmr/step.h for the contract and
 * docs/control.md for the laws, the scaler and the safety cases.
 */
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "wmr/rigid_model.h"
#include "wmr/scaler.h"
#include "wmr/step.h"

#define TWO_PI 6.28318530717958647692
#define RATE_CAP 1e3 /* no progress rate is ever larger (unbounded constraints) */
/* The rate may also fall as fast as a braking term lambda-dot V of this size
 * allows (a fraction of the feedback margin: docs/control.md). */
#define FAST_FALL_M_S2 0.5
/* Feed-forward torques below this fraction of the limit do not update the
 * mismatch estimate (the ratio is noise there). */
#define MISMATCH_MIN_FF 0.3

/* ---- names ------------------------------------------------------------------- */

const char *wmr_scaling_mode_name(wmr_scaling_mode m)
{
    switch (m) {
    case WMR_SCALING_OFF: return "off";
    case WMR_SCALING_PAPER: return "paper";
    case WMR_SCALING_ONLINE: return "online";
    case WMR_SCALING_TIME_OPTIMAL: return "time-optimal";
    }
    return "unknown";
}

const char *wmr_run_state_name(wmr_run_state s)
{
    switch (s) {
    case WMR_RUN_IDLE: return "IDLE";
    case WMR_RUN_RUNNING: return "RUNNING";
    case WMR_RUN_STOPPING: return "STOPPING";
    case WMR_RUN_DONE: return "DONE";
    case WMR_RUN_FAULT: return "FAULT";
    }
    return "unknown";
}

const char *wmr_fault_name(wmr_fault_code f)
{
    switch (f) {
    case WMR_FAULT_NONE: return "NONE";
    case WMR_FAULT_NONFINITE_INPUT: return "NONFINITE_INPUT";
    case WMR_FAULT_DT_RANGE: return "DT_RANGE";
    case WMR_FAULT_ENCODER_JUMP: return "ENCODER_JUMP";
    case WMR_FAULT_DRIVE: return "DRIVE";
    case WMR_FAULT_VELOCITY_RANGE: return "VELOCITY_RANGE";
    case WMR_FAULT_TRACKING: return "TRACKING";
    case WMR_FAULT_INFEASIBLE: return "INFEASIBLE";
    case WMR_FAULT_INTERNAL: return "INTERNAL";
    case WMR_FAULT_CYCLE_GAP: return "CYCLE_GAP";
    case WMR_FAULT_LATE_PERSISTENT: return "LATE_PERSISTENT";
    case WMR_FAULT_QUICK_STOP: return "QUICK_STOP";
    }
    return "unknown";
}

/* ---- configuration ----------------------------------------------------------- */

void wmr_step_config_defaults(wmr_step_config *cfg, const wmr_params *params, const wmr_plan *plan)
{
    memset(cfg, 0, sizeof *cfg);
    cfg->params = *params;
    if (plan != NULL) {
        cfg->plan = *plan;
    }
    cfg->mode = params->control.scaling;
    cfg->paper_use_eta_exact = (uint8_t)(params->control.paper_eta_exact != 0);
    cfg->settle_s = params->control.settle_s;
    /* three times the wheel speed of the path-speed cap, and never below 20 rad/s */
    cfg->max_wheel_speed_rad_s =
        fmax(20.0, 3.0 * params->control.max_speed_m_s / params->robot.wheel_radius_m);
    cfg->max_tracking_error_m = params->control.max_tracking_error_m;
    cfg->rate_accel_1_s = params->control.rate_accel_1_s;
    cfg->rate_decel_1_s = params->control.rate_decel_1_s;
    cfg->min_rate = params->control.min_rate;
    cfg->feedback_filter_s = params->control.feedback_filter_s;
    cfg->max_cycle_gap_s = params->loop.max_cycle_gap_s;
    cfg->max_late_stalls =
        (params->loop.max_late_stalls > 0) ? (uint32_t)params->loop.max_late_stalls : 0u;
    cfg->late_window_s = params->loop.late_window_s;
}

static int bad(char *err, size_t err_len, const char *field, double value, const char *expected)
{
    if (err != NULL && err_len > 0u) {
        (void)snprintf(err, err_len, "step config: %s = %.17g, expected %s", field, value,
                       expected);
    }
    return -EINVAL;
}

/* Profile speed V_j of the mode's time law. */
static double prof_v(const wmr_step_config *cfg, const wmr_step_state *st, uint32_t j)
{
    const wmr_plan_sample *k = &cfg->plan.samples[j];
    return (cfg->mode == WMR_SCALING_TIME_OPTIMAL) ? st->shave * k->sdot_opt_m_s
                                                   : k->sdot_nominal_m_s;
}

/* Profile time from sample j to j + 1. */
static double prof_dt(const wmr_step_config *cfg, const wmr_step_state *st, uint32_t j)
{
    if (cfg->mode == WMR_SCALING_TIME_OPTIMAL) {
        return 2.0 * cfg->plan.header.ds_m / (prof_v(cfg, st, j) + prof_v(cfg, st, j + 1u));
    }
    return cfg->plan.samples[j + 1u].t_nominal_s - cfg->plan.samples[j].t_nominal_s;
}

int wmr_step_set_pose(wmr_step_state *st, const double pose_f[3])
{
    if (!isfinite(pose_f[0]) || !isfinite(pose_f[1]) || !isfinite(pose_f[2])) {
        return -EINVAL;
    }
    st->pose[0] = pose_f[0];
    st->pose[1] = pose_f[1];
    st->pose[2] = pose_f[2];
    st->sin_th = sin(pose_f[2]);
    st->cos_th = cos(pose_f[2]);
    return 0;
}

static void preview_fill(wmr_step_state *st, const wmr_step_config *cfg);

static void reset_progress(wmr_step_state *st, const wmr_step_config *cfg)
{
    st->s_m = 0.0;
    st->sdot_m_s = 0.0;
    st->sddot_m_s2 = 0.0;
    st->tau_s = 0.0;
    st->rate = (cfg->mode == WMR_SCALING_PAPER) ? st->paper_rate : 1.0;
    st->rate_dot = 0.0;
    st->cursor = 0u;
    st->pcursor = 0u;
    st->ptau0 = 0.0;
    st->ptau1 = prof_dt(cfg, st, 0u);
    st->pv_next = 0u;
    st->pv_next_tau_s = 0.0;
    st->pv_head = 0u;
    st->pv_count = 0u;
    st->pv_blk_n = 0u;
    st->pv_blk_min = 0.0;
    st->pv_blk_tau_s = 0.0;
    st->time_s = 0.0;
    st->done_time_s = 0.0;
    st->fb_filt_nm[0] = st->fb_filt_nm[1] = 0.0;
    st->mismatch = 0.0;
    preview_fill(st, cfg);
}

int wmr_step_init(wmr_step_state *st, const wmr_step_config *cfg, char *err, size_t err_len)
{
    const wmr_params *p = &cfg->params;
    const wmr_plan *plan = &cfg->plan;
    const uint32_t n = plan->header.sample_count;
    if (plan->samples == NULL) {
        return bad(err, err_len, "plan.samples", 0.0, "a loaded plan (NULL given)");
    }
    if (n < WMR_PLAN_MIN_SAMPLES) {
        return bad(err, err_len, "plan.header.sample_count", (double)n, ">= 2");
    }
    if (!(plan->header.ds_m > 0.0)) {
        return bad(err, err_len, "plan.header.ds_m", plan->header.ds_m, "> 0");
    }
    if (!(p->loop.rate_hz > 0.0) || !isfinite(p->loop.rate_hz)) {
        return bad(err, err_len, "loop.rate_hz", p->loop.rate_hz, "> 0");
    }
    if (!(p->control.control_point_m > 0.0)) {
        return bad(err, err_len, "control.control_point_m", p->control.control_point_m,
                   "> 0 (the decoupling matrix of (2-13) is singular at 0)");
    }
    if (!(p->robot.wheel_radius_m > 0.0) || !(p->robot.half_width_m > 0.0) ||
        !(p->robot.gear_ratio > 0.0)) {
        return bad(err, err_len, "robot.wheel_radius_m", p->robot.wheel_radius_m,
                   "> 0, with half_width_m > 0 and gear_ratio > 0");
    }
    if (p->drive.encoder_counts_per_rev <= 0) {
        return bad(err, err_len, "drive.encoder_counts_per_rev",
                   (double)p->drive.encoder_counts_per_rev, "> 0");
    }
    if (!(p->control.kp_1_s2 >= 0.0) || !(p->control.kd_1_s >= 0.0)) {
        return bad(err, err_len, "control.kp_1_s2", p->control.kp_1_s2, ">= 0 (and kd_1_s >= 0)");
    }
    if (!(p->robot.tau_min_nm < 0.0) || !(p->robot.tau_max_nm > 0.0)) {
        return bad(err, err_len, "robot.tau_max_nm", p->robot.tau_max_nm,
                   "> 0 with tau_min_nm < 0");
    }
    if ((unsigned)cfg->mode > (unsigned)WMR_SCALING_TIME_OPTIMAL) {
        return bad(err, err_len, "mode", (double)cfg->mode, "off, paper, online or time-optimal");
    }
    if (!(cfg->max_wheel_speed_rad_s > 0.0) || !(cfg->rate_decel_1_s > 0.0) ||
        !(cfg->rate_accel_1_s > 0.0) || !(cfg->settle_s >= 0.0) || !(cfg->min_rate >= 0.0) ||
        !(cfg->feedback_filter_s >= 0.0) || !isfinite(cfg->max_tracking_error_m)) {
        return bad(err, err_len, "max_wheel_speed_rad_s", cfg->max_wheel_speed_rad_s,
                   "> 0, with rate_accel_1_s, rate_decel_1_s > 0 and settle_s, min_rate, "
                   "feedback_filter_s >= 0");
    }
    if (!(cfg->max_cycle_gap_s >= 0.0) || !isfinite(cfg->max_cycle_gap_s)) {
        return bad(err, err_len, "max_cycle_gap_s", cfg->max_cycle_gap_s, ">= 0 and finite");
    }
    if (cfg->max_late_stalls < 1u || !(cfg->late_window_s > 0.0) || !isfinite(cfg->late_window_s)) {
        return bad(err, err_len, "late_window_s", cfg->late_window_s,
                   "> 0 and finite, with max_late_stalls >= 1");
    }
    if (cfg->mode == WMR_SCALING_TIME_OPTIMAL &&
        (plan->header.flags & WMR_PLAN_FLAG_HAS_OPTIMAL) == 0u) {
        return bad(err, err_len, "plan.header.flags", (double)plan->header.flags,
                   "HAS_OPTIMAL for mode time-optimal");
    }
    const double eta = cfg->paper_use_eta_exact ? plan->header.eta_exact : plan->header.eta_paper;
    if (cfg->mode == WMR_SCALING_PAPER && !(eta > 0.0 && isfinite(eta))) {
        return bad(err, err_len, cfg->paper_use_eta_exact ? "plan.header.eta_exact"
                                                          : "plan.header.eta_paper",
                   eta, "> 0");
    }
    double peak_v = 0.0, peak_a = 0.0;
    for (uint32_t j = 0; j < n; ++j) {
        const wmr_plan_sample *k = &plan->samples[j];
        peak_v = fmax(peak_v, k->sdot_nominal_m_s);
        peak_a = fmax(peak_a, fabs(k->sddot_nominal_m_s2));
        if (j + 1u < n) {
            const double dtn = plan->samples[j + 1u].t_nominal_s - k->t_nominal_s;
            if (!(dtn > 0.0)) {
                return bad(err, err_len, "plan.samples[].t_nominal_s", k->t_nominal_s,
                           "strictly increasing");
            }
            if (cfg->mode == WMR_SCALING_TIME_OPTIMAL &&
                !(k->sdot_opt_m_s + plan->samples[j + 1u].sdot_opt_m_s > 0.0)) {
                return bad(err, err_len, "plan.samples[].sdot_opt_m_s", k->sdot_opt_m_s,
                           "no two neighbouring zeros (the profile would stop)");
            }
        }
    }

    wmr_step_state s;
    memset(&s, 0, sizeof s);
    wmr_rigid_model m;
    wmr_rigid_model_init(&p->robot, &m);
    s.m_eff_kg = m.m_eff_kg;
    s.i_eff_kgm2 = m.i_eff_kgm2;
    s.rad_per_count = TWO_PI / ((double)p->drive.encoder_counts_per_rev * p->robot.gear_ratio);
    s.dt_nominal_s = 1.0 / p->loop.rate_hz;
    s.dt_tolerance_s = fmax(cfg->max_cycle_gap_s, 2.0 * s.dt_nominal_s);
    s.late_leak_1_s = (double)cfg->max_late_stalls / cfg->late_window_s;
    double rate = eta;
    if (peak_v > 0.0) {
        rate = fmin(rate, p->control.max_speed_m_s / peak_v);
    }
    if (peak_a > 0.0) {
        rate = fmin(rate, sqrt(p->control.max_accel_m_s2 / peak_a));
    }
    s.paper_rate = rate;
    s.profile_peak_speed_m_s = peak_v;
    {
        /* time-optimal: the profile is followed as planned (factor 1). The plan's
         * profile uses the full limits; the feedback margin is kept by the online
         * guard (guard_limits), only where the torque binds. A uniform shave of
         * sqrt((limit - margin) / limit) used to slow the whole profile, also its
         * stretches at the speed and acceleration caps, where the torque has room
         * (docs/time-optimal.md: a 5 N m margin cost 9.7 % instead of 1.6 %). */
        s.shave = 1.0;
    }
    {
        /* preview stride: the samples a look-ahead of 1 / rate_decel can span at the
         * profile's peak speed fit in half the queue */
        double vmax = 0.0;
        for (uint32_t j = 0; j < n; ++j) {
            vmax = fmax(vmax, (cfg->mode == WMR_SCALING_TIME_OPTIMAL)
                                  ? s.shave * plan->samples[j].sdot_opt_m_s
                                  : plan->samples[j].sdot_nominal_m_s);
        }
        const double span = vmax / (cfg->rate_decel_1_s * plan->header.ds_m) + 2.0;
        const double stride = ceil(span / (0.5 * (double)WMR_STEP_PREVIEW_CAP));
        s.pv_stride = (stride > 1.0) ? (uint32_t)fmin(stride, (double)n) : 1u;
        /* a cycle visits the samples it passes (cursors, preview): refuse a plan
         * so dense that a nominal period passes more than the bound */
        const double rate_max = (cfg->mode == WMR_SCALING_PAPER) ? fmax(1.0, rate) : 1.0;
        const double per_period = rate_max * vmax * s.dt_nominal_s / plan->header.ds_m;
        if (per_period > (double)WMR_STEP_MAX_SAMPLES_PER_PERIOD) {
            if (err != NULL && err_len > 0u) {
                (void)snprintf(err, err_len,
                               "step config: plan.header.sample_count = %lu (ds_m = %.3g): at the "
                               "profile's peak speed %.3g m/s one %.3g s period passes %.0f samples, "
                               "at most %u (WMR_STEP_MAX_SAMPLES_PER_PERIOD): resample the plan to "
                               "at most %.0f samples",
                               (unsigned long)n, plan->header.ds_m, rate_max * vmax, s.dt_nominal_s,
                               per_period, WMR_STEP_MAX_SAMPLES_PER_PERIOD,
                               floor((double)(n - 1u) * (double)WMR_STEP_MAX_SAMPLES_PER_PERIOD /
                                     per_period) + 1.0);
            }
            return -EINVAL;
        }
    }
    s.run_state = WMR_RUN_IDLE;
    s.fault_code = WMR_FAULT_NONE;
    (void)wmr_step_set_pose(&s, plan->header.start_pose);
    reset_progress(&s, cfg);
    *st = s;
    return 0;
}

/* ---- dead-reckoning (Fig. 4) ---------------------------------------------------- */

/* sin(x)/x and the rotation by a small angle, without libm for |x| < 0.05. */
static double sinc(double x)
{
    const double x2 = x * x;
    if (x2 < 2.5e-3) {
        return 1.0 - x2 / 6.0 + x2 * x2 / 120.0;
    }
    return sin(x) / x;
}

static void rotate(double *s, double *c, double d)
{
    const double d2 = d * d;
    const double cd = 1.0 - d2 / 2.0 + d2 * d2 / 24.0 - d2 * d2 * d2 / 720.0;
    const double sd = d * (1.0 - d2 / 6.0 + d2 * d2 / 120.0 - d2 * d2 * d2 / 5040.0);
    const double s1 = *s * cd + *c * sd;
    const double c1 = *c * cd - *s * sd;
    const double norm = 1.5 - 0.5 * (s1 * s1 + c1 * c1); /* one Newton step to |(s, c)| = 1 */
    *s = s1 * norm;
    *c = c1 * norm;
}

/* Returns a fault code (0 if none). Updates the pose and wheel speeds. */
static wmr_fault_code odometry(wmr_step_state *st, const wmr_step_config *cfg,
                               const wmr_step_inputs *in, double dt_s)
{
    const double R = cfg->params.robot.wheel_radius_m;
    const double la = cfg->params.robot.half_width_m;
    double dphi[WMR_WHEELS] = {0.0, 0.0};
    wmr_fault_code fault = WMR_FAULT_NONE;
    wmr_velocity_source src = WMR_VEL_DIFFERENCE;
    const double max_counts = cfg->max_wheel_speed_rad_s * dt_s / st->rad_per_count + 2.0;
    for (unsigned i = 0; i < WMR_WHEELS; ++i) {
        const int fresh = (in->fresh_mask >> i) & 1u;
        if (!st->have_counts) {
            if (fresh) {
                st->last_counts[i] = in->position_counts[i];
            }
            continue;
        }
        if (!fresh) {
            dphi[i] = st->wheel_speed_rad_s[i] * dt_s; /* predicted, corrected when fresh */
            st->pred_rad[i] += dphi[i];
            src = WMR_VEL_PREDICTED;
            continue;
        }
        /* wrap-safe: the difference modulo 2^32, read as signed */
        const uint32_t du = (uint32_t)in->position_counts[i] - (uint32_t)st->last_counts[i];
        const int32_t dc = (du <= 0x7fffffffu) ? (int32_t)du : -(int32_t)(~du) - 1;
        st->last_counts[i] = in->position_counts[i];
        if (fabs((double)dc) > max_counts + fabs(st->pred_rad[i]) / st->rad_per_count) {
            fault = WMR_FAULT_ENCODER_JUMP; /* the jump is not integrated */
            st->pred_rad[i] = 0.0;
            continue;
        }
        st->wheel_counts[i] += dc;
        dphi[i] = (double)dc * st->rad_per_count - st->pred_rad[i];
        st->pred_rad[i] = 0.0;
        if (in->velocity_valid) {
            const double w = (double)in->velocity_counts_s[i] * st->rad_per_count;
            if (fabs(w) > cfg->max_wheel_speed_rad_s) {
                fault = WMR_FAULT_VELOCITY_RANGE;
            } else {
                st->wheel_speed_rad_s[i] = w;
            }
            if (src == WMR_VEL_DIFFERENCE) {
                src = WMR_VEL_DRIVE;
            }
        } else {
            st->wheel_speed_rad_s[i] = dphi[i] / dt_s;
        }
    }
    if (!st->have_counts) {
        st->have_counts = (uint8_t)((in->fresh_mask & 3u) == 3u);
        st->vel_source = WMR_VEL_NONE;
        return WMR_FAULT_NONE;
    }
    st->vel_source = src;
    /* (2-11): distance and heading change of the body centre */
    const double dd = 0.5 * R * (dphi[0] + dphi[1]);
    const double dth = 0.5 * R * (dphi[0] - dphi[1]) / la;
    /* exact arc: chord of length dd sinc(dth/2) along the mid heading */
    double sm = st->sin_th, cm = st->cos_th;
    const int big = fabs(dth) > 0.05;
    if (big) {
        sm = sin(st->pose[2] + 0.5 * dth);
        cm = cos(st->pose[2] + 0.5 * dth);
    } else {
        rotate(&sm, &cm, 0.5 * dth);
    }
    const double chord = dd * sinc(0.5 * dth);
    st->pose[0] += -chord * sm;
    st->pose[1] += chord * cm;
    st->pose[2] += dth;
    if (big) {
        st->sin_th = sin(st->pose[2]);
        st->cos_th = cos(st->pose[2]);
    } else {
        st->sin_th = sm;
        st->cos_th = cm;
        rotate(&st->sin_th, &st->cos_th, 0.5 * dth);
    }
    st->v_m_s = 0.5 * R * (st->wheel_speed_rad_s[0] + st->wheel_speed_rad_s[1]);
    st->w_rad_s = 0.5 * R * (st->wheel_speed_rad_s[0] - st->wheel_speed_rad_s[1]) / la;
    return fault;
}

/* ---- scaler ------------------------------------------------------------------- */

typedef struct limits {
    double lo[WMR_WHEELS], hi[WMR_WHEELS];
    double margin_nm;
} limits;

static void guard_limits(const wmr_step_state *st, const wmr_step_config *cfg, limits *l)
{
    /* the configured margin only, so that the preview's entries (computed when
     * they enter the look-ahead) stay valid; the model mismatch measured by the
     * feedback is applied when the rate limit is used (wmr_step) */
    const double m = cfg->params.control.feedback_margin_nm;
    (void)st;
    l->margin_nm = m;
    for (unsigned i = 0; i < WMR_WHEELS; ++i) {
        l->hi[i] = cfg->params.robot.tau_max_nm - m;
        l->lo[i] = cfg->params.robot.tau_min_nm + m;
    }
}

/* Largest progress rate at sample j (rate constant) with speed and accel caps. */
static double rate_at_sample(const wmr_step_state *st, const wmr_step_config *cfg, uint32_t j,
                             const limits *l)
{
    const uint32_t n = cfg->plan.header.sample_count;
    const wmr_plan_sample *k = &cfg->plan.samples[j];
    const double v = prof_v(cfg, st, j);
    double acc[2];
    unsigned na = 0;
    if (cfg->mode == WMR_SCALING_TIME_OPTIMAL) {
        const double inv2ds = 0.5 / cfg->plan.header.ds_m;
        if (j > 0u) {
            const double vp = prof_v(cfg, st, j - 1u);
            acc[na++] = (v * v - vp * vp) * inv2ds;
        }
        if (j + 1u < n) {
            const double vn = prof_v(cfg, st, j + 1u);
            acc[na++] = (vn * vn - v * v) * inv2ds;
        }
    } else {
        acc[na++] = k->sddot_nominal_m_s2;
    }
    double cap = RATE_CAP;
    if (v > 0.0) {
        cap = fmin(cap, cfg->params.control.max_speed_m_s / v);
    }
    for (unsigned a = 0; a < na; ++a) {
        if (fabs(acc[a]) > 0.0) {
            cap = fmin(cap, sqrt(cfg->params.control.max_accel_m_s2 / fabs(acc[a])));
        }
    }
    /* time-optimal: a profile that already keeps the caps at this sample (it was
     * planned with them) needs no cap entry: the target rate 1 keeps them, and the
     * model-mismatch guard, which divides the preview's rate, must not slow the
     * stretches at the speed or acceleration cap, where the torque has room */
    const int cap_in_profile = cfg->mode == WMR_SCALING_TIME_OPTIMAL && cap >= 1.0 - 1e-9;
    double r = cap_in_profile ? RATE_CAP : cap;
    for (unsigned a = 0; a < na; ++a) {
        for (unsigned i = 0; i < WMR_WHEELS; ++i) {
            /* rate constant, and rate falling at the preview slope (d rate / d tau = -g,
             * so sddot gains -g rate V: a term linear in the rate) */
            const double q = k->a_nm_s2_m[i] * acc[a] + k->b_nm_s2_m2[i] * v * v;
            const double p0 = k->c_nm_s_m[i] * v;
            const double p1 = p0 - k->a_nm_s2_m[i] * cfg->rate_decel_1_s * v;
            r = fmin(r, wmr_max_rate(q, p0, k->d_nm[i], l->lo[i], l->hi[i], r));
            r = fmin(r, wmr_max_rate(q, p1, k->d_nm[i], l->lo[i], l->hi[i], r));
        }
    }
    return r;
}

/* Push the samples whose profile time is within horizon into the monotonic
 * min-queue. Each sample is pushed once per run: O(1) amortised, and per cycle
 * the samples the horizon passes in that cycle (bounded at init). */
static void preview_push(wmr_step_state *st, const wmr_step_config *cfg, const limits *l,
                         double horizon)
{
    const uint32_t n = cfg->plan.header.sample_count;
    const double g = cfg->rate_decel_1_s;
    while (st->pv_next < n && st->pv_next_tau_s <= horizon) {
        const uint32_t j = st->pv_next;
        const double r = rate_at_sample(st, cfg, j, l);
        ++st->visited;
        if (st->pv_blk_n == 0u || r < st->pv_blk_min) {
            st->pv_blk_min = r;
        }
        if (st->pv_blk_n == 0u) {
            st->pv_blk_tau_s = st->pv_next_tau_s;
        }
        ++st->pv_blk_n;
        if (j + 1u < n) {
            st->pv_next_tau_s += prof_dt(cfg, st, j);
        }
        st->pv_next = j + 1u;
        if (st->pv_blk_n < st->pv_stride && j + 1u < n) {
            continue;
        }
        st->pv_blk_n = 0u;
        const double key = st->pv_blk_min + g * st->pv_blk_tau_s;
        uint32_t back = (st->pv_head + st->pv_count - 1u) % WMR_STEP_PREVIEW_CAP;
        while (st->pv_count > 0u && st->pv_key[back] >= key) {
            --st->pv_count;
            back = (st->pv_head + st->pv_count - 1u) % WMR_STEP_PREVIEW_CAP;
        }
        if (st->pv_count == WMR_STEP_PREVIEW_CAP) {
            st->pv_idx[back] = j; /* full (not expected): merge into the last entry */
            st->pv_key[back] = fmin(st->pv_key[back], key);
        } else {
            const uint32_t slot = (st->pv_head + st->pv_count) % WMR_STEP_PREVIEW_CAP;
            st->pv_idx[slot] = j;
            st->pv_key[slot] = key;
            ++st->pv_count;
        }
    }
}

/* Look-ahead of the preview at profile time tau: the rate is <= 1 plus the
 * recovery, so the slope g brings it to 0 within 1 / g. */
static double preview_horizon(const wmr_step_config *cfg, double tau_s)
{
    return tau_s + 1.0 / cfg->rate_decel_1_s;
}

/* Push the samples entering the look-ahead, drop the passed ones, and return
 * the preview's admissible rate at tau_s. The look-ahead at the start (its
 * largest part) is filled before the run, by preview_fill. */
static double preview(wmr_step_state *st, const wmr_step_config *cfg, const limits *l)
{
    const double g = cfg->rate_decel_1_s;
    preview_push(st, cfg, l, preview_horizon(cfg, st->tau_s));
    /* a sample leaves the queue once the interval after it is passed too, so that
     * both ends of the current interval bound the rate */
    while (st->pv_count > 0u && st->pv_idx[st->pv_head] < st->pcursor) {
        st->pv_head = (st->pv_head + 1u) % WMR_STEP_PREVIEW_CAP;
        --st->pv_count;
    }
    return (st->pv_count > 0u) ? st->pv_key[st->pv_head] - g * st->tau_s : RATE_CAP;
}

/* Fill the look-ahead of the start (tau = 0) before the run: the only part of
 * the preview whose size grows with the plan's sample density (a plan that
 * fits the look-ahead is pushed whole). Runs in wmr_step_init and at RESET,
 * never in a RUNNING cycle. */
static void preview_fill(wmr_step_state *st, const wmr_step_config *cfg)
{
    if (cfg->mode != WMR_SCALING_ONLINE && cfg->mode != WMR_SCALING_TIME_OPTIMAL) {
        return;
    }
    limits lim;
    guard_limits(st, cfg, &lim);
    preview_push(st, cfg, &lim, preview_horizon(cfg, 0.0));
}

/* Profile s(tau) on interval pcursor: cubic Hermite through (tau_j, s_j, V_j)
 * and (tau_j+1, s_j+1, V_j+1); exact for constant acceleration. */
static void profile_eval(const wmr_step_state *st, const wmr_step_config *cfg, double *s,
                         double *ds_dtau, double *d2s_dtau2)
{
    const uint32_t j = st->pcursor;
    const double h = st->ptau1 - st->ptau0;
    const double u = fmin(1.0, fmax(0.0, (st->tau_s - st->ptau0) / h));
    const double s0 = cfg->plan.samples[j].s_m, s1 = cfg->plan.samples[j + 1u].s_m;
    const double v0 = prof_v(cfg, st, j) * h, v1 = prof_v(cfg, st, j + 1u) * h;
    const double u2 = u * u, u3 = u2 * u;
    *s = (2.0 * u3 - 3.0 * u2 + 1.0) * s0 + (u3 - 2.0 * u2 + u) * v0 +
         (-2.0 * u3 + 3.0 * u2) * s1 + (u3 - u2) * v1;
    *s = fmin(s1, fmax(s0, *s));
    *ds_dtau = ((6.0 * u2 - 6.0 * u) * (s0 - s1) + (3.0 * u2 - 4.0 * u + 1.0) * v0 +
                (3.0 * u2 - 2.0 * u) * v1) / h;
    *ds_dtau = fmax(0.0, *ds_dtau);
    *d2s_dtau2 = ((12.0 * u - 6.0) * (s0 - s1) + (6.0 * u - 4.0) * v0 + (6.0 * u - 2.0) * v1) /
                 (h * h);
}

/* ---- reference at s ------------------------------------------------------------- */

typedef struct ref {
    double x, y, th, tx, ty, kappa, dkappa;
    double a[WMR_WHEELS], b[WMR_WHEELS], c[WMR_WHEELS], d[WMR_WHEELS];
} ref;

static void advance_cursor(wmr_step_state *st, const wmr_step_config *cfg)
{
    const uint32_t last = cfg->plan.header.sample_count - 2u; /* last interval */
    while (st->cursor < last && st->s_m >= cfg->plan.samples[st->cursor + 1u].s_m) {
        ++st->cursor;
        ++st->visited;
    }
}

static void reference_at(const wmr_step_state *st, const wmr_step_config *cfg, ref *r)
{
    const wmr_plan_sample *k = &cfg->plan.samples[st->cursor];
    const wmr_plan_sample *k1 = k + 1;
    const double dl = st->s_m - k->s_m;
    const double f = fmin(1.0, fmax(0.0, dl / cfg->plan.header.ds_m));
    r->x = k->x_m + dl * (k->dx_ds + 0.5 * dl * k->d2x_ds2_1_m);
    r->y = k->y_m + dl * (k->dy_ds + 0.5 * dl * k->d2y_ds2_1_m);
    r->th = k->theta_rad + dl * (k->dtheta_ds_1_m + 0.5 * dl * k->d2theta_ds2_1_m2);
    const double tx = k->dx_ds + dl * k->d2x_ds2_1_m;
    const double ty = k->dy_ds + dl * k->d2y_ds2_1_m;
    const double inv = 1.0 / sqrt(tx * tx + ty * ty);
    r->tx = tx * inv; /* -sin(theta_r) */
    r->ty = ty * inv; /*  cos(theta_r) */
    r->kappa = k->dtheta_ds_1_m + dl * k->d2theta_ds2_1_m2;
    r->dkappa = k->d2theta_ds2_1_m2;
    for (unsigned i = 0; i < WMR_WHEELS; ++i) {
        r->a[i] = k->a_nm_s2_m[i] + f * (k1->a_nm_s2_m[i] - k->a_nm_s2_m[i]);
        r->b[i] = k->b_nm_s2_m2[i] + f * (k1->b_nm_s2_m2[i] - k->b_nm_s2_m2[i]);
        r->c[i] = k->c_nm_s_m[i] + f * (k1->c_nm_s_m[i] - k->c_nm_s_m[i]);
        r->d[i] = k->d_nm[i] + f * (k1->d_nm[i] - k->d_nm[i]);
    }
}

/* The controlled point (2-13) at distance L ahead, its velocity and, for the
 * reference, acceleration: p = (x, y) + L t, t = (-sin th, cos th), n = (-cos th, -sin th). */
static void point_kin(double x, double y, double tx, double ty, double L, double v, double w,
                      double p[2], double pd[2])
{
    p[0] = x + L * tx;
    p[1] = y + L * ty;
    pd[0] = v * tx - L * w * ty;
    pd[1] = v * ty + L * w * tx;
}

/* ---- the step ---------------------------------------------------------------------- */

static void enter_fault(wmr_step_state *st, wmr_fault_code f)
{
    if (st->run_state != WMR_RUN_FAULT) {
        st->fault_code = f;
    }
    st->run_state = WMR_RUN_FAULT;
}

static void advance_profile(wmr_step_state *st, const wmr_step_config *cfg)
{
    const uint32_t last = cfg->plan.header.sample_count - 2u;
    while (st->tau_s >= st->ptau1 && st->pcursor < last) {
        ++st->pcursor;
        ++st->visited;
        st->ptau0 = st->ptau1;
        st->ptau1 = st->ptau0 + prof_dt(cfg, st, st->pcursor);
    }
}

/* The dt checks (docs/control.md, "Late cycles"): non-finite or shorter than
 * half a period is a broken clock; longer than 2 periods is a late cycle, run
 * with its dt and counted, up to the tolerance (CYCLE_GAP beyond it) and up to
 * max_late_stalls worst-case stalls' drift per late_window_s (a leaky load, each
 * late cycle weighted by its drift, (dt / tolerance)^2: LATE_PERSISTENT beyond).
 * Returns the dt the cycle integrates with, inside [dt_nominal / 2, tolerance]. */
static double check_dt(wmr_step_state *st, const wmr_step_config *cfg, double dt_s)
{
    const double lo = 0.5 * st->dt_nominal_s, hi = st->dt_tolerance_s;
    if (!isfinite(dt_s)) {
        enter_fault(st, WMR_FAULT_NONFINITE_INPUT);
        return st->dt_nominal_s;
    }
    st->max_dt_s = fmax(st->max_dt_s, dt_s);
    if (dt_s < lo) {
        enter_fault(st, WMR_FAULT_DT_RANGE);
        return lo;
    }
    const double dt = fmin(dt_s, hi);
    st->late_load = fmax(0.0, st->late_load - dt * st->late_leak_1_s);
    if (dt_s > 2.0 * st->dt_nominal_s) {
        const double w = dt / hi; /* drift ~ dt^2: a stall of the tolerance weighs 1 */
        st->late_cycles++;
        st->late_load += w * w;
        if (dt_s > hi) {
            enter_fault(st, WMR_FAULT_CYCLE_GAP);
        } else if (st->late_load > (double)cfg->max_late_stalls) {
            enter_fault(st, WMR_FAULT_LATE_PERSISTENT);
        }
    }
    return dt;
}

void wmr_step(wmr_step_state *st, const wmr_step_config *cfg, const wmr_step_inputs *in,
              double dt_s, wmr_step_outputs *out)
{
    const wmr_params *p = &cfg->params;
    const uint32_t n = cfg->plan.header.sample_count;
    st->cycle++;
    st->visited = 0u;

    /* 1. input checks */
    const double dt = check_dt(st, cfg, dt_s);
    if (in->fault_flags != 0u) {
        enter_fault(st, WMR_FAULT_DRIVE);
    }

    /* 2. dead-reckoning */
    const wmr_fault_code of = odometry(st, cfg, in, dt);
    if (of != WMR_FAULT_NONE) {
        enter_fault(st, of);
    }

    /* 3. commands and path progress */
    switch (in->command) {
    case WMR_CMD_START:
        if (st->run_state == WMR_RUN_IDLE) {
            st->run_state = WMR_RUN_RUNNING;
        }
        break;
    case WMR_CMD_STOP:
        if (st->run_state == WMR_RUN_RUNNING) {
            st->run_state = WMR_RUN_STOPPING;
        } else if (st->run_state == WMR_RUN_IDLE) {
            st->run_state = WMR_RUN_DONE;
            st->done_time_s = st->time_s;
        }
        break;
    case WMR_CMD_RESET:
        if (st->run_state == WMR_RUN_FAULT || st->run_state == WMR_RUN_DONE) {
            st->run_state = WMR_RUN_IDLE;
            st->fault_code = WMR_FAULT_NONE;
            reset_progress(st, cfg);
        }
        break;
    case WMR_CMD_QUICK_STOP:
        enter_fault(st, WMR_FAULT_QUICK_STOP);
        break;
    case WMR_CMD_NONE:
    default:
        break;
    }

    const double s_prev = st->s_m, sdot_prev = st->sdot_m_s, tau_prev = st->tau_s;
    const double rate_prev = st->rate;
    limits lim;
    guard_limits(st, cfg, &lim);
    double rate_limit = st->rate;
    uint8_t limited = 0u;
    const int guarded = cfg->mode == WMR_SCALING_ONLINE || cfg->mode == WMR_SCALING_TIME_OPTIMAL;

    if (st->run_state == WMR_RUN_RUNNING) {
        if (st->time_s > 0.0) {
            st->tau_s += st->rate * dt;
        }
        st->time_s += dt;
        advance_profile(st, cfg);
        const int at_end = st->pcursor == n - 2u && st->tau_s >= st->ptau1;
        double s, sp, spp;
        profile_eval(st, cfg, &s, &sp, &spp);
        st->s_m = s;
        advance_cursor(st, cfg);
        double rate = st->rate;
        if (guarded) {
            /* a robot that needs (1 + mismatch) x the planned torque: the quadratic
             * terms dominate, so the admissible rate shrinks by sqrt(1 + mismatch) */
            double lam = preview(st, cfg, &lim) / sqrt(1.0 + st->mismatch);
            if (sp > 0.0) {
                lam = fmin(lam, p->control.max_speed_m_s / sp);
            }
            rate_limit = lam;
            const double target = 1.0;
            if (lam < target) {
                limited = 1u;
            }
            const double want = fmin(target, lam);
            if (st->time_s <= dt) {
                rate = want; /* first cycle: start at the admissible rate (speed is 0) */
            } else if (want > rate) {
                /* recover, slowing the approach near the limit: the rising rate adds
                 * a lambda-dot V term the preview did not reserve */
                const double up = fmin(cfg->rate_accel_1_s, 5.0 * (lam - rate));
                rate = fmin(want, rate + fmax(0.0, up) * dt);
            } else {
                /* down at most at the preview's slope: a faster fall would add
                 * braking torque the preview did not reserve */
                const double fall = fmax(cfg->rate_decel_1_s * rate,
                                         (sp > 0.0) ? FAST_FALL_M_S2 / sp : RATE_CAP);
                rate = fmax(want, rate - fall * dt);
            }
            if (rate < cfg->min_rate && !at_end) {
                enter_fault(st, WMR_FAULT_INFEASIBLE);
            }
        }
        st->rate_dot = (st->time_s <= dt) ? 0.0 : (rate - st->rate) / dt;
        st->rate = rate;
        st->sdot_m_s = rate * sp;
        st->sddot_m_s2 = rate * rate * spp + st->rate_dot * sp;
        if (at_end) {
            st->s_m = cfg->plan.samples[n - 1u].s_m;
            st->sdot_m_s = 0.0;
            st->sddot_m_s2 = 0.0;
            st->run_state = WMR_RUN_DONE;
            st->done_time_s = st->time_s;
        }
    } else if (st->run_state == WMR_RUN_STOPPING) {
        st->time_s += dt;
        const double dec = p->control.stop_decel_m_s2;
        const double v1 = st->sdot_m_s - dec * dt;
        if (v1 <= 0.0) {
            st->s_m += 0.5 * st->sdot_m_s * st->sdot_m_s / dec;
            st->sdot_m_s = 0.0;
            st->sddot_m_s2 = 0.0;
            st->run_state = WMR_RUN_DONE;
            st->done_time_s = st->time_s;
        } else {
            st->s_m += 0.5 * (st->sdot_m_s + v1) * dt;
            st->sdot_m_s = v1;
            st->sddot_m_s2 = -dec;
        }
        st->s_m = fmin(st->s_m, cfg->plan.samples[n - 1u].s_m);
        advance_cursor(st, cfg);
    } else if (st->run_state == WMR_RUN_DONE) {
        st->time_s += dt;
        st->sdot_m_s = 0.0;
        st->sddot_m_s2 = 0.0;
    }

    /* 4. reference at s */
    ref r;
    reference_at(st, cfg, &r);
    const double L = p->control.control_point_m;
    const double v_r = st->sdot_m_s, w_r = r.kappa * st->sdot_m_s;
    const double vd_r = st->sddot_m_s2;
    const double wd_r = r.kappa * st->sddot_m_s2 + r.dkappa * st->sdot_m_s * st->sdot_m_s;
    double pr[2], pdr[2], pe[2], pde[2];
    point_kin(r.x, r.y, r.tx, r.ty, L, v_r, w_r, pr, pdr);
    /* reference acceleration of the point: J(th_r) [vd; wd] + h(th_r, v, w) */
    const double ar[2] = {
        vd_r * r.tx - L * wd_r * r.ty - v_r * w_r * r.ty - L * w_r * w_r * r.tx,
        vd_r * r.ty + L * wd_r * r.tx + v_r * w_r * r.tx - L * w_r * w_r * r.ty,
    };
    const double tx = -st->sin_th, ty = st->cos_th;
    const double v = st->v_m_s, w = st->w_rad_s;
    point_kin(st->pose[0], st->pose[1], tx, ty, L, v, w, pe, pde);

    /* 5. PD (5-1) in F, decoupling inverse of (2-13), computed torque */
    const double ex = pr[0] - pe[0], ey = pr[1] - pe[1];
    const double kp = p->control.kp_1_s2, kd = p->control.kd_1_s;
    const double ux = ar[0] + kd * (pdr[0] - pde[0]) + kp * ex; /* (5-1) */
    const double uy = ar[1] + kd * (pdr[1] - pde[1]) + kp * ey;
    const double rx = ux - (-v * w * ty - L * w * w * tx); /* u - h(th, v, w) */
    const double ry = uy - (v * w * tx - L * w * w * ty);
    const double vd = tx * rx + ty * ry;       /* J^-1, det J = L */
    const double wd = (-ty * rx + tx * ry) / L;
    double ff[WMR_WHEELS] = {0.0, 0.0}, fb[WMR_WHEELS] = {0.0, 0.0};
    double ff_plan[WMR_WHEELS] = {0.0, 0.0};
    /* time-optimal: the feed-forward is scaled by (1 + mismatch), the guard's
     * estimate of how much more torque the robot needs than the plan says (the
     * guard already reserves it: rate / sqrt(1 + mismatch)); the estimate then
     * integrates the feedback's remaining share (docs/control.md) */
    const int adapt = cfg->mode == WMR_SCALING_TIME_OPTIMAL;
    const int active = st->run_state == WMR_RUN_RUNNING || st->run_state == WMR_RUN_STOPPING ||
                       (st->run_state == WMR_RUN_DONE &&
                        st->time_s - st->done_time_s < cfg->settle_s);
    if (active) {
        const double k = p->robot.wheel_radius_m / (2.0 * p->robot.gear_ratio);
        const double fv = st->m_eff_kg * (vd - vd_r);
        const double fw = st->i_eff_kgm2 * (wd - wd_r) / p->robot.half_width_m;
        fb[0] = k * (fv + fw);
        fb[1] = k * (fv - fw);
        if (st->run_state != WMR_RUN_DONE) {
            const double sd = st->sdot_m_s, sdd = st->sddot_m_s2;
            for (unsigned i = 0; i < WMR_WHEELS; ++i) {
                ff_plan[i] = r.a[i] * sdd + r.b[i] * sd * sd + r.c[i] * sd + r.d[i];
                ff[i] = ff_plan[i];
                if (adapt) {
                    /* the adapted part never eats into the feedback margin */
                    const double fa = (1.0 + st->mismatch) * ff_plan[i];
                    ff[i] = (fa >= 0.0) ? fmax(ff_plan[i], fmin(fa, lim.hi[i]))
                                        : fmin(ff_plan[i], fmax(fa, lim.lo[i]));
                }
            }
        }
    }
    const double err_m = sqrt(ex * ex + ey * ey);
    if (cfg->max_tracking_error_m > 0.0 && err_m > cfg->max_tracking_error_m &&
        (st->run_state == WMR_RUN_RUNNING || st->run_state == WMR_RUN_STOPPING)) {
        enter_fault(st, WMR_FAULT_TRACKING);
    }

    /* 6. saturation, the last guard */
    uint8_t sat = 0u;
    double tq[WMR_WHEELS];
    for (unsigned i = 0; i < WMR_WHEELS; ++i) {
        const double t = ff[i] + fb[i];
        tq[i] = fmin(p->robot.tau_max_nm, fmax(p->robot.tau_min_nm, t));
        if (!(tq[i] >= t && tq[i] <= t)) {
            sat = (uint8_t)(sat | (1u << i));
        }
        if (!isfinite(t)) {
            enter_fault(st, WMR_FAULT_INTERNAL);
        }
    }
    if (!isfinite(st->s_m) || !isfinite(st->sdot_m_s) || !isfinite(st->sddot_m_s2) ||
        !isfinite(st->tau_s) || !isfinite(st->rate)) {
        enter_fault(st, WMR_FAULT_INTERNAL);
        st->s_m = s_prev;
        st->sdot_m_s = sdot_prev;
        st->sddot_m_s2 = 0.0;
        st->tau_s = tau_prev;
        st->rate = rate_prev;
    }
    if (st->run_state == WMR_RUN_FAULT) {
        tq[0] = tq[1] = 0.0;
        sat = 0u;
    } else if (sat) {
        st->saturation_count++;
    }
    if (guarded && active) {
        const double alpha = dt / (cfg->feedback_filter_s + dt);
        const double lim_nm = fmin(p->robot.tau_max_nm, -p->robot.tau_min_nm);
        for (unsigned i = 0; i < WMR_WHEELS; ++i) {
            if (isfinite(fb[i])) {
                st->fb_filt_nm[i] += alpha * (fb[i] - st->fb_filt_nm[i]);
            }
            if (isfinite(fb[i]) && fabs(ff_plan[i]) > MISMATCH_MIN_FF * lim_nm) {
                const double extra = (ff[i] - ff_plan[i]) + fb[i];
                const double ratio = fmin(1.0, fmax(-1.0, extra / ff_plan[i]));
                st->mismatch += alpha * (ratio - st->mismatch);
            }
        }
        st->mismatch = fmin(1.0, fmax(0.0, st->mismatch));
    }

    /* outputs */
    out->torque_nm[0] = tq[0];
    out->torque_nm[1] = tq[1];
    out->quick_stop = (uint8_t)(st->run_state == WMR_RUN_FAULT);
    for (unsigned i = 0; i < WMR_WHEELS; ++i) {
        out->torque_ff_nm[i] = ff[i];
        out->torque_fb_nm[i] = fb[i];
        out->wheel_speed_rad_s[i] = st->wheel_speed_rad_s[i];
        out->wheel_counts[i] = st->wheel_counts[i];
        out->point_ref_f[i] = pr[i];
        out->point_ref_vel_f[i] = pdr[i];
        out->point_est_f[i] = pe[i];
        out->point_est_vel_f[i] = pde[i];
    }
    out->saturated_mask = sat;
    out->saturation_count = st->saturation_count;
    out->s_m = st->s_m;
    out->sdot_m_s = st->sdot_m_s;
    out->sddot_m_s2 = st->sddot_m_s2;
    out->ref_pose_f[0] = r.x;
    out->ref_pose_f[1] = r.y;
    out->ref_pose_f[2] = r.th;
    out->ref_v_m_s = v_r;
    out->ref_w_rad_s = w_r;
    out->est_pose_f[0] = st->pose[0];
    out->est_pose_f[1] = st->pose[1];
    out->est_pose_f[2] = st->pose[2];
    out->est_v_m_s = st->v_m_s;
    out->est_w_rad_s = st->w_rad_s;
    out->velocity_source = st->vel_source;
    out->point_error_m = err_m;
    out->scaling_mode = cfg->mode;
    out->progress_rate = st->rate;
    out->progress_rate_limit = guarded ? rate_limit : st->rate;
    out->margin_nm = guarded ? lim.margin_nm : 0.0;
    out->scaler_limited = limited;
    out->torque_mismatch = st->mismatch;
    out->run_state = st->run_state;
    out->fault_code = st->fault_code;
    out->hold_released = (uint8_t)(st->run_state == WMR_RUN_DONE && !active);
    out->cycle = st->cycle;
    out->time_s = st->time_s;
    out->plan_samples_visited = st->visited;
    out->late_cycles = st->late_cycles;
    out->max_dt_s = st->max_dt_s;
    out->late_load = st->late_load;
    out->dt_tolerance_s = st->dt_tolerance_s;
}
