/*
 * The control core as one pure step function.
 *
 *     wmr_step(state, config, inputs, dt_s) -> outputs
 *
 * No clock, no I/O, no heap, no globals, no syscalls: the caller owns every
 * struct (static size), passes the elapsed time in and wires the HAL, the
 * logger and the clock around it (firmware/src/app). docs/control.md explains
 * the laws, the scaler modes, the safety cases and their cycle bounds.
 *
 * One cycle does, in order (each step a phase function of firmware/src/core/step.c
 * of the name in brackets):
 *   1. input checks (non-finite, dt range, drive fault) -> FAULT; a late
 *      cycle (dt_s above 2 periods) runs with its dt_s and is counted, up to
 *      the tolerance max_cycle_gap_s and max_late_stalls worst-case stalls'
 *      drift per late_window_s (docs/control.md, "Late cycles") [check_inputs];
 *   2. dead-reckoning (Fig. 4, wmr/odometry.h): wrap-safe count deltas, FK
 *      (2-11), exact arc integration of the pose, wheel-speed estimates;
 *      an encoder jump or a velocity out of range -> FAULT [dead_reckoning];
 *   3. the command (start / stop / reset / quick stop) [apply_command]; the
 *      path parameter s, sdot, sddot advanced by the scaler (mode off / paper
 *      / online / time-optimal) [advance_progress], the online and
 *      time-optimal rate held by the preview's guard (wmr/preview.h) [guarded_rate];
 *   4. the reference read from the plan at s (O(1) amortised cursor) and the
 *      controlled point (2-13) of reference and estimate [reference_points];
 *   5. the PD law (5-1) on the controlled point, its decoupling inverse to
 *      body accelerations, computed torque: feed-forward a sddot + b sdot^2
 *      + c sdot + d from the plan plus the feedback acceleration correction
 *      through the effective inertia; tracking error -> FAULT [control_law];
 *   6. saturation to [tau_min, tau_max] (last guard, flagged and counted);
 *      zero torque in FAULT [saturate];
 *   7. the guard's model-mismatch estimate [update_mismatch];
 *   8. the outputs [write_outputs].
 *
 * Frames and units as docs/architecture.md: F fixed, B body (y forward),
 * heading theta CCW, direction of travel (-sin theta, cos theta); wheel 0 is
 * the right wheel; torques at the motor shaft.
 *
 * Complexity: one wmr_step() visits the plan samples its cycle passes (two
 * forward cursors and the preview's look-ahead edge), at most
 * WMR_STEP_MAX_SAMPLES_PER_PERIOD per nominal period (checked at init), and
 * none for the look-ahead of the start: no cycle's cost grows with the plan's
 * size. wmr_step_init() is O(n): one pass over the plan (checks, speed caps)
 * and the preview's first look-ahead (the whole plan if it fits in it).
 * No allocation. docs/control.md, "Cost".
 */
#ifndef WMR_STEP_H
#define WMR_STEP_H

#include <stddef.h>
#include <stdint.h>

#include "wmr/odometry.h"
#include "wmr/params.h"
#include "wmr/plan.h"
#include "wmr/preview.h"

#ifdef __cplusplus
extern "C" {
#endif

/* Most plan samples one nominal period may pass at the profile's peak speed
 * (the cursors and the preview visit each sample passed: about 90 ns each in
 * time-optimal mode on x86-64, so 0.2 ms per 1 ms period at this bound).
 * wmr_step_init refuses a denser plan, naming its sample count and this
 * limit. The paper's path at WMR_PLAN_MAX_SAMPLES passes about 740. */
#define WMR_STEP_MAX_SAMPLES_PER_PERIOD 2048u

/* Run state of the controller. */
typedef enum wmr_run_state {
    WMR_RUN_IDLE = 0,     /* waiting for START: zero torque, odometry runs */
    WMR_RUN_RUNNING = 1,  /* following the plan */
    WMR_RUN_STOPPING = 2, /* controlled stop along the path at stop_decel_m_s2 (STOP command) */
    WMR_RUN_DONE = 3,     /* end of plan or stop complete: PD holds the last reference for
                             settle_s, then zero torque (hold_released = 1) */
    WMR_RUN_FAULT = 4,    /* zero torque and quick stop, latched until WMR_CMD_RESET */
} wmr_run_state;

/* Why the controller is in FAULT (latched; the first cause wins). */
typedef enum wmr_fault_code {
    WMR_FAULT_NONE = 0,
    WMR_FAULT_NONFINITE_INPUT = 1,  /* dt_s not finite */
    WMR_FAULT_DT_RANGE = 2,         /* dt_s below 0.5 x 1/rate_hz (a clock running backwards or
                                      twice as fast) */
    WMR_FAULT_ENCODER_JUMP = 3,     /* a count delta above max_wheel_speed_rad_s x dt_s */
    WMR_FAULT_DRIVE = 4,            /* fault_flags != 0 in the inputs */
    WMR_FAULT_VELOCITY_RANGE = 5,   /* drive-measured velocity above max_wheel_speed_rad_s */
    WMR_FAULT_TRACKING = 6,         /* controlled-point error above max_tracking_error_m */
    WMR_FAULT_INFEASIBLE = 7,       /* scaler cannot keep the torque inside the limits at any
                                      progress rate >= min_rate (plan infeasible for this robot) */
    WMR_FAULT_INTERNAL = 8,         /* a computed value became non-finite (state kept finite) */
    WMR_FAULT_CYCLE_GAP = 9,        /* one cycle interval dt_s above the tolerance
                                      max(max_cycle_gap_s, 2 / rate_hz): later than the
                                      robot can absorb */
    WMR_FAULT_LATE_PERSISTENT = 10, /* late cycles (dt_s > 2 / rate_hz) whose drift adds up
                                      to more than max_late_stalls stalls of the tolerance
                                      per late_window_s */
    WMR_FAULT_QUICK_STOP = 11,      /* WMR_CMD_QUICK_STOP: a stop asked for from outside (the
                                      program's terminating signals, docs/control.md) */
} wmr_fault_code;

/* Start/stop command of this cycle (edge: act on it once). */
typedef enum wmr_step_command {
    WMR_CMD_NONE = 0,
    WMR_CMD_START = 1,      /* IDLE -> RUNNING */
    WMR_CMD_STOP = 2,       /* RUNNING -> STOPPING (controlled stop) */
    WMR_CMD_RESET = 3,      /* FAULT or DONE -> IDLE; the pose estimate is kept */
    WMR_CMD_QUICK_STOP = 4, /* any state -> FAULT QUICK_STOP (an earlier fault's code is kept):
                               zero torque and quick stop in this very cycle */
} wmr_step_command;

/* Which source the wheel-speed estimate used this cycle. */

/* Configuration: fixed between wmr_step_init() and the last wmr_step(). */
typedef struct wmr_step_config {
    wmr_params params;            /* the robot, controller, drive and loop settings (copied) */
    wmr_plan plan;                /* the loaded plan; plan.samples must outlive the state */
    wmr_scaling_mode mode;        /* scaler mode (default params.control.scaling) */
    uint8_t paper_use_eta_exact;  /* paper mode: 1 uses header.eta_exact, 0 eta_paper */
    double settle_s;              /* DONE: PD keeps holding the goal this long, then 0 torque [s] */
    double max_wheel_speed_rad_s; /* no wheel can turn faster: encoder-jump / velocity check */
    double max_tracking_error_m;  /* controlled-point error that is a fault; <= 0 disables */
    double rate_accel_1_s;        /* online: max increase rate of the progress rate [1/s] */
    double rate_decel_1_s;        /* online: max decrease rate, also the preview slope [1/s] */
    double min_rate;              /* online: below this admissible progress rate -> INFEASIBLE */
    double feedback_filter_s;     /* online guard: time constant of the torque-mismatch filter */
    double max_cycle_gap_s;       /* largest tolerated dt_s [s]; below 2 / rate_hz it is 2 / rate_hz */
    uint32_t max_late_stalls;     /* drift of late cycles allowed per late_window_s, in stalls
                                      of the tolerance (each weighs (dt_s / tolerance)^2) */
    double late_window_s;         /* the window of max_late_stalls [s] (a leaky load) */
} wmr_step_config;

/* One cycle's inputs, index as the wheels (0 right, 1 left). Counts are in
 * the wheel-forward sense (the HAL applies drive.motor_sign). */
typedef struct wmr_step_inputs {
    int32_t position_counts[WMR_WHEELS];   /* motor encoder counts, wrap around freely */
    int32_t velocity_counts_s[WMR_WHEELS]; /* drive-measured motor velocity [counts/s] */
    uint8_t velocity_valid;                /* 1: velocity_counts_s is measured by the drive */
    uint8_t fresh_mask;                    /* bit i: drive i's data is of this cycle */
    uint16_t statusword[WMR_WHEELS];       /* CiA 402 0x6041 (logged, not interpreted) */
    uint32_t fault_flags;                  /* WMR_HAL_FAULT_* (hal.h); != 0 -> FAULT */
    uint8_t fault_drive_mask;              /* bit i: the fault concerns drive i */
    wmr_step_command command;              /* start / stop / reset, acted on once */
} wmr_step_inputs;

/* One cycle's outputs (the cycle record the logger takes). */
typedef struct wmr_step_outputs {
    /* commands to the drives */
    double torque_nm[WMR_WHEELS];    /* motor torque command, after saturation */
    uint8_t quick_stop;              /* 1: send the drives to quick stop */
    double torque_ff_nm[WMR_WHEELS]; /* feed-forward part a sddot + b sdot^2 + c sdot + d */
    double torque_fb_nm[WMR_WHEELS]; /* feedback part (PD correction through the inertia) */
    uint8_t saturated_mask;          /* bit i: wheel i's torque was clipped this cycle */
    uint32_t saturation_count;       /* cycles with any clipping since init */
    /* reference */
    double s_m;           /* path parameter: body-centre arc length */
    double sdot_m_s;      /* ds/dt */
    double sddot_m_s2;    /* d2s/dt2 */
    double ref_pose_f[3]; /* x_m, y_m, theta_rad of the body at s */
    double ref_v_m_s;     /* body forward speed of the reference */
    double ref_w_rad_s;   /* body yaw rate of the reference */
    /* estimate (dead-reckoning) */
    double est_pose_f[3];                 /* x_m, y_m, theta_rad */
    double est_v_m_s;                     /* forward speed, FK (2-11) */
    double est_w_rad_s;                   /* yaw rate, FK (2-11) */
    double wheel_speed_rad_s[WMR_WHEELS]; /* wheel (not motor) speed estimates */
    int64_t wheel_counts[WMR_WHEELS];     /* unwrapped encoder counts since init */
    wmr_velocity_source velocity_source;  /* where wheel_speed_rad_s came from */
    /* controlled point (2-13), control_point_m ahead of the axle, in F */
    double point_ref_f[2];     /* reference position [m] */
    double point_ref_vel_f[2]; /* reference velocity [m/s] */
    double point_est_f[2];     /* estimated position [m] */
    double point_est_vel_f[2]; /* estimated velocity [m/s] */
    double point_error_m;      /* |reference - estimate| */
    /* scaler */
    wmr_scaling_mode scaling_mode; /* mode in use */
    double progress_rate;          /* lambda: ds/dt over the profile's speed at s; for
                                             off 1, for paper the constant eta */
    double progress_rate_limit;    /* admissible lambda from the preview (online and
                                             time-optimal), else = progress_rate */
    double margin_nm;              /* torque kept free for feedback this cycle */
    uint8_t scaler_limited;        /* 1: the torque limits, not the target, set lambda */
    double torque_mismatch;        /* online guard: filtered feedback / feed-forward ratio
                                             (>= 0; 0.16 = the robot needs 16 % more torque than
                                             the plan says); the rate limit is divided by
                                             sqrt(1 + torque_mismatch) */
    /* run state */
    wmr_run_state run_state;
    wmr_fault_code fault_code;
    uint8_t hold_released; /* DONE: settle time over, torque is zero */
    uint64_t cycle;        /* wmr_step calls since init */
    double time_s;         /* sum of dt_s since START */
    /* late cycles (docs/control.md, "Late cycles") */
    uint32_t late_cycles;  /* cycles since init with dt_s > 2 / rate_hz, run with
                                             their dt_s (a fault's cycle included) */
    double max_dt_s;       /* largest finite dt_s since init [s] */
    double late_load;      /* leaky load of late cycles: + (dt_s / tolerance)^2 per
                                             late cycle, leaks max_late_stalls per
                                             late_window_s; above max_late_stalls -> FAULT
                                             LATE_PERSISTENT */
    double dt_tolerance_s; /* the largest dt_s that is not CYCLE_GAP [s] */
    /* cost */
    uint32_t plan_samples_visited; /* plan samples this cycle touched: preview evaluations
                                             and cursor steps (bounded at init: wmr_step_init) */
} wmr_step_outputs;

/* The controller's state: caller-owned, static size, no pointers into itself.
 * Fields are private to step.c; read the outputs instead. */
typedef struct wmr_step_state {
    /* derived at init */
    double m_eff_kg, i_eff_kgm2; /* effective inertia (docs/control.md) */
    double fast_fall_m_s2;       /* the guard's fastest fall as a path deceleration (docs/control.md) */
    wmr_odometry_config odo_cfg; /* from params.robot, params.drive, max_wheel_speed_rad_s */
    double dt_nominal_s;
    double paper_rate;        /* paper-mode lambda after the caps */
    wmr_preview_config guard; /* the guard's torque window, caps and slope (wmr/preview.h) */
    /* run */
    wmr_run_state run_state;
    wmr_fault_code fault_code;
    uint64_t cycle;
    uint32_t saturation_count;
    uint32_t visited;      /* plan samples touched in this cycle */
    double dt_tolerance_s; /* max(max_cycle_gap_s, 2 dt_nominal_s) */
    double late_leak_1_s;  /* max_late_stalls / late_window_s */
    uint32_t late_cycles;
    double max_dt_s;
    double late_load; /* leaky count of late cycles */
    double time_s, done_time_s;
    wmr_odometry odo; /* dead-reckoning (wmr/odometry.h) */
    /* path progress */
    double s_m, sdot_m_s, sddot_m_s2;
    double tau_s;        /* profile time: the profile's own clock */
    double rate;         /* lambda */
    uint32_t cursor;     /* sample index k with s_k <= s < s_{k+1} */
    uint32_t pcursor;    /* profile interval of tau_s */
    double ptau0, ptau1; /* profile times of pcursor, pcursor + 1 */
    wmr_preview preview; /* the guard's look-ahead (online and time-optimal: wmr/preview.h) */
    double mismatch;     /* torque_mismatch of the online guard */
} wmr_step_state;

/* Fill *cfg with the defaults for params and plan (both copied; plan->samples
 * is referenced, not copied). O(1). */
void wmr_step_config_defaults(wmr_step_config *cfg, const wmr_params *params, const wmr_plan *plan);

/* Check cfg and reset *st to IDLE at the plan's start pose, with the
 * preview's first look-ahead filled. Returns 0, or -EINVAL with one message
 * naming the field and its value in err (st is then left untouched); a plan
 * denser than WMR_STEP_MAX_SAMPLES_PER_PERIOD at its peak speed is refused
 * with its sample count and the limit. O(n) in the plan's samples, no
 * allocation. */
int wmr_step_init(wmr_step_state *st, const wmr_step_config *cfg, char *err, size_t err_len);

/* One control cycle. dt_s is the time since the previous call (nominal
 * 1/rate_hz; the measured interval for a late cycle: the counts moved for that
 * long). Below half a period: FAULT DT_RANGE; above 2 periods: a late cycle,
 * integrated with dt_s and counted (outputs late_cycles, max_dt_s); above
 * the tolerance max(max_cycle_gap_s, 2 periods): FAULT CYCLE_GAP; late cycles
 * whose drift ((dt_s / tolerance)^2 each) adds up to more than max_late_stalls
 * per late_window_s: FAULT LATE_PERSISTENT. A
 * late cycle visits the samples its dt_s passes. Never fails: bad input sends the state to FAULT with zero
 * torque and quick stop in this same cycle; state and outputs stay finite.
 * Visits only the plan samples the cycle passes (see Complexity; a RESET
 * cycle refills the first look-ahead, O(look-ahead)), no allocation, no
 * syscall. */
void wmr_step(wmr_step_state *st, const wmr_step_config *cfg, const wmr_step_inputs *in, double dt_s,
              wmr_step_outputs *out);

/* Replace the dead-reckoning pose (x_m, y_m, theta_rad in F), e.g. with a
 * localisation fix or a test's initial offset. The wheel speeds are kept.
 * Returns 0, or -EINVAL (non-finite value: state untouched). O(1). */
int wmr_step_set_pose(wmr_step_state *st, const double pose_f[3]);

/* Names for messages and logs ("RUNNING", "ENCODER_JUMP"; the scaling
 * modes' are wmr_scaling_mode_name of params.h). */
const char *wmr_run_state_name(wmr_run_state s);
const char *wmr_fault_name(wmr_fault_code f);

#ifdef __cplusplus
}
#endif

#endif /* WMR_STEP_H */
