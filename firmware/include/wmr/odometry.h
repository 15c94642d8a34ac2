/*
 * Dead-reckoning from the two wheel encoders (the paper's Fig. 4): wrap-safe
 * count deltas, the forward kinematics (2-11), exact arc integration of the
 * pose, wheel-speed estimates from the drives' measured velocity or from the
 * count differences. Pure, O(1), no allocation; needs no plan.
 * docs/kinematics.md, "(2-11) forward kinematics" and "Exact arc integration".
 *
 * Frames as docs/architecture.md: F fixed, heading theta CCW, direction of
 * travel (-sin theta, cos theta); wheel 0 is the right wheel. Counts are in
 * the wheel-forward sense (the HAL applies the motor's polarity).
 */
#ifndef WMR_ODOMETRY_H
#define WMR_ODOMETRY_H

#include <stdint.h>

#include "wmr/params.h"

#ifdef __cplusplus
extern "C" {
#endif

/* Where the wheel speeds of the last update came from. */
typedef enum wmr_velocity_source {
    WMR_VEL_NONE = 0,       /* first cycle: no estimate yet (0) */
    WMR_VEL_DRIVE = 1,      /* the drive's measured velocity (velocity_valid and fresh) */
    WMR_VEL_DIFFERENCE = 2, /* count difference / dt_s */
    WMR_VEL_PREDICTED = 3,  /* a wheel's TPDO was not fresh: previous speed held */
} wmr_velocity_source;

/* What an update found wrong (the step latches it as its fault). */
typedef enum wmr_odometry_fault {
    WMR_ODOMETRY_OK = 0,
    WMR_ODOMETRY_ENCODER_JUMP = 1,   /* a count delta no wheel can turn in dt_s (not integrated) */
    WMR_ODOMETRY_VELOCITY_RANGE = 2, /* a measured velocity above max_wheel_speed_rad_s (not used) */
} wmr_odometry_fault;

/* Fixed for a run. */
typedef struct wmr_odometry_config {
    double wheel_radius_m;
    double half_width_m;          /* la: half the distance between the driven wheels */
    double rad_per_count;         /* wheel radians per motor count (encoder and gear) */
    double max_wheel_speed_rad_s; /* no wheel turns faster: the jump and velocity checks */
} wmr_odometry_config;

/* One update's encoder data, index as the wheels. */
typedef struct wmr_odometry_input {
    int32_t position_counts[WMR_WHEELS];   /* wrap around freely */
    int32_t velocity_counts_s[WMR_WHEELS]; /* drive-measured [counts/s] */
    uint8_t velocity_valid;                /* 1: velocity_counts_s is measured */
    uint8_t fresh_mask;                    /* bit i: wheel i's data is new */
} wmr_odometry_input;

typedef struct wmr_odometry {
    uint8_t have_counts; /* both wheels seen once */
    int32_t last_counts[WMR_WHEELS];
    int64_t wheel_counts[WMR_WHEELS]; /* integrated, unwrapped */
    double pred_rad[WMR_WHEELS];      /* wheel angle predicted while not fresh */
    double wheel_speed_rad_s[WMR_WHEELS];
    double pose[3];        /* x, y [m], theta [rad] in F */
    double sin_th, cos_th; /* of pose[2], kept by small rotations */
    double v_m_s, w_rad_s; /* body speed and turn rate */
    wmr_velocity_source vel_source;
} wmr_odometry;

/* Zeroes the estimator and puts it at pose_f (x, y, theta). -EINVAL (and
 * nothing changed) if the pose is not finite. */
int wmr_odometry_init(wmr_odometry *od, const double pose_f[3]);

/* Re-anchors the pose (the wheel state stays). -EINVAL if not finite. */
int wmr_odometry_set_pose(wmr_odometry *od, const double pose_f[3]);

/* One update over dt_s > 0. The first update that has both wheels fresh
 * only anchors the counts. A wheel that is not fresh is predicted with its
 * last speed and corrected when fresh again. */
wmr_odometry_fault wmr_odometry_update(wmr_odometry *od, const wmr_odometry_config *cfg, const wmr_odometry_input *in,
                                       double dt_s);

#ifdef __cplusplus
}
#endif

#endif /* WMR_ODOMETRY_H */
