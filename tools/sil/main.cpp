/* wmr-sil: the firmware's step function and the plant in lock-step, in one
 * process (docs/experiments.md). */
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include "sil.hpp"

namespace {

constexpr double kPi = 3.14159265358979323846;

void usage(FILE *f)
{
    std::fprintf(f, "usage: wmr-sil --plan PLAN [options]\n"
                    "\n"
                    "Runs the controller's step function (firmware, wmr_step) against the plant\n"
                    "simulator (sim/, an independent multibody model) in lock-step, one control\n"
                    "period at a time, as fast as the machine allows. Prints the seed, the run\n"
                    "duration, the peak commanded torque, the saturation count and the final error\n"
                    "of the TRUE plant pose against the plan's goal.\n"
                    "\n"
                    "  --plan PLAN           plan file from wmr-plan, or builtin:paper[:DURATION_S]\n"
                    "                        (the firmware's synthesised paper path, for tests)\n"
                    "  --config C            controller configuration (INI); default: built-in Table 1\n"
                    "  --plant-config P      the robot the plant is (default: C); e.g. a load the\n"
                    "                        controller does not know about\n"
                    "  --mode M              scaling: off | paper | online | time-optimal\n"
                    "                        (default: [control] scaling of C)\n"
                    "  --paper-eta-exact     paper mode: the plan's exact eta instead of (4-7)'s\n"
                    "                        (default: [control] paper_eta_exact of C)\n"
                    "  --seed N              seed of the sensor noise (default 1)\n"
                    "  --noise N             off | default | VEL_RAD_S[,ENC_COUNTS]: std of the wheel\n"
                    "                        speed noise and of the encoder jitter (default: 0.01,1)\n"
                    "  --uncertainty PCT     plant masses, inertias, friction off by PCT %% (default 5)\n"
                    "  --uncertainty-random  each quantity +-PCT %% with a sign drawn from the seed\n"
                    "  --substeps N          plant steps per control period (default 2)\n"
                    "  --floor-friction MU   the floor's Coulomb coefficient under the plant's driven\n"
                    "                        wheels (default: [floor] friction_coeff of P)\n"
                    "  --no-slip             the plant's wheels never slip nor lift (rolling model,\n"
                    "                        RK4); default: they slip, lift and tip (docs/sim.md)\n"
                    "  --no-drive-velocity   the step differentiates counts instead of using 0x606C\n"
                    "  --max-time S          stop after S simulated seconds (default 2 T + 10 s)\n"
                    "  --csv FILE            time series (t, reference / estimate / true pose and\n"
                    "                        speeds, torques ff/fb/commanded/applied, s, sdot, scaler)\n"
                    "  --csv-every N         one row per N cycles (default 1)\n"
                    "  --json FILE           the summary as JSON\n"
                    "  --quiet               no summary on stdout\n"
                    "  --help\n"
                    "\n"
                    "Exit status: 0 ran (whatever the result), 1 configuration/plan error, 2 bad argument,\n"
                    "3 the robot tipped over (the run ends there).\n");
}

/* The plant's contact figures (docs/experiments.md, "Drivable"). */
void print_contacts(const wmr::sil::Summary &s, bool slipping)
{
    const wmr::sim::Plant::ContactStats &c = s.contact;
    std::printf("contacts             min normal force %.1f N (%llu cycles < 0: a contact lifts), "
                "max lateral acceleration %.2f m/s^2\n",
                s.min_normal_force_n, static_cast<unsigned long long>(s.lifted_cycles), s.max_lateral_accel_m_s2);
    if (!slipping) {
        std::printf("floor                no slip (rolling plant): friction not modelled\n");
        return;
    }
    std::printf("floor                friction %.3f; used at most %.4f right, %.4f left; slip %.2f mm right, "
                "%.2f mm left (peak %.4f m/s); %.3f J dissipated by slip\n",
                c.floor_friction, c.peak_friction_used[0], c.peak_friction_used[1], 1e3 * c.slip_distance_m[0],
                1e3 * c.slip_distance_m[1], std::fmax(c.peak_slip_m_s[0], c.peak_slip_m_s[1]), c.slip_dissipated_j);
    std::printf("lift-off             %u right, %u left, %u front, %u rear; %s\n", c.lift_events[0], c.lift_events[1],
                c.lift_events[2], c.lift_events[3], s.tipped ? "TIPPED OVER" : "no tip-over");
}

bool parse_double(const char *s, double *out)
{
    char *end = nullptr;
    errno = 0;
    const double v = std::strtod(s, &end);
    if (end == s || *end != '\0' || errno != 0 || !std::isfinite(v)) {
        return false;
    }
    *out = v;
    return true;
}

bool parse_u64(const char *s, uint64_t *out)
{
    char *end = nullptr;
    errno = 0;
    if (*s == '-') {
        return false;
    }
    const unsigned long long v = std::strtoull(s, &end, 0);
    if (end == s || *end != '\0' || errno != 0) {
        return false;
    }
    *out = v;
    return true;
}

int bad(const char *arg, const char *value, const char *what)
{
    std::fprintf(stderr, "wmr-sil: %s '%s': %s (see --help)\n", arg, value, what);
    return 2;
}

} /* namespace */

int main(int argc, char **argv)
{
    wmr::sil::Options opt;
    std::string csv, json;
    int csv_every = 1;
    bool quiet = false;
    for (int i = 1; i < argc; ++i) {
        const std::string a = argv[i];
        if (a == "--help" || a == "-h") {
            usage(stdout);
            return 0;
        }
        const bool flag = a == "--uncertainty-random" || a == "--no-drive-velocity" || a == "--quiet" ||
                          a == "--paper-eta-exact" || a == "--no-slip";
        if (flag) {
            if (a == "--uncertainty-random") {
                opt.uncertainty_random = true;
            } else if (a == "--no-slip") {
                opt.slipping = false;
            } else if (a == "--no-drive-velocity") {
                opt.drive_velocity = false;
            } else if (a == "--paper-eta-exact") {
                opt.paper_eta_exact = true;
            } else {
                quiet = true;
            }
            continue;
        }
        if (a.rfind("--", 0) != 0) {
            return bad("argument", argv[i], "unexpected");
        }
        if (i + 1 >= argc) {
            return bad(argv[i], "", "needs a value");
        }
        const char *v = argv[++i];
        double d = 0.0;
        uint64_t u = 0;
        if (a == "--config") {
            opt.config = v;
        } else if (a == "--plant-config") {
            opt.plant_config = v;
        } else if (a == "--plan") {
            opt.plan = v;
        } else if (a == "--mode") {
            if (wmr::sil::parse_mode(v, &opt.mode) != 0) {
                return bad("--mode", v, "expected off, paper, online or time-optimal");
            }
            opt.mode_given = true;
        } else if (a == "--seed") {
            if (!parse_u64(v, &u)) {
                return bad("--seed", v, "expected an unsigned integer");
            }
            opt.seed = u;
        } else if (a == "--noise") {
            const std::string n = v;
            if (n == "off") {
                opt.velocity_noise_rad_s = 0.0;
                opt.encoder_noise_counts = 0.0;
            } else if (n != "default") {
                const size_t comma = n.find(',');
                double vel = 0.0, enc = 0.0;
                if (!parse_double(n.substr(0, comma).c_str(), &vel) || vel < 0.0 ||
                    (comma != std::string::npos && (!parse_double(n.substr(comma + 1).c_str(), &enc) || enc < 0.0))) {
                    return bad("--noise", v, "expected off, default or VEL_RAD_S[,ENC_COUNTS] >= 0");
                }
                opt.velocity_noise_rad_s = vel;
                opt.encoder_noise_counts = enc;
            }
        } else if (a == "--uncertainty") {
            if (!parse_double(v, &d) || !(d > -50.0 && d < 100.0)) {
                return bad("--uncertainty", v, "expected a percent in (-50, 100)");
            }
            opt.uncertainty_percent = d;
        } else if (a == "--substeps") {
            if (!parse_u64(v, &u) || u < 1u || u > 1000u) {
                return bad("--substeps", v, "expected an integer in [1, 1000]");
            }
            opt.substeps = static_cast<int>(u);
        } else if (a == "--floor-friction") {
            if (!parse_double(v, &d) || !(d >= 0.0 && d <= 5.0)) {
                return bad("--floor-friction", v, "expected a coefficient in [0, 5]");
            }
            opt.floor_friction = d;
        } else if (a == "--max-time") {
            if (!parse_double(v, &d) || !(d > 0.0 && d <= 1e5)) {
                return bad("--max-time", v, "expected seconds in (0, 1e5]");
            }
            opt.max_time_s = d;
        } else if (a == "--csv") {
            csv = v;
        } else if (a == "--csv-every") {
            if (!parse_u64(v, &u) || u < 1u || u > 1000000u) {
                return bad("--csv-every", v, "expected an integer in [1, 1e6]");
            }
            csv_every = static_cast<int>(u);
        } else if (a == "--json") {
            json = v;
        } else {
            return bad("option", a.c_str(), "unknown");
        }
    }
    if (opt.plan.empty()) {
        return bad("--plan", "", "is required");
    }
    opt.record_every = csv.empty() ? 0 : csv_every;

    std::printf("wmr-sil: seed %llu\n", static_cast<unsigned long long>(opt.seed));
    std::fflush(stdout);
    wmr::sil::Summary s;
    std::vector<wmr::sil::Row> rows;
    std::string err;
    if (wmr::sil::run(opt, &s, csv.empty() ? nullptr : &rows, &err) != 0) {
        std::fprintf(stderr, "wmr-sil: %s\n", err.c_str());
        return 1;
    }
    if (!csv.empty() && wmr::sil::write_csv(csv, rows, &err) != 0) {
        std::fprintf(stderr, "wmr-sil: %s\n", err.c_str());
        return 1;
    }
    if (!json.empty() && wmr::sil::write_json(json, opt, s, &err) != 0) {
        std::fprintf(stderr, "wmr-sil: %s\n", err.c_str());
        return 1;
    }
    if (!quiet) {
        const double deg = 180.0 / kPi;
        std::printf("mode                 %s\n", s.mode.c_str());
        std::printf("plan                 %.3f m, nominal %.3f s, nominal peak %.3f N m, eta^2 (4-7) %.4f\n",
                    s.plan_length_m, s.nominal_duration_s, s.nominal_peak_nm, s.eta2_torque);
        std::printf("plan header          eta_paper %.4f, eta_exact %.4f (after caps), T/eta_paper %.3f s\n",
                    s.eta_paper, s.eta_exact, s.scaled_duration_paper_s);
        if (s.duration_optimal_s > 0.0) {
            std::printf("plan time-optimal    %.3f s (planner, full limits); feedback margin %.1f N m\n",
                        s.duration_optimal_s, s.feedback_margin_nm);
        }
        std::printf("run duration         %.3f s (%s%s%s)\n", s.run_duration_s, s.final_state.c_str(),
                    s.fault == "NONE" ? "" : ", fault ", s.fault == "NONE" ? "" : s.fault.c_str());
        std::printf("peak commanded       %.3f N m (limits %.1f .. %.1f), peak feed-forward %.3f N m\n", s.peak_cmd_nm,
                    s.tau_limit_min_nm, s.tau_limit_max_nm, s.peak_ff_nm);
        std::printf("saturation           %u cycles clipped by the step, %llu demands clamped by the drives\n",
                    s.saturation_count, static_cast<unsigned long long>(s.plant_clamp_count));
        std::printf("tracking             max %.4f m, rms %.4f m (true body position vs reference)\n",
                    s.max_tracking_error_m, s.rms_tracking_error_m);
        print_contacts(s, opt.slipping);
        std::printf("final error          x_e %+.4f m, y_e %+.4f m, theta_e %+.3f deg (true pose - goal)\n",
                    s.final_error[0], s.final_error[1], s.final_error[2] * deg);
        std::printf("simulated %.3f s in %.3f s wall (lock-step loop; %.3f s in all): %.0fx real time\n",
                    static_cast<double>(s.cycles) * s.dt_s, s.loop_wall_s, s.wall_s,
                    static_cast<double>(s.cycles) * s.dt_s / s.loop_wall_s);
    }
    if (s.tipped) {
        std::fprintf(stderr, "wmr-sil: the robot tipped over at t = %.3f s\n", s.contact.tip_time_s);
        return 3;
    }
    return 0;
}
