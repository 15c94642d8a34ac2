/* Plan format (firmware/src/core/plan.c): CRC, round trip, and one test per
 * rejection of the parser. */
#include <gtest/gtest.h>

#include <cerrno>
#include <cstring>
#include <string>
#include <vector>

#include "plan_fixture.h"

extern "C" {
#include "wmr/config.h"
#include "wmr/plan.h"
}

namespace {

wmr_params defaults()
{
    wmr_params p;
    wmr_config_defaults(&p);
    return p;
}

bool same_bits(const void *a, const void *b, size_t n)
{
    return std::memcmp(a, b, n) == 0;
}

} // namespace

TEST(PlanCrc, StandardCheckValue)
{
    const char *v = "123456789";
    EXPECT_EQ(wmr_crc32(0u, v, 9u), 0xCBF43926u);
    /* continuation gives the same as one pass */
    const uint32_t part = wmr_crc32(0u, v, 4u);
    EXPECT_EQ(wmr_crc32(part, v + 4, 5u), 0xCBF43926u);
    EXPECT_EQ(wmr_crc32(0u, v, 0u), 0u);
}

TEST(PlanFormat, SizesMatchLayout)
{
    EXPECT_EQ(WMR_PLAN_HEADER_BYTES, 152u);
    EXPECT_EQ(WMR_PLAN_SAMPLE_BYTES, 208u);
    EXPECT_EQ(wmr_plan_file_size(2u), 152u + 2u * 208u + 4u);
}

TEST(PlanRoundTrip, SerializeParseBitForBit)
{
    const wmr_params p = defaults();
    for (bool opt : {false, true}) {
        const test_plan tp = make_test_plan(p, 501u, opt);
        ASSERT_EQ(tp.bytes.size(), wmr_plan_file_size(501u));
        std::vector<wmr_plan_sample> storage(501u);
        wmr_plan out{};
        char err[WMR_ERR_LEN] = "x";
        ASSERT_EQ(wmr_plan_parse(tp.bytes.data(), tp.bytes.size(), &p, "rt.plan", storage.data(), storage.size(), &out,
                                 err, sizeof err),
                  0)
            << err;
        EXPECT_STREQ(err, "");
        EXPECT_EQ(out.samples, storage.data());
        EXPECT_TRUE(same_bits(&out.header, &tp.header, sizeof out.header));
        EXPECT_TRUE(same_bits(storage.data(), tp.samples.data(), 501u * sizeof(wmr_plan_sample)));
        /* and serialising the parsed plan gives the same bytes */
        std::vector<uint8_t> again(tp.bytes.size());
        ASSERT_EQ(wmr_plan_serialize(&out.header, out.samples, again.data(), again.size()),
                  static_cast<long>(again.size()));
        EXPECT_EQ(again, tp.bytes);
    }
}
