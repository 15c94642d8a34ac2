// libFuzzer target: the configuration parser (wmr_config_parse,
// firmware/src/io/config.c over inih; contract wmr/config.h). The input is
// INI text (a NUL is appended; embedded NULs end the text early, as in C).
//
// Properties:
//  - no crash, no undefined behaviour, no read past the text (ASan);
//  - 0 or -EINVAL; on error *out is untouched and err holds a non-empty,
//    NUL-terminated message;
//  - on success the result passes wmr_config_validate, and
//    wmr_config_format -> wmr_config_parse gives the same text again
//    (a bit-exact round trip of every value the parser accepted).
#include <cerrno>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <string>

#include "fuzz_check.h"
#include "wmr/config.h"

namespace {
char g_text1[1 << 16];
char g_text2[1 << 16];
} // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t *data, std::size_t size)
{
    const std::string text(reinterpret_cast<const char *>(data), size);

    wmr_params out;
    std::memset(static_cast<void *>(&out), 0xA5, sizeof out);
    wmr_params ref;
    std::memcpy(static_cast<void *>(&ref), static_cast<const void *>(&out), sizeof out);
    char err[WMR_ERR_LEN];
    std::memset(err, 0x5A, sizeof err);

    const int rc = wmr_config_parse(text.c_str(), "fuzz.ini", &out, err, sizeof err);
    WMR_FUZZ_CHECK(rc == 0 || rc == -EINVAL);
    if (rc != 0) {
        WMR_FUZZ_CHECK(std::memcmp(static_cast<const void *>(&out), static_cast<const void *>(&ref), sizeof out) == 0);
        WMR_FUZZ_CHECK(std::memchr(err, '\0', sizeof err) != nullptr);
        WMR_FUZZ_CHECK(err[0] != '\0');
        return 0;
    }
    WMR_FUZZ_CHECK(wmr_config_validate(&out, "fuzz.ini", err, sizeof err) == 0);

    const int n1 = wmr_config_format(&out, g_text1, sizeof g_text1);
    WMR_FUZZ_CHECK(n1 > 0);
    wmr_params again;
    WMR_FUZZ_CHECK(wmr_config_parse(g_text1, "formatted.ini", &again, err, sizeof err) == 0);
    const int n2 = wmr_config_format(&again, g_text2, sizeof g_text2);
    WMR_FUZZ_CHECK(n2 == n1 && std::memcmp(g_text1, g_text2, static_cast<std::size_t>(n1)) == 0);
    return 0;
}
