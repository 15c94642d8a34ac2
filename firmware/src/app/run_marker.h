/*
 * The unclean-exit marker (docs/control.md, "Restart safety"): a file
 * DIR/controller.running that a run creates before the HAL starts and removes
 * only after it brought the drives to the safe state itself. A marker found at
 * start means the last run ended otherwise (crash, SIGKILL, power loss): the
 * robot stands at an unknown pose and the controller refuses to move until an
 * operator acknowledges it (wmr-controller --ack-unclean-exit).
 */
#ifndef WMR_APP_RUN_MARKER_H
#define WMR_APP_RUN_MARKER_H
#include <stddef.h>

#ifdef __cplusplus
extern "C" {
#endif

/* The marker's file name inside the state directory. */
#define WMR_RUN_MARKER_NAME     "controller.running"
/* Room for a marker path and for its text. */
#define WMR_RUN_MARKER_PATH_MAX 4096u
#define WMR_RUN_MARKER_TEXT_MAX 2048u

/* The state directory: dir if not NULL, else the first entry of
 * $STATE_DIRECTORY (systemd's StateDirectory=, ':'-separated), else
 * /var/lib/wmr. Writes DIR/controller.running into path. 0, or -ENAMETOOLONG. */
int wmr_run_marker_path(const char *dir, char *path, size_t path_len);

/* Reads the marker at path into text (NUL-terminated, cut at text_len - 1).
 * 0: read; -ENOENT: no marker; another negative errno: unreadable. */
int wmr_run_marker_read(const char *path, char *text, size_t text_len);

/* Creates the marker at path (O_EXCL: an existing one is never overwritten),
 * writes "pid", "start_time" (UTC), "plan" and "hal" lines, fsyncs it and its
 * directory. 0, or a negative errno (-EEXIST: a marker is there); err names
 * the file and the cause. */
int wmr_run_marker_create(const char *path, const char *plan, const char *hal, char *err, size_t err_len);

/* Removes the marker and fsyncs its directory. 0, or a negative errno
 * (-ENOENT: there was none); err names the file and the cause. */
int wmr_run_marker_remove(const char *path, char *err, size_t err_len);

#ifdef __cplusplus
}
#endif
#endif
