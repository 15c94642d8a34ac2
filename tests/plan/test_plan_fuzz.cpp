/* Fuzz-style test of the plan parser: 20,000 random byte flips, truncations,
 * insertions and special-value overwrites (half of them with the CRC
 * recomputed so that the value checks are reached) of a valid plan. None may
 * crash (run it under the asan preset too); every result is either an error
 * with a message naming the plan, with *out untouched, or a plan that passes
 * an independent re-check of the rules and re-serialises to the same bytes. */
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include "plan_fixture.h"
#include "wmr_test_seed.h"

extern "C" {
#include "wmr/config.h"
#include "wmr/plan.h"
}

namespace {

constexpr uint32_t kN = 12u;

/* The rules of docs/plan-format.md, written again independently of plan.c. */
bool plan_obeys_rules(const wmr_plan &pl, const wmr_params &p, std::string &why)
{
    const wmr_plan_header &h = pl.header;
    auto bad = [&why](const char *w) {
        why = w;
        return false;
    };
    if (std::memcmp(h.magic, WMR_PLAN_MAGIC, 8u) != 0 || h.version != WMR_PLAN_VERSION)
        return bad("magic/version");
    if ((h.flags & ~WMR_PLAN_FLAG_HAS_OPTIMAL) != 0u || h.reserved != 0u)
        return bad("flags/reserved");
    if (h.sample_count < 2u || h.sample_count > kN)
        return bad("sample_count");
    if (h.model_hash != wmr_model_hash(&p.robot, &p.weights))
        return bad("hash");
    const double hd[] = {h.ds_m,          h.length_m,           h.duration_nominal_s, h.eta_paper,
                         h.eta_exact,     h.duration_optimal_s, h.tau_max_nm,         h.tau_min_nm,
                         h.start_pose[0], h.start_pose[1],      h.start_pose[2],      h.goal_pose[0],
                         h.goal_pose[1],  h.goal_pose[2]};
    for (double v : hd) {
        if (!std::isfinite(v))
            return bad("header finite");
    }
    if (!(h.ds_m > 0.0) || !(h.duration_nominal_s > 0.0) || !(h.eta_paper > 0.0) || !(h.eta_exact > 0.0))
        return bad("header > 0");
    const double len = static_cast<double>(h.sample_count - 1u) * h.ds_m;
    if (std::fabs(h.length_m - len) > 1e-9 * len)
        return bad("length_m");
    if (std::isgreater(h.tau_max_nm, p.robot.tau_max_nm) || std::isless(h.tau_max_nm, p.robot.tau_max_nm))
        return bad("tau_max");
    if (std::isgreater(h.tau_min_nm, p.robot.tau_min_nm) || std::isless(h.tau_min_nm, p.robot.tau_min_nm))
        return bad("tau_min");
    for (uint32_t k = 0; k < h.sample_count; ++k) {
        const wmr_plan_sample &s = pl.samples[k];
        const double *d = &s.s_m;
        for (size_t i = 0; i < WMR_PLAN_SAMPLE_DOUBLES; ++i) {
            if (!std::isfinite(d[i]))
                return bad("sample finite");
        }
        const double want = static_cast<double>(k) * h.ds_m;
        if (std::fabs(s.s_m - want) > 1e-9 * std::fmax(want, h.ds_m))
            return bad("s_m");
        if (k > 0u && !(s.t_nominal_s > pl.samples[k - 1u].t_nominal_s))
            return bad("t");
        if (!(s.sdot_nominal_m_s >= 0.0) || !(s.sdot_opt_m_s >= 0.0))
            return bad("speed");
    }
    return true;
}

} // namespace

TEST(PlanFuzz, RandomMutationsNeverCrashAndAreJudgedConsistently)
{
    static_assert(sizeof(wmr_plan_sample) == 8u * WMR_PLAN_SAMPLE_DOUBLES, "no padding");
    wmr_params p;
    wmr_config_defaults(&p);
    const test_plan tp = make_test_plan(p, kN, true);
    ASSERT_FALSE(tp.bytes.empty());
    std::mt19937_64 rng(wmr_test_seed(20261213u));
    const double specials[] = {std::numeric_limits<double>::quiet_NaN(),
                               std::numeric_limits<double>::infinity(),
                               -std::numeric_limits<double>::infinity(),
                               -0.0,
                               0.0,
                               -1.0,
                               1e308,
                               std::numeric_limits<double>::denorm_min()};
    int accepted = 0;
    int rejected = 0;
    int crc_fixed = 0;
    std::vector<wmr_plan_sample> storage(kN);
    for (int iter = 0; iter < 20000; ++iter) {
        std::vector<uint8_t> b = tp.bytes;
        const unsigned kind = static_cast<unsigned>(rng() % 4u);
        if (kind == 0u) { /* 1..4 bit flips */
            const unsigned flips = 1u + static_cast<unsigned>(rng() % 4u);
            for (unsigned f = 0; f < flips; ++f) {
                b[rng() % b.size()] ^= static_cast<uint8_t>(1u << (rng() % 8u));
            }
        } else if (kind == 1u) { /* truncation */
            b.resize(rng() % b.size());
        } else if (kind == 2u) { /* insertion of 1..16 random bytes */
            const size_t at = rng() % (b.size() + 1u);
            const size_t n = 1u + rng() % 16u;
            std::vector<uint8_t> ins(n);
            for (uint8_t &x : ins)
                x = static_cast<uint8_t>(rng());
            b.insert(b.begin() + static_cast<std::ptrdiff_t>(at), ins.begin(), ins.end());
        } else { /* a special value over a random aligned double (header or samples) */
            const size_t slots = (b.size() - 4u - 32u) / 8u;
            const size_t off = 32u + 8u * (rng() % slots);
            const double v = specials[rng() % (sizeof specials / sizeof specials[0])];
            std::memcpy(&b[off], &v, 8u); /* x86/aarch64 little-endian test host */
        }
        if (b.size() >= 4u && (rng() & 1u) != 0u) {
            const uint32_t c = wmr_crc32(0u, b.data(), b.size() - 4u);
            for (unsigned i = 0; i < 4u; ++i)
                b[b.size() - 4u + i] = static_cast<uint8_t>(c >> (8u * i));
            ++crc_fixed;
        }
        wmr_plan out;
        std::memset(&out, 0x77, sizeof out);
        wmr_plan before;
        std::memcpy(&before, &out, sizeof out);
        char err[WMR_ERR_LEN];
        std::memset(err, 0, sizeof err);
        const int rc = wmr_plan_parse(b.empty() ? nullptr : b.data(), b.size(), &p, "fuzz.plan", storage.data(), kN,
                                      &out, err, sizeof err);
        if (rc != 0) {
            ++rejected;
            ASSERT_LT(rc, 0);
            ASSERT_EQ(std::string(err).rfind("fuzz.plan: field '", 0), 0u) << "iter " << iter << ": " << err;
            ASSERT_NE(std::string(err).find("': value "), std::string::npos) << err;
            ASSERT_EQ(std::memcmp(&out, &before, sizeof out), 0) << "iter " << iter;
        } else {
            ++accepted;
            std::string why;
            ASSERT_TRUE(plan_obeys_rules(out, p, why)) << "iter " << iter << ": accepted, but " << why;
            std::vector<uint8_t> again(b.size());
            ASSERT_EQ(wmr_plan_serialize(&out.header, out.samples, again.data(), again.size()),
                      static_cast<long>(again.size()));
            /* the writer sets length_m = (n-1) ds_m itself (the parser accepts 1e-9
             * relative) and so the CRC: compare every other byte */
            std::memcpy(&again[40], &b[40], 8u);
            std::memcpy(&again[again.size() - 4u], &b[b.size() - 4u], 4u);
            ASSERT_EQ(again, b) << "iter " << iter;
        }
    }
    std::printf("20000 mutations: %d rejected, %d accepted (still valid), %d with CRC recomputed\n", rejected, accepted,
                crc_fixed);
    EXPECT_GT(rejected, 0);
    EXPECT_EQ(rejected + accepted, 20000);
}
