// Closed loop of the step function and the ideal plant, in process, lock-step:
// the loop program's cycle body (firmware/src/app/loop.h) against the ideal HAL.
#ifndef WMR_TESTS_SIM_LOOP_HPP
#define WMR_TESTS_SIM_LOOP_HPP

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <functional>
#include <vector>

extern "C" {
#include "hal_ideal.h"
#include "loop.h"
#include "wmr/config.h"
#include "wmr/plan_synth.h"
#include "wmr/step.h"
}

struct RunResult {
    bool done = false;
    double done_time_s = 0.0;
    uint32_t saturations = 0;
    double max_cmd_nm = 0.0; // max |ff + fb| before saturation
    double max_ff_nm = 0.0;
    double max_point_error_m = 0.0;
    double true_pose[3] = {0, 0, 0};
    double est_pose[3] = {0, 0, 0};
    uint64_t cycles = 0;
    wmr_run_state state = WMR_RUN_IDLE;
    wmr_fault_code fault = WMR_FAULT_NONE;
    double min_rate = 1e9;
};

using StepHook =
    std::function<void(uint64_t cycle, wmr_step_inputs &in, const wmr_step_outputs &out, wmr_hal_ideal &plant)>;

inline RunResult run_closed_loop(const wmr_step_config &cfg, const wmr_params &plant_params, double max_time_s,
                                 const StepHook &hook = {}, const double *plant_pose = nullptr)
{
    wmr_step_state st;
    char err[256];
    RunResult r;
    if (wmr_step_init(&st, &cfg, err, sizeof err) != 0) {
        std::printf("init: %s\n", err);
        r.fault = WMR_FAULT_INTERNAL;
        return r;
    }
    const double dt = 1.0 / cfg.params.loop.rate_hz;
    wmr_hal_ideal plant;
    wmr_hal_ideal_init(&plant, &plant_params, plant_pose != nullptr ? plant_pose : cfg.plan.header.start_pose, dt);
    const wmr_hal hal = {wmr_hal_ideal_ops(), &plant};
    hal.ops->start(&plant, &plant_params);
    wmr_step_outputs out{};
    const uint64_t max_cycles = static_cast<uint64_t>(max_time_s / dt);
    for (uint64_t c = 0; c < max_cycles; ++c) {
        wmr_loop_io io;
        wmr_loop_sense(&hal, 0, wmr_loop_command_at(c, 0), &io);
        if (hook) {
            hook(c, io.in, out, plant);
        }
        wmr_loop_act(&hal, &st, &cfg, dt, &io, &out);
        r.cycles = c + 1;
        if (out.run_state == WMR_RUN_RUNNING || out.run_state == WMR_RUN_STOPPING) {
            for (unsigned i = 0; i < WMR_WHEELS; ++i) {
                r.max_cmd_nm = std::fmax(r.max_cmd_nm, std::fabs(out.torque_ff_nm[i] + out.torque_fb_nm[i]));
                r.max_ff_nm = std::fmax(r.max_ff_nm, std::fabs(out.torque_ff_nm[i]));
            }
            r.max_point_error_m = std::fmax(r.max_point_error_m, out.point_error_m);
            if (out.sdot_m_s > 0.05) {
                r.min_rate = std::fmin(r.min_rate, out.progress_rate);
            }
        }
        if (out.run_state == WMR_RUN_DONE && !r.done) {
            r.done = true;
            r.done_time_s = out.time_s;
        }
        if (out.run_state == WMR_RUN_FAULT || (out.run_state == WMR_RUN_DONE && out.hold_released)) {
            break;
        }
    }
    r.saturations = out.saturation_count;
    r.state = out.run_state;
    r.fault = out.fault_code;
    for (int i = 0; i < 3; ++i) {
        r.true_pose[i] = plant.pose_f[i];
        r.est_pose[i] = out.est_pose_f[i];
    }
    return r;
}

// A straight line of length_m with a trapezoidal time law (the synthesised
// plans of the firmware tests, wmr/plan_synth.h).
inline wmr_synth_spec line_spec(double length_m, double duration_s, double accel_time_s, uint32_t sample_count)
{
    wmr_synth_spec spec{};
    spec.kind = WMR_SYNTH_LINE;
    spec.length_m = length_m;
    spec.duration_s = duration_s;
    spec.accel_time_s = accel_time_s;
    spec.sample_count = sample_count;
    return spec;
}

// Plan storage that outlives the config.
struct SynthPlan {
    std::vector<wmr_plan_sample> samples;
    wmr_plan plan{};
    bool build(const wmr_params &p, const wmr_synth_spec &spec)
    {
        samples.resize(spec.sample_count);
        char err[256];
        const int rc = wmr_synth_plan(&p, &spec, samples.data(), samples.size(), &plan, err, sizeof err);
        if (rc != 0) {
            std::printf("synth: %s\n", err);
        }
        return rc == 0;
    }
};

inline wmr_params default_params()
{
    wmr_params p;
    wmr_config_defaults(&p);
    return p;
}

#endif
