/*
 * The body of one control cycle, between the clock and the logger:
 *
 *     HAL read -> the step's inputs -> wmr_step -> the torque command -> HAL write
 *
 * wmr-controller runs it at its fixed rate (main.c: the clock, the schedule,
 * the log record); the tests run the same code against the in-process plant,
 * with a hook between the two halves. No clock, no allocation.
 * docs/control.md, "The loop"; docs/architecture.md, "Where things are".
 */
#ifndef WMR_LOOP_H
#define WMR_LOOP_H

#include <stdint.h>

#include "wmr/hal.h"
#include "wmr/step.h"

#ifdef __cplusplus
extern "C" {
#endif

/* One cycle's traffic with the HAL. */
typedef struct wmr_loop_io {
    wmr_hal_feedback fb; /* what the HAL read this cycle */
    int read_rc;         /* the read's return; < 0: an I/O fault (WMR_HAL_FAULT_IO in in.fault_flags) */
    wmr_step_inputs in;  /* the step's inputs, from fb */
    wmr_hal_command cmd; /* what was written */
    int write_rc;        /* the write's return */
} wmr_loop_io;

/* The run's command at loop cycle c (from 0): START in cycle 1, after the
 * odometry has anchored its counts in cycle 0; QUICK_STOP when a stop is
 * requested (a signal: docs/control.md, "Signals and exit status"). */
wmr_step_command wmr_loop_command_at(uint64_t c, int stop_requested);

/* The step's inputs from the HAL's feedback; a failed read (read_rc < 0)
 * is an I/O fault unless the HAL named a fault itself. */
void wmr_loop_inputs(const wmr_hal_feedback *fb, int read_rc, wmr_step_command command, wmr_step_inputs *in);

/* The first half: read the HAL (until deadline_ns on CLOCK_MONOTONIC) into
 * io->fb and map it into io->in. */
void wmr_loop_sense(const wmr_hal *hal, int64_t deadline_ns, wmr_step_command command, wmr_loop_io *io);

/* The second half: the step on io->in over dt_s, then its torque command
 * (and quick stop) to the HAL. */
void wmr_loop_act(const wmr_hal *hal, wmr_step_state *st, const wmr_step_config *cfg, double dt_s, wmr_loop_io *io,
                  wmr_step_outputs *out);

#ifdef __cplusplus
}
#endif

#endif /* WMR_LOOP_H */
