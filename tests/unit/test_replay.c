/*
 * test_replay.c - gyrod --replay against the live loop, without a bus: a
 * loop is fed frames on a live clock's arbitrary nanoseconds (with silences,
 * bursts, rejected frames, a second sender and a divergence), its cycles are written to an
 * LCM log as gyrod writes them (gyr_telemetry, GYROD_CYCLE batches of 10),
 * and gyr_replay_run on that log must reproduce every estimate, command,
 * compensated rate and acceleration (compensation on, with its friction
 * window) bit for bit.  The log keeps ages in whole microseconds and the replay
 * knows nothing else of the live clock: the silences are placed where a
 * decision taken on nanoseconds, or an age logged wrongly, would differ.
 */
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

#include <lcm/eventlog.h>

#include "gyr_lcm.h"
#include "gyr_loop.h"
#include "gyr_replay.h"
#include "gyr_telemetry.h"
#include "lcmtypes/gyrod_cycle_batch_t.h"

#define MS 1000000ull
#define BATCH 10
#define T0_NS 5000000123ull           /* monotonic clock at tick 0 */
#define UTIME0 1796000000000000ll     /* CLOCK_REALTIME at tick 0, us */

/* A silence of one channel: no frames on ticks [from, to), and tick
 * last_tick's time set to exactly age_ns after the last frame (the tick
 * whose age sits on a limit). */
struct silence {
	unsigned ch, from, to, last_tick;
	uint64_t age_ns;
};

struct scenario {
	unsigned ticks;
	double hold_max_s;
	struct silence quiet;
	double stuck_after_s;          /* the frozen-sender rule (0: off) */
	unsigned frozen_from, frozen_to; /* channel 2 frozen on these ticks */
	enum gyr_comp_mode comp_mode;  /* rate compensation */
};

static struct gyr_loop lp;
static struct gyr_loop_output out;
static struct gyr_telemetry tm;
static gyrod_cycle_t cycles[BATCH];
static uint8_t buf[1 << 16];

static void rx_sensor(unsigned ch, double gamma, unsigned ctr, uint64_t now)
{
	struct gyr_can_sensor s = { .tr_current_A = 0.01 * ch, .gamma_rad = gamma,
				    .counter = (uint8_t)ctr };
	struct gyr_can_frame f;

	assert_true(gyr_can_encode_sensor(NULL, ch, &s, &f) >= 0);
	gyr_loop_rx(&lp, &f, now);
}

static void write_batch(lcm_eventlog_t *log, int n, int64_t utime)
{
	gyrod_cycle_batch_t b = { .utime = utime, .n = n, .cycle = cycles };
	lcm_eventlog_event_t ev;
	int size = gyrod_cycle_batch_t_encode(buf, 0, (int)sizeof buf, &b);

	assert_true(size > 0);
	memset(&ev, 0, sizeof ev);
	ev.timestamp = utime;
	ev.channel = (char *)GYR_LCM_CH_CYCLE;
	ev.channellen = (int32_t)strlen(GYR_LCM_CH_CYCLE);
	ev.data = buf;
	ev.datalen = size;
	assert_int_equal(lcm_eventlog_write_event(log, &ev), 0);
}

/* Tick k's monotonic time: nominal plus sub-microsecond jitter, and now and
 * then a late wake-up; the silence's last tick exactly on its age. */
static uint64_t tick_time(const struct silence *q, unsigned k, uint64_t last_rx)
{
	if (k == q->last_tick)
		return last_rx + q->age_ns;
	return T0_NS + (uint64_t)k * MS + (uint64_t)((k * 7919u) % 1000u) +
	       (k % 97u == 0 ? 300000u : 0u);
}

/* Run the live loop over the scenario, log it, replay the log. */
static void live_then_replay(const struct scenario *sc, struct gyr_replay_report *rep,
			     struct gyr_loop_counters *live)
{
	struct gyr_loop_config cfg;
	char path[] = "/tmp/test_replay_XXXXXX", out_path[64], why[256];
	lcm_eventlog_event_t *ev;
	int n_out = 0;
	const struct silence *q = &sc->quiet;
	uint64_t last_rx[3] = { 0 };
	lcm_eventlog_t *log;
	int fd = mkstemp(path), n = 0;

	assert_true(fd >= 0);
	close(fd);
	gyr_loop_config_default(&cfg);
	cfg.hold_max_s = sc->hold_max_s;
	cfg.stuck_after_s = sc->stuck_after_s;
	/* the rates too: compensation on, with its stateful friction window */
	cfg.comp.mode = sc->comp_mode;
	cfg.comp.friction_mode = GYR_COMP_FRICTION_STARTUP;
	assert_int_equal(gyr_loop_init(&lp, &cfg, why, sizeof why), GYR_OK);
	log = lcm_eventlog_create(path, "w");
	assert_non_null(log);
	for (unsigned k = 0; k < sc->ticks; k++) {
		uint64_t now = tick_time(q, k, last_rx[q->ch]);
		int64_t utime = UTIME0 + (int64_t)((now - T0_NS) / 1000u);

		for (unsigned j = 0; j < 3; j++) {
			double g = 0.004 * sin(2.0 * M_PI * 5.0 * k * 1e-3 + j);

			if (j == q->ch && k >= q->from && k < q->to)
				continue;
			if (j == 2 && k % 50 == 6)
				continue; /* late: it comes with the next one */
			if (j == 1 && k >= 600)
				g += 0.1; /* a jump past innovation_max_rad: divergence */
			if (j == 2 && k >= sc->frozen_from && k < sc->frozen_to)
				g = 0.003; /* frozen, counter still counting; its
					    * bursts put another value first */
			if (j == 2 && k % 50 == 7) /* a burst: the late frame first */
				rx_sensor(j, g * 0.5, k - 1u, now);
			if (j == 0 && k % 71 == 3) /* a repeated counter, rejected */
				rx_sensor(j, g, k - 1u, now);
			if (j == 0 && k % 89 == 11) {
				/* a second sender on the id: a frame of its own (a
				 * value the rotor could reach, so it passes the gates),
				 * then the last tick's counter again, taken (a jump
				 * from the other's) and used: the log then holds two
				 * used samples in a row with one counter */
				rx_sensor(j, g + 1e-4, k + 100u, now);
				rx_sensor(j, g, k - 1u, now);
				last_rx[j] = now;
				continue;
			}
			if (j == 1 && k % 83 == 5) /* out of range, rejected */
				rx_sensor(j, 1.0, k, now);
			else
				rx_sensor(j, g, k, now);
			last_rx[j] = now;
		}
		gyr_loop_step(&lp, now, &out);
		/* as gyrod's publish_cycle: the cycle's messages, then a batch */
		gyr_telemetry_fill_cycle(&tm, &out, utime);
		tm.timing.utime = utime;
		tm.timing.tick = (int64_t)out.tick;
		gyr_telemetry_fill_aggregate(&tm);
		cycles[n++] = tm.cycle;
		if (n == BATCH || k + 1 == sc->ticks) {
			write_batch(log, n, utime);
			n = 0;
		}
	}
	lcm_eventlog_destroy(log);
	*live = lp.n;
	assert_true(strlen(path) + 5 < sizeof out_path);
	snprintf(out_path, sizeof out_path, "%s.out", path);
	assert_int_equal(gyr_replay_run(path, out_path, &cfg, rep, why, sizeof why), 0);
	/* the replay's own log: GYROD_RAW, _OBSERVER, _COMMAND and _RATE a tick */
	log = lcm_eventlog_create(out_path, "r");
	assert_non_null(log);
	while ((ev = lcm_eventlog_read_next_event(log)) != NULL) {
		n_out++;
		lcm_eventlog_free_event(ev);
	}
	lcm_eventlog_destroy(log);
	assert_int_equal(n_out, 4 * (int)sc->ticks);
	unlink(out_path);
	unlink(path);
}

static void assert_exact(const struct scenario *sc, const struct gyr_replay_report *rep)
{
	assert_int_equal((int)rep->raw_events, (int)sc->ticks);
	assert_int_equal((int)rep->compared, (int)sc->ticks);
	assert_int_equal((int)rep->resyncs, 0);
	assert_int_equal((int)rep->gap_ticks, 0);
	assert_int_equal((int)rep->undecodable, 0);
	/* bit for bit: the same decisions and the same arithmetic */
	assert_true(rep->max_diff_gamma <= 0.0);
	assert_true(rep->max_diff_gammadot <= 0.0);
	assert_true(rep->max_diff_x3 <= 0.0);
	assert_true(rep->max_diff_current <= 0.0);
	assert_true(rep->max_diff_rate <= 0.0);
	assert_true(rep->max_diff_accel <= 0.0);
	assert_int_equal((int)rep->first_diff_tick, -1);
}

static void assert_faults_happened(const struct gyr_loop_counters *n)
{
	assert_true(n->rx_seq_repeat > 0);
	assert_true(n->dec.rx_bad_value > 0);
	assert_true(n->rx_superseded > 0);
	assert_true(n->observer_divergences[1] > 0);
}

/* Default hold (20 ms): channel 0's last frame at tick 199, silent until
 * tick 230, and tick 219 at 20 ms + 500 ns after that frame: logged as
 * 20000 us, within the hold.  So 20 ticks predicted (200..219), 10 at zero
 * current (220..229), one restart at 230.  And the frozen-sender rule on
 * (20 ms): channel 2 frozen on ticks 300..419, with bursts at 307, 357
 * and 407 whose first frame the log does not hold. */
static void test_replay_exact_across_the_hold_limit(void **state)
{
	const struct scenario sc = { 1000, 0.020, { 0, 200, 230, 219, 20 * MS + 500 },
				     0.020, 300, 420, GYR_COMP_ALGORITHMIC };
	struct gyr_replay_report rep;
	struct gyr_loop_counters n;

	(void)state;
	live_then_replay(&sc, &rep, &n);
	assert_int_equal((int)n.stale_ticks[0], 20);
	assert_int_equal((int)n.dead_ticks[0], 10);
	assert_int_equal((int)n.observer_restarts[0], 1);
	assert_true(n.rx_stuck > 0);
	assert_true(n.dead_ticks[2] > 0 && n.observer_restarts[2] == 1);
	assert_faults_happened(&n);
	assert_exact(&sc, &rep);
}

/* A long hold (5 s): channel 2 silent for 3 s (ticks 1000..3999), predicted
 * throughout; the logged age passes 2 s (2e9 ns, 2e6 us) on the way. */
static void test_replay_exact_over_a_long_hold(void **state)
{
	const struct scenario sc = { 4500, 5.0, { 2, 1000, 4000, 3999, 3000 * MS + 700 }, 0.0, 0, 0,
				     GYR_COMP_CIRCUIT };
	struct gyr_replay_report rep;
	struct gyr_loop_counters n;

	(void)state;
	live_then_replay(&sc, &rep, &n);
	/* 3000 silent ticks and the 30 late frames outside them */
	assert_int_equal((int)n.stale_ticks[2], 3030);
	assert_int_equal((int)n.dead_ticks[2], 0);
	assert_faults_happened(&n);
	assert_exact(&sc, &rep);
}

/* ---- logs the replay must refuse or flag ----------------------------------- */

enum { WITH_CYCLE = 1, WITH_RAW = 2 };

/* A plain log of `ticks` ticks at 1 kHz (every sample on time), as gyrod
 * writes it: GYROD_CYCLE batches (nominal period nominal_ns; gyrod writes
 * its own) and/or a GYROD_RAW message a tick; plus one GYROD_HEALTH. */
static void write_plain_log(const char *path, unsigned ticks, int what, int64_t nominal_ns)
{
	struct gyr_loop_config cfg;
	lcm_eventlog_t *log;
	lcm_eventlog_event_t ev;
	char why[256];
	int n = 0;

	gyr_loop_config_default(&cfg);
	assert_int_equal(gyr_loop_init(&lp, &cfg, why, sizeof why), GYR_OK);
	log = lcm_eventlog_create(path, "w");
	assert_non_null(log);
	for (unsigned k = 0; k < ticks; k++) {
		uint64_t now = T0_NS + (uint64_t)k * MS;
		int64_t utime = UTIME0 + (int64_t)k * 1000;

		for (unsigned j = 0; j < 3; j++)
			rx_sensor(j, 0.004 * sin(2.0 * M_PI * 5.0 * k * 1e-3 + j), k, now);
		gyr_loop_step(&lp, now, &out);
		gyr_telemetry_fill_cycle(&tm, &out, utime);
		tm.timing.utime = utime;
		tm.timing.tick = (int64_t)out.tick;
		tm.timing.nominal_period_ns = nominal_ns;
		gyr_telemetry_fill_aggregate(&tm);
		if (what & WITH_RAW) {
			int size = gyr_lcm_encode(GYR_LCM_RAW, &tm.raw, buf, (int)sizeof buf);

			assert_true(size > 0);
			memset(&ev, 0, sizeof ev);
			ev.timestamp = utime;
			ev.channel = (char *)GYR_LCM_CH_RAW;
			ev.channellen = (int32_t)strlen(GYR_LCM_CH_RAW);
			ev.data = buf;
			ev.datalen = size;
			assert_int_equal(lcm_eventlog_write_event(log, &ev), 0);
		}
		cycles[n++] = tm.cycle;
		if ((what & WITH_CYCLE) && (n == BATCH || k + 1 == ticks))
			write_batch(log, n, utime);
		if (n == BATCH)
			n = 0;
	}
	memset(&ev, 0, sizeof ev);
	memset(buf, 0, 16);
	ev.channel = (char *)GYR_LCM_CH_HEALTH;
	ev.channellen = (int32_t)strlen(GYR_LCM_CH_HEALTH);
	ev.data = buf;
	ev.datalen = 16;
	assert_int_equal(lcm_eventlog_write_event(log, &ev), 0);
	lcm_eventlog_destroy(log);
}

static int replay_at(const char *path, double rate_hz, struct gyr_replay_report *rep,
		     char *why, size_t why_len)
{
	struct gyr_loop_config cfg;

	gyr_loop_config_default(&cfg);
	cfg.rate_hz = rate_hz;
	why[0] = '\0';
	return gyr_replay_run(path, NULL, &cfg, rep, why, why_len);
}

static void temp_path(char *path)
{
	int fd = mkstemp(path);

	assert_true(fd >= 0);
	close(fd);
}

/* The plain log replays exactly at its rate; at another rate it is refused,
 * by the nominal period gyrod logs, or without it by the ticks' times. */
static void test_replay_refuses_another_rate(void **state)
{
	char path[] = "/tmp/test_replay_rate_XXXXXX", why[256];
	struct gyr_replay_report rep;
	const char *keep = getenv("GYR_REPLAY_LOG");

	(void)state;
	temp_path(path);
	write_plain_log(path, 300, WITH_CYCLE, 1000000);
	assert_int_equal(replay_at(path, 1000.0, &rep, why, sizeof why), 0);
	assert_int_equal((int)rep.compared, 300);
	assert_true(rep.max_diff_x3 <= 0.0 && rep.max_diff_rate <= 0.0);
	assert_false(rep.raw_only);
	assert_true(fabs(rep.log_rate_hz - 1000.0) < 1e-9);
	assert_int_equal(replay_at(path, 500.0, &rep, why, sizeof why), -1);
	assert_non_null(strstr(why, "recorded at 1000 Hz (its nominal period)"));
	assert_non_null(strstr(why, "--rate 1000"));
	/* within 1 %: the same rate */
	assert_int_equal(replay_at(path, 1009.0, &rep, why, sizeof why), 0);
	assert_int_equal(replay_at(path, 1011.0, &rep, why, sizeof why), -1);
	/* tests/unit/test_outputs.py runs the programs on this log */
	if (keep) {
		FILE *a = fopen(path, "rb"), *b = fopen(keep, "wb");
		size_t n;

		assert_non_null(a);
		assert_non_null(b);
		while ((n = fread(buf, 1, sizeof buf, a)) > 0)
			assert_int_equal(fwrite(buf, 1, n, b), n);
		fclose(a);
		assert_int_equal(fclose(b), 0);
	}
	/* no nominal period: 300 ticks 1 ms apart */
	write_plain_log(path, 300, WITH_CYCLE, 0);
	assert_int_equal(replay_at(path, 2000.0, &rep, why, sizeof why), -1);
	assert_non_null(strstr(why, "recorded at 1000 Hz (its ticks' times)"));
	unlink(path);
}

/* Without GYROD_CYCLE: GYROD_RAW alone is replayed and flagged; a log with
 * neither is refused. */
static void test_replay_without_cycle(void **state)
{
	char path[] = "/tmp/test_replay_raw_XXXXXX", why[256];
	struct gyr_replay_report rep;

	(void)state;
	temp_path(path);
	write_plain_log(path, 200, WITH_RAW, 1000000);
	assert_int_equal(replay_at(path, 1000.0, &rep, why, sizeof why), 0);
	assert_true(rep.raw_only);
	assert_int_equal((int)rep.raw_events, 200);
	assert_int_equal((int)rep.compared, 0); /* no GYROD_OBSERVER, no rates */
	assert_int_equal(replay_at(path, 250.0, &rep, why, sizeof why), -1);
	assert_non_null(strstr(why, "its ticks' times"));
	write_plain_log(path, 200, 0, 1000000);
	assert_int_equal(replay_at(path, 1000.0, &rep, why, sizeof why), -1);
	assert_non_null(strstr(why, "neither GYROD_CYCLE nor GYROD_RAW"));
	unlink(path);
}

/* Overwrite n bytes at offset with c. */
static void spoil(const char *path, long offset, size_t n, int c)
{
	FILE *f = fopen(path, "r+b");

	assert_non_null(f);
	assert_int_equal(fseek(f, offset, SEEK_SET), 0);
	for (size_t i = 0; i < n; i++)
		assert_int_not_equal(fputc(c, f), EOF);
	assert_int_equal(fclose(f), 0);
}

static long file_size(const char *path)
{
	FILE *f = fopen(path, "rb");
	long n;

	assert_non_null(f);
	assert_int_equal(fseek(f, 0, SEEK_END), 0);
	n = ftell(f);
	fclose(f);
	return n;
}

/* Corrupted logs are refused with the first bad event named: bytes
 * overwritten inside a batch (values no loop writes), a channel name
 * garbled, an event's magic destroyed (the reader skips it: a gap in the
 * event numbers), a log cut in the middle of an event.  (An event [magic,
 * number, time, two lengths: 28 bytes, then the channel name].) */
static void test_replay_refuses_corrupted_logs(void **state)
{
	char path[] = "/tmp/test_replay_bad_XXXXXX", why[256];
	struct gyr_replay_report rep;
	long size;

	(void)state;
	temp_path(path);
	write_plain_log(path, 300, WITH_CYCLE, 1000000);
	size = file_size(path);
	/* inside the 16th of 30 batches (~5 kB each), more than a cycle's
	 * ~500 bytes: numbers become doubles near 1e303, ticks near 9e18 */
	spoil(path, size / 2 + 100, 600, 0x7e);
	assert_int_equal(replay_at(path, 1000.0, &rep, why, sizeof why), -1);
	assert_true(rep.corrupt > 0);
	assert_non_null(strstr(why, "corrupted"));
	assert_non_null(strstr(why, "event "));

	/* a channel name garbled, the payload intact */
	write_plain_log(path, 300, WITH_CYCLE, 1000000);
	spoil(path, 28, 1, 'X');
	assert_int_equal(replay_at(path, 1000.0, &rep, why, sizeof why), -1);
	assert_non_null(strstr(why, "event 0: a gyrod message on a garbled channel name"));

	write_plain_log(path, 300, WITH_CYCLE, 1000000);
	spoil(path, 0, 4, 0); /* the first event's magic */
	assert_int_equal(replay_at(path, 1000.0, &rep, why, sizeof why), -1);
	assert_non_null(strstr(why, "event 0: unreadable events skipped"));

	write_plain_log(path, 300, WITH_CYCLE, 1000000);
	assert_int_equal(truncate(path, file_size(path) - 30), 0);
	assert_int_equal(replay_at(path, 1000.0, &rep, why, sizeof why), -1);
	assert_non_null(strstr(why, "the rest of the log cannot be read"));
	unlink(path);
}

/* What each value check refuses, one field at a time on a good cycle. */
static void test_replay_implausible_values(void **state)
{
	char path[] = "/tmp/test_replay_val_XXXXXX", why[256];
	struct gyr_replay_report rep;
	lcm_eventlog_t *log;

	(void)state;
	temp_path(path);
	for (int c = 0; c < 10; c++) {
		static const char *const expect[] = {
			"gamma beyond the SENSOR range", "current beyond the SENSOR range",
			"counter outside -1..255",      "negative sample age",
			"fresh flag neither",           "channel flags beyond a byte",
			"disagree on the tick",         "an estimate beyond 1e9",
			"a current beyond the COMMAND", "a rate beyond 1e9",
		};
		write_plain_log(path, BATCH, WITH_CYCLE, 1000000);
		gyrod_cycle_t *y = &cycles[BATCH - 1];
		switch (c) {
		case 0: y->raw.gamma[1] = 0.9; break;
		case 1: y->raw.tr_current[2] = -2.5; break;
		case 2: y->raw.counter[0] = 256; break;
		case 3: y->raw.age_us[0] = -2; break;
		case 4: y->raw.fresh[0] = 2; break;
		case 5: y->raw.ch_flags[0] = 0x100; break;
		case 6: y->observer.tick = 3; break;
		case 7: y->observer.x3_est[0] = 5.5e303; break;
		case 8: y->observer.current[0] = 9.0; break;
		default: y->rate.accel[2] = -2e9; break;
		}
		/* the log rewritten: that one batch alone */
		log = lcm_eventlog_create(path, "w");
		assert_non_null(log);
		write_batch(log, BATCH, UTIME0);
		lcm_eventlog_destroy(log);
		assert_int_equal(replay_at(path, 1000.0, &rep, why, sizeof why), -1);
		assert_int_equal((int)rep.corrupt, 1);
		assert_int_equal((int)rep.raw_events, BATCH - 1);
		if (!strstr(why, expect[c]))
			fail_msg("case %d: '%s' lacks '%s'", c, why, expect[c]);
	}
	unlink(path);
}

int main(void)
{
	const struct CMUnitTest tests[] = {
		cmocka_unit_test(test_replay_exact_across_the_hold_limit),
		cmocka_unit_test(test_replay_exact_over_a_long_hold),
		cmocka_unit_test(test_replay_refuses_another_rate),
		cmocka_unit_test(test_replay_without_cycle),
		cmocka_unit_test(test_replay_refuses_corrupted_logs),
		cmocka_unit_test(test_replay_implausible_values),
	};
	return cmocka_run_group_tests(tests, NULL, NULL);
}
