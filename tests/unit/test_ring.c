/*
 * test_ring.c - the SPSC message ring: order, full-ring drops and their
 * accounting, wrap-around, oversize and bad arguments, and a two-thread run
 * of 1e6 sequence-numbered messages checked for loss, duplication and
 * reordering against the drop counters.
 */
#include <errno.h>
#include <pthread.h>
#include <sched.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stdatomic.h>
#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#include <cmocka.h>

#include "gyr_ring.h"

#define SLOT 64u

static unsigned char storage[GYR_RING_STORAGE_BYTES(1024, SLOT)];

/* Message i: 8-byte sequence number, then a pattern derived from it, on a
 * channel and of a length that vary with i. */
static unsigned msg_chan(uint64_t i)
{
	return (unsigned)(i % 3u);
}

static size_t msg_len(uint64_t i)
{
	return 8u + (size_t)(i % (SLOT - 8u + 1u));
}

static void msg_fill(uint64_t i, unsigned char *buf)
{
	memcpy(buf, &i, sizeof(i));
	for (size_t k = 8; k < msg_len(i); k++)
		buf[k] = (unsigned char)((i * 131u + k * 7u) & 0xFFu);
}

/* Non-zero if buf (len bytes, channel chan) is not message i. */
static int msg_check(uint64_t i, unsigned chan, const unsigned char *buf, size_t len)
{
	unsigned char want[SLOT];

	if (chan != msg_chan(i) || len != msg_len(i))
		return 1;
	msg_fill(i, want);
	return memcmp(want, buf, len) != 0;
}

static uint64_t msg_seq(const unsigned char *buf)
{
	uint64_t i;
	memcpy(&i, buf, sizeof(i));
	return i;
}

static void test_init_rejects(void **state)
{
	struct gyr_ring r;
	(void)state;

	assert_int_equal(gyr_ring_init(NULL, storage, 8, SLOT), -EINVAL);
	assert_int_equal(gyr_ring_init(&r, NULL, 8, SLOT), -EINVAL);
	assert_int_equal(gyr_ring_init(&r, storage, 0, SLOT), -EINVAL);
	assert_int_equal(gyr_ring_init(&r, storage, 1, SLOT), -EINVAL);
	assert_int_equal(gyr_ring_init(&r, storage, 12, SLOT), -EINVAL);
	assert_int_equal(gyr_ring_init(&r, storage, 8, 0), -EINVAL);
	assert_int_equal(gyr_ring_init(&r, storage, 8, GYR_RING_MAX_SLOT + 1u), -EINVAL);
	assert_int_equal(gyr_ring_init(&r, storage, 8, SLOT), 0);
	assert_int_equal(gyr_ring_count(&r), 0);
	/* stride is header + payload rounded to 8, and head/tail do not share a line */
	assert_int_equal(GYR_RING_STRIDE(1), 16);
	assert_int_equal(GYR_RING_STRIDE(8), 16);
	assert_int_equal(GYR_RING_STRIDE(512), 520);
	assert_true(offsetof(struct gyr_ring, tail) - offsetof(struct gyr_ring, head) >=
		    GYR_RING_CACHE_LINE);
}

static void test_order_preserved(void **state)
{
	struct gyr_ring r;
	unsigned char buf[SLOT], out[SLOT];
	unsigned chan;
	size_t len;
	(void)state;

	assert_int_equal(gyr_ring_init(&r, storage, 16, SLOT), 0);
	assert_int_equal(gyr_ring_pop(&r, &chan, out, sizeof(out), &len), 0);
	for (uint64_t i = 0; i < 10; i++) {
		msg_fill(i, buf);
		assert_int_equal(gyr_ring_push(&r, msg_chan(i), buf, msg_len(i)), 0);
	}
	assert_int_equal(gyr_ring_count(&r), 10);
	for (uint64_t i = 0; i < 10; i++) {
		assert_int_equal(gyr_ring_pop(&r, &chan, out, sizeof(out), &len), 1);
		assert_int_equal(msg_check(i, chan, out, len), 0);
	}
	assert_int_equal(gyr_ring_pop(&r, &chan, out, sizeof(out), &len), 0);
	assert_int_equal(gyr_ring_count(&r), 0);
	assert_int_equal(gyr_ring_pushed(&r, 0) + gyr_ring_pushed(&r, 1) + gyr_ring_pushed(&r, 2), 10);
	assert_int_equal(gyr_ring_pushed(&r, 0), 4); /* i = 0, 3, 6, 9 */

	/* zero-length message, NULL data allowed */
	assert_int_equal(gyr_ring_push(&r, 5, NULL, 0), 0);
	assert_int_equal(gyr_ring_pop(&r, &chan, NULL, 0, &len), 1);
	assert_int_equal(chan, 5);
	assert_int_equal(len, 0);
}

static void test_full_drops_and_counts(void **state)
{
	struct gyr_ring r;
	unsigned char buf[SLOT], out[SLOT];
	unsigned chan;
	size_t len;
	(void)state;

	assert_int_equal(gyr_ring_init(&r, storage, 8, SLOT), 0);
	for (uint64_t i = 0; i < 8; i++) {
		msg_fill(i, buf);
		assert_int_equal(gyr_ring_push(&r, msg_chan(i), buf, msg_len(i)), 0);
	}
	assert_int_equal(gyr_ring_count(&r), 8);
	assert_int_equal(gyr_ring_high_water(&r), 8);
	/* full: every further push is refused and counted on its own channel */
	for (unsigned k = 0; k < 5; k++)
		assert_int_equal(gyr_ring_push(&r, 7, buf, 10), -ENOSPC);
	assert_int_equal(gyr_ring_push(&r, 2, buf, 10), -ENOSPC);
	assert_int_equal(gyr_ring_drops(&r, 7), 5);
	assert_int_equal(gyr_ring_drops(&r, 2), 1);
	assert_int_equal(gyr_ring_drops(&r, 0), 0);
	assert_int_equal(gyr_ring_pushed(&r, 7), 0);
	assert_int_equal(gyr_ring_count(&r), 8);

	/* the queued messages were not touched; one pop frees one slot */
	assert_int_equal(gyr_ring_pop(&r, &chan, out, sizeof(out), &len), 1);
	assert_int_equal(msg_check(0, chan, out, len), 0);
	msg_fill(8, buf);
	assert_int_equal(gyr_ring_push(&r, msg_chan(8), buf, msg_len(8)), 0);
	assert_int_equal(gyr_ring_push(&r, 7, buf, 10), -ENOSPC);
	assert_int_equal(gyr_ring_drops(&r, 7), 6);
	for (uint64_t i = 1; i <= 8; i++) {
		assert_int_equal(gyr_ring_pop(&r, &chan, out, sizeof(out), &len), 1);
		assert_int_equal(msg_check(i, chan, out, len), 0);
	}
	assert_int_equal(gyr_ring_pop(&r, &chan, out, sizeof(out), &len), 0);
}

static void test_wrap_around(void **state)
{
	struct gyr_ring r;
	unsigned char buf[SLOT], out[SLOT];
	unsigned chan;
	size_t len;
	uint64_t next_push = 0, next_pop = 0;
	(void)state;

	/* 4 slots, 100000 messages in bursts of 1..4: the index wraps 25000 times
	 * with every fill level at the boundary */
	assert_int_equal(gyr_ring_init(&r, storage, 4, SLOT), 0);
	while (next_push < 100000u) {
		unsigned burst = 1u + (unsigned)(next_push % 4u);
		for (unsigned k = 0; k < burst; k++, next_push++) {
			msg_fill(next_push, buf);
			assert_int_equal(gyr_ring_push(&r, msg_chan(next_push), buf,
						       msg_len(next_push)), 0);
		}
		while (next_pop < next_push) {
			assert_int_equal(gyr_ring_pop(&r, &chan, out, sizeof(out), &len), 1);
			if (msg_check(next_pop, chan, out, len))
				fail_msg("message %llu corrupted", (unsigned long long)next_pop);
			next_pop++;
		}
		assert_int_equal(gyr_ring_pop(&r, &chan, out, sizeof(out), &len), 0);
	}
	for (unsigned c = 0; c < GYR_RING_MAX_CHAN; c++)
		assert_int_equal(gyr_ring_drops(&r, c), 0);
	assert_int_equal(gyr_ring_high_water(&r), 4);
}

static void test_oversize_and_bad_args(void **state)
{
	struct gyr_ring r;
	unsigned char buf[SLOT + 1], out[SLOT];
	unsigned chan = 99;
	size_t len = 0;
	(void)state;

	memset(buf, 0xA5, sizeof(buf));
	assert_int_equal(gyr_ring_init(&r, storage, 8, SLOT), 0);
	assert_int_equal(gyr_ring_push(&r, 3, buf, SLOT), 0);         /* exactly fits */
	assert_int_equal(gyr_ring_push(&r, 3, buf, SLOT + 1u), -EMSGSIZE);
	assert_int_equal(gyr_ring_push(&r, 3, buf, 100000u), -EMSGSIZE);
	assert_int_equal(gyr_ring_oversize(&r, 3), 2);
	assert_int_equal(gyr_ring_drops(&r, 3), 0);
	assert_int_equal(gyr_ring_push(&r, GYR_RING_MAX_CHAN, buf, 1), -EINVAL);
	assert_int_equal(gyr_ring_bad_chan(&r), 1);
	assert_int_equal(gyr_ring_push(&r, 0, NULL, 1), -EINVAL);
	assert_int_equal(gyr_ring_push(NULL, 0, buf, 1), -EINVAL);
	assert_int_equal(gyr_ring_count(&r), 1);

	/* pop into a buffer too small: told the size, message kept */
	assert_int_equal(gyr_ring_pop(&r, &chan, out, SLOT - 1u, &len), -EMSGSIZE);
	assert_int_equal(chan, 3);
	assert_int_equal(len, SLOT);
	assert_int_equal(gyr_ring_count(&r), 1);
	assert_int_equal(gyr_ring_pop(&r, &chan, out, sizeof(out), &len), 1);
	assert_int_equal(len, SLOT);
	assert_memory_equal(out, buf, SLOT);
	assert_int_equal(gyr_ring_pop(&r, NULL, out, sizeof(out), &len), -EINVAL);
	assert_int_equal(gyr_ring_pop(&r, &chan, NULL, 4, &len), -EINVAL);
	assert_int_equal(gyr_ring_drops(&r, GYR_RING_MAX_CHAN), 0);
}

/* ---- two threads ---- */

#define N_MSG 1000000u

struct spsc {
	struct gyr_ring ring;
	atomic_bool done;       /* producer finished */
	uint64_t attempted, accepted, refused;  /* producer's own tally */
	uint64_t popped, bad;   /* consumer's tally */
	uint64_t first_bad;
};

static void *producer(void *arg)
{
	struct spsc *s = arg;
	unsigned char buf[SLOT];

	for (uint64_t i = 0; i < N_MSG; i++) {
		msg_fill(i, buf);
		int rc = gyr_ring_push(&s->ring, msg_chan(i), buf, msg_len(i));
		s->attempted++;
		if (rc == 0) {
			s->accepted++;
		} else if (rc == -ENOSPC) {
			s->refused++;
			sched_yield(); /* the message is gone; let the consumer run */
		}
	}
	atomic_store_explicit(&s->done, true, memory_order_release);
	return NULL;
}

static void *consumer(void *arg)
{
	struct spsc *s = arg;
	unsigned char out[SLOT];
	uint64_t last = 0;
	bool any = false;

	for (;;) {
		bool done = atomic_load_explicit(&s->done, memory_order_acquire);
		unsigned chan;
		size_t len;
		int rc = gyr_ring_pop(&s->ring, &chan, out, sizeof(out), &len);
		if (rc == 1) {
			uint64_t i = msg_seq(out);
			/* strictly increasing: no duplicate, no reordering; gaps are drops */
			if ((any && i <= last) || i >= N_MSG || msg_check(i, chan, out, len)) {
				if (s->bad++ == 0u)
					s->first_bad = i;
			}
			last = i;
			any = true;
			s->popped++;
			/* slow down in bursts so the ring fills and drops are exercised */
			if ((s->popped & 0x3FFFu) == 0u)
				for (volatile unsigned k = 0; k < 20000u; k++) {
				}
		} else if (rc == 0) {
			if (done)
				break; /* producer finished before this empty pop */
		} else {
			s->bad++;
		}
	}
	return NULL;
}

static void test_two_threads(void **state)
{
	static struct spsc s;
	pthread_t tp, tc;
	(void)state;

	memset(&s, 0, sizeof(s));
	atomic_init(&s.done, false);
	assert_int_equal(gyr_ring_init(&s.ring, storage, 256, SLOT), 0);
	assert_int_equal(pthread_create(&tc, NULL, consumer, &s), 0);
	assert_int_equal(pthread_create(&tp, NULL, producer, &s), 0);
	assert_int_equal(pthread_join(tp, NULL), 0);
	assert_int_equal(pthread_join(tc, NULL), 0);

	uint64_t drops = 0, pushed = 0;
	for (unsigned c = 0; c < GYR_RING_MAX_CHAN; c++) {
		drops += gyr_ring_drops(&s.ring, c);
		pushed += gyr_ring_pushed(&s.ring, c);
	}
	print_message("two threads: %llu pushed, %llu popped, %llu dropped, high water %zu\n",
		      (unsigned long long)s.attempted, (unsigned long long)s.popped,
		      (unsigned long long)drops, gyr_ring_high_water(&s.ring));
	if (s.bad)
		fail_msg("%llu bad messages, first seq %llu", (unsigned long long)s.bad,
			 (unsigned long long)s.first_bad);
	assert_int_equal(s.attempted, N_MSG);
	assert_int_equal(s.accepted + s.refused, N_MSG);
	assert_int_equal(drops, s.refused);
	assert_int_equal(pushed, s.accepted);
	assert_int_equal(s.popped, s.accepted);
	assert_int_equal(s.popped + drops, N_MSG);
	assert_int_equal(gyr_ring_count(&s.ring), 0);
}

int main(void)
{
	const struct CMUnitTest tests[] = {
		cmocka_unit_test(test_init_rejects),
		cmocka_unit_test(test_order_preserved),
		cmocka_unit_test(test_full_drops_and_counts),
		cmocka_unit_test(test_wrap_around),
		cmocka_unit_test(test_oversize_and_bad_args),
		cmocka_unit_test(test_two_threads),
	};
	return cmocka_run_group_tests(tests, NULL, NULL);
}
