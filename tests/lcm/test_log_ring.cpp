// The SPSC ring of cycle records (firmware/src/log/include/wmr/log_ring.h).
#include <gtest/gtest.h>

#include <cerrno>
#include <cstring>
#include <memory>
#include <random>
#include <thread>
#include <vector>

#include "wmr/log_ring.h"
#include "wmr_test_seed.h"

namespace {

wmr_log_record make(uint64_t n)
{
    wmr_log_record r;
    std::memset(&r, 0, sizeof r);
    r.out.cycle = n;
    r.out.est_pose_f[0] = static_cast<double>(n) * 0.5;
    r.sample_utime = static_cast<int64_t>(n) * 1000;
    return r;
}

struct RingDeleter {
    void operator()(wmr_log_ring *r) const { wmr_log_ring_destroy(r); }
};

} // namespace

TEST(LogRing, RejectsBadCapacityAndLeavesOutUntouched)
{
    wmr_log_ring *const sentinel = reinterpret_cast<wmr_log_ring *>(0x1);
    for (uint32_t cap : {0u, 1u, 3u, 1000u, WMR_LOG_RING_MAX_CAPACITY * 2u}) {
        wmr_log_ring *r = sentinel;
        EXPECT_EQ(wmr_log_ring_create(&r, cap), -EINVAL) << "capacity " << cap;
        EXPECT_EQ(r, sentinel);
    }
    EXPECT_EQ(wmr_log_ring_create(nullptr, 8u), -EINVAL);
}

TEST(LogRing, FifoDropsWhenFullAndCounts)
{
    wmr_log_ring *raw = nullptr;
    ASSERT_EQ(wmr_log_ring_create(&raw, 8u), 0);
    std::unique_ptr<wmr_log_ring, RingDeleter> ring(raw);
    wmr_log_record out;
    EXPECT_EQ(wmr_log_ring_pop(raw, &out), 0) << "empty ring pops nothing";
    for (uint64_t i = 0; i < 8; ++i) {
        const wmr_log_record r = make(i);
        ASSERT_EQ(wmr_log_ring_push(raw, &r), 0) << i;
    }
    for (uint64_t i = 8; i < 13; ++i) {
        const wmr_log_record r = make(i);
        EXPECT_EQ(wmr_log_ring_push(raw, &r), -ENOBUFS) << i;
    }
    wmr_log_ring_counters c;
    wmr_log_ring_get_counters(raw, &c);
    EXPECT_EQ(c.pushed, 8u);
    EXPECT_EQ(c.dropped, 5u);
    EXPECT_EQ(c.high_water, 8u);
    EXPECT_EQ(c.capacity, 8u);
    for (uint64_t i = 0; i < 3; ++i) {
        ASSERT_EQ(wmr_log_ring_pop(raw, &out), 1);
        EXPECT_EQ(out.out.cycle, i);
        EXPECT_EQ(out.sample_utime, static_cast<int64_t>(i) * 1000);
    }
    // room again: the newest records go in after the kept ones
    for (uint64_t i = 100; i < 103; ++i) {
        const wmr_log_record r = make(i);
        ASSERT_EQ(wmr_log_ring_push(raw, &r), 0);
    }
    std::vector<uint64_t> rest;
    while (wmr_log_ring_pop(raw, &out) == 1) {
        rest.push_back(out.out.cycle);
    }
    EXPECT_EQ(rest, (std::vector<uint64_t>{3, 4, 5, 6, 7, 100, 101, 102}));
    wmr_log_ring_get_counters(raw, &c);
    EXPECT_EQ(c.pushed, 11u);
    EXPECT_EQ(c.popped, 11u);
    EXPECT_EQ(c.dropped, 5u);
}

// Two threads: every record arrives once, in order, intact; pushed + dropped
// is what the producer offered.
TEST(LogRing, ConcurrentProducerConsumerKeepsOrder)
{
    const uint64_t seed = wmr_test_seed(0x6c6f6772696e67ull);
    std::mt19937_64 rng(seed);
    wmr_log_ring *raw = nullptr;
    ASSERT_EQ(wmr_log_ring_create(&raw, 64u), 0);
    std::unique_ptr<wmr_log_ring, RingDeleter> ring(raw);
    const uint64_t n = 200000;
    std::vector<unsigned> pauses(n);
    for (auto &p : pauses) {
        p = (rng() % 64u == 0u) ? static_cast<unsigned>(rng() % 2000u) : 0u;
    }
    uint64_t refused = 0;
    std::thread producer([&] {
        for (uint64_t i = 0; i < n; ++i) {
            const wmr_log_record r = make(i);
            if (wmr_log_ring_push(raw, &r) != 0) {
                ++refused;
            }
            for (volatile unsigned k = 0; k < pauses[i]; ++k) {
            }
        }
    });
    std::vector<uint64_t> got;
    got.reserve(n);
    bool intact = true;
    wmr_log_record out;
    std::mt19937_64 crng(seed ^ 1u);
    for (;;) {
        if (wmr_log_ring_pop(raw, &out) == 1) {
            got.push_back(out.out.cycle);
            const wmr_log_record want = make(out.out.cycle);
            intact = intact && (out.sample_utime == want.sample_utime) &&
                     std::memcmp(&out.out.est_pose_f[0], &want.out.est_pose_f[0], sizeof(double)) == 0;
            if (crng() % 128u == 0u) {
                std::this_thread::yield();
            }
        } else {
            wmr_log_ring_counters c;
            wmr_log_ring_get_counters(raw, &c);
            if (c.pushed + c.dropped == n && c.popped == c.pushed) {
                break;
            }
            std::this_thread::yield();
        }
    }
    producer.join();
    EXPECT_TRUE(intact) << "a record was torn";
    wmr_log_ring_counters c;
    wmr_log_ring_get_counters(raw, &c);
    EXPECT_EQ(c.dropped, refused);
    EXPECT_EQ(got.size(), n - refused);
    for (size_t i = 1; i < got.size(); ++i) {
        ASSERT_LT(got[i - 1], got[i]) << "order broken at " << i;
    }
    std::printf("ring: %zu records through, %llu dropped, high water %llu of %u\n", got.size(),
                static_cast<unsigned long long>(refused), static_cast<unsigned long long>(c.high_water), c.capacity);
}
