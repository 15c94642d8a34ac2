/* Each value rule of the parser, on an in-memory buffer: the field is named,
 * the code is right, *out is untouched. Also the generated C header. */
#include <gtest/gtest.h>

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <functional>
#include <limits>
#include <sstream>
#include <string>
#include <vector>

#include <unistd.h>

#include "plan_fixture.h"

extern "C" {
#include "wmr/config.h"
#include "wmr/plan.h"
#include "wmr/plan_file.h"
}

namespace {

constexpr uint32_t kN = 16u;

struct mutation {
    const char *what;
    int code;
    const char *field;
    std::function<void(wmr_plan_header &, std::vector<wmr_plan_sample> &, wmr_params &)> apply;
    bool raw_header_bytes; /* set flags/reserved/count through bytes: the writer refuses them */
};

std::vector<uint8_t> serialize(const wmr_plan_header &h, const std::vector<wmr_plan_sample> &s)
{
    std::vector<uint8_t> b(wmr_plan_file_size(h.sample_count));
    const long n = wmr_plan_serialize(&h, s.data(), b.data(), b.size());
    EXPECT_EQ(n, static_cast<long>(b.size()));
    return b;
}

void put_u32(std::vector<uint8_t> &b, size_t off, uint32_t v)
{
    for (unsigned i = 0; i < 4u; ++i) {
        b[off + i] = static_cast<uint8_t>(v >> (8u * i));
    }
}

} // namespace

TEST(PlanFields, EachRuleNamesItsField)
{
    wmr_params p;
    wmr_config_defaults(&p);
    const double nan = std::numeric_limits<double>::quiet_NaN();
    const std::vector<mutation> cases = {
        {"ds_m zero", -EBADMSG, "ds_m", [](auto &h, auto &, auto &) { h.ds_m = 0.0; }, true},
        {"length_m off", -EBADMSG, "length_m", [](auto &h, auto &, auto &) { h.length_m *= 1.001; }, true},
        {"duration <= 0", -EBADMSG, "duration_nominal_s", [](auto &h, auto &, auto &) { h.duration_nominal_s = -1.0; },
         false},
        {"eta_paper 0", -EBADMSG, "eta_paper", [](auto &h, auto &, auto &) { h.eta_paper = 0.0; }, false},
        {"eta_exact nan", -EBADMSG, "eta_exact", [nan](auto &h, auto &, auto &) { h.eta_exact = nan; }, false},
        {"optimal without flag", -EBADMSG, "duration_optimal_s",
         [](auto &h, auto &, auto &) { h.duration_optimal_s = 3.0; }, false},
        {"tau_max <= 0", -EBADMSG, "tau_max_nm", [](auto &h, auto &, auto &) { h.tau_max_nm = 0.0; }, false},
        {"tau_min >= 0", -EBADMSG, "tau_min_nm", [](auto &h, auto &, auto &) { h.tau_min_nm = 1.0; }, false},
        {"goal inf", -EBADMSG, "goal_pose[2]", [](auto &h, auto &, auto &) { h.goal_pose[2] = HUGE_VAL; }, false},
        {"s_m off grid", -EBADMSG, "samples[5].s_m", [](auto &, auto &s, auto &) { s[5].s_m += 1e-6; }, false},
        {"s_0 not 0", -EBADMSG, "samples[0].s_m", [](auto &, auto &s, auto &) { s[0].s_m = 1e-3; }, false},
        {"t not increasing", -EBADMSG, "samples[9].t_nominal_s",
         [](auto &, auto &s, auto &) { s[9].t_nominal_s = s[8].t_nominal_s; }, false},
        {"speed < 0", -EBADMSG, "samples[3].sdot_nominal_m_s",
         [](auto &, auto &s, auto &) { s[3].sdot_nominal_m_s = -0.1; }, false},
        {"opt speed < 0", -EBADMSG, "samples[4].sdot_opt_m_s",
         [](auto &, auto &s, auto &) { s[4].sdot_opt_m_s = -0.1; }, false},
        {"table nan", -EBADMSG, "samples[15].d_nm[1]", [nan](auto &, auto &s, auto &) { s[15].d_nm[1] = nan; }, false},
        {"contact decel < 0", -EBADMSG, "contact_decel_1_s",
         [](auto &h, auto &, auto &) { h.contact_decel_1_s = -0.1; }, false},
        {"contact rate 0", -EBADMSG, "samples[2].contact_rate_nominal",
         [](auto &, auto &s, auto &) { s[2].contact_rate_nominal = 0.0; }, false},
        {"contact rate over the cap", -EBADMSG, "samples[6].contact_rate_optimal",
         [](auto &, auto &s, auto &) { s[6].contact_rate_optimal = 1001.0; }, false},
        {"limit code fractional", -EBADMSG, "samples[7].limit_nominal",
         [](auto &, auto &s, auto &) { s[7].limit_nominal = 20.5; }, false},
        {"limit code too large", -EBADMSG, "samples[8].limit_optimal",
         [](auto &, auto &s, auto &) { s[8].limit_optimal = 32.0; }, false},
        {"limits differ", -ESTALE, "tau_max_nm", [](auto &h, auto &, auto &) { h.tau_max_nm = 25.0; }, false},
        {"tau_min differs", -ESTALE, "tau_min_nm",
         [](auto &, auto &, auto &q) {
             q.robot.tau_min_nm = -29.0;
             q.robot.tau_max_nm = 30.0;
         },
         false},
    };
    for (const mutation &m : cases) {
        SCOPED_TRACE(m.what);
        test_plan tp = make_test_plan(p, kN);
        wmr_params expect = p;
        m.apply(tp.header, tp.samples, expect);
        std::vector<uint8_t> b;
        if (m.raw_header_bytes) {
            /* ds_m and length_m are set by the writer: write a good file, then patch */
            b = tp.bytes;
            const size_t off = (std::string(m.field) == "ds_m") ? 32u : 40u;
            const double v = (std::string(m.field) == "ds_m") ? tp.header.ds_m : tp.header.length_m;
            uint64_t bits;
            std::memcpy(&bits, &v, 8u);
            for (unsigned i = 0; i < 8u; ++i) {
                b[off + i] = static_cast<uint8_t>(bits >> (8u * i));
            }
            put_u32(b, b.size() - 4u, wmr_crc32(0u, b.data(), b.size() - 4u));
        } else {
            b = serialize(tp.header, tp.samples);
        }
        /* the tau_min case changes the expectation (hash too): recompute the hash in the file */
        if (std::string(m.what) == "tau_min differs") {
            tp.header.model_hash = wmr_model_hash(&expect.robot, &expect.weights);
            b = serialize(tp.header, tp.samples);
        }
        std::vector<wmr_plan_sample> storage(kN);
        wmr_plan out;
        std::memset(&out, 0x3C, sizeof out);
        wmr_plan before;
        std::memcpy(&before, &out, sizeof out);
        char err[WMR_ERR_LEN] = "";
        EXPECT_EQ(wmr_plan_parse(b.data(), b.size(), &expect, "mem.plan", storage.data(), kN, &out, err, sizeof err),
                  m.code)
            << err;
        std::printf("%s\n", err);
        const std::string msg = err;
        EXPECT_EQ(msg.rfind("mem.plan: field '" + std::string(m.field) + "': value ", 0), 0u) << msg;
        EXPECT_EQ(std::memcmp(&out, &before, sizeof out), 0);
    }
}

TEST(PlanFields, HeaderIntegerFields)
{
    wmr_params p;
    wmr_config_defaults(&p);
    const test_plan tp = make_test_plan(p, kN);
    struct c {
        size_t off;
        uint32_t v;
        int code;
        const char *field;
    };
    const c cases[] = {
        {12u, 0x6u, -EBADMSG, "flags"},
        {28u, 7u, -EBADMSG, "reserved"},
        {24u, 1u, -EBADMSG, "sample_count"},
        {24u, WMR_PLAN_MAX_SAMPLES + 1u, -E2BIG, "sample_count"},
    };
    for (const c &k : cases) {
        std::vector<uint8_t> b = tp.bytes;
        put_u32(b, k.off, k.v);
        std::vector<wmr_plan_sample> storage(kN);
        wmr_plan out{};
        char err[WMR_ERR_LEN] = "";
        EXPECT_EQ(wmr_plan_parse(b.data(), b.size(), &p, "int.plan", storage.data(), kN, &out, err, sizeof err), k.code)
            << err;
        EXPECT_NE(std::string(err).find("field '" + std::string(k.field) + "'"), std::string::npos) << err;
        wmr_plan_header h;
        EXPECT_EQ(wmr_plan_peek_header(b.data(), b.size(), "int.plan", &h, err, sizeof err), k.code);
    }
}

TEST(PlanFields, SerializeRefusesBadHeaders)
{
    wmr_params p;
    wmr_config_defaults(&p);
    test_plan tp = make_test_plan(p, kN);
    std::vector<uint8_t> b(tp.bytes.size());
    EXPECT_EQ(wmr_plan_serialize(&tp.header, tp.samples.data(), b.data(), b.size() - 1u), -ENOSPC);
    wmr_plan_header h = tp.header;
    h.sample_count = 1u;
    EXPECT_EQ(wmr_plan_serialize(&h, tp.samples.data(), b.data(), b.size()), -EINVAL);
    h = tp.header;
    h.ds_m = -1.0;
    EXPECT_EQ(wmr_plan_serialize(&h, tp.samples.data(), b.data(), b.size()), -EINVAL);
    h = tp.header;
    h.flags = 0x80u;
    EXPECT_EQ(wmr_plan_serialize(&h, tp.samples.data(), b.data(), b.size()), -EINVAL);
    /* the writer sets magic and version whatever the header says */
    h = tp.header;
    h.version = 9u;
    h.magic[0] = 'Z';
    EXPECT_EQ(wmr_plan_serialize(&h, tp.samples.data(), b.data(), b.size()), static_cast<long>(b.size()));
    EXPECT_EQ(b, tp.bytes);
}

/* Parse the text of a generated header back to its bytes: the array between
 * "{" and "};", and the value of SYMBOL_LEN. */
static bool parse_c_header(const std::string &text, const std::string &symbol, std::vector<uint8_t> &bytes,
                           size_t &declared_len)
{
    std::string upper = symbol;
    for (char &ch : upper) {
        ch = static_cast<char>(std::toupper(static_cast<unsigned char>(ch)));
    }
    const std::string def = "#define " + upper + "_LEN ((size_t)";
    const size_t d = text.find(def);
    if (d == std::string::npos) {
        return false;
    }
    declared_len = std::strtoull(text.c_str() + d + def.size(), nullptr, 10);
    const std::string decl = "static const uint8_t " + symbol + "[";
    const size_t a = text.find(decl);
    if (a == std::string::npos) {
        return false;
    }
    const size_t open = text.find('{', a);
    const size_t close = text.find("};", open);
    if (open == std::string::npos || close == std::string::npos) {
        return false;
    }
    std::istringstream in(text.substr(open + 1u, close - open - 1u));
    std::string tok;
    while (std::getline(in, tok, ',')) {
        const size_t x = tok.find("0x");
        if (x == std::string::npos) {
            if (tok.find_first_not_of(" \n\t") != std::string::npos) {
                return false;
            }
            continue;
        }
        const unsigned long v = std::strtoul(tok.c_str() + x, nullptr, 16);
        if (v > 0xffu) {
            return false;
        }
        bytes.push_back(static_cast<uint8_t>(v));
    }
    return true;
}

TEST(PlanCHeader, SameBytesSamePlan)
{
    wmr_params p;
    wmr_config_defaults(&p);
    const test_plan tp = make_test_plan(p, 37u, true);
    char tmpl[] = "/tmp/wmr-plan-hdr-XXXXXX";
    ASSERT_NE(mkdtemp(tmpl), nullptr);
    const std::string path = std::string(tmpl) + "/plan_data.h";
    char err[WMR_ERR_LEN] = "";
    ASSERT_EQ(
        wmr_plan_write_c_header(path.c_str(), "wmr_plan_bytes", tp.bytes.data(), tp.bytes.size(), err, sizeof err), 0)
        << err;
    std::ifstream f(path);
    std::stringstream ss;
    ss << f.rdbuf();
    const std::string text = ss.str();
    std::vector<uint8_t> bytes;
    size_t declared = 0;
    ASSERT_TRUE(parse_c_header(text, "wmr_plan_bytes", bytes, declared)) << text.substr(0, 600);
    EXPECT_EQ(declared, tp.bytes.size());
    EXPECT_EQ(bytes, tp.bytes);
    EXPECT_NE(text.find("#ifndef WMR_PLAN_BYTES_PLAN_H"), std::string::npos);
    std::vector<wmr_plan_sample> storage(37u);
    wmr_plan out{};
    ASSERT_EQ(wmr_plan_parse(bytes.data(), bytes.size(), &p, "plan_data.h", storage.data(), 37u, &out, err, sizeof err),
              0)
        << err;
    EXPECT_EQ(std::memcmp(storage.data(), tp.samples.data(), 37u * sizeof(wmr_plan_sample)), 0);
    EXPECT_EQ(std::memcmp(&out.header, &tp.header, sizeof out.header), 0);
    /* no temporary file left beside it */
    std::remove(path.c_str());
    EXPECT_EQ(rmdir(tmpl), 0) << "directory not empty after the atomic write";

    /* refusals: a bad symbol, bytes that are not a plan */
    EXPECT_EQ(wmr_plan_write_c_header(path.c_str(), "9bad", tp.bytes.data(), tp.bytes.size(), err, sizeof err),
              -EINVAL);
    EXPECT_NE(std::string(err).find("field 'symbol'"), std::string::npos) << err;
    const uint8_t junk[200] = {1, 2, 3};
    EXPECT_EQ(wmr_plan_write_c_header(path.c_str(), "ok", junk, sizeof junk, err, sizeof err), -EINVAL);
    EXPECT_NE(std::string(err).find("magic"), std::string::npos) << err;
}

TEST(PlanFile, AtomicWriteReplacesAndReportsErrors)
{
    char tmpl[] = "/tmp/wmr-atomic-XXXXXX";
    ASSERT_NE(mkdtemp(tmpl), nullptr);
    const std::string path = std::string(tmpl) + "/f.bin";
    char err[WMR_ERR_LEN] = "";
    ASSERT_EQ(wmr_write_file_atomic(path.c_str(), "old", 3u, err, sizeof err), 0) << err;
    ASSERT_EQ(wmr_write_file_atomic(path.c_str(), "newer", 5u, err, sizeof err), 0) << err;
    std::ifstream f(path);
    std::string got;
    std::getline(f, got);
    EXPECT_EQ(got, "newer");
    std::remove(path.c_str());
    EXPECT_EQ(rmdir(tmpl), 0);
    const std::string bad = std::string(tmpl) + "/missing-dir/f.bin";
    EXPECT_EQ(wmr_write_file_atomic(bad.c_str(), "x", 1u, err, sizeof err), -ENOENT);
    EXPECT_NE(std::string(err).find(bad), std::string::npos) << err;
}

TEST(PlanFields, ZeroCapacityAndNullArguments)
{
    wmr_params p;
    wmr_config_defaults(&p);
    const test_plan tp = make_test_plan(p, kN);
    wmr_plan_sample one{};
    wmr_plan out{};
    char err[WMR_ERR_LEN] = "";
    EXPECT_EQ(wmr_plan_parse(tp.bytes.data(), tp.bytes.size(), &p, "cap.plan", &one, 0u, &out, err, sizeof err),
              -E2BIG);
    EXPECT_NE(std::string(err).find("field 'sample_count': value 16"), std::string::npos) << err;
    /* the length check still comes first */
    EXPECT_EQ(wmr_plan_parse(tp.bytes.data(), 10u, &p, "cap.plan", &one, 0u, &out, err, sizeof err), -ENODATA);
    EXPECT_EQ(wmr_plan_parse(nullptr, 5u, &p, "cap.plan", &one, 1u, &out, err, sizeof err), -EINVAL);
    EXPECT_EQ(wmr_plan_parse(tp.bytes.data(), tp.bytes.size(), &p, "cap.plan", nullptr, kN, &out, err, sizeof err),
              -EINVAL);
    /* err may be NULL or empty: still the code */
    EXPECT_EQ(wmr_plan_parse(tp.bytes.data(), 10u, &p, nullptr, &one, 1u, &out, nullptr, 0u), -ENODATA);
    /* a tiny err buffer is truncated, never overrun */
    char small[8];
    EXPECT_EQ(wmr_plan_parse(tp.bytes.data(), 10u, &p, "cap.plan", &one, 1u, &out, small, sizeof small), -ENODATA);
    EXPECT_EQ(std::strlen(small), 7u);
}
