// CiA 402 drive slave: see drive.hpp.
#include "drive.hpp"

#include <algorithm>
#include <cmath>

namespace wmr::sim {

namespace {

constexpr uint32_t kDeviceType = 0x00020192u;               // CiA 402, servo drive
constexpr char kDeviceName[] = "wmr-sim-drive";             // 0x1008, longer than 4 bytes: segmented upload
constexpr uint32_t kSupportedModes = (1u << 3) | (1u << 9); // 0x6502: tq (profile torque), cst
constexpr uint32_t kVendorId = 0x00000ABCu;                 // not a registered id: simulation only
constexpr uint32_t kProductCode = 0x00000402u;
constexpr uint32_t kRevision = 0x00010000u;

constexpr uint32_t kAbortToggle = 0x05030000u;
constexpr uint32_t kAbortCommand = 0x05040001u;
constexpr uint32_t kAbortUnsupported = 0x06010000u;
constexpr uint32_t kAbortReadOnly = 0x06010002u;
constexpr uint32_t kAbortNoObject = 0x06020000u;
constexpr uint32_t kAbortCannotMap = 0x06040041u;
constexpr uint32_t kAbortMapLength = 0x06040042u;
constexpr uint32_t kAbortLength = 0x06070010u;
constexpr uint32_t kAbortNoSub = 0x06090011u;
constexpr uint32_t kAbortRange = 0x06090030u;
constexpr uint32_t kAbortState = 0x08000022u;

constexpr uint16_t kEmcyHeartbeat = 0x8130u;   // CiA 301: life guard error or heartbeat error
constexpr uint16_t kEmcySyncLoss = 0x8100u;    // CiA 301: communication, generic (CANopenNode: SYNC time out)
constexpr uint16_t kEmcyRpdoTimeout = 0x8250u; // CiA 301: RPDO timeout
// the EMCY of each watch's expiry, indexed by Watch
constexpr uint16_t kWatchEmcy[wmr::sim::kWatches] = {kEmcyHeartbeat, kEmcySyncLoss, kEmcyRpdoTimeout};
constexpr uint8_t kRegGeneric = 0x01u;       // 0x1001 bit 0
constexpr uint8_t kRegCommunication = 0x10u; // 0x1001 bit 4

uint32_t le32(const uint8_t *p)
{
    return static_cast<uint32_t>(p[0]) | (static_cast<uint32_t>(p[1]) << 8) | (static_cast<uint32_t>(p[2]) << 16) |
           (static_cast<uint32_t>(p[3]) << 24);
}

void put32(uint8_t *p, uint32_t v)
{
    for (int i = 0; i < 4; ++i) {
        p[i] = static_cast<uint8_t>((v >> (8 * i)) & 0xFFu);
    }
}

CanFrame make(uint32_t id, uint8_t dlc)
{
    CanFrame f;
    f.id = id;
    f.dlc = dlc;
    return f;
}

int16_t as_i16(uint32_t v)
{
    const uint32_t u = v & 0xFFFFu;
    return static_cast<int16_t>(static_cast<int32_t>(u) - (u >= 0x8000u ? 0x10000 : 0));
}

int8_t as_i8(uint32_t v)
{
    const uint32_t u = v & 0xFFu;
    return static_cast<int8_t>(static_cast<int32_t>(u) - (u >= 0x80u ? 0x100 : 0));
}

} // namespace

const char *power_state_name(PowerState s)
{
    switch (s) {
    case PowerState::NotReady: return "Not ready to switch on";
    case PowerState::SwitchOnDisabled: return "Switch on disabled";
    case PowerState::ReadyToSwitchOn: return "Ready to switch on";
    case PowerState::SwitchedOn: return "Switched on";
    case PowerState::OperationEnabled: return "Operation enabled";
    case PowerState::QuickStopActive: return "Quick stop active";
    case PowerState::FaultReactionActive: return "Fault reaction active";
    case PowerState::Fault: return "Fault";
    }
    return "?";
}

Cia402Drive::Cia402Drive(const DriveSettings &s) : node_(s.node_id), s_(s)
{
    reset_communication();
    reset_application();
}

void Cia402Drive::reset_communication()
{
    heartbeat_ms_ = 0;
    cycle_us_ = 0;
    consumer_1016_ = 0;
    watch_ = {};
    rpdo_ = Pdo{};
    rpdo_.cob_id = 0x200u + node_;
    rpdo_.type = 255;
    rpdo_.count = 1;
    rpdo_.map[0] = 0x60400010u;
    tpdo_[0] = Pdo{};
    tpdo_[0].cob_id = 0x180u + node_;
    tpdo_[0].type = 255;
    tpdo_[0].count = 1;
    tpdo_[0].map[0] = 0x60410010u;
    tpdo_[1] = Pdo{};
    tpdo_[1].cob_id = 0x80000000u | (0x280u + node_);
    tpdo_[1].type = 255;
    tpdo_[1].count = 2;
    tpdo_[1].map[0] = 0x60410010u;
    tpdo_[1].map[1] = 0x60640020u;
    if (s_.fixed_mapping) {
        // a drive whose mapping is its own (read-only): what a loop of
        // controlword + target torque / statusword + position / velocity needs
        rpdo_.count = 2;
        rpdo_.map[1] = 0x60710010u;
        tpdo_[0].count = 2;
        tpdo_[0].map[1] = 0x60640020u;
        tpdo_[1].count = 1;
        tpdo_[1].map[0] = 0x606C0020u;
        tpdo_[1].map[1] = 0;
    }
}

void Cia402Drive::reset_application()
{
    power_ = PowerState::SwitchOnDisabled; // transition 1 (not ready -> switch on disabled) is immediate
    cw_ = 0;
    mode_ = 0;
    ip_value_ = 1;
    ip_index_ = -3;
    target_pm_ = 0;
    max_torque_pm_ = 3000;
    qs_option_ = 6;
    abort_option_ = 2;
    error_code_ = 0;
    error_register_ = 0;
}

void Cia402Drive::power_on(std::vector<CanFrame> &out)
{
    nmt_ = NmtState::PreOperational;
    sdo_replies_ = 0;
    CanFrame b = make(0x700u + node_, 1);
    b.data[0] = 0x00;
    out.push_back(b);
}

CanFrame Cia402Drive::heartbeat() const
{
    CanFrame f = make(0x700u + node_, 1);
    f.data[0] = static_cast<uint8_t>(nmt_);
    return f;
}

uint16_t Cia402Drive::statusword() const
{
    // bit 4 voltage enabled, bit 9 remote; bit 12 in CST: drive follows the target
    uint16_t sw = 0;
    switch (power_) {
    case PowerState::NotReady: sw = 0x0000; break;
    case PowerState::SwitchOnDisabled: sw = 0x0250; break;
    case PowerState::ReadyToSwitchOn: sw = 0x0231; break;
    case PowerState::SwitchedOn: sw = 0x0233; break;
    case PowerState::OperationEnabled:
        sw = static_cast<uint16_t>(0x0237u | (mode_in_use() == 10 && following_ ? 0x1000u : 0u));
        break;
    case PowerState::QuickStopActive: sw = 0x0217; break;
    case PowerState::FaultReactionActive: sw = 0x021F; break;
    case PowerState::Fault: sw = 0x0218; break;
    }
    return sw;
}

void Cia402Drive::emcy(uint16_t code, uint8_t reg, std::vector<CanFrame> &out)
{
    if (nmt_ == NmtState::Stopped || nmt_ == NmtState::Initialising) {
        return; // EMCY is not sent in Stopped
    }
    CanFrame f = make(0x080u + node_, 8);
    f.data[0] = static_cast<uint8_t>(code & 0xFFu);
    f.data[1] = static_cast<uint8_t>(code >> 8);
    f.data[2] = reg;
    out.push_back(f);
}

void Cia402Drive::inject_fault(uint16_t error_code, std::vector<CanFrame> &out)
{
    error_code_ = error_code;
    error_register_ = static_cast<uint8_t>(0x01u | ((error_code & 0xF000u) == 0x2000u ? 0x02u : 0x00u));
    power_ = PowerState::Fault; // the fault reaction (torque off) takes no time here
    emcy(error_code, error_register_, out);
}

// CiA 402 device control (controlword commands and transitions 2..16).
void Cia402Drive::controlword(uint16_t cw)
{
    const bool reset_edge = (cw & 0x80u) != 0 && (cw_ & 0x80u) == 0;
    cw_ = cw;
    if (power_ == PowerState::Fault || power_ == PowerState::FaultReactionActive) {
        if (reset_edge && power_ == PowerState::Fault) {
            power_ = PowerState::SwitchOnDisabled; // 15
            error_code_ = 0;
            error_register_ = any_watch_lost() ? static_cast<uint8_t>(kRegGeneric | kRegCommunication) : 0;
            reset_emcy_ = error_register_ == 0; // CiA 301: EMCY 0x0000 once no error remains
        }
        return;
    }
    if (cw & 0x80u) {
        return; // fault reset bit outside Fault: no other command is evaluated
    }
    const bool disable_voltage = (cw & 0x02u) == 0;
    const bool quick_stop = !disable_voltage && (cw & 0x04u) == 0;
    const bool shutdown = (cw & 0x07u) == 0x06u;
    const bool switch_on = (cw & 0x0Fu) == 0x07u; // also "disable operation"
    const bool enable = (cw & 0x0Fu) == 0x0Fu;
    switch (power_) {
    case PowerState::SwitchOnDisabled:
        if (shutdown) {
            power_ = PowerState::ReadyToSwitchOn; // 2
        }
        break;
    case PowerState::ReadyToSwitchOn:
        if (disable_voltage || quick_stop) {
            power_ = PowerState::SwitchOnDisabled; // 7
        } else if (switch_on) {
            power_ = PowerState::SwitchedOn; // 3
        } else if (enable) {
            power_ = PowerState::OperationEnabled; // 3 + 4
        }
        break;
    case PowerState::SwitchedOn:
        if (disable_voltage || quick_stop) {
            power_ = PowerState::SwitchOnDisabled; // 10
        } else if (shutdown) {
            power_ = PowerState::ReadyToSwitchOn; // 6
        } else if (enable) {
            power_ = PowerState::OperationEnabled; // 4
        }
        break;
    case PowerState::OperationEnabled:
        if (disable_voltage) {
            power_ = PowerState::SwitchOnDisabled; // 9
        } else if (quick_stop) {
            power_ = PowerState::QuickStopActive; // 11
        } else if (shutdown) {
            power_ = PowerState::ReadyToSwitchOn; // 8
        } else if (switch_on) {
            power_ = PowerState::SwitchedOn; // 5
        }
        break;
    case PowerState::QuickStopActive:
        if (disable_voltage) {
            power_ = PowerState::SwitchOnDisabled; // 12
        } else if (enable && qs_option_ >= 5) {
            power_ = PowerState::OperationEnabled; // 16
        }
        break;
    case PowerState::NotReady:
    case PowerState::FaultReactionActive:
    case PowerState::Fault: break;
    }
}

// CiA 402 0x6007: what the drive does when the connection to its master is
// lost (a watch expired, or NMT leaving Operational while enabled); code is
// the fault's error code with option 1.
void Cia402Drive::abort_connection(uint16_t code)
{
    const bool powered = power_ == PowerState::ReadyToSwitchOn || power_ == PowerState::SwitchedOn ||
                         power_ == PowerState::OperationEnabled || power_ == PowerState::QuickStopActive;
    if (!powered) {
        return;
    }
    switch (abort_option_) {
    case 1: // fault signal: Fault reaction (torque off, here immediate), then Fault
        error_code_ = code;
        power_ = PowerState::Fault;
        break;
    case 2: // disable voltage command: transitions 7, 9, 10, 12
        power_ = PowerState::SwitchOnDisabled;
        break;
    case 3: // quick stop command: 11 from Operation enabled (then 0x605A), 7 / 10 otherwise
        if (power_ == PowerState::OperationEnabled) {
            power_ = PowerState::QuickStopActive;
        } else if (power_ != PowerState::QuickStopActive) {
            power_ = PowerState::SwitchOnDisabled;
        }
        break;
    default: // 0: no action
        break;
    }
}

void Cia402Drive::flush_deferred(std::vector<CanFrame> &out)
{
    if (reset_emcy_) {
        reset_emcy_ = false;
        emcy(0x0000, error_register_, out);
    }
}

int64_t Cia402Drive::window_ns(Watch w) const
{
    switch (w) {
    case Watch::Heartbeat: return static_cast<int64_t>(consumer_1016_ & 0xFFFFu) * 1000000LL;
    case Watch::Sync:
        if (cycle_us_ == 0) {
            return 0;
        }
        return s_.sync_loss_ms > 0 ? static_cast<int64_t>(s_.sync_loss_ms) * 1000000LL
                                   : static_cast<int64_t>(cycle_us_) * 1500LL; // 1.5 periods
    case Watch::Rpdo: return static_cast<int64_t>(rpdo_.event_ms) * 1000000LL;
    }
    return 0;
}

int64_t Cia402Drive::deadline_ns(Watch w) const
{
    const WatchState &st = watch_[static_cast<unsigned>(w)];
    const int64_t window = window_ns(w);
    return st.armed && window > 0 ? st.last_ns + window : INT64_MAX;
}

int64_t Cia402Drive::next_deadline_ns() const
{
    int64_t next = INT64_MAX;
    for (unsigned k = 0; k < kWatches; ++k) {
        next = std::min(next, deadline_ns(static_cast<Watch>(k)));
    }
    return next;
}

bool Cia402Drive::any_watch_lost() const
{
    return std::any_of(watch_.begin(), watch_.end(), [](const WatchState &st) { return st.lost; });
}

unsigned Cia402Drive::tick(int64_t now_ns, std::vector<CanFrame> &out)
{
    unsigned expired = 0;
    now_ns_ = now_ns;
    flush_deferred(out);
    if (nmt_ == NmtState::Initialising) {
        return 0;
    }
    for (unsigned k = 0; k < kWatches; ++k) {
        if (now_ns <= deadline_ns(static_cast<Watch>(k))) {
            continue;
        }
        // once per silence; the watched frame re-arms it
        watch_[k].armed = false;
        watch_[k].lost = true;
        error_register_ = static_cast<uint8_t>(error_register_ | kRegGeneric | kRegCommunication);
        emcy(kWatchEmcy[k], error_register_, out);
        abort_connection(kWatchEmcy[k]);
        expired |= 1u << k;
    }
    return expired;
}

// The watched frame came: (re-)arm the watch; the end of the last
// communication error is EMCY 0x0000 (CiA 301) when no other error remains.
void Cia402Drive::heard(Watch w, std::vector<CanFrame> &out)
{
    WatchState &st = watch_[static_cast<unsigned>(w)];
    st.armed = true;
    st.last_ns = now_ns_;
    if (!st.lost) {
        return;
    }
    st.lost = false;
    if (any_watch_lost()) {
        return;
    }
    error_register_ = static_cast<uint8_t>(error_register_ & ~kRegCommunication);
    if (error_register_ == kRegGeneric && power_ != PowerState::Fault) {
        error_register_ = 0;
        emcy(0x0000, 0, out);
    }
}

double Cia402Drive::torque_nm() const
{
    const double rated_nm = static_cast<double>(s_.rated_torque_mnm) / 1000.0;
    if (power_ == PowerState::OperationEnabled && mode_in_use() == 10 && !following_) {
        return 0.0; // target ignored (statusword bit 12 clear)
    }
    if (power_ == PowerState::OperationEnabled) {
        const double lim = static_cast<double>(max_torque_pm_);
        const double pm = std::clamp(static_cast<double>(target_pm_), -lim, lim);
        return pm / 1000.0 * rated_nm;
    }
    if (power_ == PowerState::QuickStopActive) {
        // quick stop ramp: a velocity loop to zero, saturating at the rated torque
        const double w_motor = static_cast<double>(velocity_) * 2.0 * 3.14159265358979323846 /
                               static_cast<double>(s_.encoder_counts_per_rev);
        return std::clamp(-rated_nm / 4.0 * w_motor, -rated_nm, rated_nm);
    }
    return 0.0;
}

void Cia402Drive::set_feedback(int32_t position_counts, int32_t velocity_counts_s)
{
    position_ = position_counts;
    velocity_ = velocity_counts_s;
    if (power_ == PowerState::QuickStopActive && (qs_option_ == 1 || qs_option_ == 2) &&
        std::abs(static_cast<double>(velocity_)) < static_cast<double>(s_.encoder_counts_per_rev) / 100.0) {
        power_ = PowerState::SwitchOnDisabled; // option 1, 2: stopped -> Switch on disabled
    }
}

// ---- object dictionary ----

bool Cia402Drive::object_size(uint16_t index, uint8_t sub, bool rx, uint8_t *bits) const
{
    if (sub != 0) {
        return false;
    }
    switch (index) {
    case 0x6040:
    case 0x6071:
    case 0x6072: *bits = 16; return rx;
    case 0x6060: *bits = 8; return rx;
    case 0x6041:
    case 0x6077:
    case 0x603F: *bits = 16; return !rx;
    case 0x6061: *bits = 8; return !rx;
    case 0x6064:
    case 0x606C: *bits = 32; return !rx;
    default: return false;
    }
}

uint32_t Cia402Drive::read_object(uint16_t index) const
{
    switch (index) {
    case 0x6041: return statusword();
    case 0x6064: return static_cast<uint32_t>(position_);
    case 0x606C: return static_cast<uint32_t>(velocity_);
    case 0x6077: {
        const double pm = torque_nm() / (static_cast<double>(s_.rated_torque_mnm) / 1000.0) * 1000.0;
        return static_cast<uint16_t>(static_cast<int16_t>(std::lround(std::clamp(pm, -32768.0, 32767.0))));
    }
    case 0x603F: return error_code_;
    case 0x6040: return cw_;
    case 0x6071: return static_cast<uint16_t>(target_pm_);
    case 0x6072: return max_torque_pm_;
    case 0x6060: return static_cast<uint8_t>(mode_);
    case 0x6061: return static_cast<uint8_t>(mode_in_use());
    default: return 0;
    }
}

void Cia402Drive::write_object(uint16_t index, uint32_t value)
{
    switch (index) {
    case 0x6040: controlword(static_cast<uint16_t>(value)); break;
    case 0x6071: target_pm_ = as_i16(value); break;
    case 0x6072: max_torque_pm_ = static_cast<uint16_t>(value); break;
    case 0x6060: {
        const int8_t m = as_i8(value);
        if (m == 4 || m == 10) {
            mode_ = m;
        }
        break;
    }
    default: break;
    }
}

uint32_t Cia402Drive::sdo_read(uint16_t index, uint8_t sub, uint32_t *value, uint8_t *size) const
{
    auto give = [&](uint32_t v, uint8_t sz) -> uint32_t {
        *value = v;
        *size = sz;
        return 0;
    };
    auto one = [&](uint32_t v, uint8_t sz) -> uint32_t { return sub != 0 ? kAbortNoSub : give(v, sz); };
    auto pdo = [&](const Pdo &p, bool mapping, bool rx) -> uint32_t {
        if (mapping) {
            if (sub == 0) {
                return give(p.count, 1);
            }
            if (sub <= 8) {
                return give(p.map[sub - 1u], 4);
            }
            return kAbortNoSub;
        }
        switch (sub) {
        case 0: return give(rx ? 5 : 2, 1); // RPDO: up to the event timer (sub 5; 3, 4 absent)
        case 1: return give(p.cob_id, 4);
        case 2: return give(p.type, 1);
        case 5:
            if (rx) {
                return give(p.event_ms, 2);
            }
            return kAbortNoSub;
        default: return kAbortNoSub;
        }
    };
    switch (index) {
    case 0x1000: return one(kDeviceType, 4);
    case 0x1001: return one(error_register_, 1);
    case 0x1005: return one(0x00000080u, 4);    // COB-ID SYNC: consumer, 0x080
    case 0x1014: return one(0x080u + node_, 4); // COB-ID EMCY: valid, 0x080 + node
    case 0x1016:
        switch (sub) {
        case 0: return give(1, 1); // one consumer entry
        case 1: return give(consumer_1016_, 4);
        default: return kAbortNoSub;
        }
    case 0x1017: return one(heartbeat_ms_, 2);
    case 0x6007: return one(static_cast<uint16_t>(abort_option_), 2);
    case 0x1018:
        switch (sub) {
        case 0: return give(4, 1);
        case 1: return give(kVendorId, 4);
        case 2: return give(kProductCode, 4);
        case 3: return give(kRevision, 4);
        case 4: return give(s_.serial, 4);
        default: return kAbortNoSub;
        }
    case 0x1400: return pdo(rpdo_, false, true);
    case 0x1600: return pdo(rpdo_, true, true);
    case 0x1800: return pdo(tpdo_[0], false, false);
    case 0x1801: return pdo(tpdo_[1], false, false);
    case 0x1A00: return pdo(tpdo_[0], true, false);
    case 0x1A01: return pdo(tpdo_[1], true, false);
    case 0x605A: return one(static_cast<uint16_t>(qs_option_), 2);
    case 0x6076: return one(s_.rated_torque_mnm, 4);
    case 0x6502: return one(kSupportedModes, 4);
    case 0x1006: return one(cycle_us_, 4);
    case 0x60C2:
        switch (sub) {
        case 0: return give(2, 1);
        case 1: return give(ip_value_, 1);
        case 2: return give(static_cast<uint8_t>(ip_index_), 1);
        default: return kAbortNoSub;
        }
    case 0x603F:
    case 0x6040:
    case 0x6041:
    case 0x6071:
    case 0x6072:
    case 0x6077: return one(read_object(index), 2);
    case 0x6060:
    case 0x6061: return one(read_object(index), 1);
    case 0x6064:
    case 0x606C: return one(read_object(index), 4);
    default: return kAbortNoObject;
    }
}

uint32_t Cia402Drive::pdo_write(Pdo &p, bool rx, bool mapping, uint8_t sub, uint32_t value)
{
    const bool valid = (p.cob_id & 0x80000000u) == 0;
    if (mapping && s_.fixed_mapping) {
        return kAbortReadOnly; // the drive's own mapping
    }
    if (mapping) {
        if (valid) {
            return kAbortState; // CiA 301: delete the PDO (COB-ID bit 31) before changing its mapping
        }
        if (sub == 0) {
            if (value > 8) {
                return kAbortRange;
            }
            unsigned bits = 0;
            for (unsigned i = 0; i < value; ++i) {
                bits += p.map[i] & 0xFFu;
            }
            if (bits > 64) {
                return kAbortMapLength;
            }
            p.count = static_cast<uint8_t>(value);
            return 0;
        }
        if (sub > 8) {
            return kAbortNoSub;
        }
        if (p.count != 0) {
            return kAbortState; // entries change only while sub0 is 0
        }
        uint8_t bits = 0;
        const uint16_t idx = static_cast<uint16_t>(value >> 16);
        const uint8_t osub = static_cast<uint8_t>((value >> 8) & 0xFFu);
        if (!object_size(idx, osub, rx, &bits) || bits != (value & 0xFFu)) {
            return kAbortCannotMap;
        }
        p.map[sub - 1u] = value;
        return 0;
    }
    switch (sub) {
    case 1: {
        const uint32_t id = value & 0x1FFFFFFFu;
        if ((value & 0x20000000u) != 0 || id > 0x7FFu || id < 0x081u) {
            return kAbortRange; // 11-bit ids only, not NMT or SYNC
        }
        if (valid && (value & 0x80000000u) == 0 && (value & 0x7FFu) != (p.cob_id & 0x7FFu)) {
            return kAbortState; // the id of a valid PDO changes only through invalid
        }
        p.cob_id = value & 0x800007FFu;
        p.pending = false;
        p.sync_counter = 0;
        return 0;
    }
    case 2:
        if (value > 255 || (value > 240 && value < 252)) {
            return kAbortRange;
        }
        p.type = static_cast<uint8_t>(value);
        return 0;
    case 5:
        if (!rx) {
            return kAbortNoSub;
        }
        p.event_ms = static_cast<uint16_t>(value); // CiA 301: may change while the PDO is valid
        disarm(Watch::Rpdo);                       // armed by the next RPDO
        return 0;
    case 0: return kAbortReadOnly;
    default: return kAbortNoSub;
    }
}

uint32_t Cia402Drive::sdo_write(uint16_t index, uint8_t sub, uint32_t value, uint8_t size, bool size_given)
{
    uint32_t cur = 0;
    uint8_t osize = 0;
    const uint32_t rc = sdo_read(index, sub, &cur, &osize);
    if (rc != 0) {
        return rc;
    }
    if (size_given && size != osize) {
        return kAbortLength;
    }
    if (osize < 4) {
        value &= (1u << (8u * osize)) - 1u;
    }
    switch (index) {
    case 0x1017: heartbeat_ms_ = static_cast<uint16_t>(value); return 0;
    case 0x1006:
        cycle_us_ = value;
        disarm(Watch::Sync); // armed by the next SYNC
        return 0;
    case 0x60C2: {
        if (sub == 0) {
            return kAbortReadOnly;
        }
        if (sub == 1) {
            ip_value_ = static_cast<uint8_t>(value);
            return 0;
        }
        const int8_t e = as_i8(value);
        if (e > 63) {
            return kAbortRange; // CiA 402: index -128..+63
        }
        ip_index_ = e;
        return 0;
    }
    case 0x1016:
        if (sub == 0) {
            return kAbortReadOnly;
        }
        if ((value & 0xFF000000u) != 0) {
            return kAbortRange; // bits 24..31 reserved
        }
        consumer_1016_ = value;
        disarm(Watch::Heartbeat); // armed by the producer's next heartbeat
        return 0;
    case 0x6007: {
        const int16_t o = as_i16(value);
        if (o < 0 || o > 3) {
            return kAbortRange; // manufacturer-specific (negative) options: none here
        }
        abort_option_ = o;
        return 0;
    }
    case 0x1400: return pdo_write(rpdo_, true, false, sub, value);
    case 0x1600: return pdo_write(rpdo_, true, true, sub, value);
    case 0x1800: return pdo_write(tpdo_[0], false, false, sub, value);
    case 0x1801: return pdo_write(tpdo_[1], false, false, sub, value);
    case 0x1A00: return pdo_write(tpdo_[0], false, true, sub, value);
    case 0x1A01: return pdo_write(tpdo_[1], false, true, sub, value);
    case 0x605A: {
        const int16_t o = as_i16(value);
        if (o < 0 || o > 8) {
            return kAbortRange;
        }
        qs_option_ = o;
        return 0;
    }
    case 0x6060: {
        const int8_t m = as_i8(value);
        if (m != 4 && m != 10) {
            return kAbortRange;
        }
        mode_ = m;
        return 0;
    }
    case 0x6040:
    case 0x6071:
    case 0x6072: write_object(index, value); return 0;
    default: return kAbortReadOnly;
    }
}

void Cia402Drive::sdo(const CanFrame &f, std::vector<CanFrame> &out)
{
    CanFrame r = make(0x580u + node_, 8);
    r.data[1] = f.data[1];
    r.data[2] = f.data[2];
    r.data[3] = f.data[3];
    const uint16_t index = static_cast<uint16_t>(f.data[1] | (f.data[2] << 8));
    const uint8_t sub = f.data[3];
    const uint8_t cs = f.data[0];
    uint32_t abort = 0;
    if (f.dlc != 8) { // NOLINT(bugprone-branch-clone): one branch per CiA 301 case; several answer the same abort
        abort = kAbortCommand;
    } else if (cs == 0x80u) {
        return;                         // the client aborted: nothing to answer
    } else if ((cs & 0xE0u) == 0x20u) { // initiate download
        if ((cs & 0x02u) == 0) {
            abort = kAbortCommand; // segmented: not supported
        } else {
            const bool size_given = (cs & 0x01u) != 0;
            const uint8_t size = static_cast<uint8_t>(4u - ((cs >> 2) & 0x03u));
            abort = sdo_write(index, sub, le32(&f.data[4]), size, size_given);
            if (abort == 0) {
                r.data[0] = 0x60;
            }
        }
    } else if ((cs & 0xE0u) == 0x40u) { // initiate upload
        abort = upload_initiate(index, sub, &r);
    } else if ((cs & 0xE0u) == 0x60u) { // upload segment
        abort = upload_segment(cs, &r);
    } else {
        abort = kAbortCommand; // segment, block transfers
    }
    if (abort != 0) {
        ++sdo_aborts_;
        seg_data_ = nullptr; // an abort ends a segmented transfer
        r = make(0x580u + node_, 8);
        r.data[0] = 0x80;
        r.data[1] = f.data[1];
        r.data[2] = f.data[2];
        r.data[3] = f.data[3];
        put32(&r.data[4], abort);
    }
    out.push_back(r);
    after_sdo_reply(out);
}

// Initiate upload: expedited for objects of up to 4 bytes, segmented (the
// size in the reply, the data in upload segments) for the longer ones.
uint32_t Cia402Drive::upload_initiate(uint16_t index, uint8_t sub, CanFrame *r)
{
    seg_data_ = nullptr;
    if (index == 0x1008) {
        if (sub != 0) {
            return kAbortNoSub;
        }
        seg_data_ = kDeviceName;
        seg_size_ = static_cast<uint32_t>(sizeof kDeviceName - 1u);
        seg_offset_ = 0;
        seg_toggle_ = 0;
        r->data[0] = 0x41; // segmented, size indicated
        put32(&r->data[4], seg_size_);
        return 0;
    }
    uint32_t v = 0;
    uint8_t size = 0;
    const uint32_t abort = sdo_read(index, sub, &v, &size);
    if (abort == 0) {
        r->data[0] = static_cast<uint8_t>(0x43u | ((4u - size) << 2));
        put32(&r->data[4], v);
    }
    return abort;
}

// Upload segment request (cs 0x60 | toggle << 4): the next up to 7 bytes,
// the toggle bit echoed, n the unused bytes, c on the last segment.
uint32_t Cia402Drive::upload_segment(uint8_t cs, CanFrame *r)
{
    if (seg_data_ == nullptr) {
        return kAbortCommand; // no upload under way
    }
    const uint8_t toggle = static_cast<uint8_t>((cs >> 4) & 1u);
    if (toggle != seg_toggle_) {
        return kAbortToggle;
    }
    const uint32_t n = std::min<uint32_t>(7u, seg_size_ - seg_offset_);
    *r = make(0x580u + node_, 8);
    for (uint32_t k = 0; k < n; ++k) {
        r->data[1u + k] = static_cast<uint8_t>(seg_data_[seg_offset_ + k]);
    }
    seg_offset_ += n;
    const bool last = seg_offset_ == seg_size_;
    r->data[0] = static_cast<uint8_t>((static_cast<unsigned>(toggle) << 4u) | ((7u - n) << 1u) | (last ? 1u : 0u));
    seg_toggle_ = static_cast<uint8_t>(toggle ^ 1u);
    if (last) {
        seg_data_ = nullptr;
    }
    return 0;
}

// The boot-time injections, counted in SDO replies since the boot-up.
void Cia402Drive::after_sdo_reply(std::vector<CanFrame> &out)
{
    ++sdo_replies_;
    if (s_.emcy_after_sdo != 0 && sdo_replies_ == s_.emcy_after_sdo) {
        emcy(s_.boot_emcy_code, s_.boot_emcy_register, out);
    }
    if (s_.reboot_after_sdo != 0 && sdo_replies_ == s_.reboot_after_sdo && reboots_done_ < s_.reboots) {
        ++reboots_done_;
        reset_application();
        reset_communication();
        power_on(out); // boot-up again, objects at their defaults
    }
}

void Cia402Drive::rpdo_unpack(const Pdo &p, const uint8_t *data)
{
    unsigned bit = 0;
    for (unsigned i = 0; i < p.count; ++i) {
        const unsigned len = p.map[i] & 0xFFu;
        uint32_t v = 0;
        for (unsigned b = 0; b < len / 8u; ++b) {
            v |= static_cast<uint32_t>(data[(bit / 8u) + b]) << (8u * b);
        }
        write_object(static_cast<uint16_t>(p.map[i] >> 16), v);
        bit += len;
    }
}

void Cia402Drive::on_frame(const CanFrame &f, std::vector<CanFrame> &out)
{
    const uint32_t producer = (consumer_1016_ >> 16) & 0xFFu;
    if (producer >= 1 && producer <= 127 && f.id == 0x700u + producer && f.dlc == 1 && nmt_ != NmtState::Initialising) {
        heard(Watch::Heartbeat, out);
        return;
    }
    if (f.id == 0x000u) {
        if (f.dlc != 2 || (f.data[1] != 0 && f.data[1] != node_)) {
            return;
        }
        switch (f.data[0]) {
        case 0x01: nmt_ = NmtState::Operational; break;
        case 0x02: nmt_ = NmtState::Stopped; break;
        case 0x80: nmt_ = NmtState::PreOperational; break;
        case 0x81:
            reset_application();
            reset_communication();
            power_on(out);
            break;
        case 0x82:
            reset_communication();
            power_on(out);
            break;
        default: break;
        }
        if (nmt_ != NmtState::Operational) {
            disarm(Watch::Sync); // SYNC and PDOs are for Operational only
            disarm(Watch::Rpdo);
            if (power_ == PowerState::OperationEnabled) {
                abort_connection(kEmcyHeartbeat); // communication lost for PDOs: the 0x6007 reaction
            }
        }
        return;
    }
    if (nmt_ == NmtState::Stopped || nmt_ == NmtState::Initialising) {
        return;
    }
    if (f.id == 0x600u + node_) {
        sdo(f, out);
        flush_deferred(out);
        return;
    }
    if (nmt_ == NmtState::Operational && (rpdo_.cob_id & 0x80000000u) == 0 && f.id == (rpdo_.cob_id & 0x7FFu)) {
        unsigned bits = 0;
        for (unsigned i = 0; i < rpdo_.count; ++i) {
            bits += rpdo_.map[i] & 0xFFu;
        }
        if (f.dlc * 8u < bits) {
            emcy(0x8210, 0x11, out); // PDO not processed due to length error
            return;
        }
        heard(Watch::Rpdo, out); // CiA 301: the deadline runs from the first reception on
        if (rpdo_.type <= 240) {
            rpdo_.buf = f.data;
            rpdo_.pending = true;
        } else {
            rpdo_unpack(rpdo_, f.data.data());
            flush_deferred(out);
        }
    }
}

void Cia402Drive::sync_apply(std::vector<CanFrame> &out)
{
    if (nmt_ != NmtState::Operational) {
        return;
    }
    heard(Watch::Sync, out);
    if (rpdo_.pending) {
        rpdo_.pending = false;
        rpdo_unpack(rpdo_, rpdo_.buf.data());
        flush_deferred(out);
    }
}

void Cia402Drive::sync_transmit(std::vector<CanFrame> &out)
{
    if (nmt_ != NmtState::Operational) {
        return;
    }
    for (auto &p : tpdo_) {
        if ((p.cob_id & 0x80000000u) != 0) {
            continue;
        }
        if (p.type >= 1 && p.type <= 240) {
            if (++p.sync_counter < p.type) {
                continue;
            }
            p.sync_counter = 0;
        }
        CanFrame f = make(p.cob_id & 0x7FFu, 0);
        unsigned bit = 0;
        for (unsigned i = 0; i < p.count; ++i) {
            const unsigned len = p.map[i] & 0xFFu;
            const uint32_t v = read_object(static_cast<uint16_t>(p.map[i] >> 16));
            for (unsigned b = 0; b < len / 8u; ++b) {
                f.data[bit / 8u + b] = static_cast<uint8_t>((v >> (8u * b)) & 0xFFu);
            }
            bit += len;
        }
        f.dlc = static_cast<uint8_t>(bit / 8u);
        out.push_back(f);
    }
}

} // namespace wmr::sim
