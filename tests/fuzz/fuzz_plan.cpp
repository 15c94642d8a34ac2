// libFuzzer target: the plan file parser (wmr_plan_parse, wmr_plan_peek_header;
// firmware/src/core/plan.c, contract wmr/plan.h). The input is a plan file.
//
// Each input is parsed three ways: as it is; with its CRC recomputed (so that
// mutations reach the header and sample value checks behind the CRC); and that
// again against the default configuration (model hash and limits, -ESTALE).
// Properties:
//  - no crash, no undefined behaviour, no read past the input (ASan);
//  - the code is 0 or one of the documented ones; on error *out is untouched
//    and err holds a non-empty, NUL-terminated message;
//  - on success the plan fits the storage, and serialising it again gives the
//    input back byte for byte (the parser loses nothing), except length_m,
//    which the writer recomputes as (n - 1) ds_m and the parser accepts within
//    its relative tolerance (1e-9, firmware/src/core/plan.c), and so the CRC;
//  - wmr_plan_peek_header accepts every file the parser accepts, with the same header.
#include <cerrno>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <vector>

#include "fuzz_check.h"
#include "wmr/config.h"
#include "wmr/plan.h"

namespace {

constexpr std::size_t kCapacity = 4096; // samples; larger plans must give -E2BIG
wmr_plan_sample g_storage[kCapacity];
std::uint8_t g_reserialised[WMR_PLAN_HEADER_BYTES + kCapacity * WMR_PLAN_SAMPLE_BYTES + 4];

bool documented(int rc)
{
    return rc == 0 || rc == -EBADMSG || rc == -EPROTO || rc == -ENODATA || rc == -E2BIG || rc == -ESTALE ||
           rc == -EINVAL;
}

void parse_once(const std::uint8_t *buf, std::size_t len, const wmr_params *expect)
{
    wmr_plan out;
    std::memset(static_cast<void *>(&out), 0xA5, sizeof out);
    wmr_plan ref;
    std::memcpy(static_cast<void *>(&ref), static_cast<const void *>(&out), sizeof out);
    char err[WMR_ERR_LEN];
    std::memset(err, 0x5A, sizeof err);

    const int rc = wmr_plan_parse(buf, len, expect, "fuzz.plan", g_storage, kCapacity, &out, err, sizeof err);
    WMR_FUZZ_CHECK(documented(rc));
    if (rc != 0) {
        WMR_FUZZ_CHECK(std::memcmp(static_cast<const void *>(&out), static_cast<const void *>(&ref), sizeof out) == 0);
        WMR_FUZZ_CHECK(std::memchr(err, '\0', sizeof err) != nullptr);
        WMR_FUZZ_CHECK(err[0] != '\0');
        return;
    }
    const std::uint32_t n = out.header.sample_count;
    WMR_FUZZ_CHECK(n >= WMR_PLAN_MIN_SAMPLES && n <= kCapacity);
    WMR_FUZZ_CHECK(out.samples == g_storage);
    WMR_FUZZ_CHECK(wmr_plan_file_size(n) == len);

    const long written = wmr_plan_serialize(&out.header, out.samples, g_reserialised, sizeof g_reserialised);
    WMR_FUZZ_CHECK(written == static_cast<long>(len));
    constexpr std::size_t kLengthAt = 40; // offset of length_m in the file (wmr/plan.h layout)
    WMR_FUZZ_CHECK(std::memcmp(g_reserialised, buf, kLengthAt) == 0);
    WMR_FUZZ_CHECK(std::memcmp(g_reserialised + kLengthAt + 8, buf + kLengthAt + 8, len - kLengthAt - 8 - 4) == 0);
    const double exact_m = static_cast<double>(n - 1u) * out.header.ds_m;
    WMR_FUZZ_CHECK(std::fabs(out.header.length_m - exact_m) <= 1e-9 * std::fabs(exact_m));

    wmr_plan_header peek;
    WMR_FUZZ_CHECK(wmr_plan_peek_header(buf, len, "fuzz.plan", &peek, err, sizeof err) == 0);
    WMR_FUZZ_CHECK(peek.sample_count == n && peek.model_hash == out.header.model_hash &&
                   peek.flags == out.header.flags);
}

} // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t *data, std::size_t size)
{
    parse_once(data, size, nullptr);

    // The header alone, as a loader reads it before it allocates.
    wmr_plan_header h;
    char err[WMR_ERR_LEN];
    const int prc = wmr_plan_peek_header(data, size, "fuzz.plan", &h, err, sizeof err);
    WMR_FUZZ_CHECK(documented(prc) && prc != -ESTALE);

    if (size >= WMR_PLAN_HEADER_BYTES + 4u) {
        std::vector<std::uint8_t> fixed(data, data + size);
        const std::uint32_t crc = wmr_crc32(0, fixed.data(), size - 4u);
        for (unsigned i = 0; i < 4; ++i) {
            fixed[size - 4u + i] = static_cast<std::uint8_t>(crc >> (8u * i));
        }
        parse_once(fixed.data(), size, nullptr);
        static wmr_params defaults;
        static bool have_defaults = false;
        if (!have_defaults) {
            wmr_config_defaults(&defaults);
            have_defaults = true;
        }
        parse_once(fixed.data(), size, &defaults);
    }
    return 0;
}
