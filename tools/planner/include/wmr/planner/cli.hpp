/*
 * The command line of wmr-plan (docs/planner.md, "Command line"), parsed
 * without planning, without writing and without Eigen: so that the parser
 * can be fuzzed in the firmware-only build (tests/fuzz/fuzz_plan_cli.cpp).
 *
 * Return contract: 0 on success, -EINVAL on a bad argument with one message
 * in *err naming the option and the value. No exit, no output.
 */
#ifndef WMR_PLANNER_CLI_HPP
#define WMR_PLANNER_CLI_HPP

#include <string>

#include "wmr/planner/limits.hpp"

namespace wmr {
namespace planner {

/* A pose as given on the command line: metres in F, heading in radians. */
struct CliPose {
    double x_m = 0.0;
    double y_m = 0.0;
    double theta_rad = 0.0;
};

struct CliOptions {
    bool help = false;       /* --help: print kCliUsage, exit 0; nothing else is checked */
    std::string config_path; /* --config, required */
    std::string out_path;    /* --out, required */
    std::string header_path; /* --c-header, empty: none */
    std::string json_path;   /* --json, empty: none */
    std::string symbol = "wmr_plan_data";
    CliPose start{0.0, 0.0, 0.0};
    CliPose goal{1.5, 7.0, 1.5707963267948966};
    double ramp_s = 0.5;
    double duration_s = 17.0;
    unsigned samples = 0u; /* 0: from dt_sampling_s */
    double dt_sampling_s = 0.001;
    double max_speed_m_s = -1.0;  /* <= 0: the configuration's */
    double max_accel_m_s2 = -1.0; /* <= 0: the configuration's */
    bool time_optimal = true;
    bool quiet = false;
};

/* The --help text; its first line is the usage line. */
extern const char kCliUsage[];
/* The usage line alone (with its newline), printed after a bad argument. */
extern const char kCliUsageLine[];

/* Parse argv[1..argc-1] into *out (defaults for what is not given). Checks
 * every value (range, finite, C identifier), the required options, the
 * combinations (--samples xor --dt-sampling, duration > 2 ramps), the
 * coordinate bound kMaxPoseCoordinateM (limits.hpp), and that no output names the same file as the input or
 * another output (same st_dev/st_ino when both exist, else the same path
 * after resolving the parent directory; stat and realpath only, nothing is
 * created). Returns 0 (out->help set for --help) or -EINVAL with *err. */
int parse_cli(int argc, const char *const *argv, CliOptions *out, std::string *err);

} // namespace planner
} // namespace wmr

#endif /* WMR_PLANNER_CLI_HPP */
