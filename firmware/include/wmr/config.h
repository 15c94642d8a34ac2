/*
 * Robot configuration files (INI, parsed with inih).
 *
 * A file sets any subset of the keys listed in config/default.ini; keys it
 * does not set keep the built-in defaults (the robot of Table 1). Every key
 * is checked against its range; an unknown section or key, a malformed
 * number or an out-of-range value is an error that names the file, the line,
 * the key and the value. On error *out is left untouched (nothing is
 * half-applied).
 *
 * Lines: at most 197 bytes (ASCII characters), not counting the line end ("\n" or
 * "\r\n"); that is inih's line buffer (ini_max_line, 200 bytes in Debian's
 * build) less 3. A longer line, comments included, is refused before anything
 * is parsed: inih would read its tail as a line of its own. Error line numbers
 * are those of the file.
 *
 * Return contract (the project's, docs/conventions.md): 0 on success, a
 * negative errno-style code on error.
 */
#ifndef WMR_CONFIG_H
#define WMR_CONFIG_H

#include <stddef.h>

#include "wmr/params.h"

#ifdef __cplusplus
extern "C" {
#endif

#define WMR_ERR_LEN 320u /* enough for any message of the loaders */

/* The built-in defaults: Table 1 of the paper, no load, and the controller
 * defaults documented in config/default.ini. */
void wmr_config_defaults(wmr_params *out);

/* Parse INI text. name is used in messages only (a file name, "<string>").
 * Returns 0, or -EINVAL with a message in err[0..err_len). */
int wmr_config_parse(const char *text, const char *name, wmr_params *out, char *err, size_t err_len);

/* Read and parse a file. Only a regular file is read: a directory gives
 * -EISDIR ("is a directory"), a FIFO, device or socket -EINVAL ("not a
 * regular file"), without blocking on a FIFO that has no writer. Returns 0,
 * -ENOENT/-EIO (cannot open or read), -EISDIR or -EINVAL. */
int wmr_config_load(const char *path, wmr_params *out, char *err, size_t err_len);

/* Check the cross-field rules (e.g. tau_min < 0 < tau_max). Used by the
 * parser; exported for code that builds a wmr_params by hand (tests, tools).
 * Returns 0 or -EINVAL with a message. */
int wmr_config_validate(const wmr_params *p, const char *name, char *err, size_t err_len);

/* Write the parameters as INI text that wmr_config_parse() reads back to the
 * same values (bit for bit: numbers are printed with %.17g). Returns the
 * length written (excluding the NUL), or -ENOSPC if buf is too small. */
int wmr_config_format(const wmr_params *p, char *buf, size_t buf_len);

#ifdef __cplusplus
}
#endif

#endif /* WMR_CONFIG_H */
