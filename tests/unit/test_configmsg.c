/*
 * test_configmsg.c - GYROD_CONFIG: built from a loaded configuration,
 * encoded, decoded and loaded back to the same configuration (the file's
 * text and the overrides parsed again); the logged design checked against
 * a re-design, and a changed one caught; the first of several found in an
 * LCM log written with liblcm; a log without one.
 */
#include <complex.h>
#include <errno.h>
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include <cmocka.h>

#include "gyr_configmsg.h"

static const char *text = "[loop]\nrate_hz = 500\n[channel.1]\nT = 0.04 # slower\n"
			  "[can]\ninterface = can1\n";
static const char *overrides = "channel.2.w0=60\nloop.mode=sync\n";

/* The configuration text + overrides describe, built the way gyrod does. */
static void loaded(struct gyr_config *c, struct gyr_discrete d[3])
{
	struct gyr_config_error e;

	gyr_config_default(c);
	assert_int_equal(gyr_config_parse(c, text, strlen(text), &e), 0);
	assert_int_equal(gyr_config_set(c, "channel.2", "w0", "60", 0, &e), 0);
	assert_int_equal(gyr_config_set(c, "loop", "mode", "sync", 0, &e), 0);
	assert_int_equal(gyr_config_finish(c, d, &e), 0);
}

static void roundtrip(gyrod_config_t *out)
{
	struct gyr_config c;
	struct gyr_discrete d[3];
	gyrod_config_t m;
	size_t len = 0;
	unsigned char *buf;

	loaded(&c, d);
	gyr_configmsg_fill(&m, &c, d, 4, 1700000000000000, "9.9.9", "/etc/x.ini", text, overrides);
	buf = gyr_configmsg_encode(&m, &len);
	assert_non_null(buf);
	assert_int_equal(gyrod_config_t_decode(buf, 0, (int)len, out), (int)len);
	free(buf);
}

static void test_fields(void **state)
{
	gyrod_config_t m;
	(void)state;

	roundtrip(&m);
	assert_int_equal(m.seq, 4);
	assert_string_equal(m.version, "9.9.9");
	assert_string_equal(m.source, "/etc/x.ini");
	assert_string_equal(m.text, text);
	assert_string_equal(m.overrides, overrides);
	assert_string_equal(m.iface, "can1");
	assert_int_equal(m.mode, 1);
	assert_true(fabs(m.rate_hz - 500.0) < 1e-12);
	for (unsigned j = 0; j < 3; j++) {
		/* rho is the largest |closed-loop pole| (logged separately) */
		double r = 0;
		for (unsigned i = 0; i < 5; i++)
			r = fmax(r, hypot(m.cl_poles_re[5 * j + i], m.cl_poles_im[5 * j + i]));
		assert_true(fabs(r - m.rho[j]) < 1e-12);
		assert_true(m.rho[j] > 0.0 && m.rho[j] < 1.0); /* a stable sampled loop */
		/* the observer's continuous poles are all in the left half plane */
		for (unsigned i = 0; i < 3; i++)
			assert_true(m.obs_poles_re[3 * j + i] < 0.0);
	}
	/* channel 2's control: binomial (s + w0)^2 with w0 = 60: a double pole */
	assert_true(fabs(m.ctl_poles_re[4] + 60.0) < 1e-6);
	assert_true(fabs(m.ctl_poles_re[5] + 60.0) < 1e-6);
	assert_true(fabs(m.ctl_poles_re[0] + 50.0) < 1e-6); /* channel 0: the default 50 */
	gyrod_config_t_decode_cleanup(&m);
}

/* Loading the message gives the very configuration it was built from. */
static void test_load_is_the_same(void **state)
{
	struct gyr_config c, back;
	struct gyr_discrete d[3], d2[3];
	struct gyr_config_error e;
	gyrod_config_t m;
	char why[300];
	(void)state;

	roundtrip(&m);
	loaded(&c, d);
	assert_int_equal(gyr_configmsg_load(&m, &back, why, sizeof why), 0);
	assert_int_equal(gyr_config_finish(&back, d2, &e), 0);
	assert_memory_equal(&back.loop, &c.loop, sizeof c.loop);
	assert_int_equal(back.mode, c.mode);
	assert_string_equal(back.iface, "can1");
	assert_int_equal(gyr_configmsg_check(&m, &back, d2, why, sizeof why), 0);
	/* a design changed since (another T on channel 1) is caught */
	assert_int_equal(gyr_config_set(&back, "channel.1", "T", "0.05", 0, &e), 0);
	assert_int_equal(gyr_config_finish(&back, d2, &e), 0);
	assert_int_equal(gyr_configmsg_check(&m, &back, d2, why, sizeof why), -1);
	assert_non_null(strstr(why, "[1]"));
	gyrod_config_t_decode_cleanup(&m);
}

static void test_bad_overrides(void **state)
{
	gyrod_config_t m;
	struct gyr_config c;
	char why[300];
	(void)state;

	roundtrip(&m);
	char *keep = m.overrides;
	m.overrides = (char *)"loop.rate_hz=fast\n";
	assert_int_equal(gyr_configmsg_load(&m, &c, why, sizeof why), -1);
	assert_non_null(strstr(why, "rate_hz"));
	m.overrides = (char *)"noequals\n";
	assert_int_equal(gyr_configmsg_load(&m, &c, why, sizeof why), -1);
	m.overrides = (char *)"=x\n";
	assert_int_equal(gyr_configmsg_load(&m, &c, why, sizeof why), -1);
	m.overrides = keep;
	char *kt = m.text;
	m.text = (char *)"[loop]\nrate_hz = \n";
	assert_int_equal(gyr_configmsg_load(&m, &c, why, sizeof why), -1);
	assert_non_null(strstr(why, ":2:"));
	m.text = kt;
	gyrod_config_t_decode_cleanup(&m);
}

static void put(lcm_eventlog_t *l, const char *ch, const void *data, size_t len)
{
	lcm_eventlog_event_t ev = { 0, 1, (int32_t)strlen(ch), (int32_t)len, (char *)ch,
				    (void *)(uintptr_t)data };
	assert_int_equal(lcm_eventlog_write_event(l, &ev), 0);
}

static void test_find(void **state)
{
	char path[] = "/tmp/test_configmsg.XXXXXX";
	struct gyr_config c;
	struct gyr_discrete d[3];
	gyrod_config_t m, got;
	unsigned char *b0, *b1;
	size_t n0, n1;
	unsigned count = 99;
	int fd = mkstemp(path);
	(void)state;

	assert_true(fd >= 0);
	close(fd);
	loaded(&c, d);
	gyr_configmsg_fill(&m, &c, d, 0, 1, "v", "first", text, "");
	b0 = gyr_configmsg_encode(&m, &n0);
	gyr_configmsg_fill(&m, &c, d, 1, 2, "v", "second", text, "");
	b1 = gyr_configmsg_encode(&m, &n1);
	lcm_eventlog_t *l = lcm_eventlog_create(path, "w");
	assert_non_null(l);
	put(l, "OTHER", "xyz", 3);
	put(l, GYR_CONFIGMSG_CHANNEL, b0, n0);
	put(l, GYR_CONFIGMSG_CHANNEL, "garbage", 7); /* does not decode: not counted */
	put(l, GYR_CONFIGMSG_CHANNEL, b1, n1);
	lcm_eventlog_destroy(l);
	assert_int_equal(gyr_configmsg_find(path, &got, &count), 1);
	assert_int_equal(count, 2);
	assert_string_equal(got.source, "first");
	assert_int_equal(got.seq, 0);
	gyrod_config_t_decode_cleanup(&got);
	/* a log without one */
	l = lcm_eventlog_create(path, "w");
	put(l, "OTHER", "xyz", 3);
	lcm_eventlog_destroy(l);
	assert_int_equal(gyr_configmsg_find(path, &got, &count), 0);
	assert_int_equal(count, 0);
	unlink(path);
	assert_int_equal(gyr_configmsg_find(path, &got, &count), -1);
	free(b0);
	free(b1);
}

int main(void)
{
	const struct CMUnitTest tests[] = {
		cmocka_unit_test(test_fields),
		cmocka_unit_test(test_load_is_the_same),
		cmocka_unit_test(test_bad_overrides),
		cmocka_unit_test(test_find),
	};
	return cmocka_run_group_tests(tests, NULL, NULL);
}
