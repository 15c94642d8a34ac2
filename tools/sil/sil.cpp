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
#include "wmr/json.hpp"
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
int load_plan(const std::string &spec, const wmr_params &params, std::vector<wmr_plan_sample> *storage, wmr_plan *plan,
              std::string *err)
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

namespace {

/* The step on the plan, in the mode asked for; heap (the preview queue is
 * large), once. 0, or the error code with *err. */
int make_step(const Options &opt, const wmr_params &ctrl, const wmr_plan &plan, std::unique_ptr<wmr_step_config> *cfg,
              std::unique_ptr<wmr_step_state> *st, std::string *err)
{
    *cfg = std::make_unique<wmr_step_config>();
    *st = std::make_unique<wmr_step_state>();
    wmr_step_config_defaults(cfg->get(), &ctrl, &plan);
    (*cfg)->mode = opt.mode_given ? opt.mode : ctrl.control.scaling;
    if (opt.paper_eta_exact) {
        (*cfg)->paper_use_eta_exact = 1u; /* else the configuration's [control] paper_eta_exact */
    }
    char msg[WMR_ERR_LEN] = "";
    const int rc = wmr_step_init(st->get(), cfg->get(), msg, sizeof msg);
    if (rc != 0) {
        *err = std::string("step init: ") + msg;
    }
    return rc;
}

wmr::sim::PlantOptions plant_options(const Options &opt, const wmr_plan &plan)
{
    wmr::sim::PlantOptions po;
    po.seed = opt.seed;
    po.substeps = opt.substeps;
    po.encoder_noise_counts = opt.encoder_noise_counts;
    po.velocity_noise_rad_s = opt.velocity_noise_rad_s;
    po.uncertainty_percent = opt.uncertainty_percent;
    po.random_uncertainty_signs = opt.uncertainty_random;
    po.contact = opt.slipping ? wmr::sim::Contact::kSlipping : wmr::sim::Contact::kRolling;
    po.floor_friction = opt.floor_friction;
    po.initial_pose.x_m = plan.header.start_pose[0];
    po.initial_pose.y_m = plan.header.start_pose[1];
    po.initial_pose.theta_rad = plan.header.start_pose[2];
    return po;
}

/* The plan's figures in the summary: durations, limits, the nominal peak
 * torque and the (4-7) bound eta^2 <= tau_max / tau (tau > 0), tau_min / tau
 * (tau < 0) of its tables. */
void plan_figures(const wmr_plan &plan, const wmr_params &ctrl, Summary *s)
{
    const wmr_plan_header &h = plan.header;
    s->dt_s = 1.0 / ctrl.loop.rate_hz;
    s->plan_length_m = h.length_m;
    s->nominal_duration_s = h.duration_nominal_s;
    s->eta_paper = h.eta_paper;
    s->eta_exact = h.eta_exact;
    s->scaled_duration_paper_s = h.duration_nominal_s / h.eta_paper;
    s->scaled_duration_exact_s = (h.eta_exact > 0.0) ? h.duration_nominal_s / h.eta_exact : 0.0;
    s->duration_optimal_s = (h.flags & WMR_PLAN_FLAG_HAS_OPTIMAL) ? h.duration_optimal_s : 0.0;
    s->feedback_margin_nm = ctrl.control.feedback_margin_nm;
    for (unsigned k = 0; k < 3u; ++k) {
        s->goal[k] = h.goal_pose[k];
    }
    s->tau_limit_max_nm = ctrl.robot.tau_max_nm;
    s->tau_limit_min_nm = ctrl.robot.tau_min_nm;
    double eta2 = std::numeric_limits<double>::infinity();
    for (uint32_t k = 0; k < h.sample_count; ++k) {
        const wmr_plan_sample &p = plan.samples[k];
        for (unsigned i = 0; i < WMR_WHEELS; ++i) {
            const double tau = p.a_nm_s2_m[i] * p.sddot_nominal_m_s2 +
                               p.b_nm_s2_m2[i] * p.sdot_nominal_m_s * p.sdot_nominal_m_s +
                               p.c_nm_s_m[i] * p.sdot_nominal_m_s + p.d_nm[i];
            s->nominal_peak_nm = std::fmax(s->nominal_peak_nm, std::fabs(tau));
            if (tau > 0.0) {
                eta2 = std::fmin(eta2, ctrl.robot.tau_max_nm / tau);
            } else if (tau < 0.0) {
                eta2 = std::fmin(eta2, ctrl.robot.tau_min_nm / tau);
            }
        }
    }
    s->eta2_torque = eta2;
}

/* The step's inputs of cycle k: the plant's encoders (always fresh), START
 * in the first cycle. */
void sense(const wmr::sim::Plant &plant, const Options &opt, uint64_t k, wmr_step_inputs *in)
{
    for (unsigned i = 0; i < WMR_WHEELS; ++i) {
        in->position_counts[i] = plant.encoder_counts(i);
        in->velocity_counts_s[i] = plant.motor_velocity_counts_s(i);
    }
    in->velocity_valid = opt.drive_velocity ? 1u : 0u;
    in->fresh_mask = 0x3u;
    in->command = (k == 0u) ? WMR_CMD_START : WMR_CMD_NONE;
}

/* The step's torque to the plant (zero on quick stop: the drives stop
 * driving), with the command's figures against the plant's limits. */
void actuate(wmr::sim::Plant *plant, const wmr_step_outputs &out, const wmr_params &plant_params, Summary *s)
{
    double tau[2] = {out.torque_nm[0], out.torque_nm[1]};
    if (out.quick_stop != 0u) {
        tau[0] = tau[1] = 0.0;
    }
    const double lim_hi = plant_params.robot.tau_max_nm, lim_lo = plant_params.robot.tau_min_nm;
    for (unsigned i = 0; i < WMR_WHEELS; ++i) {
        if (out.torque_nm[i] > lim_hi || out.torque_nm[i] < lim_lo || !std::isfinite(out.torque_nm[i])) {
            ++s->outside_limits;
        }
        s->peak_cmd_nm = std::fmax(s->peak_cmd_nm, std::fabs(out.torque_nm[i]));
        s->peak_ff_nm = std::fmax(s->peak_ff_nm, std::fabs(out.torque_ff_nm[i]));
        s->tau_max_cmd_nm = std::fmax(s->tau_max_cmd_nm, out.torque_nm[i]);
        s->tau_min_cmd_nm = std::fmin(s->tau_min_cmd_nm, out.torque_nm[i]);
    }
    plant->apply_torque(tau);
}

/* The truth against the reference of this cycle (sensors were sampled at the
 * start of the cycle, the torque acts over the next period), the contacts and
 * the lateral acceleration. */
struct Tracking {
    double sq_sum = 0.0;
    uint64_t sq_n = 0;
};

void judge(const wmr::sim::Plant &plant, const wmr_step_outputs &out, Tracking *tr, Summary *s)
{
    const wmr::sim::Pose tp = plant.pose();
    if (out.run_state == WMR_RUN_RUNNING || out.run_state == WMR_RUN_STOPPING) {
        const double ex = tp.x_m - out.ref_pose_f[0], ey = tp.y_m - out.ref_pose_f[1];
        const double e = std::sqrt(ex * ex + ey * ey);
        s->max_tracking_error_m = std::fmax(s->max_tracking_error_m, e);
        tr->sq_sum += e * e;
        ++tr->sq_n;
    }
    const double n = plant.min_normal_force_raw_n();
    s->min_normal_force_n = std::fmin(s->min_normal_force_n, n);
    if (n < 0.0) {
        ++s->lifted_cycles;
    }
    s->max_lateral_accel_m_s2 =
        std::fmax(s->max_lateral_accel_m_s2, std::fabs(plant.speed_m_s() * plant.yaw_rate_rad_s()));
    if (!s->reached_done && out.run_state == WMR_RUN_DONE) {
        s->reached_done = true;
        s->run_duration_s = out.time_s;
    }
}

Row make_row(const wmr::sim::Plant &plant, const wmr_step_outputs &out, double t_s)
{
    const wmr::sim::Pose tp = plant.pose();
    Row r;
    r.t_s = t_s;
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
        r.friction_used[i] = plant.friction_used(i);
        r.slip_m_s[i] = plant.slip_speed_m_s(i);
    }
    r.saturated_mask = out.saturated_mask;
    r.run_state = static_cast<int>(out.run_state);
    return r;
}

/* The end of the run in the summary: the plant's truth against the goal and
 * the estimate. */
void final_figures(const wmr::sim::Plant &plant, const wmr_step_outputs &out, const Tracking &tr, Summary *s)
{
    s->saturation_count = out.saturation_count;
    s->plant_clamp_count = plant.clamp_count();
    s->final_state = wmr_run_state_name(out.run_state);
    s->fault = wmr_fault_name(out.fault_code);
    const wmr::sim::Pose tp = plant.pose();
    s->final_error[0] = tp.x_m - s->goal[0];
    s->final_error[1] = tp.y_m - s->goal[1];
    s->final_error[2] = wrap_pi(tp.theta_rad - s->goal[2]);
    s->final_position_error_m = std::hypot(s->final_error[0], s->final_error[1]);
    s->rms_tracking_error_m = tr.sq_n > 0u ? std::sqrt(tr.sq_sum / static_cast<double>(tr.sq_n)) : 0.0;
    s->final_estimate_error_m = std::hypot(out.est_pose_f[0] - tp.x_m, out.est_pose_f[1] - tp.y_m);
    s->contact = plant.contact_stats();
    s->tipped = plant.tipped();
}

double cpu_s()
{
    timespec t{};
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
    return static_cast<double>(t.tv_sec) + 1e-9 * static_cast<double>(t.tv_nsec);
}

} /* namespace */

int run(const Options &opt, Summary *sum, std::vector<Row> *rows, std::string *err)
{
    const auto wall0 = std::chrono::steady_clock::now();
    wmr_params ctrl;
    wmr_params plant_params;
    std::vector<wmr_plan_sample> storage;
    wmr_plan plan{};
    std::unique_ptr<wmr_step_config> cfg;
    std::unique_ptr<wmr_step_state> st;
    int rc = load_params(opt.config, &ctrl, err);
    if (rc == 0) {
        rc = load_params(opt.plant_config.empty() ? opt.config : opt.plant_config, &plant_params, err);
    }
    if (rc == 0) {
        rc = load_plan(opt.plan, ctrl, &storage, &plan, err);
    }
    if (rc == 0) {
        rc = make_step(opt, ctrl, plan, &cfg, &st, err);
    }
    if (rc != 0) {
        return rc;
    }
    const wmr::sim::PlantOptions po = plant_options(opt, plan);
    rc = wmr::sim::Plant::validate(plant_params, po, err);
    if (rc != 0) {
        return rc;
    }
    wmr::sim::Plant plant(plant_params, po);
    Summary s;
    s.seed = opt.seed;
    s.mode = wmr_scaling_mode_name(cfg->mode);
    plan_figures(plan, ctrl, &s);

    const double dt = s.dt_s;
    const double t_max = opt.max_time_s > 0.0 ? opt.max_time_s : 2.0 * s.nominal_duration_s + 10.0;
    const uint64_t n_max = static_cast<uint64_t>(std::ceil(t_max / dt));
    wmr_step_inputs in{}; // value-initialised: every field 0
    wmr_step_outputs out{};
    Tracking tr;
    s.min_normal_force_n = plant.min_normal_force_raw_n();
    const uint64_t every = opt.record_every > 0 ? static_cast<uint64_t>(opt.record_every) : 0u;
    if (rows != nullptr) {
        rows->clear();
        if (every > 0u) {
            rows->reserve(static_cast<size_t>(n_max / every + 2u));
        }
    }
    uint64_t k = 0;
    bool last = false;
    const auto loop0 = std::chrono::steady_clock::now();
    const double cpu0 = cpu_s();
    for (; k < n_max && !last; ++k) {
        sense(plant, opt, k, &in);
        wmr_step(st.get(), cfg.get(), &in, dt, &out);
        actuate(&plant, out, plant_params, &s);
        judge(plant, out, &tr, &s);
        last = out.run_state == WMR_RUN_FAULT || (out.run_state == WMR_RUN_DONE && out.hold_released != 0u) ||
               plant.tipped();
        if (rows != nullptr && every > 0u && (k % every == 0u || last || k + 1u == n_max)) {
            rows->push_back(make_row(plant, out, static_cast<double>(k) * dt));
        }
        plant.advance(dt);
    }
    s.loop_wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - loop0).count();
    s.loop_cpu_s = cpu_s() - cpu0;
    s.cycles = k;
    final_figures(plant, out, tr, &s);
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
                    "tau_applied_0_nm,tau_applied_1_nm,saturated_mask,run_state,"
                    "friction_used_0,friction_used_1,slip_0_m_s,slip_1_m_s\n");
    for (const Row &r : rows) {
        std::fprintf(f,
                     "%.6f,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,"
                     "%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%d,%d,%.6g,%.6g,%.6g,%.6g\n",
                     r.t_s, r.s_m, r.sdot_m_s, r.sddot_m_s2, r.progress_rate, r.ref_x_m, r.ref_y_m, r.ref_theta_rad,
                     r.ref_v_m_s, r.ref_w_rad_s, r.est_x_m, r.est_y_m, r.est_theta_rad, r.est_v_m_s, r.est_w_rad_s,
                     r.true_x_m, r.true_y_m, r.true_theta_rad, r.true_v_m_s, r.true_w_rad_s, r.tau_ff_nm[0],
                     r.tau_ff_nm[1], r.tau_fb_nm[0], r.tau_fb_nm[1], r.tau_cmd_nm[0], r.tau_cmd_nm[1],
                     r.tau_applied_nm[0], r.tau_applied_nm[1], r.saturated_mask, r.run_state, r.friction_used[0],
                     r.friction_used[1], r.slip_m_s[0], r.slip_m_s[1]);
    }
    if (std::fclose(f) != 0) {
        *err = path + ": write error: " + std::strerror(errno);
        return -EIO;
    }
    return 0;
}

int write_json(const std::string &path, const Options &opt, const Summary &s, std::string *err)
{
    FILE *f = std::fopen(path.c_str(), "w");
    if (f == nullptr) {
        *err = path + ": cannot open for writing: " + std::strerror(errno);
        return -errno;
    }
    const double deg = 180.0 / kPi;
    json::Object j(17);
    j.count("seed", s.seed);
    j.str("mode", s.mode);
    j.str("config", opt.config);
    j.str("plant_config", opt.plant_config.empty() ? opt.config : opt.plant_config);
    j.str("plan", opt.plan);
    j.num("velocity_noise_rad_s", opt.velocity_noise_rad_s);
    j.num("encoder_noise_counts", opt.encoder_noise_counts);
    j.num("uncertainty_percent", opt.uncertainty_percent);
    j.boolean("uncertainty_random", opt.uncertainty_random);
    j.integer("substeps", opt.substeps);
    j.num("dt_s", s.dt_s);
    j.num("plan_length_m", s.plan_length_m);
    j.num("nominal_duration_s", s.nominal_duration_s);
    j.num("nominal_peak_nm", s.nominal_peak_nm);
    j.num("eta2_torque", s.eta2_torque);
    j.num("eta_paper", s.eta_paper);
    j.num("eta_paper_squared", s.eta_paper * s.eta_paper);
    j.num("eta_exact", s.eta_exact);
    j.num("scaled_duration_paper_s", s.scaled_duration_paper_s);
    j.num("scaled_duration_exact_s", s.scaled_duration_exact_s);
    j.num("duration_optimal_s", s.duration_optimal_s);
    j.num("feedback_margin_nm", s.feedback_margin_nm);
    j.nums("goal", {s.goal[0], s.goal[1], s.goal[2]});
    j.num("tau_max_nm", s.tau_limit_max_nm);
    j.num("tau_min_nm", s.tau_limit_min_nm);
    j.num("run_duration_s", s.run_duration_s);
    j.boolean("reached_done", s.reached_done);
    j.str("final_state", s.final_state);
    j.str("fault", s.fault);
    j.count("cycles", s.cycles);
    j.num("peak_cmd_nm", s.peak_cmd_nm);
    j.num("peak_ff_nm", s.peak_ff_nm);
    j.num("max_cmd_nm", s.tau_max_cmd_nm);
    j.num("min_cmd_nm", s.tau_min_cmd_nm);
    j.count("saturation_count", s.saturation_count);
    j.count("plant_clamp_count", s.plant_clamp_count);
    j.count("outside_limits", s.outside_limits);
    j.num("final_error_x_m", s.final_error[0]);
    j.num("final_error_y_m", s.final_error[1]);
    j.num("final_error_theta_deg", s.final_error[2] * deg);
    j.num("final_position_error_m", s.final_position_error_m);
    j.num("max_tracking_error_m", s.max_tracking_error_m);
    j.num("rms_tracking_error_m", s.rms_tracking_error_m);
    j.num("final_estimate_error_m", s.final_estimate_error_m);
    j.num("loop_wall_s", s.loop_wall_s);
    j.num("loop_cpu_s", s.loop_cpu_s);
    j.num("min_normal_force_n", s.min_normal_force_n);
    j.count("lifted_cycles", s.lifted_cycles);
    j.num("max_lateral_accel_m_s2", s.max_lateral_accel_m_s2);
    const wmr::sim::Plant::ContactStats &c = s.contact;
    j.str("contact", opt.slipping ? "slipping" : "rolling");
    j.num("floor_friction", c.floor_friction);
    j.nums("peak_slip_m_s", {c.peak_slip_m_s[0], c.peak_slip_m_s[1]});
    j.nums("slip_distance_m", {c.slip_distance_m[0], c.slip_distance_m[1]});
    j.nums("peak_friction_used", {c.peak_friction_used[0], c.peak_friction_used[1]});
    j.num("slip_dissipated_j", c.slip_dissipated_j);
    j.nums("lift_events", {static_cast<double>(c.lift_events[0]), static_cast<double>(c.lift_events[1]),
                           static_cast<double>(c.lift_events[2]), static_cast<double>(c.lift_events[3])});
    j.boolean("tipped", s.tipped);
    j.num("tip_time_s", c.tip_time_s);
    j.num("drive_work_j", c.drive_work_j);
    j.num("dissipated_j", c.dissipated_j);
    j.num("wall_s", s.wall_s);
    const std::string text = j.text();
    const size_t n = std::fwrite(text.data(), 1, text.size(), f);
    if (std::fclose(f) != 0 || n != text.size()) {
        *err = path + ": write error";
        return -EIO;
    }
    return 0;
}

} /* namespace wmr::sil */
