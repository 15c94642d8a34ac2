/*
 * Hardware abstraction: what the control loop needs of the two motor drives.
 *
 * A backend is an ops table plus an opaque context (void *ctx). The loop calls,
 * every cycle, in this order:
 *
 *     read(ctx, &feedback, deadline_ns)   encoders and drive status of this cycle
 *     ... wmr_step() ...
 *     write(ctx, &command)                torques (or quick stop) for the drives
 *
 * Data flows one way: encoders -> HAL -> step -> torques -> HAL.
 * Backends: "socketcan" (CiA 402 drives over a SocketCAN interface,
 * hal/src/socketcan*.c) and in-process ones for tests and simulation. The HAL
 * knows nothing of the simulator.
 *
 * Return contract: 0 or a count on success, a negative errno-style code on
 * error. A failed read or write leaves the drives in, or sends them to, quick
 * stop; the loop then goes to its safe state.
 */
#ifndef WMR_HAL_H
#define WMR_HAL_H

#include <stdint.h>

#include "wmr/params.h"

#ifdef __cplusplus
extern "C" {
#endif

/* wmr_hal_feedback.fault_flags: why a drive or the bus is not usable. */
#define WMR_HAL_FAULT_DRIVE_FAULT   0x0001u /* statusword says Fault (CiA 402) */
#define WMR_HAL_FAULT_EMCY          0x0002u /* an EMCY frame arrived */
#define WMR_HAL_FAULT_HEARTBEAT     0x0004u /* heartbeat missing past the timeout */
#define WMR_HAL_FAULT_TPDO_TIMEOUT  0x0008u /* TPDO missing for tpdo_timeout_cycles */
#define WMR_HAL_FAULT_BUS_OFF       0x0010u /* CAN controller bus-off */
#define WMR_HAL_FAULT_BUS_ERROR     0x0020u /* controller problem, missing ACK, ... */
#define WMR_HAL_FAULT_NOT_ENABLED   0x0040u /* drive left Operation enabled */
#define WMR_HAL_FAULT_IO            0x0080u /* socket error */
#define WMR_HAL_FAULT_NOT_FOLLOWING 0x0100u /* CST: statusword bit 12 clear (target ignored) after enable */

/* One cycle's feedback, index as the wheels (0 right, 1 left). */
typedef struct wmr_hal_feedback {
    int32_t position_counts[WMR_WHEELS];   /* 0x6064 position actual, motor encoder counts, wraps */
    int32_t velocity_counts_s[WMR_WHEELS]; /* 0x606C velocity actual [counts/s] */
    uint16_t statusword[WMR_WHEELS];       /* 0x6041 */
    uint16_t emcy_code[WMR_WHEELS];        /* last EMCY error code, 0 if none */
    uint8_t fresh_mask;                    /* bit i: drive i's TPDO arrived this cycle */
    uint8_t velocity_valid;                /* 1 if velocity_counts_s is measured by the drive */
    uint16_t reserved;
    uint32_t fault_flags;     /* WMR_HAL_FAULT_*, any drive or the bus */
    uint8_t fault_drive_mask; /* bit i: the fault concerns drive i */
    uint64_t rx_time_ns;      /* receive time of the newest TPDO (kernel, CLOCK_REALTIME) */
} wmr_hal_feedback;

typedef struct wmr_hal_command {
    double torque_nm[WMR_WHEELS]; /* motor torque demand, + drives the wheel forward */
    uint8_t quick_stop;           /* 1: send the drives to Quick stop active */
} wmr_hal_command;

typedef struct wmr_hal_stats {
    uint64_t tx_frames, rx_frames;
    uint64_t tx_enobufs;         /* sends dropped because the socket queue was full */
    uint64_t rx_deadline_misses; /* cycles whose TPDOs did not all arrive by the deadline */
    uint64_t error_frames;
    uint64_t unknown_frames; /* frames that got past the filters but were not understood */
    uint64_t emcy_warnings;  /* EMCY taken as warnings (docs/can.md, "The drive does what it was told") */
    uint64_t sync_count;     /* SYNCs sent, the bus's cycle count (docs/faults.md maps
                                             loop cycles to them); 0 for a HAL without SYNC */
} wmr_hal_stats;

typedef struct wmr_hal_ops {
    const char *name;
    /* Bring the drives up to Operation enabled (boot, configuration, power
     * state machine). Blocking, bounded by the backend's own timeouts. */
    int (*start)(void *ctx, const wmr_params *params);
    /* Start a cycle (SYNC) and collect its feedback until deadline_ns
     * (CLOCK_MONOTONIC). Never blocks past the deadline. */
    int (*read)(void *ctx, wmr_hal_feedback *fb, int64_t deadline_ns);
    /* Send this cycle's command. Never blocks. */
    int (*write)(void *ctx, const wmr_hal_command *cmd);
    /* Quick stop both drives, then disable them; bounded time. */
    void (*stop)(void *ctx);
    void (*get_stats)(void *ctx, wmr_hal_stats *stats);
    /* The backend's first fault or start failure in words (node, object,
     * value), "" if none; valid until the next call into the HAL. */
    const char *(*error_text)(void *ctx);
} wmr_hal_ops;

typedef struct wmr_hal {
    const wmr_hal_ops *ops;
    void *ctx;
} wmr_hal;

#ifdef __cplusplus
}
#endif

#endif /* WMR_HAL_H */
