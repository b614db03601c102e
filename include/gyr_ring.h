/*
 * gyr_ring.h - single-producer single-consumer lock-free ring of fixed-size
 * message slots over caller-provided storage (pure core: no allocation, no
 * I/O, no locks, no system calls).
 *
 * Built for the real-time loop handing encoded LCM messages to a normal
 * thread (src/io/gyr_lcm.c), but it carries any bytes: each slot holds a
 * small channel id (0 .. GYR_RING_MAX_CHAN-1), a length and up to slot_size
 * bytes.
 *
 * Threads: exactly one producer thread calls gyr_ring_push(), exactly one
 * consumer thread calls gyr_ring_pop(); any thread may read the counters.
 * head (written by the producer) and tail (written by the consumer) are C11
 * atomics: the producer fills a slot, then stores head with release; the
 * consumer loads head with acquire, copies the slot out, then stores tail
 * with release, which the producer loads with acquire before reusing the
 * slot.  Both indices count up forever; the slot is index & (slots - 1).
 * head and tail sit in different cache lines.
 *
 * Push never blocks and never overwrites: when the ring is full the message
 * is dropped and counted in the channel's drop counter; an oversize message
 * is refused and counted too.  Nothing is lost silently.
 *
 * Counters are atomic 64-bit values written by one thread only (plain
 * load + store, no read-modify-write), read with relaxed loads.
 */
#ifndef GYR_RING_H
#define GYR_RING_H

#include <stdatomic.h>
#include <stddef.h>
#include <stdint.h>

#define GYR_RING_MAX_CHAN 16u      /* channel ids 0..15 */
#define GYR_RING_MAX_SLOT 65535u   /* largest slot_size (length is 16 bits) */
#define GYR_RING_HDR 8u            /* per-slot header: chan (u16), len (u16), pad */
#define GYR_RING_CACHE_LINE 64u

/* Bytes one slot of slot_size payload bytes occupies (header + payload,
 * rounded up to 8), and the storage a ring of `slots` such slots needs. */
#define GYR_RING_STRIDE(slot_size) \
	((((size_t)(slot_size)) + GYR_RING_HDR + 7u) & ~(size_t)7u)
#define GYR_RING_STORAGE_BYTES(slots, slot_size) \
	((size_t)(slots) * GYR_RING_STRIDE(slot_size))

struct gyr_ring {
	/* producer's cache line */
	atomic_size_t head;   /* next index to write; stored by the producer */
	unsigned char pad_p[GYR_RING_CACHE_LINE - sizeof(atomic_size_t)];
	/* consumer's cache line */
	atomic_size_t tail;   /* next index to read; stored by the consumer */
	unsigned char pad_c[GYR_RING_CACHE_LINE - sizeof(atomic_size_t)];
	/* fixed after init */
	unsigned char *storage;
	size_t slots, mask, slot_size, stride;
	/* counters, all written by the producer only */
	atomic_uint_least64_t pushed[GYR_RING_MAX_CHAN];   /* accepted */
	atomic_uint_least64_t dropped[GYR_RING_MAX_CHAN];  /* ring full */
	atomic_uint_least64_t oversize[GYR_RING_MAX_CHAN]; /* len > slot_size */
	atomic_uint_least64_t bad_chan;                    /* chan out of range */
	atomic_size_t high_water;                          /* most slots ever in use */
};

/* Set up an empty ring over storage (GYR_RING_STORAGE_BYTES(slots,
 * slot_size) bytes, any alignment, owned by the caller and kept alive while
 * the ring is used).  slots: a power of two >= 2; slot_size: 1 ..
 * GYR_RING_MAX_SLOT.  Counters start at zero.  Not thread-safe: call before
 * the producer and consumer start.  0, or -EINVAL (NULL, bad sizes). */
int gyr_ring_init(struct gyr_ring *r, void *storage, size_t slots, size_t slot_size);

/* Producer: append one message of len bytes (data may be NULL if len is 0)
 * on channel chan.  Never blocks.
 *   0          queued
 *   -ENOSPC    ring full: dropped, counted in gyr_ring_drops(r, chan)
 *   -EMSGSIZE  len > slot_size: refused, counted in gyr_ring_oversize()
 *   -EINVAL    r NULL, chan >= GYR_RING_MAX_CHAN (counted in bad_chan), or
 *              data NULL with len > 0 */
int gyr_ring_push(struct gyr_ring *r, unsigned chan, const void *data, size_t len);

/* Consumer: take the oldest message, copying its bytes into buf (cap bytes).
 *   1          one message: *chan, *len and buf[0 .. *len-1] set
 *   0          ring empty
 *   -EMSGSIZE  cap < the message's length: *chan and *len (the length
 *              needed) are set, the message stays in the ring
 *   -EINVAL    NULL argument (buf may be NULL only if cap is 0) */
int gyr_ring_pop(struct gyr_ring *r, unsigned *chan, void *buf, size_t cap, size_t *len);

/* Messages in the ring now (exact from either side while the other is
 * idle; a snapshot otherwise). */
size_t gyr_ring_count(const struct gyr_ring *r);

/* Counters of channel chan (0 for chan out of range). */
uint64_t gyr_ring_pushed(const struct gyr_ring *r, unsigned chan);
uint64_t gyr_ring_drops(const struct gyr_ring *r, unsigned chan);
uint64_t gyr_ring_oversize(const struct gyr_ring *r, unsigned chan);
/* Pushes refused for an out-of-range channel. */
uint64_t gyr_ring_bad_chan(const struct gyr_ring *r);
/* Most messages ever held at once (for sizing the ring). */
size_t gyr_ring_high_water(const struct gyr_ring *r);

#endif
