/*
 * Fixed-size single-producer / single-consumer ring of cycle records, lock-free
 * (C11 atomics). The producer is the control loop, the consumer the logger
 * thread. A push never blocks, never calls the kernel, never allocates: on a
 * full ring the record is dropped and the drop counted.
 *
 * Memory: one allocation at create (capacity x sizeof(wmr_log_record) + the
 * control block, cache-line aligned), freed by destroy. Indices are 64-bit and
 * never wrap in practice (2^64 records). Exactly one thread may push and one
 * (possibly another) may pop at a time; counters may be read from any thread.
 */
#ifndef WMR_LOG_RING_H
#define WMR_LOG_RING_H

#include <stdint.h>

#include "wmr/log_record.h"

#ifdef __cplusplus
extern "C" {
#endif

#define WMR_LOG_RING_MIN_CAPACITY 2u
#define WMR_LOG_RING_MAX_CAPACITY (1u << 20)

typedef struct wmr_log_ring wmr_log_ring; /* opaque */

typedef struct wmr_log_ring_counters {
    uint64_t pushed;     /* records accepted */
    uint64_t dropped;    /* records refused because the ring was full */
    uint64_t popped;     /* records taken by the consumer */
    uint64_t high_water; /* most records ever waiting (<= capacity) */
    uint32_t capacity;   /* records */
} wmr_log_ring_counters;

/* capacity: records, a power of two in [WMR_LOG_RING_MIN_CAPACITY,
 * WMR_LOG_RING_MAX_CAPACITY]. Returns 0, -EINVAL (bad capacity, *out
 * untouched) or -ENOMEM. */
int wmr_log_ring_create(wmr_log_ring **out, uint32_t capacity);

/* NULL is allowed. No push or pop may be running. */
void wmr_log_ring_destroy(wmr_log_ring *ring);

/* Producer side. Copies *rec into the ring. O(1), wait-free, no syscall, no
 * lock, no allocation. Returns 0, or -ENOBUFS when the ring is full (the
 * record is dropped and counted). */
int wmr_log_ring_push(wmr_log_ring *ring, const wmr_log_record *rec);

/* Consumer side. Copies the oldest record into *out. O(1), wait-free.
 * Returns 1 if a record was taken, 0 if the ring was empty. */
int wmr_log_ring_pop(wmr_log_ring *ring, wmr_log_record *out);

/* Any thread: a consistent-enough snapshot (each counter is atomic). */
void wmr_log_ring_get_counters(const wmr_log_ring *ring, wmr_log_ring_counters *out);

#ifdef __cplusplus
}
#endif

#endif /* WMR_LOG_RING_H */
