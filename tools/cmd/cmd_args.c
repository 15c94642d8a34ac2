/*
 * wmr-cmd's command line: options, verbs and their operands (cmd_args.h).
 */
#include "cmd_args.h"

#include <errno.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "wmr/auth.h"
#include "wmr_command_t.h"

const char WMR_CMD_USAGE[] =
    "usage: wmr-cmd [--key FILE] [--timeout S] [--lcm-url URL] COMMAND\n"
    "  goal X,Y,DEG     drive to the pose (x_m, y_m, heading in degrees) in F\n"
    "  run PLAN         run the plan file (its CRC-32 is sent with its absolute path)\n"
    "  pause | resume | stop | estop | reset\n"
    "  pose X,Y,DEG     set the pose estimate\n"
    "  status [--watch] print one WMR_SERVICE message (--watch: every one, until interrupted)\n"
    "  keygen FILE      create a new key file (mode 0600; never overwrites)\n"
    "options:\n"
    "  --key FILE       the key (default " WMR_AUTH_DEFAULT_KEY_PATH ")\n"
    "  --timeout S      seconds to wait for the ack or the status (default 1)\n"
    "  --lcm-url URL    LCM URL (default: LCM's, udpm://239.255.76.67:7667?ttl=0)\n"
    "exit: 0 accepted, 1 rejected (the reason is printed), 2 usage or key error, 3 no answer in time\n";

typedef struct verb_entry {
    const char *name;
    int8_t kind; /* 0: not a command */
    int operand; /* 0 none, 1 pose, 2 path */
} verb_entry;

static const verb_entry VERBS[] = {
    {"goal", WMR_COMMAND_T_GOAL, 1},     {"run", WMR_COMMAND_T_RUN_PLAN, 2},  {"pause", WMR_COMMAND_T_PAUSE, 0},
    {"resume", WMR_COMMAND_T_RESUME, 0}, {"stop", WMR_COMMAND_T_STOP, 0},     {"estop", WMR_COMMAND_T_ESTOP, 0},
    {"reset", WMR_COMMAND_T_RESET, 0},   {"pose", WMR_COMMAND_T_SET_POSE, 1},
};
#define N_VERBS (sizeof VERBS / sizeof VERBS[0])

const char *wmr_cmd_kind_name(int8_t kind)
{
    static const char *const names[] = {"unknown", "goal",  "run-plan", "pause",   "resume",
                                        "stop",    "estop", "reset",    "set-pose"};
    return (kind >= 1 && kind <= 8) ? names[kind] : names[0];
}

__attribute__((format(printf, 3, 4))) static int usage_error(char *err, size_t err_len, const char *fmt, ...)
{
    if (err != NULL && err_len > 0u) {
        char msg[512];
        va_list ap;
        va_start(ap, fmt);
        (void)vsnprintf(msg, sizeof msg, fmt, ap);
        va_end(ap);
        (void)snprintf(err, err_len, "wmr-cmd: %s", msg);
    }
    return -EINVAL;
}

static int parse_double(const char *s, double *out)
{
    char *end = NULL;
    errno = 0;
    const double v = strtod(s, &end);
    if (end == s || *end != '\0' || errno != 0 || !isfinite(v)) {
        return -EINVAL;
    }
    *out = v;
    return 0;
}

/* "X,Y,DEG" -> x_m, y_m, theta_rad */
static int parse_pose(const char *verb, const char *s, double pose[3], char *err, size_t err_len)
{
    char buf[128];
    if (strlen(s) >= sizeof buf) {
        return usage_error(err, err_len, "%s: '%.100s...': too long; expected X,Y,DEG (e.g. 1.5,7,90)", verb, s);
    }
    memcpy(buf, s, strlen(s) + 1u);
    char *fields[4] = {buf, NULL, NULL, NULL};
    int n = 1;
    for (char *p = buf; *p != '\0' && n < 4; ++p) {
        if (*p == ',') {
            *p = '\0';
            fields[n++] = p + 1;
        }
    }
    double v[3];
    for (int i = 0; i < 3; ++i) {
        if (n != 3 || parse_double(fields[i], &v[i]) != 0) {
            return usage_error(err, err_len,
                               "%s: '%s': expected X,Y,DEG: three finite numbers (metres, metres, "
                               "degrees) separated by commas, e.g. 1.5,7,90",
                               verb, s);
        }
    }
    pose[0] = v[0];
    pose[1] = v[1];
    pose[2] = v[2] * (3.14159265358979323846 / 180.0);
    return 0;
}

static int parse_timeout(const char *s, double *out, char *err, size_t err_len)
{
    double v = 0.0;
    if (parse_double(s, &v) != 0 || !(v > 0.0) || v > WMR_CMD_MAX_TIMEOUT_S) {
        return usage_error(err, err_len, "--timeout: '%s': expected seconds in (0, %g]", s, WMR_CMD_MAX_TIMEOUT_S);
    }
    *out = v;
    return 0;
}

/* One option at argv[*i] (and its value); -EINVAL if unknown or without value. */
static int parse_option(int argc, char *const argv[], int *i, wmr_cmd_args *out, char *err, size_t err_len)
{
    const char *opt = argv[*i];
    if (strcmp(opt, "--help") == 0 || strcmp(opt, "-h") == 0) {
        out->verb = WMR_CMD_VERB_HELP;
        return 0;
    }
    const bool known = strcmp(opt, "--key") == 0 || strcmp(opt, "--timeout") == 0 || strcmp(opt, "--lcm-url") == 0;
    if (!known) {
        return usage_error(err, err_len, "unknown option '%s' (see --help)", opt);
    }
    if (*i + 1 >= argc || argv[*i + 1][0] == '\0') {
        return usage_error(err, err_len, "%s: expected a value after it", opt);
    }
    const char *val = argv[++*i];
    if (strcmp(opt, "--timeout") == 0) {
        return parse_timeout(val, &out->timeout_s, err, err_len);
    }
    if (strcmp(opt, "--key") == 0) {
        out->key_path = val;
    } else {
        out->lcm_url = val;
    }
    return 0;
}

static int parse_command(const verb_entry *v, int argc, char *const argv[], int i, wmr_cmd_args *out, char *err,
                         size_t err_len)
{
    out->verb = WMR_CMD_VERB_COMMAND;
    out->kind = v->kind;
    const int want = v->operand != 0 ? 1 : 0;
    if (argc - i - 1 != want) {
        return usage_error(err, err_len, "%s: %s", v->name,
                           v->operand == 1   ? "expected one operand X,Y,DEG (e.g. 1.5,7,90)"
                           : v->operand == 2 ? "expected one operand: the plan file"
                                             : "expected no operand");
    }
    if (v->operand == 1) {
        return parse_pose(v->name, argv[i + 1], out->pose, err, err_len);
    }
    if (v->operand == 2) {
        if (argv[i + 1][0] == '\0') {
            return usage_error(err, err_len, "%s: '%s': expected a plan file", v->name, argv[i + 1]);
        }
        out->plan_path = argv[i + 1];
    }
    return 0;
}

static int parse_other_verb(const char *name, int argc, char *const argv[], int i, wmr_cmd_args *out, char *err,
                            size_t err_len)
{
    const int rest = argc - i - 1;
    if (strcmp(name, "status") == 0) {
        out->verb = WMR_CMD_VERB_STATUS;
        if (rest == 1 && strcmp(argv[i + 1], "--watch") == 0) {
            out->watch = true;
            return 0;
        }
        return rest == 0 ? 0 : usage_error(err, err_len, "status: '%s': expected nothing or --watch", argv[i + 1]);
    }
    if (strcmp(name, "keygen") == 0) {
        out->verb = WMR_CMD_VERB_KEYGEN;
        if (rest != 1 || argv[i + 1][0] == '\0') {
            return usage_error(err, err_len, "keygen: expected one operand: the new key file");
        }
        out->keygen_path = argv[i + 1];
        return 0;
    }
    return usage_error(err, err_len, "unknown command '%s' (see --help)", name);
}

int wmr_cmd_parse(int argc, char *const argv[], wmr_cmd_args *out, char *err, size_t err_len)
{
    *out = (wmr_cmd_args){.key_path = WMR_AUTH_DEFAULT_KEY_PATH, .timeout_s = WMR_CMD_DEFAULT_TIMEOUT_S};
    int i = 1;
    for (; i < argc && argv[i][0] == '-'; ++i) {
        const int rc = parse_option(argc, argv, &i, out, err, err_len);
        if (rc != 0 || out->verb == WMR_CMD_VERB_HELP) {
            return rc;
        }
    }
    if (i >= argc) {
        return usage_error(err, err_len,
                           "expected a command (goal, run, pause, resume, stop, estop, reset, pose, "
                           "status, keygen; see --help)");
    }
    out->verb_name = argv[i];
    for (size_t k = 0; k < N_VERBS; ++k) {
        if (strcmp(argv[i], VERBS[k].name) == 0) {
            return parse_command(&VERBS[k], argc, argv, i, out, err, err_len);
        }
    }
    return parse_other_verb(argv[i], argc, argv, i, out, err, err_len);
}
