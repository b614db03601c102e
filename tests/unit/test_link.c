/*
 * test_link.c - the CAN link's state machine: an outage counts one down
 * event and one recovery whatever the number of checks in between; a
 * re-created interface asks for a reopen; a failed reopen keeps the link
 * down and is counted; the time down adds up the outages, the current one
 * included.  Expected values are worked out by hand from each scenario.
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include <cmocka.h>

#include "gyr_link.h"

#define MS 1000000LL

static void test_steady_up(void **state)
{
	struct gyr_link l;
	(void)state;

	gyr_link_init(&l);
	for (int i = 0; i < 10; i++)
		assert_int_equal(gyr_link_check(&l, i * 100 * MS, true, true), 0);
	assert_false(l.down);
	assert_int_equal(l.down_events, 0);
	assert_int_equal(l.recoveries, 0);
	assert_int_equal(gyr_link_down_ns(&l, 1000 * MS), 0);
}

/* Down from 100 ms to 400 ms (checks at 100, 200, 300 find it down). */
static void test_outage_counts_once(void **state)
{
	struct gyr_link l;
	(void)state;

	gyr_link_init(&l);
	assert_int_equal(gyr_link_check(&l, 0, true, true), 0);
	assert_int_equal(gyr_link_check(&l, 100 * MS, false, false), GYR_LINK_WENT_DOWN);
	assert_int_equal(gyr_link_check(&l, 200 * MS, false, false), 0);
	assert_int_equal(gyr_link_check(&l, 300 * MS, false, true), 0);
	assert_true(l.down);
	assert_int_equal(gyr_link_down_ns(&l, 350 * MS), 250 * MS);
	assert_int_equal(gyr_link_check(&l, 400 * MS, true, true), GYR_LINK_RECOVERED);
	assert_false(l.down);
	assert_int_equal(l.down_events, 1);
	assert_int_equal(l.recoveries, 1);
	assert_int_equal(l.checks_down, 3);
	assert_int_equal(l.last_outage_ns, 300 * MS);
	assert_int_equal(gyr_link_down_ns(&l, 900 * MS), 300 * MS);
	/* a second outage of 200 ms adds to the first */
	assert_int_equal(gyr_link_check(&l, 1000 * MS, false, true), GYR_LINK_WENT_DOWN);
	assert_int_equal(gyr_link_check(&l, 1200 * MS, true, true), GYR_LINK_RECOVERED);
	assert_int_equal(l.down_events, 2);
	assert_int_equal(l.recoveries, 2);
	assert_int_equal(gyr_link_down_ns(&l, 1500 * MS), 500 * MS);
}

/* The interface deleted and created again: up but a new index. */
static void test_recreated_reopens(void **state)
{
	struct gyr_link l;
	(void)state;

	gyr_link_init(&l);
	assert_int_equal(gyr_link_check(&l, 100 * MS, false, false), GYR_LINK_WENT_DOWN);
	assert_int_equal(gyr_link_check(&l, 200 * MS, true, false), GYR_LINK_REOPEN);
	assert_true(l.down); /* nothing decided until the reopen's outcome */
	assert_int_equal(gyr_link_reopened(&l, 200 * MS, false), GYR_LINK_REOPEN_FAILED);
	assert_true(l.down);
	assert_int_equal(l.down_events, 1); /* still the same outage */
	assert_int_equal(gyr_link_check(&l, 300 * MS, true, false), GYR_LINK_REOPEN);
	assert_int_equal(gyr_link_reopened(&l, 300 * MS, true),
			 GYR_LINK_REOPENED | GYR_LINK_RECOVERED);
	assert_false(l.down);
	assert_int_equal(l.reopens, 1);
	assert_int_equal(l.reopen_failures, 1);
	assert_int_equal(l.recoveries, 1);
	assert_int_equal(gyr_link_down_ns(&l, 400 * MS), 200 * MS);
}

/* Re-created between two checks, never seen down: a failed reopen takes
 * the link down (one event), a successful one is no recovery. */
static void test_reopen_while_up(void **state)
{
	struct gyr_link l;
	(void)state;

	gyr_link_init(&l);
	assert_int_equal(gyr_link_check(&l, 0, true, false), GYR_LINK_REOPEN);
	assert_int_equal(gyr_link_reopened(&l, 0, true), GYR_LINK_REOPENED);
	assert_int_equal(l.recoveries, 0);
	assert_int_equal(l.down_events, 0);
	assert_int_equal(gyr_link_check(&l, 100 * MS, true, false), GYR_LINK_REOPEN);
	assert_int_equal(gyr_link_reopened(&l, 100 * MS, false),
			 GYR_LINK_REOPEN_FAILED | GYR_LINK_WENT_DOWN);
	assert_int_equal(l.down_events, 1);
	assert_int_equal(l.checks_down, 0); /* the interface itself was up */
}

int main(void)
{
	const struct CMUnitTest tests[] = {
		cmocka_unit_test(test_steady_up),
		cmocka_unit_test(test_outage_counts_once),
		cmocka_unit_test(test_recreated_reopens),
		cmocka_unit_test(test_reopen_while_up),
	};
	return cmocka_run_group_tests(tests, NULL, NULL);
}
