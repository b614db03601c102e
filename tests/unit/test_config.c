/*
 * test_config.c - the INI configuration: a full valid file with every key
 * set to a non-default value, the built-in defaults (and that the shipped
 * etc/gyrod.ini says exactly the defaults), overrides, and every error
 * class with the line it must name.
 */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <cmocka.h>

#include "gyr_config.h"

static void assert_close(double got, double want)
{
	if (!(fabs(got - want) <= 1e-12 * fmax(1.0, fabs(want))))
		fail_msg("got %.15g, want %.15g", got, want);
}

/* Parse text over the defaults and finish; returns the first error's rc. */
static int load(const char *text, struct gyr_config *c, struct gyr_config_error *e)
{
	gyr_config_default(c);
	memset(e, 0, sizeof *e);
	if (gyr_config_parse(c, text, strlen(text), e))
		return -1;
	return gyr_config_finish(c, NULL, e);
}

/* text must fail on line `line` with a reason containing `needle`. */
static void expect_error(const char *text, unsigned line, const char *needle)
{
	struct gyr_config c;
	struct gyr_config_error e;

	if (load(text, &c, &e) == 0)
		fail_msg("accepted:\n%s", text);
	if (e.line != line || !strstr(e.reason, needle))
		fail_msg("line %u '%s', want line %u with '%s'\n%s", e.line, e.reason, line, needle,
			 text);
}

static const char full[] =
	"# every key, none at its default\r\n"
	"[loop]\n"
	"rate_hz = 500        # trailing comment\n"
	"mode = sync\n"
	"i_limit_A = 0.75\n"
	"gamma_max_rad = 0.25 ; other comment style\n"
	"stale_after_s = 0.004\n"
	"hold_max_s = 0.05\n"
	"innovation_max_rad = 0.1\n"
	"stuck_after_s = 0.03\n"
	"sync_timeout_s = 3\n"
	"\n"
	"  ; indented comment\n"
	"[channel.0]\n"
	"J = 0.04\n"
	"n = 0\n"
	"m = 10\n"
	"chi = -2\n"
	"observer_form = itae\n"
	"T = 0.06\n"
	"control_form = butterworth\n"
	"w0 = 40\n"
	"H_nom = 80\n"
	"k_d = 900\n"
	"[ channel.1 ]\n"
	"T=0.07\n"
	"observer_form=binomial\n"
	"control_form=itae\n"
	"[channel.2]\n"
	"w0 = 30\n"
	"[can]\n"
	"interface = can1\n"
	"fd = yes\n"
	"id_sync = 0x10\n"
	"id_sensor0 = 0x200\n"
	"id_sensor1 = 0x201\n"
	"id_sensor2 = 0x202\n"
	"id_sensor_fd = 0x208\n"
	"id_command = 0x210\n"
	"id_correction = 0x211\n"
	"id_command_fd = 0x218\n"
	"id_rate = 0x220\n"
	"id_accel = 0x221\n"
	"id_status = 546\n"
	"bitrate = 500000\n"
	"data_bitrate = 4000000\n"
	"tx_correction_hz = 250\n"
	"tx_rate_hz = 250\n"
	"tx_accel_hz = 125\n"
	"tx_status_hz = 10\n"
	"[lcm]\n"
	"url = udpm://239.255.76.67:7667?ttl=1\n"
	"decimate = 2\n"
	"split = 0\n"
	"slots = 1024\n"
	"batch = 4\n"
	"[rt]\n"
	"priority = 80\n"
	"cpu = 2\n"
	"mlock = on\n";

static void test_full_file(void **state)
{
	struct gyr_config c;
	struct gyr_config_error e;
	struct gyr_discrete d[GYR_LOOP_CHANNELS];
	const struct gyr_loop_config *l = &c.loop;

	(void)state;
	gyr_config_default(&c);
	assert_int_equal(gyr_config_parse(&c, full, strlen(full), &e), 0);
	assert_int_equal(gyr_config_finish(&c, d, &e), 0);
	assert_close(l->rate_hz, 500.0);
	assert_int_equal(c.mode, GYR_CONFIG_MODE_SYNC);
	assert_close(l->i_limit_A, 0.75);
	assert_close(l->gamma_max_rad, 0.25);
	assert_close(l->stale_after_s, 0.004);
	assert_close(l->hold_max_s, 0.05);
	assert_close(l->innovation_max_rad, 0.1);
	assert_close(l->stuck_after_s, 0.03);
	assert_close(c.sync_timeout_s, 3.0);
	assert_close(l->spec[0].model.J, 0.04);
	assert_close(l->spec[0].model.n, 0.0);
	assert_close(l->spec[0].model.m, 10.0);
	assert_close(l->spec[0].model.chi, -2.0);
	assert_int_equal(l->spec[0].observer_form, GYR_FORM_ITAE);
	assert_close(l->spec[0].T, 0.06);
	assert_int_equal(l->spec[0].control_form, GYR_FORM_BUTTERWORTH);
	assert_close(l->spec[0].w0, 40.0);
	assert_close(l->H_nom[0], 80.0);
	assert_close(l->k_d[0], 900.0);
	/* channel 1 and 2: only what they set differs from the defaults */
	assert_close(l->spec[1].T, 0.07);
	assert_int_equal(l->spec[1].observer_form, GYR_FORM_BINOMIAL);
	assert_int_equal(l->spec[1].control_form, GYR_FORM_ITAE);
	assert_close(l->spec[1].model.J, 0.03);
	assert_close(l->spec[2].w0, 30.0);
	assert_close(l->spec[2].T, 0.05);
	assert_int_equal(l->spec[2].observer_form, GYR_FORM_PAPER);
	assert_string_equal(c.iface, "can1");
	assert_true(l->fd);
	assert_int_equal(l->ids.sync, 0x10);
	assert_int_equal(l->ids.sensor[0], 0x200);
	assert_int_equal(l->ids.sensor[1], 0x201);
	assert_int_equal(l->ids.sensor[2], 0x202);
	assert_int_equal(l->ids.sensor_fd, 0x208);
	assert_int_equal(l->ids.command, 0x210);
	assert_int_equal(l->ids.correction, 0x211);
	assert_int_equal(l->ids.command_fd, 0x218);
	assert_close(c.can_bitrate, 500000.0);
	assert_close(c.can_data_bitrate, 4000000.0);
	assert_close(l->tx_hz[GYR_LOOP_TX_CORRECTION], 250.0);
	assert_close(l->tx_hz[GYR_LOOP_TX_RATE], 250.0);
	assert_close(l->tx_hz[GYR_LOOP_TX_ACCEL], 125.0);
	assert_close(l->tx_hz[GYR_LOOP_TX_STATUS], 10.0);
	assert_int_equal(l->ids.rate, 0x220);
	assert_int_equal(l->ids.accel, 0x221);
	assert_int_equal(l->ids.status, 546);
	assert_string_equal(c.lcm_url, "udpm://239.255.76.67:7667?ttl=1");
	assert_int_equal(c.lcm_decimate, 2);
	assert_int_equal(c.lcm_split, 0);
	assert_int_equal(c.lcm_slots, 1024);
	assert_int_equal(c.lcm_batch, 4);
	assert_int_equal(c.rt_priority, 80);
	assert_int_equal(c.rt_cpu, 2);
	assert_true(c.rt_mlock);
	/* where each value came from */
	assert_int_equal(c.line[GYR_CK_RATE_HZ][0], 3);
	assert_int_equal(c.line[GYR_CK_T][1], 26);
	assert_int_equal(c.line[GYR_CK_T][2], 0);
	assert_int_equal(c.section_line[GYR_CS_CHANNEL1], 25);
	/* the designs are those of the specs, at 500 Hz */
	for (unsigned j = 0; j < GYR_LOOP_CHANNELS; j++) {
		assert_close(d[j].h, 1.0 / 500.0);
		assert_true(d[j].rho <= d[j].rho_limit);
	}
}

static void test_defaults(void **state)
{
	struct gyr_config c;
	struct gyr_loop_config ref;
	struct gyr_config_error e;

	(void)state;
	assert_int_equal(load("", &c, &e), 0);
	gyr_loop_config_default(&ref);
	/* the paper's run */
	assert_close(c.loop.spec[0].model.J, 0.03);
	assert_close(c.loop.spec[0].model.n, 0.2);
	assert_close(c.loop.spec[0].model.m, 12.0);
	assert_close(c.loop.spec[0].model.chi, 1.0);
	assert_close(c.loop.spec[2].T, 0.05);
	assert_close(c.loop.spec[2].w0, 50.0);
	assert_close(c.loop.rate_hz, 1000.0);
	assert_close(c.loop.stale_after_s, 1.5e-3);
	assert_close(c.loop.hold_max_s, 20e-3);
	assert_int_equal(c.mode, GYR_CONFIG_MODE_TIMER);
	assert_string_equal(c.iface, "vcan0");
	assert_memory_equal(&c.loop.ids, &ref.ids, sizeof ref.ids);
	assert_int_equal(c.rt_cpu, GYR_CONFIG_CPU_AUTO);
	assert_int_equal(c.rt_priority, 0);
}

/* stale_after_s follows the rate unless given; hold is at least stale. */
static void test_derived(void **state)
{
	struct gyr_config c;
	struct gyr_config_error e;

	(void)state;
	assert_int_equal(load("[loop]\nrate_hz = 500\n", &c, &e), 0);
	assert_close(c.loop.stale_after_s, 3e-3);
	assert_int_equal(load("[loop]\nrate_hz = 50\n[channel.0]\nT=0.2\nw0=10\n"
			      "[channel.1]\nT=0.2\nw0=10\n[channel.2]\nT=0.2\nw0=10\n",
			      &c, &e),
			 0);
	assert_close(c.loop.stale_after_s, 0.03);
	assert_close(c.loop.hold_max_s, 0.03); /* raised from 20 ms */
}

/* Timer mode adds up to a period of command delay: at 100 Hz the paper's
 * design tolerates 0.982 periods (the root of the delayed loop crosses the
 * unit circle below one period, test_design), so timer mode refuses it and
 * sync mode, where the plant waits for the command, takes it. */
static void test_timer_mode_delay(void **state)
{
	struct gyr_config c;
	struct gyr_config_error e;

	(void)state;
	expect_error("[loop]\nrate_hz = 100\n", 2,
		     "channel.0: design rejected at 100 Hz in timer mode: the loop tolerates "
		     "0.982 periods (9.82 ms) of command delay");
	/* the margin passes one period between 101 Hz (0.998) and 102 Hz (1.015) */
	expect_error("[loop]\nmode = timer\n\nrate_hz = 101\n", 4, "tolerates 0.998 periods");
	assert_int_equal(load("[loop]\nrate_hz = 102\n", &c, &e), 0);
	assert_int_equal(load("[loop]\nrate_hz = 100\nmode = sync\n", &c, &e), 0);
	/* a faster channel of its own at 200 Hz tolerates 0.806 periods
	 * (gyroctl gains --rate 200 --T 0.03 --w0 100): its section is the line */
	expect_error("[loop]\nrate_hz = 200\n[channel.1]\nT = 0.03\nw0 = 100\n", 3,
		     "channel.1: design rejected at 200 Hz in timer mode");
}

/* The shipped etc/gyrod.ini into buf; its length. */
static size_t read_example(char *buf, size_t len)
{
	FILE *f = fopen("etc/gyrod.ini", "rb");
	size_t n;

	assert_non_null(f);
	n = fread(buf, 1, len, f);
	fclose(f);
	return n;
}

/* The file shipped in etc/ says the defaults, key by key. */
static void test_example_file(void **state)
{
	struct gyr_config c, def;
	struct gyr_config_error e;
	static char buf[65536];
	size_t n = read_example(buf, sizeof buf);

	(void)state;
	gyr_config_default(&c);
	if (gyr_config_parse(&c, buf, n, &e))
		fail_msg("etc/gyrod.ini:%u: %s", e.line, e.reason);
	assert_int_equal(gyr_config_finish(&c, NULL, &e), 0);
	gyr_config_default(&def);
	assert_int_equal(gyr_config_finish(&def, NULL, &e), 0);
	assert_memory_equal(&c.loop, &def.loop, sizeof def.loop);
	assert_int_equal(c.mode, def.mode);
	assert_string_equal(c.iface, def.iface);
	assert_string_equal(c.lcm_url, def.lcm_url);
	assert_int_equal(c.lcm_decimate, def.lcm_decimate);
	assert_int_equal(c.lcm_split, def.lcm_split);
	assert_int_equal(c.lcm_slots, def.lcm_slots);
	assert_int_equal(c.lcm_batch, def.lcm_batch);
	assert_string_equal(c.log_dir, def.log_dir);
	assert_int_equal(c.log_keep, def.log_keep);
	assert_memory_equal(&c.log_max_size_mb, &def.log_max_size_mb, sizeof(double));
	assert_memory_equal(&c.log_max_age_s, &def.log_max_age_s, sizeof(double));
	assert_int_equal(c.rt_priority, def.rt_priority);
	assert_int_equal(c.rt_cpu, def.rt_cpu);
	assert_int_equal(c.rt_mlock, def.rt_mlock);
	/* every key appears in it */
	for (unsigned k = 0; k < GYR_CK_COUNT; k++) {
		bool seen = false;
		for (unsigned j = 0; j < GYR_LOOP_CHANNELS; j++)
			seen = seen || c.line[k][j] != 0;
		if (!seen)
			fail_msg("etc/gyrod.ini lacks %s", gyr_config_key_name((enum gyr_config_key)k));
	}
}

/* [log]: dir none / auto / a path, the limits' ranges. */
static void test_log_section(void **state)
{
	struct gyr_config c;
	struct gyr_config_error e;
	const char *text = "[log]\ndir = /var/log/gyrod\nmax_size_mb = 0.5\nmax_age_s = 60\n"
			   "keep = 3\n";
	(void)state;

	gyr_config_default(&c);
	assert_string_equal(c.log_dir, "auto");
	assert_int_equal(gyr_config_parse(&c, text, strlen(text), &e), 0);
	assert_string_equal(c.log_dir, "/var/log/gyrod");
	assert_true(c.log_max_size_mb > 0.49 && c.log_max_size_mb < 0.51);
	assert_true(c.log_max_age_s > 59.9 && c.log_max_age_s < 60.1);
	assert_int_equal(c.log_keep, 3);
	assert_int_equal(c.section_line[GYR_CS_LOG], 1);
	assert_int_equal(gyr_config_set(&c, "log", "dir", "none", 0, &e), 0);
	assert_string_equal(c.log_dir, "");
	assert_int_equal(gyr_config_set(&c, "log", "keep", "0", 0, &e), -1);
	assert_non_null(strstr(e.reason, "out of range"));
	assert_int_equal(gyr_config_set(&c, "log", "max_age_s", "0.5", 0, &e), -1);
	assert_int_equal(gyr_config_set(&c, "log", "size", "1", 0, &e), -1);
	assert_non_null(strstr(e.reason, "unknown key"));
	gyr_config_default(&c);
	text = "[log]\nkeep = 2\n[log]\n";
	assert_int_equal(gyr_config_parse(&c, text, strlen(text), &e), -1);
	assert_int_equal(e.line, 3);
}

/* [rt] cpu: a CPU, -1 (none) or auto; nothing else. */
static void test_rt_cpu(void **state)
{
	struct gyr_config c;
	struct gyr_config_error e;

	(void)state;
	assert_int_equal(load("[rt]\ncpu = auto\n", &c, &e), 0);
	assert_int_equal(c.rt_cpu, GYR_CONFIG_CPU_AUTO);
	assert_int_equal(load("[rt]\ncpu = -1\n", &c, &e), 0);
	assert_int_equal(c.rt_cpu, -1);
	assert_int_equal(load("[rt]\ncpu = 0\n", &c, &e), 0);
	assert_int_equal(c.rt_cpu, 0);
	expect_error("[rt]\ncpu = last\n", 2, "is not an integer or 'auto'");
	expect_error("[rt]\ncpu = -2\n", 2, "out of range");
}

/* [loop] stride_gain: on by default, a boolean, not a restart key. */
static void test_stride_gain(void **state)
{
	struct gyr_config a, b;
	struct gyr_config_error e;

	(void)state;
	assert_int_equal(load("", &a, &e), 0);
	assert_true(a.loop.stride_gain);
	assert_int_equal(load("[loop]\nstride_gain = false\n", &b, &e), 0);
	assert_false(b.loop.stride_gain);
	assert_int_equal(gyr_config_restart_key(&a, &b), GYR_CK_COUNT);
	expect_error("[loop]\nstride_gain = often\n", 2, "stride_gain: 'often' is not a boolean");
}

/* Command-line overrides: line 0, never duplicates, "channel" = all. */
static void test_overrides(void **state)
{
	struct gyr_config c;
	struct gyr_config_error e;
	const char *text = "[loop]\nrate_hz = 500\n[channel.1]\nT = 0.04\n";

	(void)state;
	gyr_config_default(&c);
	assert_int_equal(gyr_config_parse(&c, text, strlen(text), &e), 0);
	assert_int_equal(gyr_config_set(&c, "loop", "rate_hz", "2000", 0, &e), 0);
	/* 2 kHz fits the bus only as CAN FD (classic: 112.7 %, test_bus_load) */
	assert_int_equal(gyr_config_set(&c, "can", "fd", "true", 0, &e), 0);
	assert_int_equal(gyr_config_set(&c, "channel", "w0", "60", 0, &e), 0);
	assert_int_equal(gyr_config_finish(&c, NULL, &e), 0);
	assert_close(c.loop.rate_hz, 2000.0);
	assert_close(c.loop.stale_after_s, 0.75e-3);
	for (unsigned j = 0; j < GYR_LOOP_CHANNELS; j++)
		assert_close(c.loop.spec[j].w0, 60.0);
	assert_close(c.loop.spec[1].T, 0.04);
	assert_int_equal(gyr_config_set(&c, "loop", "rate", "1", 0, &e), -1);
	assert_non_null(strstr(e.reason, "unknown key 'rate'"));
	assert_int_equal(gyr_config_set(&c, "looop", "rate_hz", "1", 0, &e), -1);
	assert_non_null(strstr(e.reason, "unknown section"));
	/* an override can make the design fail: no line of the file then */
	assert_int_equal(gyr_config_set(&c, "loop", "rate_hz", "20", 0, &e), 0);
	assert_int_equal(gyr_config_finish(&c, NULL, &e), -1);
	assert_int_equal(e.line, 0); /* channel.0 fails first: defaults, rate from the override */
	assert_non_null(strstr(e.reason, "channel.0: design rejected at 20 Hz"));
}

static void test_syntax_errors(void **state)
{
	(void)state;
	expect_error("[loop]\nrate_hz = 1000\n[bogus]\n", 3, "unknown section [bogus]");
	expect_error("[channel.3]\n", 1, "unknown section [channel.3]");
	expect_error("[channel]\n", 1, "unknown section [channel]");
	expect_error("\n\n[loop\n", 3, "without ']'");
	expect_error("[loop] x\n", 1, "text after the section header");
	expect_error("[loop]\n[can]\n[loop]\n", 3, "duplicate section [loop] (first on line 1)");
	expect_error("rate_hz = 1000\n", 1, "key outside a section");
	expect_error("[loop]\nrate_hz 1000\n", 2, "expected 'key = value'");
	expect_error("[loop]\n = 1000\n", 2, "missing key");
	expect_error("[loop]\nrate_hz =\n", 2, "empty value");
	expect_error("[loop]\nrate_hz = # nothing\n", 2, "empty value");
	expect_error("[loop]\n\nrate_hz = 1000\nrate_hz = 500\n", 4,
		     "duplicate key 'rate_hz' in [loop] (first set on line 3)");
	expect_error("[channel.2]\nT = 0.05\nT = 0.05\n", 3, "duplicate key 'T'");
	expect_error("[loop]\nmode = timer\n[can]\nrate_hz = 1000\n", 4,
		     "unknown key 'rate_hz' in [can]");
	expect_error("[channel.0]\nj = 0.03\n", 2, "unknown key 'j'"); /* case matters */
	{
		char text[2100] = "[loop]\n# ";
		memset(text + 9, 'x', 2000);
		text[2009] = '\0';
		expect_error(text, 2, "line longer than");
	}
	{
		static const char nul[] = "[loop]\nrate_hz = 1\0000\n";
		struct gyr_config c;
		struct gyr_config_error e;
		gyr_config_default(&c);
		assert_int_equal(gyr_config_parse(&c, nul, sizeof nul - 1, &e), -1);
		assert_int_equal(e.line, 2);
		assert_non_null(strstr(e.reason, "NUL"));
	}
	expect_error("[loop]\nmode = ti\x01mer\n", 2, "control character 0x01");
}

static void test_value_errors(void **state)
{
	(void)state;
	/* not a number */
	expect_error("[loop]\nrate_hz = fast\n", 2, "rate_hz: 'fast' is not a number");
	expect_error("[loop]\nrate_hz = 1000Hz\n", 2, "is not a number");
	expect_error("[loop]\nrate_hz = nan\n", 2, "is not a number");
	expect_error("[loop]\nrate_hz = inf\n", 2, "is not a number");
	expect_error("[loop]\nrate_hz = 1e999\n", 2, "is not a number");
	expect_error("[loop]\nrate_hz = 0x10\n", 2, "is not a number");
	expect_error("[lcm]\ndecimate = 2.5\n", 2, "decimate: '2.5' is not an integer");
	expect_error("[rt]\ncpu = one\n", 2, "is not an integer");
	expect_error("[can]\nid_sync = 0xG0\n", 2, "is not a CAN identifier");
	expect_error("[can]\nid_sync = -1\n", 2, "is not a CAN identifier");
	expect_error("[can]\nfd = maybe\n", 2, "fd: 'maybe' is not a boolean");
	expect_error("[channel.1]\nobserver_form = fastest\n", 2, "unknown form 'fastest'");
	expect_error("[channel.1]\ncontrol_form = paper\n", 2, "3rd order");
	expect_error("[loop]\nmode = async\n", 2, "'timer' or 'sync'");
	expect_error("[lcm]\nurl = localhost\n", 2, "not an LCM URL");
	expect_error("[can]\ninterface = averyveryverylongname\n", 2, "longer than 15");
	expect_error("[can]\ninterface = can 0\n", 2, "not an interface name");
	/* out of range */
	expect_error("[loop]\nrate_hz = 0\n", 2, "rate_hz: 0 is out of range [1, 100000] Hz");
	expect_error("[loop]\nrate_hz = 200000\n", 2, "out of range");
	expect_error("[lcm]\nbatch = 0\n", 2, "batch: 0 is out of range [1, 32]");
	expect_error("[loop]\ninnovation_max_rad = 0\n", 2, "out of range");
	expect_error("[loop]\nstuck_after_s = -1\n", 2, "out of range");
	expect_error("[lcm]\nbatch = 33\n", 2, "out of range");
	expect_error("[loop]\ni_limit_A = 0\n", 2, "i_limit_A: 0 is out of range (0, 8.388607] A");
	expect_error("[loop]\ni_limit_A = 9\n", 2, "out of range");
	expect_error("[loop]\ngamma_max_rad = -0.1\n", 2, "out of range");
	expect_error("[loop]\nstale_after_s = 0\n", 2, "out of range");
	expect_error("[channel.0]\nJ = 0\n", 2, "J: 0 is out of range (0, 1000000]");
	expect_error("[channel.0]\nn = -0.1\n", 2, "out of range");
	expect_error("[channel.0]\nm = -12\n", 2, "out of range");
	expect_error("[channel.0]\nchi = 0\n", 2, "chi: 0 is out of range");
	expect_error("[channel.0]\nT = -0.05\n", 2, "out of range");
	expect_error("[channel.0]\nw0 = 0\n", 2, "out of range");
	expect_error("[channel.2]\nH_nom = 0\n", 2, "out of range");
	expect_error("[channel.2]\nk_d = -1\n", 2, "out of range");
	expect_error("[can]\nid_status = 0x800\n", 2, "id_status: 0x800 is out of range [0, 0x7FF]");
	expect_error("[lcm]\ndecimate = 0\n", 2, "out of range [1, 1000000]");
	expect_error("[lcm]\nslots = 1000\n", 2, "slots: 1000 is not a power of two");
	expect_error("[rt]\npriority = 100\n", 2, "out of range [0, 99]");
	expect_error("[rt]\ncpu = -2\n", 2, "out of range [-1, 1023]");
	expect_error("[comp]\nmode = magic\n", 2, "'none', 'algorithmic' or 'circuit'");
	expect_error("[comp]\nfriction = guess\n", 2, "'startup' or 'config'");
	expect_error("[comp]\ntrack_tau_s = -1\n", 2, "out of range");
	expect_error("[comp]\nspeed = 1\n", 2, "unknown key");
	expect_error("[comp]\naccel = guess\n", 2, "'x3' or 'fused'");
	expect_error("[comp]\nfuse_order = 3\n", 2, "out of range");
	expect_error("[comp]\nfuse_tau_s = 0\n", 2, "out of range");
	expect_error("[comp]\nfuse_x3 = 1.5\n", 2, "out of range");
}

static void test_comp_section(void **state)
{
	struct gyr_config c;
	struct gyr_config_error e;
	const char *text = "[comp]\nmode = circuit\nfriction = startup\ntrack_tau_s = 0.5\n"
			   "accel = x3\nfuse_order = 1\nfuse_tau_s = 0.004\nfuse_x3 = 0.25\n";

	(void)state;
	gyr_config_default(&c);
	assert_int_equal(c.loop.comp.mode, GYR_COMP_NONE);
	assert_int_equal(c.loop.comp.friction_mode, GYR_COMP_FRICTION_CONFIG);
	assert_int_equal(gyr_config_parse(&c, text, strlen(text), &e), 0);
	assert_int_equal(c.loop.comp.mode, GYR_COMP_CIRCUIT);
	assert_int_equal(c.loop.comp.friction_mode, GYR_COMP_FRICTION_STARTUP);
	assert_true(fabs(c.loop.comp.track_tau_s - 0.5) < 1e-15);
	assert_int_equal(c.loop.comp.accel_mode, GYR_COMP_ACCEL_X3);
	assert_int_equal(c.loop.comp.fuse_order, 1);
	assert_true(fabs(c.loop.comp.fuse_tau_s - 0.004) < 1e-18);
	assert_true(fabs(c.loop.comp.fuse_x3 - 0.25) < 1e-15);
}

static void test_cross_errors(void **state)
{
	(void)state;
	/* hold shorter than stale: the line of hold_max_s */
	expect_error("[loop]\nstale_after_s = 0.01\nhold_max_s = 0.005\n", 3,
		     "hold_max_s (0.005 s) must not be shorter than stale_after_s (0.01 s)");
	/* two equal ids: the line of the later one, naming the earlier */
	expect_error("[can]\nid_sync = 0x100\n", 2, "id_sync: 0x100 is also id_sensor0's identifier");
	expect_error("[can]\nid_rate = 0x300\n\nid_sensor2 = 0x300\n", 4,
		     "id_sensor2: 0x300 is also id_rate's identifier");
	/* a design too slow for the rate: the channel's section header */
	expect_error("[loop]\nrate_hz = 1000\n[channel.0]\nT = 0.05\n[channel.1]\nw0 = 600\n", 5,
		     "channel.1: design rejected at 1000 Hz: period 0.001 s too long");
	/* ... or the rate when the channels are the defaults */
	expect_error("# slow\n[loop]\nrate_hz = 20\n", 3, "channel.0: design rejected at 20 Hz");
	expect_error("[channel.2]\nT = 0.0005\n", 1, "channel.2: design rejected at 1000 Hz");
	/* an excitation above the current limit: its line */
	expect_error("[loop]\ni_limit_A = 0.5\nexcite_A = 0.6\n", 3,
		     "excite_A 0.6 A is above i_limit_A 0.5 A");
	/* a design without stability margin at the rate (slow poles, long period) */
	expect_error("[loop]\nrate_hz = 50\n[channel.0]\nT = 0.2\nw0 = 10\n[channel.1]\n"
		     "T = 0.5\nw0 = 5\n",
		     6, "channel.1: design rejected at 50 Hz: sampled loop at h = 0.02 s lacks margin");
}

/* The worst-case bus load, against frame lengths worked out by hand from
 * the CAN frame format (ISO 11898-1), and the refusal above 90 %.
 * Classic base frame with 8 data bytes: SOF 1 + id 11 + RTR 1 + IDE 1 + r0 1
 * + DLC 4 + data 64 + CRC 15 = 98 bits that are stuffed, at worst one stuff
 * bit per 4 after the first: floor(97 / 4) = 24; then CRC delimiter 1, ACK 2,
 * EOF 7, intermission 3: 98 + 24 + 13 = 135 bits.  SYNC (1 byte): 42 + 10
 * + 13 = 65.  CAN FD, 24 bytes, bit-rate switch: 34 bits at the nominal
 * rate (SOF..BRS 17 + 4 stuff, CRC delimiter..IFS 13) and 278 at the data
 * rate (ESI + DLC 5, data 192, stuff count 4, CRC 21, fixed stuff 7,
 * dynamic stuff floor(197 / 4) = 49). */
static void test_bus_load(void **state)
{
	struct gyr_config c;
	struct gyr_config_error e;
	struct gyr_loop_bus b;
	/* 1 Mbit/s: one bit is 1 us; 1 kHz: 1000 frames/s per message */
	const double f8 = 135e-6, sync = 65e-6, fd24 = 34e-6 + 278 / 2e6;
	/* CORRECTION 100 Hz (every mode), RATE 100 Hz, ACCEL 100 Hz, STATUS 50 Hz */
	const double outputs = (100.0 + 100.0 + 100.0 + 50.0) * f8;

	(void)state;
	assert_int_equal(load("", &c, &e), 0);
	assert_int_equal(gyr_config_bus_load(&c, &b), GYR_OK);
	/* 3 SENSOR + COMMAND every period: 4 x 135 us per ms = 54 %, + outputs */
	assert_true(fabs(b.load - (1000.0 * 4.0 * f8 + outputs)) < 1e-12);
	assert_true(fabs(b.load - 0.58725) < 1e-12);
	assert_true(fabs(b.bits_per_cycle - 587.25) < 1e-9);
	assert_int_equal(b.n, 8);
	assert_true(b.load <= GYR_LOOP_BUS_WARN);
	/* circuit compensation: the same frames (CORRECTION carries currents) */
	assert_int_equal(load("[comp]\nmode = circuit\n", &c, &e), 0);
	assert_int_equal(gyr_config_bus_load(&c, &b), GYR_OK);
	assert_true(fabs(b.load - (1000.0 * 4.0 * f8 + outputs)) < 1e-12);
	assert_true(b.load <= 0.60);
	/* sync mode: a SYNC frame every period, above the warning, accepted */
	assert_int_equal(load("[loop]\nmode = sync\n", &c, &e), 0);
	assert_int_equal(gyr_config_bus_load(&c, &b), GYR_OK);
	assert_true(fabs(b.load - (1000.0 * (4.0 * f8 + sync) + outputs)) < 1e-12);
	assert_true(b.load > GYR_LOOP_BUS_WARN);
	/* CAN FD at 1 / 2 Mbit/s: SENSOR_FD + COMMAND_FD (the correction in
	 * it), RATE, ACCEL, STATUS classic */
	assert_int_equal(load("[can]\nfd = true\n[comp]\nmode = circuit\n", &c, &e), 0);
	assert_int_equal(gyr_config_bus_load(&c, &b), GYR_OK);
	assert_true(fabs(b.load - (1000.0 * 2.0 * fd24 + outputs - 100.0 * f8)) < 1e-12);
	assert_true(b.load <= 0.40);
	/* refused above 90 %: at the bit rate's line, else the loop rate's */
	expect_error("[loop]\nrate_hz = 2000\n", 2, "worst-case bus load 112.7% of 1e+06 bit/s");
	expect_error("[can]\nbitrate = 625000\n", 2, "worst-case bus load 94.0% of 625000 bit/s");
	/* every output every period no longer fits a classic 1 Mbit/s bus */
	expect_error("[can]\ntx_rate_hz = 1000\ntx_accel_hz = 1000\ntx_status_hz = 1000\n", 0,
		     "above 90%");
	/* the classic COMMAND's stator field ends at 2.6214 A */
	expect_error("[loop]\ni_limit_A = 3\n", 0, "above the classic COMMAND's stator range");
	assert_int_equal(load("[loop]\ni_limit_A = 3\n[can]\nfd = true\n", &c, &e), 0);
}

/* A hold given explicitly that is shorter than the derived stale time. */
static void test_hold_vs_derived_stale(void **state)
{
	(void)state;
	expect_error("[loop]\nhold_max_s = 0.001\n", 2, "must not be shorter");
}

/* Interface names as Linux allows them (dev_valid_name), never quoted:
 * interface = "can0" was taken with its quotes and reported valid. */
static void test_interface_names(void **state)
{
	struct gyr_config c;
	struct gyr_config_error e;

	(void)state;
	expect_error("[can]\ninterface = \"can0\"\n", 2, "holds a quote");
	expect_error("[can]\ninterface = 'can0'\n", 2, "holds a quote");
	expect_error("[can]\ninterface = can/0\n", 2, "not an interface name");
	expect_error("[can]\ninterface = can:0\n", 2, "not an interface name");
	expect_error("[can]\ninterface = can\t0\n", 2, "not an interface name");
	expect_error("[can]\ninterface = .\n", 2, "not an interface name");
	expect_error("[can]\ninterface = ..\n", 2, "not an interface name");
	/* IFNAMSIZ - 1 = 15 bytes fit, 16 do not */
	assert_int_equal(load("[can]\ninterface = abcdefghijklmno\n", &c, &e), 0);
	assert_string_equal(c.iface, "abcdefghijklmno");
	expect_error("[can]\ninterface = abcdefghijklmnop\n", 2, "longer than 15");
	assert_int_equal(load("[can]\ninterface = vcan-test.1_x\n", &c, &e), 0);
	assert_int_not_equal(gyr_config_set(&c, "can", "interface", "\"vcan0\"", 0, &e), 0);
	assert_non_null(strstr(e.reason, "holds a quote"));
}

/* LCM URLs are checked where they can be: url = bogus://x passed the check
 * and failed only at start. */
static void test_lcm_urls(void **state)
{
	static const char *const good[] = {
		"none",
		"udpm://",
		"udpm://239.255.76.67:7667",
		"udpm://239.255.76.67:7667?ttl=0",
		"udpm://224.0.0.1:1?ttl=255&recv_buf_size=8388608&transmit_only=true",
		"memq://",
		"tcpq://localhost:7700",
		"mpudpm://239.255.76.67:7667",
		"file:///tmp/x.lcm?mode=w",
	};
	static const char *const bad[][2] = {
		{ "bogus://x", "no LCM provider" },
		{ "udp://239.255.76.67:7667", "no LCM provider" },
		{ "localhost", "not an LCM URL" },
		{ "udpm://10.0.0.1:7667", "multicast group" },
		{ "udpm://240.0.0.1:7667", "multicast group" },
		{ "udpm://239.255.76.256:7667", "multicast group" },
		{ "udpm://239.255.76:7667", "multicast group" },
		{ "udpm://239.255.76.67", "multicast group" },
		{ "udpm://239.255.76.67:0", "port 1..65535" },
		{ "udpm://239.255.76.67:65536", "port 1..65535" },
		{ "udpm://239.255.76.67:76x", "port 1..65535" },
		{ "udpm://239.255.76.67:7667?ttl=256", "ttl=0..255" },
		{ "udpm://239.255.76.67:7667?ttl=", "ttl=0..255" },
		{ "udpm://239.255.76.67:7667?ttl", "ttl=0..255" },
		{ "udpm://239.255.76.67:7667?speed=1", "an option udpm does not take" },
		{ "udpm://239.255.76.67:7667?transmit_only=t", "an option udpm does not take" },
		{ "file://", "names no file" },
	};
	struct gyr_config c;
	struct gyr_config_error e;
	char text[512];

	(void)state;
	for (size_t i = 0; i < sizeof good / sizeof good[0]; i++) {
		snprintf(text, sizeof text, "[lcm]\nurl = %s\n", good[i]);
		if (load(text, &c, &e) != 0)
			fail_msg("refused %s: %s", good[i], e.reason);
	}
	assert_string_equal(c.lcm_url, "file:///tmp/x.lcm?mode=w");
	for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
		snprintf(text, sizeof text, "[lcm]\nurl = %s\n", bad[i][0]);
		expect_error(text, 2, bad[i][1]);
	}
}

static int load_warn(const char *text, struct gyr_config *c, struct gyr_config_error *e,
		     struct gyr_config_warnings *w)
{
	gyr_config_default(c);
	memset(e, 0, sizeof *e);
	if (gyr_config_parse(c, text, strlen(text), e))
		return -1;
	return gyr_config_finish_warn(c, NULL, e, w);
}

/* The freshness limits follow the rate unless given: the shipped file at
 * 200 Hz (it set stale_after_s = 0.0015, under a period there) stays
 * fresh; given in periods, or in seconds (which win); a given one that
 * contradicts the rate warns with its line. */
static void test_freshness_follows_rate(void **state)
{
	struct gyr_config c;
	struct gyr_config_error e;
	struct gyr_config_warnings w;
	static char buf[65536];
	size_t n = read_example(buf, sizeof buf);

	(void)state;
	gyr_config_default(&c);
	assert_int_equal(gyr_config_parse(&c, buf, n, &e), 0);
	assert_int_equal(gyr_config_set(&c, "loop", "rate_hz", "200", 0, &e), 0);
	assert_int_equal(gyr_config_finish_warn(&c, NULL, &e, &w), 0);
	assert_int_equal(w.n, 0);
	assert_close(c.loop.stale_after_s, 1.5 / 200.0);
	assert_close(c.loop.hold_max_s, 0.020);

	assert_int_equal(load_warn("[loop]\nrate_hz = 500\nstale_after_periods = 3\n", &c, &e,
				   &w),
			 0);
	assert_close(c.loop.stale_after_s, 6e-3);
	assert_int_equal(w.n, 0);
	/* 25 periods at 1 kHz: the hold rises to the stale time */
	assert_int_equal(load_warn("[loop]\nstale_after_periods = 25\n", &c, &e, &w), 0);
	assert_close(c.loop.hold_max_s, 0.025);

	/* the old file's line at 200 Hz: 0.3 periods */
	assert_int_equal(load_warn("[loop]\nrate_hz = 200\nstale_after_s = 0.0015\n", &c, &e, &w),
			 0);
	assert_int_equal(w.n, 1);
	assert_int_equal(w.w[0].line, 3);
	assert_non_null(strstr(w.w[0].reason, "0.3 periods at 200 Hz"));
	assert_int_equal(load_warn("[loop]\nstale_after_periods = 0.5\n", &c, &e, &w), 0);
	assert_int_equal(w.n, 1);
	assert_int_equal(w.w[0].line, 2);
	/* 1.5 ms of hold at 1 kHz: 1.5 periods */
	assert_int_equal(load_warn("[loop]\nstale_after_s = 0.001\nhold_max_s = 0.0015\n", &c, &e,
				   &w),
			 0);
	assert_int_equal(w.n, 1);
	assert_int_equal(w.w[0].line, 3);
	assert_non_null(strstr(w.w[0].reason, "1.5 periods"));
	/* no warning at two periods or more, and none without warn */
	assert_int_equal(load_warn("[loop]\nhold_max_s = 0.002\n", &c, &e, &w), 0);
	assert_int_equal(w.n, 0);

	/* seconds given: they override the periods */
	assert_int_equal(load_warn("[loop]\nstale_after_periods = 2\nstale_after_s = 0.004\n", &c,
				   &e, &w),
			 0);
	assert_close(c.loop.stale_after_s, 0.004);
	expect_error("[loop]\nstale_after_periods = 0\n", 2, "out of range");
	expect_error("[loop]\nstale_after_s = often\n", 2, "is not a number");
	/* auto after a number (an override): derived again */
	assert_int_equal(load_warn("[loop]\nstale_after_s = 0.004\n", &c, &e, &w), 0);
	assert_int_equal(gyr_config_set(&c, "loop", "stale_after_s", "auto", 0, &e), 0);
	assert_int_equal(gyr_config_finish_warn(&c, NULL, &e, &w), 0);
	assert_close(c.loop.stale_after_s, 1.5e-3);
}

/* The parser's less travelled paths: names of keys, signs and bases of
 * integers, numbers strtod would take but the file does not, sections
 * that only look like channels, blanks, comments against values, the
 * order of a duplicate id's lines, and URL details. */
static void test_value_edges(void **state)
{
	struct gyr_config c;
	struct gyr_config_error e;
	char text[600];

	(void)state;
	assert_string_equal(gyr_config_key_name(GYR_CK_T), "T");
	assert_string_equal(gyr_config_key_section(GYR_CK_T), "channel");
	assert_string_equal(gyr_config_key_section(GYR_CK_LCM_BATCH), "lcm");
	assert_string_equal(gyr_config_key_name(GYR_CK_COUNT), "?");
	assert_string_equal(gyr_config_key_section(GYR_CK_COUNT), "?");
	/* integers: a sign only where the key takes one; hex only for ids */
	expect_error("[lcm]\ndecimate = +5\n", 2, "is not an integer");
	assert_int_equal(load("[rt]\ncpu = +3\n", &c, &e), 0);
	assert_int_equal(c.rt_cpu, 3);
	assert_int_equal(load("[can]\nid_rate = 0X7fE\nid_accel = 0x7Fd\n", &c, &e), 0);
	assert_int_equal(c.loop.ids.rate, 0x7FE);
	assert_int_equal(c.loop.ids.accel, 0x7FD);
	expect_error("[can]\nid_rate = 0x\n", 2, "is not a CAN identifier");
	expect_error("[can]\nid_rate = 0x1z\n", 2, "is not a CAN identifier");
	expect_error("[lcm]\nslots = 99999999999999999999999\n", 2, "is not an integer");
	/* reals: overflow, a lone sign */
	expect_error("[loop]\nrate_hz = 1e999\n", 2, "is not a number");
	expect_error("[loop]\nrate_hz = -\n", 2, "is not a number");
	expect_error("[channel.0]\nchi = x2\n", 2, "chi: 'x2' is not a number");
	expect_error("[channel.0]\nchi = 2e6\n", 2, "out of range (0 < |chi| <= 1000000");
	/* sections that are not channels */
	expect_error("[channel.3]\n", 1, "unknown section");
	expect_error("[channel.0x]\n", 1, "unknown section");
	expect_error("[channelX]\n", 1, "unknown section");
	expect_error("[loop] rate_hz = 5\n", 1, "");
	assert_int_equal(load("[loop] ; a comment\nrate_hz\t=\t500\t# tabs\n", &c, &e), 0);
	assert_close(c.loop.rate_hz, 500.0);
	/* '#' without a blank before it is part of the value */
	assert_int_equal(load("[can]\ninterface = can#0\n", &c, &e), 0);
	assert_string_equal(c.iface, "can#0");
	assert_int_equal(load("[comp]\nmode = algorithmic\n", &c, &e), 0);
	assert_int_equal(c.loop.comp.mode, GYR_COMP_ALGORITHMIC);
	/* a duplicate id: the later line is the error, whichever key it is */
	expect_error("[can]\nid_sensor0 = 0x200\nid_sync = 0x200\n", 3,
		     "id_sync: 0x200 is also id_sensor0's identifier");
	expect_error("[can]\nid_sync = 0x200\nid_sensor0 = 0x200\n", 3,
		     "id_sensor0: 0x200 is also id_sync's identifier");
	/* URLs: too long, udpm details */
	snprintf(text, sizeof text, "[lcm]\nurl = udpm://239.255.76.67:7667?ttl=0%0300d\n", 0);
	expect_error(text, 2, "url: longer than 255 characters");
	expect_error("[lcm]\nurl = udpm://239.255.76.67:7667?recv_buf_size=0\n", 2,
		     "an option udpm does not take");
	expect_error("[lcm]\nurl = udpm://239.255.76.67:7667?transmit_only=maybe\n", 2,
		     "an option udpm does not take");
	assert_int_equal(load("[lcm]\nurl = udpm://239.1.2.3:7?transmit_only=false\n", &c, &e), 0);
	expect_error("[lcm]\nurl = udpm://239.1.2.3333:7667\n", 2, "multicast group");
	expect_error("[lcm]\nurl = udpm://239..1.2:7667\n", 2, "multicast group");
	expect_error("[lcm]\nurl = udpm://239.1.2.3:\n", 2, "multicast group");
	expect_error("[lcm]\nurl = file://?mode=r\n", 2, "names no file");
	expect_error("[can]\ninterface = can\x7f\n", 2, "control character");
}

/* A reload may change the design, the limits and the compensation, not
 * what is acquired once: the rate, the mode, the sync timeout, the
 * interface, FD, every identifier, the bit rates and transmit rates, [lcm]
 * and [rt] (docs/daemon.md, "Reload"). */
static void test_reload_restart_keys(void **state)
{
	static const enum gyr_config_key fixed[] = {
		GYR_CK_RATE_HZ, GYR_CK_MODE, GYR_CK_SYNC_TIMEOUT_S, GYR_CK_INTERFACE, GYR_CK_FD,
		GYR_CK_ID_SYNC, GYR_CK_ID_SENSOR0, GYR_CK_ID_SENSOR1, GYR_CK_ID_SENSOR2,
		GYR_CK_ID_SENSOR_FD, GYR_CK_ID_COMMAND, GYR_CK_ID_CORRECTION, GYR_CK_ID_COMMAND_FD,
		GYR_CK_ID_RATE, GYR_CK_ID_ACCEL, GYR_CK_ID_STATUS, GYR_CK_BITRATE,
		GYR_CK_DATA_BITRATE, GYR_CK_TX_CORRECTION_HZ, GYR_CK_TX_RATE_HZ,
		GYR_CK_TX_ACCEL_HZ, GYR_CK_TX_STATUS_HZ, GYR_CK_LCM_URL, GYR_CK_LCM_DECIMATE,
		GYR_CK_LCM_SPLIT, GYR_CK_LCM_SLOTS, GYR_CK_LCM_BATCH, GYR_CK_RT_PRIORITY,
		GYR_CK_RT_CPU, GYR_CK_RT_MLOCK, GYR_CK_LOG_DIR, GYR_CK_LOG_MAX_SIZE_MB,
		GYR_CK_LOG_MAX_AGE_S, GYR_CK_LOG_KEEP,
	};
	static const struct {
		const char *sec, *key, *value;
		enum gyr_config_key want;
	} cases[] = {
		{ "loop", "rate_hz", "500", GYR_CK_RATE_HZ },
		{ "loop", "mode", "sync", GYR_CK_MODE },
		{ "loop", "i_limit_A", "0.5", GYR_CK_COUNT },
		{ "loop", "hold_max_s", "0.05", GYR_CK_COUNT },
		{ "channel.1", "T", "0.05", GYR_CK_COUNT },
		{ "channel.2", "observer_form", "itae", GYR_CK_COUNT },
		{ "can", "interface", "vcan1", GYR_CK_INTERFACE },
		{ "can", "id_status", "0x333", GYR_CK_ID_STATUS },
		{ "can", "tx_rate_hz", "50", GYR_CK_TX_RATE_HZ },
		{ "can", "bitrate", "500000", GYR_CK_BITRATE },
		{ "lcm", "batch", "5", GYR_CK_LCM_BATCH },
		{ "lcm", "url", "none", GYR_CK_LCM_URL },
		{ "rt", "mlock", "true", GYR_CK_RT_MLOCK },
		{ "rt", "cpu", "1", GYR_CK_RT_CPU },
		{ "comp", "mode", "algorithmic", GYR_CK_COUNT },
	};
	struct gyr_config a, b;
	struct gyr_config_error e;
	unsigned n_fixed = 0;

	(void)state;
	for (unsigned k = 0; k < GYR_CK_COUNT; k++) {
		bool want = false;
		for (size_t i = 0; i < sizeof fixed / sizeof fixed[0]; i++)
			want = want || fixed[i] == (enum gyr_config_key)k;
		if (gyr_config_key_restart((enum gyr_config_key)k) != want)
			fail_msg("[%s] %s: restart flag %d, want %d",
				 gyr_config_key_section((enum gyr_config_key)k),
				 gyr_config_key_name((enum gyr_config_key)k), !want, want);
		n_fixed += want;
	}
	assert_int_equal(n_fixed, sizeof fixed / sizeof fixed[0]);
	assert_false(gyr_config_key_restart(GYR_CK_COUNT));

	gyr_config_default(&a);
	assert_int_equal(gyr_config_finish(&a, NULL, &e), 0);
	b = a;
	assert_int_equal(gyr_config_restart_key(&a, &b), GYR_CK_COUNT);
	for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
		gyr_config_default(&b);
		assert_int_equal(gyr_config_set(&b, cases[i].sec, cases[i].key, cases[i].value, 0, &e),
				 0);
		if (gyr_config_restart_key(&a, &b) != cases[i].want)
			fail_msg("%s.%s=%s: restart key %s, want %s", cases[i].sec, cases[i].key,
				 cases[i].value, gyr_config_key_name(gyr_config_restart_key(&a, &b)),
				 gyr_config_key_name(cases[i].want));
	}
	/* two changes: the first in table order is named */
	gyr_config_default(&b);
	assert_int_equal(gyr_config_set(&b, "rt", "priority", "10", 0, &e), 0);
	assert_int_equal(gyr_config_set(&b, "loop", "rate_hz", "500", 0, &e), 0);
	assert_int_equal(gyr_config_restart_key(&a, &b), GYR_CK_RATE_HZ);
	assert_string_equal(gyr_config_key_section(GYR_CK_RATE_HZ), "loop");
}

/* --set's text: split at the '=' and the last '.' before it, blanks around
 * each part dropped (as a file line's key and value). */
static void test_split_assignment(void **state)
{
	char sec[32], key[32], val[64];
	struct gyr_config_error e;

	(void)state;
	assert_int_equal(gyr_config_split_assignment("channel.0.T = 0.04", sec, sizeof sec, key,
						     sizeof key, val, sizeof val, &e),
			 0);
	assert_string_equal(sec, "channel.0");
	assert_string_equal(key, "T");
	assert_string_equal(val, "0.04");
	assert_int_equal(gyr_config_split_assignment(" lcm . url =udpm://a=b ", sec, sizeof sec, key,
						     sizeof key, val, sizeof val, &e),
			 0);
	assert_string_equal(sec, "lcm");
	assert_string_equal(key, "url");
	assert_string_equal(val, "udpm://a=b"); /* the first '=' splits */
	for (const char *const *s = (const char *const[]){ "loop.rate_hz", "rate_hz=1", ".k=1",
							  "loop.=1", "loop.k= ", NULL };
	     *s; s++)
		assert_int_equal(gyr_config_split_assignment(*s, sec, sizeof sec, key, sizeof key, val,
							     sizeof val, &e),
				 -1);
	assert_int_equal(gyr_config_split_assignment("loop.k=123456789", sec, sizeof sec, key,
						     sizeof key, val, 4, &e),
			 -1); /* does not fit */
}

/* An override (line 0) is numbered; a cross-check error it causes names it
 * (err.set), not the line of the file it collides with. */
static void test_override_blamed(void **state)
{
	static const char text[] = "[can]\nid_sensor1 = 0x101\nid_sensor2 = 0x102\n";
	static struct gyr_config c;
	struct gyr_config_error e;

	(void)state;
	gyr_config_default(&c);
	assert_int_equal(gyr_config_parse(&c, text, sizeof text - 1, &e), 0);
	/* blanks around section, key and value are ignored */
	assert_int_equal(gyr_config_set(&c, " loop ", " rate_hz ", " 500 ", 0, &e), 0);
	assert_true(fabs(c.loop.rate_hz - 500.0) < 1e-12);
	assert_int_equal(gyr_config_set(&c, "can", "id_sensor0", "0x101", 0, &e), 0);
	assert_int_equal(c.set_by[GYR_CK_RATE_HZ], 1);
	assert_int_equal(c.n_sets, 2);
	assert_int_equal(gyr_config_finish(&c, NULL, &e), -1);
	assert_int_equal(e.set, 2); /* the second override, not line 2 */
	assert_int_equal(e.line, 0);
	assert_non_null(strstr(e.reason, "id_sensor0: 0x101 is also id_sensor1"));
	/* the same collision within the file blames the later line */
	gyr_config_default(&c);
	static const char dup[] = "[can]\nid_sensor1 = 0x101\nid_sensor2 = 0x101\n";
	assert_int_equal(gyr_config_parse(&c, dup, sizeof dup - 1, &e), 0);
	assert_int_equal(gyr_config_finish(&c, NULL, &e), -1);
	assert_int_equal(e.set, 0);
	assert_int_equal(e.line, 3);
}

int main(void)
{
	const struct CMUnitTest tests[] = {
		cmocka_unit_test(test_reload_restart_keys),
		cmocka_unit_test(test_full_file),
		cmocka_unit_test(test_defaults),
		cmocka_unit_test(test_derived),
		cmocka_unit_test(test_timer_mode_delay),
		cmocka_unit_test(test_example_file),
		cmocka_unit_test(test_rt_cpu),
		cmocka_unit_test(test_stride_gain),
		cmocka_unit_test(test_overrides),
		cmocka_unit_test(test_log_section),
		cmocka_unit_test(test_syntax_errors),
		cmocka_unit_test(test_value_errors),
		cmocka_unit_test(test_cross_errors),
		cmocka_unit_test(test_hold_vs_derived_stale),
		cmocka_unit_test(test_comp_section),
		cmocka_unit_test(test_interface_names),
		cmocka_unit_test(test_lcm_urls),
		cmocka_unit_test(test_freshness_follows_rate),
		cmocka_unit_test(test_value_edges),
		cmocka_unit_test(test_bus_load),
		cmocka_unit_test(test_split_assignment),
		cmocka_unit_test(test_override_blamed),
	};
	return cmocka_run_group_tests(tests, NULL, NULL);
}
