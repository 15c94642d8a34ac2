// The property check of every fuzz target: a property that does not hold
// prints itself and aborts (libFuzzer saves the input as crash-*; the corpus
// replay test fails).
#ifndef WMR_FUZZ_CHECK_H
#define WMR_FUZZ_CHECK_H

namespace wmr_fuzz {

// Stops the process (the fuzzer reports it as a crash with the input) when a
// property of the decoder does not hold.
[[noreturn]] void property_failed(const char *what);

#define WMR_FUZZ_CHECK(cond)                                                                                           \
    do {                                                                                                               \
        if (!(cond)) {                                                                                                 \
            ::wmr_fuzz::property_failed(__FILE__ ": " #cond);                                                          \
        }                                                                                                              \
    } while (0)

} // namespace wmr_fuzz

#endif
