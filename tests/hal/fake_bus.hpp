// In-process CAN bus with two minimal CiA 402 drives, for the master's tests.
// The master's frames are recorded (sent()), every frame on the bus is logged
// in candump -l format (log_text()), and the drives' replies are queued until
// the test delivers them (pump()), so that the master never re-enters itself.
// Faults are injected by flags: mute a drive's heartbeat, drop its TPDOs, raise
// EMCY + Fault.
#ifndef WMR_TESTS_HAL_FAKE_BUS_HPP
#define WMR_TESTS_HAL_FAKE_BUS_HPP

#include <cerrno>
#include <cstdint>
#include <cstdio>
#include <deque>
#include <map>
#include <string>
#include <vector>

extern "C" {
#include "wmr/canopen.h"
#include "wmr/cia402_master.h"
}

namespace wmr_test {

inline std::string frame_text(const wmr_can_frame &f)
{
    char buf[40];
    wmr_can_frame_format(&f, buf, sizeof buf);
    return buf;
}

// A CiA 402 drive reduced to what the master uses.
struct MiniDrive {
    uint8_t node = 0;
    bool booted = false;
    bool operational = false;   // NMT
    uint16_t state_sw = 0x0240; // statusword: Switch on disabled, remote
    uint16_t pending_cw = 0;
    bool cw_pending = false;
    uint16_t last_cw = 0;
    int16_t torque_permille = 0;
    int32_t position = 0;
    int32_t velocity = 0;
    uint32_t rated_mnm = 10000;
    uint32_t device_type = 0x00020192u;
    int64_t next_hb_ns = 0;
    uint16_t hb_ms = 0;
    // fault injection
    bool mute_heartbeat = false;
    int drop_tpdo_cycles = 0;
    uint32_t abort_index = 0; // answer an SDO on this index with an abort
    int abort_subindex = -1;  //   only on this subindex of it (>= 0), 0x06090011 "subindex does not exist"
    // the watchdog objects: what the master wrote, and what a read-back answers
    uint32_t consumer_1016 = 0; // 0x1016:01
    uint16_t abort_6007 = 1;    // 0x6007 (CiA 402 default: fault)
    uint32_t readback_xor = 0;  // read-backs of 0x1016/0x6007 answer the value XOR this (a drive that does not keep it)
    int32_t readback_6007 = -1; // >= 0: a read-back of 0x6007 answers this
    // what the master checks the drive does (docs/can.md, "Boot")
    int8_t mode = 0;               // 0x6060 written
    int mode_display = -1000;      // != -1000: 0x6061 reads this instead of the mode
    uint8_t ip_value = 0;          // 0x60C2:01
    uint8_t ip_index = 0;          // 0x60C2:02
    uint32_t cycle_us = 0;         // 0x1006
    bool follows = true;           // CST: statusword bit 12 in Operation enabled
    unsigned reboot_after_sdo = 0; // > 0: reset and send boot-up after this many SDO replies since the last boot-up
    unsigned reboots_left = 0;     //   this many times
    unsigned sdo_replies = 0;      // since the last boot-up
    std::vector<wmr_can_frame> after_sdo_emcy; // sent after the SDO reply numbered by emcy_after_sdo
    unsigned emcy_after_sdo = 0;
    int64_t readback_1006 = -1;        // >= 0: a read-back of 0x1006 answers this
    bool bootup_until_started = false; // heartbeats say 0x00 until NMT start (python-canopen's LocalNode)
    bool heartbeat_before_ack = false; // the first heartbeat goes out before the reply to the write of 0x1017
    // the drive description (docs/can.md, "Drive description")
    uint16_t max_torque_pm = 3000;               // 0x6072, per mille of 0x6076
    bool fixed_mapping = false;                  // 0x1600/0x1A00/0x1A01 read-only (set_fixed_mapping)
    std::map<uint32_t, uint32_t> od;             // other objects, key index << 8 | sub: written, read back
    std::map<uint32_t, uint32_t> readback_wrong; // a read of key answers this, whatever was written

    static uint32_t key(uint16_t index, uint8_t sub) { return (static_cast<uint32_t>(index) << 8) | sub; }

    // the drive's own PDO mapping, as the loop needs it; a test may change od after
    void set_fixed_mapping()
    {
        fixed_mapping = true;
        od[key(0x1600, 0)] = 2;
        od[key(0x1600, 1)] = 0x60400010u;
        od[key(0x1600, 2)] = 0x60710010u;
        od[key(0x1A00, 0)] = 2;
        od[key(0x1A00, 1)] = 0x60410010u;
        od[key(0x1A00, 2)] = 0x60640020u;
        od[key(0x1A01, 0)] = 1;
        od[key(0x1A01, 1)] = 0x606C0020u;
    }

    // the statusword the drive reports: bit 12 set in CST Operation enabled while it follows
    uint16_t statusword() const
    {
        const bool enabled = wmr_cia402_decode_statusword(state_sw) == WMR_CIA402_OPERATION_ENABLED;
        return static_cast<uint16_t>(state_sw | ((enabled && mode == 10 && follows) ? 0x1000u : 0u));
    }

    // a reset: communication objects and the drive's configuration back to defaults
    void reset_objects()
    {
        booted = true;
        operational = false;
        state_sw = 0x0240;
        consumer_1016 = 0;
        hb_ms = 0;
        mode = 0;
        ip_value = 0;
        ip_index = 0;
        cycle_us = 0;
        sdo_replies = 0;
    }

    static const char *name(uint16_t sw) { return wmr_cia402_state_name(wmr_cia402_decode_statusword(sw)); }

    // CiA 402 device control, applied at SYNC like a synchronous RPDO.
    void apply_controlword(uint16_t cw)
    {
        const wmr_cia402_state s = wmr_cia402_decode_statusword(state_sw);
        const bool reset_edge = (cw & 0x80u) && !(last_cw & 0x80u);
        last_cw = cw;
        if (s == WMR_CIA402_FAULT) {
            if (reset_edge) {
                state_sw = 0x0240;
            }
            return;
        }
        if ((cw & 0x02u) == 0) { // disable voltage
            state_sw = 0x0240;
            return;
        }
        if ((cw & 0x04u) == 0) { // quick stop
            state_sw = (s == WMR_CIA402_OPERATION_ENABLED || s == WMR_CIA402_QUICK_STOP_ACTIVE) ? 0x0217 : 0x0240;
            return;
        }
        switch (cw & 0x0Fu) {
        case 0x06u:
            if (s == WMR_CIA402_SWITCH_ON_DISABLED || s == WMR_CIA402_SWITCHED_ON ||
                s == WMR_CIA402_OPERATION_ENABLED || s == WMR_CIA402_READY_TO_SWITCH_ON) {
                state_sw = 0x0221;
            }
            break;
        case 0x07u:
            if (s == WMR_CIA402_READY_TO_SWITCH_ON || s == WMR_CIA402_OPERATION_ENABLED ||
                s == WMR_CIA402_SWITCHED_ON) {
                state_sw = 0x0223;
            }
            break;
        case 0x0Fu:
            if (s == WMR_CIA402_SWITCHED_ON || s == WMR_CIA402_OPERATION_ENABLED || s == WMR_CIA402_QUICK_STOP_ACTIVE) {
                state_sw = 0x0237;
            }
            break;
        default: break;
        }
    }
};

class FakeBus {
public:
    int64_t now_ns = 0;
    std::vector<wmr_can_frame> master_tx; // what the master sent, in order (its heartbeats apart:)
    std::vector<int64_t> master_hb_ns;    // when the master sent its heartbeat 0x77F (id checked: hb_bad)
    int hb_bad = 0;                       // heartbeats with another id or state than 0x77F / 0x05
    std::deque<wmr_can_frame> to_master;  // drives' frames not yet delivered
    std::vector<std::string> log;         // candump -l lines, both directions
    MiniDrive drive[2];
    int send_error = 0;   // returned by the next sends when != 0
    int enobufs_left = 0; // this many sends fail with -ENOBUFS

    FakeBus(uint8_t node0 = 1, uint8_t node1 = 2)
    {
        drive[0].node = node0;
        drive[1].node = node1;
    }

    static int send_cb(void *ctx, const wmr_can_frame *f) { return static_cast<FakeBus *>(ctx)->on_master_frame(*f); }

    void log_frame(const wmr_can_frame &f)
    {
        char line[96];
        std::snprintf(line, sizeof line, "(%lld.%06lld) vcan0 %s", static_cast<long long>(now_ns / 1000000000LL),
                      static_cast<long long>((now_ns % 1000000000LL) / 1000LL), frame_text(f).c_str());
        log.emplace_back(line);
    }

    void emit(const wmr_can_frame &f)
    {
        log_frame(f);
        to_master.push_back(f);
    }

    MiniDrive *drive_of(uint8_t node)
    {
        for (auto &d : drive) {
            if (d.node == node) {
                return &d;
            }
        }
        return nullptr;
    }

    int on_master_frame(const wmr_can_frame &f)
    {
        if (enobufs_left > 0) {
            --enobufs_left;
            return -ENOBUFS;
        }
        if (send_error != 0) {
            return send_error;
        }
        log_frame(f);
        if (f.id >= WMR_COB_HEARTBEAT && f.id <= WMR_COB_HEARTBEAT + WMR_CANOPEN_NODE_MAX) {
            master_hb_ns.push_back(now_ns);
            hb_bad += (f.id == WMR_COB_HEARTBEAT + 127u && f.dlc == 1 && f.data[0] == 0x05) ? 0 : 1;
            return 0;
        }
        master_tx.push_back(f);
        wmr_nmt_command cmd;
        uint8_t node = 0;
        wmr_sdo sdo;
        int to_server = 0;
        wmr_rpdo1 rp;
        if (wmr_nmt_decode(&f, &cmd, &node) == 0) {
            for (auto &d : drive) {
                if (node != 0 && node != d.node) {
                    continue;
                }
                if (cmd == WMR_NMT_RESET_COMMUNICATION || cmd == WMR_NMT_RESET_NODE) {
                    d.reset_objects();
                    wmr_can_frame b;
                    wmr_heartbeat_encode(&b, d.node, WMR_NMT_STATE_BOOTUP);
                    emit(b);
                } else if (cmd == WMR_NMT_START) {
                    d.operational = true;
                } else {
                    d.operational = false;
                }
            }
        } else if (wmr_sync_decode(&f) == 0) {
            for (auto &d : drive) {
                if (!d.operational) {
                    continue;
                }
                if (d.cw_pending) {
                    d.apply_controlword(d.pending_cw);
                    d.cw_pending = false;
                }
                if (wmr_cia402_decode_statusword(d.state_sw) == WMR_CIA402_OPERATION_ENABLED) {
                    d.velocity = d.torque_permille * 10;
                    d.position += d.velocity / 1000;
                }
                if (d.drop_tpdo_cycles > 0) {
                    --d.drop_tpdo_cycles;
                    continue;
                }
                wmr_can_frame t;
                wmr_tpdo1 p{d.statusword(), d.position};
                wmr_tpdo1_encode(&t, d.node, &p);
                emit(t);
                wmr_tpdo2_encode(&t, d.node, d.velocity);
                emit(t);
            }
        } else if (wmr_sdo_decode(&f, &sdo, &to_server) == 0 && to_server) {
            MiniDrive *d = drive_of(sdo.node_id);
            if (d == nullptr) {
                return 0;
            }
            wmr_sdo r = sdo;
            const bool mapping = sdo.index == 0x1600 || sdo.index == 0x1A00 || sdo.index == 0x1A01;
            const bool abort_here =
                sdo.index == d->abort_index && (d->abort_subindex < 0 || sdo.subindex == d->abort_subindex);
            if (abort_here) {
                r.kind = WMR_SDO_ABORT;
                r.value = d->abort_subindex < 0 ? WMR_SDO_ABORT_NO_OBJECT : 0x06090011u;
            } else if (sdo.kind == WMR_SDO_DOWNLOAD_REQ && mapping && d->fixed_mapping) {
                r.kind = WMR_SDO_ABORT;
                r.value = WMR_SDO_ABORT_READ_ONLY;
            } else if (sdo.kind == WMR_SDO_DOWNLOAD_REQ) {
                r.kind = WMR_SDO_DOWNLOAD_RESP;
                if (sdo.index == 0x1017) {
                    d->hb_ms = static_cast<uint16_t>(sdo.value);
                    d->next_hb_ns = now_ns + static_cast<int64_t>(d->hb_ms) * 1000000LL;
                    if (d->heartbeat_before_ack && d->hb_ms != 0) {
                        wmr_can_frame h;
                        wmr_heartbeat_encode(
                            &h, d->node, d->bootup_until_started ? WMR_NMT_STATE_BOOTUP : WMR_NMT_STATE_PREOPERATIONAL);
                        emit(h);
                    }
                } else if (sdo.index == 0x1016) {
                    d->consumer_1016 = sdo.value;
                } else if (sdo.index == 0x6007) {
                    d->abort_6007 = static_cast<uint16_t>(sdo.value);
                } else if (sdo.index == 0x6060) {
                    d->mode = static_cast<int8_t>(static_cast<uint8_t>(sdo.value));
                } else if (sdo.index == 0x60C2) {
                    (sdo.subindex == 1 ? d->ip_value : d->ip_index) = static_cast<uint8_t>(sdo.value);
                } else if (sdo.index == 0x1006) {
                    d->cycle_us = sdo.value;
                } else if (sdo.index == 0x6072) {
                    d->max_torque_pm = static_cast<uint16_t>(sdo.value);
                } else {
                    d->od[MiniDrive::key(sdo.index, sdo.subindex)] = sdo.value;
                }
            } else {
                r.kind = WMR_SDO_UPLOAD_RESP;
                r.size = 4;
                switch (sdo.index) {
                case 0x1000: r.value = d->device_type; break;
                case 0x6076: r.value = d->rated_mnm; break;
                case 0x1016: r.value = d->consumer_1016 ^ d->readback_xor; break;
                case 0x6007:
                    r.size = 2;
                    r.value = d->readback_6007 >= 0 ? static_cast<uint32_t>(d->readback_6007)
                                                    : (d->abort_6007 ^ d->readback_xor) & 0xFFFFu;
                    break;
                case 0x6061:
                    r.size = 1;
                    r.value = static_cast<uint8_t>(d->mode_display != -1000 ? d->mode_display : d->mode);
                    break;
                case 0x60C2:
                    r.size = 1;
                    r.value = sdo.subindex == 1 ? d->ip_value : d->ip_index;
                    break;
                case 0x1006:
                    r.value = d->readback_1006 >= 0 ? static_cast<uint32_t>(d->readback_1006) : d->cycle_us;
                    break;
                case 0x1017:
                    r.size = 2;
                    r.value = d->hb_ms;
                    break;
                case 0x6072:
                    r.size = 2;
                    r.value = d->max_torque_pm;
                    break;
                default: {
                    const auto it = d->od.find(MiniDrive::key(sdo.index, sdo.subindex));
                    r.value = it != d->od.end() ? it->second : 0;
                    break;
                }
                }
                const auto wrong = d->readback_wrong.find(MiniDrive::key(sdo.index, sdo.subindex));
                if (wrong != d->readback_wrong.end()) {
                    r.value = wrong->second;
                }
            }
            wmr_can_frame out;
            wmr_sdo_encode(&out, &r, 0);
            emit(out);
            ++d->sdo_replies;
            if (d->emcy_after_sdo != 0 && d->sdo_replies == d->emcy_after_sdo) {
                for (const auto &e : d->after_sdo_emcy) {
                    emit(e);
                }
            }
            if (d->reboots_left > 0 && d->sdo_replies == d->reboot_after_sdo) {
                --d->reboots_left;
                d->reset_objects(); // a power glitch: the drive starts again
                wmr_can_frame b;
                wmr_heartbeat_encode(&b, d->node, WMR_NMT_STATE_BOOTUP);
                emit(b);
            }
        } else if (wmr_rpdo1_decode(&f, &node, &rp) == 0) {
            MiniDrive *d = drive_of(node);
            if (d != nullptr && d->operational) {
                d->pending_cw = rp.controlword;
                d->cw_pending = true;
                d->torque_permille = rp.target_torque_permille;
            }
        }
        return 0;
    }

    // Time passes: heartbeats that fall due are queued.
    void advance_to(int64_t t_ns)
    {
        for (auto &d : drive) {
            while (d.hb_ms != 0 && d.booted && d.next_hb_ns <= t_ns) {
                now_ns = d.next_hb_ns;
                if (!d.mute_heartbeat) {
                    wmr_can_frame h;
                    wmr_heartbeat_encode(&h, d.node,
                                         d.operational            ? WMR_NMT_STATE_OPERATIONAL
                                         : d.bootup_until_started ? WMR_NMT_STATE_BOOTUP
                                                                  : WMR_NMT_STATE_PREOPERATIONAL);
                    emit(h);
                }
                d.next_hb_ns += static_cast<int64_t>(d.hb_ms) * 1000000LL;
            }
        }
        now_ns = t_ns;
    }

    // Deliver every queued frame (and the replies they cause) to the master.
    void pump(wmr_cia402_master *m)
    {
        while (!to_master.empty()) {
            const wmr_can_frame f = to_master.front();
            to_master.pop_front();
            wmr_cia402_master_on_frame(m, &f, now_ns, static_cast<uint64_t>(now_ns));
        }
    }

    // Inject EMCY + Fault on drive i (the EMCY is queued now; TPDOs report Fault).
    void raise_fault(unsigned i, uint16_t code)
    {
        wmr_emcy e{};
        e.node_id = drive[i].node;
        e.error_code = code;
        e.error_register = 0x03;
        wmr_can_frame f;
        wmr_emcy_encode(&f, &e);
        emit(f);
        drive[i].state_sw = 0x0218;
    }

    std::vector<std::string> tx_text(size_t from = 0) const
    {
        std::vector<std::string> out;
        for (size_t i = from; i < master_tx.size(); ++i) {
            out.push_back(frame_text(master_tx[i]));
        }
        return out;
    }
};

} // namespace wmr_test

#endif
