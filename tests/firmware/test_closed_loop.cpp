// Closed loop with an ideal plant (the model itself), the paper's start to its
// goal (section 6): final position error < 1 mm, in every scaling mode.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "sim_loop.hpp"

namespace {

struct ModeCase {
    wmr_scaling_mode mode;
    uint8_t exact;
};

class ClosedLoop : public ::testing::TestWithParam<ModeCase> {};

TEST_P(ClosedLoop, PaperStartToGoalWithinOneMillimetre)
{
    const wmr_params p = default_params();
    wmr_synth_spec spec;
    wmr_synth_paper_spec(&spec, 4001);
    SynthPlan sp;
    ASSERT_TRUE(sp.build(p, spec));
    wmr_step_config cfg;
    wmr_step_config_defaults(&cfg, &p, &sp.plan);
    cfg.mode = GetParam().mode;
    cfg.paper_use_eta_exact = GetParam().exact;
    const RunResult r = run_closed_loop(cfg, p, 60.0);
    const double *goal = sp.plan.header.goal_pose;
    const double ex = r.true_pose[0] - goal[0], ey = r.true_pose[1] - goal[1];
    const double err_mm = 1e3 * std::hypot(ex, ey);
    const double eth_deg = (r.true_pose[2] - goal[2]) * 180.0 / M_PI;
    std::printf("mode %s%s: done at %.3f s (nominal %.3f s), final error (%.4f, %.4f) mm %.5f deg, "
                "|e| %.4f mm, est-vs-true %.4f mm, peak |tau| %.2f N m, saturations %u\n",
                wmr_scaling_mode_name(cfg.mode), GetParam().exact ? " (eta_exact)" : "", r.done_time_s, spec.duration_s,
                1e3 * ex, 1e3 * ey, eth_deg, err_mm,
                1e3 * std::hypot(r.est_pose[0] - r.true_pose[0], r.est_pose[1] - r.true_pose[1]), r.max_cmd_nm,
                r.saturations);
    EXPECT_TRUE(r.done);
    EXPECT_EQ(r.fault, WMR_FAULT_NONE) << wmr_fault_name(r.fault);
    EXPECT_LT(err_mm, 1.0);
    EXPECT_LT(std::fabs(eth_deg), 0.1);
}

INSTANTIATE_TEST_SUITE_P(Modes, ClosedLoop,
                         ::testing::Values(ModeCase{WMR_SCALING_OFF, 0}, ModeCase{WMR_SCALING_PAPER, 0},
                                           ModeCase{WMR_SCALING_PAPER, 1}, ModeCase{WMR_SCALING_ONLINE, 0},
                                           ModeCase{WMR_SCALING_TIME_OPTIMAL, 0}));

} // namespace
