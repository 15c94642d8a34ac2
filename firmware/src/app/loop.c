/*
 * One control cycle's body: see loop.h.
 */
#include <string.h>

#include "loop.h"

wmr_step_command wmr_loop_command_at(uint64_t c, int stop_requested)
{
    if (stop_requested) {
        return WMR_CMD_QUICK_STOP;
    }
    return (c == 1u) ? WMR_CMD_START : WMR_CMD_NONE;
}

void wmr_loop_inputs(const wmr_hal_feedback *fb, int read_rc, wmr_step_command command, wmr_step_inputs *in)
{
    memset(in, 0, sizeof *in);
    for (unsigned i = 0; i < WMR_WHEELS; ++i) {
        in->position_counts[i] = fb->position_counts[i];
        in->velocity_counts_s[i] = fb->velocity_counts_s[i];
        in->statusword[i] = fb->statusword[i];
    }
    in->velocity_valid = fb->velocity_valid;
    in->fresh_mask = fb->fresh_mask;
    in->fault_flags = fb->fault_flags;
    in->fault_drive_mask = fb->fault_drive_mask;
    if (read_rc < 0 && in->fault_flags == 0u) {
        in->fault_flags = WMR_HAL_FAULT_IO;
    }
    in->command = command;
}

void wmr_loop_sense(const wmr_hal *hal, int64_t deadline_ns, wmr_step_command command, wmr_loop_io *io)
{
    memset(&io->fb, 0, sizeof io->fb);
    io->read_rc = hal->ops->read(hal->ctx, &io->fb, deadline_ns);
    wmr_loop_inputs(&io->fb, io->read_rc, command, &io->in);
}

void wmr_loop_act(const wmr_hal *hal, wmr_step_state *st, const wmr_step_config *cfg, double dt_s, wmr_loop_io *io,
                  wmr_step_outputs *out)
{
    wmr_step(st, cfg, &io->in, dt_s, out);
    io->cmd.torque_nm[0] = out->torque_nm[0];
    io->cmd.torque_nm[1] = out->torque_nm[1];
    io->cmd.quick_stop = out->quick_stop;
    io->write_rc = hal->ops->write(hal->ctx, &io->cmd);
}
