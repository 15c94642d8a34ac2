// libFuzzer target: wmr-controller's command line (wmr_cli_parse,
// firmware/src/app/cli.c; contract cli.h). The input is the argument list
// after the program name, NUL-separated ("--plan\0builtin:paper\0--rt"); a
// trailing NUL is optional; at most 64 arguments are taken.
//
// Properties:
//  - no crash, no undefined behaviour, no read past an argument (ASan);
//  - the result is 0, 1 (--help) or -EINVAL, and parsing the same argv twice
//    gives the same options;
//  - on -EINVAL err is a non-empty, NUL-terminated message;
//  - on 0 every option is within its documented range (0 is "not given",
//    compared as >= 0 && <= 0 for -Wfloat-equal): a plan, --duration
//    0 or in (0, one year], --read-timeout-ms 0 or in (0, 10000], a load
//    finite and >= 0, a non-empty CAN interface, the file:// path of --lcm
//    exactly the URL's path part, no output spelled as an input, and every
//    string pointing into argv.
#include <cerrno>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

#include "cli.h"
#include "fuzz_check.h"

namespace {

bool in_argv(const char *p, const std::vector<char *> &argv)
{
    for (char *a : argv) {
        if (p >= a && p <= a + std::strlen(a)) {
            return true;
        }
    }
    return false;
}

void check_ok(const wmr_cli_options &o, const std::vector<char *> &argv)
{
    WMR_FUZZ_CHECK(o.state_dir == nullptr || (o.state_dir[0] != '\0' && in_argv(o.state_dir, argv)));
    if (o.ack_unclean_exit) {
        return; /* acknowledges the marker only: nothing else is checked or used */
    }
    WMR_FUZZ_CHECK(o.plan != nullptr && in_argv(o.plan, argv));
    WMR_FUZZ_CHECK(o.plan_builtin == (std::strcmp(o.plan, "builtin:paper") == 0));
    WMR_FUZZ_CHECK((o.duration_s >= 0.0 && o.duration_s <= 0.0) ||
                   (o.duration_s > 0.0 && o.duration_s <= WMR_CLI_MAX_DURATION_S));
    WMR_FUZZ_CHECK((o.read_timeout_ms >= 0.0 && o.read_timeout_ms <= 0.0) ||
                   (o.read_timeout_ms > 0.0 && o.read_timeout_ms <= WMR_CLI_MAX_READ_TIMEOUT_MS));
    WMR_FUZZ_CHECK(!o.has_load || (std::isfinite(o.load_mass_kg) && o.load_mass_kg >= 0.0));
    WMR_FUZZ_CHECK(o.hal != nullptr);
    if (o.hal_kind == WMR_CLI_HAL_SOCKETCAN) {
        WMR_FUZZ_CHECK(o.can_iface != nullptr && o.can_iface[0] != '\0' && in_argv(o.can_iface, argv));
    } else {
        WMR_FUZZ_CHECK(o.hal_kind == WMR_CLI_HAL_IDEAL && o.can_iface == nullptr);
    }
    if (o.lcm_url != nullptr && std::strncmp(o.lcm_url, "file://", 7) == 0) {
        const std::string url(o.lcm_url + 7);
        WMR_FUZZ_CHECK(!url.empty() && url.substr(0, url.find('?')) == o.lcm_file);
    } else {
        WMR_FUZZ_CHECK(o.lcm_file[0] == '\0');
    }
    wmr_cli_file out[2], in[2];
    const std::size_t no = wmr_cli_outputs(&o, out), ni = wmr_cli_inputs(&o, in);
    WMR_FUZZ_CHECK(no <= 2u && ni <= 2u);
    for (std::size_t a = 0; a < no; ++a) {
        for (std::size_t b = 0; b < ni; ++b) {
            WMR_FUZZ_CHECK(std::strcmp(out[a].path, in[b].path) != 0);
        }
    }
    WMR_FUZZ_CHECK(no < 2u || std::strcmp(out[0].path, out[1].path) != 0);
}

} // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t *data, std::size_t size)
{
    std::vector<std::string> args;
    std::string cur;
    for (std::size_t i = 0; i < size && args.size() < 64u; ++i) {
        if (data[i] == 0u) {
            args.push_back(cur);
            cur.clear();
        } else {
            cur.push_back(static_cast<char>(data[i]));
        }
    }
    if (!cur.empty() && args.size() < 64u) {
        args.push_back(cur);
    }
    std::string prog = "wmr-controller";
    std::vector<char *> argv;
    argv.push_back(&prog[0]);
    for (std::string &a : args) {
        argv.push_back(&a[0]);
    }
    const int argc = static_cast<int>(argv.size());
    argv.push_back(nullptr);

    wmr_cli_options o, again;
    char err[512];
    std::memset(err, 0x5A, sizeof err);
    const int rc = wmr_cli_parse(argc, argv.data(), &o, err, sizeof err);
    WMR_FUZZ_CHECK(rc == 0 || rc == 1 || rc == -EINVAL);
    char err2[512];
    WMR_FUZZ_CHECK(wmr_cli_parse(argc, argv.data(), &again, err2, sizeof err2) == rc);
    WMR_FUZZ_CHECK(std::memcmp(static_cast<const void *>(&o), static_cast<const void *>(&again), sizeof o) == 0);
    if (rc == -EINVAL) {
        WMR_FUZZ_CHECK(std::memchr(err, '\0', sizeof err) != nullptr);
        WMR_FUZZ_CHECK(err[0] != '\0');
        WMR_FUZZ_CHECK(std::strcmp(err, err2) == 0);
        return 0;
    }
    if (rc == 0) {
        check_ok(o, argv);
    }
    return 0;
}
