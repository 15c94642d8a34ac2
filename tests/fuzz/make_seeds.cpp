// Writes the seed inputs of the fuzz targets (valid inputs of every kind) into
// DIR/<target>/seed-*: fuzz_make_seeds DIR [CONFIG_DIR]. Deterministic: the
// files in tests/fuzz/corpus/*/seed-* are its output (rerun it when a format
// changes). Seeds of a target are in that target's input format (see the
// comment at the top of each fuzz_<target>.cpp).
#include <cerrno>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include "fuzz_frames.h"
#include "wmr/canopen.h"
#include "wmr/config.h"
#include "wmr/plan.h"
#include "wmr/plan_synth.h"

namespace fs = std::filesystem;
using Bytes = std::vector<std::uint8_t>;

namespace {

int g_failures = 0;

void write(const fs::path &dir, const std::string &name, const Bytes &b)
{
    fs::create_directories(dir);
    std::ofstream out(dir / name, std::ios::binary | std::ios::trunc);
    out.write(reinterpret_cast<const char *>(b.data()), static_cast<std::streamsize>(b.size()));
    if (!out) {
        std::fprintf(stderr, "%s: cannot write\n", (dir / name).c_str());
        ++g_failures;
    }
}

Bytes text_bytes(const std::string &s)
{
    return Bytes(s.begin(), s.end());
}

void add(Bytes *b, const wmr_can_frame &f)
{
    std::uint8_t rec[wmr_fuzz::kFrameRecordBytes];
    wmr_fuzz::frame_to(f, rec);
    b->insert(b->end(), rec, rec + sizeof rec);
}

// ---- plan ----
void plan_seed(const fs::path &dir, const std::string &name, const wmr_synth_spec &spec)
{
    wmr_params p;
    wmr_config_defaults(&p);
    std::vector<wmr_plan_sample> storage(spec.sample_count);
    wmr_plan plan;
    char err[WMR_ERR_LEN];
    if (wmr_synth_plan(&p, &spec, storage.data(), storage.size(), &plan, err, sizeof err) != 0) {
        std::fprintf(stderr, "plan seed %s: %s\n", name.c_str(), err);
        ++g_failures;
        return;
    }
    Bytes b(wmr_plan_file_size(plan.header.sample_count));
    if (wmr_plan_serialize(&plan.header, plan.samples, b.data(), b.size()) != static_cast<long>(b.size())) {
        std::fprintf(stderr, "plan seed %s: serialize failed\n", name.c_str());
        ++g_failures;
        return;
    }
    write(dir, name, b);
}

void plan_seeds(const fs::path &dir)
{
    wmr_synth_spec s;
    wmr_synth_paper_spec(&s, 24);
    plan_seed(dir, "seed-paper-24.plan", s);
    s.with_optimal = 1;
    plan_seed(dir, "seed-paper-24-optimal.plan", s);

    std::memset(&s, 0, sizeof s);
    s.kind = WMR_SYNTH_LINE;
    s.length_m = 1.0;
    s.duration_s = 2.0;
    s.accel_time_s = 0.5;
    s.sample_count = 2;
    plan_seed(dir, "seed-line-2.plan", s);

    s.kind = WMR_SYNTH_ARC;
    s.curvature_1_m = 0.5;
    s.length_m = 2.0;
    s.duration_s = 4.0;
    s.sample_count = 9;
    s.start_pose[2] = 0.3;
    plan_seed(dir, "seed-arc-9.plan", s);
}

// ---- config ----
void config_seeds(const fs::path &dir, const fs::path &config_dir)
{
    for (const char *name : {"default.ini", "load20.ini"}) {
        std::ifstream in(config_dir / name, std::ios::binary);
        const Bytes b((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
        if (b.empty()) {
            std::fprintf(stderr, "%s: missing or empty\n", (config_dir / name).c_str());
            ++g_failures;
            continue;
        }
        write(dir, std::string("seed-") + name, b);
    }
    write(dir, "seed-empty.ini", Bytes{});
    write(dir, "seed-control.ini", text_bytes("[control]\nscaling = time-optimal\nkp_1_s2 = 16\nkd_1_s = 8\n"));
    write(dir, "seed-drive.ini",
          text_bytes("[drive]\nmode = pt\nnode_id_right = 5\nnode_id_left = 6\nmotor_sign_left = -1\n"));
    write(dir, "seed-loop.ini", text_bytes("; comment\n[loop]\nrate_hz = 500\nrt_priority = 50\n"));
    write(dir, "seed-robot.ini", text_bytes("[robot]\nload_mass_kg = 20\ntau_max_nm = 25\ntau_min_nm = -25\n"));
    // Lines at inih's line limit (config.c, longest_line: 197 bytes): one
    // too long, whose tail past the buffer reads as a key, and the longest
    // accepted, with LF and CRLF.
    const std::string tail = "tau_max_nm = 25";
    write(dir, "seed-long-line.ini", text_bytes("[robot]\n;" + std::string(213 - tail.size(), 'x') + tail + "\n"));
    write(dir, "seed-longest-line.ini",
          text_bytes("[robot]\r\n;" + std::string(196, 'x') + "\r\ntau_max_nm = 25" + std::string(180, ' ') + "\r\n"));
}

// ---- CAN frames ----
void canopen_seeds(const fs::path &dir)
{
    wmr_can_frame f;
    Bytes all;
    auto one = [&](const std::string &name) {
        Bytes b;
        add(&b, f);
        write(dir, name, b);
        add(&all, f);
    };
    wmr_nmt_encode(&f, WMR_NMT_START, 1);
    one("seed-nmt");
    wmr_sync_encode(&f);
    one("seed-sync");
    wmr_heartbeat_encode(&f, 2, WMR_NMT_STATE_OPERATIONAL);
    one("seed-heartbeat");
    wmr_emcy e{};
    e.node_id = 1;
    e.error_code = 0x2310;
    e.error_register = 0x03;
    e.manufacturer[0] = 0x11;
    wmr_emcy_encode(&f, &e);
    one("seed-emcy");
    wmr_sdo s{};
    s.node_id = 2;
    s.index = 0x6060;
    s.kind = WMR_SDO_DOWNLOAD_REQ;
    s.size = 1;
    s.value = 10;
    wmr_sdo_encode(&f, &s, 1);
    one("seed-sdo-download-req");
    s.kind = WMR_SDO_DOWNLOAD_RESP;
    s.size = 0;
    s.value = 0;
    wmr_sdo_encode(&f, &s, 0);
    one("seed-sdo-download-resp");
    s.kind = WMR_SDO_UPLOAD_REQ;
    s.index = 0x6076;
    wmr_sdo_encode(&f, &s, 1);
    one("seed-sdo-upload-req");
    s.kind = WMR_SDO_UPLOAD_RESP;
    s.size = 4;
    s.value = 10000;
    wmr_sdo_encode(&f, &s, 0);
    one("seed-sdo-upload-resp");
    s.kind = WMR_SDO_ABORT;
    s.size = 0;
    s.value = WMR_SDO_ABORT_NO_OBJECT;
    wmr_sdo_encode(&f, &s, 0);
    one("seed-sdo-abort");
    wmr_rpdo1 r{};
    r.controlword = WMR_CW_ENABLE_OPERATION;
    r.target_torque_permille = -250;
    wmr_rpdo1_encode(&f, 1, &r);
    one("seed-rpdo1");
    wmr_tpdo1 t{};
    t.statusword = 0x0627;
    t.position_counts = -123456;
    wmr_tpdo1_encode(&f, 2, &t);
    one("seed-tpdo1");
    wmr_tpdo2_encode(&f, 1, 40000);
    one("seed-tpdo2");
    std::memset(&f, 0, sizeof f);
    f.id = WMR_CAN_ERR_FLAG | WMR_CAN_ERR_BUSOFF;
    f.dlc = 8;
    one("seed-error-busoff");
    f.id = WMR_CAN_ERR_FLAG | WMR_CAN_ERR_CRTL;
    f.data[1] = WMR_CAN_ERR_CRTL_RX_PASSIVE;
    f.data[6] = 130;
    f.data[7] = 2;
    one("seed-error-passive");
    write(dir, "seed-all", all);
}

// ---- the master: a healthy boot to Operation enabled, then cycles ----
struct Script {
    Bytes b;
    void op(unsigned code, unsigned advance_ms, const wmr_can_frame *f = nullptr, const std::uint8_t *raw = nullptr)
    {
        b.push_back(static_cast<std::uint8_t>((advance_ms << 3u) | code));
        std::uint8_t rec[wmr_fuzz::kFrameRecordBytes] = {};
        if (f != nullptr) {
            wmr_fuzz::frame_to(*f, rec);
        } else if (raw != nullptr) {
            std::memcpy(rec, raw, sizeof rec);
        }
        b.insert(b.end(), rec, rec + sizeof rec);
    }
    void answer(unsigned drive, bool bootup)
    {
        std::uint8_t rec[wmr_fuzz::kFrameRecordBytes] = {};
        rec[0] = static_cast<std::uint8_t>(drive | (bootup ? 2u : 0u));
        op(2, 0, nullptr, rec);
    }
    void command(float t0, float t1, bool quick_stop)
    {
        std::uint8_t rec[wmr_fuzz::kFrameRecordBytes] = {};
        std::memcpy(rec, &t0, sizeof t0);
        rec[4] = quick_stop ? 1 : 0;
        std::memcpy(rec + 5, &t1, sizeof t1);
        op(6, 0, nullptr, rec);
    }
    void cycle(std::uint16_t statusword, std::int32_t pos, bool heartbeat)
    {
        op(4, 1); // 1 ms later: SYNC
        for (std::uint8_t node = 1; node <= 2; ++node) {
            wmr_can_frame f;
            wmr_tpdo1 t{};
            t.statusword = statusword;
            t.position_counts = pos * node;
            wmr_tpdo1_encode(&f, node, &t);
            op(0, 0, &f);
            wmr_tpdo2_encode(&f, node, 1000 * node);
            op(1, 0, &f);
            if (heartbeat) {
                wmr_heartbeat_encode(&f, node, WMR_NMT_STATE_OPERATIONAL);
                op(1, 0, &f);
            }
        }
        op(5, 0); // collect
    }
    void boot()
    {
        answer(0, true);
        answer(1, true);
        for (int k = 0; k < 24; ++k) {
            answer(0, false);
            answer(1, false);
        }
        op(3, 1); // poll
    }
};

void master_seeds(const fs::path &dir)
{
    Script s;
    s.boot();
    const std::uint16_t walk[] = {0x0040, 0x0021, 0x0023, 0x0027};
    int c = 0;
    for (std::uint16_t sw : walk) {
        for (int k = 0; k < 3; ++k, ++c) {
            s.cycle(sw, c * 10, c % 20 == 0);
            s.command(0.0f, 0.0f, false);
        }
    }
    for (int k = 0; k < 30; ++k, ++c) {
        s.cycle(0x0027, c * 10, c % 20 == 0);
        s.command(1.5f, -2.0f, false);
    }
    write(dir, "seed-boot-operational", s.b);

    Script stop = s;
    stop.op(7, 0); // request_stop: quick stop, disable voltage, pre-operational
    for (int k = 0; k < 10; ++k, ++c) {
        stop.cycle(k < 3 ? 0x0007 : 0x0040, c * 10, false);
        stop.command(0.0f, 0.0f, false);
    }
    write(dir, "seed-boot-stop", stop.b);

    Script fault = s;
    wmr_can_frame f;
    wmr_emcy e{};
    e.node_id = 2;
    e.error_code = 0x4310; // temperature
    wmr_emcy_encode(&f, &e);
    fault.op(0, 0, &f);
    for (int k = 0; k < 5; ++k, ++c) {
        fault.cycle(0x0008, c * 10, false);
        fault.command(3.0f, 3.0f, false);
    }
    write(dir, "seed-boot-emcy-fault", fault.b);

    Script qs = s;
    qs.command(std::nanf(""), 1.0f, false);
    qs.cycle(0x0007, c * 10, false);
    qs.command(1.0f, 1.0f, true);
    write(dir, "seed-boot-nan-torque", qs.b);

    Script silent; // boot-ups only, then nothing: SDO timeout
    silent.answer(0, true);
    silent.answer(1, true);
    silent.op(3, 31);
    silent.op(3, 31);
    silent.op(3, 31);
    silent.op(3, 31);
    write(dir, "seed-sdo-timeout", silent.b);
}

// wmr-controller command lines (fuzz_cli.cpp: NUL-separated arguments):
// the documented uses, and one refusal of each check.
void cli_seeds(const fs::path &dir)
{
    const struct {
        const char *name;
        std::vector<std::string> args;
    } lines[] = {
        {"seed-paper-ideal", {"--plan", "builtin:paper", "--mode", "online", "--hal", "ideal", "--no-log"}},
        {"seed-every-option",
         {"--config", "config/default.ini", "--plan", "/var/lib/wmr/run.plan", "--mode", "paper-exact", "--hal",
          "socketcan:can0", "--duration", "12.5", "--rt", "--free-run", "--read-timeout-ms", "2", "--lcm",
          "file:///var/log/wmr/run.lcmlog?mode=a&flush_s=0", "--summary-json", "/var/log/wmr/summary.json"}},
        {"seed-load", {"--plan", "builtin:paper", "--hal", "ideal:20", "--lcm", "udpm://239.255.76.67:7667?ttl=0"}},
        {"seed-help", {"--plan", "x", "--help"}},
        {"seed-duration-inf", {"--plan", "builtin:paper", "--duration", "inf"}},
        {"seed-duration-max", {"--plan", "builtin:paper", "--duration", "31536000"}},
        {"seed-output-is-input", {"--plan", "p.plan", "--lcm", "file://p.plan?mode=w"}},
        {"seed-outputs-same", {"--plan", "builtin:paper", "--lcm", "file://s.json", "--summary-json", "s.json"}},
        {"seed-missing-value", {"--plan", "builtin:paper", "--mode"}},
        {"seed-unknown-builtin", {"--plan", "builtin:other"}},
        {"seed-ack-unclean-exit", {"--ack-unclean-exit", "--state-dir", "/var/lib/wmr"}},
        {"seed-state-dir-empty", {"--plan", "builtin:paper", "--hal", "socketcan:can0", "--state-dir", ""}},
    };
    for (const auto &l : lines) {
        std::string s;
        for (const std::string &a : l.args) {
            s += a;
            s.push_back('\0');
        }
        write(dir, l.name, text_bytes(s));
    }
}

} // namespace

int main(int argc, char **argv)
{
    if (argc < 2) {
        std::fprintf(stderr, "usage: %s CORPUS_DIR [CONFIG_DIR]\n", argv[0]);
        return 2;
    }
    const fs::path root(argv[1]);
    const fs::path config_dir(argc > 2 ? argv[2] : WMR_CONFIG_DIR);
    plan_seeds(root / "plan");
    config_seeds(root / "config", config_dir);
    canopen_seeds(root / "canopen");
    master_seeds(root / "cia402_master");
    cli_seeds(root / "cli");
    std::printf("seeds written under %s (%d failures)\n", root.c_str(), g_failures);
    return g_failures == 0 ? 0 : 1;
}
