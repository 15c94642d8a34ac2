// wmr-sim-drives: the plant simulator as the two CiA 402 drives on a SocketCAN
// interface (docs/can.md, "Simulated drives").
//
//   wmr-sim-drives --iface vcan0 --config C [--lockstep | --realtime] [--seed N]
//                  [--duration S] [--exit-on-stop]
//                  [--heartbeat-stop D:T] [--fault D:T[:CODE]] [--drop-tpdo D:T:K]
//                  [--delay-tpdo D:T:K[:N]] [--late-tpdo D:T] [--dup-tpdo D:T:N]
//                  [--reverse-tpdo D:T:N] [--encoder-jump D:T:COUNTS] [--no-follow D:T]
//                  [--reject-mode D:M] [--boot-emcy D:K:CODE[:REG]] [--reboot-at-sdo D:K[:N]]
//                  [--rated-torque-mnm [D:]V] [--fixed-mapping D] [--sync-loss-ms MS] [--summary FILE]
//                  [--plant-config P] [--start-pose X,Y,THETA_DEG] [--substeps N]
//                  [--noise off|default|VEL_RAD_S[,ENC_COUNTS]] [--uncertainty PCT]
//                  [--uncertainty-random] [--floor-friction MU] [--no-slip]
//
// The plant options are wmr-sil's (tools/sil), with the same defaults as the
// plant's own (no noise, no uncertainty, 4 substeps) unless given, so that a
// SIL over vcan can be compared with the in-process one run by run; as in
// wmr-sil the wheels slip, lift and tip (docs/sim.md, "Slip") unless --no-slip.
// D is the drive (wheel) index, 0 right, 1 left; T a plant time in seconds.
// Lock-step: the plant advances one control period (1 / loop.rate_hz) on each
// SYNC, then the drives sample it and send their TPDOs: deterministic, as fast
// as the master sends SYNC. Real time: the plant advances on the wall clock;
// SYNC only samples it. Fault injection (docs/faults.md, tools/fault-campaign):
// --delay-tpdo holds drive D's TPDOs of N SYNCs (default 1) back K SYNCs each
// (sent at that later SYNC before its own TPDOs); --late-tpdo sends the TPDOs of
// one SYNC after those of the next (a stale frame arriving after a fresh one);
// --dup-tpdo sends each TPDO twice for N SYNCs; --reverse-tpdo sends the SYNC's
// four TPDOs in reverse order (drive 1 before drive 0, TPDO2 before TPDO1) for N
// SYNCs (D is ignored: both drives); --encoder-jump adds COUNTS to drive D's
// reported position from T on (a jump no wheel could make); --no-follow: from T
// on drive D ignores the target in CST (statusword bit 12 clear, no torque).
// Boot-time (counted in SDO replies since the drive's boot-up, not in plant
// time): --reject-mode makes 0x6061 read M (and the drive run in M);
// --boot-emcy sends EMCY CODE with error register REG (hex, default 0) after
// the K-th SDO reply; --reboot-at-sdo resets the drive (objects to defaults,
// boot-up) after its K-th SDO reply, N times (default 1). Heartbeats are always on the wall clock (CLOCK_MONOTONIC).
// --sync-loss-ms: the drives' SYNC watch window instead of CiA 301's 1.5 x
// 0x1006 (for an emulated bus only: docs/can.md, "Master heartbeat").
// Exit: --duration seconds of wall time, SIGINT/SIGTERM, or with --exit-on-stop
// once both drives have left NMT Operational after having been in it. A JSON
// summary goes to stdout (and to --summary FILE). --help prints the usage (exit
// 0); a bad option or number exits 2 before any socket is opened (docs/can.md,
// "Command lines").
#include <fcntl.h>
#include <net/if.h>
#include <poll.h>
#include <sys/ioctl.h>
#include <sys/socket.h>
#include <unistd.h>

#include <linux/can.h>
#include <linux/can/raw.h>

#include <algorithm>
#include <cerrno>
#include <csignal>
#include <cstdio>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <stdexcept>
#include <string>
#include <vector>

#include "drive.hpp"
#include "wmr/plant.hpp"

extern "C" {
#include "wmr/config.h"
}

namespace {

volatile std::sig_atomic_t g_stop = 0;

void on_signal(int)
{
    g_stop = 1;
}

int64_t mono_ns()
{
    timespec ts{};
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return static_cast<int64_t>(ts.tv_sec) * 1000000000LL + ts.tv_nsec;
}

int64_t real_ns()
{
    timespec ts{};
    clock_gettime(CLOCK_REALTIME, &ts);
    return static_cast<int64_t>(ts.tv_sec) * 1000000000LL + ts.tv_nsec;
}

// One frame and its kernel receive time on CLOCK_MONOTONIC (the socket's
// stamp is CLOCK_REALTIME: moved back by its age). Returns recv's result.
ssize_t recv_stamped(int fd, can_frame *cf, int64_t *rx_mono_ns)
{
    iovec iov{cf, sizeof *cf};
    alignas(cmsghdr) char ctrl[CMSG_SPACE(sizeof(timespec))];
    msghdr msg{};
    msg.msg_iov = &iov;
    msg.msg_iovlen = 1;
    msg.msg_control = ctrl;
    msg.msg_controllen = sizeof ctrl;
    const ssize_t n = recvmsg(fd, &msg, MSG_DONTWAIT);
    const int64_t now = mono_ns();
    *rx_mono_ns = now;
    if (n < 0) {
        return n;
    }
    for (cmsghdr *c = CMSG_FIRSTHDR(&msg); c != nullptr; c = CMSG_NXTHDR(&msg, c)) {
        if (c->cmsg_level == SOL_SOCKET && c->cmsg_type == SCM_TIMESTAMPNS) {
            timespec ts{};
            std::memcpy(&ts, CMSG_DATA(c), sizeof ts);
            const int64_t age = real_ns() - (static_cast<int64_t>(ts.tv_sec) * 1000000000LL + ts.tv_nsec);
            *rx_mono_ns = now - std::clamp<int64_t>(age, 0, 10000000000LL);
        }
    }
    return n;
}

struct Injection {
    enum Kind { HeartbeatStop, Fault, DropTpdo, DelayTpdo, LateTpdo, DupTpdo, ReverseTpdo, EncoderJump, NoFollow } kind;
    unsigned drive = 0;
    double t_s = 0.0;
    uint32_t arg = 0;   // EMCY code, cycles to drop / duplicate / reverse, or cycles of delay
    uint32_t count = 1; // --delay-tpdo: SYNCs whose TPDOs are delayed
    int32_t jump_counts = 0;
    bool done = false;
};

struct Options {
    std::string iface = "vcan0";
    std::string config;
    bool lockstep = true;
    uint64_t seed = 1;
    double duration_s = 0.0; // 0: no limit
    bool exit_on_stop = false;
    long long rated_mnm[2] = {10000, 10000}; // 0x6076 of each drive (10 N m unless --rated-torque-mnm)
    std::string summary;
    std::string plant_config;
    std::vector<Injection> inject;
    wmr::sim::DriveSettings boot[2]; // only the boot-time injection fields are used
    wmr::sim::PlantOptions plant;
};

const char kUsage[] =
    "usage: wmr-sim-drives --iface IFACE --config FILE [--lockstep | --realtime] [--seed N]\n"
    "         [--duration S] [--exit-on-stop] [--heartbeat-stop D:T] [--fault D:T[:CODE]]\n"
    "         [--drop-tpdo D:T:K] [--delay-tpdo D:T:K[:N]] [--late-tpdo D:T] [--dup-tpdo D:T:N]\n"
    "         [--no-follow D:T] [--reject-mode D:M] [--boot-emcy D:K:CODE[:REG]] [--reboot-at-sdo D:K[:N]]\n"
    "         [--reverse-tpdo D:T:N] [--encoder-jump D:T:COUNTS] [--rated-torque-mnm [D:]V]\n"
    "         [--fixed-mapping D] [--sync-loss-ms MS] [--summary FILE]\n"
    "         [--plant-config P] [--start-pose X,Y,THETA_DEG] [--substeps N]\n"
    "         [--noise off|default|VEL_RAD_S[,ENC_COUNTS]] [--uncertainty PCT] [--uncertainty-random]\n"
    "         [--floor-friction MU] [--no-slip]\n";

// A usage error: the message, one usage line, exit status 2.
[[noreturn]] void usage(const char *msg)
{
    std::fprintf(stderr,
                 "wmr-sim-drives: %s\n"
                 "usage: wmr-sim-drives --iface IFACE --config FILE [OPTION...] (--help lists the options)\n",
                 msg);
    std::exit(2);
}

// Numbers of the command line: the whole value, in range, or a usage error
// that names the option, the value and what is expected.
[[noreturn]] void bad_value(const std::string &opt, const std::string &v, const std::string &expected)
{
    usage((opt + " '" + v + "': expected " + expected).c_str());
}

unsigned long long parse_whole(const std::string &opt, const std::string &v, unsigned long long lo,
                               unsigned long long hi)
{
    const std::string expected = "a whole number in [" + std::to_string(lo) + ", " + std::to_string(hi) + "]";
    const char *s = v.c_str();
    while (*s == ' ' || *s == '\t') {
        ++s;
    }
    if (*s == '-' || *s == '+') { // strtoull would wrap a negative number
        bad_value(opt, v, expected);
    }
    char *end = nullptr;
    errno = 0;
    const unsigned long long x = std::strtoull(s, &end, 10);
    if (end == s || *end != '\0' || errno == ERANGE || x < lo || x > hi) {
        bad_value(opt, v, expected);
    }
    return x;
}

// A finite number; false if v is not one (the caller checks the range).
bool parse_real(const std::string &v, double *out)
{
    char *end = nullptr;
    errno = 0;
    const double x = std::strtod(v.c_str(), &end);
    if (end == v.c_str() || *end != '\0' || errno == ERANGE || !std::isfinite(x)) {
        return false;
    }
    *out = x;
    return true;
}

// v cut at each sep ("a::b" gives "a", "", "b").
std::vector<std::string> split(const std::string &v, char sep)
{
    std::vector<std::string> out;
    std::string::size_type from = 0;
    for (;;) {
        const std::string::size_type at = v.find(sep, from);
        out.push_back(v.substr(from, at == std::string::npos ? std::string::npos : at - from));
        if (at == std::string::npos) {
            return out;
        }
        from = at + 1;
    }
}

// The whole of v as an integer (in base) in [lo, hi]; false if it is not one.
bool to_int(const std::string &v, long long lo, long long hi, int base, long long *out)
{
    char *end = nullptr;
    errno = 0;
    const long long x = std::strtoll(v.c_str(), &end, base);
    if (end == v.c_str() || *end != '\0' || errno == ERANGE || x < lo || x > hi) {
        return false;
    }
    *out = x;
    return true;
}

const char *injection_form(Injection::Kind kind)
{
    switch (kind) {
    case Injection::DropTpdo:
    case Injection::DupTpdo:
    case Injection::ReverseTpdo: return "D:T:K (drive 0|1, plant time >= 0 s, cycles in [1, 4294967295])";
    case Injection::DelayTpdo:
        return "D:T:K[:N] (drive 0|1, plant time >= 0 s, delay in [1, 1000] cycles, N in [1, 100000] SYNCs)";
    case Injection::EncoderJump: return "D:T:COUNTS (drive 0|1, plant time >= 0 s, COUNTS != 0, |COUNTS| <= 1e9)";
    case Injection::Fault: return "D:T[:CODE] (drive 0|1, plant time >= 0 s, CODE hex in [1, FFFF])";
    case Injection::HeartbeatStop:
    case Injection::NoFollow:
    case Injection::LateTpdo: break;
    }
    return "D:T (drive 0|1, plant time >= 0 s)";
}

// D:T[:...] of the fault injections; each field read whole and range-checked.
Injection parse_injection(Injection::Kind kind, const std::string &opt, const std::string &v)
{
    const std::vector<std::string> f = split(v, ':');
    const size_t n = f.size();
    long long d = 0;
    long long a = 0;
    long long cnt = 1;
    double t = 0.0;
    bool ok = n >= 2 && to_int(f[0], 0, 1, 10, &d) && parse_real(f[1], &t) && t >= 0.0;
    switch (kind) {
    case Injection::DropTpdo:
    case Injection::DupTpdo:
    case Injection::ReverseTpdo: ok = ok && n == 3 && to_int(f[2], 1, UINT32_MAX, 10, &a); break;
    case Injection::DelayTpdo:
        ok = ok && (n == 3 || n == 4) && to_int(f[2], 1, 1000, 10, &a) && (n == 3 || to_int(f[3], 1, 100000, 10, &cnt));
        break;
    case Injection::EncoderJump:
        ok = ok && n == 3 && to_int(f[2], -1000000000LL, 1000000000LL, 10, &a) && a != 0;
        break;
    case Injection::Fault:
        a = 0x2310; // continuous over-current, device output side
        ok = ok && (n == 2 || (n == 3 && to_int(f[2], 1, 0xFFFF, 16, &a)));
        break;
    case Injection::HeartbeatStop:
    case Injection::NoFollow:
    case Injection::LateTpdo: ok = ok && n == 2; break;
    }
    if (!ok) {
        bad_value(opt, v, injection_form(kind));
    }
    Injection in{kind};
    in.drive = static_cast<unsigned>(d);
    in.t_s = t;
    if (kind == Injection::EncoderJump) {
        in.jump_counts = static_cast<int32_t>(a);
    } else {
        in.arg = static_cast<uint32_t>(a);
    }
    in.count = static_cast<uint32_t>(cnt);
    return in;
}

// The boot-time injections: D:M, D:K:CODE[:REG], D:K[:N]; each field whole and in range.
void parse_boot_fault(Options &o, const std::string &opt, const std::string &v)
{
    const std::vector<std::string> f = split(v, ':');
    const size_t n = f.size();
    long long d = 0;
    long long a = 0;
    long long b = 0;
    long long c = 0;
    bool ok = n >= 2 && to_int(f[0], 0, 1, 10, &d);
    const char *form = "";
    if (opt == "--reject-mode") {
        form = "D:M (drive 0|1, mode -128..127 that 0x6061 reads)";
        ok = ok && n == 2 && to_int(f[1], -128, 127, 10, &a);
        if (ok) {
            o.boot[d].reject_mode = true;
            o.boot[d].mode_display = static_cast<int8_t>(a);
        }
    } else if (opt == "--boot-emcy") {
        form = "D:K:CODE[:REG] (drive 0|1, SDO reply 1..1000, CODE hex 1..FFFF, REG hex 0..FF)";
        ok = ok && (n == 3 || n == 4) && to_int(f[1], 1, 1000, 10, &a) && to_int(f[2], 1, 0xFFFF, 16, &b) &&
             (n == 3 || to_int(f[3], 0, 0xFF, 16, &c));
        if (ok) {
            o.boot[d].emcy_after_sdo = static_cast<uint32_t>(a);
            o.boot[d].boot_emcy_code = static_cast<uint16_t>(b);
            o.boot[d].boot_emcy_register = static_cast<uint8_t>(c);
        }
    } else {
        form = "D:K[:N] (drive 0|1, SDO reply 1..1000, N 1..100 reboots)";
        b = 1;
        ok = ok && (n == 2 || n == 3) && to_int(f[1], 1, 1000, 10, &a) && (n == 2 || to_int(f[2], 1, 100, 10, &b));
        if (ok) {
            o.boot[d].reboot_after_sdo = static_cast<uint32_t>(a);
            o.boot[d].reboots = static_cast<uint32_t>(b);
        }
    }
    if (!ok) {
        bad_value(opt, v, form);
    }
}

Options parse(int argc, char **argv)
{
    Options o;
    o.plant.contact = wmr::sim::Contact::kSlipping;
    for (int i = 1; i < argc; ++i) {
        const std::string a = argv[i];
        if (a == "--help" || a == "-h") {
            std::fputs(kUsage, stdout);
            std::exit(0);
        }
        auto val = [&]() -> std::string {
            if (i + 1 >= argc) {
                usage((a + " needs a value").c_str());
            }
            return argv[++i];
        };
        if (a == "--iface") {
            o.iface = val();
        } else if (a == "--config") {
            o.config = val();
        } else if (a == "--lockstep") {
            o.lockstep = true;
        } else if (a == "--realtime") {
            o.lockstep = false;
        } else if (a == "--seed") {
            o.seed = parse_whole(a, val(), 0, UINT64_MAX);
        } else if (a == "--plant-config") {
            o.plant_config = val();
        } else if (a == "--start-pose") {
            const std::string v = val();
            const std::vector<std::string> f = split(v, ',');
            double x = 0, y = 0, th = 0;
            if (f.size() != 3 || !parse_real(f[0], &x) || !parse_real(f[1], &y) || !parse_real(f[2], &th)) {
                bad_value(a, v, "X,Y,THETA_DEG (three numbers: m, m, degrees)");
            }
            o.plant.initial_pose.x_m = x;
            o.plant.initial_pose.y_m = y;
            o.plant.initial_pose.theta_rad = th * 3.14159265358979323846 / 180.0;
        } else if (a == "--no-slip") {
            o.plant.contact = wmr::sim::Contact::kRolling;
        } else if (a == "--floor-friction") {
            const std::string v = val();
            if (!parse_real(v, &o.plant.floor_friction) || !(o.plant.floor_friction >= 0.0) ||
                !(o.plant.floor_friction <= 5.0)) {
                bad_value(a, v, "a friction coefficient in [0, 5]");
            }
        } else if (a == "--substeps") {
            // the range of wmr::sim::Plant::validate, named here with the option
            o.plant.substeps = static_cast<int>(parse_whole(a, val(), 1, 10000));
        } else if (a == "--noise") {
            const std::string v = val();
            if (v == "off") {
                o.plant.velocity_noise_rad_s = 0.0;
                o.plant.encoder_noise_counts = 0.0;
            } else if (v == "default") {
                o.plant.velocity_noise_rad_s = 0.01; // wmr-sil's default noise (docs/experiments.md)
                o.plant.encoder_noise_counts = 1.0;
            } else {
                const std::string::size_type comma = v.find(',');
                double vel = 0, enc = 0;
                if (!parse_real(v.substr(0, comma), &vel) ||
                    (comma != std::string::npos && !parse_real(v.substr(comma + 1), &enc)) || vel < 0.0 || enc < 0.0) {
                    bad_value(a, v, "off, default or VEL_RAD_S[,ENC_COUNTS] (numbers >= 0)");
                }
                o.plant.velocity_noise_rad_s = vel;
                o.plant.encoder_noise_counts = enc;
            }
        } else if (a == "--uncertainty") {
            // the range of wmr::sim::Plant::validate, named here with the option
            const std::string v = val();
            if (!parse_real(v, &o.plant.uncertainty_percent) || !(o.plant.uncertainty_percent > -50.0) ||
                !(o.plant.uncertainty_percent < 100.0)) {
                bad_value(a, v, "a number in (-50, 100) %");
            }
        } else if (a == "--uncertainty-random") {
            o.plant.random_uncertainty_signs = true;
        } else if (a == "--duration") {
            const std::string v = val();
            if (!parse_real(v, &o.duration_s) || o.duration_s < 0.0 || o.duration_s > 1e7) {
                bad_value(a, v, "a number in [0, 1e+07] s");
            }
        } else if (a == "--exit-on-stop") {
            o.exit_on_stop = true;
        } else if (a == "--rated-torque-mnm") {
            // 0x6076, UNSIGNED32: V for both drives, D:V for drive D
            const std::string v = val();
            const std::vector<std::string> f = split(v, ':');
            long long d = -1;
            long long mnm = 0;
            if (f.size() > 2 || (f.size() == 2 && !to_int(f[0], 0, 1, 10, &d)) ||
                !to_int(f.back(), 0, UINT32_MAX, 10, &mnm)) {
                bad_value(a, v, "[D:]V (drive 0|1; V mN m, a whole number in [0, 4294967295])");
            }
            for (long long k = 0; k < 2; ++k) {
                if (d < 0 || d == k) {
                    o.rated_mnm[k] = mnm;
                }
            }
        } else if (a == "--fixed-mapping") {
            const std::string v = val();
            long long d = 0;
            if (!to_int(v, 0, 1, 10, &d)) {
                bad_value(a, v, "D (drive 0|1)");
            }
            o.boot[d].fixed_mapping = true; // 0x1600/0x1A00/0x1A01 read-only
        } else if (a == "--sync-loss-ms") {
            const std::string v = val();
            long long ms = 0;
            if (!to_int(v, 1, 600000, 10, &ms)) {
                bad_value(a, v, "a whole number of ms in [1, 600000]");
            }
            o.boot[0].sync_loss_ms = o.boot[1].sync_loss_ms = static_cast<uint32_t>(ms);
        } else if (a == "--summary") {
            o.summary = val();
        } else if (a == "--heartbeat-stop") {
            o.inject.push_back(parse_injection(Injection::HeartbeatStop, a, val()));
        } else if (a == "--fault") {
            o.inject.push_back(parse_injection(Injection::Fault, a, val()));
        } else if (a == "--drop-tpdo") {
            o.inject.push_back(parse_injection(Injection::DropTpdo, a, val()));
        } else if (a == "--delay-tpdo") {
            o.inject.push_back(parse_injection(Injection::DelayTpdo, a, val()));
        } else if (a == "--late-tpdo") {
            Injection in = parse_injection(Injection::LateTpdo, a, val());
            in.arg = 1;
            o.inject.push_back(in);
        } else if (a == "--dup-tpdo") {
            o.inject.push_back(parse_injection(Injection::DupTpdo, a, val()));
        } else if (a == "--reverse-tpdo") {
            o.inject.push_back(parse_injection(Injection::ReverseTpdo, a, val()));
        } else if (a == "--encoder-jump") {
            o.inject.push_back(parse_injection(Injection::EncoderJump, a, val()));
        } else if (a == "--no-follow") {
            o.inject.push_back(parse_injection(Injection::NoFollow, a, val()));
        } else if (a == "--reject-mode" || a == "--boot-emcy" || a == "--reboot-at-sdo") {
            parse_boot_fault(o, a, val());
        } else {
            usage(("unknown option '" + a + "'").c_str());
        }
    }
    if (o.config.empty()) {
        usage("--config is required");
    }
    return o;
}

int open_can(const std::string &ifname)
{
    const int fd = socket(PF_CAN, SOCK_RAW | SOCK_NONBLOCK | SOCK_CLOEXEC, CAN_RAW);
    if (fd < 0) {
        std::fprintf(stderr, "wmr-sim-drives: %s: socket(PF_CAN): %s\n", ifname.c_str(), std::strerror(errno));
        return -1;
    }
    ifreq ifr{};
    if (ifname.size() >= sizeof ifr.ifr_name) {
        std::fprintf(stderr, "wmr-sim-drives: interface name '%s' too long\n", ifname.c_str());
        close(fd);
        return -1;
    }
    std::memcpy(ifr.ifr_name, ifname.c_str(), ifname.size());
    if (ioctl(fd, SIOCGIFINDEX, &ifr) < 0) {
        std::fprintf(stderr, "wmr-sim-drives: interface '%s': %s\n", ifname.c_str(), std::strerror(errno));
        close(fd);
        return -1;
    }
    sockaddr_can addr{};
    addr.can_family = AF_CAN;
    addr.can_ifindex = ifr.ifr_ifindex;
    const int one = 1;
    // the kernel's receive time of each frame: the drives' heartbeat consumer
    // times a heartbeat from its reception, as a drive's controller does, not
    // from when this process gets round to reading it
    (void)setsockopt(fd, SOL_SOCKET, SO_TIMESTAMPNS, &one, sizeof one);
    if (bind(fd, reinterpret_cast<sockaddr *>(&addr), sizeof addr) < 0) {
        std::fprintf(stderr, "wmr-sim-drives: bind '%s': %s\n", ifname.c_str(), std::strerror(errno));
        close(fd);
        return -1;
    }
    return fd;
}

struct Server {
    Options opt;
    wmr_params params{};
    wmr::sim::Plant *plant = nullptr;
    std::vector<wmr::sim::Cia402Drive> drives;
    int fd = -1;
    double dt_s = 0.001;
    uint64_t syncs = 0;
    uint64_t tx = 0, rx = 0, tx_dropped = 0, rx_other = 0;
    int64_t next_hb_ns[2] = {0, 0};
    bool hb_muted[2] = {false, false};
    uint32_t drop_left[2] = {0, 0};
    // delayed TPDOs: sent at SYNC `due`, before (or, `after`, behind) that SYNC's own
    struct Held {
        uint64_t due;
        bool after;
        std::vector<wmr::sim::CanFrame> frames;
    };
    std::vector<Held> held[2];
    uint32_t delay_left[2] = {0, 0}, delay_k[2] = {0, 0};
    bool late_next[2] = {false, false};
    uint32_t dup_left[2] = {0, 0};
    uint32_t reverse_left = 0;
    int32_t jump_counts[2] = {0, 0};
    bool was_operational = false;
    std::vector<wmr::sim::CanFrame> out;

    void send_all()
    {
        for (const auto &f : out) {
            can_frame cf{};
            cf.can_id = f.id;
            cf.len = f.dlc;
            std::memcpy(cf.data, f.data.data(), 8);
            const ssize_t n = send(fd, &cf, sizeof cf, MSG_DONTWAIT);
            if (n == static_cast<ssize_t>(sizeof cf)) {
                ++tx;
            } else {
                ++tx_dropped; // ENOBUFS / EAGAIN: dropped and counted, never blocking
            }
        }
        out.clear();
    }

    // The plant counts in [drive] encoder_counts_per_rev, drive i in its own
    // increments: scaled (the plant's counter is int32, well within int64 x 2^24)
    uint32_t drive_counts(unsigned i, int32_t plant_counts) const
    {
        const int64_t loop = params.drive.encoder_counts_per_rev;
        const int64_t own = params.drive.drive_counts_per_rev[i] != 0 ? params.drive.drive_counts_per_rev[i] : loop;
        return static_cast<uint32_t>(static_cast<uint64_t>(static_cast<int64_t>(plant_counts) * own / loop));
    }

    void feedback_from_plant()
    {
        for (unsigned i = 0; i < 2; ++i) {
            const int32_t sign = params.drive.motor_sign[i];
            const uint32_t pos = drive_counts(i, plant->encoder_counts(i));
            const int32_t p0 = sign < 0 ? static_cast<int32_t>(0u - pos) : static_cast<int32_t>(pos);
            // an injected encoder glitch: wraps like the counter itself
            const int32_t p = static_cast<int32_t>(static_cast<uint32_t>(p0) + static_cast<uint32_t>(jump_counts[i]));
            const int32_t v = sign * static_cast<int32_t>(drive_counts(i, plant->motor_velocity_counts_s(i)));
            drives[i].set_feedback(p, v);
        }
    }

    void torque_to_plant()
    {
        double tau[2];
        for (unsigned i = 0; i < 2; ++i) {
            tau[i] = static_cast<double>(params.drive.motor_sign[i]) * drives[i].torque_nm();
        }
        plant->apply_torque(tau);
    }

    void run_injections()
    {
        const double t = plant->time_s();
        for (auto &in : opt.inject) {
            if (in.done || t + 1e-12 < in.t_s) {
                continue;
            }
            in.done = true;
            const char *what = "";
            switch (in.kind) {
            case Injection::HeartbeatStop:
                hb_muted[in.drive] = true;
                what = "heartbeat stopped";
                break;
            case Injection::Fault:
                drives[in.drive].inject_fault(static_cast<uint16_t>(in.arg), out);
                what = "EMCY + Fault";
                break;
            case Injection::DropTpdo:
                drop_left[in.drive] = in.arg;
                what = "TPDOs dropped";
                break;
            case Injection::DelayTpdo:
                delay_left[in.drive] = in.count;
                delay_k[in.drive] = in.arg;
                what = "TPDOs delayed";
                break;
            case Injection::LateTpdo:
                late_next[in.drive] = true;
                what = "TPDOs sent after the next SYNC's";
                break;
            case Injection::DupTpdo:
                dup_left[in.drive] = in.arg;
                what = "TPDOs duplicated";
                break;
            case Injection::ReverseTpdo:
                reverse_left = in.arg;
                what = "TPDOs of both drives in reverse order";
                break;
            case Injection::EncoderJump:
                jump_counts[in.drive] += in.jump_counts;
                feedback_from_plant(); // this SYNC's TPDO1 already carries the jump
                what = "encoder jump";
                break;
            case Injection::NoFollow:
                drives[in.drive].set_following(false);
                what = "target ignored (statusword bit 12 clear)";
                break;
            }
            std::fprintf(stderr,
                         "wmr-sim-drives: inject t=%.6f s sync=%llu mono_ns=%lld drive=%u node=%u: %s (arg %u)\n", t,
                         static_cast<unsigned long long>(syncs), static_cast<long long>(mono_ns()), in.drive,
                         static_cast<unsigned>(drives[in.drive].node_id()), what, static_cast<unsigned>(in.arg));
        }
    }

    void on_sync()
    {
        ++syncs;
        for (auto &d : drives) {
            d.sync_apply(out);
        }
        if (opt.lockstep) {
            torque_to_plant();
            plant->advance(dt_s);
        } else {
            torque_to_plant(); // the plant keeps running on the wall clock with these torques
        }
        feedback_from_plant();
        run_injections();
        std::vector<wmr::sim::CanFrame> tp; // this SYNC's TPDOs, in sending order
        std::vector<wmr::sim::CanFrame> behind;
        for (unsigned i = 0; i < 2; ++i) {
            std::vector<wmr::sim::CanFrame> mine;
            drives[i].sync_transmit(mine);
            // frames held back for this SYNC
            for (auto it = held[i].begin(); it != held[i].end();) {
                if (it->due <= syncs) {
                    auto &dst = it->after ? behind : tp;
                    dst.insert(dst.end(), it->frames.begin(), it->frames.end());
                    it = held[i].erase(it);
                } else {
                    ++it;
                }
            }
            if (drop_left[i] > 0) {
                --drop_left[i];
                continue;
            }
            if (late_next[i]) {
                late_next[i] = false;
                held[i].push_back(Held{syncs + 1u, true, mine});
                continue;
            }
            if (delay_left[i] > 0) {
                --delay_left[i];
                held[i].push_back(Held{syncs + delay_k[i], false, mine});
                continue;
            }
            tp.insert(tp.end(), mine.begin(), mine.end());
            if (dup_left[i] > 0) {
                --dup_left[i];
                tp.insert(tp.end(), mine.begin(), mine.end());
            }
        }
        if (reverse_left > 0) {
            --reverse_left;
            std::reverse(tp.begin(), tp.end());
        }
        out.insert(out.end(), tp.begin(), tp.end());
        out.insert(out.end(), behind.begin(), behind.end());
    }

    void on_can(const can_frame &cf, int64_t rx_ns)
    {
        ++rx;
        if (cf.can_id & (CAN_ERR_FLAG | CAN_RTR_FLAG | CAN_EFF_FLAG)) {
            ++rx_other;
            return;
        }
        wmr::sim::CanFrame f;
        f.id = cf.can_id & CAN_SFF_MASK;
        f.dlc = cf.len <= 8 ? cf.len : 8;
        std::memcpy(f.data.data(), cf.data, f.dlc);
        // at the frame's own time: a watch that expired before it fires first
        // (a SYNC later than the SYNC watch allows is a loss, then a SYNC)
        for (unsigned i = 0; i < drives.size(); ++i) {
            watchdog(i, rx_ns);
        }
        if (f.id == 0x080u) {
            if (f.dlc <= 1) {
                on_sync();
            }
            return;
        }
        for (unsigned i = 0; i < drives.size(); ++i) {
            const uint32_t reboots = drives[i].reboots_done();
            drives[i].on_frame(f, out);
            if (drives[i].reboots_done() != reboots) {
                std::fprintf(stderr,
                             "wmr-sim-drives: inject boot mono_ns=%lld drive=%u node=%u: reboot after SDO reply %u "
                             "(%u of %u)\n",
                             static_cast<long long>(mono_ns()), i, static_cast<unsigned>(drives[i].node_id()),
                             static_cast<unsigned>(opt.boot[i].reboot_after_sdo),
                             static_cast<unsigned>(drives[i].reboots_done()),
                             static_cast<unsigned>(opt.boot[i].reboots));
            }
        }
    }

    // The drives' watches on the master (heartbeat consumer 0x1016, SYNC watch
    // 0x1006, RPDO deadline 0x1400:05; reaction 0x6007) run on the wall
    // clock: a dead master sends nothing that would run them.
    void watchdog(unsigned i, int64_t now)
    {
        const auto &d = drives[i];
        const unsigned expired = drives[i].tick(now, out);
        char what[96];
        if (expired & wmr::sim::watch_bit(wmr::sim::Watch::Heartbeat)) {
            std::snprintf(what, sizeof what, "no heartbeat of node %u for %u ms: EMCY 0x8130",
                          static_cast<unsigned>((d.consumer_heartbeat() >> 16) & 0xFFu),
                          static_cast<unsigned>(d.consumer_heartbeat() & 0xFFFFu));
            watch_event(i, now, "heartbeat", what);
        }
        if (expired & wmr::sim::watch_bit(wmr::sim::Watch::Sync)) {
            std::snprintf(what, sizeof what, "no SYNC for %.3f ms: EMCY 0x8100",
                          static_cast<double>(d.window_ns(wmr::sim::Watch::Sync)) / 1e6);
            watch_event(i, now, "SYNC loss", what);
        }
        if (expired & wmr::sim::watch_bit(wmr::sim::Watch::Rpdo)) {
            std::snprintf(what, sizeof what, "no RPDO1 for %u ms: EMCY 0x8250",
                          static_cast<unsigned>(d.rpdo_event_ms()));
            watch_event(i, now, "RPDO timeout", what);
        }
    }

    void watch_event(unsigned i, int64_t now, const char *kind, const char *what) const
    {
        std::fprintf(
            stderr, "wmr-sim-drives: %s event sync=%llu mono_ns=%lld drive=%u node=%u: %s, 0x6007 = %d -> %s\n", kind,
            static_cast<unsigned long long>(syncs), static_cast<long long>(now), i,
            static_cast<unsigned>(drives[i].node_id()), what, static_cast<int>(drives[i].abort_connection_option()),
            wmr::sim::power_state_name(drives[i].power()));
    }

    void heartbeats(int64_t now)
    {
        for (unsigned i = 0; i < 2; ++i) {
            const uint16_t ms = drives[i].heartbeat_ms();
            if (ms == 0) {
                next_hb_ns[i] = 0;
                continue;
            }
            if (next_hb_ns[i] == 0) {
                next_hb_ns[i] = now + static_cast<int64_t>(ms) * 1000000LL;
            }
            if (now >= next_hb_ns[i]) {
                if (!hb_muted[i]) {
                    out.push_back(drives[i].heartbeat());
                }
                next_hb_ns[i] += static_cast<int64_t>(ms) * 1000000LL;
                if (next_hb_ns[i] < now) {
                    next_hb_ns[i] = now + static_cast<int64_t>(ms) * 1000000LL;
                }
            }
        }
    }

    bool all_left_operational() const
    {
        return std::none_of(drives.begin(), drives.end(),
                            [](const auto &d) { return d.nmt() == wmr::sim::NmtState::Operational; });
    }

    int run()
    {
        const int64_t start = mono_ns();
        const int64_t end = opt.duration_s > 0.0 ? start + static_cast<int64_t>(opt.duration_s * 1e9) : INT64_MAX;
        const int64_t period_ns = static_cast<int64_t>(dt_s * 1e9);
        int64_t next_tick = start + period_ns;
        for (auto &d : drives) {
            d.power_on(out);
        }
        send_all();
        while (!g_stop) {
            const int64_t now = mono_ns();
            if (now >= end) {
                break;
            }
            if (!opt.lockstep) {
                while (now >= next_tick) {
                    plant->advance(dt_s);
                    next_tick += period_ns;
                }
                feedback_from_plant();
            }
            for (unsigned i = 0; i < 2; ++i) {
                watchdog(i, now);
            }
            heartbeats(now);
            send_all();
            int64_t wake = end;
            for (unsigned i = 0; i < 2; ++i) {
                if (next_hb_ns[i] != 0 && next_hb_ns[i] < wake) {
                    wake = next_hb_ns[i];
                }
                const int64_t expiry = drives[i].next_deadline_ns();
                if (expiry < INT64_MAX - 1000 && expiry + 1000 < wake) {
                    wake = expiry + 1000; // just past it: a watch fires on '>'
                }
            }
            if (!opt.lockstep && next_tick < wake) {
                wake = next_tick;
            }
            int64_t left = wake - now;
            if (left > 100000000LL) {
                left = 100000000LL; // look at signals at least every 100 ms
            }
            if (left < 0) {
                left = 0;
            }
            pollfd pfd{fd, POLLIN, 0};
            timespec ts{static_cast<time_t>(left / 1000000000LL), static_cast<long>(left % 1000000000LL)};
            const int pr = ppoll(&pfd, 1, &ts, nullptr);
            if (pr < 0 && errno != EINTR) {
                std::perror("wmr-sim-drives: ppoll");
                return 1;
            }
            for (int burst = 0; burst < 256; ++burst) {
                can_frame cf{};
                int64_t rx_ns = 0;
                const ssize_t n = recv_stamped(fd, &cf, &rx_ns);
                if (n < 0) {
                    if (errno != EAGAIN && errno != EWOULDBLOCK && errno != EINTR) {
                        std::perror("wmr-sim-drives: recv");
                        return 1;
                    }
                    break;
                }
                if (n == static_cast<ssize_t>(sizeof cf)) {
                    on_can(cf, rx_ns);
                }
                send_all();
            }
            bool any_op = false;
            for (const auto &d : drives) {
                any_op = any_op || d.nmt() == wmr::sim::NmtState::Operational;
            }
            was_operational = was_operational || any_op;
            if (opt.exit_on_stop && was_operational && all_left_operational()) {
                break;
            }
        }
        return 0;
    }

    void summary(double wall_s) const
    {
        const wmr::sim::Pose p = plant->pose();
        const wmr::sim::Plant::ContactStats &c = plant->contact_stats();
        char buf[1280];
        std::snprintf(
            buf, sizeof buf,
            "{\"mode\":\"%s\",\"syncs\":%llu,\"plant_time_s\":%.9f,\"wall_s\":%.6f,\"x_m\":%.9f,"
            "\"y_m\":%.9f,\"theta_rad\":%.9f,\"speed_m_s\":%.9f,\"rx_frames\":%llu,\"tx_frames\":%llu,"
            "\"tx_dropped\":%llu,\"rx_other\":%llu,\"sdo_aborts\":[%llu,%llu],\"power\":[\"%s\",\"%s\"],"
            "\"contact\":\"%s\",\"floor_friction\":%.6f,\"peak_friction_used\":[%.6f,%.6f],"
            "\"slip_distance_m\":[%.9f,%.9f],\"peak_slip_m_s\":[%.9f,%.9f],\"slip_dissipated_j\":%.6f,"
            "\"lift_events\":[%u,%u,%u,%u],\"min_normal_force_n\":%.3f,\"tipped\":%s,\"tip_time_s\":%.6f}\n",
            opt.lockstep ? "lockstep" : "realtime", static_cast<unsigned long long>(syncs), plant->time_s(), wall_s,
            p.x_m, p.y_m, p.theta_rad, plant->speed_m_s(), static_cast<unsigned long long>(rx),
            static_cast<unsigned long long>(tx), static_cast<unsigned long long>(tx_dropped),
            static_cast<unsigned long long>(rx_other), static_cast<unsigned long long>(drives[0].sdo_aborts()),
            static_cast<unsigned long long>(drives[1].sdo_aborts()), wmr::sim::power_state_name(drives[0].power()),
            wmr::sim::power_state_name(drives[1].power()),
            opt.plant.contact == wmr::sim::Contact::kSlipping ? "slipping" : "rolling", c.floor_friction,
            c.peak_friction_used[0], c.peak_friction_used[1], c.slip_distance_m[0], c.slip_distance_m[1],
            c.peak_slip_m_s[0], c.peak_slip_m_s[1], c.slip_dissipated_j, c.lift_events[0], c.lift_events[1],
            c.lift_events[2], c.lift_events[3], c.min_normal_force_n, plant->tipped() ? "true" : "false", c.tip_time_s);
        std::fputs(buf, stdout);
        std::fflush(stdout);
        if (!opt.summary.empty()) {
            FILE *f = std::fopen(opt.summary.c_str(), "w");
            if (f != nullptr) {
                std::fputs(buf, f);
                std::fclose(f);
            }
        }
    }
};

} // namespace

int main(int argc, char **argv)
{
    Server s;
    s.opt = parse(argc, argv);
    char err[WMR_ERR_LEN];
    if (wmr_config_load(s.opt.config.c_str(), &s.params, err, sizeof err) != 0) {
        std::fprintf(stderr, "wmr-sim-drives: %s\n", err);
        return 2;
    }
    // the robot the plant is (default: the drives' configuration)
    wmr_params plant_params = s.params;
    if (!s.opt.plant_config.empty() &&
        wmr_config_load(s.opt.plant_config.c_str(), &plant_params, err, sizeof err) != 0) {
        std::fprintf(stderr, "wmr-sim-drives: %s\n", err);
        return 2;
    }
    if (!(s.params.loop.rate_hz > 0.0)) {
        std::fprintf(stderr, "wmr-sim-drives: %s: [loop] rate_hz is %g\n", s.opt.config.c_str(), s.params.loop.rate_hz);
        return 2;
    }
    s.dt_s = 1.0 / s.params.loop.rate_hz;
    wmr::sim::PlantOptions po = s.opt.plant;
    po.seed = s.opt.seed;
    std::string perr;
    if (wmr::sim::Plant::validate(plant_params, po, &perr) != 0) {
        std::fprintf(stderr, "wmr-sim-drives: plant: %s\n", perr.c_str());
        return 2;
    }
    try {
        static wmr::sim::Plant plant(plant_params, po);
        s.plant = &plant;
    } catch (const std::exception &e) {
        std::fprintf(stderr, "wmr-sim-drives: %s: %s\n", s.opt.config.c_str(), e.what());
        return 2;
    }
    for (unsigned i = 0; i < 2; ++i) {
        wmr::sim::DriveSettings ds = s.opt.boot[i];
        ds.node_id = s.params.drive.node_id[i];
        ds.rated_torque_mnm = static_cast<uint32_t>(s.opt.rated_mnm[i]);
        // the drive counts in its own increments ([drive] encoder_counts_per_rev_right/_left)
        ds.encoder_counts_per_rev = s.params.drive.drive_counts_per_rev[i] != 0 ? s.params.drive.drive_counts_per_rev[i]
                                                                                : s.params.drive.encoder_counts_per_rev;
        ds.serial = 1000u + i;
        s.drives.emplace_back(ds);
    }
    s.fd = open_can(s.opt.iface);
    if (s.fd < 0) {
        return 1;
    }
    std::signal(SIGINT, on_signal);
    std::signal(SIGTERM, on_signal);
    const int64_t t0 = mono_ns();
    const int rc = s.run();
    s.summary(static_cast<double>(mono_ns() - t0) * 1e-9);
    close(s.fd);
    return rc;
}
