/*
 * test_can.c - unit tests of the CAN codec (src/core/gyr_can.c).
 *
 * Run from the repository root: it compares the generated DBC with
 * can/gyrod.dbc and writes build/tests/can_vectors.txt, which
 * tests/unit/test_can_dbc.py decodes independently with cantools.
 * Overrides: GYR_CAN_DBC=<path>, GYR_CAN_VECTORS=<path>,
 * GYR_CAN_DBC_GENERATED=<path> (make unit sets the last two under $(BUILD)).
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "gyr_can.h"

/* ---- helpers ---------------------------------------------------------------- */

#define assert_near(a, b, tol) assert_near_impl((a), (b), (tol), #a, __FILE__, __LINE__)

static void assert_near_impl(double a, double b, double tol, const char *what, const char *file,
			     int line)
{
	if (!(fabs(a - b) <= tol)) {
		print_error("%s:%d: %s = %.17g, expected %.17g +- %.3g\n", file, line, what, a, b,
			    tol);
		fail();
	}
}

static void assert_frame(const struct gyr_can_frame *f, uint32_t id, uint8_t len, bool fd,
			 const uint8_t *bytes)
{
	assert_int_equal(f->id, id);
	assert_int_equal(f->len, len);
	assert_int_equal(f->fd, fd);
	assert_memory_equal(f->data, bytes, len);
	for (size_t i = len; i < sizeof f->data; i++)
		assert_int_equal(f->data[i], 0);
}

static struct gyr_can_frame make_frame(uint32_t id, uint8_t len, bool fd, const uint8_t *bytes)
{
	struct gyr_can_frame f;
	memset(&f, 0, sizeof f);
	f.id = id;
	f.len = len;
	f.fd = fd;
	if (bytes != NULL)
		memcpy(f.data, bytes, len);
	return f;
}

/* Test-side mapping between the payload structs and a flat array of physical
 * values in the signal order of the spec (same order as the table). */
static int enc_phys(enum gyr_can_kind kind, unsigned ch, const double *p, struct gyr_can_frame *f)
{
	struct gyr_can_sensor s[3];
	struct gyr_can_command c[3];
	struct gyr_can_vec3 v;
	struct gyr_can_status st;
	switch (kind) {
	case GYR_CAN_SYNC:
		return gyr_can_encode_sync(NULL, (uint8_t)p[0], f);
	case GYR_CAN_SENSOR:
	case GYR_CAN_SENSOR_FD:
		for (unsigned j = 0; j < 3; j++) {
			s[j].tr_current_A = p[3 * j + 0];
			s[j].gamma_rad = p[3 * j + 1];
			s[j].counter = (uint8_t)p[3 * j + 2];
		}
		return kind == GYR_CAN_SENSOR ? gyr_can_encode_sensor(NULL, ch, &s[0], f)
					      : gyr_can_encode_sensor_fd(NULL, s, f);
	case GYR_CAN_COMMAND:
		/* stator_current_0..2, flags_0..2, counter */
		for (unsigned j = 0; j < 3; j++) {
			c[j].stator_current_A = p[j];
			c[j].correction_current_A = 0.0;
			c[j].flags = (uint8_t)p[3 + j];
			c[j].counter = (uint8_t)p[6];
		}
		return gyr_can_encode_command(NULL, c, f);
	case GYR_CAN_COMMAND_FD:
		for (unsigned j = 0; j < 3; j++) {
			c[j].stator_current_A = p[4 * j + 0];
			c[j].correction_current_A = p[4 * j + 1];
			c[j].flags = (uint8_t)p[4 * j + 2];
			c[j].counter = (uint8_t)p[4 * j + 3];
		}
		return gyr_can_encode_command_fd(NULL, c, f);
	case GYR_CAN_CORRECTION:
	case GYR_CAN_RATE:
	case GYR_CAN_ACCEL:
		v.v[0] = p[0];
		v.v[1] = p[1];
		v.v[2] = p[2];
		v.counter = (uint8_t)p[3];
		return kind == GYR_CAN_RATE    ? gyr_can_encode_rate(NULL, &v, f)
		       : kind == GYR_CAN_ACCEL ? gyr_can_encode_accel(NULL, &v, f)
					       : gyr_can_encode_correction(NULL, &v, f);
	case GYR_CAN_STATUS:
		st.state = (uint8_t)p[0];
		st.ch_flags[0] = (uint8_t)p[1];
		st.ch_flags[1] = (uint8_t)p[2];
		st.ch_flags[2] = (uint8_t)p[3];
		st.overruns = (uint32_t)p[4];
		st.rx_errors = (uint32_t)p[5];
		st.counter = (uint8_t)p[6];
		return gyr_can_encode_status(NULL, &st, f);
	case GYR_CAN_UNKNOWN:
		break;
	}
	return -100;
}

static void dec_phys(const struct gyr_can_msg *m, double *p)
{
	switch (m->kind) {
	case GYR_CAN_SYNC:
		p[0] = m->u.sync_counter;
		break;
	case GYR_CAN_SENSOR:
	case GYR_CAN_SENSOR_FD:
		for (unsigned j = 0; j < (m->kind == GYR_CAN_SENSOR ? 1u : 3u); j++) {
			const struct gyr_can_sensor *s =
				m->kind == GYR_CAN_SENSOR ? &m->u.sensor : &m->u.sensor_fd[j];
			p[3 * j + 0] = s->tr_current_A;
			p[3 * j + 1] = s->gamma_rad;
			p[3 * j + 2] = s->counter;
		}
		break;
	case GYR_CAN_COMMAND:
		for (unsigned j = 0; j < 3u; j++) {
			p[j] = m->u.commands[j].stator_current_A;
			p[3 + j] = m->u.commands[j].flags;
			p[6] = m->u.commands[j].counter;
		}
		break;
	case GYR_CAN_COMMAND_FD:
		for (unsigned j = 0; j < 3u; j++) {
			const struct gyr_can_command *c = &m->u.commands[j];
			p[4 * j + 0] = c->stator_current_A;
			p[4 * j + 1] = c->correction_current_A;
			p[4 * j + 2] = c->flags;
			p[4 * j + 3] = c->counter;
		}
		break;
	case GYR_CAN_CORRECTION:
	case GYR_CAN_RATE:
	case GYR_CAN_ACCEL: {
		const struct gyr_can_vec3 *v = m->kind == GYR_CAN_RATE    ? &m->u.rate
					       : m->kind == GYR_CAN_ACCEL ? &m->u.accel
									  : &m->u.correction;
		p[0] = v->v[0];
		p[1] = v->v[1];
		p[2] = v->v[2];
		p[3] = v->counter;
		break;
	}
	case GYR_CAN_STATUS:
		p[0] = m->u.status.state;
		p[1] = m->u.status.ch_flags[0];
		p[2] = m->u.status.ch_flags[1];
		p[3] = m->u.status.ch_flags[2];
		p[4] = m->u.status.overruns;
		p[5] = m->u.status.rx_errors;
		p[6] = m->u.status.counter;
		break;
	case GYR_CAN_UNKNOWN:
		break;
	}
}

/* ---- identifiers --------------------------------------------------------------- */

static void test_ids_default(void **state)
{
	(void)state;
	struct gyr_can_ids ids;
	memset(&ids, 0xAB, sizeof ids);
	gyr_can_ids_default(&ids);
	assert_int_equal(ids.sync, 0x080);
	assert_int_equal(ids.sensor[0], 0x100);
	assert_int_equal(ids.sensor[1], 0x101);
	assert_int_equal(ids.sensor[2], 0x102);
	assert_int_equal(ids.sensor_fd, 0x108);
	assert_int_equal(ids.command, 0x110);
	assert_int_equal(ids.correction, 0x111);
	assert_int_equal(ids.command_fd, 0x118);
	assert_int_equal(ids.rate, 0x120);
	assert_int_equal(ids.accel, 0x121);
	assert_int_equal(ids.status, 0x122);
	assert_int_equal(gyr_can_ids_validate(&ids), 0);
	gyr_can_ids_default(NULL); /* must not crash */
}

static void test_ids_validate(void **state)
{
	(void)state;
	struct gyr_can_ids ids;
	assert_int_equal(gyr_can_ids_validate(NULL), GYR_CAN_EINVAL);

	gyr_can_ids_default(&ids);
	ids.sensor[1] = ids.sensor[0];
	assert_int_equal(gyr_can_ids_validate(&ids), GYR_CAN_EID_DUP);

	gyr_can_ids_default(&ids);
	ids.command_fd = ids.rate; /* duplicate across different message kinds */
	assert_int_equal(gyr_can_ids_validate(&ids), GYR_CAN_EID_DUP);

	gyr_can_ids_default(&ids);
	ids.status = ids.sync;
	assert_int_equal(gyr_can_ids_validate(&ids), GYR_CAN_EID_DUP);

	gyr_can_ids_default(&ids);
	ids.status = 0x800;
	assert_int_equal(gyr_can_ids_validate(&ids), GYR_CAN_EID_RANGE);

	gyr_can_ids_default(&ids);
	ids.correction = 0xFFFFFFFFu;
	assert_int_equal(gyr_can_ids_validate(&ids), GYR_CAN_EID_RANGE);

	gyr_can_ids_default(&ids);
	ids.sync = 0x7FF; /* largest legal id */
	ids.rate = 0x000; /* smallest legal id */
	assert_int_equal(gyr_can_ids_validate(&ids), 0);
}

static void test_custom_ids(void **state)
{
	(void)state;
	struct gyr_can_ids ids;
	struct gyr_can_frame f;
	struct gyr_can_msg m;
	const struct gyr_can_sensor s = { 1e-3, 0.1, 7 };
	gyr_can_ids_default(&ids);
	ids.sensor[2] = 0x300;
	assert_int_equal(gyr_can_encode_sensor(&ids, 2, &s, &f), 0);
	assert_int_equal(f.id, 0x300);
	assert_int_equal(gyr_can_decode(&ids, &f, &m), 0);
	assert_int_equal(m.kind, GYR_CAN_SENSOR);
	assert_int_equal(m.channel, 2);
	assert_int_equal(m.u.sensor.counter, 7);
	/* with the defaults 0x300 is unknown, and 0x102 is unknown with the custom ids */
	assert_int_equal(gyr_can_decode(NULL, &f, &m), GYR_CAN_EUNKNOWN_ID);
	f.id = 0x102;
	assert_int_equal(gyr_can_decode(&ids, &f, &m), GYR_CAN_EUNKNOWN_ID);

	ids.rate = 0x800;
	struct gyr_can_vec3 v = { { 0.0, 0.0, 0.0 }, 0 };
	assert_int_equal(gyr_can_encode_rate(&ids, &v, &f), GYR_CAN_EID_RANGE);
}

/* ---- the table ------------------------------------------------------------------ */

static void test_table(void **state)
{
	(void)state;
	static const char *const names[] = {
		"SYNC",       "SENSOR_0",   "SENSOR_1", "SENSOR_2", "SENSOR_FD", "COMMAND",
		"CORRECTION", "COMMAND_FD", "RATE",     "ACCEL",    "STATUS",
	};
	static const uint32_t ids[] = {
		0x080, 0x100, 0x101, 0x102, 0x108, 0x110, 0x111, 0x118, 0x120, 0x121, 0x122,
	};
	static const uint8_t lens[] = { 1, 8, 8, 8, 24, 8, 8, 24, 8, 8, 8 };
	assert_int_equal(gyr_can_message_count(), 11);
	assert_null(gyr_can_message(11));
	for (size_t i = 0; i < gyr_can_message_count(); i++) {
		const struct gyr_can_message_desc *m = gyr_can_message(i);
		assert_non_null(m);
		assert_string_equal(m->name, names[i]);
		assert_int_equal(m->default_id, ids[i]);
		assert_int_equal(gyr_can_message_id(NULL, m), ids[i]);
		assert_int_equal(m->len, lens[i]);
		assert_int_equal(m->fd, lens[i] > 8);
		assert_ptr_equal(gyr_can_message_find(m->kind, m->channel), m);
		assert_null(strchr(m->comment, '"'));

		uint8_t used[64];
		memset(used, 0, sizeof used);
		for (size_t k = 0; k < m->signal_count; k++) {
			const struct gyr_can_signal *s = &m->signals[k];
			assert_true(s->bit_len >= 1 && s->bit_len <= 32);
			assert_true(s->start_bit + s->bit_len <= 8u * m->len);
			/* within one 64-bit word of the payload (the codec relies on it) */
			assert_true(s->start_bit % 64u + s->bit_len <= 64u);
			for (unsigned b = s->start_bit; b < s->start_bit + s->bit_len; b++) {
				assert_int_equal((unsigned)used[b / 8] & (1u << (b % 8)),
						 0); /* no overlap */
				used[b / 8] = (uint8_t)((unsigned)used[b / 8] | (1u << (b % 8)));
			}
			assert_true(s->scale > 0.0);
			assert_null(strchr(s->comment, '"'));
			assert_null(strchr(s->unit, '"'));
			double lo = s->is_signed ? -ldexp(1.0, s->bit_len - 1) : 0.0;
			double hi = s->is_signed ? ldexp(1.0, s->bit_len - 1) - 1.0
						 : ldexp(1.0, s->bit_len) - 1.0;
			assert_near((s->min - s->offset) / s->scale, lo, 1e-6);
			if (strcmp(s->name, "state") == 0)
				assert_near(s->max, 3.0, 0.0);
			else
				assert_near((s->max - s->offset) / s->scale, hi, 1e-6);
			/* the codec's raw limits are min and max in LSBs */
			assert_int_equal(s->raw_min, llround((s->min - s->offset) / s->scale));
			assert_int_equal(s->raw_max, llround((s->max - s->offset) / s->scale));
			assert_true((double)s->raw_min >= lo && (double)s->raw_max <= hi);
		}
		/* the layouts are dense: every payload bit belongs to a signal */
		for (size_t b = 0; b < m->len; b++)
			assert_int_equal(used[b], 0xFF);
	}
	assert_null(gyr_can_message_find(GYR_CAN_SENSOR, 3));
	assert_null(gyr_can_message_find(GYR_CAN_UNKNOWN, 0));
	assert_int_equal(gyr_can_message_id(NULL, NULL), 0);
}

/* ---- hand-computed vectors ---------------------------------------------------------- */

static void test_vector_sync(void **state)
{
	(void)state;
	struct gyr_can_frame f;
	struct gyr_can_msg m;
	static const uint8_t exp[] = { 0x55 };
	assert_int_equal(gyr_can_encode_sync(NULL, 0x55, &f), 0);
	assert_frame(&f, 0x080, 1, false, exp);
	assert_int_equal(gyr_can_decode(NULL, &f, &m), 0);
	assert_int_equal(m.kind, GYR_CAN_SYNC);
	assert_int_equal(m.u.sync_counter, 0x55);
}

static void test_vector_sensor(void **state)
{
	(void)state;
	struct gyr_can_frame f;
	struct gyr_can_msg m;
	/* tr_current 1e-3 A / 1e-9 = 1000000 = 0x000F4240 -> 40 42 0F 00
	 * gamma 0.1 rad / 1e-7   = 1000000 = 0x0F4240   -> 40 42 0F
	 * counter 0x2A                                   -> 2A */
	const struct gyr_can_sensor s0 = { 1e-3, 0.1, 0x2A };
	static const uint8_t exp0[] = { 0x40, 0x42, 0x0F, 0x00, 0x40, 0x42, 0x0F, 0x2A };
	assert_int_equal(gyr_can_encode_sensor(NULL, 0, &s0, &f), 0);
	assert_frame(&f, 0x100, 8, false, exp0);
	assert_int_equal(gyr_can_decode(NULL, &f, &m), 0);
	assert_int_equal(m.kind, GYR_CAN_SENSOR);
	assert_int_equal(m.channel, 0);
	assert_near(m.u.sensor.tr_current_A, 1e-3, 0.5e-9);
	assert_near(m.u.sensor.gamma_rad, 0.1, 0.5e-7);
	assert_int_equal(m.u.sensor.counter, 0x2A);

	/* -1 LSB each: tr_current raw -1 = FF FF FF FF, gamma raw -1 = FF FF FF (24 bit) */
	const struct gyr_can_sensor s1 = { -1e-9, -1e-7, 0 };
	static const uint8_t exp1[] = { 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0x00 };
	assert_int_equal(gyr_can_encode_sensor(NULL, 1, &s1, &f), 0);
	assert_frame(&f, 0x101, 8, false, exp1);
	assert_int_equal(gyr_can_decode(NULL, &f, &m), 0);
	assert_int_equal(m.channel, 1);
	assert_near(m.u.sensor.tr_current_A, -1e-9, 1e-18);
	assert_near(m.u.sensor.gamma_rad, -1e-7, 1e-16);

	/* decode of a hand-made frame on channel 2: tr raw 0x80000000 = -2^31 (min),
	 * gamma raw 0x7FFFFF = 8388607 (max), counter 0xFE */
	static const uint8_t in2[] = { 0x00, 0x00, 0x00, 0x80, 0xFF, 0xFF, 0x7F, 0xFE };
	struct gyr_can_frame g = make_frame(0x102, 8, false, in2);
	assert_int_equal(gyr_can_decode(NULL, &g, &m), 0);
	assert_int_equal(m.channel, 2);
	assert_near(m.u.sensor.tr_current_A, -2.147483648, 1e-12);
	assert_near(m.u.sensor.gamma_rad, 0.8388607, 1e-12);
	assert_int_equal(m.u.sensor.counter, 0xFE);
}

static void test_vector_command(void **state)
{
	(void)state;
	struct gyr_can_frame f;
	struct gyr_can_msg m;
	/* The three channels in one frame, by hand from the layout:
	 * stator_0  1.5 A / 4e-5 = 37500 = 0x0927C      bits 0..16
	 * stator_1  -1e-3 A / 4e-5 = -25 -> 2^17 - 25 = 0x1FFE7   bits 17..33
	 * stator_2  -2.62144 A = -2^16 LSB -> 0x10000   bits 34..50
	 * flags 5, 1, 0 at bits 51..53, 54..56, 57..59; counter 0x1A -> 0xA, bits 60..63
	 * word = 0xA << 60 | 1 << 54 | 5 << 51 | 0x10000 << 34 | 0x1FFE7 << 17 | 0x0927C
	 *      = 0xA06C0003FFCE927C -> bytes 7C 92 CE FF 03 00 6C A0 */
	const struct gyr_can_command c[3] = {
		{ 1.5, 0.0, GYR_CAN_CMD_VALID | GYR_CAN_CMD_DEGRADED, 0x1A },
		{ -1e-3, 0.0, GYR_CAN_CMD_VALID, 0x1A },
		{ -2.62144, 0.0, 0, 0x1A },
	};
	static const uint8_t exp[] = { 0x7C, 0x92, 0xCE, 0xFF, 0x03, 0x00, 0x6C, 0xA0 };
	assert_int_equal(gyr_can_encode_command(NULL, c, &f), 0);
	assert_frame(&f, 0x110, 8, false, exp);
	assert_int_equal(gyr_can_decode(NULL, &f, &m), 0);
	assert_int_equal(m.kind, GYR_CAN_COMMAND);
	assert_int_equal(m.channel, 0);
	assert_near(m.u.commands[0].stator_current_A, 1.5, 0.5 * 4e-5);
	assert_near(m.u.commands[1].stator_current_A, -1e-3, 0.5 * 4e-5);
	assert_near(m.u.commands[2].stator_current_A, -2.62144, 1e-12);
	assert_int_equal(m.u.commands[0].flags, 0x05);
	assert_int_equal(m.u.commands[1].flags, 0x01);
	assert_int_equal(m.u.commands[2].flags, 0x00);
	for (unsigned j = 0; j < 3; j++) {
		assert_int_equal(m.u.commands[j].counter, 0xA);
		assert_near(m.u.commands[j].correction_current_A, 0.0, 0.0);
	}
	/* flags are 3 bits: bit 3 of a flags byte cannot be sent (saturates to 7) */
	struct gyr_can_command c8[3] = { { 0.0, 0.0, 0x08, 0 },
					 { 0.0, 0.0, 0, 0 },
					 { 0.0, 0.0, 0, 0 } };
	assert_int_equal(gyr_can_encode_command(NULL, c8, &f), 1);
	assert_int_equal(gyr_can_decode(NULL, &f, &m), 0);
	assert_int_equal(m.u.commands[0].flags, 7);
}

static void test_vector_correction(void **state)
{
	(void)state;
	struct gyr_can_frame f;
	struct gyr_can_msg m;
	double st[3] = { 9.0, 9.0, 9.0 }, ic[3] = { 9.0, 9.0, 9.0 };
	/* correction_0 1e-6 A / 1e-8 = 100 = 0x00064      bits 0..19
	 * correction_1 -5.24288e-3 A = -2^19 LSB -> 0x80000  bits 20..39
	 * correction_2 5.24287e-3 A = 2^19 - 1 -> 0x7FFFF    bits 40..59
	 * counter 3 at bits 60..63
	 * word = 0x37FFFF8000000064 -> bytes 64 00 00 00 80 FF FF 37 */
	const struct gyr_can_vec3 v = { { 1e-6, -5.24288e-3, 5.24287e-3 }, 3 };
	static const uint8_t exp[] = { 0x64, 0x00, 0x00, 0x00, 0x80, 0xFF, 0xFF, 0x37 };
	assert_int_equal(gyr_can_encode_correction(NULL, &v, &f), 0);
	assert_frame(&f, 0x111, 8, false, exp);
	assert_int_equal(gyr_can_decode(NULL, &f, &m), 0);
	assert_int_equal(m.kind, GYR_CAN_CORRECTION);
	assert_near(m.u.correction.v[0], 1e-6, 0.5e-8);
	assert_near(m.u.correction.v[1], -5.24288e-3, 1e-15);
	assert_near(m.u.correction.v[2], 5.24287e-3, 1e-15);
	assert_int_equal(m.u.correction.counter, 3);
	/* the held currents it sets: the corrections only */
	assert_int_equal(gyr_can_msg_currents(&m, st, ic), 1);
	assert_near(ic[0], 1e-6, 0.5e-8);
	assert_near(ic[2], 5.24287e-3, 1e-15);
	assert_near(st[0], 9.0, 0.0);
	/* 10 mA saturates at 5.24287 mA and is counted */
	const struct gyr_can_vec3 big = { { 0.010, -0.010, 0.0 }, 0 };
	assert_int_equal(gyr_can_encode_correction(NULL, &big, &f), 2);
}

static void test_msg_currents(void **state)
{
	(void)state;
	struct gyr_can_frame f;
	struct gyr_can_msg m;
	double st[3] = { 9.0, 9.0, 9.0 }, ic[3] = { 9.0, 9.0, 9.0 };
	const struct gyr_can_command c[3] = {
		{ 1.0, 1e-3, 1, 0 },
		{ -1.0, -1e-3, 1, 0 },
		{ 0.5, 2e-3, 1, 0 },
	};

	/* COMMAND: the stators, the corrections untouched (they come in CORRECTION) */
	assert_int_equal(gyr_can_encode_command(NULL, c, &f), 0);
	assert_int_equal(gyr_can_decode(NULL, &f, &m), 0);
	assert_int_equal(gyr_can_msg_currents(&m, st, ic), 1);
	assert_near(st[1], -1.0, 0.5 * 4e-5);
	assert_near(ic[1], 9.0, 0.0);
	/* COMMAND_FD: both */
	assert_int_equal(gyr_can_encode_command_fd(NULL, c, &f), 0);
	assert_int_equal(gyr_can_decode(NULL, &f, &m), 0);
	assert_int_equal(gyr_can_msg_currents(&m, st, ic), 2);
	assert_near(st[2], 0.5, 0.5e-6);
	assert_near(ic[2], 2e-3, 0.5e-9);
	/* anything else sets nothing */
	assert_int_equal(gyr_can_encode_sync(NULL, 1, &f), 0);
	assert_int_equal(gyr_can_decode(NULL, &f, &m), 0);
	assert_int_equal(gyr_can_msg_currents(&m, st, ic), 0);
	assert_int_equal(gyr_can_msg_currents(NULL, st, ic), 0);
}

static void test_vector_rate(void **state)
{
	(void)state;
	struct gyr_can_frame f;
	struct gyr_can_msg m;
	/* w_xi 2.5e-6 -> raw 1 = 0x00001 (bits 0..19)
	 * w_eta -2.5e-6 -> raw -1 = 0xFFFFF (bits 20..39)
	 * w_zeta 0.1864125 -> raw 74565 = 0x12345 (bits 40..59)
	 * counter 0xA (bits 60..63)
	 * 64-bit word: A 12345 FFFFF 00001 = 0xA12345FFFFF00001
	 * little-endian bytes: 01 00 F0 FF FF 45 23 A1 */
	const struct gyr_can_vec3 r = { { 2.5e-6, -2.5e-6, 0.1864125 }, 0xA };
	static const uint8_t exp[] = { 0x01, 0x00, 0xF0, 0xFF, 0xFF, 0x45, 0x23, 0xA1 };
	assert_int_equal(gyr_can_encode_rate(NULL, &r, &f), 0);
	assert_frame(&f, 0x120, 8, false, exp);
	assert_int_equal(gyr_can_decode(NULL, &f, &m), 0);
	assert_int_equal(m.kind, GYR_CAN_RATE);
	assert_near(m.u.rate.v[0], 2.5e-6, 0.5 * 2.5e-6);
	assert_near(m.u.rate.v[1], -2.5e-6, 0.5 * 2.5e-6);
	assert_near(m.u.rate.v[2], 0.1864125, 0.5 * 2.5e-6);
	assert_int_equal(m.u.rate.counter, 0xA);

	/* the counter field wraps (only field that does): 0x1A -> 0xA, not saturation */
	const struct gyr_can_vec3 r2 = { { 2.5e-6, -2.5e-6, 0.1864125 }, 0x1A };
	assert_int_equal(gyr_can_encode_rate(NULL, &r2, &f), 0);
	assert_frame(&f, 0x120, 8, false, exp);
}

static void test_vector_accel(void **state)
{
	(void)state;
	struct gyr_can_frame f;
	struct gyr_can_msg m;
	/* dw_xi min -524.288 -> raw -2^19 = 0x80000; dw_eta max 524.287 -> 0x7FFFF;
	 * dw_zeta 0, counter 0.  word = 0x7FFFF << 20 | 0x80000 = 0x7FFFF80000
	 * bytes: 00 00 F8 FF 7F 00 00 00 */
	const struct gyr_can_vec3 a = { { -524.288, 524.287, 0.0 }, 0 };
	static const uint8_t exp[] = { 0x00, 0x00, 0xF8, 0xFF, 0x7F, 0x00, 0x00, 0x00 };
	assert_int_equal(gyr_can_encode_accel(NULL, &a, &f), 0);
	assert_frame(&f, 0x121, 8, false, exp);
	assert_int_equal(gyr_can_decode(NULL, &f, &m), 0);
	assert_int_equal(m.kind, GYR_CAN_ACCEL);
	assert_near(m.u.accel.v[0], -524.288, 1e-9);
	assert_near(m.u.accel.v[1], 524.287, 1e-9);
	assert_near(m.u.accel.v[2], 0.0, 0.0);
}

static void test_vector_status(void **state)
{
	(void)state;
	struct gyr_can_frame f;
	struct gyr_can_msg m;
	/* state 2, flags 01 12 00, overruns 0x1234 -> 34 12, rx_errors 0x56, counter 7 */
	const struct gyr_can_status st = {
		GYR_CAN_STATE_DEGRADED, { 0x01, 0x12, 0x00 }, 0x1234, 0x56, 7
	};
	static const uint8_t exp[] = { 0x02, 0x01, 0x12, 0x00, 0x34, 0x12, 0x56, 0x07 };
	assert_int_equal(gyr_can_encode_status(NULL, &st, &f), 0);
	assert_frame(&f, 0x122, 8, false, exp);
	assert_int_equal(gyr_can_decode(NULL, &f, &m), 0);
	assert_int_equal(m.kind, GYR_CAN_STATUS);
	assert_int_equal(m.u.status.state, 2);
	assert_int_equal(m.u.status.ch_flags[0], 0x01);
	assert_int_equal(m.u.status.ch_flags[1], 0x12);
	assert_int_equal(m.u.status.ch_flags[2], 0x00);
	assert_int_equal(m.u.status.overruns, 0x1234);
	assert_int_equal(m.u.status.rx_errors, 0x56);
	assert_int_equal(m.u.status.counter, 7);

	/* saturating counts: state 9 -> 3 (fault), overruns 70000 -> FF FF,
	 * rx_errors 1000 -> FF: three saturated signals */
	const struct gyr_can_status st2 = { 9, { 0, 0, 0 }, 70000, 1000, 0 };
	static const uint8_t exp2[] = { 0x03, 0x00, 0x00, 0x00, 0xFF, 0xFF, 0xFF, 0x00 };
	assert_int_equal(gyr_can_encode_status(NULL, &st2, &f), 3);
	assert_frame(&f, 0x122, 8, false, exp2);
}

static void test_vector_fd(void **state)
{
	(void)state;
	struct gyr_can_frame f;
	struct gyr_can_msg m;
	/* channel j at byte offset 8*j, same layout as SENSOR_j (see test_vector_sensor) */
	const struct gyr_can_sensor s[3] = { { 1e-3, 0.1, 0x2A },
					     { -1e-9, -1e-7, 0 },
					     { 0.0, 0.0, 3 } };
	static const uint8_t exp[24] = {
		0x40, 0x42, 0x0F, 0x00, 0x40, 0x42, 0x0F, 0x2A, 0xFF, 0xFF, 0xFF, 0xFF,
		0xFF, 0xFF, 0xFF, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x03,
	};
	assert_int_equal(gyr_can_encode_sensor_fd(NULL, s, &f), 0);
	assert_frame(&f, 0x108, 24, true, exp);
	assert_int_equal(gyr_can_decode(NULL, &f, &m), 0);
	assert_int_equal(m.kind, GYR_CAN_SENSOR_FD);
	assert_near(m.u.sensor_fd[0].tr_current_A, 1e-3, 0.5e-9);
	assert_near(m.u.sensor_fd[1].gamma_rad, -1e-7, 1e-16);
	assert_int_equal(m.u.sensor_fd[2].counter, 3);

	/* COMMAND_FD: ch0 zero; ch1 stator 1.5 A / 1e-6 = 0x16E360 -> 60 E3 16,
	 * correction -1e-6 A / 1e-9 = -1000 -> 0xFFFC18 -> 18 FC FF, flags 05,
	 * counter FF;
	 * ch2 stator min -8.388608 -> 0x800000 -> 00 00 80, correction max 0.008388607
	 * -> 0x7FFFFF -> FF FF 7F, flags 01, counter 10 */
	const struct gyr_can_command c[3] = {
		{ 0.0, 0.0, 0, 0 },
		{ 1.5, -1e-6, 0x05, 0xFF },
		{ -8.388608, 0.008388607, 0x01, 0x10 },
	};
	static const uint8_t expc[24] = {
		0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x60, 0xE3, 0x16, 0x18,
		0xFC, 0xFF, 0x05, 0xFF, 0x00, 0x00, 0x80, 0xFF, 0xFF, 0x7F, 0x01, 0x10,
	};
	assert_int_equal(gyr_can_encode_command_fd(NULL, c, &f), 0);
	assert_frame(&f, 0x118, 24, true, expc);
	assert_int_equal(gyr_can_decode(NULL, &f, &m), 0);
	assert_int_equal(m.kind, GYR_CAN_COMMAND_FD);
	assert_near(m.u.commands[1].stator_current_A, 1.5, 0.5e-6);
	assert_near(m.u.commands[2].stator_current_A, -8.388608, 1e-12);
	assert_near(m.u.commands[2].correction_current_A, 0.008388607, 1e-15);
	assert_int_equal(m.u.commands[2].flags, 0x01);
	assert_int_equal(m.u.commands[2].counter, 0x10);
}

/* ---- round trips over the whole table ---------------------------------------------- */

static void test_roundtrip_all(void **state)
{
	(void)state;
	for (size_t i = 0; i < gyr_can_message_count(); i++) {
		const struct gyr_can_message_desc *md = gyr_can_message(i);
		for (size_t k = 0; k < md->signal_count; k++) {
			const struct gyr_can_signal *s = &md->signals[k];
			const double q = s->scale;
			double vals[12];
			size_t nv = 0;
			vals[nv++] = 0.0;
			vals[nv++] = s->max;
			vals[nv++] = s->min;
			vals[nv++] = s->min + q;
			vals[nv++] = s->max - q;
			vals[nv++] = q;
			if (s->is_signed) {
				vals[nv++] = -q;
				vals[nv++] = 0.37 * s->max + 0.3 * q; /* off-grid typical values */
				vals[nv++] = 0.61 * s->min - 0.2 * q;
				vals[nv++] = 0.123456789 * s->max;
			} else {
				vals[nv++] = floor(0.5 * s->max);
			}
			for (size_t n = 0; n < nv; n++) {
				double p[12] = { 0.0 }, r[12] = { 0.0 };
				struct gyr_can_frame f;
				struct gyr_can_msg m;
				p[k] = vals[n];
				assert_int_equal(enc_phys(md->kind, md->channel, p, &f), 0);
				assert_int_equal(f.id, md->default_id);
				assert_int_equal(gyr_can_decode(NULL, &f, &m), 0);
				assert_int_equal(m.kind, md->kind);
				assert_int_equal(m.channel, md->channel);
				dec_phys(&m, r);
				for (size_t j = 0; j < md->signal_count; j++)
					assert_near(r[j], p[j],
						    0.5 * md->signals[j].scale * (1.0 + 1e-9));
				/* sign never flips */
				if (p[k] > 0.6 * q)
					assert_true(r[k] > 0.0);
				if (p[k] < -0.6 * q)
					assert_true(r[k] < 0.0);
			}
		}
	}
}

/* ---- saturation and non-finite values ----------------------------------------------- */

static void test_saturation(void **state)
{
	(void)state;
	struct gyr_can_frame f;
	struct gyr_can_msg m;

	/* +3 A beyond +2.147 A: raw 0x7FFFFFFF (FF FF FF 7F), never wraps negative */
	struct gyr_can_sensor s = { 3.0, 0.0, 0 };
	static const uint8_t pos[] = { 0xFF, 0xFF, 0xFF, 0x7F, 0, 0, 0, 0 };
	assert_int_equal(gyr_can_encode_sensor(NULL, 0, &s, &f), 1);
	assert_frame(&f, 0x100, 8, false, pos);
	assert_int_equal(gyr_can_decode(NULL, &f, &m), 0);
	assert_near(m.u.sensor.tr_current_A, 2.147483647, 1e-12);

	s.tr_current_A = -3.0; /* -> 0x80000000 (00 00 00 80) */
	static const uint8_t neg[] = { 0x00, 0x00, 0x00, 0x80, 0, 0, 0, 0 };
	assert_int_equal(gyr_can_encode_sensor(NULL, 0, &s, &f), 1);
	assert_frame(&f, 0x100, 8, false, neg);

	s.tr_current_A = 1e300;
	s.gamma_rad = -1e300; /* both saturate: 2 */
	assert_int_equal(gyr_can_encode_sensor(NULL, 0, &s, &f), 2);
	assert_int_equal(gyr_can_decode(NULL, &f, &m), 0);
	assert_true(m.u.sensor.tr_current_A > 2.1);
	assert_true(m.u.sensor.gamma_rad < -0.83);

	/* int20: w_xi +6 -> 0x7FFFF, w_eta -6 -> 0x80000, w_zeta max + 0.4 LSB rounds
	 * to max without saturation.  word = 0x7FFFF<<40 | 0x80000<<20 | 0x7FFFF
	 * = 0x07FFFF800007FFFF -> FF FF 07 00 80 FF FF 07 */
	struct gyr_can_vec3 v = { { 6.0, -6.0, 1.3107175 + 0.4 * 2.5e-6 }, 0 };
	static const uint8_t exp20[] = { 0xFF, 0xFF, 0x07, 0x00, 0x80, 0xFF, 0xFF, 0x07 };
	assert_int_equal(gyr_can_encode_rate(NULL, &v, &f), 2);
	assert_frame(&f, 0x120, 8, false, exp20);
	assert_int_equal(gyr_can_decode(NULL, &f, &m), 0);
	assert_true(m.u.rate.v[0] > 1.31);
	assert_true(m.u.rate.v[1] < -1.31);
	assert_true(m.u.rate.v[2] > 1.31);

	v.v[0] = 1.3107175 + 0.6 * 2.5e-6; /* rounds past max: saturated */
	v.v[1] = -1.31072 - 0.4 * 2.5e-6;  /* rounds to min: not saturated */
	v.v[2] = -1.31072 - 0.6 * 2.5e-6;  /* saturated */
	assert_int_equal(gyr_can_encode_rate(NULL, &v, &f), 2);
	assert_int_equal(gyr_can_decode(NULL, &f, &m), 0);
	assert_near(m.u.rate.v[0], 1.3107175, 1e-12);
	assert_near(m.u.rate.v[1], -1.31072, 1e-12);
	assert_near(m.u.rate.v[2], -1.31072, 1e-12);

	/* COMMAND_FD's correction: 10 mA beyond 8.388 mA, stator -100 A;
	 * COMMAND's stator: -100 A to -2.62144 A, +3 A to 2.6214 A */
	struct gyr_can_command c[3] = { { -100.0, 0.010, 0, 0 }, { 3.0, 0, 0, 0 }, { 0, 0, 0, 0 } };
	assert_int_equal(gyr_can_encode_command_fd(NULL, c, &f), 2);
	assert_int_equal(gyr_can_decode(NULL, &f, &m), 0);
	assert_near(m.u.commands[0].stator_current_A, -8.388608, 1e-12);
	assert_near(m.u.commands[0].correction_current_A, 0.008388607, 1e-15);
	assert_int_equal(gyr_can_encode_command(NULL, c, &f), 2);
	assert_int_equal(gyr_can_decode(NULL, &f, &m), 0);
	assert_near(m.u.commands[0].stator_current_A, -2.62144, 1e-12);
	assert_near(m.u.commands[1].stator_current_A, 2.6214, 1e-12);

	/* accel */
	struct gyr_can_vec3 a = { { 600.0, -600.0, 1.0 }, 15 };
	assert_int_equal(gyr_can_encode_accel(NULL, &a, &f), 2);
	assert_int_equal(gyr_can_decode(NULL, &f, &m), 0);
	assert_near(m.u.accel.v[0], 524.287, 1e-9);
	assert_near(m.u.accel.v[1], -524.288, 1e-9);
	assert_near(m.u.accel.v[2], 1.0, 0.5e-3);
	assert_int_equal(m.u.accel.counter, 15);
}

static void test_nonfinite(void **state)
{
	(void)state;
	struct gyr_can_frame f;
	struct gyr_can_msg m;

	/* NaN -> raw 0, counted; +Inf -> max; -Inf -> min */
	struct gyr_can_sensor s = { NAN, INFINITY, 9 };
	static const uint8_t exp[] = { 0x00, 0x00, 0x00, 0x00, 0xFF, 0xFF, 0x7F, 0x09 };
	assert_int_equal(gyr_can_encode_sensor(NULL, 0, &s, &f), 2);
	assert_frame(&f, 0x100, 8, false, exp);
	assert_int_equal(gyr_can_decode(NULL, &f, &m), 0);
	assert_near(m.u.sensor.tr_current_A, 0.0, 0.0);

	s.gamma_rad = -INFINITY; /* -> 0x800000 = 00 00 80 */
	static const uint8_t exp2[] = { 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x80, 0x09 };
	assert_int_equal(gyr_can_encode_sensor(NULL, 0, &s, &f), 2);
	assert_frame(&f, 0x100, 8, false, exp2);

	struct gyr_can_command c[3] = { { NAN, -NAN, 0, 0 }, { NAN, 0, 0, 0 }, { 0, 0, 0, 0 } };
	assert_int_equal(gyr_can_encode_command_fd(NULL, c, &f), 3);
	assert_int_equal(gyr_can_encode_command(NULL, c, &f), 2);
	struct gyr_can_vec3 v = { { NAN, INFINITY, -INFINITY }, 0 };
	assert_int_equal(gyr_can_encode_rate(NULL, &v, &f), 3);
	assert_int_equal(gyr_can_decode(NULL, &f, &m), 0);
	assert_near(m.u.rate.v[0], 0.0, 0.0);
	assert_near(m.u.rate.v[1], 1.3107175, 1e-12);
	assert_near(m.u.rate.v[2], -1.31072, 1e-12);
}

static void test_encode_bad_args(void **state)
{
	(void)state;
	struct gyr_can_frame f;
	const struct gyr_can_sensor s = { 0.0, 0.0, 0 };
	const struct gyr_can_sensor s3[3] = { { 0.0, 0.0, 0 }, { 0.0, 0.0, 0 }, { 0.0, 0.0, 0 } };
	assert_int_equal(gyr_can_encode_sensor(NULL, 3, &s, &f), GYR_CAN_EINVAL);
	assert_int_equal(gyr_can_encode_command(NULL, NULL, &f), GYR_CAN_EINVAL);
	assert_int_equal(gyr_can_encode_correction(NULL, NULL, &f), GYR_CAN_EINVAL);
	assert_int_equal(gyr_can_encode_sensor(NULL, 0, NULL, &f), GYR_CAN_EINVAL);
	assert_int_equal(gyr_can_encode_sensor(NULL, 0, &s, NULL), GYR_CAN_EINVAL);
	assert_int_equal(gyr_can_encode_sensor_fd(NULL, NULL, &f), GYR_CAN_EINVAL);
	assert_int_equal(gyr_can_encode_sensor_fd(NULL, s3, NULL), GYR_CAN_EINVAL);
	assert_int_equal(gyr_can_encode_command_fd(NULL, NULL, &f), GYR_CAN_EINVAL);
	assert_int_equal(gyr_can_encode_rate(NULL, NULL, &f), GYR_CAN_EINVAL);
	assert_int_equal(gyr_can_encode_accel(NULL, NULL, &f), GYR_CAN_EINVAL);
	assert_int_equal(gyr_can_encode_status(NULL, NULL, &f), GYR_CAN_EINVAL);
	assert_int_equal(gyr_can_encode_sync(NULL, 0, NULL), GYR_CAN_EINVAL);
}

/* ---- decode errors ------------------------------------------------------------------ */

static void test_decode_errors(void **state)
{
	(void)state;
	struct gyr_can_msg m;
	struct gyr_can_frame f;
	static const uint8_t z[64] = { 0 };

	f = make_frame(0x123, 8, false, z);
	assert_int_equal(gyr_can_decode(NULL, &f, &m), GYR_CAN_EUNKNOWN_ID);
	assert_int_equal(m.kind, GYR_CAN_UNKNOWN);
	f.id = 0x7FF;
	assert_int_equal(gyr_can_decode(NULL, &f, &m), GYR_CAN_EUNKNOWN_ID);
	f.id = 0x900; /* > 11 bits */
	assert_int_equal(gyr_can_decode(NULL, &f, &m), GYR_CAN_EUNKNOWN_ID);

	/* wrong lengths */
	f = make_frame(0x100, 7, false, z);
	assert_int_equal(gyr_can_decode(NULL, &f, &m), GYR_CAN_EBAD_LEN);
	assert_int_equal(m.kind, GYR_CAN_SENSOR);
	f.len = 0;
	assert_int_equal(gyr_can_decode(NULL, &f, &m), GYR_CAN_EBAD_LEN);
	f.len = 9;
	assert_int_equal(gyr_can_decode(NULL, &f, &m), GYR_CAN_EBAD_LEN);
	f = make_frame(0x080, 2, false, z);
	assert_int_equal(gyr_can_decode(NULL, &f, &m), GYR_CAN_EBAD_LEN);
	f = make_frame(0x080, 0, false, z);
	assert_int_equal(gyr_can_decode(NULL, &f, &m), GYR_CAN_EBAD_LEN);
	f = make_frame(0x108, 8, true, z);
	assert_int_equal(gyr_can_decode(NULL, &f, &m), GYR_CAN_EBAD_LEN);
	f = make_frame(0x118, 32, true, z);
	assert_int_equal(gyr_can_decode(NULL, &f, &m), GYR_CAN_EBAD_LEN);
	f = make_frame(0x122, 64, true, z);
	assert_int_equal(gyr_can_decode(NULL, &f, &m), GYR_CAN_EBAD_FORMAT);

	/* FD / classic mismatch */
	f = make_frame(0x100, 8, true, z);
	assert_int_equal(gyr_can_decode(NULL, &f, &m), GYR_CAN_EBAD_FORMAT);
	f = make_frame(0x108, 24, false, z);
	assert_int_equal(gyr_can_decode(NULL, &f, &m), GYR_CAN_EBAD_FORMAT);
	assert_int_equal(m.kind, GYR_CAN_SENSOR_FD);
	f = make_frame(0x120, 8, true, z);
	assert_int_equal(gyr_can_decode(NULL, &f, &m), GYR_CAN_EBAD_FORMAT);

	/* state 4 is not defined: EBAD_VALUE, rest still decoded */
	static const uint8_t bad_state[] = { 0x04, 0x01, 0x02, 0x03, 0x10, 0x00, 0x05, 0x06 };
	f = make_frame(0x122, 8, false, bad_state);
	assert_int_equal(gyr_can_decode(NULL, &f, &m), GYR_CAN_EBAD_VALUE);
	assert_int_equal(m.kind, GYR_CAN_STATUS);
	assert_int_equal(m.u.status.state, 4);
	assert_int_equal(m.u.status.ch_flags[2], 0x03);
	assert_int_equal(m.u.status.overruns, 0x10);
	assert_int_equal(m.u.status.rx_errors, 5);
	assert_int_equal(m.u.status.counter, 6);

	/* NULL */
	assert_int_equal(gyr_can_decode(NULL, NULL, &m), GYR_CAN_EINVAL);
	assert_int_equal(gyr_can_decode(NULL, &f, NULL), GYR_CAN_EINVAL);
}

/* ---- sequence counters -------------------------------------------------------------- */

static void test_seq(void **state)
{
	(void)state;
	struct gyr_can_seq_state st = { false, 0 };
	assert_int_equal(gyr_can_seq_check(&st, 254, 256), GYR_CAN_SEQ_FIRST);
	assert_int_equal(gyr_can_seq_check(&st, 255, 256), GYR_CAN_SEQ_OK);
	assert_int_equal(gyr_can_seq_check(&st, 0, 256), GYR_CAN_SEQ_OK); /* wrap 255 -> 0 */
	assert_int_equal(gyr_can_seq_check(&st, 1, 256), GYR_CAN_SEQ_OK);
	assert_int_equal(gyr_can_seq_check(&st, 1, 256), GYR_CAN_SEQ_REPEAT);
	assert_int_equal(gyr_can_seq_check(&st, 2, 256), GYR_CAN_SEQ_OK);
	assert_int_equal(gyr_can_seq_check(&st, 5, 256), GYR_CAN_SEQ_JUMP); /* lost 3, 4 */
	assert_int_equal(gyr_can_seq_check(&st, 6, 256), GYR_CAN_SEQ_OK);   /* resynchronised */
	assert_int_equal(gyr_can_seq_check(&st, 5, 256), GYR_CAN_SEQ_JUMP); /* backwards */

	gyr_can_seq_reset(&st);
	assert_int_equal(gyr_can_seq_check(&st, 7, 256), GYR_CAN_SEQ_FIRST);

	/* 4-bit counters (RATE, ACCEL): 15 -> 0 is OK, 15 -> 16 cannot happen */
	gyr_can_seq_reset(&st);
	assert_int_equal(gyr_can_seq_check(&st, 14, 16), GYR_CAN_SEQ_FIRST);
	assert_int_equal(gyr_can_seq_check(&st, 15, 16), GYR_CAN_SEQ_OK);
	assert_int_equal(gyr_can_seq_check(&st, 0, 16), GYR_CAN_SEQ_OK);
	assert_int_equal(gyr_can_seq_check(&st, 0, 16), GYR_CAN_SEQ_REPEAT);
	assert_int_equal(gyr_can_seq_check(&st, 2, 16), GYR_CAN_SEQ_JUMP);

	/* bad arguments: JUMP and state reset */
	assert_int_equal(gyr_can_seq_check(&st, 16, 16), GYR_CAN_SEQ_JUMP);
	assert_false(st.valid);
	assert_int_equal(gyr_can_seq_check(&st, 3, 16), GYR_CAN_SEQ_FIRST);
	assert_int_equal(gyr_can_seq_check(&st, 4, 1), GYR_CAN_SEQ_JUMP);
	assert_int_equal(gyr_can_seq_check(&st, 4, 257), GYR_CAN_SEQ_JUMP);
	assert_int_equal(gyr_can_seq_check(NULL, 4, 256), GYR_CAN_SEQ_JUMP);
	gyr_can_seq_reset(NULL);
}

/* ---- bus load helpers ---------------------------------------------------------------- */

static void test_frame_bits(void **state)
{
	(void)state;
	/* 47 + 8n + floor((33 + 8n) / 4): n=0 -> 55, n=1 -> 65, n=8 -> 111 + 24 = 135 */
	assert_int_equal(gyr_can_frame_bits_worst(0), 55);
	assert_int_equal(gyr_can_frame_bits_worst(1), 65);
	assert_int_equal(gyr_can_frame_bits_worst(8), 135);
	assert_int_equal(gyr_can_frame_bits_worst(9), 0);

	struct gyr_can_fd_bits b;
	/* len 24: nominal 34; data 5 + 192 + 4 + 21 + 7 + floor(197/4)=49 -> 278 */
	assert_int_equal(gyr_can_fd_frame_bits_estimate(24, &b), 0);
	assert_int_equal(b.nominal_bits, 34);
	assert_int_equal(b.data_bits, 278);
	/* len 8: data 5 + 64 + 4 + 17 + 6 + floor(69/4)=17 -> 113 */
	assert_int_equal(gyr_can_fd_frame_bits_estimate(8, &b), 0);
	assert_int_equal(b.data_bits, 113);
	assert_int_equal(gyr_can_fd_frame_bits_estimate(13, &b), GYR_CAN_EINVAL);
	assert_int_equal(gyr_can_fd_frame_bits_estimate(24, NULL), GYR_CAN_EINVAL);
	assert_true(gyr_can_fd_len_valid(64));
	assert_false(gyr_can_fd_len_valid(65));
	/* 34 / 500 kbit/s + 278 / 2 Mbit/s = 68 us + 139 us */
	assert_near(gyr_can_fd_frame_time_s(24, 500e3, 2e6), 207e-6, 1e-12);
	assert_true(gyr_can_fd_frame_time_s(24, 0.0, 2e6) < 0.0);
	assert_true(gyr_can_fd_frame_time_s(13, 500e3, 2e6) < 0.0);
}

static void test_strings(void **state)
{
	(void)state;
	static const int codes[] = {
		0,
		GYR_CAN_EINVAL,
		GYR_CAN_EUNKNOWN_ID,
		GYR_CAN_EBAD_LEN,
		GYR_CAN_EBAD_FORMAT,
		GYR_CAN_EBAD_VALUE,
		GYR_CAN_EID_RANGE,
		GYR_CAN_EID_DUP,
		-99,
	};
	const size_t n = sizeof codes / sizeof codes[0];
	for (size_t i = 0; i < n; i++) {
		assert_non_null(gyr_can_strerror(codes[i]));
		for (size_t k = 0; k < i; k++) {
			assert_int_not_equal(codes[i], codes[k]);
			assert_string_not_equal(gyr_can_strerror(codes[i]),
						gyr_can_strerror(codes[k]));
		}
	}
	assert_string_equal(gyr_can_kind_name(GYR_CAN_SENSOR_FD), "SENSOR_FD");
	assert_string_equal(gyr_can_kind_name(GYR_CAN_UNKNOWN), "UNKNOWN");
}

/* ---- DBC ------------------------------------------------------------------------------ */

static char dbc_buf[65536];
static char file_buf[65536];

static void test_dbc_snprintf_semantics(void **state)
{
	(void)state;
	size_t n = gyr_can_dbc_write(NULL, 0);
	assert_true(n > 1000 && n < sizeof dbc_buf);
	assert_int_equal(gyr_can_dbc_write(dbc_buf, sizeof dbc_buf), n);
	assert_int_equal(strlen(dbc_buf), n);

	char small[16];
	memset(small, 'x', sizeof small);
	assert_int_equal(gyr_can_dbc_write(small, sizeof small), n);
	assert_int_equal(small[15], '\0');
	assert_memory_equal(small, dbc_buf, 15);

	small[0] = 'x';
	assert_int_equal(gyr_can_dbc_write(small, 1), n);
	assert_int_equal(small[0], '\0');
}

static void test_dbc_content(void **state)
{
	(void)state;
	gyr_can_dbc_write(dbc_buf, sizeof dbc_buf);
	/* lines written by hand from the specification */
	static const char *const lines[] = {
		"\nBU_: GYROD SENSORBLOCK VEHICLE\n",
		"\nBO_ 128 SYNC: 1 SENSORBLOCK\n SG_ sync_counter : 0|8@1+ (1,0) [0|255] \"\" "
		"GYROD\n",
		"\nBO_ 256 SENSOR_0: 8 SENSORBLOCK\n"
		" SG_ tr_current : 0|32@1- (1e-09,0) [-2.147483648|2.147483647] \"A\" GYROD\n"
		" SG_ gamma : 32|24@1- (1e-07,0) [-0.8388608|0.8388607] \"rad\" GYROD\n"
		" SG_ counter : 56|8@1+ (1,0) [0|255] \"\" GYROD\n",
		"\nBO_ 264 SENSOR_FD: 24 SENSORBLOCK\n",
		" SG_ gamma_2 : 160|24@1- (1e-07,0) [-0.8388608|0.8388607] \"rad\" GYROD\n",
		"\nBO_ 272 COMMAND: 8 GYROD\n"
		" SG_ stator_current_0 : 0|17@1- (4e-05,0) [-2.62144|2.6214] \"A\" SENSORBLOCK\n"
		" SG_ stator_current_1 : 17|17@1- (4e-05,0) [-2.62144|2.6214] \"A\" SENSORBLOCK\n"
		" SG_ stator_current_2 : 34|17@1- (4e-05,0) [-2.62144|2.6214] \"A\" SENSORBLOCK\n"
		" SG_ flags_0 : 51|3@1+ (1,0) [0|7] \"\" SENSORBLOCK\n"
		" SG_ flags_1 : 54|3@1+ (1,0) [0|7] \"\" SENSORBLOCK\n"
		" SG_ flags_2 : 57|3@1+ (1,0) [0|7] \"\" SENSORBLOCK\n"
		" SG_ counter : 60|4@1+ (1,0) [0|15] \"\" SENSORBLOCK\n",
		"\nBO_ 273 CORRECTION: 8 GYROD\n"
		" SG_ correction_current_0 : 0|20@1- (1e-08,0) [-0.00524288|0.00524287] \"A\" "
		"SENSORBLOCK\n",
		" SG_ stator_current_0 : 0|24@1- (1e-06,0) [-8.388608|8.388607] \"A\" SENSORBLOCK\n"
		" SG_ correction_current_0 : 24|24@1- (1e-09,0) [-0.008388608|0.008388607] \"A\" "
		"SENSORBLOCK\n",
		"\nBO_ 280 COMMAND_FD: 24 GYROD\n",
		" SG_ counter_2 : 184|8@1+ (1,0) [0|255] \"\" SENSORBLOCK\n",
		"\nBO_ 288 RATE: 8 GYROD\n"
		" SG_ w_xi : 0|20@1- (2.5e-06,0) [-1.31072|1.3107175] \"rad/s\" VEHICLE\n"
		" SG_ w_eta : 20|20@1- (2.5e-06,0) [-1.31072|1.3107175] \"rad/s\" VEHICLE\n"
		" SG_ w_zeta : 40|20@1- (2.5e-06,0) [-1.31072|1.3107175] \"rad/s\" VEHICLE\n"
		" SG_ counter : 60|4@1+ (1,0) [0|15] \"\" VEHICLE\n",
		" SG_ dw_zeta : 40|20@1- (0.001,0) [-524.288|524.287] \"rad/s^2\" VEHICLE\n",
		"\nBO_ 290 STATUS: 8 GYROD\n SG_ state : 0|8@1+ (1,0) [0|3] \"\" VEHICLE\n",
		" SG_ overruns : 32|16@1+ (1,0) [0|65535] \"\" VEHICLE\n",
		"\nBA_DEF_ BO_  \"VFrameFormat\" ENUM  \"StandardCAN\",",
		"\nBA_ \"VFrameFormat\" BO_ 264 14;\nBA_ \"VFrameFormat\" BO_ 280 14;\n",
		"\nVAL_ 290 state 0 \"init\" 1 \"run\" 2 \"degraded\" 3 \"fault\" ;\n",
		"\nBA_DEF_  \"ProtocolVersion\" INT 0 255;\n",
		"\nBA_ \"ProtocolVersion\" 2;\n",
	};
	for (size_t i = 0; i < sizeof lines / sizeof lines[0]; i++) {
		if (strstr(dbc_buf, lines[i]) == NULL) {
			print_error("DBC lacks:\n%s\n", lines[i]);
			fail();
		}
	}
	assert_true(strncmp(dbc_buf, "VERSION \"gyrod-can-2\"\n", 22) == 0);
	/* exactly 11 messages, 2 of them FD */
	size_t bo = 0;
	for (const char *p = dbc_buf; (p = strstr(p, "\nBO_ ")) != NULL; p++)
		bo++;
	assert_int_equal(bo, 11);

	/* with other ids: every BO_, CM_ BO_ and BA_ line follows them */
	struct gyr_can_ids ids;
	static char other[sizeof dbc_buf];
	gyr_can_ids_default(&ids);
	ids.command = 0x210;
	ids.command_fd = 0x218;
	assert_true(gyr_can_dbc_write_ids(&ids, other, sizeof other) < sizeof other);
	assert_non_null(strstr(other, "\nBO_ 528 COMMAND: 8 GYROD\n"));
	assert_non_null(strstr(other, "\nBA_ \"VFrameFormat\" BO_ 536 14;\n"));
	assert_non_null(strstr(other, "\nCM_ BO_ 528 \""));
	assert_null(strstr(other, "BO_ 272 "));
	assert_null(strstr(other, "BO_ 280 "));
	/* NULL ids are the defaults */
	assert_int_equal(gyr_can_dbc_write_ids(NULL, other, sizeof other),
			 gyr_can_dbc_write(dbc_buf, sizeof dbc_buf));
	assert_string_equal(other, dbc_buf);
}

static void test_dbc_matches_file(void **state)
{
	(void)state;
	const char *path = getenv("GYR_CAN_DBC");
	if (path == NULL)
		path = "can/gyrod.dbc";
	size_t n = gyr_can_dbc_write(dbc_buf, sizeof dbc_buf);
	assert_true(n < sizeof dbc_buf);

	FILE *fp = fopen(path, "rb");
	if (fp == NULL) {
		print_error("cannot open %s (run the test from the repository root)\n", path);
		fail();
		return;
	}
	size_t got = fread(file_buf, 1, sizeof file_buf, fp);
	fclose(fp);
	if (got != n || memcmp(file_buf, dbc_buf, n) != 0) {
		const char *gen = getenv("GYR_CAN_DBC_GENERATED");
		FILE *out = fopen(gen ? gen : "build/tests/gyrod.dbc.generated", "wb");
		if (out != NULL) {
			fwrite(dbc_buf, 1, n, out);
			fclose(out);
		}
		print_error("%s differs from gyr_can_dbc_write() output (%zu vs %zu bytes); "
			    "see %s, regenerate with gyroctl dbc > can/gyrod.dbc\n",
			    path, got, n, gen ? gen : "build/tests/gyrod.dbc.generated");
		fail();
	}
}

/* ---- vectors for the independent cantools check ------------------------------------- */

struct vec {
	enum gyr_can_kind kind;
	unsigned ch;
	double p[12];
};

static void test_write_vectors(void **state)
{
	(void)state;
	static const struct vec vecs[] = {
		{ GYR_CAN_SYNC, 0, { 0x55 } },
		{ GYR_CAN_SYNC, 0, { 255 } },
		{ GYR_CAN_SENSOR, 0, { 1e-3, 0.1, 0x2A } },
		{ GYR_CAN_SENSOR, 1, { -1e-9, -1e-7, 0 } },
		{ GYR_CAN_SENSOR, 2, { -2.147483648, 0.8388607, 255 } },
		{ GYR_CAN_SENSOR, 2, { 2.147483647, -0.8388608, 1 } },
		{ GYR_CAN_SENSOR, 0, { 0.0123456789, -0.31415926, 128 } },
		{ GYR_CAN_SENSOR_FD,
		  0,
		  { 1e-3, 0.1, 1, -1.5e-3, -0.2, 2, 2.147483647, -0.8388608, 3 } },
		{ GYR_CAN_COMMAND, 0, { 1.5, -1e-3, -2.62144, 5, 1, 0, 10 } },
		{ GYR_CAN_COMMAND, 0, { 2.6214, 0.0, -0.12345, 7, 2, 4, 15 } },
		{ GYR_CAN_COMMAND, 0, { -4e-5, 4e-5, 1.0, 0, 0, 1, 0 } },
		{ GYR_CAN_CORRECTION, 0, { 1e-6, -5.24288e-3, 5.24287e-3, 3 } },
		{ GYR_CAN_CORRECTION, 0, { -1e-8, 0.0, 1.23456e-4, 15 } },
		{ GYR_CAN_COMMAND_FD,
		  0,
		  { 0.0, 0.0, 0, 0, 1.5, -1e-6, 5, 255, -8.388608, 0.008388607, 1, 16 } },
		{ GYR_CAN_RATE, 0, { 2.5e-6, -2.5e-6, 0.1864125, 10 } },
		{ GYR_CAN_RATE, 0, { 1.3107175, -1.31072, -1.23456, 15 } },
		{ GYR_CAN_RATE, 0, { -0.0000025, 0.314159, -1.3107175, 0 } },
		{ GYR_CAN_ACCEL, 0, { -524.288, 524.287, 0.0, 0 } },
		{ GYR_CAN_ACCEL, 0, { 12.345, -0.001, 100.5, 9 } },
		{ GYR_CAN_STATUS, 0, { 2, 0x01, 0x12, 0x1F, 0x1234, 0x56, 7 } },
		{ GYR_CAN_STATUS, 0, { 3, 0xFF, 0, 0x80, 65535, 255, 255 } },
	};
	const char *path = getenv("GYR_CAN_VECTORS");
	if (path == NULL)
		path = "build/tests/can_vectors.txt";
	FILE *fp = fopen(path, "w");
	if (fp == NULL) {
		print_error("cannot write %s (run the test from the repository root)\n", path);
		fail();
		return;
	}
	fprintf(fp, "# name id len fd hexdata signal=physical ... (written by test_can)\n");
	for (size_t i = 0; i < sizeof vecs / sizeof vecs[0]; i++) {
		const struct vec *v = &vecs[i];
		const struct gyr_can_message_desc *md = gyr_can_message_find(v->kind, v->ch);
		struct gyr_can_frame f;
		assert_non_null(md);
		assert_int_equal(enc_phys(v->kind, v->ch, v->p, &f), 0);
		fprintf(fp, "%s 0x%03X %u %d ", md->name, (unsigned)f.id, (unsigned)f.len,
			f.fd ? 1 : 0);
		for (size_t b = 0; b < f.len; b++)
			fprintf(fp, "%02X", f.data[b]);
		for (size_t k = 0; k < md->signal_count; k++)
			fprintf(fp, " %s=%.17g", md->signals[k].name, v->p[k]);
		fprintf(fp, "\n");
	}
	assert_int_equal(fclose(fp), 0);
}

int main(void)
{
	const struct CMUnitTest tests[] = {
		cmocka_unit_test(test_ids_default),
		cmocka_unit_test(test_ids_validate),
		cmocka_unit_test(test_custom_ids),
		cmocka_unit_test(test_table),
		cmocka_unit_test(test_vector_sync),
		cmocka_unit_test(test_vector_sensor),
		cmocka_unit_test(test_vector_command),
		cmocka_unit_test(test_vector_correction),
		cmocka_unit_test(test_msg_currents),
		cmocka_unit_test(test_vector_rate),
		cmocka_unit_test(test_vector_accel),
		cmocka_unit_test(test_vector_status),
		cmocka_unit_test(test_vector_fd),
		cmocka_unit_test(test_roundtrip_all),
		cmocka_unit_test(test_saturation),
		cmocka_unit_test(test_nonfinite),
		cmocka_unit_test(test_encode_bad_args),
		cmocka_unit_test(test_decode_errors),
		cmocka_unit_test(test_seq),
		cmocka_unit_test(test_frame_bits),
		cmocka_unit_test(test_strings),
		cmocka_unit_test(test_dbc_snprintf_semantics),
		cmocka_unit_test(test_dbc_content),
		cmocka_unit_test(test_dbc_matches_file),
		cmocka_unit_test(test_write_vectors),
	};
	return cmocka_run_group_tests(tests, NULL, NULL);
}
