/*
 * wmr-cmd's command line (tools/cmd/cmd_args.c): parsed and checked, no I/O.
 * docs/service.md, "wmr-cmd".
 */
#ifndef WMR_CMD_ARGS_H
#define WMR_CMD_ARGS_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#define WMR_CMD_EXIT_ACCEPTED  0
#define WMR_CMD_EXIT_REJECTED  1
#define WMR_CMD_EXIT_USAGE     2 /* usage, key, plan or LCM set-up errors */
#define WMR_CMD_EXIT_NO_ANSWER 3

#define WMR_CMD_DEFAULT_TIMEOUT_S 1.0
#define WMR_CMD_MAX_TIMEOUT_S     3600.0

typedef enum wmr_cmd_verb {
    WMR_CMD_VERB_COMMAND = 0, /* a command_t: kind says which */
    WMR_CMD_VERB_STATUS = 1,  /* print WMR_SERVICE */
    WMR_CMD_VERB_KEYGEN = 2,  /* create a key file */
    WMR_CMD_VERB_HELP = 3,
} wmr_cmd_verb;

typedef struct wmr_cmd_args {
    const char *key_path; /* --key, default WMR_AUTH_DEFAULT_KEY_PATH */
    double timeout_s;     /* --timeout, (0, WMR_CMD_MAX_TIMEOUT_S] */
    const char *lcm_url;  /* --lcm-url, NULL: LCM's default */
    wmr_cmd_verb verb;
    const char *verb_name; /* as typed: "goal", "run", ... */
    int8_t kind;           /* WMR_COMMAND_T_* for WMR_CMD_VERB_COMMAND */
    double pose[3];        /* goal, pose: x_m, y_m, theta_rad */
    const char *plan_path; /* run: as typed */
    const char *keygen_path;
    bool watch; /* status --watch */
} wmr_cmd_args;

/* The usage text (for --help and after a usage error). */
extern const char WMR_CMD_USAGE[];

/* The name of a command kind ("goal", ..., "set-pose"), "unknown" otherwise. */
const char *wmr_cmd_kind_name(int8_t kind);

/* Parse argv (argv[0] is the program). Returns 0, or -EINVAL with one
 * message in err naming the argument and what was expected. */
int wmr_cmd_parse(int argc, char *const argv[], wmr_cmd_args *out, char *err, size_t err_len);

#endif /* WMR_CMD_ARGS_H */
