/*
 * test_cycle.c - gyrod's real cycle (gyrod_cycle.c, the body of the run
 * loop) on the in-memory CAN port with a fake clock: no kernel, no bus.
 * A scripted sensor block feeds SENSOR frames; the test takes the link
 * down and up, re-creates the interface, wakes the cycle late, or stops
 * sending SYNCs, and checks what the daemon must do (docs/daemon.md),
 * each expected figure worked out from the schedule by hand:
 *   - an outage counts one down event and one recovery, the time down is
 *     that between the two housekeeping checks (every 100 ms), the command
 *     goes to 0 A once hold_max_s (20 ms) has passed without data, the
 *     refused sends are counted as netdown, and the observers restart;
 *   - a wake-up 3.4 periods late counts one overrun, 3 skipped deadlines,
 *     and the observers coast 4 periods in one step (3 periods skipped);
 *   - sync mode steps once per SYNC and stops after sync_timeout_s
 *     without one, counting the timeout.
 */
#include <errno.h>
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#include <cmocka.h>

#include "gyr_port_mem.h"
#include "gyrod.h"

#define MS 1000000LL
#define T0 (1000 * MS) /* the fake clock's start (0 means "no step yet" to gyr_sched) */

static struct gyrod D;
static struct gyr_port_mem M;

struct fake_clock {
	int64_t now;
	int64_t late_once; /* the next sleep wakes this much after its deadline */
};
static struct fake_clock C;

static int64_t fake_now(void *ctx)
{
	return ((struct fake_clock *)ctx)->now;
}

static int fake_sleep_until(void *ctx, int64_t t)
{
	struct fake_clock *c = ctx;

	if (t > c->now)
		c->now = t;
	c->now += c->late_once;
	c->late_once = 0;
	return 0;
}

static uint8_t sensor_ctr;

static void setup_daemon(enum gyr_config_mode mode)
{
	struct gyr_config_error err;
	char why[200];

	gyrod_init(&D);
	gyr_config_default(&D.cfg);
	D.cfg.mode = mode;
	D.cfg.sync_timeout_s = 0.5;
	D.cfg.lcm_url[0] = '\0';
	assert_int_equal(gyr_config_finish(&D.cfg, NULL, &err), 0);
	assert_int_equal(gyr_loop_init(&D.loop, &D.cfg.loop, why, sizeof why), GYR_OK);
	gyr_port_mem_init(&M);
	D.port = gyr_port_mem(&M);
	C.now = T0;
	C.late_once = 0;
	D.clock = (struct gyrod_clock){ fake_now, fake_sleep_until, &C };
	sensor_ctr = 0;
	gyrod_start(&D);
}

/* The sensor block's three SENSOR frames for the next cycle. */
static void push_samples(double gamma)
{
	for (unsigned j = 0; j < GYR_LOOP_CHANNELS; j++) {
		struct gyr_can_sensor s = { .tr_current_A = 0.0, .gamma_rad = gamma,
					    .counter = sensor_ctr };
		struct gyr_can_frame f;

		assert_true(gyr_can_encode_sensor(NULL, j, &s, &f) >= 0);
		assert_true(gyr_port_mem_push(&M, &f));
	}
	sensor_ctr++;
}

static void push_sync(uint8_t ctr)
{
	struct gyr_can_frame f;

	assert_true(gyr_can_encode_sync(NULL, ctr, &f) >= 0);
	assert_true(gyr_port_mem_push(&M, &f));
}

/* The stator current the last COMMAND the cycle produced says for ch. */
static double commanded(unsigned ch)
{
	struct gyr_can_msg m;

	for (unsigned i = 0; i < D.out.n_frames; i++)
		if (gyr_can_decode(NULL, &D.out.frames[i], &m) == 0 && m.kind == GYR_CAN_COMMAND)
			return m.u.commands[ch].stator_current_A;
	fail_msg("no COMMAND frame this cycle");
	return NAN;
}

static unsigned sent_commands(void)
{
	struct gyr_can_msg m;
	unsigned n = 0;

	for (unsigned i = 0; i < M.tx_n; i++)
		if (gyr_can_decode(NULL, &M.tx[i], &m) == 0 && m.kind == GYR_CAN_COMMAND)
			n++;
	return n;
}

static void test_timer_cycles_send_commands(void **state)
{
	(void)state;
	setup_daemon(GYR_CONFIG_MODE_TIMER);
	for (int k = 0; k < 100; k++) {
		push_samples(0.002);
		assert_int_equal(gyrod_cycle(&D), 0);
	}
	/* 100 cycles at 1 kHz: the clock moved 100 periods, one COMMAND each */
	assert_int_equal(C.now, T0 + 100 * MS);
	assert_int_equal((int)D.sched.cycles, 100);
	assert_int_equal((int)D.loop.n.rx_samples, 300);
	assert_int_equal(sent_commands(), 100);
	assert_int_equal((int)D.tx.netdown + (int)D.tx.other + (int)D.tx.enobufs, 0);
	assert_int_equal((int)D.sched.overruns, 0);
	/* a tilted block: the control pushes back (a non-zero command) */
	assert_true(fabs(commanded(0)) > 1e-6);
}

/* Down from the cycle that wakes at T0+201 ms to the one at T0+701 ms.
 * Housekeeping runs on the first cycle (T0+1 ms) and every 100 ms after:
 * checks at 201 (down) and 701 (up): 500 ms down. */
static void test_link_down_then_up(void **state)
{
	(void)state;
	setup_daemon(GYR_CONFIG_MODE_TIMER);
	for (int k = 1; k <= 1000; k++) {
		bool down = k >= 201 && k < 701;

		M.up = !down;
		if (!down)
			push_samples(0.002);
		assert_int_equal(gyrod_cycle(&D), 0);
		assert_int_equal(C.now, T0 + k * MS);
		if (k == 201)
			assert_true(D.link.down);
		if (k == 260) { /* 59 ms without data, past hold_max_s: 0 A */
			for (unsigned j = 0; j < GYR_LOOP_CHANNELS; j++) {
				assert_true(fabs(D.out.current[j]) <= 0.0);
				assert_true(fabs(commanded(j)) <= 0.0);
			}
		}
		if (k == 700)
			assert_true(D.link.down);
	}
	assert_false(D.link.down);
	assert_int_equal((int)D.link.down_events, 1);
	assert_int_equal((int)D.link.recoveries, 1);
	assert_int_equal((int)D.link.checks_down, 5); /* 201, 301, 401, 501, 601 */
	assert_int_equal(gyr_link_down_ns(&D.link, C.now), 500 * MS);
	/* every send while down was refused as netdown, none lost otherwise */
	assert_true(D.tx.netdown >= 500);
	assert_int_equal((int)D.tx.other, 0);
	assert_true(D.rx_netdown >= 500);
	for (unsigned j = 0; j < GYR_LOOP_CHANNELS; j++)
		assert_true(D.loop.n.observer_restarts[j] >= 1);
	/* running again: non-zero commands on real data */
	assert_true(fabs(commanded(0)) > 1e-6);
	/* HEALTH carries the same, field by field */
	gyrod_fill_health(&D, C.now, 0);
	assert_true(D.tm.health.link_up);
	assert_int_equal((int)D.tm.health.link_down_events, 1);
	assert_int_equal((int)D.tm.health.link_recoveries, 1);
	assert_int_equal((int)D.tm.health.link_down_us, 500000);
	assert_int_equal(D.tm.health.tx_netdown, (int64_t)D.tx.netdown);
	assert_int_equal(D.tm.health.rx_netdown, (int64_t)D.rx_netdown);
	assert_int_equal(D.tm.health.observer_restarts[2],
			 (int64_t)D.loop.n.observer_restarts[2]);
	assert_int_equal(D.tm.health.ticks, 1000);
}

/* The interface deleted and created again while the daemon runs: the
 * first reopen fails (counted, the link counts as down), the next works. */
static void test_recreated_interface_reopens(void **state)
{
	(void)state;
	setup_daemon(GYR_CONFIG_MODE_TIMER);
	for (int k = 1; k <= 400; k++) {
		if (k == 150) {
			M.recreated = true;
			M.reopen_fails = true;
		}
		if (k == 250)
			M.reopen_fails = false;
		if (!M.closed) /* no socket: what the block sends is lost */
			push_samples(0.002);
		assert_int_equal(gyrod_cycle(&D), 0);
	}
	/* checks at 201 (fails: down), 301 (reopened: recovered) */
	assert_int_equal((int)D.link.reopen_failures, 1);
	assert_int_equal((int)D.link.reopens, 1);
	assert_int_equal((int)D.link.down_events, 1);
	assert_int_equal((int)D.link.recoveries, 1);
	assert_int_equal(gyr_link_down_ns(&D.link, C.now), 100 * MS);
	assert_false(M.closed);
	assert_true(D.rx_other_err == 0); /* EBADF while known down is no error */
}

/* One wake-up 3.4 ms late at 1 kHz after cycle 10 (deadline T0+11 ms,
 * awake at T0+14.4 ms): the step covers round(4.4) = 4 periods (3 skipped),
 * the next sleep finds deadlines 12, 13, 14 passed: 1 overrun, 3 skipped,
 * the next wake at T0+15 ms.  STATUS reports the overrun. */
static void test_late_wakeup_counts_an_overrun(void **state)
{
	struct gyr_can_msg m;
	bool status_seen = false;

	(void)state;
	setup_daemon(GYR_CONFIG_MODE_TIMER);
	for (int k = 1; k <= 10; k++) {
		push_samples(0.002);
		assert_int_equal(gyrod_cycle(&D), 0);
	}
	assert_int_equal((int)D.loop.n.periods_skipped, 0);
	C.late_once = 3400000;
	push_samples(0.002);
	assert_int_equal(gyrod_cycle(&D), 0);
	assert_int_equal(C.now, T0 + 14 * MS + 400000);
	assert_int_equal((int)D.out.periods, 4);
	assert_int_equal((int)D.loop.n.periods_skipped, 3);
	assert_int_equal((int)D.sched.overruns, 0); /* counted at the next sleep */
	for (int k = 0; k < 200; k++) {
		push_samples(0.002);
		assert_int_equal(gyrod_cycle(&D), 0);
		if (k == 0) {
			assert_int_equal(C.now, T0 + 15 * MS);
			assert_int_equal((int)D.out.periods, 1);
		}
	}
	assert_int_equal((int)D.sched.overruns, 1);
	assert_int_equal((int)D.sched.skipped, 3);
	assert_int_equal((int)D.loop.n.periods_skipped, 3);
	for (unsigned i = 0; i < M.tx_n; i++)
		if (gyr_can_decode(NULL, &M.tx[i], &m) == 0 && m.kind == GYR_CAN_STATUS) {
			status_seen = true;
			if (i + 50 > M.tx_n) /* the last ones: after the overrun */
				assert_int_equal((int)m.u.status.overruns, 1);
		}
	assert_true(status_seen);
}

/* Sync mode: a cycle per SYNC, the frames after a SYNC wait for the next
 * cycle; no SYNC for sync_timeout_s (0.5 s): stop, one timeout counted. */
static void test_sync_mode_and_timeout(void **state)
{
	(void)state;
	setup_daemon(GYR_CONFIG_MODE_SYNC);
	push_samples(0.002);
	for (int k = 0; k < 50; k++) {
		/* this cycle's SYNC, then the next cycle's samples in the same batch */
		push_sync((uint8_t)k);
		push_samples(0.002);
		assert_int_equal(gyrod_cycle(&D), 0);
		assert_int_equal((int)D.carry.n, 3);
		assert_int_equal((int)M.rx_n, 0);
	}
	/* 50 cycles took 50 x 3 samples; the last 3 wait in the carry */
	assert_int_equal((int)D.loop.n.rx_samples, 150);
	assert_int_equal((int)D.sched.cycles, 50);
	assert_int_equal((int)D.loop.n.rx_sync, 50);
	assert_int_equal((int)D.loop.n.ticks, 50);
	assert_int_equal(gyrod_cycle(&D), 1);
	assert_int_equal((int)D.sync_timeouts, 1);
	assert_true(C.now - T0 >= 500 * MS);
	gyrod_fill_health(&D, C.now, 0);
	assert_int_equal((int)D.tm.health.sync_timeouts, 1);
}

int main(void)
{
	const struct CMUnitTest tests[] = {
		cmocka_unit_test(test_timer_cycles_send_commands),
		cmocka_unit_test(test_link_down_then_up),
		cmocka_unit_test(test_recreated_interface_reopens),
		cmocka_unit_test(test_late_wakeup_counts_an_overrun),
		cmocka_unit_test(test_sync_mode_and_timeout),
	};
	return cmocka_run_group_tests(tests, NULL, NULL);
}
