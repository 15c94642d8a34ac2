/* bench_topp: wall time of wmr::topp::solve() on the paper-like path
 * (tools/topp/testing/topp_paths.hpp) at 1,000 and 10,000 samples, with the
 * paper's drive limits scaled down so that the torque binds (torque-bound
 * variant: +-4 N m, sdot <= 2 m/s, |sddot| <= 3 m/s^2). Prints the median of
 * repeated solves, for both collocations (topp.hpp); the key figure
 * (default collocation, 10,000 samples) is last. Not a test:
 * timing varies with the machine. */
#include <algorithm>
#include <cstdio>
#include <string>
#include <vector>

#include "topp_paths.hpp"
#include "wmr/topp.hpp"

namespace tp = wmr::topp;

static double median_ms(std::size_t n, int reps, tp::Collocation col, double *duration_s)
{
    const tp::testing::Robot robot;
    tp::Problem pr = tp::testing::make_problem(robot, tp::testing::paper_like_path(), n, 4.0, 2.0, 3.0);
    pr.collocation = col;
    std::vector<double> t_ms;
    for (int r = 0; r < reps; ++r) {
        tp::Result res;
        std::string err;
        if (tp::solve(pr, &res, &err) != 0) {
            std::fprintf(stderr, "bench_topp: %s\n", err.c_str());
            return -1.0;
        }
        t_ms.push_back(res.solve_time_s * 1e3);
        *duration_s = res.duration_s;
    }
    std::sort(t_ms.begin(), t_ms.end());
    return t_ms[t_ms.size() / 2];
}

int main()
{
    double d1 = 0.0, d2 = 0.0, e1 = 0.0, e2 = 0.0;
    const double b1 = median_ms(1000, 5, tp::Collocation::kBothEnds, &e1);
    const double b2 = median_ms(10000, 3, tp::Collocation::kBothEnds, &e2);
    const double t1 = median_ms(1000, 21, tp::Collocation::kStageStart, &d1);
    const double t2 = median_ms(10000, 7, tp::Collocation::kStageStart, &d2);
    if (t1 < 0.0 || t2 < 0.0 || b1 < 0.0 || b2 < 0.0)
        return 1;
    std::printf("path: paper-like 7.6 m, 90 deg; limits +-4 N m, 2 m/s, 3 m/s^2\n");
    std::printf("both ends:   duration %.4f s (1,000 samples), %.4f s (10,000 samples)\n", e1, e2);
    std::printf("both ends:   solve time 1,000 samples: %.3f ms (median of 5)\n", b1);
    std::printf("both ends:   solve time 10,000 samples: %.3f ms (median of 3)\n", b2);
    std::printf("stage start: duration %.4f s (1,000 samples), %.4f s (10,000 samples)\n", d1, d2);
    std::printf("stage start: solve time 1,000 samples: %.3f ms (median of 21)\n", t1);
    std::printf("stage start (TOPP-RA, default): solve time 10,000 samples: %.3f ms (median of 7)\n", t2);
    return 0;
}
