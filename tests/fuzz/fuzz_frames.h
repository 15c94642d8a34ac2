// Input format shared by the CAN fuzz targets: the input is cut into fixed
// records, each a classical CAN frame as it may come off the bus (id u32
// little-endian, dlc byte - any value, the decoders must reject > 8 -, 8 data
// bytes). A trailing partial record is ignored.
#ifndef WMR_FUZZ_FRAMES_H
#define WMR_FUZZ_FRAMES_H

#include <cstddef>
#include <cstdint>
#include <cstring>

#include "fuzz_check.h"
#include "wmr/canopen.h"

namespace wmr_fuzz {

constexpr std::size_t kFrameRecordBytes = 13;

inline wmr_can_frame frame_from(const std::uint8_t *rec)
{
    wmr_can_frame f;
    std::memset(&f, 0, sizeof f);
    f.id = static_cast<std::uint32_t>(rec[0]) | static_cast<std::uint32_t>(rec[1]) << 8u |
           static_cast<std::uint32_t>(rec[2]) << 16u | static_cast<std::uint32_t>(rec[3]) << 24u;
    f.dlc = rec[4];
    std::memcpy(f.data, rec + 5, 8);
    return f;
}

inline void frame_to(const wmr_can_frame &f, std::uint8_t *rec)
{
    for (unsigned i = 0; i < 4; ++i) {
        rec[i] = static_cast<std::uint8_t>(f.id >> (8u * i));
    }
    rec[4] = f.dlc;
    std::memcpy(rec + 5, f.data, 8);
}

} // namespace wmr_fuzz

#endif
