/*
 * The "ideal" HAL backend: an in-process planar rigid-body plant (mass, yaw
 * inertia, Table 1 friction: wmr/rigid_model.h) behind the ops of wmr/hal.h,
 * so that the loop runs without hardware. Each read() advances the plant by
 * one control period with the torques of the last write() held (zero-order
 * hold, `substeps` semi-implicit Euler steps with exact arc integration of
 * the pose) and reports encoder counts (int32, wrapping, plus an offset to
 * exercise wrap-around) and drive velocities. Deterministic: the plant's time
 * is the number of read() calls x dt_s, never the wall clock, so the same
 * backend serves lock-step tests and the real-time loop.
 *
 * Quick stop: the drives brake each wheel to rest at their torque limits.
 * Fault injection for tests: set fault_flags / drop_mask / count_jump.
 */
#ifndef WMR_HAL_IDEAL_H
#define WMR_HAL_IDEAL_H

#include <stdint.h>

#include "wmr/hal.h"
#include "wmr/params.h"
#include "wmr/rigid_model.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct wmr_hal_ideal {
    wmr_params plant; /* the plant's parameters (may differ from the controller's) */
    wmr_rigid_model model;
    double dt_s; /* plant advance per read() */
    uint32_t substeps;
    double pose_f[3];             /* true pose x_m, y_m, theta_rad */
    double v_m_s, w_rad_s;        /* true body speeds */
    double motor_rad[WMR_WHEELS]; /* true motor shaft angles */
    int64_t count_offset[WMR_WHEELS];
    double torque_nm[WMR_WHEELS]; /* held command */
    uint8_t quick_stop;
    uint8_t started;
    uint64_t reads, writes;
    double time_s;
    /* fault injection */
    uint32_t fault_flags;           /* copied into every feedback */
    uint8_t drop_mask;              /* bit i: drive i's data not fresh */
    int32_t count_jump[WMR_WHEELS]; /* added once to the next counts, then cleared */
} wmr_hal_ideal;

/* plant: parameters of the simulated robot; pose_f: its start pose; dt_s:
 * the control period. Cannot fail (the caller validated plant). */
void wmr_hal_ideal_init(wmr_hal_ideal *h, const wmr_params *plant, const double pose_f[3], double dt_s);

/* The ops table (static, shared); ctx is a wmr_hal_ideal *. */
const wmr_hal_ops *wmr_hal_ideal_ops(void);

/* Advance the plant by dt_s with the held torques (what read() does). */
void wmr_hal_ideal_advance(wmr_hal_ideal *h, double dt_s);

/* Fill fb from the plant's current state (what read() reports). */
void wmr_hal_ideal_feedback(const wmr_hal_ideal *h, wmr_hal_feedback *fb);

#ifdef __cplusplus
}
#endif

#endif /* WMR_HAL_IDEAL_H */
