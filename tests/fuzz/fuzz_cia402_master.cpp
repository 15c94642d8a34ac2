// libFuzzer target: the CiA 402 master (hal/src/cia402_master.c, contract
// wmr/cia402_master.h) driven by whatever the bus delivers - the receive side
// of the CAN HAL, which decodes every frame from the drives.
//
// Input: records of 1 op byte + one frame record (fuzz_frames.h). The op's low
// 3 bits choose the call, its high 5 bits advance the clock by 0..31 ms:
//   0, 1  on_frame(the frame)
//   2     a healthy drive's answer to the master (boot-up after an NMT
//         reset, the reply to its last SDO request; see drive_answer), so
//         that inputs get past the boot into the cyclic phases
//   3     poll()
//   4     sync()
//   5     collect()
//   6     command() with torques from the record's bytes 0..3 and 5..8 as two
//         floats (any bit pattern: NaN, inf, huge) and quick_stop from byte 4
//   7     request_stop()
// Properties:
//  - no crash, no undefined behaviour;
//  - every frame the master sends is a valid classical frame (id <= 0x7FF,
//    dlc <= 8) addressed to a configured node (or NMT broadcast / SYNC), or
//    its own heartbeat (0x700 + master_node_id, state 0x05);
//  - a non-zero target torque is only ever sent in phase OPERATIONAL (faults,
//    quick stop, enabling and stopping send zero torque);
//  - phase stays a known enum value; error_text stays NUL-terminated;
//  - collect() reports only the two drives and known fault bits.
#include <cerrno>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>

#include "fuzz_frames.h"
#include "wmr/canopen.h"
#include "wmr/cia402_master.h"
#include "wmr/config.h"
#include "wmr/hal.h"

namespace {

constexpr std::uint32_t kKnownFaults = WMR_HAL_FAULT_DRIVE_FAULT | WMR_HAL_FAULT_EMCY | WMR_HAL_FAULT_HEARTBEAT |
                                       WMR_HAL_FAULT_TPDO_TIMEOUT | WMR_HAL_FAULT_BUS_OFF | WMR_HAL_FAULT_BUS_ERROR |
                                       WMR_HAL_FAULT_NOT_ENABLED | WMR_HAL_FAULT_IO | WMR_HAL_FAULT_NOT_FOLLOWING;

struct Bus {
    const wmr_cia402_master *master = nullptr;
    wmr_params params{};
    wmr_can_frame last_sdo[WMR_WHEELS]{}; // the master's last SDO request to each drive
    bool have_sdo[WMR_WHEELS]{};
    bool reset_sent = false; // an NMT reset went out
};
Bus g_bus;

int drive_index(std::uint32_t node)
{
    for (int i = 0; i < static_cast<int>(WMR_WHEELS); ++i) {
        if (node == g_bus.params.drive.node_id[i]) {
            return i;
        }
    }
    return -1;
}

int on_send(void *ctx, const wmr_can_frame *f)
{
    Bus *bus = static_cast<Bus *>(ctx);
    WMR_FUZZ_CHECK(f->dlc <= 8 && f->id <= 0x7FFu);
    const std::uint32_t fn = f->id & 0x780u;
    const std::uint32_t node = f->id & 0x7Fu;
    if (f->id == WMR_COB_NMT) {
        WMR_FUZZ_CHECK(f->dlc == 2 && (f->data[1] == 0 || drive_index(f->data[1]) >= 0));
        if (f->data[0] == WMR_NMT_RESET_COMMUNICATION || f->data[0] == WMR_NMT_RESET_NODE) {
            bus->reset_sent = true;
        }
        return 0;
    }
    if (f->id == WMR_COB_SYNC) {
        WMR_FUZZ_CHECK(f->dlc <= 1);
        return 0;
    }
    if (fn == WMR_COB_HEARTBEAT) {
        WMR_FUZZ_CHECK(node == bus->params.drive.master_node_id && f->dlc == 1 &&
                       f->data[0] == WMR_NMT_STATE_OPERATIONAL);
        return 0;
    }
    const int i = drive_index(node);
    WMR_FUZZ_CHECK(i >= 0);
    WMR_FUZZ_CHECK(fn == WMR_COB_RPDO1 || fn == WMR_COB_SDO_RX);
    if (fn == WMR_COB_RPDO1) {
        std::uint8_t n;
        wmr_rpdo1 p;
        WMR_FUZZ_CHECK(wmr_rpdo1_decode(f, &n, &p) == 0);
        if (p.target_torque_permille != 0) {
            WMR_FUZZ_CHECK(bus->master->phase == WMR_MASTER_OPERATIONAL);
        }
    } else {
        bus->last_sdo[i] = *f;
        bus->have_sdo[i] = true;
    }
    return 0;
}

// What a healthy drive (rec[0] bit 0: which one) answers to the master: its
// boot-up after an NMT reset (rec[0] bit 1), else the reply to its last SDO
// request. Uploads answer the value the master expects (device type 402,
// rated torque of the configuration, the watchdog objects, mode, periods and
// heartbeat time as written) unless rec[1] bit 0 asks for the
// record's own bytes.
bool drive_answer(const std::uint8_t *rec, wmr_can_frame *out)
{
    const unsigned i = rec[0] & 1u;
    const std::uint8_t node = g_bus.params.drive.node_id[i];
    if (g_bus.reset_sent && (rec[0] & 2u) != 0) {
        wmr_heartbeat_encode(out, node, WMR_NMT_STATE_BOOTUP);
        return true;
    }
    wmr_sdo s;
    int to_server = 0;
    if (!g_bus.have_sdo[i] || wmr_sdo_decode(&g_bus.last_sdo[i], &s, &to_server) != 0 || to_server != 1) {
        return false;
    }
    wmr_sdo r = s;
    if (s.kind == WMR_SDO_DOWNLOAD_REQ) {
        r.kind = WMR_SDO_DOWNLOAD_RESP;
        r.size = 0;
        r.value = 0;
    } else if (s.kind == WMR_SDO_UPLOAD_REQ) {
        r.kind = WMR_SDO_UPLOAD_RESP;
        r.size = 4;
        if ((rec[1] & 1u) != 0) {
            r.size = static_cast<std::uint8_t>(1u + (rec[4] & 3u));
            std::memcpy(&r.value, rec + 5, sizeof r.value);
        } else if (s.index == 0x1000) {
            r.value = 0x00020192u; // CiA 402 servo drive
        } else if (s.index == 0x6076) {
            r.value = 10000u; // 10 N m: in range of the default [robot] torque limits
        } else if (s.index == 0x6072) {
            r.value = 3000u; // max torque, per mille: 30 N m, the default [robot] tau_max_nm
        } else if (s.index == 0x1016) {
            r.value = (static_cast<std::uint32_t>(g_bus.params.drive.master_node_id) << 16) |
                      g_bus.params.drive.master_heartbeat_timeout_ms;
        } else if (s.index == 0x6007) {
            r.value = static_cast<std::uint32_t>(g_bus.params.drive.abort_connection[i]);
        } else if (s.index == 0x6061) {
            r.value = static_cast<std::uint32_t>(g_bus.params.drive.mode); // the mode it was told
        } else if (s.index == 0x60C2) {
            r.value = s.subindex == 1 ? g_bus.master->ip_period_value
                                      : static_cast<std::uint8_t>(g_bus.master->ip_period_index);
        } else if (s.index == 0x1006) {
            r.value = g_bus.master->period_us;
        } else if (s.index == 0x1017) {
            r.value = g_bus.params.drive.heartbeat_ms; // the reboot check: no reset
        } else {
            r.value = 0;
        }
    } else {
        return false;
    }
    wmr_sdo_encode(out, &r, 0);
    return true;
}

void check_master(const wmr_cia402_master &m)
{
    WMR_FUZZ_CHECK(m.phase >= WMR_MASTER_INIT && m.phase <= WMR_MASTER_FAILED);
    WMR_FUZZ_CHECK(std::memchr(m.error_text, '\0', sizeof m.error_text) != nullptr);
    WMR_FUZZ_CHECK((m.fault_flags & ~kKnownFaults) == 0);
}

} // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t *data, std::size_t size)
{
    static wmr_cia402_master m;
    g_bus = Bus{};
    g_bus.master = &m;
    wmr_config_defaults(&g_bus.params);
    char err[WMR_ERR_LEN];
    WMR_FUZZ_CHECK(wmr_cia402_master_init(&m, &g_bus.params, on_send, &g_bus, err, sizeof err) == 0);
    std::int64_t now_ns = 0;
    WMR_FUZZ_CHECK(wmr_cia402_master_boot(&m, now_ns) == 0);

    constexpr std::size_t kRecord = 1 + wmr_fuzz::kFrameRecordBytes;
    for (std::size_t off = 0; off + kRecord <= size; off += kRecord) {
        const std::uint8_t op = data[off];
        const std::uint8_t *rec = data + off + 1;
        now_ns += static_cast<std::int64_t>(op >> 3u) * 1000000;
        switch (op & 7u) {
        case 0:
        case 1: {
            const wmr_can_frame f = wmr_fuzz::frame_from(rec);
            wmr_cia402_master_on_frame(&m, &f, now_ns, static_cast<std::uint64_t>(now_ns));
            break;
        }
        case 2: {
            wmr_can_frame f;
            if (drive_answer(rec, &f)) {
                wmr_cia402_master_on_frame(&m, &f, now_ns, static_cast<std::uint64_t>(now_ns));
            }
            break;
        }
        case 3: (void)wmr_cia402_master_poll(&m, now_ns); break;
        case 4: (void)wmr_cia402_master_sync(&m, now_ns); break;
        case 5: {
            wmr_hal_feedback fb;
            std::memset(&fb, 0, sizeof fb);
            wmr_cia402_master_collect(&m, now_ns, &fb);
            WMR_FUZZ_CHECK(fb.fresh_mask <= 3u && fb.fault_drive_mask <= 3u);
            WMR_FUZZ_CHECK((fb.fault_flags & ~kKnownFaults) == 0);
            break;
        }
        case 6: {
            wmr_hal_command cmd;
            float t0;
            float t1;
            std::memcpy(&t0, rec, sizeof t0);
            std::memcpy(&t1, rec + 5, sizeof t1);
            cmd.torque_nm[0] = static_cast<double>(t0);
            cmd.torque_nm[1] = static_cast<double>(t1);
            cmd.quick_stop = static_cast<std::uint8_t>(rec[4] & 1u);
            const int rc = wmr_cia402_master_command(&m, &cmd, now_ns);
            WMR_FUZZ_CHECK(rc == 0 || rc == -EINVAL || rc == -EAGAIN);
            break;
        }
        default: wmr_cia402_master_request_stop(&m, now_ns); break;
        }
        check_master(m);
    }
    if (std::getenv("WMR_FUZZ_TRACE") != nullptr) { // how far an input gets (seeds: tools/run-fuzz)
        std::fprintf(stderr, "master: phase %s, %llu cycles, %llu frames sent, error \"%s\"\n",
                     wmr_master_phase_name(m.phase), static_cast<unsigned long long>(m.cycles),
                     static_cast<unsigned long long>(m.tx_frames), m.error_text);
    }
    return 0;
}
