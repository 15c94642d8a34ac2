/*
 * Plan files on a filesystem (firmware/src/io/plan_file.c): loading with the
 * validating parser of plan.h, writing atomically, and the generated C header
 * of a plan for targets without a filesystem. docs/plan-format.md.
 *
 * Return contract: 0 (or a count) on success, a negative errno-style code on
 * error, with one message in err naming the file, the field and the value.
 */
#ifndef WMR_PLAN_FILE_H
#define WMR_PLAN_FILE_H

#include <stddef.h>
#include <stdint.h>
#include <stdio.h>

#include "wmr/params.h"
#include "wmr/plan.h"

#ifdef __cplusplus
extern "C" {
#endif

/* Read the header of the plan file at path and check it (length, magic,
 * version, flags, reserved, sample_count range; see wmr_plan_peek_header):
 * how a loader learns header.sample_count before it allocates storage. The
 * rest of the file is not validated. Returns 0, -ENOENT / -EACCES / -EIO
 * (cannot read: the message names the path and the reason), or the codes of
 * wmr_plan_peek_header. *out untouched on error. Reads 144 bytes. */
int wmr_plan_peek_file(const char *path, wmr_plan_header *out, char *err, size_t err_len);

/* Load and validate the plan file at path into caller-owned storage of
 * capacity samples (wmr_plan_parse, with path as the name in messages). The
 * file is mapped read-only for the duration of the call (no heap, no copy of
 * the file); out->samples points at storage afterwards. Returns 0, the
 * open/read codes of wmr_plan_peek_file, or the codes of wmr_plan_parse; on
 * error *out is untouched. O(n). Writers must replace plan files with
 * wmr_write_file_atomic (a file truncated in place while mapped would fault). */
int wmr_plan_load_file(const char *path, const wmr_params *expect, wmr_plan_sample *storage, size_t capacity,
                       wmr_plan *out, char *err, size_t err_len);

/* wmr_plan_load_file, and the plan's CRC-32 into *crc_out (not NULL): the
 * file's last four bytes, which the parser checked against the CRC of every
 * byte before them - the plan's identity (RUN_PLAN's plan_crc,
 * docs/service.md). Not the CRC of the whole file: that is the same constant
 * (0x2144df1c) for every valid plan. Read from the same mapping as the plan,
 * so both are of one version of the file. Same codes; *crc_out untouched on
 * error. */
int wmr_plan_load_file_crc(const char *path, const wmr_params *expect, wmr_plan_sample *storage, size_t capacity,
                           wmr_plan *out, uint32_t *crc_out, char *err, size_t err_len);

/* Write len bytes to path atomically: a temporary file in the same directory
 * is written, fsync'ed and renamed over path, then the directory is fsync'ed.
 * Readers see the old file or the new one, never a part. On error the
 * temporary file is removed, path is unchanged, and the message names the
 * path, the step and the reason. Returns 0 or -errno. */
int wmr_write_file_atomic(const char *path, const void *data, size_t len, char *err, size_t err_len);

/* Write a C header holding the serialised plan bytes, atomically:
 *     static const uint8_t SYMBOL[LEN] = { 0x57, ... };
 *     #define SYMBOL_LEN ((size_t)LEN)    (SYMBOL upper-cased)
 * with an include guard and a comment giving sample_count, model_hash and
 * CRC. A target without a filesystem passes SYMBOL and SYMBOL_LEN to
 * wmr_plan_parse. symbol must be a C identifier; bytes must start with a
 * valid plan header (wmr_plan_peek_header), else -EINVAL with a message.
 * Returns 0 or -errno. */
int wmr_plan_write_c_header(const char *path, const char *symbol, const uint8_t *bytes, size_t len, char *err,
                            size_t err_len);

/* The text of wmr_plan_write_c_header, printed to out (and fflush'ed), for
 * a caller that owns the file (wmr-plan writes its outputs all or none:
 * docs/planner.md). path names the file in messages. The same checks of
 * symbol and bytes; returns 0, -EINVAL, or -errno of the write. */
int wmr_plan_print_c_header(FILE *out, const char *path, const char *symbol, const uint8_t *bytes, size_t len,
                            char *err, size_t err_len);

#ifdef __cplusplus
}
#endif

#endif /* WMR_PLAN_FILE_H */
