/*
 * test_lcm_memq.c - the LCM publisher end to end on the in-process memq://
 * provider: messages pushed on the "real-time" side (this thread) go through
 * the ring and the drainer thread to lcm_publish, are received by generated
 * subscribers on the same lcm_t, decoded, and compared with what was sent
 * (byte-identical re-encoding).  Also: GYROD_CYCLE batching (full batches,
 * the age flush of a partial one, batch 1), drop and reject accounting, bad
 * arguments, stop flushing the ring.
 */
#include <errno.h>
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include <cmocka.h>
#include <lcm/eventlog.h>

#include "gyr_lcm.h"

#define TICKS 200

/* ---- reference messages: every field a distinct function of the tick ---- */

static double v(int64_t tick, int field, int j)
{
	return (double)tick * 1e-3 + (double)field * 10.0 + (double)j * 0.25 - 7.0;
}

static void make_raw(int64_t k, gyrod_raw_t *m)
{
	memset(m, 0, sizeof(*m));
	m->utime = 1700000000000000 + k * 1000;
	m->tick = k;
	for (int j = 0; j < 3; j++) {
		m->tr_current[j] = v(k, 1, j);
		m->gamma[j] = (k % 7 == 0 && j == 1) ? (double)NAN : v(k, 2, j);
		m->counter[j] = (int16_t)((k + j) % 256);
		m->age_us[j] = (int32_t)(k * 3 + j);
		m->fresh[j] = (int8_t)((k + j) % 2);
		m->ch_flags[j] = (int16_t)((k >> j) & 0x1F);
	}
}

static void make_observer(int64_t k, gyrod_observer_t *m)
{
	memset(m, 0, sizeof(*m));
	m->utime = 1700000000000000 + k * 1000;
	m->tick = k;
	for (int j = 0; j < 3; j++) {
		m->gamma_est[j] = v(k, 3, j);
		m->gammadot_est[j] = v(k, 4, j);
		m->x3_est[j] = v(k, 5, j);
		m->innovation[j] = v(k, 6, j);
		m->current[j] = v(k, 7, j);
		m->saturated[j] = (int8_t)(k % 3 == j);
		m->predicted[j] = (int8_t)(k % 5 == j);
	}
}

static void make_truth(int64_t k, gyrod_truth_t *m)
{
	memset(m, 0, sizeof(*m));
	m->utime = 1700000000000000 + k * 1000;
	m->tick = k;
	m->t = (double)k * 1e-3;
	for (int j = 0; j < 3; j++) {
		m->gamma[j] = v(k, 8, j);
		m->gammadot[j] = v(k, 9, j);
		m->w[j] = v(k, 10, j);
		m->dw[j] = v(k, 11, j);
		m->M_O[j] = v(k, 12, j);
		m->x3[j] = v(k, 13, j);
		m->i_rebalance[j] = v(k, 14, j);
		m->w_meas[j] = v(k, 15, j);
		m->e_sf[j] = v(k, 16, j);
		m->e_cross[j] = v(k, 17, j);
		m->e_out[j] = v(k, 18, j);
		m->e_spin[j] = v(k, 19, j);
		m->e_h[j] = v(k, 20, j);
	}
}

static void make_health(int64_t k, gyrod_health_t *m)
{
	memset(m, 0, sizeof(*m));
	m->utime = 1700000000000000 + k * 1000;
	m->tick = k;
	m->state = 1;
	m->ticks = k;
	m->rx_frames = 4 * k;
	m->rx_seq_jump = 3;
	for (int j = 0; j < 3; j++) {
		m->stale_ticks[j] = j;
		m->observer_restarts[j] = 10 + j;
	}
	m->tx_enobufs = 2;
	for (int c = 0; c < GYROD_HEALTH_T_LCM_CHANNELS; c++)
		m->lcm_dropped[c] = c * 100;
}

/* ---- receivers ---- */

struct rx {
	int raw, observer, truth, health;
	int bad;          /* a received message differs from the reference */
	int64_t last_raw; /* tick of the last raw message */
	int raw_reorder;
};

static int same_bytes(const void *a, int na, const void *b, int nb)
{
	return na == nb && na > 0 && memcmp(a, b, (size_t)na) == 0;
}

static void on_raw(const lcm_recv_buf_t *rb, const char *ch, const gyrod_raw_t *m, void *u)
{
	struct rx *r = u;
	gyrod_raw_t want;
	unsigned char a[GYR_LCM_SLOT_BYTES], b[GYR_LCM_SLOT_BYTES];
	(void)rb;

	if (strcmp(ch, GYR_LCM_CH_RAW) != 0)
		r->bad++;
	if (r->raw > 0 && m->tick <= r->last_raw)
		r->raw_reorder++;
	r->last_raw = m->tick;
	make_raw(m->tick, &want);
	if (!same_bytes(a, gyrod_raw_t_encode(a, 0, (int)sizeof(a), m), b,
			gyrod_raw_t_encode(b, 0, (int)sizeof(b), &want)))
		r->bad++;
	if (m->tick % 7 == 0 && !isnan(m->gamma[1]))
		r->bad++;
	r->raw++;
}

static void on_observer(const lcm_recv_buf_t *rb, const char *ch, const gyrod_observer_t *m,
			void *u)
{
	struct rx *r = u;
	gyrod_observer_t want;
	unsigned char a[GYR_LCM_SLOT_BYTES], b[GYR_LCM_SLOT_BYTES];
	(void)rb;

	if (strcmp(ch, GYR_LCM_CH_OBSERVER) != 0)
		r->bad++;
	make_observer(m->tick, &want);
	if (!same_bytes(a, gyrod_observer_t_encode(a, 0, (int)sizeof(a), m), b,
			gyrod_observer_t_encode(b, 0, (int)sizeof(b), &want)))
		r->bad++;
	/* and a few fields directly */
	if (memcmp(&m->gamma_est[2], &want.gamma_est[2], sizeof(double)) != 0 ||
	    m->saturated[0] != want.saturated[0] || m->utime != want.utime)
		r->bad++;
	r->observer++;
}

static void on_truth(const lcm_recv_buf_t *rb, const char *ch, const gyrod_truth_t *m, void *u)
{
	struct rx *r = u;
	gyrod_truth_t want;
	unsigned char a[GYR_LCM_SLOT_BYTES], b[GYR_LCM_SLOT_BYTES];
	(void)rb;

	if (strcmp(ch, GYR_LCM_CH_TRUTH) != 0)
		r->bad++;
	make_truth(m->tick, &want);
	if (!same_bytes(a, gyrod_truth_t_encode(a, 0, (int)sizeof(a), m), b,
			gyrod_truth_t_encode(b, 0, (int)sizeof(b), &want)))
		r->bad++;
	r->truth++;
}

static void on_health(const lcm_recv_buf_t *rb, const char *ch, const gyrod_health_t *m,
		      void *u)
{
	struct rx *r = u;
	gyrod_health_t want;
	unsigned char a[GYR_LCM_SLOT_BYTES], b[GYR_LCM_SLOT_BYTES];
	(void)rb;

	if (strcmp(ch, GYR_LCM_CH_HEALTH) != 0)
		r->bad++;
	make_health(m->tick, &want);
	if (!same_bytes(a, gyrod_health_t_encode(a, 0, (int)sizeof(a), m), b,
			gyrod_health_t_encode(b, 0, (int)sizeof(b), &want)))
		r->bad++;
	r->health++;
}

static double now_s(void)
{
	struct timespec ts;
	clock_gettime(CLOCK_MONOTONIC, &ts);
	return (double)ts.tv_sec + (double)ts.tv_nsec * 1e-9;
}

/* Dispatch received messages until done(r) or 5 s. */
static void handle_until(lcm_t *lcm, struct rx *r, int (*done)(const struct rx *))
{
	double t_end = now_s() + 5.0;
	while (!done(r) && now_s() < t_end)
		lcm_handle_timeout(lcm, 20);
}

static int all_arrived(const struct rx *r)
{
	return r->raw == TICKS && r->observer == TICKS && r->truth == TICKS &&
	       r->health == TICKS / 10;
}

static void test_roundtrip(void **state)
{
	static struct gyr_lcm_pub pub;
	struct rx r;
	(void)state;

	memset(&r, 0, sizeof(r));
	assert_int_equal(gyr_lcm_pub_start(&pub, "memq://", 1024, 0), 0);
	lcm_t *lcm = gyr_lcm_pub_lcm(&pub);
	assert_non_null(lcm);
	/* memq drops messages of channels nobody subscribed to: subscribe first,
	 * with queues deep enough for the whole burst */
	gyrod_raw_t_subscription_t *s_raw = gyrod_raw_t_subscribe(lcm, GYR_LCM_CH_RAW, on_raw, &r);
	gyrod_observer_t_subscription_t *s_obs =
		gyrod_observer_t_subscribe(lcm, GYR_LCM_CH_OBSERVER, on_observer, &r);
	gyrod_truth_t_subscription_t *s_tru =
		gyrod_truth_t_subscribe(lcm, GYR_LCM_CH_TRUTH, on_truth, &r);
	gyrod_health_t_subscription_t *s_hea =
		gyrod_health_t_subscribe(lcm, GYR_LCM_CH_HEALTH, on_health, &r);
	assert_non_null(s_raw);
	assert_non_null(s_obs);
	assert_non_null(s_tru);
	assert_non_null(s_hea);
	gyrod_raw_t_subscription_set_queue_capacity(s_raw, 10000);
	gyrod_observer_t_subscription_set_queue_capacity(s_obs, 10000);
	gyrod_truth_t_subscription_set_queue_capacity(s_tru, 10000);
	gyrod_health_t_subscription_set_queue_capacity(s_hea, 10000);

	for (int64_t k = 0; k < TICKS; k++) {
		gyrod_raw_t raw;
		gyrod_observer_t obs;
		gyrod_truth_t tru;
		make_raw(k, &raw);
		make_observer(k, &obs);
		make_truth(k, &tru);
		assert_int_equal(gyr_lcm_pub_raw(&pub, &raw), 0);
		assert_int_equal(gyr_lcm_pub_observer(&pub, &obs), 0);
		assert_int_equal(gyr_lcm_pub_truth(&pub, &tru), 0);
		if (k % 10 == 0) {
			gyrod_health_t h;
			make_health(k, &h);
			assert_int_equal(gyr_lcm_pub_health(&pub, &h), 0);
		}
	}
	handle_until(lcm, &r, all_arrived);

	assert_int_equal(r.bad, 0);
	assert_int_equal(r.raw_reorder, 0);
	assert_int_equal(r.raw, TICKS);
	assert_int_equal(r.observer, TICKS);
	assert_int_equal(r.truth, TICKS);
	assert_int_equal(r.health, TICKS / 10);

	struct gyr_lcm_stats st;
	gyr_lcm_pub_stats(&pub, GYR_LCM_RAW, &st);
	assert_int_equal(st.pushed, TICKS);
	assert_int_equal(st.published, TICKS);
	assert_int_equal(st.dropped, 0);
	assert_int_equal(st.rejected, 0);
	assert_int_equal(st.publish_errors, 0);
	gyr_lcm_pub_stats(&pub, GYR_LCM_HEALTH, &st);
	assert_int_equal(st.published, TICKS / 10);

	gyrod_health_t h;
	memset(&h, 0, sizeof(h));
	gyr_lcm_pub_fill_health(&pub, &h);
	assert_int_equal(h.lcm_published[GYR_LCM_RAW], TICKS);
	assert_int_equal(h.lcm_published[GYR_LCM_TRUTH], TICKS);
	assert_int_equal(h.lcm_published[GYR_LCM_COMMAND], 0);
	assert_int_equal(h.lcm_dropped[GYR_LCM_RAW], 0);

	gyrod_raw_t_unsubscribe(lcm, s_raw);
	gyrod_observer_t_unsubscribe(lcm, s_obs);
	gyrod_truth_t_unsubscribe(lcm, s_tru);
	gyrod_health_t_unsubscribe(lcm, s_hea);
	assert_int_equal(gyr_lcm_pub_stop(&pub), 0);
	assert_null(gyr_lcm_pub_lcm(&pub));
	assert_int_equal(gyr_lcm_pub_stop(&pub), -EINVAL);
}

/* ---- gyrod's own log, written by the drainer ---- */

/* The publisher with a log into a temporary directory: every message
 * pushed is in the log, byte for byte and in order, the config handed
 * over first; a second config (a reload) lands in the open file; the
 * log's counters add up.  No subscriber: the log does not need one.  (A
 * config handed over before the first file opens is replaced by a newer
 * one: a file starts with the config current when it opens.) */
static void test_flight_log(void **state)
{
	static struct gyr_lcm_pub pub;
	struct gyr_flightlog_config lc;
	struct gyr_flightlog_stats ls;
	char dir[] = "/tmp/test_lcm_memq.XXXXXX", path[128], cmd[160];
	unsigned char a[GYR_LCM_SLOT_BYTES];
	lcm_eventlog_event_t *ev;
	int64_t next_raw = 0;
	unsigned configs = 0, raws = 0, n = 0;
	(void)state;

	assert_non_null(mkdtemp(dir));
	assert_int_equal(gyr_flightlog_config_from(&lc, dir, 64, 3600, 4, NULL), 0);
	assert_int_equal(gyr_lcm_pub_start_log(&pub, "memq://", 1024, 0, &lc), 0);
	assert_int_equal(gyr_lcm_pub_config(&pub, "CONFIG-0", 8), 0);
	for (int64_t k = 0; k < TICKS; k++) {
		gyrod_raw_t raw;
		make_raw(k, &raw);
		assert_int_equal(gyr_lcm_pub_raw(&pub, &raw), 0);
		/* the file opens with the first message, with the config then
		 * current first: wait for it, so that it is CONFIG-0 */
		for (int i = 0; k == 0 && i < 400; i++) {
			struct timespec ts = { 0, 5000000 };
			gyr_lcm_pub_log_stats(&pub, &ls);
			if (ls.events >= 2)
				break;
			nanosleep(&ts, NULL);
		}
		if (k == TICKS / 2)
			assert_int_equal(gyr_lcm_pub_config(&pub, "CONFIG-1", 8), 0);
	}
	assert_int_equal(gyr_lcm_pub_stop(&pub), 0);
	gyr_lcm_pub_log_stats(&pub, &ls);
	assert_int_equal(ls.state, GYR_FLIGHTLOG_WRITING);
	assert_int_equal(ls.files, 1);
	assert_int_equal(ls.dropped + ls.write_errors + ls.open_failures, 0);
	snprintf(path, sizeof path, "%s/gyrod-000001.lcm", dir);
	lcm_eventlog_t *l = lcm_eventlog_create(path, "r");
	assert_non_null(l);
	while ((ev = lcm_eventlog_read_next_event(l)) != NULL) {
		if (n == 0) /* first: the config */
			assert_string_equal(ev->channel, GYR_LCM_CH_CONFIG);
		if (!strcmp(ev->channel, GYR_LCM_CH_CONFIG)) {
			char want[9];
			snprintf(want, sizeof want, "CONFIG-%u", configs++);
			assert_int_equal(ev->datalen, 8);
			assert_memory_equal(ev->data, want, 8);
		} else {
			gyrod_raw_t raw;
			assert_string_equal(ev->channel, GYR_LCM_CH_RAW);
			make_raw(next_raw++, &raw);
			int len = gyrod_raw_t_encode(a, 0, (int)sizeof a, &raw);
			assert_int_equal(ev->datalen, len);
			assert_memory_equal(ev->data, a, (size_t)len);
			raws++;
		}
		n++;
		lcm_eventlog_free_event(ev);
	}
	lcm_eventlog_destroy(l);
	assert_int_equal(configs, 2);
	assert_int_equal(raws, TICKS);
	assert_int_equal(ls.events, TICKS + 2);

	/* the health fields carry the log's counters */
	gyrod_health_t h;
	memset(&h, 0, sizeof h);
	gyr_lcm_pub_fill_health(&pub, &h);
	assert_int_equal(h.log_events, TICKS + 2);
	assert_int_equal(h.log_files, 1);
	assert_int_equal(h.log_state, GYR_FLIGHTLOG_WRITING);
	snprintf(cmd, sizeof cmd, "rm -rf '%s'", dir);
	assert_int_equal(system(cmd), 0);
}

/* ---- drops: a burst into a small ring ---- */

#define BURST 20000

static void test_burst_drops_counted(void **state)
{
	static struct gyr_lcm_pub pub;
	struct rx r;
	int accepted = 0, dropped = 0;
	(void)state;

	memset(&r, 0, sizeof(r));
	assert_int_equal(gyr_lcm_pub_start(&pub, "memq://", 8, 0), 0);
	lcm_t *lcm = gyr_lcm_pub_lcm(&pub);
	gyrod_raw_t_subscription_t *s = gyrod_raw_t_subscribe(lcm, GYR_LCM_CH_RAW, on_raw, &r);
	assert_non_null(s);
	gyrod_raw_t_subscription_set_queue_capacity(s, BURST + 10);

	/* as fast as possible: the drainer naps 200 us when it finds the ring
	 * empty, an 8-slot ring overflows */
	for (int64_t k = 0; k < BURST; k++) {
		gyrod_raw_t m;
		make_raw(k, &m);
		int rc = gyr_lcm_pub_raw(&pub, &m);
		if (rc == 0)
			accepted++;
		else if (rc == -ENOSPC)
			dropped++;
		else
			fail_msg("push returned %d", rc);
	}

	/* wait for the drainer to publish everything accepted, then dispatch */
	struct gyr_lcm_stats st;
	double t_end = now_s() + 5.0;
	do {
		/* a nap, not a spin: under valgrind, which runs one thread at a
		 * time, a spinning waiter can starve the drainer past t_end */
		nanosleep(&(struct timespec){ .tv_nsec = 1000000 }, NULL);
		gyr_lcm_pub_stats(&pub, GYR_LCM_RAW, &st);
	} while (st.published + st.publish_errors < (uint64_t)accepted && now_s() < t_end);
	while (r.raw < accepted && now_s() < t_end)
		lcm_handle_timeout(lcm, 20);

	print_message("burst: %d pushed, %d accepted, %d dropped, %d received\n", BURST,
		      accepted, dropped, r.raw);
	assert_int_equal(accepted + dropped, BURST);
	assert_int_equal(st.pushed, (uint64_t)accepted);
	assert_int_equal(st.dropped, (uint64_t)dropped);
	assert_int_equal(st.published, (uint64_t)accepted);
	assert_int_equal(st.publish_errors, 0);
	assert_int_equal(r.raw, accepted);
	assert_int_equal(r.bad, 0);
	assert_int_equal(r.raw_reorder, 0); /* gaps are drops, never reordering */
	assert_true(dropped > 0);

	gyrod_health_t h;
	memset(&h, 0, sizeof(h));
	gyr_lcm_pub_fill_health(&pub, &h);
	assert_int_equal(h.lcm_dropped[GYR_LCM_RAW], dropped);
	assert_int_equal(h.lcm_published[GYR_LCM_RAW], accepted);
	gyr_lcm_pub_summary(&pub, stderr);

	gyrod_raw_t_unsubscribe(lcm, s);
	assert_int_equal(gyr_lcm_pub_stop(&pub), 0);
}

/* ---- GYROD_CYCLE: cycles pushed one by one, published in batches ---- */

struct batches {
	int messages;      /* batches received */
	int cycles;        /* cycles in them */
	int max_n, min_n;  /* batch sizes seen */
	int out_of_order;  /* a cycle whose tick is not the previous + 1 */
	int bad;           /* a cycle that differs from what was pushed */
	int64_t last_tick;
	int want;
};

static void make_cycle(int64_t k, gyrod_cycle_t *c)
{
	memset(c, 0, sizeof(*c));
	c->utime = 1700000000000000 + k * 1000;
	c->tick = k;
	make_raw(k, &c->raw);
	make_observer(k, &c->observer);
	c->timing.lateness_ns = k * 7;
}

static void on_batch(const lcm_recv_buf_t *rb, const char *ch, const gyrod_cycle_batch_t *b,
		     void *u)
{
	struct batches *r = u;
	(void)rb;
	(void)ch;
	r->messages++;
	if (b->n > r->max_n)
		r->max_n = b->n;
	if (r->min_n == 0 || b->n < r->min_n)
		r->min_n = b->n;
	for (int i = 0; i < b->n; i++) {
		gyrod_cycle_t want;
		unsigned char e1[GYR_LCM_SLOT_BYTES], e2[GYR_LCM_SLOT_BYTES];
		const gyrod_cycle_t *c = &b->cycle[i];
		make_cycle(c->tick, &want);
		int n1 = gyrod_cycle_t_encode(e1, 0, (int)sizeof e1, c);
		int n2 = gyrod_cycle_t_encode(e2, 0, (int)sizeof e2, &want);
		if (n1 < 0 || n1 != n2 || memcmp(e1, e2, (size_t)n1) != 0)
			r->bad++;
		if (c->tick != r->last_tick + 1)
			r->out_of_order++;
		r->last_tick = c->tick;
		r->cycles++;
	}
}

static int all_cycles(const struct batches *r)
{
	return r->cycles >= r->want;
}

/* Push `count` cycles with batches of `batch`; receive them WITHOUT stopping
 * the publisher (so a partial batch must go out by its age). */
static void run_batches(unsigned batch, int count, struct batches *r, struct gyr_lcm_stats *st)
{
	static struct gyr_lcm_pub pub;

	memset(r, 0, sizeof(*r));
	r->last_tick = -1;
	r->want = count;
	assert_int_equal(gyr_lcm_pub_start(&pub, "memq://", 1024, batch), 0);
	lcm_t *lcm = gyr_lcm_pub_lcm(&pub);
	gyrod_cycle_batch_t_subscription_t *sub =
		gyrod_cycle_batch_t_subscribe(lcm, GYR_LCM_CH_CYCLE, on_batch, r);
	assert_non_null(sub);
	gyrod_cycle_batch_t_subscription_set_queue_capacity(sub, 10000);
	for (int64_t k = 0; k < count; k++) {
		gyrod_cycle_t c;
		make_cycle(k, &c);
		assert_int_equal(gyr_lcm_pub_cycle(&pub, &c), 0);
	}
	/* no stop before every cycle arrived: the last partial batch must be
	 * published by its age */
	double t_end = now_s() + 5.0;
	while (!all_cycles(r) && now_s() < t_end)
		lcm_handle_timeout(lcm, 20);
	/* memq hands a message over inside lcm_publish, so the last batch can
	 * arrive here before the drainer counts it published: wait for the count */
	gyr_lcm_pub_stats(&pub, GYR_LCM_CYCLE, st);
	while (st->published < st->pushed && now_s() < t_end) {
		lcm_handle_timeout(lcm, 20);
		gyr_lcm_pub_stats(&pub, GYR_LCM_CYCLE, st);
	}
	gyrod_cycle_batch_t_unsubscribe(lcm, sub);
	assert_int_equal(gyr_lcm_pub_stop(&pub), 0);
}

static void test_cycle_batches(void **state)
{
	struct batches r;
	struct gyr_lcm_stats st;
	(void)state;

	/* 50 = 7 x 7 + 1: the last cycle waits alone until its age flushes it */
	run_batches(7, 50, &r, &st);
	assert_int_equal(r.cycles, 50);
	assert_int_equal(r.bad, 0);
	assert_int_equal(r.out_of_order, 0);
	assert_true(r.max_n <= 7);
	assert_true(r.messages >= 8); /* ceil(50 / 7); more only if the age split one */
	assert_int_equal(st.pushed, 50);
	assert_int_equal(st.published, 50);
	assert_int_equal(st.batches, (uint64_t)r.messages);
	assert_int_equal(st.dropped + st.rejected + st.publish_errors, 0);

	/* batch 1: one message per cycle */
	run_batches(1, 30, &r, &st);
	assert_int_equal(r.cycles, 30);
	assert_int_equal(r.messages, 30);
	assert_int_equal(r.max_n, 1);
	assert_int_equal(r.bad + r.out_of_order, 0);
	assert_int_equal(st.batches, 30);

	/* the largest batch fits (GYR_LCM_BATCH_MAX cycles in one message) */
	run_batches(GYR_LCM_BATCH_MAX, 3 * (int)GYR_LCM_BATCH_MAX, &r, &st);
	assert_int_equal(r.cycles, 3 * (int)GYR_LCM_BATCH_MAX);
	assert_int_equal(r.bad + r.out_of_order, 0);
	assert_int_equal(st.published, 3 * GYR_LCM_BATCH_MAX);
}

/* ---- stop publishes what is still queued ---- */

static void test_stop_flushes(void **state)
{
	static struct gyr_lcm_pub pub;
	(void)state;

	assert_int_equal(gyr_lcm_pub_start(&pub, "memq://", 4096, 0), 0);
	/* nobody subscribed: memq discards after lcm_publish returns 0, which is
	 * what is counted */
	for (int64_t k = 0; k < 3000; k++) {
		gyrod_command_t c;
		memset(&c, 0, sizeof(c));
		c.tick = k;
		c.stator_current[0] = 0.5;
		assert_int_equal(gyr_lcm_pub_command(&pub, &c), 0);
	}
	/* and a partial GYROD_CYCLE batch (13 = 10 + 3, default batch 10) */
	for (int64_t k = 0; k < 13; k++) {
		gyrod_cycle_t c;
		make_cycle(k, &c);
		assert_int_equal(gyr_lcm_pub_cycle(&pub, &c), 0);
	}
	assert_int_equal(gyr_lcm_pub_stop(&pub), 0);
	struct gyr_lcm_stats st;
	gyr_lcm_pub_stats(&pub, GYR_LCM_CYCLE, &st);
	assert_int_equal(st.published, 13);
	assert_true(st.batches >= 2);
	gyr_lcm_pub_stats(&pub, GYR_LCM_COMMAND, &st);
	assert_int_equal(st.pushed, 3000);
	assert_int_equal(st.published, 3000);
	assert_int_equal(st.dropped, 0);
	assert_int_equal(gyr_ring_count(&pub.ring), 0);
}

/* ---- rejects and bad arguments ---- */

static int enc_fail(void *buf, int offset, int maxlen, const void *msg)
{
	(void)buf;
	(void)offset;
	(void)maxlen;
	(void)msg;
	return -1;
}

static int size_huge(const void *msg)
{
	(void)msg;
	return (int)GYR_LCM_SLOT_BYTES + 1;
}

static int enc_bytes(void *buf, int offset, int maxlen, const void *msg)
{
	(void)msg;
	if (maxlen - offset < 4)
		return -1;
	memcpy((unsigned char *)buf + offset, "abcd", 4);
	return 4;
}

static void test_rejects_and_bad_args(void **state)
{
	static struct gyr_lcm_pub pub;
	gyrod_rate_t rate;
	(void)state;

	memset(&rate, 0, sizeof(rate));
	assert_int_equal(gyr_lcm_pub_start(NULL, "memq://", 8, 0), -EINVAL);
	assert_int_equal(gyr_lcm_pub_start(&pub, "memq://", 3, 0), -EINVAL);
	assert_int_equal(gyr_lcm_pub_start(&pub, "memq://", 1, 0), -EINVAL);
	assert_int_equal(gyr_lcm_pub_start(&pub, "nosuchprovider://", 8, 0), -EIO);
	assert_int_equal(gyr_lcm_pub_start(&pub, "memq://", 8, GYR_LCM_BATCH_MAX + 1), -EINVAL);
	assert_null(pub.storage);
	assert_int_equal(gyr_lcm_pub_rate(&pub, &rate), -EINVAL);  /* not started */
	assert_int_equal(gyr_lcm_pub_stop(&pub), -EINVAL);

	assert_int_equal(gyr_lcm_pub_start(&pub, "memq://", 0, 0), 0);
	assert_int_equal(pub.slots, GYR_LCM_SLOTS_DEFAULT);
	assert_int_equal(gyr_lcm_pub_rate(&pub, NULL), -EINVAL);
	assert_int_equal(gyr_lcm_pub_push(&pub, GYR_LCM_RATE, &rate, enc_fail, NULL), -EMSGSIZE);
	assert_int_equal(gyr_lcm_pub_push(&pub, GYR_LCM_RATE, &rate, enc_bytes, size_huge),
			 -EMSGSIZE);
	assert_int_equal(gyr_lcm_pub_push(&pub, GYR_LCM_NCHAN, &rate, enc_bytes, NULL), -EINVAL);
	assert_int_equal(gyr_lcm_pub_push(&pub, GYR_LCM_TIMING, &rate, enc_bytes, NULL), 0);
	assert_int_equal(gyr_lcm_pub_stop(&pub), 0);

	struct gyr_lcm_stats st;
	gyr_lcm_pub_stats(&pub, GYR_LCM_RATE, &st);
	assert_int_equal(st.rejected, 3);
	assert_int_equal(st.pushed, 0);
	gyr_lcm_pub_stats(&pub, GYR_LCM_TIMING, &st);
	assert_int_equal(st.pushed, 1);
	assert_int_equal(st.published, 1);

	assert_string_equal(gyr_lcm_channel_name(GYR_LCM_RAW), "GYROD_RAW");
	assert_string_equal(gyr_lcm_channel_name(GYR_LCM_TRUTH), "GYROSIM_TRUTH");
	assert_null(gyr_lcm_channel_name(GYR_LCM_NCHAN));
	assert_true(gyr_lcm_utime_now() > 1600000000000000);
}

int main(void)
{
	const struct CMUnitTest tests[] = {
		cmocka_unit_test(test_roundtrip),
		cmocka_unit_test(test_flight_log),
		cmocka_unit_test(test_burst_drops_counted),
		cmocka_unit_test(test_cycle_batches),
		cmocka_unit_test(test_stop_flushes),
		cmocka_unit_test(test_rejects_and_bad_args),
	};
	return cmocka_run_group_tests(tests, NULL, NULL);
}
