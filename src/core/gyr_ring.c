/*
 * gyr_ring.c - SPSC lock-free message ring (see gyr_ring.h).
 *
 * Slot layout (stride bytes, at storage + (index & mask) * stride):
 *   bytes 0-1  channel id (uint16_t, host order)
 *   bytes 2-3  payload length (uint16_t)
 *   bytes 4-7  unused
 *   bytes 8..  payload (slot_size bytes)
 * The header is copied with memcpy, so the storage needs no alignment.
 */
#include "gyr_ring.h"

#include <errno.h>
#include <string.h>

/* A counter has a single writer: load + store is enough (no locked RMW on
 * the real-time path), readers see every value whole. */
static void count_one(atomic_uint_least64_t *c)
{
	uint_least64_t v = atomic_load_explicit(c, memory_order_relaxed);
	atomic_store_explicit(c, v + 1u, memory_order_relaxed);
}

int gyr_ring_init(struct gyr_ring *r, void *storage, size_t slots, size_t slot_size)
{
	if (!r || !storage || slots < 2u || (slots & (slots - 1u)) != 0u ||
	    slots > (SIZE_MAX / 2u) / GYR_RING_STRIDE(GYR_RING_MAX_SLOT) ||
	    slot_size == 0u || slot_size > GYR_RING_MAX_SLOT)
		return -EINVAL;
	memset(r, 0, sizeof(*r));
	atomic_init(&r->head, 0u);
	atomic_init(&r->tail, 0u);
	r->storage = storage;
	r->slots = slots;
	r->mask = slots - 1u;
	r->slot_size = slot_size;
	r->stride = GYR_RING_STRIDE(slot_size);
	for (unsigned c = 0; c < GYR_RING_MAX_CHAN; c++) {
		atomic_init(&r->pushed[c], 0u);
		atomic_init(&r->dropped[c], 0u);
		atomic_init(&r->oversize[c], 0u);
	}
	atomic_init(&r->bad_chan, 0u);
	atomic_init(&r->high_water, 0u);
	return 0;
}

int gyr_ring_push(struct gyr_ring *r, unsigned chan, const void *data, size_t len)
{
	if (!r)
		return -EINVAL;
	if (chan >= GYR_RING_MAX_CHAN) {
		count_one(&r->bad_chan);
		return -EINVAL;
	}
	if (len > 0u && !data)
		return -EINVAL;
	if (len > r->slot_size) {
		count_one(&r->oversize[chan]);
		return -EMSGSIZE;
	}

	size_t head = atomic_load_explicit(&r->head, memory_order_relaxed);
	/* acquire: the consumer finished copying every slot before tail */
	size_t tail = atomic_load_explicit(&r->tail, memory_order_acquire);
	size_t used = head - tail;
	if (used >= r->slots) {
		count_one(&r->dropped[chan]);
		return -ENOSPC;
	}

	unsigned char *slot = r->storage + (head & r->mask) * r->stride;
	uint16_t hdr[2] = { (uint16_t)chan, (uint16_t)len };
	memcpy(slot, hdr, sizeof(hdr));
	if (len > 0u)
		memcpy(slot + GYR_RING_HDR, data, len);
	/* release: the slot's bytes are visible before the new head */
	atomic_store_explicit(&r->head, head + 1u, memory_order_release);

	count_one(&r->pushed[chan]);
	if (used + 1u > atomic_load_explicit(&r->high_water, memory_order_relaxed))
		atomic_store_explicit(&r->high_water, used + 1u, memory_order_relaxed);
	return 0;
}

int gyr_ring_pop(struct gyr_ring *r, unsigned *chan, void *buf, size_t cap, size_t *len)
{
	if (!r || !chan || !len || (!buf && cap > 0u))
		return -EINVAL;

	size_t tail = atomic_load_explicit(&r->tail, memory_order_relaxed);
	/* acquire: the producer's bytes of every slot before head */
	size_t head = atomic_load_explicit(&r->head, memory_order_acquire);
	if (head == tail)
		return 0;

	const unsigned char *slot = r->storage + (tail & r->mask) * r->stride;
	uint16_t hdr[2];
	memcpy(hdr, slot, sizeof(hdr));
	*chan = hdr[0];
	*len = hdr[1];
	if (hdr[1] > cap)
		return -EMSGSIZE;
	if (hdr[1] > 0u)
		memcpy(buf, slot + GYR_RING_HDR, hdr[1]);
	/* release: done with the slot before the producer may reuse it */
	atomic_store_explicit(&r->tail, tail + 1u, memory_order_release);
	return 1;
}

size_t gyr_ring_count(const struct gyr_ring *r)
{
	if (!r)
		return 0;
	/* tail first: head only grows, so head - tail cannot go negative */
	size_t tail = atomic_load_explicit(&r->tail, memory_order_acquire);
	size_t head = atomic_load_explicit(&r->head, memory_order_acquire);
	size_t n = head - tail;
	return n > r->slots ? r->slots : n;
}

static uint64_t read_counter(const atomic_uint_least64_t *c)
{
	return (uint64_t)atomic_load_explicit(c, memory_order_relaxed);
}

uint64_t gyr_ring_pushed(const struct gyr_ring *r, unsigned chan)
{
	return (r && chan < GYR_RING_MAX_CHAN) ? read_counter(&r->pushed[chan]) : 0u;
}

uint64_t gyr_ring_drops(const struct gyr_ring *r, unsigned chan)
{
	return (r && chan < GYR_RING_MAX_CHAN) ? read_counter(&r->dropped[chan]) : 0u;
}

uint64_t gyr_ring_oversize(const struct gyr_ring *r, unsigned chan)
{
	return (r && chan < GYR_RING_MAX_CHAN) ? read_counter(&r->oversize[chan]) : 0u;
}

uint64_t gyr_ring_bad_chan(const struct gyr_ring *r)
{
	return r ? read_counter(&r->bad_chan) : 0u;
}

size_t gyr_ring_high_water(const struct gyr_ring *r)
{
	return r ? atomic_load_explicit(&r->high_water, memory_order_relaxed) : 0u;
}
