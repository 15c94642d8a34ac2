/*
 * wmr-controller's command line (docs/control.md, "Options"): parsed and
 * checked without touching a file, so that a fuzz target (tests/fuzz) can
 * run it. The checks that need the files themselves (same file under two
 * names, locks) are file_guard.h's.
 */
#ifndef WMR_APP_CLI_H
#define WMR_APP_CLI_H

#include <stddef.h>
#include <stdint.h>
#include <stdio.h>

#include "wmr/params.h"

#ifdef __cplusplus
extern "C" {
#endif

/* The largest --duration: one year. Its nanoseconds (3.2e16) fit int64_t
 * with a factor 290 of margin for the schedule's arithmetic. */
#define WMR_CLI_MAX_DURATION_S      31536000.0
/* --read-timeout-ms range (0, this] */
#define WMR_CLI_MAX_READ_TIMEOUT_MS 10000.0
/* Longest file:// path of --lcm (the logger's WMR_LOG_URL_MAX). */
#define WMR_CLI_PATH_MAX            1024u

typedef enum wmr_cli_hal_kind {
    WMR_CLI_HAL_IDEAL = 0,     /* in-process simulated robot */
    WMR_CLI_HAL_SOCKETCAN = 1, /* CiA 402 drives on a SocketCAN interface */
} wmr_cli_hal_kind;

/* The options. Strings point into argv (not copied), NULL when not given. */
typedef struct wmr_cli_options {
    const char *config;          /* --config FILE */
    const char *plan;            /* --plan PLAN (required) */
    int plan_builtin;            /* 1: --plan builtin:paper (no file) */
    const char *mode;            /* --mode as given; NULL: the config's */
    wmr_scaling_mode scaling;    /* --mode, valid when mode != NULL */
    uint8_t paper_use_eta_exact; /* --mode paper-exact */
    const char *hal;             /* --hal as given (default "ideal") */
    wmr_cli_hal_kind hal_kind;
    int has_load;           /* --hal ideal:LOAD_KG given */
    double load_mass_kg;    /* that load, >= 0 and finite [kg] */
    const char *can_iface;  /* --hal socketcan:IFACE: IFACE (non-empty) */
    double duration_s;      /* --duration, (0, WMR_CLI_MAX_DURATION_S]; 0: not given */
    double read_timeout_ms; /* --read-timeout-ms, (0, 10000]; 0: default */
    int rt, free_run, no_log;
    const char *lcm_url;             /* --lcm URL; NULL: the logger's default */
    char lcm_file[WMR_CLI_PATH_MAX]; /* the PATH of a file:// URL; "" otherwise */
    const char *summary_json;        /* --summary-json FILE */
    const char *state_dir;           /* --state-dir DIR (the unclean-exit marker's directory); NULL: not given */
    int ack_unclean_exit;            /* --ack-unclean-exit: remove the marker and exit (no --plan needed) */
} wmr_cli_options;

/* Parse argv[1..argc-1] into *o. Returns 0 (run), 1 (--help: print
 * wmr_cli_usage and exit 0) or -EINVAL: err holds "OPTION = VALUE: what was
 * expected" (nothing printed). Writes nothing but *o and err; O(argc). */
int wmr_cli_parse(int argc, char *const argv[], wmr_cli_options *o, char *err, size_t err_len);

/* The --help text. */
void wmr_cli_usage(FILE *f);

/* The outputs of *o that name files (--lcm file://, --summary-json) and the
 * inputs (--config, --plan file): up to 2 outputs and 2 inputs. For each,
 * the option name and the path. */
typedef struct wmr_cli_file {
    const char *option;
    const char *path;
} wmr_cli_file;
size_t wmr_cli_outputs(const wmr_cli_options *o, wmr_cli_file out[2]);
size_t wmr_cli_inputs(const wmr_cli_options *o, wmr_cli_file in[2]);

#ifdef __cplusplus
}
#endif

#endif
