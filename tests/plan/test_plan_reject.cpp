/* The plan loader rejects each bad input with one message naming the file,
 * the field and the value, and leaves *out untouched. Files are
 * written to a fresh temporary directory and loaded with wmr_plan_load_file. */
#include <gtest/gtest.h>

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <limits>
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

constexpr uint32_t kSamples = 64u;

void put_u32(std::vector<uint8_t> &b, size_t off, uint32_t v)
{
    for (unsigned i = 0; i < 4u; ++i) {
        b[off + i] = static_cast<uint8_t>(v >> (8u * i));
    }
}

void put_f64(std::vector<uint8_t> &b, size_t off, double v)
{
    uint64_t bits;
    std::memcpy(&bits, &v, sizeof bits);
    for (unsigned i = 0; i < 8u; ++i) {
        b[off + i] = static_cast<uint8_t>(bits >> (8u * i));
    }
}

void fix_crc(std::vector<uint8_t> &b)
{
    put_u32(b, b.size() - 4u, wmr_crc32(0u, b.data(), b.size() - 4u));
}

/* file offset of double #field of sample k */
size_t sample_off(uint32_t k, size_t field)
{
    return WMR_PLAN_HEADER_BYTES + k * size_t{WMR_PLAN_SAMPLE_BYTES} + 8u * field;
}

class PlanReject : public ::testing::Test {
protected:
    void SetUp() override
    {
        wmr_config_defaults(&params_);
        plan_ = make_test_plan(params_, kSamples);
        ASSERT_FALSE(plan_.bytes.empty());
        char tmpl[] = "/tmp/wmr-plan-test-XXXXXX";
        ASSERT_NE(mkdtemp(tmpl), nullptr);
        dir_ = tmpl;
        storage_.assign(kSamples, wmr_plan_sample{});
        std::memset(&out_, 0xA5, sizeof out_);
        std::memcpy(&sentinel_, &out_, sizeof out_);
    }

    void TearDown() override
    {
        for (const std::string &f : files_) {
            std::remove(f.c_str());
        }
        rmdir(dir_.c_str());
    }

    std::string write(const std::string &name, const std::vector<uint8_t> &bytes)
    {
        const std::string path = dir_ + "/" + name;
        char err[WMR_ERR_LEN];
        EXPECT_EQ(wmr_write_file_atomic(path.c_str(), bytes.data(), bytes.size(), err, sizeof err), 0) << err;
        files_.push_back(path);
        return path;
    }

    /* load path; expect code and a message holding the path, the field and the value */
    void expect_reject(const std::string &path, int code, const std::string &field, const std::string &value,
                       size_t capacity = kSamples, const wmr_params *expect = nullptr)
    {
        char err[WMR_ERR_LEN] = "";
        const int rc = wmr_plan_load_file(path.c_str(), expect != nullptr ? expect : &params_, storage_.data(),
                                          capacity, &out_, err, sizeof err);
        EXPECT_EQ(rc, code) << err;
        const std::string msg = err;
        std::printf("message: %s\n", err);
        EXPECT_EQ(msg.rfind(path + ": ", 0), 0u) << msg;
        EXPECT_NE(msg.find("field '" + field + "'"), std::string::npos) << msg;
        EXPECT_NE(msg.find("value " + value), std::string::npos) << msg;
        EXPECT_EQ(std::memcmp(&out_, &sentinel_, sizeof out_), 0) << "*out was written";
    }

    wmr_params params_{};
    test_plan plan_{};
    std::string dir_;
    std::vector<std::string> files_;
    std::vector<wmr_plan_sample> storage_;
    wmr_plan out_{};
    wmr_plan sentinel_{};
};

} // namespace

TEST_F(PlanReject, ValidFileLoads)
{
    const std::string path = write("good.plan", plan_.bytes);
    char err[WMR_ERR_LEN] = "";
    ASSERT_EQ(wmr_plan_load_file(path.c_str(), &params_, storage_.data(), kSamples, &out_, err, sizeof err), 0) << err;
    EXPECT_EQ(out_.header.sample_count, kSamples);
    EXPECT_EQ(std::memcmp(storage_.data(), plan_.samples.data(), kSamples * sizeof(wmr_plan_sample)), 0);
    wmr_plan_header h;
    ASSERT_EQ(wmr_plan_peek_file(path.c_str(), &h, err, sizeof err), 0) << err;
    EXPECT_EQ(h.sample_count, kSamples);
}

// The plan's identity for RUN_PLAN (docs/service.md): the CRC it stores,
// that of every byte before it - not that of the whole file, which is the
// same residue for every valid plan.
TEST_F(PlanReject, LoadWithCrcGivesTheStoredCrc)
{
    const std::string path = write("good.plan", plan_.bytes);
    char err[WMR_ERR_LEN] = "";
    uint32_t crc = 0;
    ASSERT_EQ(wmr_plan_load_file_crc(path.c_str(), &params_, storage_.data(), kSamples, &out_, &crc, err, sizeof err),
              0)
        << err;
    const size_t n = plan_.bytes.size();
    EXPECT_EQ(crc, wmr_crc32(0u, plan_.bytes.data(), n - 4u));
    EXPECT_EQ(crc, static_cast<uint32_t>(plan_.bytes[n - 4u]) | (static_cast<uint32_t>(plan_.bytes[n - 3u]) << 8u) |
                       (static_cast<uint32_t>(plan_.bytes[n - 2u]) << 16u) |
                       (static_cast<uint32_t>(plan_.bytes[n - 1u]) << 24u));
    EXPECT_EQ(wmr_crc32(0u, plan_.bytes.data(), n), 0x2144df1cu) << "the residue: no identity";
    std::vector<uint8_t> b = plan_.bytes;
    b[sample_off(3u, 2u)] ^= 0x01u;
    const std::string bad = write("bad.plan", b);
    uint32_t untouched = 0x5a5a5a5au;
    EXPECT_EQ(
        wmr_plan_load_file_crc(bad.c_str(), &params_, storage_.data(), kSamples, &out_, &untouched, err, sizeof err),
        -EBADMSG);
    EXPECT_EQ(untouched, 0x5a5a5a5au);
}

TEST_F(PlanReject, MissingFile)
{
    const std::string path = dir_ + "/no-such.plan";
    expect_reject(path, -ENOENT, "path", "'" + path + "'");
    wmr_plan_header h;
    std::memset(&h, 0x5A, sizeof h);
    const wmr_plan_header before = h;
    char err[WMR_ERR_LEN] = "";
    EXPECT_EQ(wmr_plan_peek_file(path.c_str(), &h, err, sizeof err), -ENOENT);
    EXPECT_NE(std::string(err).find(path), std::string::npos);
    EXPECT_EQ(std::memcmp(&h, &before, sizeof h), 0);
}

TEST_F(PlanReject, Truncated)
{
    std::vector<uint8_t> b = plan_.bytes;
    b.resize(b.size() - 100u);
    const std::string path = write("truncated.plan", b);
    expect_reject(path, -ENODATA, "length", std::to_string(b.size()));
}

TEST_F(PlanReject, TruncatedInsideHeader)
{
    std::vector<uint8_t> b = plan_.bytes;
    b.resize(100u);
    const std::string path = write("short.plan", b);
    expect_reject(path, -ENODATA, "length", "100");
}

TEST_F(PlanReject, WrongMagic)
{
    std::vector<uint8_t> b = plan_.bytes;
    b[3] = 'X';
    fix_crc(b);
    const std::string path = write("magic.plan", b);
    expect_reject(path, -EBADMSG, "magic", "574d5258");
}

TEST_F(PlanReject, WrongVersion)
{
    std::vector<uint8_t> b = plan_.bytes;
    put_u32(b, 8u, 1u); /* a plan of the first format: no contact limits */
    fix_crc(b);
    const std::string path = write("version.plan", b);
    expect_reject(path, -EPROTO, "version", "1");
    char err[WMR_ERR_LEN] = "";
    ASSERT_NE(wmr_plan_load_file(path.c_str(), &params_, storage_.data(), kSamples, &out_, err, sizeof err), 0);
    EXPECT_NE(std::strstr(err, "version 1 has no contact limits: plan it again with this wmr-plan"), nullptr) << err;
}

TEST_F(PlanReject, CrcMismatch)
{
    std::vector<uint8_t> b = plan_.bytes;
    b[sample_off(10u, 1u) + 3u] ^= 0x10u;
    const std::string path = write("crc.plan", b);
    char want[16];
    std::snprintf(want, sizeof want, "0x%02x%02x%02x%02x", b[b.size() - 1u], b[b.size() - 2u], b[b.size() - 3u],
                  b[b.size() - 4u]);
    expect_reject(path, -EBADMSG, "crc32", want);
}

TEST_F(PlanReject, NonFiniteValue)
{
    std::vector<uint8_t> b = plan_.bytes;
    put_f64(b, sample_off(7u, 2u), std::numeric_limits<double>::quiet_NaN()); /* samples[7].y_m */
    fix_crc(b); /* so that the value check is what fires */
    const std::string path = write("nan.plan", b);
    expect_reject(path, -EBADMSG, "samples[7].y_m", "nan");
}

TEST_F(PlanReject, NonFiniteHeaderValue)
{
    std::vector<uint8_t> b = plan_.bytes;
    put_f64(b, 32u + 8u * 9u, std::numeric_limits<double>::infinity()); /* start_pose[1] */
    fix_crc(b);
    const std::string path = write("inf.plan", b);
    expect_reject(path, -EBADMSG, "start_pose[1]", "inf");
}

TEST_F(PlanReject, MadeForAnotherConfiguration)
{
    const std::string path = write("other.plan", plan_.bytes);
    wmr_params loaded = params_;
    loaded.robot.load_mass_kg = 20.0;
    char want[32];
    std::snprintf(want, sizeof want, "0x%016llx", static_cast<unsigned long long>(plan_.header.model_hash));
    expect_reject(path, -ESTALE, "model_hash", want, kSamples, &loaded);
}

TEST_F(PlanReject, TrailingBytes)
{
    std::vector<uint8_t> b = plan_.bytes;
    b.push_back(0u);
    b.push_back(1u);
    b.push_back(2u);
    const std::string path = write("trailing.plan", b);
    expect_reject(path, -EBADMSG, "length", std::to_string(b.size()));
}

TEST_F(PlanReject, SampleCountOverCapacity)
{
    const std::string path = write("big.plan", plan_.bytes);
    expect_reject(path, -E2BIG, "sample_count", std::to_string(kSamples), kSamples - 1u);
}

TEST_F(PlanReject, EmptyFile)
{
    const std::string path = write("empty.plan", {});
    expect_reject(path, -ENODATA, "length", "0");
}

TEST_F(PlanReject, DirectoryIsNotAPlan)
{
    expect_reject(dir_, -EISDIR, "path", "'" + dir_ + "'");
}
