// libFuzzer target: wmr-plan's command line (wmr::planner::parse_cli,
// tools/planner/src/cli.cpp, contract wmr/planner/cli.hpp). The input is the
// argument list after the program name: NUL-separated strings (at most 64;
// a trailing NUL ends the last one). The seeds corpus/plan_cli/seed-* are
// written by hand: the paper's scenario, every option, and the refusals.
//
// Properties:
//  - no crash, no undefined behaviour, no exit (ASan; the parser only stats
//    and resolves paths, it creates nothing);
//  - the code is 0 or -EINVAL; on -EINVAL the message is non-empty and the
//    options are untouched;
//  - on success (not --help) the result keeps the documented invariants:
//    --config and --out given, duration > 2 ramps, ramp > 0, samples 0 or in
//    [WMR_PLAN_MIN_SAMPLES, WMR_PLAN_MAX_SAMPLES], finite poses inside
//    kMaxPoseCoordinateM, overrides <= 0 or in their ranges, outputs distinct
//    from the configuration and from each other (as text at least);
//  - parsing the same arguments again gives the same result.
#include <cerrno>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

#include "fuzz_check.h"
#include "wmr/plan.h"
#include "wmr/planner/cli.hpp"

namespace {

constexpr std::size_t kMaxArgs = 64;

bool pose_ok(const wmr::planner::CliPose &p)
{
    return std::isfinite(p.theta_rad) && std::fabs(p.x_m) <= wmr::planner::kMaxPoseCoordinateM &&
           std::fabs(p.y_m) <= wmr::planner::kMaxPoseCoordinateM;
}

bool same(const wmr::planner::CliOptions &a, const wmr::planner::CliOptions &b)
{
    return a.help == b.help && a.config_path == b.config_path && a.out_path == b.out_path &&
           a.header_path == b.header_path && a.json_path == b.json_path && a.symbol == b.symbol &&
           a.samples == b.samples && a.quiet == b.quiet && a.time_optimal == b.time_optimal &&
           std::memcmp(&a.start, &b.start, sizeof a.start) == 0 && std::memcmp(&a.goal, &b.goal, sizeof a.goal) == 0 &&
           std::memcmp(&a.duration_s, &b.duration_s, sizeof a.duration_s) == 0 &&
           std::memcmp(&a.ramp_s, &b.ramp_s, sizeof a.ramp_s) == 0 &&
           std::memcmp(&a.dt_sampling_s, &b.dt_sampling_s, sizeof a.dt_sampling_s) == 0;
}

} // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t *data, std::size_t size)
{
    std::vector<std::string> args{"wmr-plan"};
    std::string cur;
    for (std::size_t i = 0; i < size && args.size() <= kMaxArgs; ++i) {
        if (data[i] == 0u) {
            args.push_back(cur);
            cur.clear();
        } else {
            cur.push_back(static_cast<char>(data[i]));
        }
    }
    if (!cur.empty() && args.size() <= kMaxArgs) {
        args.push_back(cur);
    }
    std::vector<const char *> argv;
    for (const auto &a : args) {
        argv.push_back(a.c_str());
    }
    argv.push_back(nullptr);
    const int argc = static_cast<int>(args.size());

    wmr::planner::CliOptions out;
    out.config_path = "untouched";
    std::string err;
    const int rc = wmr::planner::parse_cli(argc, argv.data(), &out, &err);
    WMR_FUZZ_CHECK(rc == 0 || rc == -EINVAL);
    if (rc != 0) {
        WMR_FUZZ_CHECK(!err.empty());
        WMR_FUZZ_CHECK(out.config_path == "untouched");
        return 0;
    }
    wmr::planner::CliOptions again;
    std::string err2;
    WMR_FUZZ_CHECK(wmr::planner::parse_cli(argc, argv.data(), &again, &err2) == 0);
    WMR_FUZZ_CHECK(same(out, again));
    if (out.help) {
        return 0;
    }
    WMR_FUZZ_CHECK(!out.config_path.empty() && !out.out_path.empty());
    WMR_FUZZ_CHECK(out.ramp_s > 0.0 && std::isfinite(out.duration_s) && out.duration_s > 2.0 * out.ramp_s);
    WMR_FUZZ_CHECK(out.dt_sampling_s > 0.0 && std::isfinite(out.dt_sampling_s));
    WMR_FUZZ_CHECK(out.samples == 0u || (out.samples >= WMR_PLAN_MIN_SAMPLES && out.samples <= WMR_PLAN_MAX_SAMPLES));
    WMR_FUZZ_CHECK(pose_ok(out.start) && pose_ok(out.goal));
    WMR_FUZZ_CHECK(out.max_speed_m_s <= 0.0 || (out.max_speed_m_s >= 0.01 && out.max_speed_m_s <= 20.0));
    WMR_FUZZ_CHECK(out.max_accel_m_s2 <= 0.0 || (out.max_accel_m_s2 >= 0.01 && out.max_accel_m_s2 <= 50.0));
    WMR_FUZZ_CHECK(!out.symbol.empty() && out.symbol.size() < 200u);
    WMR_FUZZ_CHECK(out.out_path != out.config_path && out.json_path != out.config_path &&
                   out.header_path != out.config_path);
    WMR_FUZZ_CHECK(out.json_path.empty() || (out.json_path != out.out_path && out.json_path != out.header_path));
    WMR_FUZZ_CHECK(out.header_path.empty() || out.header_path != out.out_path);
    return 0;
}
