/*
 * A CiA 402 drive as a CANopen slave (CiA 301 + CiA 402), the simulator's side
 * of the bus. Pure: no I/O, no clock, no plant; frames in, frames out.
 * The server (server.cpp) wires two of these to a SocketCAN socket and to the
 * plant (wmr::sim::Plant).
 *
 * Written independently of the master in hal/ (its own frame layouts), so the
 * vcan tests check the master against a second reading of the standards.
 *
 * What a conformant master can rely on:
 *  - NMT: start, stop, enter pre-operational, reset node, reset communication
 *    (node id or 0 = all); boot-up message after a reset; heartbeat producer
 *    0x1017 (the server sends it on its clock).
 *  - SDO server, expedited upload and download (1..4 bytes, size indicated or
 *    not) for every object below, segmented upload of the objects longer than
 *    4 bytes (0x1008: initiate with the size, 7-byte segments, toggle bit
 *    checked: 0x05030000); CiA 301 abort codes for unknown objects and
 *    subindices, read-only objects, wrong sizes, values out of range, mapping
 *    changes of a valid PDO; segmented download and block transfers are
 *    aborted (0x05040001); a new initiate or an abort ends an upload under way.
 *  - PDOs: RPDO1 (0x1400/0x1600) and TPDO1, TPDO2 (0x1800/0x1A00,
 *    0x1801/0x1A01) with dynamic mapping (up to 8 entries, 64 bits) of the
 *    mappable objects, or (DriveSettings::fixed_mapping) a fixed one, read-only:
 *    RPDO1 0x6040 + 0x6071, TPDO1 0x6041 + 0x6064, TPDO2 0x606C; transmission types 0..240 synchronous (RPDO data
 *    applied at the next SYNC, TPDO every n-th SYNC), 254/255 (RPDO applied on
 *    reception; TPDO sent on every SYNC as well). A short RPDO raises EMCY 0x8210.
 *  - CiA 402: the power state machine driven by 0x6040 and reported in 0x6041
 *    with the standard bit patterns; 0x6060 modes 4 (profile torque, target
 *    applied on reception) and 10 (cyclic synchronous torque, applied at
 *    SYNC); quick stop (0x605A option 2: brake, then Switch on disabled; 6:
 *    brake, stay in Quick stop active); faults with EMCY (error code, 0x1001
 *    register) and fault reset on the rising edge of bit 7 (EMCY 0x0000 on reset).
 *  - Heartbeat consumer 0x1016:01 (producer node id << 16 | time ms; 0 off):
 *    armed by the first heartbeat of that producer after it is written; a
 *    silence longer than the time is a heartbeat event: EMCY 0x8130 (error
 *    register: generic + communication) and the abort connection reaction of
 *    0x6007 (0 none, 1 Fault, 2 disable voltage, 3 quick stop). The same
 *    reaction, without EMCY, when NMT leaves Operational while Operation
 *    enabled (PDOs stop). The producer's next heartbeat re-arms it (and ends
 *    the communication error: EMCY 0x0000 if no other error remains).
 *  - SYNC watch (CiA 301): with 0x1006 set, a SYNC silence longer than 1.5
 *    periods while NMT Operational (armed by the first SYNC) is a SYNC loss:
 *    EMCY 0x8100, the same 0x6007 reaction. RPDO deadline (CiA 301 0x1400:05,
 *    event timer in ms): armed by the first RPDO1, a silence longer than it is
 *    an RPDO timeout: EMCY 0x8250, the same reaction. Each fires once per
 *    silence; the next SYNC / RPDO re-arms it (EMCY 0x0000 as above).
 * Objects: 0x1000 device type 0x00020192, 0x1001, 0x1008 manufacturer device
 * name (VISIBLE_STRING "wmr-sim-drive", 13 bytes), 0x1005 (SYNC 0x80), 0x1014
 * (EMCY 0x80 + node), 0x1016:0..1, 0x1017, 0x1018:0..4, 0x6007,
 * 0x1006 (communication cycle period, us), 0x60C2:1..2 (interpolation time
 * period), 0x603F, 0x6040, 0x6041, 0x605A, 0x6060, 0x6061 (mirrors 0x6060), 0x6064, 0x606C, 0x6071,
 * 0x6072, 0x6076 (mN m), 0x6077, 0x6502 supported drive modes (tq and cst:
 * bits 3 and 9, 0x208), 0x1400, 0x1600, 0x1800, 0x1801, 0x1A00, 0x1A01.
 */
#ifndef WMR_SIM_CIA402_DRIVE_HPP
#define WMR_SIM_CIA402_DRIVE_HPP

#include <array>
#include <cstdint>
#include <vector>

namespace wmr::sim {

struct CanFrame {
    uint32_t id = 0;
    uint8_t dlc = 0;
    std::array<uint8_t, 8> data{};
};

enum class NmtState : uint8_t { Initialising = 0x00, Stopped = 0x04, Operational = 0x05, PreOperational = 0x7F };

enum class PowerState {
    NotReady,
    SwitchOnDisabled,
    ReadyToSwitchOn,
    SwitchedOn,
    OperationEnabled,
    QuickStopActive,
    FaultReactionActive,
    Fault,
};

struct DriveSettings {
    uint8_t node_id = 1;
    uint32_t rated_torque_mnm = 10000; /* 0x6076 */
    int32_t encoder_counts_per_rev = 16384;
    uint32_t serial = 1;        /* 0x1018:4 */
    bool fixed_mapping = false; /* 0x1600, 0x1A00, 0x1A01 read-only, already what the loop needs */
    /* Boot-time fault injections (docs/faults.md), all off by default. */
    bool reject_mode = false; /* 0x6061 reads mode_display, not what 0x6060 got; the drive runs in it */
    int8_t mode_display = 0;
    uint32_t emcy_after_sdo = 0; /* > 0: EMCY boot_emcy_code / _register after this SDO reply since boot-up */
    uint16_t boot_emcy_code = 0;
    uint8_t boot_emcy_register = 0;
    uint32_t reboot_after_sdo = 0; /* > 0: reset (application + communication) and boot-up after this reply */
    uint32_t reboots = 0;          /*   this many times */
    /* > 0: a SYNC silence longer than this is a SYNC loss, instead of CiA
     * 301's 1.5 x 0x1006: for an emulated bus only, whose processes stall
     * for hundreds of ms (docs/vcan.md) */
    uint32_t sync_loss_ms = 0;
};

/* What the drive watches of its master; tick() returns a bit (1 << w) per
 * watch that expired. */
enum class Watch : unsigned { Heartbeat = 0, Sync = 1, Rpdo = 2 };
constexpr unsigned kWatches = 3;
constexpr unsigned watch_bit(Watch w)
{
    return 1u << static_cast<unsigned>(w);
}

class Cia402Drive {
public:
    explicit Cia402Drive(const DriveSettings &s);

    /* Power-on: NMT initialising -> boot-up frame -> pre-operational. */
    void power_on(std::vector<CanFrame> &out);

    /* Any frame from the bus except SYNC (NMT, SDO, RPDO, heartbeats of the
     * consumed producer; others ignored). Its time is the last tick()'s. */
    void on_frame(const CanFrame &f, std::vector<CanFrame> &out);

    /* The drive's clock (CLOCK_MONOTONIC of the server, or a test's): call it
     * with a received frame's reception time before giving it to on_frame(),
     * and with the time whenever the server wakes (also before a SYNC). Runs
     * the watches; returns the watch_bit()s of those that expired now. */
    unsigned tick(int64_t now_ns, std::vector<CanFrame> &out);
    /* When watch w expires if nothing is heard (INT64_MAX when it is not
     * armed); next_deadline_ns() is the earliest: the server wakes by then. */
    int64_t deadline_ns(Watch w) const;
    int64_t next_deadline_ns() const;
    int64_t consumer_deadline_ns() const { return deadline_ns(Watch::Heartbeat); }
    int64_t window_ns(Watch w) const;                                 /* 0: off */
    uint16_t rpdo_event_ms() const { return rpdo_.event_ms; }         /* 0x1400:05 */
    uint32_t consumer_heartbeat() const { return consumer_1016_; }    /* 0x1016:01 */
    int16_t abort_connection_option() const { return abort_option_; } /* 0x6007 */

    /* SYNC, in two halves so the server can move the plant in between:
     * sync_apply() takes in the buffered synchronous RPDO data;
     * sync_transmit() sends the TPDOs due at this SYNC. */
    void sync_apply(std::vector<CanFrame> &out);
    void sync_transmit(std::vector<CanFrame> &out);

    /* The heartbeat frame (the server calls it every heartbeat_ms()). */
    CanFrame heartbeat() const;
    uint16_t heartbeat_ms() const { return heartbeat_ms_; }

    /* Plant coupling, in the drive's own sense (the server applies motor_sign).
     * Motor torque the drive applies now [N m]. */
    double torque_nm() const;
    void set_feedback(int32_t position_counts, int32_t velocity_counts_s);

    /* Injected fault: EMCY with code, then Fault. */
    void inject_fault(uint16_t error_code, std::vector<CanFrame> &out);
    /* Injected: false = in CST the drive ignores the target (statusword bit 12
     * clear, no torque) though Operation enabled. */
    void set_following(bool f) { following_ = f; }
    uint32_t reboots_done() const { return reboots_done_; }

    NmtState nmt() const { return nmt_; }
    PowerState power() const { return power_; }
    uint16_t statusword() const;
    uint8_t node_id() const { return node_; }
    bool booted() const { return nmt_ != NmtState::Initialising; }
    uint64_t sdo_aborts() const { return sdo_aborts_; }

private:
    struct Pdo {
        uint32_t cob_id = 0x80000000u;
        uint8_t type = 255;
        uint8_t count = 0; /* mapping entries */
        std::array<uint32_t, 8> map{};
        uint8_t sync_counter = 0;
        bool pending = false;  /* RPDO data waiting for SYNC */
        uint16_t event_ms = 0; /* sub 5, event timer; an RPDO's deadline (0 = none) */
        std::array<uint8_t, 8> buf{};
    };

    void reset_communication();
    void reset_application();
    void sdo(const CanFrame &f, std::vector<CanFrame> &out);
    uint32_t upload_initiate(uint16_t index, uint8_t sub, CanFrame *r);
    uint32_t upload_segment(uint8_t cs, CanFrame *r);
    uint32_t sdo_read(uint16_t index, uint8_t sub, uint32_t *value, uint8_t *size) const;
    uint32_t sdo_write(uint16_t index, uint8_t sub, uint32_t value, uint8_t size, bool size_given);
    uint32_t pdo_write(Pdo &p, bool rx, bool mapping, uint8_t sub, uint32_t value);
    bool object_size(uint16_t index, uint8_t sub, bool rx, uint8_t *bits) const;
    void rpdo_unpack(const Pdo &p, const uint8_t *data);
    void write_object(uint16_t index, uint32_t value);
    uint32_t read_object(uint16_t index) const;
    void controlword(uint16_t cw);
    void emcy(uint16_t code, uint8_t reg, std::vector<CanFrame> &out);
    void abort_connection(uint16_t code);
    bool any_watch_lost() const;
    void heard(Watch w, std::vector<CanFrame> &out);
    void disarm(Watch w) { watch_[static_cast<unsigned>(w)].armed = false; }
    void flush_deferred(std::vector<CanFrame> &out);
    int8_t mode_in_use() const { return s_.reject_mode ? s_.mode_display : mode_; }
    void after_sdo_reply(std::vector<CanFrame> &out);

    uint8_t node_;
    DriveSettings s_;
    NmtState nmt_ = NmtState::Initialising;
    PowerState power_ = PowerState::NotReady;
    uint16_t heartbeat_ms_ = 0;
    uint16_t cw_ = 0;
    int8_t mode_ = 0;       /* 0x6060 */
    uint8_t ip_value_ = 1;  /* 0x60C2:01 interpolation time period value */
    int8_t ip_index_ = -3;  /* 0x60C2:02 interpolation time index (10^index s) */
    uint32_t cycle_us_ = 0; /* 0x1006 communication cycle period [us], 0 = not used */
    bool following_ = true;
    uint32_t sdo_replies_ = 0; /* since the last boot-up */
    uint32_t reboots_done_ = 0;
    int16_t target_pm_ = 0;         /* 0x6071 */
    uint16_t max_torque_pm_ = 3000; /* 0x6072 */
    int16_t qs_option_ = 6;         /* 0x605A */
    uint16_t error_code_ = 0;       /* 0x603F */
    uint8_t error_register_ = 0;    /* 0x1001 */
    int32_t position_ = 0;
    int32_t velocity_ = 0;
    Pdo rpdo_;
    Pdo tpdo_[2];
    uint64_t sdo_aborts_ = 0;
    /* a segmented upload under way: its object's bytes, the next offset, the
     * toggle bit the next request must carry */
    const char *seg_data_ = nullptr;
    uint32_t seg_size_ = 0, seg_offset_ = 0;
    uint8_t seg_toggle_ = 0;
    // heartbeat consumer (0x1016:01), SYNC watch, RPDO deadline; their reaction (0x6007)
    uint32_t consumer_1016_ = 0;
    int16_t abort_option_ = 2; /* 0x6007: disable voltage until a master writes it */
    int64_t now_ns_ = 0;
    struct WatchState {
        int64_t last_ns = 0; /* when the watched frame came last */
        bool armed = false;
        bool lost = false; /* expired, not heard since */
    };
    std::array<WatchState, kWatches> watch_{};
    bool reset_emcy_ = false; /* EMCY 0x0000 due (a fault reset by controlword) */
};

const char *power_state_name(PowerState s);

} // namespace wmr::sim

#endif
