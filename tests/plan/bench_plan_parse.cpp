/* Benchmark (not a CTest test): validate-and-decode throughput of
 * wmr_plan_parse on a 200,000-sample plan (35 MB), 5 runs, best run reported.
 * Prints figures only; the key figure (ns per sample) is the last line.
 * Run: build/<dir>/tests/plan/bench_plan_parse */
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <vector>

#include "plan_fixture.h"

int main()
{
    wmr_params p;
    wmr_config_defaults(&p);
    const uint32_t n = 200000u;
    const test_plan tp = make_test_plan(p, n, true);
    if (tp.bytes.empty()) {
        std::fprintf(stderr, "serialise failed\n");
        return 1;
    }
    std::vector<wmr_plan_sample> storage(n);
    double best_s = 1e9;
    double crc_best_s = 1e9;
    for (int run = 0; run < 5; ++run) {
        wmr_plan out{};
        char err[WMR_ERR_LEN];
        const auto t0 = std::chrono::steady_clock::now();
        const int rc =
            wmr_plan_parse(tp.bytes.data(), tp.bytes.size(), &p, "bench", storage.data(), n, &out, err, sizeof err);
        const auto t1 = std::chrono::steady_clock::now();
        if (rc != 0) {
            std::fprintf(stderr, "%s\n", err);
            return 1;
        }
        volatile uint32_t sink = wmr_crc32(0u, tp.bytes.data(), tp.bytes.size());
        (void)sink;
        const auto t2 = std::chrono::steady_clock::now();
        best_s = std::min(best_s, std::chrono::duration<double>(t1 - t0).count());
        crc_best_s = std::min(crc_best_s, std::chrono::duration<double>(t2 - t1).count());
    }
    const double mb = static_cast<double>(tp.bytes.size()) / 1e6;
    std::printf("plan: %u samples, %.1f MB\n", n, mb);
    std::printf("crc32 alone: %.1f MB/s\n", mb / crc_best_s);
    std::printf("parse (CRC + every check + decode): %.3f ms, %.1f MB/s\n", best_s * 1e3, mb / best_s);
    std::printf("parse: %.1f ns per sample\n", best_s * 1e9 / n);
    return 0;
}
