// libFuzzer target: every CANopen / CiA 402 frame decoder of hal/src/canopen_codec.c
// (wmr/canopen.h) on frames as they may come off the bus (fuzz_frames.h).
//
// Properties checked for every frame and every decoder:
//  - no crash, no undefined behaviour (ASan + UBSan in the fuzz build);
//  - on error the output is untouched (wmr/canopen.h: "On error the output is
//    left untouched"), and the code is one of the documented ones;
//  - on success the decoded value re-encodes to a frame that decodes to the
//    same value (encode o decode is a projection);
//  - error-frame classes map only to known WMR_HAL_FAULT_* bits; a statusword
//    decodes to a named state; frame_format stays inside its 32-byte buffer.
#include <cerrno>
#include <cstddef>
#include <cstdint>
#include <cstring>

#include "fuzz_frames.h"
#include "wmr/canopen.h"
#include "wmr/hal.h"

namespace {

using wmr_fuzz::kFrameRecordBytes;

constexpr std::uint32_t kKnownFaults = WMR_HAL_FAULT_DRIVE_FAULT | WMR_HAL_FAULT_EMCY | WMR_HAL_FAULT_HEARTBEAT |
                                       WMR_HAL_FAULT_TPDO_TIMEOUT | WMR_HAL_FAULT_BUS_OFF | WMR_HAL_FAULT_BUS_ERROR |
                                       WMR_HAL_FAULT_NOT_ENABLED | WMR_HAL_FAULT_IO | WMR_HAL_FAULT_NOT_FOLLOWING;

bool documented_error(int rc)
{
    return rc == -EINVAL || rc == -EMSGSIZE || rc == -EPROTO;
}

template <typename T> void fill(T *v)
{
    std::memset(static_cast<void *>(v), 0xA5, sizeof *v);
}

template <typename T> bool untouched(const T *v)
{
    T ref;
    fill(&ref);
    return std::memcmp(static_cast<const void *>(v), static_cast<const void *>(&ref), sizeof *v) == 0;
}

void check_result(int rc)
{
    WMR_FUZZ_CHECK(rc == 0 || documented_error(rc));
}

void check_frame_sane(const wmr_can_frame &g)
{
    WMR_FUZZ_CHECK(g.dlc <= 8 && g.id <= 0x7FFu);
}

void nmt(const wmr_can_frame &f)
{
    wmr_nmt_command cmd;
    std::uint8_t node;
    fill(&cmd);
    fill(&node);
    const int rc = wmr_nmt_decode(&f, &cmd, &node);
    check_result(rc);
    if (rc != 0) {
        WMR_FUZZ_CHECK(untouched(&cmd) && untouched(&node));
        return;
    }
    wmr_can_frame g;
    wmr_nmt_encode(&g, cmd, node);
    check_frame_sane(g);
    wmr_nmt_command cmd2;
    std::uint8_t node2;
    WMR_FUZZ_CHECK(wmr_nmt_decode(&g, &cmd2, &node2) == 0);
    WMR_FUZZ_CHECK(cmd2 == cmd && node2 == node);
}

void sync(const wmr_can_frame &f)
{
    const int rc = wmr_sync_decode(&f);
    check_result(rc);
    if (rc == 0) {
        wmr_can_frame g;
        wmr_sync_encode(&g);
        check_frame_sane(g);
        WMR_FUZZ_CHECK(wmr_sync_decode(&g) == 0);
    }
}

void heartbeat(const wmr_can_frame &f)
{
    std::uint8_t node;
    wmr_nmt_state state;
    fill(&node);
    fill(&state);
    const int rc = wmr_heartbeat_decode(&f, &node, &state);
    check_result(rc);
    if (rc != 0) {
        WMR_FUZZ_CHECK(untouched(&node) && untouched(&state));
        return;
    }
    WMR_FUZZ_CHECK(node >= WMR_CANOPEN_NODE_MIN && node <= WMR_CANOPEN_NODE_MAX);
    wmr_can_frame g;
    wmr_heartbeat_encode(&g, node, state);
    check_frame_sane(g);
    std::uint8_t node2;
    wmr_nmt_state state2;
    WMR_FUZZ_CHECK(wmr_heartbeat_decode(&g, &node2, &state2) == 0);
    WMR_FUZZ_CHECK(node2 == node && state2 == state);
}

void emcy(const wmr_can_frame &f)
{
    wmr_emcy e;
    fill(&e);
    const int rc = wmr_emcy_decode(&f, &e);
    check_result(rc);
    if (rc != 0) {
        WMR_FUZZ_CHECK(untouched(&e));
        return;
    }
    WMR_FUZZ_CHECK(e.node_id >= WMR_CANOPEN_NODE_MIN && e.node_id <= WMR_CANOPEN_NODE_MAX);
    wmr_can_frame g;
    wmr_emcy_encode(&g, &e);
    check_frame_sane(g);
    wmr_emcy e2;
    WMR_FUZZ_CHECK(wmr_emcy_decode(&g, &e2) == 0);
    WMR_FUZZ_CHECK(e2.node_id == e.node_id && e2.error_code == e.error_code && e2.error_register == e.error_register &&
                   std::memcmp(e2.manufacturer, e.manufacturer, sizeof e.manufacturer) == 0);
}

void sdo(const wmr_can_frame &f)
{
    wmr_sdo s;
    int to_server;
    fill(&s);
    fill(&to_server);
    const int rc = wmr_sdo_decode(&f, &s, &to_server);
    check_result(rc);
    if (rc != 0) {
        WMR_FUZZ_CHECK(untouched(&s) && untouched(&to_server));
        return;
    }
    WMR_FUZZ_CHECK(to_server == 0 || to_server == 1);
    WMR_FUZZ_CHECK(s.kind >= WMR_SDO_DOWNLOAD_REQ && s.kind <= WMR_SDO_ABORT);
    if (s.kind == WMR_SDO_DOWNLOAD_REQ || s.kind == WMR_SDO_UPLOAD_RESP) {
        // the encoder's precondition: what the decoder accepts, it can send back
        WMR_FUZZ_CHECK(s.size >= 1 && s.size <= 4);
    }
    wmr_can_frame g;
    wmr_sdo_encode(&g, &s, to_server);
    check_frame_sane(g);
    wmr_sdo s2;
    int to_server2 = -1;
    WMR_FUZZ_CHECK(wmr_sdo_decode(&g, &s2, &to_server2) == 0);
    WMR_FUZZ_CHECK(to_server2 == to_server && s2.kind == s.kind && s2.node_id == s.node_id && s2.index == s.index &&
                   s2.subindex == s.subindex && s2.size == s.size && s2.value == s.value);
}

void pdos(const wmr_can_frame &f)
{
    {
        std::uint8_t node;
        wmr_rpdo1 p;
        fill(&node);
        fill(&p);
        const int rc = wmr_rpdo1_decode(&f, &node, &p);
        check_result(rc);
        if (rc != 0) {
            WMR_FUZZ_CHECK(untouched(&node) && untouched(&p));
        } else {
            wmr_can_frame g;
            wmr_rpdo1_encode(&g, node, &p);
            check_frame_sane(g);
            std::uint8_t node2;
            wmr_rpdo1 p2;
            WMR_FUZZ_CHECK(wmr_rpdo1_decode(&g, &node2, &p2) == 0);
            WMR_FUZZ_CHECK(node2 == node && p2.controlword == p.controlword &&
                           p2.target_torque_permille == p.target_torque_permille);
        }
    }
    {
        std::uint8_t node;
        wmr_tpdo1 p;
        fill(&node);
        fill(&p);
        const int rc = wmr_tpdo1_decode(&f, &node, &p);
        check_result(rc);
        if (rc != 0) {
            WMR_FUZZ_CHECK(untouched(&node) && untouched(&p));
        } else {
            wmr_can_frame g;
            wmr_tpdo1_encode(&g, node, &p);
            check_frame_sane(g);
            std::uint8_t node2;
            wmr_tpdo1 p2;
            WMR_FUZZ_CHECK(wmr_tpdo1_decode(&g, &node2, &p2) == 0);
            WMR_FUZZ_CHECK(node2 == node && p2.statusword == p.statusword && p2.position_counts == p.position_counts);
        }
    }
    {
        std::uint8_t node;
        std::int32_t v;
        fill(&node);
        fill(&v);
        const int rc = wmr_tpdo2_decode(&f, &node, &v);
        check_result(rc);
        if (rc != 0) {
            WMR_FUZZ_CHECK(untouched(&node) && untouched(&v));
        } else {
            wmr_can_frame g;
            wmr_tpdo2_encode(&g, node, v);
            check_frame_sane(g);
            std::uint8_t node2;
            std::int32_t v2;
            WMR_FUZZ_CHECK(wmr_tpdo2_decode(&g, &node2, &v2) == 0);
            WMR_FUZZ_CHECK(node2 == node && v2 == v);
        }
    }
}

void error_frame(const wmr_can_frame &f)
{
    wmr_can_error e;
    fill(&e);
    const int rc = wmr_can_error_decode(&f, &e);
    check_result(rc);
    if (rc != 0) {
        WMR_FUZZ_CHECK(untouched(&e));
        return;
    }
    WMR_FUZZ_CHECK((e.classes & ~WMR_CAN_ERR_MASK) == 0);
    WMR_FUZZ_CHECK((wmr_can_error_faults(&e) & ~kKnownFaults) == 0);
}

void text(const wmr_can_frame &f)
{
    char buf[32 + 8];
    std::memset(buf, 0x5A, sizeof buf);
    const int n = wmr_can_frame_format(&f, buf, 32u);
    WMR_FUZZ_CHECK(n >= 0 && n < 32);
    WMR_FUZZ_CHECK(std::strlen(buf) == static_cast<std::size_t>(n));
    for (std::size_t i = 32; i < sizeof buf; ++i) {
        WMR_FUZZ_CHECK(buf[i] == 0x5A); // nothing written past the declared length
    }
}

void statusword(const wmr_can_frame &f)
{
    const std::uint16_t sw = static_cast<std::uint16_t>(f.data[0] | f.data[1] << 8u);
    const wmr_cia402_state s = wmr_cia402_decode_statusword(sw);
    WMR_FUZZ_CHECK(s >= WMR_CIA402_NOT_READY && s <= WMR_CIA402_UNKNOWN);
    WMR_FUZZ_CHECK(wmr_cia402_state_name(s) != nullptr);
}

} // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t *data, std::size_t size)
{
    for (std::size_t off = 0; off + kFrameRecordBytes <= size; off += kFrameRecordBytes) {
        const wmr_can_frame f = wmr_fuzz::frame_from(data + off);
        nmt(f);
        sync(f);
        heartbeat(f);
        emcy(f);
        sdo(f);
        pdos(f);
        error_frame(f);
        text(f);
        statusword(f);
    }
    return 0;
}
