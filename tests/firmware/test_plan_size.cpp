// A plan's size must not cost the loop: every cycle's work (plan samples
// visited, time) is bounded independently of the sample count, also the first
// running cycle, in every mode (docs/control.md, "Cost"). A large plan that
// the per-cycle bound cannot hold is refused by wmr_step_init with a message
// naming the sample count and the limit.
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cstring>
#include <string>

#include "sim_loop.hpp"

namespace {

constexpr uint32_t kSmall = 4001;
constexpr uint32_t kLarge = 300000;
constexpr int kCycles = 30; // first running cycles examined

struct Cost {
    uint32_t bound = 0;         // samples a cycle of 2 periods can pass at the profile's peak speed
    uint32_t max_visited = 0;   // over the first running cycles
    uint32_t first_visited = 0; // the first running cycle
    double first_ns = 0.0;      // the first running cycle, best of several starts
};

// Step from init with the robot standing still (the plan starts at rest, so a
// standing robot is a few micrometres off its reference in these cycles).
Cost measure(const wmr_step_config &cfg)
{
    Cost c;
    c.first_ns = 1e18;
    const double dt = 1.0 / cfg.params.loop.rate_hz;
    for (int rep = 0; rep < 5; ++rep) {
        static wmr_step_state st;
        char err[256];
        EXPECT_EQ(wmr_step_init(&st, &cfg, err, sizeof err), 0) << err;
        wmr_step_inputs in{};
        in.fresh_mask = 3u;
        wmr_step_outputs out{};
        for (int k = 0; k < 2 + kCycles; ++k) {
            in.command = (k == 1) ? WMR_CMD_START : WMR_CMD_NONE;
            const auto t0 = std::chrono::steady_clock::now();
            wmr_step(&st, &cfg, &in, dt, &out);
            const auto t1 = std::chrono::steady_clock::now();
            EXPECT_NE(out.run_state, WMR_RUN_FAULT) << wmr_fault_name(out.fault_code);
            if (k == 1) {
                EXPECT_EQ(out.run_state, WMR_RUN_RUNNING);
                c.first_visited = out.plan_samples_visited;
                c.first_ns = std::min(c.first_ns, std::chrono::duration<double, std::nano>(t1 - t0).count());
            }
            if (k >= 1) {
                c.max_visited = std::max(c.max_visited, out.plan_samples_visited);
            }
        }
    }
    return c;
}

class PlanSize : public ::testing::TestWithParam<wmr_scaling_mode> {};

TEST_P(PlanSize, FirstRunningCyclesCostTheSameForASmallAndALargePlan)
{
    const wmr_params p = default_params();
    Cost cost[2];
    const uint32_t n[2] = {kSmall, kLarge};
    for (int i = 0; i < 2; ++i) {
        wmr_synth_spec spec;
        wmr_synth_paper_spec(&spec, n[i]);
        SynthPlan sp;
        ASSERT_TRUE(sp.build(p, spec));
        wmr_step_config cfg;
        wmr_step_config_defaults(&cfg, &p, &sp.plan);
        cfg.mode = GetParam();
        cost[i] = measure(cfg);
        double vmax = 0.0;
        for (const wmr_plan_sample &k : sp.samples) {
            vmax = std::max(vmax, cfg.mode == WMR_SCALING_TIME_OPTIMAL ? k.sdot_opt_m_s : k.sdot_nominal_m_s);
        }
        cost[i].bound = static_cast<uint32_t>(std::ceil(vmax * 2.0 / p.loop.rate_hz / sp.plan.header.ds_m)) + 4u;
        std::printf("  %-12s %7u samples: first running cycle %u samples visited, %.0f ns; max over the first %d "
                    "cycles %u samples (bound %u)\n",
                    wmr_scaling_mode_name(cfg.mode), n[i], cost[i].first_visited, cost[i].first_ns, kCycles,
                    cost[i].max_visited, cost[i].bound);
    }
    const double ratio = cost[1].first_ns / cost[0].first_ns;
    std::printf("  %-12s time ratio of the first running cycle, %u / %u samples: %.2f\n",
                wmr_scaling_mode_name(GetParam()), kLarge, kSmall, ratio);
    // A cycle visits the samples the profile (and the preview's horizon) passes
    // in it, at most the peak speed's worth; the first cycle no more for the
    // large plan than for the small one (the look-ahead is filled at init).
    for (const Cost &c : cost) {
        EXPECT_LE(c.max_visited, c.bound);
    }
    EXPECT_LE(cost[1].first_visited, cost[0].first_visited + 8u);
    // and its time does not grow with the plan's 75 x samples (a scan of the
    // plan's look-ahead made it 80 x; a cold cache of the 53 MB plan costs a
    // sub-microsecond cycle up to ~10 x)
    EXPECT_LT(ratio, 25.0);
}

INSTANTIATE_TEST_SUITE_P(Modes, PlanSize,
                         ::testing::Values(WMR_SCALING_OFF, WMR_SCALING_PAPER, WMR_SCALING_ONLINE,
                                           WMR_SCALING_TIME_OPTIMAL),
                         [](const ::testing::TestParamInfo<wmr_scaling_mode> &i) {
                             std::string s = wmr_scaling_mode_name(i.param);
                             std::replace(s.begin(), s.end(), '-', '_');
                             return s;
                         });

} // namespace

namespace {

// The largest plan the format allows, on the paper's path: accepted in every
// mode, its first running cycles bounded as above. A plan denser than the
// per-period bound (a 5 cm line sampled at 0.5 um, run in 50 ms) is refused
// at init with the sample count and the limit in the message.
TEST(PlanSize, LargestPaperPlanStartsAndATooDensePlanIsRefusedAtInit)
{
    const wmr_params p = default_params();
    {
        wmr_synth_spec spec;
        wmr_synth_paper_spec(&spec, WMR_PLAN_MAX_SAMPLES);
        SynthPlan sp;
        ASSERT_TRUE(sp.build(p, spec));
        for (wmr_scaling_mode m : {WMR_SCALING_OFF, WMR_SCALING_PAPER, WMR_SCALING_ONLINE, WMR_SCALING_TIME_OPTIMAL}) {
            wmr_step_config cfg;
            wmr_step_config_defaults(&cfg, &p, &sp.plan);
            cfg.mode = m;
            const auto t0 = std::chrono::steady_clock::now();
            const Cost c = measure(cfg); // 5 inits and 5 x 32 cycles
            const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
            std::printf("  %-12s %u samples: first running cycle %u samples visited, %.0f ns; max over the first "
                        "%d cycles %u; 5 inits + cycles %.3f s\n",
                        wmr_scaling_mode_name(m), WMR_PLAN_MAX_SAMPLES, c.first_visited, c.first_ns, kCycles,
                        c.max_visited, s);
            EXPECT_LE(c.first_visited, 8u);
            EXPECT_LT(c.first_ns, 1e5); // 0.1 ms: the O(N) first cycle took 20-260 ms here
        }
    }
    wmr_synth_spec spec = line_spec(0.05, 0.05, 0.01, 100001); // peak 1.25 m/s: 2500 samples per 1 ms period
    SynthPlan sp;
    ASSERT_TRUE(sp.build(p, spec));
    wmr_step_config cfg;
    wmr_step_config_defaults(&cfg, &p, &sp.plan);
    static wmr_step_state st;
    char err[512] = "";
    EXPECT_EQ(wmr_step_init(&st, &cfg, err, sizeof err), -EINVAL);
    std::printf("  refused: %s\n", err);
    EXPECT_NE(std::strstr(err, "sample_count = 100001"), nullptr) << err;
    EXPECT_NE(std::strstr(err, "at most 2048"), nullptr) << err;
    // the same line with 20 x fewer samples is accepted
    spec.sample_count = 5001;
    ASSERT_TRUE(sp.build(p, spec));
    wmr_step_config_defaults(&cfg, &p, &sp.plan);
    EXPECT_EQ(wmr_step_init(&st, &cfg, err, sizeof err), 0) << err;
}

} // namespace
