/* In-process SIL: wmr_step() and wmr::sim::Plant in lock-step (sil.hpp). */
#include "sil.hpp"

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <iterator>
#include <limits>
#include <memory>

#include <time.h>

#include "wmr/config.h"
#include "wmr/plan_file.h"
#include "wmr/plan_synth.h"
#include "wmr/plant.hpp"
#include "wmr/step.h"

namespace wmr::sil {

namespace {

constexpr double kPi = 3.14159265358979323846;

double wrap_pi(double a)
{
    double r = std::fmod(a + kPi, 2.0 * kPi);
    if (r < 0.0) {
        r += 2.0 * kPi;
    }
    return r - kPi;
}

int load_params(const std::string &path, wmr_params *out, std::string *err)
{
    if (path.empty()) {
        wmr_config_defaults(out);
        return 0;
    }
    char msg[WMR_ERR_LEN];
    const int rc = wmr_config_load(path.c_str(), out, msg, sizeof msg);
    if (rc != 0) {
        *err = msg;
    }
    return rc;
}

/* "builtin:paper[:DURATION_S]": the firmware's synthesised plan of the paper's
 * experiment (wmr/plan_synth.h), until the planner's plan files are at hand. */
int load_plan(const std::string &spec, const wmr_params &params, std::vector<wmr_plan_sample> *storage,
              wmr_plan *plan, std::string *err)
{
    char msg[WMR_ERR_LEN] = "";
    const std::string builtin = "builtin:paper";
    if (spec.rfind(builtin, 0) == 0) {
        double duration_s = 17.0;
        if (spec.size() > builtin.size()) {
            if (spec[builtin.size()] != ':') {
                *err = "--plan '" + spec + "': expected builtin:paper or builtin:paper:DURATION_S";
                return -EINVAL;
            }
            char *end = nullptr;
            const std::string d = spec.substr(builtin.size() + 1);
            duration_s = std::strtod(d.c_str(), &end);
            if (end == d.c_str() || *end != '\0' || !(duration_s > 1.0 && duration_s < 1000.0)) {
                *err = "--plan '" + spec + "': duration '" + d + "' must be a number in (1, 1000) s";
                return -EINVAL;
            }
        }
        const uint32_t n = static_cast<uint32_t>(std::lround(duration_s * 1000.0)) + 1u;
        wmr_synth_spec sp;
        wmr_synth_paper_spec(&sp, n);
        sp.duration_s = duration_s;
        storage->resize(n);
        const int rc = wmr_synth_plan(&params, &sp, storage->data(), storage->size(), plan, msg, sizeof msg);
        if (rc != 0) {
            *err = std::string("--plan ") + spec + ": " + msg;
        }
        return rc;
    }
    wmr_plan_header h;
    int rc = wmr_plan_peek_file(spec.c_str(), &h, msg, sizeof msg);
    if (rc != 0) {
        *err = msg;
        return rc;
    }
    storage->resize(h.sample_count);
    rc = wmr_plan_load_file(spec.c_str(), &params, storage->data(), storage->size(), plan, msg, sizeof msg);
    if (rc != 0) {
        *err = msg;
    }
    return rc;
}

} /* namespace */

int parse_mode(const std::string &text, wmr_scaling_mode *out)
{
    return wmr_scaling_mode_parse(text.c_str(), out);
}

int run(const Options &opt, Summary *sum, std::vector<Row> *rows, std::string *err)
{
    const auto wall0 = std::chrono::steady_clock::now();
    wmr_params ctrl;
    wmr_params plant_params;
    int rc = load_params(opt.config, &ctrl, err);
    if (rc != 0) {
        return rc;
    }
    rc = load_params(opt.plant_config.empty() ? opt.config : opt.plant_config, &plant_params, err);
    if (rc != 0) {
        return rc;
    }
    std::vector<wmr_plan_sample> storage;
    wmr_plan plan;
    rc = load_plan(opt.plan, ctrl, &storage, &plan, err);
    if (rc != 0) {
        return rc;
    }

    /* the step's configuration and state are large (preview queue): heap, once */
    auto cfg = std::make_unique<wmr_step_config>();
    auto st = std::make_unique<wmr_step_state>();
    wmr_step_config_defaults(cfg.get(), &ctrl, &plan);
    cfg->mode = opt.mode_given ? opt.mode : ctrl.control.scaling;
    if (opt.paper_eta_exact) {
        cfg->paper_use_eta_exact = 1u; /* else the configuration's [control] paper_eta_exact */
    }
    char msg[WMR_ERR_LEN] = "";
    rc = wmr_step_init(st.get(), cfg.get(), msg, sizeof msg);
    if (rc != 0) {
        *err = std::string("step init: ") + msg;
        return rc;
    }

    wmr::sim::PlantOptions po;
    po.seed = opt.seed;
    po.substeps = opt.substeps;
    po.encoder_noise_counts = opt.encoder_noise_counts;
    po.velocity_noise_rad_s = opt.velocity_noise_rad_s;
    po.uncertainty_percent = opt.uncertainty_percent;
    po.random_uncertainty_signs = opt.uncertainty_random;
    po.initial_pose.x_m = plan.header.start_pose[0];
    po.initial_pose.y_m = plan.header.start_pose[1];
    po.initial_pose.theta_rad = plan.header.start_pose[2];
    rc = wmr::sim::Plant::validate(plant_params, po, err);
    if (rc != 0) {
        return rc;
    }
    wmr::sim::Plant plant(plant_params, po);

    Summary s;
    s.seed = opt.seed;
    s.mode = wmr_scaling_mode_name(cfg->mode);
    s.dt_s = 1.0 / ctrl.loop.rate_hz;
    s.plan_length_m = plan.header.length_m;
    s.nominal_duration_s = plan.header.duration_nominal_s;
    s.eta_paper = plan.header.eta_paper;
    s.eta_exact = plan.header.eta_exact;
    s.scaled_duration_paper_s = plan.header.duration_nominal_s / plan.header.eta_paper;
    s.scaled_duration_exact_s =
        (plan.header.eta_exact > 0.0) ? plan.header.duration_nominal_s / plan.header.eta_exact : 0.0;
    s.duration_optimal_s =
        (plan.header.flags & WMR_PLAN_FLAG_HAS_OPTIMAL) ? plan.header.duration_optimal_s : 0.0;
    s.feedback_margin_nm = ctrl.control.feedback_margin_nm;
    for (unsigned k = 0; k < 3u; ++k) {
        s.goal[k] = plan.header.goal_pose[k];
    }
    s.tau_limit_max_nm = ctrl.robot.tau_max_nm;
    s.tau_limit_min_nm = ctrl.robot.tau_min_nm;
    double eta2 = std::numeric_limits<double>::infinity();
    for (uint32_t k = 0; k < plan.header.sample_count; ++k) {
        const wmr_plan_sample &p = plan.samples[k];
        for (unsigned i = 0; i < WMR_WHEELS; ++i) {
            const double tau = p.a_nm_s2_m[i] * p.sddot_nominal_m_s2 +
                               p.b_nm_s2_m2[i] * p.sdot_nominal_m_s * p.sdot_nominal_m_s +
                               p.c_nm_s_m[i] * p.sdot_nominal_m_s + p.d_nm[i];
            s.nominal_peak_nm = std::fmax(s.nominal_peak_nm, std::fabs(tau));
            /* (4-7): eta^2 <= tau_max / tau (tau > 0), tau_min / tau (tau < 0) */
            if (tau > 0.0) {
                eta2 = std::fmin(eta2, ctrl.robot.tau_max_nm / tau);
            } else if (tau < 0.0) {
                eta2 = std::fmin(eta2, ctrl.robot.tau_min_nm / tau);
            }
        }
    }
    s.eta2_torque = eta2;

    const double dt = s.dt_s;
    const double t_max = opt.max_time_s > 0.0 ? opt.max_time_s : 2.0 * s.nominal_duration_s + 10.0;
    const uint64_t n_max = static_cast<uint64_t>(std::ceil(t_max / dt));
    const double lim_hi = plant_params.robot.tau_max_nm, lim_lo = plant_params.robot.tau_min_nm;
    wmr_step_inputs in{};  // value-initialised: every field 0, as the memset before
    wmr_step_outputs out{};
    double sq_sum = 0.0;
    uint64_t sq_n = 0;
    s.min_normal_force_n = plant.min_normal_force_raw_n();
    if (rows != nullptr) {
        rows->clear();
        if (opt.record_every > 0) {
            rows->reserve(static_cast<size_t>(n_max / static_cast<uint64_t>(opt.record_every) + 2u));
        }
    }
    uint64_t k = 0;
    bool last = false;
    const auto loop0 = std::chrono::steady_clock::now();
    timespec cpu0{};
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &cpu0);
    for (; k < n_max && !last; ++k) {
        for (unsigned i = 0; i < WMR_WHEELS; ++i) {
            in.position_counts[i] = plant.encoder_counts(i);
            in.velocity_counts_s[i] = plant.motor_velocity_counts_s(i);
        }
        in.velocity_valid = opt.drive_velocity ? 1u : 0u;
        in.fresh_mask = 0x3u;
        in.command = (k == 0u) ? WMR_CMD_START : WMR_CMD_NONE;
        wmr_step(st.get(), cfg.get(), &in, dt, &out);

        double tau[2] = {out.torque_nm[0], out.torque_nm[1]};
        if (out.quick_stop != 0u) {
            tau[0] = tau[1] = 0.0; /* quick stop: the drives stop driving */
        }
        for (unsigned i = 0; i < WMR_WHEELS; ++i) {
            if (out.torque_nm[i] > lim_hi || out.torque_nm[i] < lim_lo || !std::isfinite(out.torque_nm[i])) {
                ++s.outside_limits;
            }
            s.peak_cmd_nm = std::fmax(s.peak_cmd_nm, std::fabs(out.torque_nm[i]));
            s.peak_ff_nm = std::fmax(s.peak_ff_nm, std::fabs(out.torque_ff_nm[i]));
            s.tau_max_cmd_nm = std::fmax(s.tau_max_cmd_nm, out.torque_nm[i]);
            s.tau_min_cmd_nm = std::fmin(s.tau_min_cmd_nm, out.torque_nm[i]);
        }
        plant.apply_torque(tau);
        /* the reference and the truth of this cycle: sensors were sampled at
         * the start of the cycle, the torque acts over the next period */
        const wmr::sim::Pose tp = plant.pose();
        if (out.run_state == WMR_RUN_RUNNING || out.run_state == WMR_RUN_STOPPING) {
            const double ex = tp.x_m - out.ref_pose_f[0], ey = tp.y_m - out.ref_pose_f[1];
            const double e = std::sqrt(ex * ex + ey * ey);
            s.max_tracking_error_m = std::fmax(s.max_tracking_error_m, e);
            sq_sum += e * e;
            ++sq_n;
        }
        {
            const double n = plant.min_normal_force_raw_n();
            s.min_normal_force_n = std::fmin(s.min_normal_force_n, n);
            if (n < 0.0) {
                ++s.lifted_cycles;
            }
            s.max_lateral_accel_m_s2 =
                std::fmax(s.max_lateral_accel_m_s2, std::fabs(plant.speed_m_s() * plant.yaw_rate_rad_s()));
        }
        if (!s.reached_done && out.run_state == WMR_RUN_DONE) {
            s.reached_done = true;
            s.run_duration_s = out.time_s;
        }
        last = out.run_state == WMR_RUN_FAULT || (out.run_state == WMR_RUN_DONE && out.hold_released != 0u);
        if (rows != nullptr && opt.record_every > 0 &&
            (k % static_cast<uint64_t>(opt.record_every) == 0u || last || k + 1u == n_max)) {
            Row r;
            r.t_s = static_cast<double>(k) * dt;
            r.s_m = out.s_m;
            r.sdot_m_s = out.sdot_m_s;
            r.sddot_m_s2 = out.sddot_m_s2;
            r.progress_rate = out.progress_rate;
            r.ref_x_m = out.ref_pose_f[0];
            r.ref_y_m = out.ref_pose_f[1];
            r.ref_theta_rad = out.ref_pose_f[2];
            r.ref_v_m_s = out.ref_v_m_s;
            r.ref_w_rad_s = out.ref_w_rad_s;
            r.est_x_m = out.est_pose_f[0];
            r.est_y_m = out.est_pose_f[1];
            r.est_theta_rad = out.est_pose_f[2];
            r.est_v_m_s = out.est_v_m_s;
            r.est_w_rad_s = out.est_w_rad_s;
            r.true_x_m = tp.x_m;
            r.true_y_m = tp.y_m;
            r.true_theta_rad = tp.theta_rad;
            r.true_v_m_s = plant.speed_m_s();
            r.true_w_rad_s = plant.yaw_rate_rad_s();
            for (unsigned i = 0; i < 2u; ++i) {
                r.tau_ff_nm[i] = out.torque_ff_nm[i];
                r.tau_fb_nm[i] = out.torque_fb_nm[i];
                r.tau_cmd_nm[i] = out.torque_nm[i];
                r.tau_applied_nm[i] = plant.applied_torque_nm(i);
            }
            r.saturated_mask = out.saturated_mask;
            r.run_state = static_cast<int>(out.run_state);
            rows->push_back(r);
        }
        plant.advance(dt);
    }
    s.loop_wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - loop0).count();
    timespec cpu1{};
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &cpu1);
    s.loop_cpu_s = static_cast<double>(cpu1.tv_sec - cpu0.tv_sec) + 1e-9 * static_cast<double>(cpu1.tv_nsec - cpu0.tv_nsec);
    s.cycles = k;
    s.saturation_count = out.saturation_count;
    s.plant_clamp_count = plant.clamp_count();
    s.final_state = wmr_run_state_name(out.run_state);
    s.fault = wmr_fault_name(out.fault_code);
    const wmr::sim::Pose tp = plant.pose();
    s.final_error[0] = tp.x_m - s.goal[0];
    s.final_error[1] = tp.y_m - s.goal[1];
    s.final_error[2] = wrap_pi(tp.theta_rad - s.goal[2]);
    s.final_position_error_m = std::hypot(s.final_error[0], s.final_error[1]);
    s.rms_tracking_error_m = sq_n > 0u ? std::sqrt(sq_sum / static_cast<double>(sq_n)) : 0.0;
    s.final_estimate_error_m = std::hypot(out.est_pose_f[0] - tp.x_m, out.est_pose_f[1] - tp.y_m);
    s.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
    *sum = s;
    return 0;
}

int write_csv(const std::string &path, const std::vector<Row> &rows, std::string *err)
{
    FILE *f = std::fopen(path.c_str(), "w");
    if (f == nullptr) {
        *err = path + ": cannot open for writing: " + std::strerror(errno);
        return -errno;
    }
    std::fprintf(f, "t_s,s_m,sdot_m_s,sddot_m_s2,progress_rate,"
                    "ref_x_m,ref_y_m,ref_theta_rad,ref_v_m_s,ref_w_rad_s,"
                    "est_x_m,est_y_m,est_theta_rad,est_v_m_s,est_w_rad_s,"
                    "true_x_m,true_y_m,true_theta_rad,true_v_m_s,true_w_rad_s,"
                    "tau_ff_0_nm,tau_ff_1_nm,tau_fb_0_nm,tau_fb_1_nm,tau_cmd_0_nm,tau_cmd_1_nm,"
                    "tau_applied_0_nm,tau_applied_1_nm,saturated_mask,run_state\n");
    for (const Row &r : rows) {
        std::fprintf(f,
                     "%.6f,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,"
                     "%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%d,%d\n",
                     r.t_s, r.s_m, r.sdot_m_s, r.sddot_m_s2, r.progress_rate, r.ref_x_m, r.ref_y_m,
                     r.ref_theta_rad, r.ref_v_m_s, r.ref_w_rad_s, r.est_x_m, r.est_y_m, r.est_theta_rad,
                     r.est_v_m_s, r.est_w_rad_s, r.true_x_m, r.true_y_m, r.true_theta_rad, r.true_v_m_s,
                     r.true_w_rad_s, r.tau_ff_nm[0], r.tau_ff_nm[1], r.tau_fb_nm[0], r.tau_fb_nm[1],
                     r.tau_cmd_nm[0], r.tau_cmd_nm[1], r.tau_applied_nm[0], r.tau_applied_nm[1],
                     r.saturated_mask, r.run_state);
    }
    if (std::fclose(f) != 0) {
        *err = path + ": write error: " + std::strerror(errno);
        return -EIO;
    }
    return 0;
}

namespace {

std::string jstr(const std::string &v)
{
    std::string o = "\"";
    for (char c : v) {
        if (c == '"' || c == '\\') {
            o += '\\';
            o += c;
        } else if (static_cast<unsigned char>(c) < 0x20u) {
            char b[8];
            std::snprintf(b, sizeof b, "\\u%04x", static_cast<unsigned>(static_cast<unsigned char>(c)));
            o += b;
        } else {
            o += c;
        }
    }
    return o + "\"";
}

std::string jnum(double v)
{
    if (!std::isfinite(v)) {
        return "null";
    }
    char b[40];
    std::snprintf(b, sizeof b, "%.17g", v);
    return b;
}

} /* namespace */

int write_json(const std::string &path, const Options &opt, const Summary &s, std::string *err)
{
    FILE *f = std::fopen(path.c_str(), "w");
    if (f == nullptr) {
        *err = path + ": cannot open for writing: " + std::strerror(errno);
        return -errno;
    }
    const double deg = 180.0 / kPi;
    std::string j = "{\n";
    auto kv = [&](const char *k, const std::string &v, bool comma = true) {
        j += "  \"";
        j += k;
        j += "\": ";
        j += v;
        j += comma ? ",\n" : "\n";
    };
    kv("seed", std::to_string(s.seed));
    kv("mode", jstr(s.mode));
    kv("config", jstr(opt.config));
    kv("plant_config", jstr(opt.plant_config.empty() ? opt.config : opt.plant_config));
    kv("plan", jstr(opt.plan));
    kv("velocity_noise_rad_s", jnum(opt.velocity_noise_rad_s));
    kv("encoder_noise_counts", jnum(opt.encoder_noise_counts));
    kv("uncertainty_percent", jnum(opt.uncertainty_percent));
    kv("uncertainty_random", opt.uncertainty_random ? "true" : "false");
    kv("substeps", std::to_string(opt.substeps));
    kv("dt_s", jnum(s.dt_s));
    kv("plan_length_m", jnum(s.plan_length_m));
    kv("nominal_duration_s", jnum(s.nominal_duration_s));
    kv("nominal_peak_nm", jnum(s.nominal_peak_nm));
    kv("eta2_torque", jnum(s.eta2_torque));
    kv("eta_paper", jnum(s.eta_paper));
    kv("eta_paper_squared", jnum(s.eta_paper * s.eta_paper));
    kv("eta_exact", jnum(s.eta_exact));
    kv("scaled_duration_paper_s", jnum(s.scaled_duration_paper_s));
    kv("scaled_duration_exact_s", jnum(s.scaled_duration_exact_s));
    kv("duration_optimal_s", jnum(s.duration_optimal_s));
    kv("feedback_margin_nm", jnum(s.feedback_margin_nm));
    kv("goal", "[" + jnum(s.goal[0]) + ", " + jnum(s.goal[1]) + ", " + jnum(s.goal[2]) + "]");
    kv("tau_max_nm", jnum(s.tau_limit_max_nm));
    kv("tau_min_nm", jnum(s.tau_limit_min_nm));
    kv("run_duration_s", jnum(s.run_duration_s));
    kv("reached_done", s.reached_done ? "true" : "false");
    kv("final_state", jstr(s.final_state));
    kv("fault", jstr(s.fault));
    kv("cycles", std::to_string(s.cycles));
    kv("peak_cmd_nm", jnum(s.peak_cmd_nm));
    kv("peak_ff_nm", jnum(s.peak_ff_nm));
    kv("max_cmd_nm", jnum(s.tau_max_cmd_nm));
    kv("min_cmd_nm", jnum(s.tau_min_cmd_nm));
    kv("saturation_count", std::to_string(s.saturation_count));
    kv("plant_clamp_count", std::to_string(s.plant_clamp_count));
    kv("outside_limits", std::to_string(s.outside_limits));
    kv("final_error_x_m", jnum(s.final_error[0]));
    kv("final_error_y_m", jnum(s.final_error[1]));
    kv("final_error_theta_deg", jnum(s.final_error[2] * deg));
    kv("final_position_error_m", jnum(s.final_position_error_m));
    kv("max_tracking_error_m", jnum(s.max_tracking_error_m));
    kv("rms_tracking_error_m", jnum(s.rms_tracking_error_m));
    kv("final_estimate_error_m", jnum(s.final_estimate_error_m));
    kv("loop_wall_s", jnum(s.loop_wall_s));
    kv("loop_cpu_s", jnum(s.loop_cpu_s));
    kv("min_normal_force_n", jnum(s.min_normal_force_n));
    kv("lifted_cycles", std::to_string(s.lifted_cycles));
    kv("max_lateral_accel_m_s2", jnum(s.max_lateral_accel_m_s2));
    kv("wall_s", jnum(s.wall_s), false);
    j += "}\n";
    const size_t n = std::fwrite(j.data(), 1, j.size(), f);
    if (std::fclose(f) != 0 || n != j.size()) {
        *err = path + ": write error";
        return -EIO;
    }
    return 0;
}

} /* namespace wmr::sil */
