/* wmr-plan: configuration + start/goal + time law -> plan file (docs/planner.md). */
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include "wmr/config.h"
#include "wmr/plan.h"
#include "wmr/plan_file.h"
#include "wmr/planner/cli.hpp"
#include "wmr/planner/outputs.hpp"
#include "wmr/planner/planner.hpp"

namespace {

int bad_arg(const std::string &msg)
{
    std::fprintf(stderr, "wmr-plan: %s\n%s(wmr-plan --help for all options)\n", msg.c_str(),
                 wmr::planner::kCliUsageLine);
    return 2;
}

wmr::planner::Pose2 to_pose(const wmr::planner::CliPose &p)
{
    return wmr::planner::Pose2{p.x_m, p.y_m, p.theta_rad};
}

/* Serialise the plan and check it with the firmware's own parser. */
int serialize_checked(const wmr::planner::Plan &plan, const wmr_params &params, const std::string &out_path,
                      std::vector<uint8_t> *bytes)
{
    bytes->resize(wmr_plan_file_size(plan.header.sample_count));
    const long n = wmr_plan_serialize(&plan.header, plan.samples.data(), bytes->data(), bytes->size());
    if (n < 0) {
        std::fprintf(stderr, "wmr-plan: %s: serialising the plan failed (%s)\n", out_path.c_str(),
                     std::strerror(static_cast<int>(-n)));
        return 1;
    }
    bytes->resize(static_cast<std::size_t>(n));
    std::vector<wmr_plan_sample> storage(plan.header.sample_count);
    wmr_plan check;
    char err[WMR_ERR_LEN];
    if (wmr_plan_parse(bytes->data(), bytes->size(), &params, out_path.c_str(), storage.data(), storage.size(), &check,
                       err, sizeof err) != 0) {
        std::fprintf(stderr, "wmr-plan: the plan does not parse back: %s\n", err);
        return 1;
    }
    return 0;
}

/* Write every output to its temporary file, then rename them all. */
int write_outputs(wmr::planner::OutputSet *outs, const int idx[3], const wmr::planner::CliOptions &o,
                  const std::vector<uint8_t> &bytes, const std::string &json)
{
    std::string err;
    if (outs->write(idx[0], bytes.data(), bytes.size(), &err) != 0) {
        std::fprintf(stderr, "wmr-plan: %s\n", err.c_str());
        return 1;
    }
    if (idx[1] >= 0 && outs->write(idx[1], json.data(), json.size(), &err) != 0) {
        std::fprintf(stderr, "wmr-plan: %s\n", err.c_str());
        return 1;
    }
    if (idx[2] >= 0) {
        std::FILE *f = outs->stream(idx[2], &err);
        char herr[WMR_ERR_LEN];
        if (f == nullptr) {
            std::fprintf(stderr, "wmr-plan: %s\n", err.c_str());
            return 1;
        }
        if (wmr_plan_print_c_header(f, o.header_path.c_str(), o.symbol.c_str(), bytes.data(), bytes.size(), herr,
                                    sizeof herr) != 0) {
            std::fprintf(stderr, "wmr-plan: --c-header: %s\n", herr);
            return 1;
        }
    }
    if (outs->commit(&err) != 0) {
        std::fprintf(stderr, "wmr-plan: %s\n", err.c_str());
        return 1;
    }
    return 0;
}

} // namespace

int main(int argc, char **argv)
{
    using namespace wmr::planner;
    CliOptions o;
    std::string msg;
    if (parse_cli(argc, argv, &o, &msg) != 0) {
        return bad_arg(msg);
    }
    if (o.help) {
        std::fputs(kCliUsage, stdout);
        return 0;
    }
    PlanRequest req;
    req.start = to_pose(o.start);
    req.goal = to_pose(o.goal);
    req.ramp_s = o.ramp_s;
    req.duration_s = o.duration_s;
    req.samples = o.samples;
    req.dt_sampling_s = o.dt_sampling_s;
    req.time_optimal = o.time_optimal;

    wmr_params params;
    char err[WMR_ERR_LEN];
    if (wmr_config_load(o.config_path.c_str(), &params, err, sizeof err) != 0) {
        std::fprintf(stderr, "wmr-plan: %s\n", err);
        return 1;
    }
    if (o.max_speed_m_s > 0.0) {
        params.control.max_speed_m_s = o.max_speed_m_s;
    }
    if (o.max_accel_m_s2 > 0.0) {
        params.control.max_accel_m_s2 = o.max_accel_m_s2;
    }

    /* every output's temporary file before the planning work (docs/planner.md, "Outputs") */
    install_signal_cleanup();
    OutputSet outs;
    int idx[3] = {-1, -1, -1}; /* --out, --json, --c-header */
    const struct {
        const char *option;
        const std::string *path;
    } files[3] = {{"--out", &o.out_path}, {"--json", &o.json_path}, {"--c-header", &o.header_path}};
    for (int i = 0; i < 3; ++i) {
        if (!files[i].path->empty()) {
            idx[i] = outs.add(files[i].option, *files[i].path, &msg);
            if (idx[i] < 0) {
                std::fprintf(stderr, "wmr-plan: %s\n", msg.c_str());
                return 1;
            }
        }
    }

    Plan plan;
    const int prc = make_plan(params, req, &plan, &msg);
    if (prc != 0) {
        /* -EINVAL: the request (arguments) is invalid; -ERANGE: no plan for it */
        std::fprintf(stderr, "wmr-plan: %s%s\n", (prc == -EINVAL) ? "" : (o.config_path + ": ").c_str(), msg.c_str());
        return (prc == -EINVAL) ? 2 : 1;
    }
    std::vector<uint8_t> bytes;
    if (serialize_checked(plan, params, o.out_path, &bytes) != 0) {
        return 1;
    }
    const std::string json = o.json_path.empty() ? std::string() : summary_json(plan, params, req);
    if (write_outputs(&outs, idx, o, bytes, json) != 0) {
        return 1;
    }
    if (!o.quiet) {
        std::printf("plan %s (config %s)\n", o.out_path.c_str(), o.config_path.c_str());
        std::fputs(summary_text(plan, params).c_str(), stdout);
    }
    return 0;
}
