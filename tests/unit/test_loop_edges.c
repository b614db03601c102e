/*
 * test_loop_edges.c - the loop (src/core/gyr_loop.c) on what the other
 * tests do not feed it: a clean stop's zero commands, classic and CAN FD;
 * SYNC, SENSOR_FD, gyrod's own frames and malformed frames on receive;
 * and every setting gyr_loop_init refuses, with its reason.  test_loop.c
 * checks the loop's behaviour over time.
 */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#include <cmocka.h>

#include "gyr_loop.h"

static struct gyr_loop lp;
static struct gyr_loop_output out;

#define T0 1000000000ull
#define MS 1000000ull

static void init(struct gyr_loop_config *c)
{
	char why[200];

	assert_int_equal(gyr_loop_init(&lp, c, why, sizeof why), GYR_OK);
}

/* A clean stop: zero correction current, then zero stator current, no
 * flags, this tick's counter (mod 16 in the classic COMMAND), in the
 * CORRECTION and COMMAND frames, or in one COMMAND_FD frame. */
static void test_zero_commands(void **state)
{
	struct gyr_loop_config c;
	struct gyr_can_frame f[GYR_LOOP_ZERO_FRAMES];
	struct gyr_can_msg m;

	(void)state;
	gyr_loop_config_default(&c);
	init(&c);
	for (unsigned k = 0; k < 5; k++)
		gyr_loop_step(&lp, T0 + k * MS, &out);
	assert_int_equal(gyr_loop_zero_commands(&lp, f), 2);
	assert_int_equal(gyr_can_decode(&c.ids, &f[0], &m), 0);
	assert_int_equal(m.kind, GYR_CAN_CORRECTION);
	for (unsigned j = 0; j < 3; j++)
		assert_true(fabs(m.u.correction.v[j]) < 1e-300);
	assert_int_equal(gyr_can_decode(&c.ids, &f[1], &m), 0);
	assert_int_equal(m.kind, GYR_CAN_COMMAND);
	for (unsigned j = 0; j < 3; j++) {
		assert_true(fabs(m.u.commands[j].stator_current_A) < 1e-300);
		assert_int_equal(m.u.commands[j].flags, 0);
	}
	assert_int_equal(m.u.commands[0].counter, (uint8_t)(lp.n.ticks & 0x0Fu));
	c.fd = true;
	init(&c);
	gyr_loop_step(&lp, T0, &out);
	/* FD: the step's own command goes out as one COMMAND_FD frame too */
	assert_int_equal(gyr_can_decode(&c.ids, &out.frames[0], &m), 0);
	assert_int_equal(m.kind, GYR_CAN_COMMAND_FD);
	assert_int_equal(gyr_loop_zero_commands(&lp, f), 1);
	assert_int_equal(gyr_can_decode(&c.ids, &f[0], &m), 0);
	assert_int_equal(m.kind, GYR_CAN_COMMAND_FD);
	for (unsigned j = 0; j < 3; j++)
		assert_true(fabs(m.u.commands[j].stator_current_A) < 1e-300);
}

static void test_receive_kinds(void **state)
{
	struct gyr_loop_config c;
	struct gyr_can_frame f;
	struct gyr_can_sensor s[3];
	struct gyr_can_command cmd[3] = { { 0.1, 0.0, 0, 3 }, { 0.1, 0.0, 0, 3 }, { 0.1, 0.0, 0, 3 } };

	(void)state;
	gyr_loop_config_default(&c);
	init(&c);
	/* SYNC: counted, its counter kept, seen until the step */
	assert_int_equal(gyr_can_encode_sync(&c.ids, 42, &f), 0);
	assert_int_equal(gyr_loop_rx(&lp, &f, T0), 0);
	assert_int_equal(lp.n.rx_sync, 1);
	assert_int_equal(lp.sync_counter, 42);
	assert_true(lp.sync_seen);
	/* gyrod's own COMMAND on the bus: ignored, counted */
	assert_int_equal(gyr_can_encode_command(&c.ids, cmd, &f), 0);
	assert_int_equal(gyr_loop_rx(&lp, &f, T0), 0);
	assert_int_equal(lp.n.rx_ignored, 1);
	/* one SENSOR_FD frame: a sample waits on every channel */
	for (unsigned j = 0; j < 3; j++) {
		s[j].tr_current_A = 0.001 * j;
		s[j].gamma_rad = 0.002 * (j + 1);
		s[j].counter = (uint8_t)(7 + j);
	}
	assert_int_equal(gyr_can_encode_sensor_fd(&c.ids, s, &f), 0);
	assert_int_equal(gyr_loop_rx(&lp, &f, T0), 0);
	for (unsigned j = 0; j < 3; j++) {
		assert_true(lp.ch[j].have_sample);
		assert_true(fabs(lp.ch[j].rx_gamma_rad - 0.002 * (j + 1)) < 1e-9);
	}
	gyr_loop_step(&lp, T0 + 100000, &out);
	for (unsigned j = 0; j < 3; j++)
		assert_true(out.fresh[j]);
	assert_int_equal(lp.n.rx_samples, 3);
	/* a SENSOR frame sent as CAN FD: wrong format, the channel rejected */
	assert_int_equal(gyr_can_encode_sensor(&c.ids, 2, &s[2], &f), 0);
	f.fd = true;
	assert_int_equal(gyr_loop_rx(&lp, &f, T0 + MS), GYR_CAN_EBAD_FORMAT);
	assert_int_equal(lp.n.dec.rx_bad_format, 1);
	assert_true(lp.ch[2].rejected);
	/* a SENSOR_FD frame of the wrong length: every channel rejected */
	assert_int_equal(gyr_can_encode_sensor_fd(&c.ids, s, &f), 0);
	f.len = 20;
	assert_int_equal(gyr_loop_rx(&lp, &f, T0 + MS), GYR_CAN_EBAD_LEN);
	for (unsigned j = 0; j < 3; j++)
		assert_true(lp.ch[j].rejected);
	assert_int_equal(lp.n.dec.rx_frames, 5);
}

static void expect_refused(const struct gyr_loop_config *c, const char *needle)
{
	char why[200] = "";

	assert_int_not_equal(gyr_loop_init(&lp, c, why, sizeof why), GYR_OK);
	if (!strstr(why, needle))
		fail_msg("'%s' lacks '%s'", why, needle);
	assert_int_not_equal(gyr_loop_init(&lp, c, NULL, 0), GYR_OK);
}

static void test_init_refuses(void **state)
{
	struct gyr_loop_config c, d;
	const char *range = "loop settings out of range";

	(void)state;
	gyr_loop_config_default(&d);
	c = d, c.rate_hz = 0.0;
	expect_refused(&c, range);
	c = d, c.rate_hz = INFINITY;
	expect_refused(&c, range);
	c = d, c.i_limit_A = 0.0;
	expect_refused(&c, range);
	c = d, c.gamma_max_rad = NAN;
	expect_refused(&c, range);
	c = d, c.stale_after_s = 0.0;
	expect_refused(&c, range);
	c = d, c.hold_max_s = 0.5 * d.stale_after_s;
	expect_refused(&c, range);
	c = d, c.hold_max_s = INFINITY;
	expect_refused(&c, range);
	c = d, c.innovation_max_rad = 0.0;
	expect_refused(&c, range);
	c = d, c.innovation_max_rad = INFINITY;
	expect_refused(&c, range);
	c = d, c.stuck_after_s = -1.0;
	expect_refused(&c, range);
	c = d, c.stuck_after_s = INFINITY;
	expect_refused(&c, range);
	c = d, c.ids.rate = c.ids.sync;
	expect_refused(&c, "CAN identifiers");
	c = d, c.comp.mode = GYR_COMP_ALGORITHMIC, c.comp.icorr_max_A = 0.0;
	expect_refused(&c, "compensation settings out of range");
	/* H_nom and k_d reach the compensation's check first (its gyro
	 * constants), even with compensation off */
	c = d, c.H_nom[1] = 0.0;
	expect_refused(&c, "compensation settings out of range");
	c = d, c.k_d[2] = INFINITY;
	expect_refused(&c, "compensation settings out of range");
	c = d, c.spec[0].model.J = -1.0;
	expect_refused(&c, "channel 0: J must be finite and > 0");
}

int main(void)
{
	const struct CMUnitTest tests[] = {
		cmocka_unit_test(test_zero_commands),
		cmocka_unit_test(test_receive_kinds),
		cmocka_unit_test(test_init_refuses),
	};
	return cmocka_run_group_tests(tests, NULL, NULL);
}
