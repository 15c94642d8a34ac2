/* Seeds for random tests: WMR_TEST_SEED in the environment overrides the
 * default; the seed in use is printed so that a failure can be repeated. */
#ifndef WMR_TEST_SEED_H
#define WMR_TEST_SEED_H

#include <cstdint>
#include <cstdio>
#include <cstdlib>

inline uint64_t wmr_test_seed(uint64_t fallback)
{
    const char *env = std::getenv("WMR_TEST_SEED");
    const uint64_t seed = (env != nullptr) ? std::strtoull(env, nullptr, 0) : fallback;
    std::printf("random seed: %llu (set WMR_TEST_SEED to repeat)\n", static_cast<unsigned long long>(seed));
    return seed;
}

#endif
