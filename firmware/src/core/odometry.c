/*
 * Dead-reckoning (Fig. 4): see wmr/odometry.h for the contract and
 * docs/kinematics.md for (2-11) and the exact arc integration.
 */
#include <errno.h>
#include <math.h>
#include <string.h>

#include "wmr/odometry.h"

/* Beyond this heading change per update, sin and cos come from libm. */
#define SMALL_TURN_RAD 0.05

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

int wmr_odometry_set_pose(wmr_odometry *od, const double pose_f[3])
{
    if (!isfinite(pose_f[0]) || !isfinite(pose_f[1]) || !isfinite(pose_f[2])) {
        return -EINVAL;
    }
    od->pose[0] = pose_f[0];
    od->pose[1] = pose_f[1];
    od->pose[2] = pose_f[2];
    od->sin_th = sin(pose_f[2]);
    od->cos_th = cos(pose_f[2]);
    return 0;
}

int wmr_odometry_init(wmr_odometry *od, const double pose_f[3])
{
    wmr_odometry z;
    memset(&z, 0, sizeof z);
    if (wmr_odometry_set_pose(&z, pose_f) != 0) {
        return -EINVAL;
    }
    *od = z;
    return 0;
}

/* Wheel i's angle change over dt_s from a fresh count (wrap-safe: the
 * difference modulo 2^32, read as signed), and its speed. */
static wmr_odometry_fault fresh_wheel(wmr_odometry *od, const wmr_odometry_config *cfg, const wmr_odometry_input *in,
                                      unsigned i, double dt_s, double *dphi)
{
    const double max_counts = cfg->max_wheel_speed_rad_s * dt_s / cfg->rad_per_count + 2.0;
    const uint32_t du = (uint32_t)in->position_counts[i] - (uint32_t)od->last_counts[i];
    const int32_t dc = (du <= 0x7fffffffu) ? (int32_t)du : -(int32_t)(~du) - 1;
    od->last_counts[i] = in->position_counts[i];
    if (fabs((double)dc) > max_counts + fabs(od->pred_rad[i]) / cfg->rad_per_count) {
        od->pred_rad[i] = 0.0; /* the jump is not integrated */
        return WMR_ODOMETRY_ENCODER_JUMP;
    }
    od->wheel_counts[i] += dc;
    *dphi = (double)dc * cfg->rad_per_count - od->pred_rad[i];
    od->pred_rad[i] = 0.0;
    if (!in->velocity_valid) {
        od->wheel_speed_rad_s[i] = *dphi / dt_s;
        return WMR_ODOMETRY_OK;
    }
    const double w = (double)in->velocity_counts_s[i] * cfg->rad_per_count;
    if (fabs(w) > cfg->max_wheel_speed_rad_s) {
        return WMR_ODOMETRY_VELOCITY_RANGE;
    }
    od->wheel_speed_rad_s[i] = w;
    return WMR_ODOMETRY_OK;
}

/* (2-11) and the exact arc: the chord of length dd sinc(dth / 2) along the
 * mid heading (docs/kinematics.md, "Exact arc integration"). */
static void integrate_pose(wmr_odometry *od, const wmr_odometry_config *cfg, const double dphi[2])
{
    const double R = cfg->wheel_radius_m, la = cfg->half_width_m;
    const double dd = 0.5 * R * (dphi[0] + dphi[1]);
    const double dth = 0.5 * R * (dphi[0] - dphi[1]) / la;
    double sm = od->sin_th, cm = od->cos_th;
    const int big = fabs(dth) > SMALL_TURN_RAD;
    if (big) {
        sm = sin(od->pose[2] + 0.5 * dth);
        cm = cos(od->pose[2] + 0.5 * dth);
    } else {
        rotate(&sm, &cm, 0.5 * dth);
    }
    const double chord = dd * sinc(0.5 * dth);
    od->pose[0] += -chord * sm;
    od->pose[1] += chord * cm;
    od->pose[2] += dth;
    if (big) {
        od->sin_th = sin(od->pose[2]);
        od->cos_th = cos(od->pose[2]);
    } else {
        od->sin_th = sm;
        od->cos_th = cm;
        rotate(&od->sin_th, &od->cos_th, 0.5 * dth);
    }
    od->v_m_s = 0.5 * R * (od->wheel_speed_rad_s[0] + od->wheel_speed_rad_s[1]);
    od->w_rad_s = 0.5 * R * (od->wheel_speed_rad_s[0] - od->wheel_speed_rad_s[1]) / la;
}

wmr_odometry_fault wmr_odometry_update(wmr_odometry *od, const wmr_odometry_config *cfg, const wmr_odometry_input *in,
                                       double dt_s)
{
    if (!od->have_counts) {
        for (unsigned i = 0; i < WMR_WHEELS; ++i) {
            if ((in->fresh_mask >> i) & 1u) {
                od->last_counts[i] = in->position_counts[i];
            }
        }
        od->have_counts = (uint8_t)((in->fresh_mask & 3u) == 3u);
        od->vel_source = WMR_VEL_NONE;
        return WMR_ODOMETRY_OK;
    }
    double dphi[WMR_WHEELS] = {0.0, 0.0};
    wmr_odometry_fault fault = WMR_ODOMETRY_OK;
    wmr_velocity_source src = WMR_VEL_DIFFERENCE;
    for (unsigned i = 0; i < WMR_WHEELS; ++i) {
        if (!((in->fresh_mask >> i) & 1u)) {
            dphi[i] = od->wheel_speed_rad_s[i] * dt_s; /* predicted, corrected when fresh */
            od->pred_rad[i] += dphi[i];
            src = WMR_VEL_PREDICTED;
            continue;
        }
        const wmr_odometry_fault f = fresh_wheel(od, cfg, in, i, dt_s, &dphi[i]);
        if (f != WMR_ODOMETRY_OK) {
            fault = f;
        }
        if (f != WMR_ODOMETRY_ENCODER_JUMP && in->velocity_valid && src == WMR_VEL_DIFFERENCE) {
            src = WMR_VEL_DRIVE;
        }
    }
    od->vel_source = src;
    integrate_pose(od, cfg, dphi);
    return fault;
}
