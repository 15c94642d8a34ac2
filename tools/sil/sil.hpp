/*
 * In-process software-in-the-loop: the firmware's step function
 * (firmware/include/wmr/step.h) and the plant (sim/include/wmr/plant.hpp) in
 * lock-step in one process. Used by wmr-sil, bench_sil and the tests.
 * docs/experiments.md.
 */
#ifndef WMR_SIL_HPP
#define WMR_SIL_HPP

#include <array>
#include <cstdint>
#include <string>

#include "wmr/plant.hpp"
#include <vector>

#include "wmr/params.h"
#include "wmr/plan.h"

namespace wmr::sil {

struct Options {
    std::string config;       /* controller configuration (INI); "" = built-in defaults */
    std::string plant_config; /* plant configuration; "" = the controller's */
    std::string plan;         /* plan file; "builtin:paper" = firmware's synthesised paper plan */
    bool mode_given = false;  /* false: the configuration's control.scaling */
    wmr_scaling_mode mode = WMR_SCALING_ONLINE;
    bool paper_eta_exact = false; /* paper mode: use the plan's eta_exact instead of eta_paper */
    uint64_t seed = 1;
    double velocity_noise_rad_s = 0.01; /* the default noise (docs/experiments.md) */
    double encoder_noise_counts = 1.0;
    double uncertainty_percent = 5.0;
    bool uncertainty_random = false;
    int substeps = 2;             /* plant steps per control period (0.5 ms at 1 kHz; docs/experiments.md) */
    bool slipping = true;         /* the plant's wheels may slip (docs/sim.md, "Slip"); false: they never do */
    double floor_friction = -1.0; /* the floor under the plant; < 0: the plant configuration's [floor] */
    bool drive_velocity = true;   /* feed the drive-measured velocity (0x606C) to the step */
    double max_time_s = 0.0;      /* 0: 2 x nominal duration + 10 s */
    int record_every = 0;         /* 0: no time series; n: every n-th cycle (and the last) */
};

/* One row of the time series. */
struct Row {
    double t_s;
    double s_m, sdot_m_s, sddot_m_s2, progress_rate;
    double ref_x_m, ref_y_m, ref_theta_rad, ref_v_m_s, ref_w_rad_s;
    double est_x_m, est_y_m, est_theta_rad, est_v_m_s, est_w_rad_s;
    double true_x_m, true_y_m, true_theta_rad, true_v_m_s, true_w_rad_s;
    double tau_ff_nm[2], tau_fb_nm[2], tau_cmd_nm[2], tau_applied_nm[2];
    int saturated_mask;
    int run_state;
    double friction_used[2], slip_m_s[2]; /* the plant's floor (slipping plant; 0 rolling) */
};

struct Summary {
    uint64_t seed = 0;
    std::string mode;
    double dt_s = 0.0;
    /* plan */
    double plan_length_m = 0.0;
    double nominal_duration_s = 0.0;
    double nominal_peak_nm = 0.0;            /* peak |a sddot + b sdot^2 + c sdot + d| of the nominal law */
    double eta2_torque = 0.0;                /* (4-7) on the nominal torques alone, before any speed cap */
    double eta_paper = 0.0, eta_exact = 0.0; /* the plan header's (after the planner's caps) */
    double scaled_duration_paper_s = 0.0;    /* T / eta_paper */
    double scaled_duration_exact_s = 0.0;    /* T / eta_exact */
    double duration_optimal_s = 0.0;         /* the plan's time-optimal duration, 0 without the profile */
    double feedback_margin_nm = 0.0;         /* [control] feedback_margin_nm of the controller */
    std::array<double, 3> goal{};            /* x_m, y_m, theta_rad */
    /* run */
    double run_duration_s = 0.0; /* START to end of plan (DONE) */
    bool reached_done = false;
    std::string final_state, fault;
    uint64_t cycles = 0;
    double peak_cmd_nm = 0.0; /* peak |commanded torque| */
    double peak_ff_nm = 0.0;  /* peak |feed-forward torque| */
    double tau_min_cmd_nm = 0.0, tau_max_cmd_nm = 0.0;
    uint32_t saturation_count = 0;     /* cycles the step clipped a torque */
    uint64_t plant_clamp_count = 0;    /* demands the drive clamped (outside the limits) */
    uint64_t outside_limits = 0;       /* commanded torques outside [tau_min, tau_max] */
    double final_error[3] = {0, 0, 0}; /* true pose - goal: x_m, y_m, theta_rad (wrapped) */
    double final_position_error_m = 0.0;
    double max_tracking_error_m = 0.0; /* max |true body position - reference position| while running */
    double rms_tracking_error_m = 0.0;
    double final_estimate_error_m = 0.0; /* |estimate - true| at the end (dead-reckoning drift) */
    double min_normal_force_n = 0.0;     /* smallest normal force of the four-contact split (plant) */
    uint64_t lifted_cycles = 0;          /* cycles in which it was < 0: a contact lifts */
    /* the floor (slipping plant: wmr::sim::Plant::ContactStats) */
    wmr::sim::Plant::ContactStats contact{};
    bool tipped = false;
    double max_lateral_accel_m_s2 = 0.0; /* max |v w| of the true plant: the grip a no-slip run needs */
    double wall_s = 0.0;                 /* whole run() incl. loading the plan */
    double loop_wall_s = 0.0;            /* the lock-step loop alone */
    double loop_cpu_s = 0.0;             /* its thread CPU time (robust to a shared machine) */
    double tau_limit_max_nm = 0.0, tau_limit_min_nm = 0.0;
};

/* Run one SIL experiment. rows may be NULL. Returns 0, or a negative errno
 * code with a message in *err (configuration, plan, step init). */
int run(const Options &opt, Summary *summary, std::vector<Row> *rows, std::string *err);

/* Write the series as CSV / the summary as JSON. Return 0 or -errno (message in *err). */
int write_csv(const std::string &path, const std::vector<Row> &rows, std::string *err);
int write_json(const std::string &path, const Options &opt, const Summary &s, std::string *err);

/* Parse "off|paper|online|time-optimal". Returns 0 or -EINVAL. */
int parse_mode(const std::string &text, wmr_scaling_mode *out);

} /* namespace wmr::sil */

#endif
