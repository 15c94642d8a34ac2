// The scaler's preview on its own (wmr/preview.h), walked along the profile
// as the step walks it, on the paper's path run at 1.5 x the torque limit
// (so the limits bind) in both profiles it serves (the nominal time law of
// the online mode, the time-optimal profile). What the header promises:
//   - the admissible rate r(tau) never exceeds lambda_max_j + g (tau_j - tau)
//     at any sample it spans, and any rate up to that keeps the sample's
//     feed-forward (rate constant, and falling at slope g) inside the window
//     and within the speed and acceleration caps;
//   - it spans every sample of the look-ahead, 1 / g of profile time, and
//     with a stride of 1 is exactly the minimum over those samples;
//   - min(r, 1) falls at most at slope g (plus one block's time);
//   - on a plan that binds nowhere it never slows the profile.
#include <gtest/gtest.h>

#include <algorithm>
#include <cfloat>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "sim_loop.hpp"
#include "wmr/preview.h"

namespace {

// The paper's path at 1.5 x the torque limit (docs/control.md, Time scaling:
// T = 3.7 s), caps out of the way as in test_scaler, so the torque binds.
struct Case {
    wmr_params p = default_params();
    SynthPlan sp;
    wmr_preview_config cfg{};

    Case(uint32_t samples, double duration_s, uint8_t time_optimal)
    {
        p.control.max_accel_m_s2 = 30.0;
        p.control.max_speed_m_s = 5.0;
        wmr_synth_spec spec{};
        wmr_synth_paper_spec(&spec, samples);
        spec.duration_s = duration_s;
        spec.with_optimal = 1;
        EXPECT_TRUE(sp.build(p, spec));
        const double m = p.control.feedback_margin_nm;
        cfg.time_optimal = time_optimal;
        for (unsigned i = 0; i < WMR_WHEELS; ++i) {
            cfg.lo_nm[i] = p.robot.tau_min_nm + m;
            cfg.hi_nm[i] = p.robot.tau_max_nm - m;
        }
        cfg.max_speed_m_s = p.control.max_speed_m_s;
        cfg.max_accel_m_s2 = p.control.max_accel_m_s2;
        cfg.decel_1_s = p.control.rate_decel_1_s;
    }
    uint32_t n() const { return sp.plan.header.sample_count; }
    double v(uint32_t j) const { return wmr_profile_speed_m_s(&sp.plan, cfg.time_optimal, j); }
    // profile times, accumulated in the order the preview accumulates them
    std::vector<double> taus() const
    {
        std::vector<double> t(n(), 0.0);
        for (uint32_t j = 0; j + 1u < n(); ++j) {
            t[j + 1u] = t[j] + wmr_profile_dt_s(&sp.plan, cfg.time_optimal, j);
        }
        return t;
    }
    // the profile's accelerations at sample j (constant per interval for the
    // time-optimal profile: both intervals that meet at j)
    std::vector<double> accels(uint32_t j) const
    {
        if (!cfg.time_optimal) {
            return {sp.plan.samples[j].sddot_nominal_m_s2};
        }
        std::vector<double> a;
        const double ds2 = 2.0 * sp.plan.header.ds_m;
        if (j > 0u) {
            a.push_back((v(j) * v(j) - v(j - 1u) * v(j - 1u)) / ds2);
        }
        if (j + 1u < n()) {
            a.push_back((v(j + 1u) * v(j + 1u) - v(j) * v(j)) / ds2);
        }
        return a;
    }
    double peak_speed() const
    {
        double vmax = 0.0;
        for (uint32_t j = 0; j < n(); ++j) {
            vmax = std::fmax(vmax, v(j));
        }
        return vmax;
    }
};

// Does every rate in [0, lam] keep sample j inside the window (constant and
// falling at slope g) and within the caps? Checked on a grid and at lam.
// Returns the first violation, or an empty string.
std::string violation(const Case &c, uint32_t j, double lam)
{
    if (!(lam > 0.0)) {
        return ""; /* rate 0: the d terms, checked with lambda_max_j itself */
    }
    const wmr_plan_sample &k = c.sp.plan.samples[j];
    const double v = c.v(j), g = c.cfg.decel_1_s, tol = 1e-9;
    const double cap_top = c.cfg.time_optimal ? std::fmin(lam, 1.0) : lam; // the profile keeps the caps at 1
    const std::vector<double> accs = c.accels(j);
    char buf[200];
    for (int q = 0; q <= 8; ++q) {
        const double r = lam * q / 8.0;
        for (const double acc : accs) {
            for (unsigned i = 0; i < WMR_WHEELS; ++i) {
                const double rest = k.b_nm_s2_m2[i] * v * v * r * r + k.c_nm_s_m[i] * v * r + k.d_nm[i];
                for (const double sdd : {acc * r * r, acc * r * r - g * r * v}) {
                    const double tq = k.a_nm_s2_m[i] * sdd + rest;
                    if (tq > c.cfg.hi_nm[i] + tol || tq < c.cfg.lo_nm[i] - tol) {
                        std::snprintf(buf, sizeof buf, "sample %u wheel %u rate %.6f: torque %.6f N m outside [%g, %g]",
                                      j, i, r, tq, c.cfg.lo_nm[i], c.cfg.hi_nm[i]);
                        return buf;
                    }
                }
            }
            if (r <= cap_top && (r * v > c.cfg.max_speed_m_s * (1.0 + 1e-12) ||
                                 r * r * std::fabs(acc) > c.cfg.max_accel_m_s2 * (1.0 + 1e-12))) {
                std::snprintf(buf, sizeof buf, "sample %u rate %.6f: speed %.4f or accel %.4f above the caps", j, r,
                              r * v, r * r * std::fabs(acc));
                return buf;
            }
        }
    }
    return "";
}

// One walk along the profile at constant progress rate, dtau per call, as the
// step calls the preview (tau non-decreasing, interval = the profile
// interval of tau). check(tau, interval, rate, end) at every call.
template <class Check> void walk(Case &c, wmr_preview &pv, double dtau, const Check &check)
{
    const std::vector<double> t = c.taus();
    wmr_preview_init(&pv, &c.cfg, &c.sp.plan, c.peak_speed());
    uint32_t visited = 0u;
    wmr_preview_fill(&pv, &c.cfg, &c.sp.plan, &visited);
    uint32_t interval = 0u;
    for (double tau = 0.0; tau < t.back(); tau += dtau) {
        while (interval + 2u < c.n() && tau >= t[interval + 1u]) {
            ++interval;
        }
        const double r = wmr_preview_advance(&pv, &c.cfg, &c.sp.plan, tau, interval, &visited);
        check(tau, interval, r, wmr_preview_end(&pv));
    }
    EXPECT_EQ(visited, c.n()) << "each sample evaluated once per run";
}

const char *profile_name(uint8_t time_optimal)
{
    return time_optimal ? "time-optimal" : "nominal";
}

// The first failed check of a walk and how many failed (a walk goes on after
// one, so that a broken preview does not print thousands of lines).
struct Failures {
    unsigned count = 0;
    std::string first;
    void add(const std::string &what)
    {
        if (count++ == 0u) {
            first = what;
        }
    }
};

std::string at(uint8_t opt, double tau, uint32_t j)
{
    char buf[120];
    std::snprintf(buf, sizeof buf, "%s profile, tau %.4f s, sample %u: ", profile_name(opt), tau, j);
    return buf;
}

TEST(Preview, RateKeepsEverySampleItSpansInsideTheLimits)
{
    for (const uint8_t opt : {uint8_t{0}, uint8_t{1}}) {
        Case c(4001, 3.7, opt);
        const std::vector<double> t = c.taus();
        const double g = c.cfg.decel_1_s;
        std::vector<double> lam(c.n());
        double lam_min = WMR_RATE_CAP;
        for (uint32_t j = 0; j < c.n(); ++j) {
            lam[j] = wmr_preview_sample_rate(&c.cfg, &c.sp.plan, j);
            lam_min = std::fmin(lam_min, lam[j]);
            ASSERT_EQ(violation(c, j, lam[j]), "") << profile_name(opt) << ": lambda_max_j itself";
        }
        EXPECT_LT(lam_min, 0.9) << profile_name(opt) << ": the limits bind somewhere";
        wmr_preview pv;
        uint32_t calls = 0u, checked = 0u;
        double r_min = WMR_RATE_CAP;
        Failures bad;
        walk(c, pv, 0.002, [&](double tau, uint32_t interval, double r, uint32_t end) {
            r_min = std::fmin(r_min, r);
            for (uint32_t j = interval; j < end; ++j) {
                const double bound = lam[j] + g * (t[j] - tau);
                if (!(r <= bound + 1e-12)) {
                    bad.add(at(opt, tau, j) + "rate " + std::to_string(r) + " above " + std::to_string(bound));
                }
                const double falling = r - g * (t[j] - tau); // the rate falling at g from now, at sample j
                if (calls % 25u == 0u && falling > 0.0) {
                    const std::string v = violation(c, j, falling);
                    if (!v.empty()) {
                        bad.add(at(opt, tau, j) + v);
                    }
                    ++checked;
                }
            }
            ++calls;
        });
        EXPECT_EQ(bad.count, 0u) << bad.first;
        std::printf("  %-12s profile: stride %u, %u calls, min lambda_max_j %.3f, min rate %.3f, %u sample checks "
                    "of the torque\n",
                    profile_name(opt), pv.stride, calls, lam_min, r_min, checked);
        EXPECT_GT(pv.stride, 1u) << "the blocks are exercised";
        EXPECT_LT(r_min, 0.9);
    }
}

TEST(Preview, WithStrideOneTheRateIsTheMinimumOverTheLookAhead)
{
    struct Run {
        uint32_t samples;
        double duration_s;
        uint8_t opt;
    };
    // the binding run in both profiles, and the 17 s run, long enough against
    // the look-ahead that the queue's ring wraps (1001 entries through 512)
    for (const Run run : {Run{101, 3.7, 0}, Run{101, 3.7, 1}, Run{1001, 17.0, 0}}) {
        const uint8_t opt = run.opt;
        Case c(run.samples, run.duration_s, opt);
        const std::vector<double> t = c.taus();
        const double g = c.cfg.decel_1_s;
        std::vector<double> key(c.n());
        for (uint32_t j = 0; j < c.n(); ++j) {
            key[j] = wmr_preview_sample_rate(&c.cfg, &c.sp.plan, j) + g * t[j];
        }
        wmr_preview pv;
        uint32_t calls = 0u, last_head = 0u;
        bool wrapped = false;
        Failures bad;
        walk(c, pv, 0.001, [&](double tau, uint32_t interval, double r, uint32_t end) {
            wrapped = wrapped || pv.head < last_head; // (a private field, read to know the ring was exercised)
            last_head = pv.head;
            // every sample within 1 / g of profile time is in, none beyond
            const auto in = static_cast<uint32_t>(std::upper_bound(t.begin(), t.end(), tau + 1.0 / g) - t.begin());
            if (end != in) {
                bad.add(at(opt, tau, end) + "look-ahead ends here, expected at " + std::to_string(in));
            }
            double want = WMR_RATE_CAP;
            if (interval < end) {
                want = *std::min_element(key.begin() + interval, key.begin() + end) - g * tau;
            }
            // the same operations on the same values, but a compiler may fuse a
            // multiply-add in one unit and not in the other (GCC does on aarch64):
            // a few ulps, far below any other sample's key
            if (!(std::fabs(r - want) <= 8.0 * DBL_EPSILON * std::fmax(1.0, std::fabs(want)))) {
                bad.add(at(opt, tau, interval) + "rate " + std::to_string(r) + ", direct minimum " +
                        std::to_string(want));
            }
            ++calls;
        });
        EXPECT_EQ(bad.count, 0u) << bad.first;
        EXPECT_EQ(pv.stride, 1u);
        EXPECT_EQ(wrapped, c.n() > WMR_PREVIEW_CAP);
        std::printf("  %-12s profile: %u samples, %u calls, ring %s, the queue's minimum = the direct minimum\n",
                    profile_name(opt), c.n(), calls, wrapped ? "wrapped" : "not wrapped");
    }
}

TEST(Preview, RateFallsAtMostAtTheSlope)
{
    for (const uint32_t samples : {101u, 4001u}) {
        for (const uint8_t opt : {uint8_t{0}, uint8_t{1}}) {
            Case c(samples, 3.7, opt);
            const std::vector<double> t = c.taus();
            const double g = c.cfg.decel_1_s;
            wmr_preview pv;
            wmr_preview_init(&pv, &c.cfg, &c.sp.plan, c.peak_speed());
            double block_s = 0.0; // the longest profile time of a block of stride samples
            for (uint32_t j = 0; j + pv.stride < c.n(); ++j) {
                block_s = std::fmax(block_s, t[j + pv.stride] - t[j]);
            }
            if (pv.stride == 1u) {
                block_s = 0.0;
            }
            double prev_tau = 0.0, prev_r = 0.0, worst = 0.0, fell = 0.0;
            bool first = true;
            Failures bad;
            walk(c, pv, 0.003, [&](double tau, uint32_t interval, double r, uint32_t) {
                if (!first) {
                    const double drop = std::fmin(prev_r, 1.0) - std::fmin(r, 1.0);
                    const double allowed = g * (tau - prev_tau + block_s) + 1e-12;
                    worst = std::fmax(worst, drop / allowed);
                    fell = std::fmax(fell, drop);
                    if (drop > allowed) {
                        bad.add(at(opt, tau, interval) + "fell " + std::to_string(drop) + ", at most " +
                                std::to_string(allowed));
                    }
                }
                first = false;
                prev_tau = tau;
                prev_r = r;
            });
            EXPECT_EQ(bad.count, 0u) << bad.first;
            std::printf("  %4u samples, %-12s profile: stride %u, largest fall %.5f per call, %.3f of the "
                        "allowed\n",
                        samples, profile_name(opt), pv.stride, fell, worst);
            EXPECT_GT(fell, 0.0) << "the rate does fall somewhere";
        }
    }
}

TEST(Preview, NeverSlowsANominalPlanThatBindsNowhere)
{
    // the paper's 17 s run: peak torque far below the limit, the default caps
    // (the time-optimal profile is at the limit by construction: not here)
    Case c(4001, 17.0, 0);
    const wmr_params d = default_params();
    c.cfg.max_speed_m_s = d.control.max_speed_m_s;
    c.cfg.max_accel_m_s2 = d.control.max_accel_m_s2;
    double r_min = WMR_RATE_CAP;
    wmr_preview pv;
    walk(c, pv, 0.01, [&](double, uint32_t, double r, uint32_t) { r_min = std::fmin(r_min, r); });
    std::printf("  nominal profile of the 17 s run: min rate %.3f\n", r_min);
    EXPECT_GE(r_min, 1.0);
}

} // namespace
