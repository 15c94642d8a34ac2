/* wmr-plan's command line (docs/planner.md): parsing and checking only. */
#include "wmr/planner/cli.hpp"

#include <sys/stat.h>
#include <sys/types.h>

#include <algorithm>
#include <cctype>
#include <iterator>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>

#include "wmr/plan.h"

namespace wmr {
namespace planner {

const char kCliUsageLine[] = "usage: wmr-plan --config FILE --out PLAN.bin [options]\n";

const char kCliUsage[] = "usage: wmr-plan --config FILE --out PLAN.bin [options]\n"
                         "\n"
                         "Plans a path from a start pose to a goal pose for the robot of a configuration,\n"
                         "with a trapezoidal speed profile, computes the inverse-dynamics torque tables\n"
                         "tau = a sddot + b sdot^2 + c sdot + d of both drives along it, the constant\n"
                         "time-scalers eta (the paper's rule and the exact one) and, when built with\n"
                         "tools/topp, the time-optimal speed profile; writes the plan file the firmware\n"
                         "loads and prints a summary.\n"
                         "\n"
                         "  --config FILE        robot configuration (INI, e.g. config/default.ini)   [required]\n"
                         "  --out FILE           plan file to write                                  [required]\n"
                         "  --start X,Y,DEG      start pose in F: metres, metres, degrees     [default 0,0,0]\n"
                         "  --goal X,Y,DEG       goal pose in F                               [default 1.5,7,90]\n"
                         "                       (|X|, |Y| <= 1000 m)\n"
                         "  --ramp S             acceleration and deceleration time, seconds  [default 0.5]\n"
                         "  --duration S         nominal duration T, seconds, > 2 ramps       [default 17]\n"
                         "  --samples N          grid points along the path, in [2, 2000000]\n"
                         "  --dt-sampling S      or: N = round(T / S) + 1 (the paper's 1 ms)  [default 0.001]\n"
                         "  --c-header FILE      also write the plan as a C header (for targets without a filesystem)\n"
                         "  --symbol NAME        C identifier of the array in --c-header      [default wmr_plan_data]\n"
                         "  --json FILE          also write the summary as JSON\n"
                         "  --max-speed M_S      override [control] max_speed_m_s (the cap on eta), in [0.01, 20]\n"
                         "  --max-accel M_S2     override [control] max_accel_m_s2, in [0.01, 50]\n"
                         "  --no-optimal         skip the time-optimal profile\n"
                         "  --quiet              no summary on stdout\n"
                         "  --help               this text\n"
                         "\n"
                         "Outputs: all of --out, --c-header and --json are written, or none: each goes to a\n"
                         "temporary file beside it first (created before planning, removed on error and on\n"
                         "SIGINT/SIGTERM/SIGHUP), and they are renamed into place only when all are written.\n"
                         "An output may not name the same file as --config or another output.\n"
                         "Refused as absurd for the robot (docs/planner.md): a sample spacing above 20 control\n"
                         "cycles at the wheel-speed limit, a cruise speed above the wheel-speed limit, and an\n"
                         "eta below 0.05 (the scaled run would take more than 20 x T).\n"
                         "\n"
                         "Headings: 0 deg moves along +y of F, counter-clockwise positive (docs/architecture.md).\n"
                         "Exit status: 0 done, 1 configuration/planning/write error, 2 bad argument;\n"
                         "killed by the signal on SIGINT/SIGTERM/SIGHUP (after removing the temporary files).\n"
                         "Example (the paper's scenario):\n"
                         "  wmr-plan --config config/default.ini --start 0,0,0 --goal 1.5,7,90 --ramp 0.5 \\\n"
                         "           --duration 17 --dt-sampling 0.001 --out plan.bin --json summary.json\n";

namespace {

constexpr double kDegToRad = 0.017453292519943295769;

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

bool parse_pose(const std::string &s, CliPose *out)
{
    double v[3] = {0.0, 0.0, 0.0};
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

/* As plan_file.c's check of wmr_plan_write_c_header: [A-Za-z_][A-Za-z0-9_]*, < 200 characters. */
bool is_identifier(const std::string &s)
{
    if (s.empty() || s.size() >= 200u || !(std::isalpha(static_cast<unsigned char>(s[0])) || s[0] == '_')) {
        return false;
    }
    for (char c : s) {
        if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '_')) {
            return false;
        }
    }
    return true;
}

/* What names a file: its device and inode when it exists, else its path
 * with the parent directory resolved (symbolic links, "." and ".."). */
struct FileId {
    bool exists = false;
    dev_t dev = 0;
    ino_t ino = 0;
    std::string resolved;
};

FileId identify(const std::string &path)
{
    FileId id;
    struct stat st;
    if (::stat(path.c_str(), &st) == 0) {
        id.exists = true;
        id.dev = st.st_dev;
        id.ino = st.st_ino;
    }
    const std::size_t slash = path.rfind('/');
    const std::string dir = (slash == std::string::npos) ? "." : (slash == 0u) ? "/" : path.substr(0, slash);
    const std::string base = (slash == std::string::npos) ? path : path.substr(slash + 1u);
    char *real = ::realpath(dir.c_str(), nullptr);
    if (real != nullptr) {
        id.resolved = std::string(real) + "/" + base;
        std::free(real);
    } else {
        id.resolved = path; /* no such directory: the write will say so */
    }
    return id;
}

bool same_file(const FileId &a, const FileId &b)
{
    if (a.exists && b.exists) {
        return a.dev == b.dev && a.ino == b.ino;
    }
    return !a.exists && !b.exists && a.resolved == b.resolved;
}

struct NamedPath {
    const char *option;
    const std::string *path;
};

/* An output that is the input or another output would replace it (and be
 * read back, or written twice): refused before anything is created. */
int check_distinct_files(const CliOptions &o, std::string *err)
{
    const NamedPath files[] = {
        {"--config", &o.config_path}, {"--out", &o.out_path}, {"--json", &o.json_path}, {"--c-header", &o.header_path}};
    constexpr std::size_t kCount = sizeof files / sizeof files[0];
    FileId ids[kCount];
    for (std::size_t i = 0; i < kCount; ++i) {
        if (!files[i].path->empty()) {
            ids[i] = identify(*files[i].path);
        }
    }
    for (std::size_t i = 1; i < kCount; ++i) { /* every output against what comes before it */
        for (std::size_t j = 0; j < i && !files[i].path->empty(); ++j) {
            if (!files[j].path->empty() && same_file(ids[i], ids[j])) {
                *err = std::string(files[i].option) + " '" + *files[i].path + "' and " + files[j].option + " '" +
                       *files[j].path + "' name the same file (" + ids[i].resolved + "): " +
                       ((j == 0u) ? "the output would replace the configuration" : "two outputs may not share a file");
                return -EINVAL;
            }
        }
    }
    return 0;
}

bool takes_value(const std::string &a)
{
    /* --max-accel last: parse_value's final branch */
    static const char *const kWithValue[] = {"--config",   "--out",       "--start",       "--goal",     "--ramp",
                                             "--duration", "--samples",   "--dt-sampling", "--c-header", "--symbol",
                                             "--json",     "--max-speed", "--max-accel"};
    return std::any_of(std::begin(kWithValue), std::end(kWithValue), [&a](const char *k) { return a == k; });
}

std::string gnum(double v)
{
    char buf[64];
    std::snprintf(buf, sizeof buf, "%g", v);
    return buf;
}

/* One option with its value; 0 or -EINVAL with *err. */
int parse_value(const std::string &a, const std::string &v, CliOptions *o, bool *have_samples, bool *have_dt,
                std::string *err)
{
    const auto bad = [&](const std::string &expected) {
        *err = a + " '" + v + "': expected " + expected;
        return -EINVAL;
    };
    double num = 0.0;
    if (a == "--config") {
        o->config_path = v;
    } else if (a == "--out") {
        o->out_path = v;
    } else if (a == "--c-header") {
        o->header_path = v;
    } else if (a == "--json") {
        o->json_path = v;
    } else if (a == "--symbol") {
        if (!is_identifier(v)) {
            return bad("a C identifier ([A-Za-z_][A-Za-z0-9_]*, < 200 characters)");
        }
        o->symbol = v;
    } else if (a == "--start" || a == "--goal") {
        CliPose p;
        if (!parse_pose(v, &p)) {
            return bad("X,Y,DEG (three finite numbers, metres and degrees)");
        }
        if (!(std::fabs(p.x_m) <= kMaxPoseCoordinateM && std::fabs(p.y_m) <= kMaxPoseCoordinateM)) {
            return bad("coordinates within +-" + gnum(kMaxPoseCoordinateM) +
                       " m (docs/planner.md, \"Plans absurd for the robot\")");
        }
        *((a == "--start") ? &o->start : &o->goal) = p;
    } else if (a == "--ramp" || a == "--duration" || a == "--dt-sampling") {
        if (!parse_number(v.c_str(), &num) || !(num > 0.0)) {
            return bad("seconds > 0");
        }
        *((a == "--ramp") ? &o->ramp_s : (a == "--duration") ? &o->duration_s : &o->dt_sampling_s) = num;
        *have_dt = *have_dt || a == "--dt-sampling";
    } else if (a == "--samples") {
        if (!parse_number(v.c_str(), &num) || !(num >= WMR_PLAN_MIN_SAMPLES) || !(num <= WMR_PLAN_MAX_SAMPLES) ||
            std::floor(num) < num) {
            return bad("an integer in [" + std::to_string(WMR_PLAN_MIN_SAMPLES) + ", " +
                       std::to_string(WMR_PLAN_MAX_SAMPLES) + "]");
        }
        o->samples = static_cast<unsigned>(num);
        *have_samples = true;
    } else if (a == "--max-speed") {
        if (!parse_number(v.c_str(), &num) || !(num >= 0.01 && num <= 20.0)) {
            return bad("m/s in [0.01, 20]");
        }
        o->max_speed_m_s = num;
    } else { /* --max-accel: the last of takes_value() */
        if (!parse_number(v.c_str(), &num) || !(num >= 0.01 && num <= 50.0)) {
            return bad("m/s^2 in [0.01, 50]");
        }
        o->max_accel_m_s2 = num;
    }
    return 0;
}

} // namespace

int parse_cli(int argc, const char *const *argv, CliOptions *out, std::string *err)
{
    CliOptions o;
    std::string msg;
    bool have_samples = false, have_dt = false;
    for (int i = 1; i < argc; ++i) {
        const std::string a = (argv[i] != nullptr) ? argv[i] : "";
        if (a == "--help" || a == "-h") {
            CliOptions h;
            h.help = true;
            *out = h;
            return 0;
        }
        if (a == "--no-optimal" || a == "--quiet") {
            *((a == "--quiet") ? &o.quiet : &o.time_optimal) = (a == "--quiet");
            continue;
        }
        if (!takes_value(a)) {
            msg = "unknown argument '" + a + "'";
            break;
        }
        if (i + 1 >= argc || argv[i + 1] == nullptr) {
            msg = a + ": missing value";
            break;
        }
        ++i;
        if (parse_value(a, argv[i], &o, &have_samples, &have_dt, &msg) != 0) {
            break;
        }
    }
    if (msg.empty() && have_samples && have_dt) {
        msg = "--samples and --dt-sampling: give one of them, not both";
    }
    if (msg.empty() && o.config_path.empty()) {
        msg = "--config: required (e.g. --config config/default.ini)";
    }
    if (msg.empty() && o.out_path.empty()) {
        msg = "--out: required (the plan file to write)";
    }
    if (msg.empty() && !(o.duration_s > 2.0 * o.ramp_s)) {
        msg = "--duration " + gnum(o.duration_s) + ": must exceed two ramps (--ramp " + gnum(o.ramp_s) + " -> " +
              gnum(2.0 * o.ramp_s) + " s)";
    }
    if (msg.empty() && check_distinct_files(o, &msg) != 0) {
        /* msg set */
    }
    if (!msg.empty()) {
        if (err != nullptr) {
            *err = msg;
        }
        return -EINVAL;
    }
    *out = o;
    return 0;
}

} // namespace planner
} // namespace wmr
