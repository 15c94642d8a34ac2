/*
 * wmr-controller's command line: cli.h is the contract, docs/control.md
 * ("Options") the user's description.
 */
#include "cli.h"

#include <errno.h>
#include <math.h>
#include <stdarg.h>
#include <stdlib.h>
#include <string.h>

#include "wmr/step.h"

__attribute__((format(printf, 3, 4))) static int fail(char *err, size_t err_len, const char *fmt, ...)
{
    if (err != NULL && err_len > 0u) {
        va_list ap;
        va_start(ap, fmt);
        (void)vsnprintf(err, err_len, fmt, ap);
        va_end(ap);
    }
    return -EINVAL;
}

void wmr_cli_usage(FILE *f)
{
    fprintf(f, "usage: wmr-controller --plan PLAN [options]\n"
               "       wmr-controller --ack-unclean-exit [--state-dir DIR]\n"
               "\n"
               "Runs the path-tracking controller of the torque-limited wheeled robot at a\n"
               "fixed rate: each cycle it reads the encoders from the HAL, computes the drive\n"
               "torques (dead-reckoning, PD on the point ahead of the axle, computed torque,\n"
               "on-board time scaling) and sends them, until the plan is done, a fault, the\n"
               "duration, or a signal (SIGHUP, SIGINT, SIGQUIT, SIGTERM: the next cycle sends zero\n"
               "torque and quick stop, logged, then the drives are stopped). SIGPIPE is ignored.\n"
               "\n"
               "  --plan PLAN         plan file from wmr-plan (a regular file), or builtin:paper (the\n"
               "                      paper's path, synthesised with the planar model: no planner needed)\n"
               "  --config FILE       robot configuration (INI, see config/default.ini);\n"
               "                      default: the built-in Table 1 values\n"
               "  --mode MODE         time scaling: off | paper | paper-exact | online |\n"
               "                      time-optimal (default: [control] scaling of the config)\n"
               "  --hal NAME[:ARG]    ideal            in-process simulated robot (default)\n"
               "                      ideal:LOAD_KG    the same with a different load than configured\n"
               "                      socketcan:IFACE  CiA 402 drives on a SocketCAN interface; one\n"
               "                      controller per interface (lock file $WMR_LOCK_DIR/wmr-can-IFACE.lock,\n"
               "                      default directory /run/lock)\n"
               "  --duration S        stop after S seconds, S in (0, 31536000] (one year)\n"
               "                      (default: when the plan is done, at most 600 s)\n"
               "  --rt                SCHED_FIFO at [loop] rt_priority and mlockall (needs CAP_SYS_NICE)\n"
               "  --free-run          no sleeping: next cycle as soon as the previous ends (lock-step\n"
               "                      simulation; dt is the nominal period)\n"
               "  --read-timeout-ms T how long the HAL may wait for the drives' feedback after the\n"
               "                      wake-up, T in (0, 10000] (default: half a period; with --free-run 100 ms)\n"
               "  --lcm URL           LCM URL for the log (default "
               "udpm://239.255.76.67:7667?ttl=0;\n"
               "                      file://PATH?mode=w writes an LCM log file, locked: one writer)\n"
               "  --no-log            no logging\n"
               "  --summary-json FILE write the exit summary as JSON too\n"
               "  --state-dir DIR     directory of the unclean-exit marker DIR/controller.running\n"
               "                      (default $STATE_DIRECTORY, else /var/lib/wmr). With socketcan the\n"
               "                      marker is always kept there; with ideal only when --state-dir is given\n"
               "  --ack-unclean-exit  print what the marker left by a run that did not end cleanly\n"
               "                      (crash, SIGKILL, power loss) says, remove it and exit 0\n"
               "  --help              this text\n"
               "\n"
               "An output (--lcm file://, --summary-json) must not name an input (--config,\n"
               "--plan) or the other output.\n"
               "Exit status: 0 when the plan was completed within [control] goal_tolerance_m of\n"
               "the goal (or --duration reached) without a fault, 1 on a controller fault or a\n"
               "completed run that ended farther from the goal, 2 on a usage or start-up error\n"
               "(also: the marker of an unclean exit is there, the robot's pose is unknown; see\n"
               "--ack-unclean-exit), 3 when a signal stopped the run (drives stopped; 1 if a fault\n"
               "came first). docs/control.md, \"Signals and exit status\".\n"
               "Example: wmr-controller --plan builtin:paper --mode online --hal ideal --no-log\n");
}

/* A scaling mode's name, or paper-exact: the paper mode with the plan's exact eta. */
static int parse_mode(const char *s, wmr_cli_options *o)
{
    wmr_scaling_mode m = WMR_SCALING_PAPER;
    const uint8_t exact = strcmp(s, "paper-exact") == 0;
    if (!exact && wmr_scaling_mode_parse(s, &m) != 0) {
        return -1;
    }
    o->scaling = m;
    o->paper_use_eta_exact = exact;
    return 0;
}

/* A number filling all of s, finite; -1 otherwise. */
static int parse_double(const char *s, double *out)
{
    char *end = NULL;
    const double v = strtod(s, &end);
    if (end == s || *end != '\0' || !isfinite(v)) {
        return -1;
    }
    *out = v;
    return 0;
}

static int parse_hal(const char *s, wmr_cli_options *o, char *err, size_t err_len)
{
    o->has_load = 0; /* the last --hal wins whole: nothing of an earlier one stays */
    o->load_mass_kg = 0.0;
    o->can_iface = NULL;
    if (strncmp(s, "ideal", 5) == 0 && (s[5] == '\0' || s[5] == ':')) {
        o->hal_kind = WMR_CLI_HAL_IDEAL;
        if (s[5] == ':') {
            if (parse_double(s + 6, &o->load_mass_kg) != 0 || !(o->load_mass_kg >= 0.0)) {
                return fail(err, err_len, "--hal = %s: expected ideal:LOAD_KG with LOAD_KG >= 0 (finite)", s);
            }
            o->has_load = 1;
        }
        return 0;
    }
    if (strncmp(s, "socketcan:", 10) == 0 && s[10] != '\0') {
        o->hal_kind = WMR_CLI_HAL_SOCKETCAN;
        o->can_iface = s + 10;
        return 0;
    }
    return fail(err, err_len, "--hal = %s: expected ideal, ideal:LOAD_KG or socketcan:IFACE", s);
}

/* file://PATH[?options] -> PATH (the logger's parse_file_url checks the options). */
static int parse_lcm(const char *url, wmr_cli_options *o, char *err, size_t err_len)
{
    o->lcm_url = url;
    o->lcm_file[0] = '\0';
    if (strncmp(url, "file://", 7) != 0) {
        return 0;
    }
    const char *p = url + 7;
    const char *q = strchr(p, '?');
    const size_t n = (q != NULL) ? (size_t)(q - p) : strlen(p);
    if (n == 0u || n >= sizeof o->lcm_file) {
        return fail(err, err_len, "--lcm = %s: file:// path %s", url, n == 0u ? "empty" : "too long");
    }
    memcpy(o->lcm_file, p, n);
    o->lcm_file[n] = '\0';
    return 0;
}

/* One option at argv[*i] (its value at argv[*i + 1]). */
static int parse_one(int argc, char *const argv[], int *i, wmr_cli_options *o, char *err, size_t err_len)
{
    const char *a = argv[*i];
    const char *v = (*i + 1 < argc) ? argv[*i + 1] : NULL;
    static const char *const flags[] = {"--rt", "--free-run", "--no-log", "--ack-unclean-exit"};
    int *const flag_fields[] = {&o->rt, &o->free_run, &o->no_log, &o->ack_unclean_exit};
    for (size_t k = 0; k < sizeof flags / sizeof flags[0]; ++k) {
        if (strcmp(a, flags[k]) == 0) {
            *flag_fields[k] = 1;
            return 0;
        }
    }
    static const char *const valued[] = {"--config",   "--plan",         "--mode",     "--hal",
                                         "--lcm",      "--summary-json", "--duration", "--read-timeout-ms",
                                         "--state-dir"};
    size_t k = 0;
    while (k < sizeof valued / sizeof valued[0] && strcmp(a, valued[k]) != 0) {
        ++k;
    }
    if (k == sizeof valued / sizeof valued[0]) {
        return fail(err, err_len, "unknown option '%s' (see --help)", a);
    }
    if (v == NULL) {
        return fail(err, err_len, "%s needs a value (see --help)", a);
    }
    ++*i;
    switch (k) {
    case 0: o->config = v; return 0;
    case 1: o->plan = v; return 0;
    case 2:
        o->mode = v;
        return parse_mode(v, o) == 0
                   ? 0
                   : fail(err, err_len, "--mode = %s: expected off, paper, paper-exact, online or time-optimal", v);
    case 3: o->hal = v; return parse_hal(v, o, err, err_len);
    case 4: return parse_lcm(v, o, err, err_len);
    case 5: o->summary_json = v; return 0;
    case 8:
        if (v[0] == '\0') {
            return fail(err, err_len, "--state-dir = '': expected a directory");
        }
        o->state_dir = v;
        return 0;
    case 6:
        if (parse_double(v, &o->duration_s) != 0 || !(o->duration_s > 0.0 && o->duration_s <= WMR_CLI_MAX_DURATION_S)) {
            o->duration_s = 0.0;
            return fail(err, err_len, "--duration = %s: expected seconds in (0, %.0f] (one year)", v,
                        WMR_CLI_MAX_DURATION_S);
        }
        return 0;
    default:
        if (parse_double(v, &o->read_timeout_ms) != 0 ||
            !(o->read_timeout_ms > 0.0 && o->read_timeout_ms <= WMR_CLI_MAX_READ_TIMEOUT_MS)) {
            o->read_timeout_ms = 0.0;
            return fail(err, err_len, "--read-timeout-ms = %s: expected (0, %.0f] ms", v, WMR_CLI_MAX_READ_TIMEOUT_MS);
        }
        return 0;
    }
}

size_t wmr_cli_outputs(const wmr_cli_options *o, wmr_cli_file out[2])
{
    size_t n = 0;
    if (o->lcm_file[0] != '\0' && !o->no_log) {
        out[n].option = "--lcm";
        out[n++].path = o->lcm_file;
    }
    if (o->summary_json != NULL) {
        out[n].option = "--summary-json";
        out[n++].path = o->summary_json;
    }
    return n;
}

size_t wmr_cli_inputs(const wmr_cli_options *o, wmr_cli_file in[2])
{
    size_t n = 0;
    if (o->config != NULL) {
        in[n].option = "--config";
        in[n++].path = o->config;
    }
    if (o->plan != NULL && !o->plan_builtin) {
        in[n].option = "--plan";
        in[n++].path = o->plan;
    }
    return n;
}

/* An output spelled as an input or as the other output (file_guard.h also
 * compares the files behind different spellings). */
static int check_same_names(const wmr_cli_options *o, char *err, size_t err_len)
{
    wmr_cli_file out[2], in[2];
    const size_t no = wmr_cli_outputs(o, out), ni = wmr_cli_inputs(o, in);
    for (size_t a = 0; a < no; ++a) {
        for (size_t b = 0; b < ni; ++b) {
            if (strcmp(out[a].path, in[b].path) == 0) {
                return fail(err, err_len, "%s %s and %s %s name the same file: the output would overwrite the input",
                            out[a].option, out[a].path, in[b].option, in[b].path);
            }
        }
    }
    if (no == 2u && strcmp(out[0].path, out[1].path) == 0) {
        return fail(err, err_len, "%s %s and %s %s name the same file: one output would overwrite the other",
                    out[0].option, out[0].path, out[1].option, out[1].path);
    }
    return 0;
}

int wmr_cli_parse(int argc, char *const argv[], wmr_cli_options *o, char *err, size_t err_len)
{
    memset(o, 0, sizeof *o);
    o->hal = "ideal";
    o->hal_kind = WMR_CLI_HAL_IDEAL;
    if (err != NULL && err_len > 0u) {
        err[0] = '\0';
    }
    for (int i = 1; i < argc; ++i) {
        if (strcmp(argv[i], "--help") == 0 || strcmp(argv[i], "-h") == 0) {
            return 1;
        }
        const int rc = parse_one(argc, argv, &i, o, err, err_len);
        if (rc != 0) {
            return rc;
        }
    }
    if (o->ack_unclean_exit) {
        return 0; /* acknowledges the marker only: no plan, nothing runs */
    }
    if (o->plan == NULL) {
        return fail(err, err_len, "--plan is required (a plan file, or builtin:paper; see --help)");
    }
    if (strncmp(o->plan, "builtin:", 8) == 0) {
        if (strcmp(o->plan + 8, "paper") != 0) {
            return fail(err, err_len, "--plan = %s: unknown built-in plan, expected builtin:paper", o->plan);
        }
        o->plan_builtin = 1;
    }
    return check_same_names(o, err, err_len);
}
