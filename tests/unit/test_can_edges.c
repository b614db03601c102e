/*
 * test_can_edges.c - the CAN codec's table and helpers at their edges
 * (src/core/gyr_can.c): every kind's name, look-ups that find nothing,
 * NULL arguments and bad channels refused, the CAN FD payload lengths ISO
 * 11898-1 allows (0..8, 12, 16, 20, 24, 32, 48, 64), and frame times
 * refused for rates that are not positive and finite.  test_can.c checks
 * the encodings themselves against hand-packed vectors.
 */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#include <cmocka.h>

#include "gyr_can.h"

static void test_kind_names(void **state)
{
	static const char *const names[] = { "UNKNOWN", "SYNC",       "SENSOR", "SENSOR_FD",
					     "COMMAND", "COMMAND_FD", "CORRECTION", "RATE",
					     "ACCEL", "STATUS" };

	(void)state;
	for (unsigned k = 0; k < sizeof names / sizeof names[0]; k++)
		assert_string_equal(gyr_can_kind_name((enum gyr_can_kind)k), names[k]);
	assert_string_equal(gyr_can_kind_name((enum gyr_can_kind)42), "UNKNOWN");
}

/* Look-ups: no table entry for UNKNOWN or channel 3; the ids of each
 * message under custom ids follow the ids, and a NULL message has id 0. */
static void test_lookups(void **state)
{
	struct gyr_can_ids ids;
	const struct gyr_can_message_desc *m;

	(void)state;
	assert_null(gyr_can_message_find(GYR_CAN_UNKNOWN, 0));
	assert_null(gyr_can_message_find(GYR_CAN_SENSOR, 3));
	/* one COMMAND for all three channels: the channel does not pick it */
	assert_ptr_equal(gyr_can_message_find(GYR_CAN_COMMAND, 1),
			 gyr_can_message_find(GYR_CAN_COMMAND, 0));
	assert_null(gyr_can_message_find((enum gyr_can_kind)42, 0));
	assert_null(gyr_can_message(gyr_can_message_count()));
	assert_int_equal(gyr_can_message_id(NULL, NULL), 0);
	gyr_can_ids_default(&ids);
	ids.sensor_fd = 0x301;
	ids.command_fd = 0x302;
	ids.rate = 0x303;
	ids.accel = 0x304;
	ids.status = 0x305;
	ids.command = 0x306;
	ids.correction = 0x307;
	m = gyr_can_message_find(GYR_CAN_SENSOR_FD, 0);
	assert_int_equal(gyr_can_message_id(&ids, m), 0x301);
	m = gyr_can_message_find(GYR_CAN_COMMAND_FD, 0);
	assert_int_equal(gyr_can_message_id(&ids, m), 0x302);
	m = gyr_can_message_find(GYR_CAN_RATE, 0);
	assert_int_equal(gyr_can_message_id(&ids, m), 0x303);
	m = gyr_can_message_find(GYR_CAN_ACCEL, 0);
	assert_int_equal(gyr_can_message_id(&ids, m), 0x304);
	m = gyr_can_message_find(GYR_CAN_STATUS, 0);
	assert_int_equal(gyr_can_message_id(&ids, m), 0x305);
	m = gyr_can_message_find(GYR_CAN_COMMAND, 0);
	assert_int_equal(gyr_can_message_id(&ids, m), 0x306);
	assert_int_equal(gyr_can_message_id(NULL, m), GYR_CAN_ID_SENSOR0 + 0x10);
	m = gyr_can_message_find(GYR_CAN_CORRECTION, 0);
	assert_int_equal(gyr_can_message_id(&ids, m), 0x307);
	assert_int_equal(gyr_can_message_id(NULL, m), GYR_CAN_ID_SENSOR0 + 0x11);
}

static void test_encoders_refuse(void **state)
{
	struct gyr_can_frame f;
	struct gyr_can_command c[GYR_CAN_CHANNELS];
	struct gyr_can_sensor s[GYR_CAN_CHANNELS];
	struct gyr_can_vec3 v;
	struct gyr_can_status st;

	(void)state;
	memset(c, 0, sizeof c);
	memset(s, 0, sizeof s);
	memset(&v, 0, sizeof v);
	memset(&st, 0, sizeof st);
	assert_int_equal(gyr_can_encode_command(NULL, NULL, &f), GYR_CAN_EINVAL);
	assert_int_equal(gyr_can_encode_command(NULL, c, NULL), GYR_CAN_EINVAL);
	assert_int_equal(gyr_can_encode_correction(NULL, NULL, &f), GYR_CAN_EINVAL);
	assert_int_equal(gyr_can_encode_correction(NULL, &v, NULL), GYR_CAN_EINVAL);
	assert_int_equal(gyr_can_encode_command_fd(NULL, NULL, &f), GYR_CAN_EINVAL);
	assert_int_equal(gyr_can_encode_command_fd(NULL, c, NULL), GYR_CAN_EINVAL);
	assert_int_equal(gyr_can_encode_sensor_fd(NULL, NULL, &f), GYR_CAN_EINVAL);
	assert_int_equal(gyr_can_encode_sensor_fd(NULL, s, NULL), GYR_CAN_EINVAL);
	assert_int_equal(gyr_can_encode_rate(NULL, NULL, &f), GYR_CAN_EINVAL);
	assert_int_equal(gyr_can_encode_accel(NULL, &v, NULL), GYR_CAN_EINVAL);
	assert_int_equal(gyr_can_encode_status(NULL, NULL, &f), GYR_CAN_EINVAL);
	assert_int_equal(gyr_can_encode_status(NULL, &st, NULL), GYR_CAN_EINVAL);
	/* and the valid ones work, to their own ids */
	assert_int_equal(gyr_can_encode_command_fd(NULL, c, &f), 0);
	assert_int_equal(f.id, GYR_CAN_ID_SENSOR0 + 0x18);
	assert_true(f.fd);
}

static void test_fd_lengths_and_times(void **state)
{
	struct gyr_can_fd_bits b;

	(void)state;
	for (unsigned len = 0; len <= 70; len++) {
		bool want = len <= 8 || len == 12 || len == 16 || len == 20 || len == 24 ||
			    len == 32 || len == 48 || len == 64;
		if (gyr_can_fd_len_valid(len) != want)
			fail_msg("length %u", len);
		assert_int_equal(gyr_can_fd_frame_bits_estimate(len, &b) == 0, want);
	}
	assert_int_equal(gyr_can_fd_frame_bits_estimate(8, NULL), GYR_CAN_EINVAL);
	assert_true(gyr_can_fd_frame_time_s(24, 0.0, 2e6) < 0.0);
	assert_true(gyr_can_fd_frame_time_s(24, 5e5, -1.0) < 0.0);
	assert_true(gyr_can_fd_frame_time_s(24, NAN, 2e6) < 0.0);
	assert_true(gyr_can_fd_frame_time_s(24, INFINITY, 2e6) < 0.0);
	assert_true(gyr_can_fd_frame_time_s(24, 5e5, INFINITY) < 0.0);
	assert_true(gyr_can_fd_frame_time_s(25, 5e5, 2e6) < 0.0);
	/* the arbitration part at the nominal rate, the rest at the data rate:
	 * with both rates equal the time is all bits over that rate */
	assert_int_equal(gyr_can_fd_frame_bits_estimate(24, &b), 0);
	assert_true(fabs(gyr_can_fd_frame_time_s(24, 1e6, 1e6) -
			 (double)(b.nominal_bits + b.data_bits) * 1e-6) < 1e-15);
}

int main(void)
{
	const struct CMUnitTest tests[] = {
		cmocka_unit_test(test_kind_names),
		cmocka_unit_test(test_lookups),
		cmocka_unit_test(test_encoders_refuse),
		cmocka_unit_test(test_fd_lengths_and_times),
	};
	return cmocka_run_group_tests(tests, NULL, NULL);
}
