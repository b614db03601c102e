/*
 * test_counters.c - the counter list (gyr_counters.h) against the message
 * that carries it: lcmtypes/health_t.lcm is parsed here, and every int64
 * counter field of it must be a row of the list, in the same order, with
 * the same shape (scalar or [3]), and every row must be a field.  Every row
 * has a unit, a who and a meaning; the rows marked rejected are exactly
 * the loop's rejections, and their sum is gyr_loop_rx_rejected's.
 */
#include <ctype.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <cmocka.h>

#include "gyr_counters.h"

static const struct gyr_counter_info rows[] = GYR_COUNTERS_TABLE;
#define N_ROWS (sizeof rows / sizeof rows[0])

struct field {
	char type[16], name[64];
	unsigned dim; /* 1: scalar */
};

/* The fields of health_t.lcm: "TYPE NAME;" or "TYPE NAME[N];" lines,
 * comments and constants skipped. */
static unsigned parse_lcm(const char *path, struct field *f, unsigned max)
{
	FILE *fp = fopen(path, "r");
	char line[512];
	unsigned n = 0;

	if (!fp)
		fail_msg("%s: cannot open (the tests run from the repository root)", path);
	while (fgets(line, sizeof line, fp) && n < max) {
		char *p = line, *cm = strstr(line, "//");
		char type[16], name[64];
		unsigned dim = 1;

		if (cm)
			*cm = '\0';
		while (isspace((unsigned char)*p))
			p++;
		if (!strncmp(p, "const ", 6) || !*p)
			continue;
		if (sscanf(p, "%15s %63[A-Za-z0-9_][%u];", type, name, &dim) < 2)
			continue;
		if (!strcmp(type, "package") || !strcmp(type, "struct") || type[0] == '{' ||
		    type[0] == '}')
			continue;
		snprintf(f[n].type, sizeof f[n].type, "%s", type);
		snprintf(f[n].name, sizeof f[n].name, "%s", name);
		f[n].dim = dim;
		n++;
	}
	fclose(fp);
	return n;
}

/* Fields that are not counters of the list: the header, the link state
 * (a boolean), and the publisher's own block, which its thread fills
 * (gyr_lcm_pub_fill_health): the per-channel lcm_* arrays and the own
 * log's log_* state and counters. */
static int not_a_counter(const struct field *f)
{
	return !strcmp(f->name, "utime") || !strcmp(f->name, "tick") ||
	       !strcmp(f->name, "state") || !strcmp(f->name, "link_up") ||
	       !strncmp(f->name, "lcm_", 4) || !strncmp(f->name, "log_", 4);
}

static void test_list_matches_health_lcm(void **state)
{
	static struct field f[256];
	unsigned n = parse_lcm("lcmtypes/health_t.lcm", f, 256), r = 0, skipped = 0;

	(void)state;
	assert_true(n > 40); /* the parse found the struct */
	assert_int_equal(N_ROWS, GYR_COUNTERS_N);
	for (unsigned i = 0; i < n; i++) {
		if (not_a_counter(&f[i])) {
			skipped++;
			continue;
		}
		if (r >= N_ROWS)
			fail_msg("health_t.%s: not in GYR_COUNTERS", f[i].name);
		if (strcmp(f[i].name, rows[r].name))
			fail_msg("health_t field %u is %s, GYR_COUNTERS row %u is %s", i, f[i].name, r,
				 rows[r].name);
		if (strcmp(f[i].type, "int64_t"))
			fail_msg("health_t.%s: %s, want int64_t", f[i].name, f[i].type);
		if (f[i].dim != rows[r].channels)
			fail_msg("health_t.%s: [%u], the list says %u", f[i].name, f[i].dim,
				 rows[r].channels);
		r++;
	}
	if (r != N_ROWS)
		fail_msg("GYR_COUNTERS row %s is not in health_t.lcm", rows[r].name);
	/* utime, tick, state, link_up, the three lcm_* arrays and the own
	 * log's eight log_* fields */
	assert_int_equal(skipped, 15);
}

static void test_rows_are_documented(void **state)
{
	(void)state;
	for (size_t i = 0; i < N_ROWS; i++) {
		if (!rows[i].unit[0] || !rows[i].who[0] || strlen(rows[i].meaning) < 8)
			fail_msg("%s: unit, who and meaning must be given", rows[i].name);
		for (size_t k = 0; k < i; k++)
			if (!strcmp(rows[i].name, rows[k].name))
				fail_msg("%s listed twice", rows[i].name);
	}
}

/* The rows marked rejected: the loop's rejections, named by hand here
 * from docs/lcm.md ("rejected: ..."), and their sum. */
static void test_rejected_rows(void **state)
{
	static const char *const want[] = { "rx_unknown_id", "rx_bad_len", "rx_bad_format",
					    "rx_bad_value", "rx_seq_repeat", "rx_stuck",
					    "rx_gated", "rx_distrusted" };
	struct gyr_loop_counters n;
	struct gyr_counters c;
	unsigned found = 0;

	(void)state;
	for (size_t i = 0; i < N_ROWS; i++) {
		int listed = 0;
		for (size_t k = 0; k < sizeof want / sizeof want[0]; k++)
			listed |= !strcmp(rows[i].name, want[k]);
		if (rows[i].rejected != listed)
			fail_msg("%s: rejected %d, want %d", rows[i].name, rows[i].rejected, listed);
		if (rows[i].rejected && !rows[i].from_loop)
			fail_msg("%s: a rejection must be the loop's", rows[i].name);
		found += (unsigned)listed;
	}
	assert_int_equal(found, 8);
	memset(&n, 0, sizeof n);
	n.dec.rx_unknown_id = 1;
	n.dec.rx_bad_len = 2;
	n.dec.rx_bad_format = 4;
	n.dec.rx_bad_value = 8;
	n.rx_seq_repeat = 16;
	n.rx_stuck = 32;
	n.rx_gated = 64;
	n.rx_distrusted = 128;
	n.rx_seq_jump = 1000; /* accepted: not a rejection */
	n.rx_ignored = 2000;
	assert_int_equal((int)gyr_loop_rx_rejected(&n), 255);
	/* the loop's rows are copied by name */
	n.icorr_clamped = 77;
	n.stale_ticks[2] = 5;
	memset(&c, 0, sizeof c);
	gyr_counters_from_loop(&c, &n);
	assert_int_equal((int)c.icorr_clamped, 77);
	assert_int_equal((int)c.stale_ticks[2], 5);
	assert_int_equal((int)c.rx_seq_jump, 1000);
	assert_int_equal((int)c.tx_frames, 0); /* a daemon row: untouched */
}

/* gyrosim's list: every shared row is a row of GYR_COUNTERS (the same
 * counter, so it means the same in both programs' summaries), every own
 * row is documented and named apart from GYR_COUNTERS's. */
static void test_sim_rows(void **state)
{
	static const struct gyr_sim_counter_info sim[] = GYR_SIM_COUNTERS_TABLE;
	unsigned shared = 0;

	(void)state;
	for (size_t i = 0; i < sizeof sim / sizeof sim[0]; i++) {
		int in_list = 0;
		for (size_t k = 0; k < N_ROWS; k++)
			in_list |= !strcmp(sim[i].name, rows[k].name);
		if (!sim[i].meaning) {
			if (!in_list)
				fail_msg("gyrosim's %s: shared, but no row of GYR_COUNTERS", sim[i].name);
			shared++;
		} else {
			if (in_list)
				fail_msg("gyrosim's %s: described again; share GYR_COUNTERS's row",
					 sim[i].name);
			if (!sim[i].unit[0] || !sim[i].who[0] || strlen(sim[i].meaning) < 8)
				fail_msg("gyrosim's %s: unit, who and meaning must be given",
					 sim[i].name);
		}
		for (size_t k = 0; k < i; k++)
			if (!strcmp(sim[i].name, sim[k].name))
				fail_msg("gyrosim's %s listed twice", sim[i].name);
	}
	/* the decoder's five, the receive and send classes, saturation, overruns */
	assert_int_equal(shared, 5 + 6 + 4 + 1 + 1);
}

int main(void)
{
	const struct CMUnitTest tests[] = {
		cmocka_unit_test(test_list_matches_health_lcm),
		cmocka_unit_test(test_rows_are_documented),
		cmocka_unit_test(test_rejected_rows),
		cmocka_unit_test(test_sim_rows),
	};
	return cmocka_run_group_tests(tests, NULL, NULL);
}
