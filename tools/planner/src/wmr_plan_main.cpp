/* wmr-plan: configuration + start/goal + time law -> plan file (docs/planner.md). */
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include "wmr/config.h"
#include "wmr/plan.h"
#include "wmr/plan_file.h"
#include "wmr/planner/planner.hpp"

namespace {

constexpr double kDegToRad = 0.017453292519943295769;

const char kUsage[] =
    "usage: wmr-plan --config FILE --out PLAN.bin [options]\n"
    "\n"
    "Plans a path from a start pose to a goal pose for the robot of a configuration,\n"
    "with a trapezoidal speed profile, computes the inverse-dynamics torque tables\n"
    "tau = a sddot + b sdot^2 + c sdot + d of both drives along it, the constant\n"
    "time-scalers eta (the paper's rule and the exact one) and, when built with\n"
    "tools/topp, the time-optimal speed profile; writes the plan file the firmware\n"
    "loads and prints a summary.\n"
    "\n"
    "  --config FILE        robot configuration (INI, e.g. config/default.ini)   [required]\n"
    "  --out FILE           plan file to write (atomically)                      [required]\n"
    "  --start X,Y,DEG      start pose in F: metres, metres, degrees     [default 0,0,0]\n"
    "  --goal X,Y,DEG       goal pose in F                               [default 1.5,7,90]\n"
    "  --ramp S             acceleration and deceleration time, seconds  [default 0.5]\n"
    "  --duration S         nominal duration T, seconds, > 2 ramps       [default 17]\n"
    "  --samples N          grid points along the path (>= 2)\n"
    "  --dt-sampling S      or: N = round(T / S) + 1 (the paper's 1 ms)  [default 0.001]\n"
    "  --c-header FILE      also write the plan as a C header (for targets without a filesystem)\n"
    "  --symbol NAME        C identifier of the array in --c-header      [default wmr_plan_data]\n"
    "  --json FILE          also write the summary as JSON\n"
    "  --max-speed M_S      override [control] max_speed_m_s (the cap on eta)\n"
    "  --max-accel M_S2     override [control] max_accel_m_s2\n"
    "  --no-optimal         skip the time-optimal profile\n"
    "  --quiet              no summary on stdout\n"
    "  --help               this text\n"
    "\n"
    "Headings: 0 deg moves along +y of F, counter-clockwise positive (docs/architecture.md).\n"
    "Exit status: 0 done, 1 configuration/planning/write error, 2 bad argument.\n"
    "Example (the paper's scenario):\n"
    "  wmr-plan --config config/default.ini --start 0,0,0 --goal 1.5,7,90 --ramp 0.5 \\\n"
    "           --duration 17 --dt-sampling 0.001 --out plan.bin --json summary.json\n";

int bad_arg(const std::string &msg)
{
    std::fprintf(stderr, "wmr-plan: %s\n(wmr-plan --help for usage)\n", msg.c_str());
    return 2;
}

bool parse_number(const char *text, double *out)
{
    if (text == nullptr || *text == '\0') {
        return false;
    }
    char *end = nullptr;
    errno = 0;
    const double v = std::strtod(text, &end);
    if (errno != 0 || end == text || *end != '\0' || !std::isfinite(v)) {
        return false;
    }
    *out = v;
    return true;
}

bool parse_pose(const char *text, wmr::planner::Pose2 *out)
{
    std::string s(text);
    double v[3];
    std::size_t pos = 0;
    for (int i = 0; i < 3; ++i) {
        const std::size_t comma = s.find(',', pos);
        if ((i < 2) != (comma != std::string::npos)) {
            return false;
        }
        const std::string part = s.substr(pos, (i < 2) ? comma - pos : std::string::npos);
        if (!parse_number(part.c_str(), &v[i])) {
            return false;
        }
        pos = comma + 1u;
    }
    out->x_m = v[0];
    out->y_m = v[1];
    out->theta_rad = v[2] * kDegToRad;
    return true;
}

bool is_identifier(const std::string &s)
{
    if (s.empty() || !(std::isalpha(static_cast<unsigned char>(s[0])) || s[0] == '_')) {
        return false;
    }
    for (char c : s) {
        if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '_')) {
            return false;
        }
    }
    return true;
}

}  // namespace

int main(int argc, char **argv)
{
    using namespace wmr::planner;
    std::string config_path, out_path, header_path, json_path, symbol = "wmr_plan_data";
    PlanRequest req;
    req.goal = Pose2{1.5, 7.0, 90.0 * kDegToRad};
    bool have_samples = false, have_dt = false, quiet = false;
    double max_speed = -1.0, max_accel = -1.0;

    for (int i = 1; i < argc; ++i) {
        const std::string a = argv[i];
        if (a == "--help" || a == "-h") {
            std::fputs(kUsage, stdout);
            return 0;
        }
        if (a == "--no-optimal") {
            req.time_optimal = false;
            continue;
        }
        if (a == "--quiet") {
            quiet = true;
            continue;
        }
        static const char *const with_value[] = {"--config", "--out", "--start", "--goal", "--ramp",
                                                 "--duration", "--samples", "--dt-sampling", "--c-header",
                                                 "--symbol", "--json", "--max-speed", "--max-accel"};
        bool known = false;
        for (const char *k : with_value) {
            known = known || a == k;
        }
        if (!known) {
            return bad_arg("unknown argument '" + a + "'");
        }
        if (i + 1 >= argc) {
            return bad_arg(a + ": missing value");
        }
        const char *v = argv[++i];
        double num = 0.0;
        if (a == "--config") {
            config_path = v;
        } else if (a == "--out") {
            out_path = v;
        } else if (a == "--c-header") {
            header_path = v;
        } else if (a == "--json") {
            json_path = v;
        } else if (a == "--symbol") {
            symbol = v;
            if (!is_identifier(symbol)) {
                return bad_arg("--symbol '" + symbol + "': not a C identifier");
            }
        } else if (a == "--start" || a == "--goal") {
            if (!parse_pose(v, (a == "--start") ? &req.start : &req.goal)) {
                return bad_arg(a + " '" + v + "': expected X,Y,DEG (three finite numbers, metres and degrees)");
            }
        } else if (a == "--ramp") {
            if (!parse_number(v, &num) || !(num > 0.0)) {
                return bad_arg("--ramp '" + std::string(v) + "': expected seconds > 0");
            }
            req.ramp_s = num;
        } else if (a == "--duration") {
            if (!parse_number(v, &num) || !(num > 0.0)) {
                return bad_arg("--duration '" + std::string(v) + "': expected seconds > 0");
            }
            req.duration_s = num;
        } else if (a == "--samples") {
            if (!parse_number(v, &num) || !(num >= WMR_PLAN_MIN_SAMPLES) || !(num <= WMR_PLAN_MAX_SAMPLES) ||
                std::floor(num) < num) {
                return bad_arg("--samples '" + std::string(v) + "': expected an integer in [" +
                               std::to_string(WMR_PLAN_MIN_SAMPLES) + ", " + std::to_string(WMR_PLAN_MAX_SAMPLES) +
                               "]");
            }
            req.samples = static_cast<unsigned>(num);
            have_samples = true;
        } else if (a == "--dt-sampling") {
            if (!parse_number(v, &num) || !(num > 0.0)) {
                return bad_arg("--dt-sampling '" + std::string(v) + "': expected seconds > 0");
            }
            req.dt_sampling_s = num;
            have_dt = true;
        } else if (a == "--max-speed") {
            if (!parse_number(v, &num) || !(num >= 0.01 && num <= 20.0)) {
                return bad_arg("--max-speed '" + std::string(v) + "': expected m/s in [0.01, 20]");
            }
            max_speed = num;
        } else if (a == "--max-accel") {
            if (!parse_number(v, &num) || !(num >= 0.01 && num <= 50.0)) {
                return bad_arg("--max-accel '" + std::string(v) + "': expected m/s^2 in [0.01, 50]");
            }
            max_accel = num;
        }
    }
    if (have_samples && have_dt) {
        return bad_arg("--samples and --dt-sampling: give one of them, not both");
    }
    if (config_path.empty()) {
        return bad_arg("--config: required (e.g. --config config/default.ini)");
    }
    if (out_path.empty()) {
        return bad_arg("--out: required (the plan file to write)");
    }
    if (!(req.duration_s > 2.0 * req.ramp_s)) {
        char m[160];
        std::snprintf(m, sizeof m, "--duration %g: must exceed two ramps (--ramp %g -> %g s)", req.duration_s,
                      req.ramp_s, 2.0 * req.ramp_s);
        return bad_arg(m);
    }

    wmr_params params;
    char err[WMR_ERR_LEN];
    if (wmr_config_load(config_path.c_str(), &params, err, sizeof err) != 0) {
        std::fprintf(stderr, "wmr-plan: %s\n", err);
        return 1;
    }
    if (max_speed > 0.0) {
        params.control.max_speed_m_s = max_speed;
    }
    if (max_accel > 0.0) {
        params.control.max_accel_m_s2 = max_accel;
    }

    Plan plan;
    std::string perr;
    const int prc = make_plan(params, req, &plan, &perr);
    if (prc != 0) {
        /* -EINVAL: the request (arguments) is invalid; -ERANGE: no plan for it */
        std::fprintf(stderr, "wmr-plan: %s%s\n", (prc == -EINVAL) ? "" : (config_path + ": ").c_str(), perr.c_str());
        return (prc == -EINVAL) ? 2 : 1;
    }

    const std::size_t size = wmr_plan_file_size(plan.header.sample_count);
    std::vector<uint8_t> bytes(size);
    const long n = wmr_plan_serialize(&plan.header, plan.samples.data(), bytes.data(), bytes.size());
    if (n < 0) {
        std::fprintf(stderr, "wmr-plan: %s: serialising the plan failed (%s)\n", out_path.c_str(),
                     std::strerror(static_cast<int>(-n)));
        return 1;
    }
    /* check what we wrote with the firmware's own parser */
    {
        std::vector<wmr_plan_sample> storage(plan.header.sample_count);
        wmr_plan check;
        if (wmr_plan_parse(bytes.data(), static_cast<std::size_t>(n), &params, out_path.c_str(), storage.data(),
                           storage.size(), &check, err, sizeof err) != 0) {
            std::fprintf(stderr, "wmr-plan: the plan does not parse back: %s\n", err);
            return 1;
        }
    }
    if (wmr_write_file_atomic(out_path.c_str(), bytes.data(), static_cast<std::size_t>(n), err, sizeof err) != 0) {
        std::fprintf(stderr, "wmr-plan: %s\n", err);
        return 1;
    }
    if (!header_path.empty() &&
        wmr_plan_write_c_header(header_path.c_str(), symbol.c_str(), bytes.data(), static_cast<std::size_t>(n), err,
                                sizeof err) != 0) {
        std::fprintf(stderr, "wmr-plan: %s\n", err);
        return 1;
    }
    if (!json_path.empty()) {
        const std::string j = summary_json(plan, params, req);
        if (wmr_write_file_atomic(json_path.c_str(), j.data(), j.size(), err, sizeof err) != 0) {
            std::fprintf(stderr, "wmr-plan: %s\n", err);
            return 1;
        }
    }
    if (!quiet) {
        std::printf("plan %s (config %s)\n", out_path.c_str(), config_path.c_str());
        std::fputs(summary_text(plan, params).c_str(), stdout);
    }
    return 0;
}
