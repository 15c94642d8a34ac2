/*
 * The cycle record: everything one control cycle hands to the logger. The
 * control loop fills one per cycle and pushes it onto the logger's ring
 * (wmr/logger.h); the logger thread turns the records into the LCM messages
 * of lcmtypes/ (docs/logging.md says which field goes to which channel).
 *
 * Plain data, fixed size, no pointers: it is copied by value into the ring.
 * Frames and wheel index as everywhere (docs/architecture.md): F fixed, B body
 * with y forward; wheel 0 right, 1 left; torques at the motor shaft.
 */
#ifndef WMR_LOG_RECORD_H
#define WMR_LOG_RECORD_H

#include <stdint.h>

#include "wmr/hal.h"
#include "wmr/params.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct wmr_log_record {
    /* timing of the cycle */
    int64_t sample_utime;                 /* CLOCK_REALTIME [us] when the cycle sampled its inputs */
    uint64_t cycle;                       /* loop cycle number, 0 at start; decimation uses it */
    double t_s;                           /* controller time since start: sum of dt_s [s] */
    double dt_s;                          /* this cycle's step [s] */

    /* estimate (dead reckoning, Fig. 4) */
    double pose_f_x_m, pose_f_y_m;        /* body origin B in F [m] */
    double pose_f_theta_rad;              /* heading [rad], CCW positive */
    double point_f_x_m, point_f_y_m;      /* controlled point (2-13) in F [m] */
    double speed_b_y_m_s;                 /* forward speed [m/s] (2-11) */
    double yaw_rate_rad_s;                /* [rad/s] (2-11) */
    double wheel_speed_rad_s[WMR_WHEELS]; /* wheel speeds [rad/s], + forward */
    int32_t encoder_counts[WMR_WHEELS];   /* motor encoder position [counts], wraps */
    uint8_t velocity_from_drive;          /* 1: wheel speeds from the drives' 0x606C */
    int32_t run_state;                    /* step run state (0 idle, 1 running, 2 stopping, 3 done, 4 fault) */
    int32_t fault_code;                   /* step fault code, 0 = none */

    /* reference */
    double ref_pose_f_x_m, ref_pose_f_y_m, ref_pose_f_theta_rad;
    double ref_point_f_x_m, ref_point_f_y_m;     /* reference controlled point in F [m] */
    double ref_point_f_vx_m_s, ref_point_f_vy_m_s;
    double ref_speed_b_y_m_s, ref_yaw_rate_rad_s;
    double ref_wheel_speed_rad_s[WMR_WHEELS];
    double s_m;                           /* path parameter [m] */
    double sdot_m_s;                      /* [m/s] */
    double sddot_m_s2;                    /* [m/s^2] */

    /* torques [N m], motor shaft */
    double torque_ff_nm[WMR_WHEELS];      /* feed-forward part */
    double torque_fb_nm[WMR_WHEELS];      /* feedback part, PD (5-1) */
    double torque_demand_nm[WMR_WHEELS];  /* ff + fb, before saturation */
    double torque_cmd_nm[WMR_WHEELS];     /* sent to the drives, after saturation */
    uint8_t saturated_mask;               /* bit i: wheel i clipped this cycle */
    uint8_t quick_stop;                   /* 1: the command asked for Quick stop */
    uint64_t saturated_cycles;            /* cycles with any wheel clipped, since start */

    /* time-scaler */
    int32_t scaling_mode;                 /* wmr_scaling_mode */
    double eta;                           /* effective time-scale factor (4-4) [-] */
    double progress_rate;                 /* rate the nominal time law is followed at [-] */
    double margin_nm;                     /* min over wheels of the torque left to the limit [N m] */

    /* drives, as the HAL reported them this cycle */
    uint16_t statusword[WMR_WHEELS];      /* 0x6041 */
    uint16_t emcy_code[WMR_WHEELS];       /* last EMCY code, 0 none */
    uint32_t fault_flags;                 /* WMR_HAL_FAULT_* */
    uint8_t fault_drive_mask;             /* bit i: the fault concerns drive i */
    uint8_t fresh_mask;                   /* bit i: drive i's TPDO arrived this cycle */

    /* loop figures (the control-loop program's own, cumulative since start) */
    int64_t wake_latency_ns;              /* this cycle: actual minus planned wake time [ns] */
    int64_t cycle_exec_ns;                /* this cycle: wake to command written [ns] */
    int64_t wake_latency_min_ns;
    int64_t wake_latency_max_ns;
    double wake_latency_mean_ns;
    uint64_t loop_overruns;               /* cycles that ended after the next should have started */
    wmr_hal_stats hal;                    /* bus counters (wmr_hal_ops.get_stats) */
} wmr_log_record;

#ifdef __cplusplus
}
#endif

#endif /* WMR_LOG_RECORD_H */
