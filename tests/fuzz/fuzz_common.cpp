// The failure path of every fuzz target: print the broken property and abort
// (libFuzzer saves the input as crash-*; the replay test fails).
#include <cstdio>
#include <cstdlib>

#include "fuzz_check.h"

namespace wmr_fuzz {
[[noreturn]] void property_failed(const char *what)
{
    std::fprintf(stderr, "fuzz property failed: %s\n", what);
    std::abort();
}
} // namespace wmr_fuzz
