/* The in-process ideal plant backend: see hal_ideal.h. */
#include <math.h>
#include <string.h>

#include "hal_ideal.h"

#define TWO_PI 6.28318530717958647692

void wmr_hal_ideal_init(wmr_hal_ideal *h, const wmr_params *plant, const double pose_f[3], double dt_s)
{
    memset(h, 0, sizeof *h);
    h->plant = *plant;
    wmr_rigid_model_init(&plant->robot, &h->model);
    h->dt_s = dt_s;
    h->substeps = 4u;
    for (unsigned i = 0; i < 3u; ++i) {
        h->pose_f[i] = pose_f[i];
    }
}

void wmr_hal_ideal_advance(wmr_hal_ideal *h, double dt_s)
{
    const double R = h->model.wheel_radius_m;
    const double la = h->model.half_width_m;
    const double beta = h->model.gear_ratio;
    const double hs = dt_s / (double)h->substeps;
    for (uint32_t k = 0; k < h->substeps; ++k) {
        double tq[WMR_WHEELS] = {h->torque_nm[0], h->torque_nm[1]};
        if (h->quick_stop || !h->started) {
            /* quick stop: brake each wheel towards rest within the limits */
            for (unsigned i = 0; i < WMR_WHEELS; ++i) {
                const double wheel = (h->v_m_s + (i == 0u ? la : -la) * h->w_rad_s) / R;
                const double t = h->quick_stop ? -5.0 * wheel : 0.0;
                tq[i] = fmin(h->plant.robot.tau_max_nm, fmax(h->plant.robot.tau_min_nm, t));
            }
        }
        double vd, wd;
        wmr_rigid_forward(&h->model, h->v_m_s, h->w_rad_s, tq, 1e-3, &vd, &wd);
        h->v_m_s += vd * hs;
        h->w_rad_s += wd * hs;
        const double dd = h->v_m_s * hs, dth = h->w_rad_s * hs;
        const double thm = h->pose_f[2] + 0.5 * dth;
        const double x = 0.5 * dth;
        const double sinc = (fabs(x) < 1e-6) ? 1.0 - x * x / 6.0 : sin(x) / x;
        h->pose_f[0] += -dd * sinc * sin(thm);
        h->pose_f[1] += dd * sinc * cos(thm);
        h->pose_f[2] += dth;
        h->motor_rad[0] += beta * (dd + la * dth) / R; /* (2-7) */
        h->motor_rad[1] += beta * (dd - la * dth) / R;
    }
    h->time_s += dt_s;
}

void wmr_hal_ideal_feedback(const wmr_hal_ideal *h, wmr_hal_feedback *fb)
{
    memset(fb, 0, sizeof *fb);
    const double cpr = (double)h->plant.drive.encoder_counts_per_rev;
    const double R = h->model.wheel_radius_m;
    const double la = h->model.half_width_m;
    for (unsigned i = 0; i < WMR_WHEELS; ++i) {
        const double counts = floor(h->motor_rad[i] * cpr / TWO_PI);
        const int64_t c = (int64_t)counts + h->count_offset[i] + h->count_jump[i];
        fb->position_counts[i] = (int32_t)(uint32_t)((uint64_t)c & 0xffffffffu); /* wraps */
        const double wheel = (h->v_m_s + (i == 0u ? la : -la) * h->w_rad_s) / R;
        fb->velocity_counts_s[i] = (int32_t)lround(wheel * h->model.gear_ratio * cpr / TWO_PI);
        fb->statusword[i] = h->quick_stop ? 0x0007u : 0x0027u; /* quick stop active / op. enabled */
    }
    fb->velocity_valid = 1u;
    fb->fresh_mask = (uint8_t)(0x3u & ~h->drop_mask);
    fb->fault_flags = h->fault_flags;
    fb->fault_drive_mask = h->fault_flags ? 0x3u : 0u;
}

static int ideal_start(void *ctx, const wmr_params *params)
{
    (void)params;
    wmr_hal_ideal *h = ctx;
    h->started = 1u;
    h->quick_stop = 0u;
    return 0;
}

static int ideal_read(void *ctx, wmr_hal_feedback *fb, int64_t deadline_ns)
{
    (void)deadline_ns;
    wmr_hal_ideal *h = ctx;
    if (h->reads > 0u) {
        wmr_hal_ideal_advance(h, h->dt_s);
    }
    h->reads++;
    wmr_hal_ideal_feedback(h, fb);
    h->count_jump[0] = h->count_jump[1] = 0;
    return (int)(2u - (unsigned)((h->drop_mask & 1u) + ((h->drop_mask >> 1) & 1u)));
}

static int ideal_write(void *ctx, const wmr_hal_command *cmd)
{
    wmr_hal_ideal *h = ctx;
    for (unsigned i = 0; i < WMR_WHEELS; ++i) {
        const double t = isfinite(cmd->torque_nm[i]) ? cmd->torque_nm[i] : 0.0;
        h->torque_nm[i] = fmin(h->plant.robot.tau_max_nm, fmax(h->plant.robot.tau_min_nm, t));
    }
    h->quick_stop = (uint8_t)(h->quick_stop | cmd->quick_stop);
    h->writes++;
    return 0;
}

static void ideal_stop(void *ctx)
{
    wmr_hal_ideal *h = ctx;
    h->quick_stop = 1u;
    h->torque_nm[0] = h->torque_nm[1] = 0.0;
}

static void ideal_stats(void *ctx, wmr_hal_stats *stats)
{
    const wmr_hal_ideal *h = ctx;
    memset(stats, 0, sizeof *stats);
    stats->tx_frames = h->writes;
    stats->rx_frames = h->reads;
}

static const char *ideal_error_text(void *ctx)
{
    (void)ctx;
    return ""; /* the in-process plant does not fail */
}

static const wmr_hal_ops IDEAL_OPS = {
    .name = "ideal",
    .start = ideal_start,
    .read = ideal_read,
    .write = ideal_write,
    .stop = ideal_stop,
    .get_stats = ideal_stats,
    .error_text = ideal_error_text,
};

const wmr_hal_ops *wmr_hal_ideal_ops(void)
{
    return &IDEAL_OPS;
}
