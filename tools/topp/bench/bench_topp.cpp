/* bench_topp: wall time of wmr::topp::solve() on the paper-like path
 * (tools/topp/testing/topp_paths.hpp) at 1,000 and 10,000 samples, with the
 * paper's drive limits scaled down so that the torque binds (torque-bound
 * variant: +-4 N m, sdot <= 2 m/s, |sddot| <= 3 m/s^2). Prints the median of
 * repeated solves, for both collocations (topp.hpp). Then the planner's
 * coming case: 17,000 samples (about 1 ms of motion each), kBothEnds, 30
 * rows per sample (tools/topp/testing/topp_paths.hpp: torque-speed lines,
 * current limits, 16 grip faces, 4 normal forces, lateral acceleration and
 * yaw rate) under the paper's +-30 N m; its solve time, the key figure, is
 * last. Not a test: timing varies with the machine. */
#include <algorithm>
#include <cstdio>
#include <string>
#include <vector>

#include "topp_paths.hpp"
#include "wmr/topp.hpp"

namespace tp = wmr::topp;

static double median_ms(const tp::Problem &pr, int reps, double *duration_s, tp::Result *last = nullptr,
                        double *best_ms = nullptr)
{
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
        if (last != nullptr)
            *last = res;
    }
    std::sort(t_ms.begin(), t_ms.end());
    if (best_ms != nullptr)
        *best_ms = t_ms.front();
    return t_ms[t_ms.size() / 2];
}

static double torque_bound_ms(std::size_t n, int reps, tp::Collocation col, double *duration_s)
{
    const tp::testing::Robot robot;
    tp::Problem pr = tp::testing::make_problem(robot, tp::testing::paper_like_path(), n, 4.0, 2.0, 3.0);
    pr.collocation = col;
    return median_ms(pr, reps, duration_s);
}

/* The 17,000-sample, 30-row case; prints what binds how often. */
static double rows_ms(int reps, double *duration_s, double *best_ms)
{
    const tp::testing::Robot robot;
    const tp::testing::Path path = tp::testing::paper_like_path();
    tp::Problem pr = tp::testing::make_problem(robot, path, 17000, 30.0, 2.0, 3.0);
    tp::testing::add_model_rows(robot, tp::testing::RowModel{}, path, &pr);
    pr.collocation = tp::Collocation::kBothEnds;
    tp::Result res;
    const double ms = median_ms(pr, reps, duration_s, &res, best_ms);
    if (ms < 0.0)
        return ms;
    std::vector<std::size_t> count(pr.rows_per_sample + 8, 0);
    for (int b : res.binding) {
        const int slot = b + 8; /* codes >= -7 */
        ++count[static_cast<std::size_t>(slot)];
    }
    std::printf("rows: stages bound by");
    for (std::size_t j = 0; j < count.size(); ++j) {
        if (count[j] > 0)
            std::printf(" %s %zu,", tp::binding_name(pr, static_cast<int>(j) - 8).c_str(), count[j]);
    }
    const tp::RowExcess fine = tp::row_excess(pr, res.sdot_m_s, 10);
    std::printf("\nrows: worst excess at samples %.3g, on a 10x finer grid %.3g (relative %.3g, %s)\n",
                res.max_row_violation, fine.excess, fine.relative,
                tp::binding_name(pr, static_cast<int>(fine.row)).c_str());
    return ms;
}

int main()
{
    double d1 = 0.0, d2 = 0.0, e1 = 0.0, e2 = 0.0, r1 = 0.0, w_best = 0.0;
    const double b1 = torque_bound_ms(1000, 5, tp::Collocation::kBothEnds, &e1);
    const double b2 = torque_bound_ms(10000, 3, tp::Collocation::kBothEnds, &e2);
    const double t1 = torque_bound_ms(1000, 21, tp::Collocation::kStageStart, &d1);
    const double t2 = torque_bound_ms(10000, 7, tp::Collocation::kStageStart, &d2);
    const double w1 = rows_ms(9, &r1, &w_best);
    if (t1 < 0.0 || t2 < 0.0 || b1 < 0.0 || b2 < 0.0 || w1 < 0.0)
        return 1;
    std::printf("path: paper-like 7.6 m, 90 deg; limits +-4 N m, 2 m/s, 3 m/s^2\n");
    std::printf("both ends:   duration %.4f s (1,000 samples), %.4f s (10,000 samples)\n", e1, e2);
    std::printf("both ends:   solve time 1,000 samples: %.3f ms (median of 5)\n", b1);
    std::printf("both ends:   solve time 10,000 samples: %.3f ms (median of 3)\n", b2);
    std::printf("stage start: duration %.4f s (1,000 samples), %.4f s (10,000 samples)\n", d1, d2);
    std::printf("stage start: solve time 1,000 samples: %.3f ms (median of 21)\n", t1);
    std::printf("stage start (TOPP-RA, default): solve time 10,000 samples: %.3f ms (median of 7)\n", t2);
    std::printf("rows: duration %.4f s (17,000 samples, 30 rows, +-30 N m)\n", r1);
    std::printf(
        "rows (planner case), both ends: solve time 17,000 samples x 30 rows: %.3f ms (median of 9, best %.3f ms)\n",
        w1, w_best);
    return 0;
}
