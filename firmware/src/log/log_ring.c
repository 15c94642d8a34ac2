/* SPSC ring of cycle records: see wmr/log_ring.h. */
#include "wmr/log_ring.h"

#include <errno.h>
#include <stdalign.h>
#include <stdatomic.h>
#include <stdlib.h>
#include <string.h>

#define WMR_CACHE_LINE 64u

/* Producer-written and consumer-written words live on separate cache lines so
 * that the two threads do not bounce a line on every record. Each side keeps a
 * private copy of the other's index and re-reads the shared one only when the
 * copy says full (producer) or empty (consumer). */
struct wmr_log_ring {
    alignas(WMR_CACHE_LINE) atomic_uint_fast64_t head; /* next slot to write; producer stores */
    uint64_t tail_cache;                               /* producer's view of tail */
    atomic_uint_fast64_t dropped;                      /* producer stores */
    atomic_uint_fast64_t high_water;                   /* producer stores */
    alignas(WMR_CACHE_LINE) atomic_uint_fast64_t tail; /* next slot to read; consumer stores */
    uint64_t head_cache;                               /* consumer's view of head */
    alignas(WMR_CACHE_LINE) uint64_t mask;             /* capacity - 1; constant */
    uint32_t capacity;
    wmr_log_record *slots;
};

int wmr_log_ring_create(wmr_log_ring **out, uint32_t capacity)
{
    if (out == NULL || capacity < WMR_LOG_RING_MIN_CAPACITY || capacity > WMR_LOG_RING_MAX_CAPACITY ||
        (capacity & (capacity - 1u)) != 0u) {
        return -EINVAL;
    }
    wmr_log_ring *r = aligned_alloc(WMR_CACHE_LINE, sizeof(*r));
    if (r == NULL) {
        return -ENOMEM;
    }
    const size_t slot_bytes = (size_t)capacity * sizeof(wmr_log_record);
    /* aligned_alloc wants a multiple of the alignment */
    const size_t alloc_bytes = (slot_bytes + WMR_CACHE_LINE - 1u) / WMR_CACHE_LINE * WMR_CACHE_LINE;
    r->slots = aligned_alloc(WMR_CACHE_LINE, alloc_bytes);
    if (r->slots == NULL) {
        free(r);
        return -ENOMEM;
    }
    memset(r->slots, 0, alloc_bytes); /* touch every page now, not in the loop */
    atomic_init(&r->head, 0u);
    atomic_init(&r->tail, 0u);
    atomic_init(&r->dropped, 0u);
    atomic_init(&r->high_water, 0u);
    r->tail_cache = 0u;
    r->head_cache = 0u;
    r->mask = (uint64_t)capacity - 1u;
    r->capacity = capacity;
    *out = r;
    return 0;
}

void wmr_log_ring_destroy(wmr_log_ring *ring)
{
    if (ring != NULL) {
        free(ring->slots);
        free(ring);
    }
}

int wmr_log_ring_push(wmr_log_ring *ring, const wmr_log_record *rec)
{
    const uint64_t head = atomic_load_explicit(&ring->head, memory_order_relaxed);
    if (head - ring->tail_cache >= ring->capacity) {
        ring->tail_cache = atomic_load_explicit(&ring->tail, memory_order_acquire);
        if (head - ring->tail_cache >= ring->capacity) {
            const uint64_t d = atomic_load_explicit(&ring->dropped, memory_order_relaxed);
            atomic_store_explicit(&ring->dropped, d + 1u, memory_order_relaxed);
            return -ENOBUFS;
        }
    }
    ring->slots[head & ring->mask] = *rec;
    /* release: the slot's bytes are visible before the consumer sees head move */
    atomic_store_explicit(&ring->head, head + 1u, memory_order_release);
    const uint64_t fill = head + 1u - ring->tail_cache; /* upper bound of what waits */
    if (fill > atomic_load_explicit(&ring->high_water, memory_order_relaxed)) {
        /* tail_cache may be stale (old): refresh before recording a new peak */
        ring->tail_cache = atomic_load_explicit(&ring->tail, memory_order_acquire);
        const uint64_t exact = head + 1u - ring->tail_cache;
        if (exact > atomic_load_explicit(&ring->high_water, memory_order_relaxed)) {
            atomic_store_explicit(&ring->high_water, exact, memory_order_relaxed);
        }
    }
    return 0;
}

int wmr_log_ring_pop(wmr_log_ring *ring, wmr_log_record *out)
{
    const uint64_t tail = atomic_load_explicit(&ring->tail, memory_order_relaxed);
    if (tail == ring->head_cache) {
        ring->head_cache = atomic_load_explicit(&ring->head, memory_order_acquire);
        if (tail == ring->head_cache) {
            return 0;
        }
    }
    *out = ring->slots[tail & ring->mask];
    /* release: the copy is complete before the producer may reuse the slot */
    atomic_store_explicit(&ring->tail, tail + 1u, memory_order_release);
    return 1;
}

void wmr_log_ring_get_counters(const wmr_log_ring *ring, wmr_log_ring_counters *out)
{
    /* atomic loads of a const object: the C11 generic functions take a
     * non-const pointer in some libcs, so cast through the documented type */
    wmr_log_ring *r =
        (wmr_log_ring *)(uintptr_t)ring; /* NOLINT(performance-no-int-to-ptr): const dropped, not pointer arithmetic */
    const uint64_t tail = atomic_load_explicit(&r->tail, memory_order_acquire);
    const uint64_t head = atomic_load_explicit(&r->head, memory_order_acquire);
    out->pushed = head;
    out->popped = tail;
    out->dropped = atomic_load_explicit(&r->dropped, memory_order_relaxed);
    out->high_water = atomic_load_explicit(&r->high_water, memory_order_relaxed);
    out->capacity = ring->capacity;
}
