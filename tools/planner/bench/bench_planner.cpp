/* Benchmark: planning the paper's path (default.ini, (0,0,0) -> (1.5,7,90 deg),
 * 0.5 s ramps, 17 s) with 1 ms sampling. Prints the wall time per plan, the
 * figure last; before it, the same at 1,000 and 10,000 grid points. Not a timing test. Usage: bench_planner [repeats] [config]. */
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "wmr/config.h"
#include "wmr/planner/planner.hpp"

int main(int argc, char **argv)
{
    using namespace wmr::planner;
    const int repeats = (argc > 1) ? std::max(1, static_cast<int>(std::strtol(argv[1], nullptr, 10))) : 5;
    const std::string cfg = (argc > 2) ? argv[2] : std::string(WMR_CONFIG_DIR) + "/default.ini";
    wmr_params params;
    char err[WMR_ERR_LEN];
    if (wmr_config_load(cfg.c_str(), &params, err, sizeof err) != 0) {
        std::fprintf(stderr, "bench_planner: %s\n", err);
        return 1;
    }
    PlanRequest req;
    req.goal = Pose2{1.5, 7.0, 90.0 * 0.017453292519943295769};
    req.ramp_s = 0.5;
    req.duration_s = 17.0;
    req.dt_sampling_s = 0.001;
    /* the whole planner (tables, eta, time-optimal profile) on the
     * paper's path at 1,000 and 10,000 grid points */
    for (const unsigned n : {1000u, 10000u}) {
        PlanRequest g = req;
        g.samples = n;
        g.time_optimal = true;
        std::vector<double> t;
        Plan plan;
        for (int r = 0; r < repeats; ++r) {
            std::string e;
            const auto t0 = std::chrono::steady_clock::now();
            if (make_plan(params, g, &plan, &e) != 0) {
                std::fprintf(stderr, "bench_planner: %s\n", e.c_str());
                return 1;
            }
            t.push_back(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
        }
        std::sort(t.begin(), t.end());
        std::printf("grid %5u points, tables + eta + optimal: median %.2f ms (min %.2f, %d runs), "
                    "time-optimal duration %.4f s\n",
                    n, 1e3 * t[t.size() / 2], 1e3 * t.front(), repeats, plan.header.duration_optimal_s);
    }
    for (int pass = 0; pass < 2; ++pass) {
        req.time_optimal = (pass == 1);
        std::vector<double> t;
        Plan plan;
        for (int r = 0; r < repeats; ++r) {
            std::string e;
            const auto t0 = std::chrono::steady_clock::now();
            if (make_plan(params, req, &plan, &e) != 0) {
                std::fprintf(stderr, "bench_planner: %s\n", e.c_str());
                return 1;
            }
            t.push_back(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
        }
        std::sort(t.begin(), t.end());
        std::printf("%s: %u samples, %d runs, min %.2f ms, median %.2f ms, max %.2f ms\n",
                    pass == 0 ? "tables + eta           " : "tables + eta + optimal ", plan.summary.samples, repeats,
                    1e3 * t.front(), 1e3 * t[t.size() / 2], 1e3 * t.back());
        if (pass == 1) {
            std::printf("wall time per plan (paper path, 1 ms sampling, median): %.2f ms\n", 1e3 * t[t.size() / 2]);
        }
    }
    return 0;
}
