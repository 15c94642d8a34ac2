/*
 * The cycle record: everything one control cycle hands to the logger. The
 * control loop fills one per cycle - the step's inputs and outputs as they
 * are (wmr/step.h), the HAL's view of the drives and bus, and the loop's own
 * timing - and pushes it onto the logger's ring (wmr/logger.h). The logger
 * thread turns records into the LCM messages of lcmtypes/ (docs/logging.md
 * maps fields to channels).
 *
 * Plain data, fixed size, no pointers: copied by value into the ring.
 * Frames and wheel index as everywhere (docs/architecture.md).
 */
#ifndef WMR_LOG_RECORD_H
#define WMR_LOG_RECORD_H

#include <stdint.h>

#include "wmr/hal.h"
#include "wmr/params.h"
#include "wmr/step.h"

#ifdef __cplusplus
extern "C" {
#endif

/* The loop program's own figures. Latency = actual minus planned wake-up time
 * of a cycle (CLOCK_MONOTONIC); min/mean/max are over every cycle since the
 * loop started (the figures the program prints at exit). */
typedef struct wmr_log_loop {
    int64_t wake_latency_ns; /* this cycle */
    int64_t cycle_exec_ns;   /* this cycle: wake-up to command written */
    int64_t wake_latency_min_ns;
    int64_t wake_latency_max_ns;
    double wake_latency_mean_ns;
    uint64_t overruns; /* cycles that ended after the next one was due */
} wmr_log_loop;

typedef struct wmr_log_record {
    int64_t sample_utime;           /* CLOCK_REALTIME [us] when the cycle sampled its inputs */
    double dt_s;                    /* the dt_s passed to wmr_step() */
    wmr_step_inputs in;             /* as passed to wmr_step() */
    wmr_step_outputs out;           /* as wmr_step() returned them; out.cycle numbers records */
    uint16_t emcy_code[WMR_WHEELS]; /* wmr_hal_feedback.emcy_code (not a step input) */
    wmr_log_loop loop;
    wmr_hal_stats hal; /* wmr_hal_ops.get_stats; cumulative counters, so it may be
                                             filled only every Nth record (all zero = not sampled):
                                             the logger publishes each counter's largest value */
} wmr_log_record;

#ifdef __cplusplus
}
#endif

#endif /* WMR_LOG_RECORD_H */
