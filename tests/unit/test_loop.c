/*
 * test_loop.c - the gyrod cycle without a bus: frames in, frames out.
 * The closed loop through the codec (plant -> SENSOR frames -> gyr_loop ->
 * COMMAND frames -> plant) must reproduce the offline sampled-data run of
 * gyr_sim_paper up to the codec's quantisation; faults must be counted and
 * answered with the documented behaviour.
 */
#include <math.h>
#include <setjmp.h>
#include <stdbool.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#include <cmocka.h>

#include "gyr_loop.h"
#include "gyr_plant.h"
#include "gyr_sched.h"
#include "gyr_sim.h"

#define MS 1000000ull

static struct gyr_loop lp;
static struct gyr_loop_output out;
static unsigned lp_periods_pending; /* strided_peak: periods since the last step */
static bool lp_stride_gain = true;  /* strided_peak: cfg.stride_gain */

/* The defaults, with STATUS on every tick: these tests read each tick's
 * STATUS frame (test_tx_schedule checks the default rates). */
static void config_status_every_tick(struct gyr_loop_config *cfg)
{
	gyr_loop_config_default(cfg);
	cfg->tx_hz[GYR_LOOP_TX_STATUS] = cfg->rate_hz;
}

static void init_loop(void)
{
	struct gyr_loop_config cfg;
	char why[200];

	config_status_every_tick(&cfg);
	assert_int_equal(gyr_loop_init(&lp, &cfg, why, sizeof why), GYR_OK);
}

/* Channel ch's SENSOR frame (current i, angle gamma) into the loop at now. */
static void send_sample(unsigned ch, double i, double gamma, uint8_t ctr, uint64_t now)
{
	struct gyr_can_sensor s = { .tr_current_A = i, .gamma_rad = gamma, .counter = ctr };
	struct gyr_can_frame f;

	assert_true(gyr_can_encode_sensor(NULL, ch, &s, &f) >= 0);
	assert_int_equal(gyr_loop_rx(&lp, &f, now), 0);
}

static void send_sensor(unsigned ch, double gamma, uint8_t ctr, uint64_t now)
{
	send_sample(ch, 0.0, gamma, ctr, now);
}

static double command_of(unsigned ch)
{
	struct gyr_can_msg m;

	for (unsigned i = 0; i < out.n_frames; i++) {
		if (gyr_can_decode(NULL, &out.frames[i], &m) == 0 && m.kind == GYR_CAN_COMMAND &&
		    ch < 3)
			return m.u.commands[ch].stator_current_A;
	}
	fail_msg("no command frame for channel %u", ch);
	return NAN;
}

static uint8_t status_flags(unsigned ch)
{
	struct gyr_can_msg m;

	for (unsigned i = 0; i < out.n_frames; i++)
		if (gyr_can_decode(NULL, &out.frames[i], &m) == 0 && m.kind == GYR_CAN_STATUS)
			return m.u.status.ch_flags[ch];
	fail_msg("no status frame");
	return 0;
}

/* Closed loop through the codec at 1 kHz against gyr_sim_paper --rate 1000.
 * Bound: gamma is carried with a 1e-7 rad LSB (error <= 5e-8 rad) and the
 * command with 1e-6 A (<= 5e-7 A, a torque of 5e-7 cN cm against M = 0.12);
 * propagated through the stable loop these stay below 1e-6 rad, i.e. 2.5e-4
 * of the 4.3e-3 rad peak. */
struct ref {
	double gamma[1001];
	size_t n;
};

static void ref_row(void *ctx, const struct gyr_sim_row *r)
{
	struct ref *ref = ctx;
	if (ref->n < 1001)
		ref->gamma[ref->n++] = r->gamma;
}

static void test_closed_loop_through_codec_matches_offline(void **state)
{
	static struct ref ref;
	struct gyr_sim_config sc;
	struct gyr_sim_summary sum;
	struct gyr_motor_params p = { GYR_MOTOR_PAPER_J, GYR_MOTOR_PAPER_N, GYR_MOTOR_PAPER_M,
				      GYR_MOTOR_PAPER_CHI };
	double x[3][2] = { { 0 } }, maxdiff = 0.0, peak = 0.0;

	(void)state;
	gyr_sim_config_default(&sc);
	sc.rate_hz = 1000.0;
	ref.n = 0;
	assert_int_equal(gyr_sim_paper(&sc, ref_row, &ref, &sum, NULL, 0), GYR_OK);
	assert_int_equal((int)ref.n, 1001);
	init_loop();
	for (unsigned k = 0; k <= 1000; k++) {
		uint64_t now = (uint64_t)k * MS;
		for (unsigned j = 0; j < 3; j++)
			send_sensor(j, x[j][0], (uint8_t)k, now);
		gyr_loop_step(&lp, now, &out);
		for (unsigned j = 0; j < 3; j++) {
			double d = fabs(x[j][0] - ref.gamma[k]);
			maxdiff = fmax(maxdiff, d);
			peak = fmax(peak, fabs(x[j][0]));
		}
		for (unsigned j = 0; j < 3; j++)
			gyr_plant_motor_step_rk4(&p, x[j], GYR_MOTOR_PAPER_STEP_M, command_of(j), 1e-3,
						 sc.substeps);
	}
	assert_true(peak > 4e-3);
	assert_true(maxdiff > 0.0);  /* quantisation is there ... */
	assert_true(maxdiff < 1e-6); /* ... and bounded */
	assert_int_equal((int)lp.n.rx_samples, 3 * 1001);
	assert_int_equal((int)lp.n.stale_ticks[0], 0);
	/* X3 = M/J = 4 on every motor, but the body is at rest (no gyro current):
	 * the default (fused) acceleration does not take the torque for an
	 * acceleration; the paper's X3 path is checked in test_comp */
	assert_true(fabs(out.accel[0]) < 1e-12 && fabs(out.accel[1]) < 1e-12 &&
		    fabs(out.accel[2]) < 1e-12);
}

static void test_stale_predict_then_zero_then_recover(void **state)
{
	uint64_t t = 0;
	unsigned k;

	(void)state;
	init_loop();
	for (k = 0; k < 50; k++, t += MS) {
		for (unsigned j = 0; j < 3; j++)
			send_sensor(j, 0.004, (uint8_t)k, t);
		gyr_loop_step(&lp, t, &out);
	}
	assert_int_equal(out.state, GYR_CAN_STATE_RUN);
	assert_true(fabs(command_of(0)) > 0.01);
	/* channel 0 goes silent: predicting for up to 20 ms */
	for (unsigned q = 0; q < 5; q++, t += MS) {
		for (unsigned j = 1; j < 3; j++)
			send_sensor(j, 0.004, (uint8_t)(k + q), t);
		gyr_loop_step(&lp, t, &out);
	}
	assert_true(status_flags(0) & GYR_CAN_CH_STALE);
	assert_false(status_flags(0) & GYR_CAN_CH_NO_DATA);
	assert_true(fabs(command_of(0)) > 0.0); /* still commanding from the model */
	assert_int_equal((int)lp.n.stale_ticks[0], 5);
	for (unsigned q = 0; q < 30; q++, t += MS)
		gyr_loop_step(&lp, t, &out);
	assert_true(status_flags(0) & GYR_CAN_CH_NO_DATA);
	assert_int_equal(out.state, GYR_CAN_STATE_DEGRADED);
	assert_false(fabs(command_of(0)) > 0.0); /* zero current */
	assert_true(lp.n.dead_ticks[0] > 0);
	/* data returns: the observer restarts and the channel recovers */
	send_sensor(0, 0.004, 200, t);
	send_sensor(1, 0.004, 201, t);
	send_sensor(2, 0.004, 202, t);
	gyr_loop_step(&lp, t, &out);
	assert_true(status_flags(0) & GYR_CAN_CH_OBS_RESET);
	assert_int_equal((int)lp.n.observer_restarts[0], 1);
	assert_int_equal(out.state, GYR_CAN_STATE_RUN);
}

/* The hold limit is judged on the age in whole microseconds, the figure
 * GYROD_RAW logs (age_us): 20 ms and 500 ns of silence is logged as 20000 us
 * and is still within hold_max_s = 20 ms, so a replay, which knows only the
 * logged microseconds, decides the same.  One microsecond more is past it. */
static void test_hold_judged_on_the_logged_age(void **state)
{
	uint64_t t0 = 7 * MS + 123; /* a live clock's arbitrary nanoseconds */

	(void)state;
	init_loop();
	assert_true(fabs(lp.cfg.hold_max_s - 0.020) < 1e-12);
	for (unsigned j = 0; j < 3; j++)
		send_sensor(j, 0.004, 1, t0);
	gyr_loop_step(&lp, t0, &out);
	assert_true(out.fresh[0]);
	assert_int_equal((int)out.age_us[0], 0);
	gyr_loop_step(&lp, t0 + 20 * MS + 500, &out);
	assert_int_equal((int)out.age_us[0], 20000);
	assert_true(status_flags(0) & GYR_CAN_CH_STALE);
	assert_false(status_flags(0) & GYR_CAN_CH_NO_DATA);
	assert_int_equal((int)lp.n.stale_ticks[0], 1);
	gyr_loop_step(&lp, t0 + 20 * MS + 1000, &out);
	assert_int_equal((int)out.age_us[0], 20001);
	assert_true(status_flags(0) & GYR_CAN_CH_NO_DATA);
	assert_int_equal((int)lp.n.dead_ticks[0], 1);
}

/* A frozen sender (stuck_after_s = 20 ms at 1 kHz): the 20th repeat of a
 * bit-identical sample and every one after it are rejected; the channel
 * predicts for hold_max_s (20 ms), then goes to zero current; a changed
 * value is taken again with an observer restart.  Off (the default), the
 * same repeats are all used. */
static void test_stuck_sender(void **state)
{
	uint64_t t = 0;
	unsigned k;

	(void)state;
	init_loop();
	lp.cfg.stuck_after_s = 0.020;
	for (k = 0; k < 30; k++, t += MS) { /* a changing signal */
		for (unsigned j = 0; j < 3; j++)
			send_sensor(j, 0.001 + 1e-5 * k, (uint8_t)k, t);
		gyr_loop_step(&lp, t, &out);
	}
	for (unsigned q = 0; q < 60; q++, k++, t += MS) { /* channel 0 freezes */
		send_sensor(0, 0.001 + 1e-5 * 29, (uint8_t)k, t);
		for (unsigned j = 1; j < 3; j++)
			send_sensor(j, 0.001 + 1e-5 * k, (uint8_t)k, t);
		gyr_loop_step(&lp, t, &out);
		if (q == 18) { /* 19 repeats: still used */
			assert_int_equal((int)lp.n.rx_stuck, 0);
			assert_false(status_flags(0) & GYR_CAN_CH_REJECTED);
		}
		if (q == 19) { /* the 20th: rejected, the model predicts */
			assert_int_equal((int)lp.n.rx_stuck, 1);
			assert_true(status_flags(0) & GYR_CAN_CH_REJECTED);
			assert_true(status_flags(0) & GYR_CAN_CH_STALE);
			assert_false(status_flags(0) & GYR_CAN_CH_NO_DATA);
		}
	}
	/* repeats 20..60 rejected (41); the hold runs from the 20th's arrival
	 * (a frozen sender's repeats do not refresh it): predicted while it is
	 * <= 20 ms old, freeze ticks 19..39 (21), zero current on 40..59 (20) */
	assert_int_equal((int)lp.n.rx_stuck, 41);
	assert_true(status_flags(0) & GYR_CAN_CH_NO_DATA);
	assert_false(fabs(command_of(0)) > 0.0);
	assert_int_equal((int)lp.n.stale_ticks[0], 21);
	assert_int_equal((int)lp.n.dead_ticks[0], 20);
	assert_int_equal((int)lp.n.stale_ticks[1], 0);
	/* the value moves again: taken, observer restarted */
	send_sensor(0, 0.002, (uint8_t)k, t);
	gyr_loop_step(&lp, t, &out);
	assert_true(status_flags(0) & GYR_CAN_CH_OBS_RESET);
	assert_int_equal((int)lp.n.observer_restarts[0], 1);
	assert_int_equal((int)lp.n.rx_stuck, 41);

	/* stuck, then the rule is switched off by a reload: the frozen value is
	 * used again at once (not left dead until it moves) */
	init_loop();
	lp.cfg.stuck_after_s = 0.020;
	t = 0;
	for (k = 0; k < 60; k++, t += MS) { /* frozen from the start: stuck at 20 */
		send_sensor(0, 0.001, (uint8_t)k, t);
		gyr_loop_step(&lp, t, &out);
	}
	assert_true(lp.ch[0].stuck);
	{
		struct gyr_loop_config cfg = lp.cfg;
		struct gyr_discrete d[GYR_LOOP_CHANNELS];
		cfg.stuck_after_s = 0.0;
		assert_int_equal(gyr_loop_prepare(&cfg, d, NULL, 0), GYR_OK);
		struct gyr_loop_strides st;

		assert_int_equal(gyr_loop_strides(&cfg, d, &st), GYR_OK);
		gyr_loop_swap_design(&lp, &cfg, d, &st);
	}
	uint64_t dead_before = lp.n.dead_ticks[0], stuck_before = lp.n.rx_stuck;
	for (unsigned q = 0; q < 10; q++, k++, t += MS) {
		send_sensor(0, 0.001, (uint8_t)k, t);
		gyr_loop_step(&lp, t, &out);
		assert_true(out.fresh[0]);
	}
	assert_int_equal((int)(lp.n.dead_ticks[0] - dead_before), 0);
	assert_int_equal((int)lp.n.observer_restarts[0], 1); /* it was dead: restarted */
	assert_int_equal((int)(lp.n.rx_stuck - stuck_before), 0);
	assert_false(status_flags(0) & GYR_CAN_CH_NO_DATA);

	/* off: the same freeze is used throughout */
	init_loop();
	t = 0;
	for (k = 0; k < 90; k++, t += MS) {
		send_sensor(0, k < 30 ? 0.001 + 1e-5 * k : 0.001 + 1e-5 * 29, (uint8_t)k, t);
		gyr_loop_step(&lp, t, &out);
	}
	assert_int_equal((int)lp.n.rx_stuck, 0);
	assert_int_equal((int)lp.n.stale_ticks[0], 0);
}

/* A diverged observer (here: its state corrupted).  A sample beyond the
 * innovation gate is never used nor restarted from: it is gated (counted,
 * flagged REJECTED) and the channel predicts.  Eight in a row that count by
 * one and agree are real data: the observer restarts from the eighth,
 * x = [gamma, 0, 0], counted and flagged.  A non-finite state restarts at
 * once.  Two samples in one cycle: the newest used, one superseded. */
static void test_divergence_and_superseded(void **state)
{
	uint64_t t = 0;

	(void)state;
	init_loop();
	for (unsigned k = 0; k < 300; k++, t += MS) { /* settled: 5 T = 250 samples */
		for (unsigned j = 0; j < 3; j++)
			send_sensor(j, 0.003, (uint8_t)k, t);
		gyr_loop_step(&lp, t, &out);
	}
	assert_int_equal((int)lp.n.observer_divergences[0], 0);
	lp.ch[0].obs.x[0] = 0.3; /* innovation 0.297 > 0.05 */
	lp.ch[0].obs.x[1] = 0.0;
	lp.ch[1].obs.x[2] = (double)NAN;
	for (unsigned q = 0; q < GYR_LOOP_GATE_RESTART; q++, t += MS) {
		double x1_before = lp.ch[0].obs.x[0];

		for (unsigned j = 0; j < 3; j++)
			send_sensor(j, 0.003, (uint8_t)(300 + q), t);
		gyr_loop_step(&lp, t, &out);
		if (q == 0) {
			/* the non-finite state restarts at once, from the sample */
			assert_int_equal((int)lp.n.observer_divergences[1], 1);
			assert_true(status_flags(1) & GYR_CAN_CH_OBS_RESET);
			assert_true(isfinite(lp.ch[1].obs.x[2]));
		}
		if (q + 1 < GYR_LOOP_GATE_RESTART) {
			/* gated: not used, the model predicted from x1 = ~0.3 */
			assert_int_equal((int)lp.n.rx_gated, (int)q + 1);
			assert_int_equal((int)lp.n.observer_divergences[0], 0);
			assert_false(out.fresh[0]);
			assert_true(status_flags(0) & GYR_CAN_CH_REJECTED);
			assert_true(status_flags(0) & GYR_CAN_CH_STALE);
			assert_true(fabs(out.obs[0].x[0] - x1_before) < 1e-12);
		}
	}
	/* the eighth: restarted from [gamma, 0, 0]: the command is p1 gamma,
	 * the innovation 0 */
	assert_int_equal((int)lp.n.observer_divergences[0], 1);
	assert_int_equal((int)lp.n.observer_divergences[2], 0);
	assert_int_equal((int)lp.n.rx_gated, GYR_LOOP_GATE_RESTART - 1);
	assert_true(status_flags(0) & GYR_CAN_CH_OBS_RESET);
	assert_false(status_flags(2) & GYR_CAN_CH_OBS_RESET);
	assert_true(out.fresh[0]);
	assert_true(fabs(out.obs[0].innovation) < 1e-12);
	assert_true(fabs(command_of(0) - lp.ch[0].obs.d.p1 * 0.003) < 1e-6);
	t += MS;
	/* a first sample far from the zero start is not a divergence, nor is
	 * the first after a restart from zero */
	{
		struct gyr_loop keep = lp;
		uint64_t t2 = 0;
		init_loop();
		for (unsigned k = 0; k < 300; k++, t2 += MS) {
			send_sensor(0, 0.08, (uint8_t)k, t2);
			gyr_loop_step(&lp, t2, &out);
		}
		assert_int_equal((int)lp.n.observer_divergences[0], 0);
		for (unsigned q = 0; q < 40; q++, t2 += MS) /* silent: dead */
			gyr_loop_step(&lp, t2, &out);
		for (unsigned q = 0; q < 100; q++, t2 += MS) {
			send_sensor(0, 0.08, (uint8_t)(q + 44), t2);
			gyr_loop_step(&lp, t2, &out);
		}
		assert_int_equal((int)lp.n.observer_restarts[0], 1);
		assert_int_equal((int)lp.n.observer_divergences[0], 0);
		lp = keep;
	}
	/* two frames of channel 2 in one cycle */
	send_sensor(2, 0.0031, (uint8_t)(300 + GYR_LOOP_GATE_RESTART), t);
	send_sensor(2, 0.0032, (uint8_t)(301 + GYR_LOOP_GATE_RESTART), t);
	gyr_loop_step(&lp, t, &out);
	assert_int_equal((int)lp.n.rx_superseded, 1);
	assert_true(fabs(out.gamma_meas[2] - 0.0032) < 1e-9);
}

static void test_rejections_are_counted(void **state)
{
	struct gyr_can_frame f;
	struct gyr_can_sensor s = { 0.01, 0.001, 7 };

	(void)state;
	init_loop();
	send_sensor(0, 0.001, 7, 0);
	/* same counter again: rejected */
	assert_true(gyr_can_encode_sensor(NULL, 0, &s, &f) >= 0);
	assert_int_equal(gyr_loop_rx(&lp, &f, 0), 0);
	assert_int_equal((int)lp.n.rx_seq_repeat, 1);
	/* a jump: counted, used */
	s.counter = 20;
	s.gamma_rad = 0.002;
	gyr_can_encode_sensor(NULL, 0, &s, &f);
	gyr_loop_rx(&lp, &f, 0);
	assert_int_equal((int)lp.n.rx_seq_jump, 1);
	assert_true(fabs(lp.ch[0].rx_gamma_rad - 0.002) < 1e-9); /* waiting */
	/* wrong length */
	f.len = 7;
	assert_int_equal(gyr_loop_rx(&lp, &f, 0), GYR_CAN_EBAD_LEN);
	assert_int_equal((int)lp.n.dec.rx_bad_len, 1);
	/* unknown id */
	f.id = 0x555;
	f.len = 8;
	assert_int_equal(gyr_loop_rx(&lp, &f, 0), GYR_CAN_EUNKNOWN_ID);
	assert_int_equal((int)lp.n.dec.rx_unknown_id, 1);
	/* implausible gamma (codec range 0.84 rad, plausibility 0.5 rad) */
	s.counter = 21;
	s.gamma_rad = 0.7;
	gyr_can_encode_sensor(NULL, 0, &s, &f);
	gyr_loop_rx(&lp, &f, 0);
	assert_int_equal((int)lp.n.dec.rx_bad_value, 1);
	assert_true(fabs(lp.ch[0].rx_gamma_rad - 0.002) < 1e-9); /* not taken */
	gyr_loop_step(&lp, 0, &out);
	assert_true(status_flags(0) & GYR_CAN_CH_REJECTED);
	assert_int_equal((int)lp.n.dec.rx_frames, 6);
}

static void test_saturation_flagged(void **state)
{
	(void)state;
	init_loop();
	for (unsigned k = 0; k < 20; k++) {
		for (unsigned j = 0; j < 3; j++)
			send_sensor(j, 0.3, (uint8_t)k, k * MS);
		gyr_loop_step(&lp, k * MS, &out);
	}
	assert_true(fabs(fabs(command_of(1)) - 1.0) < 1e-6); /* the 1 A default limit */
	assert_true(status_flags(1) & GYR_CAN_CH_SATURATED);
	assert_true(lp.n.saturated_ticks[1] > 0);
}

/* The cycle pinned to a CPU: the other threads get the allowed CPUs but
 * that one, and stay where they are when it is the only one. */
static void test_sched_cpus_but(void **state)
{
	cpu_set_t all, rest;

	(void)state;
	CPU_ZERO(&all);
	CPU_SET(0, &all);
	CPU_SET(1, &all);
	CPU_SET(3, &all);
	assert_int_equal(gyr_sched_cpus_but(&all, 1, &rest), 2);
	assert_true(CPU_ISSET(0, &rest) && !CPU_ISSET(1, &rest) && CPU_ISSET(3, &rest));
	/* a CPU not allowed, or none: the allowed set whole */
	assert_int_equal(gyr_sched_cpus_but(&all, 2, &rest), 3);
	assert_true(CPU_EQUAL(&rest, &all));
	assert_int_equal(gyr_sched_cpus_but(&all, -1, &rest), 3);
	assert_int_equal(gyr_sched_cpus_but(&all, CPU_SETSIZE + 5, &rest), 3);
	/* auto: the highest allowed CPU when two or more are allowed */
	assert_int_equal(gyr_sched_pick_cpu(&all, -2), 3);
	assert_int_equal(gyr_sched_pick_cpu(&all, -1), -1);
	assert_int_equal(gyr_sched_pick_cpu(&all, 0), 0);
	/* the cycle's CPU the only one: nothing left; auto pins nothing */
	CPU_ZERO(&all);
	CPU_SET(2, &all);
	assert_int_equal(gyr_sched_cpus_but(&all, 2, &rest), 0);
	assert_int_equal(gyr_sched_pick_cpu(&all, -2), -1);
}

static void test_schedule_skips_never_bursts(void **state)
{
	struct gyr_sched s;
	struct gyr_hist *h = test_malloc(sizeof *h);

	(void)state;
	gyr_sched_start(&s, 1000, 0); /* next = 1000 */
	assert_int_equal((int)gyr_sched_before_sleep(&s, 500), 0);
	assert_int_equal((int)gyr_sched_after_wake(&s, 1003), 3); /* 3 ns late; next 2000 */
	/* the work ran until 4500: deadlines 2000, 3000, 4000 are gone */
	assert_int_equal((int)gyr_sched_before_sleep(&s, 4500), 3);
	assert_int_equal((int)s.next_ns, 5000);
	assert_int_equal((int)s.overruns, 1);
	assert_int_equal((int)s.skipped, 3);

	gyr_hist_reset(h);
	for (int i = 1; i <= 1000; i++)
		gyr_hist_add(h, i * 1000 - 500); /* 0.5 us .. 999.5 us */
	assert_int_equal((int)gyr_hist_quantile_ns(h, 0.5), 500000);
	assert_int_equal((int)gyr_hist_quantile_ns(h, 0.99), 990000);
	assert_int_equal((int)gyr_hist_quantile_ns(h, 1.0), 999500);
	test_free(h);
}

/* ---- compensation in the cycle (gyr_comp through gyr_loop) ---- */

/* The whole block in closed loop through the codec at 1 kHz, 5 substeps,
 * no noise: plant -> SENSOR frames -> gyr_loop -> COMMAND frames -> plant.
 * Per tick, the worst |published rate - true rate| per axis over t >= from,
 * and the same for the uncorrected rate. */
struct block_run {
	double err[3], err_raw[3];
	double icorr_frame_diff; /* |COMMAND.correction_current - out.correction| */
	double max_icorr;
};

/* CORRECTION's rate in run_block (0: the default) */
static double block_tx_correction_hz;

static void run_block(const struct gyr_plant_params *p, const struct gyr_profile *prof,
		      const struct gyr_comp_config *comp, double duration, double from,
		      struct block_run *r)
{
	struct gyr_loop_config cfg;
	struct gyr_plant_state st;
	struct gyr_plant_input in = { { 0 }, { 0 } };
	char why[200];
	unsigned n = (unsigned)lround(duration * 1000.0);

	memset(r, 0, sizeof *r);
	config_status_every_tick(&cfg);
	cfg.comp = *comp;
	if (block_tx_correction_hz > 0.0)
		cfg.tx_hz[GYR_LOOP_TX_CORRECTION] = block_tx_correction_hz;
	assert_int_equal(gyr_loop_init(&lp, &cfg, why, sizeof why), GYR_OK);
	assert_int_equal(gyr_plant_state_init(&st, 0.0), GYR_PLANT_OK);
	for (unsigned k = 0; k <= n; k++) {
		uint64_t now = (uint64_t)k * MS;
		struct gyr_plant_meas m;
		struct gyr_plant_truth tr;

		st.t = (double)k * 1e-3;
		assert_int_equal(gyr_plant_measure(p, &st, NULL, NULL, &m), GYR_PLANT_OK);
		assert_int_equal(gyr_plant_truth(p, &st, prof, &tr), GYR_PLANT_OK);
		for (unsigned j = 0; j < 3; j++)
			send_sample(j, m.i[j], m.gamma[j], (uint8_t)k, now);
		gyr_loop_step(&lp, now, &out);
		for (unsigned i = 0; i < out.n_frames; i++) {
			struct gyr_can_msg msg;

			if (gyr_can_decode(NULL, &out.frames[i], &msg) == 0)
				gyr_can_msg_currents(&msg, in.I_ctl, in.i_corr);
		}
		/* the held correction (CORRECTION at its rate) is what the loop
		 * says it applies */
		for (unsigned j = 0; j < 3; j++) {
			r->icorr_frame_diff =
				fmax(r->icorr_frame_diff, fabs(in.i_corr[j] - out.correction[j]));
			r->max_icorr = fmax(r->max_icorr, fabs(in.i_corr[j]));
		}
		if (st.t >= from)
			for (unsigned a = 0; a < 3; a++) {
				r->err[a] = fmax(r->err[a], fabs(out.rate[a] - tr.w[a]));
				r->err_raw[a] = fmax(r->err_raw[a],
						     fabs(out.rate_uncorrected[a] - tr.w[a]));
			}
		assert_int_equal(gyr_plant_step(p, &st, &in, prof, 1e-3, 5), GYR_PLANT_OK);
	}
}

/* L1 norm of the impulse response of (s^2 + a2 s + a1)/(s^3 + a2 s^2 + a1 s + a0),
 * computed here by RK4 of its controllable canonical form (x(0+) = [0 0 1],
 * y = a1 x1 + a2 x2 + x3) over 2 s at 1e-5 s. */
static double l1_norm_lag(double a2, double a1, double a0)
{
	double x[3] = { 0.0, 0.0, 1.0 }, dt = 1e-5, sum = 0.0;

	for (unsigned k = 0; k < 200000; k++) {
		double k1[3], k2[3], k3[3], k4[3], y[3];
#define F(o, v) (o[0] = v[1], o[1] = v[2], o[2] = -a0 * v[0] - a1 * v[1] - a2 * v[2])
		F(k1, x);
		for (unsigned i = 0; i < 3; i++)
			y[i] = x[i] + 0.5 * dt * k1[i];
		F(k2, y);
		for (unsigned i = 0; i < 3; i++)
			y[i] = x[i] + 0.5 * dt * k2[i];
		F(k3, y);
		for (unsigned i = 0; i < 3; i++)
			y[i] = x[i] + dt * k3[i];
		F(k4, y);
#undef F
		sum += fabs(a1 * x[0] + a2 * x[1] + x[2]) * dt;
		for (unsigned i = 0; i < 3; i++)
			x[i] += dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
	}
	return sum;
}

/* A pure, slow angular acceleration about eta (raised-cosine rate change
 * of 1 rad/s over 2 s), matched model, no friction.  Gyro 0 (input xi,
 * output eta) sees e_out = J_O w'_eta / H_nom, up to J_O/H_nom * pi/4 =
 * 3.1e-4 rad/s.  Motor 2 spins about eta; its X3 estimates w'_eta through
 * the observer's a0/P(s), P = s^3 + a2 s^2 + a1 s + a0 (the paper's form:
 * 4/T, 8/T^2, 8/T^3), so the estimate's error is (1 - a0/P) w' =
 * [(s^2 + a2 s + a1)/P] w'': at most ||impulse response||_1 max|w''|, plus
 * the sampled loop's delay (the estimate at t_k uses gamma up to t_k-1 and
 * a held current: 2h max|w''|).  max|w''| = pi^2/8 (1 rad/s over 2 s). */
/* The default plant and the step above; returns the bound, *l1 its L1 norm. */
static double e_out_step(struct gyr_plant_params *p, struct gyr_profile *prof, double *l1)
{
	double T = 0.05, h = 1e-3, ddw = 3.141592653589793 * 3.141592653589793 / 8.0;

	*l1 = l1_norm_lag(4.0 / T, 8.0 / (T * T), 8.0 / (T * T * T));
	assert_int_equal(gyr_plant_params_default(p), GYR_PLANT_OK);
	assert_int_equal(gyr_profile_init(prof, NULL), GYR_PLANT_OK);
	assert_int_equal(gyr_profile_add_step(prof, 1, 1.0, 0.5, 2.0), GYR_PLANT_OK);
	return GYR_PLANT_DEFAULT_J_O / GYR_PLANT_DEFAULT_H * (*l1 + 2.0 * h) * ddw;
}

static void test_comp_removes_output_axis_term(void **state)
{
	struct gyr_plant_params p;
	struct gyr_profile prof;
	struct gyr_comp_config comp;
	struct block_run r;
	double l1, bound = e_out_step(&p, &prof, &l1);

	(void)state;
	gyr_comp_config_default(&comp);
	comp.mode = GYR_COMP_ALGORITHMIC;
	run_block(&p, &prof, &comp, 3.0, 0.3, &r);
	print_message("      e_out: uncorrected %.3e, compensated %.3e, bound %.3e rad/s "
		      "(L1 %.4f s)\n", r.err_raw[0], r.err[0], bound, l1);
	assert_true(r.err_raw[0] > 0.9 * GYR_PLANT_DEFAULT_J_O / GYR_PLANT_DEFAULT_H *
					  3.141592653589793 / 4.0);
	assert_true(r.err[0] < bound);
	/* the measured axis itself and the others stay exact to the codec */
	assert_true(r.err[1] < 2e-5 && r.err[2] < 2e-5);
	assert_int_equal((int)lp.n.icorr_clamped, 0);
}

/* The circuit path with CORRECTION at its default 100 Hz (held 10 periods)
 * against CORRECTION every period, through test_comp_e_out_step's step
 * (w_eta 0 -> 1 rad/s over 0.5 s from t = 1 s): the error torque the held
 * value leaves, k_d (wanted - held), is known to the loop and taken out of
 * the published rate, so both runs stay within test_comp_e_out_step's
 * bound on the measured axis, and the other axes exact to the codec as
 * there.  (Without that the held run's error on axis 0, 3.1e-5 rad/s,
 * exceeds the bound.) */
static void test_comp_circuit_held_correction(void **state)
{
	struct gyr_plant_params p;
	struct gyr_profile prof;
	struct gyr_comp_config comp;
	struct block_run every, held;
	double l1, bound = e_out_step(&p, &prof, &l1);

	(void)state;
	gyr_comp_config_default(&comp);
	comp.mode = GYR_COMP_CIRCUIT;
	block_tx_correction_hz = 1000.0;
	run_block(&p, &prof, &comp, 3.0, 0.3, &every);
	block_tx_correction_hz = 0.0;
	run_block(&p, &prof, &comp, 3.0, 0.3, &held);
	print_message("      circuit e_out: every period %.3e, held 10 periods %.3e, bound %.3e "
		      "rad/s\n", every.err[0], held.err[0], bound);
	assert_true(every.err[0] < bound);
	assert_true(held.err[0] < bound);
	assert_true(every.err[1] < 2e-5 && every.err[2] < 2e-5);
	assert_true(held.err[1] < 2e-5 && held.err[2] < 2e-5);
}

static void test_comp_friction_window_converges(void **state)
{
	struct gyr_plant_params p;
	struct gyr_comp_config comp;
	struct block_run r;
	const double fr[3] = { 0.010, 0.012, 0.008 };

	(void)state;
	assert_int_equal(gyr_plant_params_default(&p), GYR_PLANT_OK);
	for (unsigned j = 0; j < 3; j++)
		p.dist[j].friction = fr[j];
	gyr_comp_config_default(&comp);
	comp.mode = GYR_COMP_ALGORITHMIC;
	comp.friction_mode = GYR_COMP_FRICTION_STARTUP;
	run_block(&p, NULL, &comp, 0.6, 0.0, &r);
	assert_true(out.comp.friction_ready);
	for (unsigned j = 0; j < 3; j++) {
		double want = fr[j] / p.motor[j].J;
		assert_true(fabs(lp.comp.friction[j] - want) < 5e-3 * want);
		assert_true(fabs(out.accel[j]) < 2e-3); /* at rest */
	}
}

/* Circuit path: a constant rate (1, -0.6, 0.8) rad/s, no motor disturbance.
 * Uncorrected, gyro j reads w_j - theta_O w_s: 8e-4 rad/s.  The winding
 * takes that torque: the plain published rate is then right to the LSBs. */
static void test_comp_circuit_corrects_in_the_plant(void **state)
{
	struct gyr_plant_params p;
	struct gyr_profile prof;
	struct gyr_comp_config comp;
	struct block_run r, ra;
	const double w[3] = { 1.0, -0.6, 0.8 };

	(void)state;
	assert_int_equal(gyr_plant_params_default(&p), GYR_PLANT_OK);
	assert_int_equal(gyr_profile_init(&prof, w), GYR_PLANT_OK);
	gyr_comp_config_default(&comp);
	comp.mode = GYR_COMP_CIRCUIT;
	run_block(&p, &prof, &comp, 0.3, 0.1, &r);
	comp.mode = GYR_COMP_ALGORITHMIC;
	run_block(&p, &prof, &comp, 0.3, 0.1, &ra);
	for (unsigned a = 0; a < 3; a++) {
		double cross = fabs(p.gyro[a].theta_O * w[(a + 2) % 3]);
		assert_true(ra.err_raw[a] > 0.9 * cross);
		assert_true(r.err[a] < 1e-6);  /* the winding has corrected */
		assert_true(ra.err[a] < 1e-6); /* the algorithm has corrected */
	}
	assert_true(r.max_icorr > 5e-5);          /* ~ H_nom theta w / k_d */
	/* the CORRECTION frame carries it, to half its 1e-8 A LSB (protocol 2) */
	assert_true(r.icorr_frame_diff <= 5e-9);
}


/* xorshift64*: the tests' seeded randomness */
static uint64_t rng_next(uint64_t *s)
{
	*s ^= *s >> 12;
	*s ^= *s << 25;
	*s ^= *s >> 27;
	return (*s * 2685821657736338717ull) >> 11;
}

/* The paper's three motors in closed loop through the codec, each step a
 * random 1..max_stride periods after the last (a loop that falls behind),
 * the command held by the motors meanwhile; the loop told the periods
 * (time_true) or told 1 (gyrod before time-true steps).  Returns the
 * plant's peak |gamma| over every period of 2 s. */
static double strided_peak(unsigned max_stride, bool time_true, bool supervise)
{
	struct gyr_loop_config cfg;
	struct gyr_motor_params p = { GYR_MOTOR_PAPER_J, GYR_MOTOR_PAPER_N, GYR_MOTOR_PAPER_M,
				      GYR_MOTOR_PAPER_CHI };
	double x[3][2] = { { 0 } }, peak = 0.0;
	uint64_t rng = 0x9E3779B97F4A7C15ull;
	unsigned k = 0;
	char why[200];

	config_status_every_tick(&cfg);
	cfg.supervise = supervise;
	cfg.stride_gain = lp_stride_gain;
	assert_int_equal(gyr_loop_init(&lp, &cfg, why, sizeof why), GYR_OK);
	while (k < 2000) {
		unsigned n = 1u + (unsigned)(rng_next(&rng) % max_stride);
		uint64_t now = (uint64_t)k * MS;

		/* the sensor counts its own periods: the plant's ticks */
		for (unsigned j = 0; j < 3; j++)
			send_sensor(j, x[j][0], (uint8_t)k, now);
		gyr_loop_step_n(&lp, now, time_true ? (k == 0 ? 1u : lp_periods_pending) : 1u, &out);
		for (unsigned q = 0; q < n; q++, k++)
			for (unsigned j = 0; j < 3; j++) {
				gyr_plant_motor_step_rk4(&p, x[j], GYR_MOTOR_PAPER_STEP_M, command_of(j),
							 1e-3, 10);
				peak = fmax(peak, fabs(x[j][0]));
			}
		lp_periods_pending = n;
	}
	return peak;
}

/* The motor alone under the same step: the bound "never worse than doing
 * nothing" is measured against. */
static double open_loop_peak(void)
{
	struct gyr_motor_params p = { GYR_MOTOR_PAPER_J, GYR_MOTOR_PAPER_N, GYR_MOTOR_PAPER_M,
				      GYR_MOTOR_PAPER_CHI };
	double x[2] = { 0 }, peak = 0.0;

	for (unsigned k = 0; k < 2000; k++) {
		gyr_plant_motor_step_rk4(&p, x, GYR_MOTOR_PAPER_STEP_M, 0.0, 1e-3, 10);
		peak = fmax(peak, fabs(x[0]));
	}
	return peak;
}

/* Time-true steps keep the loop damping at 1..4 periods a step (mean 2.5;
 * the supervisor leaves it in control): the peak at most half the open
 * loop's.  Stepping one period whatever passed, the same run is unstable:
 * worse than no control. */
static void test_time_true_steps_keep_control(void **state)
{
	double ol = open_loop_peak(), tt, one;

	(void)state;
	assert_true(fabs(ol - 0.01588) < 5e-5);
	tt = strided_peak(4, true, true);
	assert_int_equal((int)lp.strides.max, 20);
	assert_int_equal((int)lp.n.supervisor_trips, 0);
	assert_true(lp.n.periods_skipped > 1000u);
	assert_true(tt <= 0.5 * ol);
	one = strided_peak(4, false, false);
	assert_true(one > ol);
}

/* The stride's own observer gain (gyr_observer_catch_up) keeps the
 * damping of a loop that falls far behind: at 1..10 periods a step (mean
 * 5.5) the peak is within 20 % of the loop's at one step a period (1.09x).
 * With stride_gain = false, the one-period step and a blind coast (one
 * correction a step, the earlier rule), the same run peaked 1.9x higher (0.00823
 * rad). */
static void test_catch_up_keeps_the_damping(void **state)
{
	double base, far, blind;

	(void)state;
	base = strided_peak(1, true, true);
	far = strided_peak(10, true, true);
	print_message("peak at one period a step %.5f, at 1..10 %.5f rad (%.3fx)\n", base, far,
		      far / base);
	assert_int_equal((int)lp.n.supervisor_trips, 0);
	assert_true(lp.n.periods_skipped > 1500u);
	assert_true(far <= 1.2 * base);
	lp_stride_gain = false;
	blind = strided_peak(10, true, true);
	lp_stride_gain = true;
	print_message("the same at 1..10 with the blind coast %.5f rad\n", blind);
	assert_true(blind > 1.5 * base);
}

/* The stride predictor takes a step's sample as taken at that step: only
 * when its counter advanced (nearly) the periods that passed since the
 * sample the step before used.  A sample that waited in a stalled sender
 * (10 periods passed, its counter 1 on) leaves the next step to coast. */
static void test_catch_up_needs_a_sample_on_time(void **state)
{
	struct gyr_loop_config cfg;
	uint64_t t = 0;
	char why[200];

	(void)state;
	config_status_every_tick(&cfg);
	cfg.stride_gain = true;
	assert_int_equal(gyr_loop_init(&lp, &cfg, why, sizeof why), GYR_OK);
	for (unsigned k = 0; k < 5; k++, t += MS) {
		send_sensor(0, 0.001, (uint8_t)k, t);
		gyr_loop_step(&lp, t, &out);
	}
	assert_true(lp.ch[0].obs.last_ok);
	t += 9 * MS; /* 10 periods, the counter 9 on (within one): on time */
	send_sensor(0, 0.001, 13, t);
	gyr_loop_step_n(&lp, t, 10, &out);
	assert_true(out.fresh[0]);
	assert_true(lp.ch[0].obs.last_ok);
	t += 9 * MS; /* 10 periods, the counter 1 on: 8 periods old */
	send_sensor(0, 0.001, 14, t);
	gyr_loop_step_n(&lp, t, 10, &out);
	assert_true(out.fresh[0]);
	assert_false(lp.ch[0].obs.last_ok);
	t += MS; /* on time again */
	send_sensor(0, 0.001, 15, t);
	gyr_loop_step(&lp, t, &out);
	assert_true(lp.ch[0].obs.last_ok);
}

/* The timing supervisor, step by step.  Two rules (gyr_loop.h).  The mean
 * excess e(m) = log rho(m) - log rho_limit over the last 64 steps, from
 * gyr_design_stride_rho (checked against power iteration in test_design),
 * each step's capped at -e(1); and the late share f, the time in steps
 * longer than stride_max = 20, each step of m periods f <- f a^m' + (m >
 * 20) (1 - a^m'), m' = min(m, 40), a = e^{-1/W}, W = -1/log rho_limit =
 * 1/(0.5 * 20 rad/s * h) = 100 periods for the paper's design (its slowest
 * pole, -20 rad/s).
 *   - Starved before any sample (steps of 64 periods), it does not count.
 *   - One stall of 64 periods among steps of 1 trips neither: f = 1 -
 *     e^{-0.4} = 0.33, and the mean stays below 0.
 *   - 99 steps of 1 later (f0 = 0.33 e^{-0.99}), steps of 21: f passes 1/2
 *     at the first k with (1 - f0) e^{-0.21 k} < 1/2, long before the mean
 *     would (the first k > 64 (-e(1)) / (e(21) - e(1)) = 38; rho(21) =
 *     0.9966).
 *   - Then steps of 1: back when f <= 1/4 (f70 e^{-k/W} <= 1/4) and the
 *     mean is at most e(1)/2 (sum (64 - k) e(21) + k e(1)), whichever is
 *     later. */
static void test_supervisor_trips_and_recovers(void **state)
{
	struct gyr_loop_config cfg;
	struct gyr_discrete dd[GYR_LOOP_CHANNELS], d;
	uint64_t t = 0;
	unsigned ctr = 0, k_trip, k_mean, k_back, k_share;
	double r1, r21, e1, e21, w, f0, f70;

	(void)state;
	gyr_loop_config_default(&cfg);
	/* the loop's own designs (the default: the stride gain) */
	assert_int_equal(gyr_loop_prepare(&cfg, dd, NULL, 0), GYR_OK);
	d = dd[0];
	assert_int_equal(gyr_design_stride_rho(&cfg.spec[0], &d, 1, &r1), GYR_OK);
	assert_int_equal(gyr_design_stride_rho(&cfg.spec[0], &d, 21, &r21), GYR_OK);
	e1 = log(r1) - log(d.rho_limit);
	e21 = log(r21) - log(d.rho_limit);
	assert_true(e1 < 0.0 && e21 > 0.0 && e21 < -e1);
	w = 1.0 / (0.5 * 20.0 * 1e-3);
	f0 = (1.0 - exp(-40.0 / w)) * exp(-99.0 / w);
	k_trip = (unsigned)floor(log(2.0 * (1.0 - f0)) / (21.0 / w)) + 1u;
	k_mean = (unsigned)floor(64.0 * -e1 / (e21 - e1)) + 1u;
	init_loop();
	for (unsigned k = 0; k < 10; k++) { /* no sample yet: nothing to guard */
		t += 64 * MS;
		gyr_loop_step_n(&lp, t, 64, &out);
	}
	assert_true(lp.late_share <= 0.0);
	assert_int_equal((int)lp.n.supervisor_trips, 0);
	assert_true(fabs(lp.strides.window - w) < 1e-9 * w);
	assert_true(fabs(lp.strides.excess[21] - e21) < 1e-12);
	assert_int_equal((int)lp.strides.max, 20);
	for (unsigned k = 0; k < 300; k++, t += MS, ctr++) {
		for (unsigned j = 0; j < 3; j++)
			send_sensor(j, 0.004, (uint8_t)ctr, t);
		if (k == 200) {
			t += 63 * MS; /* one stall of 64 periods */
			gyr_loop_step_n(&lp, t, 64, &out);
			assert_true(fabs(lp.late_share - (1.0 - exp(-40.0 / w))) < 1e-12);
		} else {
			gyr_loop_step(&lp, t, &out);
		}
	}
	assert_int_equal((int)lp.n.supervisor_trips, 0);
	assert_int_equal(out.state, GYR_CAN_STATE_RUN);
	assert_true(fabs(lp.late_share - f0) < 1e-12);
	for (unsigned k = 1; k <= 70; k++, ctr++) {
		t += 21 * MS;
		for (unsigned j = 0; j < 3; j++)
			send_sensor(j, 0.004, (uint8_t)ctr, t);
		gyr_loop_step_n(&lp, t, 21, &out);
		if (k < k_trip) {
			assert_int_equal(out.state, GYR_CAN_STATE_RUN);
			assert_false(status_flags(0) & GYR_CAN_CH_SAFE);
		} else {
			assert_int_equal(out.state, GYR_CAN_STATE_FAULT);
			for (unsigned j = 0; j < 3; j++) {
				assert_true(status_flags(j) & GYR_CAN_CH_SAFE);
				assert_true(fabs(command_of(j)) <= 0.0);
				/* the observers run on, on the samples */
				assert_true(out.fresh[j]);
				assert_true(isfinite(out.obs[j].x[0]));
			}
		}
	}
	assert_int_equal((int)k_trip, 3);
	assert_int_equal((int)k_mean, 39);
	assert_int_equal((int)lp.n.supervisor_trips, 1);
	assert_int_equal((int)lp.n.safe_ticks, 70 - (int)k_trip + 1);
	assert_int_equal((int)lp.n.periods_skipped, 10 * 63 + 63 + 70 * 20);
	f70 = 1.0 - (1.0 - f0) * exp(-70.0 * 21.0 / w);
	k_share = (unsigned)ceil(w * log(4.0 * f70) - 1e-9);
	k_back = (unsigned)ceil(64.0 * (e21 - 0.5 * e1) / (e21 - e1));
	if (k_share > k_back)
		k_back = k_share;
	for (unsigned k = 1; k <= 200; k++, ctr++) {
		t += MS;
		for (unsigned j = 0; j < 3; j++)
			send_sensor(j, 0.004, (uint8_t)ctr, t);
		gyr_loop_step(&lp, t, &out);
		assert_int_equal(out.state, k < k_back ? GYR_CAN_STATE_FAULT : GYR_CAN_STATE_RUN);
	}
	assert_int_equal((int)k_back, 139);
	assert_int_equal((int)lp.n.supervisor_trips, 1);
	assert_int_equal((int)lp.n.safe_ticks, 70 - (int)k_trip + 1 + (int)k_back - 1);
}

/* A babbling node on sensor 0's id (random payloads, counters and values
 * in range, after every other real frame, so the garbage is the newest)
 * for 1 s of a closed loop: the channel is untrusted and held at 0 A, the
 * garbage gated, the plant no worse than the open loop; control is back
 * within 64 clean frames after the babble stops. */
static void test_babbling_sensor_is_gated(void **state)
{
	struct gyr_motor_params p = { GYR_MOTOR_PAPER_J, GYR_MOTOR_PAPER_N, GYR_MOTOR_PAPER_M,
				      GYR_MOTOR_PAPER_CHI };
	double x[3][2] = { { 0 } }, peak_babble = 0.0, peak_after = 0.0, ol = open_loop_peak();
	uint64_t rng = 12345;
	unsigned untrusted_at_end = 0, trusted_again = 0;

	(void)state;
	init_loop();
	for (unsigned k = 0; k < 2400; k++) {
		uint64_t now = (uint64_t)k * MS;
		bool babble = k >= 400 && k < 1400;

		for (unsigned j = 0; j < 3; j++)
			send_sensor(j, x[j][0], (uint8_t)k, now);
		if (babble && k % 2 == 0) {
			struct gyr_can_sensor s;
			struct gyr_can_frame f;

			s.gamma_rad = ((double)(rng_next(&rng) % 100000u) / 100000.0 - 0.5) * 0.99;
			s.tr_current_A = 0.0;
			s.counter = (uint8_t)rng_next(&rng);
			assert_true(gyr_can_encode_sensor(NULL, 0, &s, &f) >= 0);
			gyr_loop_rx(&lp, &f, now);
		}
		gyr_loop_step(&lp, now, &out);
		if (k == 1399)
			untrusted_at_end = status_flags(0) & GYR_CAN_CH_UNTRUSTED;
		if (k >= 1400 && !trusted_again && !(status_flags(0) & GYR_CAN_CH_UNTRUSTED))
			trusted_again = k;
		if (status_flags(0) & GYR_CAN_CH_UNTRUSTED)
			assert_true(fabs(command_of(0)) <= 0.0);
		for (unsigned j = 0; j < 3; j++)
			gyr_plant_motor_step_rk4(&p, x[j], GYR_MOTOR_PAPER_STEP_M, command_of(j), 1e-3,
						 10);
		if (babble)
			peak_babble = fmax(peak_babble, fabs(x[0][0]));
		if (k >= 2000)
			peak_after = fmax(peak_after, fabs(x[0][0]));
	}
	assert_true(untrusted_at_end);
	assert_true(lp.n.untrusted_ticks[0] > 900u);
	assert_int_equal((int)lp.n.untrusted_ticks[1], 0);
	assert_true(lp.n.rx_gated > 300u);
	assert_true(peak_babble <= ol);
	/* back in control: 64 clean frames clear the window */
	assert_true(trusted_again > 1400u && trusted_again <= 1400u + 64u);
	assert_int_equal(out.state, GYR_CAN_STATE_RUN);
	/* and damping again: the controlled equilibrium M / (m + chi p1) */
	assert_true(peak_after < 0.5 * ol);
}


/* A babbling node and an outage together (what a starved host makes of
 * guest_babble): sensor 0 silent for 200 ticks in the middle of the babble,
 * and the first frame after the outage garbage; after it the sender skips
 * every third tick (a starved sender catching up).  A channel that returns
 * untrusted is restarted only by a run of real samples, never by the first
 * frame: no garbage is ever used as a measurement (every sample used lies
 * within the codec's LSB of the plant's gamma), and trust returns within 64
 * frames of the babble's end.  (With the run asking counters to count by
 * exactly one, the starved sender's jumps never let a run complete: no
 * sample was used after the outage.) */
static void test_babble_across_an_outage(void **state)
{
	struct gyr_motor_params p = { GYR_MOTOR_PAPER_J, GYR_MOTOR_PAPER_N, GYR_MOTOR_PAPER_M,
				      GYR_MOTOR_PAPER_CHI };
	double x[3][2] = { { 0 } }, worst = 0.0;
	uint64_t rng = 777;
	unsigned trusted_again = 0, used_after = 0;

	(void)state;
	init_loop();
	for (unsigned k = 0; k < 3000; k++) {
		uint64_t now = (uint64_t)k * MS;
		bool babble = k >= 400 && k < 2000, silent = k >= 1000 && k < 1200;

		for (unsigned j = 0; j < 3; j++) {
			if (j == 0 && babble && (k % 2 == 0 || k == 1200)) {
				struct gyr_can_frame f;

				f.id = GYR_CAN_ID_SENSOR0;
				f.len = 8;
				f.fd = false;
				for (unsigned b = 0; b < 8; b++)
					f.data[b] = (uint8_t)rng_next(&rng);
				gyr_loop_rx(&lp, &f, now);
			}
			/* after the outage sensor 0 is starved too: it skips every
			 * third tick (counters jump by 2), as gyrosim catching up */
			if (!(j == 0 && (silent || (k > 1200 && k < 2400 && k % 3 == 0))))
				send_sensor(j, x[j][0], (uint8_t)k, now);
		}
		gyr_loop_step(&lp, now, &out);
		if (out.fresh[0] && k >= 1200) {
			worst = fmax(worst, fabs(out.gamma_meas[0] - x[0][0]));
			used_after++;
		}
		if (k >= 2000 && !trusted_again && !(status_flags(0) & GYR_CAN_CH_UNTRUSTED))
			trusted_again = k;
		for (unsigned j = 0; j < 3; j++)
			gyr_plant_motor_step_rk4(&p, x[j], GYR_MOTOR_PAPER_STEP_M, command_of(j), 1e-3,
						 10);
	}
	assert_true(lp.n.dead_ticks[0] > 150u);
	assert_true(used_after > 1000u);
	assert_true(worst <= 5e-8 + 1e-12); /* the codec's LSB / 2: only real samples */
	/* 64 clean frames at 2 frames in 3 ticks: 96 ticks */
	assert_true(trusted_again > 2000u && trusted_again <= 2000u + 96u + 1u);
	assert_true(fabs(command_of(0)) > 0.0);
}

/* After an outage.  The observer predicts through it on the 0 A the motor
 * gets; a returning sample that agrees with the prediction (within the
 * gate) resumes it on that prediction; one that does not restarts it from
 * the measurement with X3 kept, decayed by exp(-outage / restart_x3_tau_s),
 * gamma' = 0; with tau 0 it restarts from zero.  The outage: from the last
 * tick that used a sample to the first that does again, in periods.  The
 * expected prediction: the observer's own predictions over the silence,
 * under its command while within hold_max_s, then under 0 A. */
static void test_restart_after_outage(void **state)
{
	for (unsigned variant = 0; variant < 3; variant++) {
		struct gyr_loop_config cfg;
		struct gyr_observer pred;
		char why[200];
		uint64_t t = 0;
		unsigned k;
		double x3, back;

		(void)state;
		config_status_every_tick(&cfg);
		cfg.restart_x3_tau_s = variant == 2 ? 0.0 : 0.5;
		assert_int_equal(gyr_loop_init(&lp, &cfg, why, sizeof why), GYR_OK);
		for (k = 0; k < 400; k++, t += MS) {
			send_sensor(0, 0.004, (uint8_t)k, t);
			gyr_loop_step(&lp, t, &out);
		}
		pred = lp.ch[0].obs; /* after the last advance, 1 period on */
		x3 = pred.x[2];
		assert_true(fabs(x3) > 0.1);
		/* 20 silent ticks within hold_max_s predict under the control's
		 * own command, 30 dead ones under 0 A */
		for (unsigned q = 0; q < 50; q++) {
			struct gyr_observer_out po;

			pred.inhibit = q >= 20;
			gyr_observer_predict(&pred, &po);
		}
		for (unsigned q = 0; q < 50; q++, t += MS) /* silent 50 ticks: dead */
			gyr_loop_step(&lp, t, &out);
		assert_true(status_flags(0) & GYR_CAN_CH_NO_DATA);
		assert_true(fabs(command_of(0)) <= 0.0);
		/* variant 0: a sample near the prediction; 1: one 0.1 rad off it */
		back = variant == 1 ? pred.x[0] + 0.1 : pred.x[0] + 0.001;
		send_sensor(0, back, (uint8_t)k, t);
		gyr_loop_step(&lp, t, &out);
		assert_int_equal((int)lp.n.observer_restarts[0], 1);
		assert_true(status_flags(0) & GYR_CAN_CH_OBS_RESET);
		if (variant == 0) {
			for (unsigned r = 0; r < 3; r++)
				assert_true(fabs(out.obs[0].x[r] - pred.x[r]) <=
					    1e-9 * (fabs(pred.x[r]) + 1e-6));
			assert_true(fabs(out.obs[0].innovation - 0.001) < 1e-6);
		} else if (variant == 1) {
			assert_true(fabs(out.obs[0].x[0] - back) <= 5e-8); /* the codec's LSB / 2 */
			assert_true(fabs(out.obs[0].x[1]) <= 0.0);
			assert_true(fabs(out.obs[0].x[2] - x3 * exp(-0.051 / 0.5)) <
				    1e-9 * fabs(x3));
		} else {
			assert_true(fabs(out.obs[0].x[0]) <= 0.0 && fabs(out.obs[0].x[2]) <= 0.0);
		}
	}
}


/* Lost frames are not a foreign sender.  A sensor that loses every other
 * frame (each counter 2 past the last) stays trusted, in control; one that
 * loses 20 in a row too (the most a 20 ms hold can lose at 1 kHz, a jump
 * of 21).  A second sender on the id, counting 100 apart and sending the
 * same plausible values, jumps far on every frame: untrusted, 0 A. */
static void test_lost_frames_are_not_a_second_sender(void **state)
{
	uint64_t t = 0;
	unsigned k;

	(void)state;
	init_loop();
	for (k = 0; k < 600; k++, t += MS) {
		send_sensor(0, 0.003, (uint8_t)(2 * k), t);
		gyr_loop_step(&lp, t, &out);
		assert_false(status_flags(0) & GYR_CAN_CH_UNTRUSTED);
	}
	assert_true(lp.n.rx_seq_jump >= 599u);
	assert_true(fabs(command_of(0)) > 0.0);
	/* 20 lost in a row: the counter jumps 21 */
	t += 20 * MS;
	send_sensor(0, 0.003, (uint8_t)(2 * k + 20), t);
	gyr_loop_step(&lp, t, &out);
	assert_false(status_flags(0) & GYR_CAN_CH_UNTRUSTED);
	assert_int_equal((int)lp.n.untrusted_ticks[0], 0);
	/* a second sender, 100 counts apart, interleaved */
	init_loop();
	t = 0;
	for (k = 0; k < 300; k++, t += MS) {
		send_sensor(1, 0.003, (uint8_t)k, t);
		send_sensor(1, 0.003, (uint8_t)(k + 100), t + MS / 2);
		gyr_loop_step(&lp, t + MS / 2, &out);
	}
	assert_true(status_flags(1) & GYR_CAN_CH_UNTRUSTED);
	assert_true(fabs(command_of(1)) <= 0.0);
	assert_true(lp.n.untrusted_ticks[1] > 250u);
	assert_true(lp.n.rx_distrusted > 250u);
}

/* The observers' time base: whole periods, rounded from the clock, at
 * least one; summed, they follow the clock. */
static void test_step_periods_follow_the_clock(void **state)
{
	struct gyr_sched s;
	const int64_t P = 1000000, t0 = 10 * P;
	const int64_t wake[] = { t0, t0 + P + 50000, t0 + 3 * P + 400000, t0 + 3 * P + 600000,
				 t0 + 4 * P + 900000, t0 + 5 * P + 200000, t0 + 7 * P };
	const uint32_t want[] = { 1, 1, 2, 1, 1, 1, 1 };
	uint32_t sum = 0;

	(void)state;
	gyr_sched_start(&s, P, t0 - P);
	for (unsigned i = 0; i < sizeof wake / sizeof wake[0]; i++) {
		uint32_t k = gyr_sched_step_periods(&s, wake[i]);

		assert_int_equal(k, want[i]);
		if (i)
			sum += k;
	}
	assert_int_equal(sum, 7); /* 7 ms from the first step to the last */
	assert_true(s.step_ns == t0 + 7 * P);
}

/* ---- outputs at their own rates (CANopen event timers on the tick grid) ---- */

struct tx_count {
	unsigned n[GYR_CAN_STATUS + 1];   /* frames per kind */
	int last_ctr[GYR_CAN_STATUS + 1]; /* the last counter seen per kind */
	bool ctr_by_one;                  /* every counter was the last + 1 */
	bool held;                        /* out.correction == the last CORRECTION */
	double icorr[3];                  /* the last CORRECTION, decoded */
	unsigned first_tick[GYR_CAN_STATUS + 1];
};

/* ticks ticks of a loop at cfg, a hunting-like input on every channel */
static void run_tx(const struct gyr_loop_config *cfg, unsigned ticks, struct tx_count *c)
{
	char why[200];

	memset(c, 0, sizeof *c);
	c->ctr_by_one = c->held = true;
	for (unsigned k = 0; k <= GYR_CAN_STATUS; k++)
		c->last_ctr[k] = -1;
	assert_int_equal(gyr_loop_init(&lp, cfg, why, sizeof why), GYR_OK);
	for (unsigned k = 0; k < ticks; k++) {
		uint64_t now = (uint64_t)k * MS;

		for (unsigned j = 0; j < 3; j++)
			send_sample(j, 1e-4 * (double)j, 2e-3 * sin(0.03 * k + j), (uint8_t)k, now);
		gyr_loop_step(&lp, now, &out);
		for (unsigned i = 0; i < out.n_frames; i++) {
			struct gyr_can_msg m;
			int ctr;

			assert_int_equal(gyr_can_decode(NULL, &out.frames[i], &m), 0);
			switch (m.kind) {
			case GYR_CAN_COMMAND: case GYR_CAN_COMMAND_FD:
				ctr = m.u.commands[0].counter; break;
			case GYR_CAN_CORRECTION:
				ctr = m.u.correction.counter;
				memcpy(c->icorr, m.u.correction.v, sizeof c->icorr);
				break;
			case GYR_CAN_RATE: ctr = m.u.rate.counter; break;
			case GYR_CAN_ACCEL: ctr = m.u.accel.counter; break;
			case GYR_CAN_STATUS: ctr = m.u.status.counter; break;
			case GYR_CAN_UNKNOWN: case GYR_CAN_SYNC: case GYR_CAN_SENSOR:
			case GYR_CAN_SENSOR_FD: default:
				fail_msg("gyrod sent a %s", gyr_can_kind_name(m.kind));
				return;
			}
			if (c->n[m.kind] == 0)
				c->first_tick[m.kind] = k;
			if (c->last_ctr[m.kind] >= 0) {
				int mod = m.kind == GYR_CAN_STATUS || m.kind == GYR_CAN_COMMAND_FD ? 256 : 16;
				if (ctr != (c->last_ctr[m.kind] + 1) % mod)
					c->ctr_by_one = false;
			}
			c->last_ctr[m.kind] = ctr;
			c->n[m.kind]++;
		}
		if (cfg->comp.mode == GYR_COMP_CIRCUIT && !cfg->fd)
			for (unsigned j = 0; j < 3; j++)
				if (fabs(out.correction[j] - c->icorr[j]) > 5e-9)
					c->held = false;
	}
}

static void test_tx_schedule(void **state)
{
	struct gyr_loop_config cfg;
	struct tx_count c, c2;
	struct gyr_can_frame first[GYR_LOOP_MAX_FRAMES];
	unsigned n_first;

	(void)state;
	/* every = floor(rate / tx_hz), at least 1: never slower than asked */
	assert_int_equal(gyr_loop_tx_every(1000.0, 100.0), 10);
	assert_int_equal(gyr_loop_tx_every(1000.0, 300.0), 3);  /* 333 Hz */
	assert_int_equal(gyr_loop_tx_every(500.0, 200.0), 2);   /* 250 Hz */
	assert_int_equal(gyr_loop_tx_every(1000.0, 1000.0), 1);
	assert_int_equal(gyr_loop_tx_every(1000.0, 5000.0), 1);
	assert_int_equal(gyr_loop_tx_every(1000.0, 0.0), 1);
	assert_int_equal(gyr_loop_tx_every(1000.0, NAN), 1);
	assert_true(gyr_loop_tx_due(10, 0) && gyr_loop_tx_due(10, 20) && !gyr_loop_tx_due(10, 5));
	assert_true(gyr_loop_tx_due(0, 7) && gyr_loop_tx_due(1, 7));

	/* the defaults at 1 kHz over 1 s: COMMAND every tick, RATE, ACCEL and
	 * CORRECTION (zeros without the circuit path) at 100 Hz, STATUS at
	 * 50 Hz; the first of each on tick 0, each counter +1 per frame */
	gyr_loop_config_default(&cfg);
	run_tx(&cfg, 1000, &c);
	assert_int_equal(c.n[GYR_CAN_COMMAND], 1000);
	assert_int_equal(c.n[GYR_CAN_RATE], 100);
	assert_int_equal(c.n[GYR_CAN_ACCEL], 100);
	assert_int_equal(c.n[GYR_CAN_STATUS], 50);
	assert_int_equal(c.n[GYR_CAN_CORRECTION], 100);
	assert_int_equal(c.n[GYR_CAN_COMMAND_FD], 0);
	assert_int_equal(c.first_tick[GYR_CAN_RATE], 0);
	assert_int_equal(c.first_tick[GYR_CAN_STATUS], 0);
	assert_true(c.ctr_by_one);
	/* pure: the same config and input give the same frames */
	run_tx(&cfg, 1, &c);
	n_first = out.n_frames;
	memcpy(first, out.frames, sizeof first);
	run_tx(&cfg, 1, &c2);
	assert_int_equal(out.n_frames, n_first);
	assert_memory_equal(out.frames, first, n_first * sizeof first[0]);

	/* circuit path: CORRECTION at 100 Hz, held in between (what the loop
	 * reports as applied is what the frame said) */
	cfg.comp.mode = GYR_COMP_CIRCUIT;
	cfg.tx_hz[GYR_LOOP_TX_RATE] = 250.0;
	cfg.tx_hz[GYR_LOOP_TX_STATUS] = 1000.0;
	run_tx(&cfg, 1000, &c);
	assert_int_equal(c.n[GYR_CAN_CORRECTION], 100);
	assert_int_equal(c.n[GYR_CAN_RATE], 250);
	assert_int_equal(c.n[GYR_CAN_STATUS], 1000);
	assert_true(c.ctr_by_one);
	assert_true(c.held);
	/* FD: COMMAND_FD every tick carries the correction; no CORRECTION */
	cfg.fd = true;
	run_tx(&cfg, 200, &c);
	assert_int_equal(c.n[GYR_CAN_COMMAND_FD], 200);
	assert_int_equal(c.n[GYR_CAN_COMMAND], 0);
	assert_int_equal(c.n[GYR_CAN_CORRECTION], 0);
	assert_true(c.ctr_by_one);
	/* a stop: CORRECTION and COMMAND at zero current */
	cfg.fd = false;
	run_tx(&cfg, 1, &c);
	assert_int_equal(gyr_loop_zero_commands(&lp, first), 2);
	assert_int_equal(first[0].id, GYR_CAN_ID_CORRECTION);
	assert_int_equal(first[1].id, GYR_CAN_ID_COMMAND);
}

/* The protocol's LSBs against the noise they carry (docs/can-protocol.md,
 * "Resolutions"): at rest, with gyrosim's --noise sensor (rebalance
 * current std 2e-6 A, hunting angle std 2e-5 rad, seeded), the command's
 * and the correction's standard deviation over 15 s after 5 s of settling
 * is at least 9.5 x the COMMAND (4e-5 A) and CORRECTION (1e-8 A) LSBs.
 * The correction is measured without the compensation's gate and band
 * (which zero its acceleration and cross terms at rest, test_comp.c): the
 * LSB must stay fine for a user who switches them off. */
static void test_lsb_below_noise(void **state)
{
	struct gyr_loop_config cfg;
	struct gyr_plant_rng rng;
	double si = 0, sii = 0, sc = 0, scc = 0;
	unsigned n = 0;
	char why[200];

	(void)state;
	gyr_loop_config_default(&cfg);
	cfg.comp.mode = GYR_COMP_CIRCUIT;
	cfg.comp.gate_noise_rad_s = 0.0;
	cfg.comp.gate_band_hz = 0.0;
	cfg.tx_hz[GYR_LOOP_TX_CORRECTION] = cfg.rate_hz; /* every value, for its noise */
	assert_int_equal(gyr_loop_init(&lp, &cfg, why, sizeof why), GYR_OK);
	gyr_plant_rng_seed(&rng, 1);
	for (unsigned k = 0; k < 20000; k++) {
		uint64_t now = (uint64_t)k * MS;

		for (unsigned j = 0; j < 3; j++) {
			double i = 2e-6 * gyr_plant_rng_normal(&rng);

			send_sample(j, i, 2e-5 * gyr_plant_rng_normal(&rng), (uint8_t)k, now);
		}
		gyr_loop_step(&lp, now, &out);
		if (k >= 5000) {
			si += out.current[0];
			sii += out.current[0] * out.current[0];
			sc += out.correction[0];
			scc += out.correction[0] * out.correction[0];
			n++;
		}
	}
	double sd_i = sqrt(sii / n - (si / n) * (si / n));
	double sd_c = sqrt(scc / n - (sc / n) * (sc / n));
	print_message("command noise %.3g A, correction noise %.3g A\n", sd_i, sd_c);
	assert_true(sd_i >= 9.5 * 4e-5);
	assert_true(sd_c >= 9.5 * 1e-8);
}

static struct gyr_can_frame sensor_frame(unsigned ch, double gamma, uint8_t ctr)
{
	struct gyr_can_sensor s = { .tr_current_A = 0.0, .gamma_rad = gamma, .counter = ctr };
	struct gyr_can_frame f;

	assert_true(gyr_can_encode_sensor(NULL, ch, &s, &f) >= 0);
	return f;
}

/* Sync mode: the frames after a SYNC in the same batch wait for the next
 * cycle.  Batch: S0, SYNC, S1, S2, SYNC, S0'.  The first feed stops after
 * the first SYNC (2 frames taken, 4 carried); the next cycle's carry stops
 * after the second SYNC (3 taken, 1 carried); the third takes the last. */
static void test_sync_carry_over(void **state)
{
	struct gyr_loop_carry carry = { .n = 0 };
	struct gyr_can_frame f[6];

	(void)state;
	init_loop();
	f[0] = sensor_frame(0, 0.001, 1);
	assert_true(gyr_can_encode_sync(NULL, 1, &f[1]) >= 0);
	f[2] = sensor_frame(1, 0.002, 1);
	f[3] = sensor_frame(2, 0.003, 1);
	assert_true(gyr_can_encode_sync(NULL, 2, &f[4]) >= 0);
	f[5] = sensor_frame(0, 0.004, 2);

	assert_true(gyr_loop_rx_feed(&lp, &carry, f, 6, 0, true));
	assert_int_equal((int)lp.n.dec.rx_frames, 2);
	assert_int_equal((int)carry.n, 4);
	assert_true(lp.ch[0].have_sample);
	assert_false(lp.ch[1].have_sample);
	gyr_loop_step(&lp, 0, &out);
	assert_false(lp.sync_seen);

	assert_true(gyr_loop_rx_carried(&lp, &carry, MS, true));
	assert_int_equal((int)lp.n.dec.rx_frames, 5);
	assert_int_equal((int)lp.n.rx_sync, 2);
	assert_int_equal((int)carry.n, 1);
	assert_true(lp.ch[1].have_sample && lp.ch[2].have_sample);
	assert_false(lp.ch[0].have_sample);
	gyr_loop_step(&lp, MS, &out);

	assert_false(gyr_loop_rx_carried(&lp, &carry, 2 * MS, true));
	assert_int_equal((int)carry.n, 0);
	assert_int_equal((int)lp.n.dec.rx_frames, 6);
	assert_int_equal((int)lp.n.rx_samples + (int)gyr_loop_rx_rejected(&lp.n), 4);

	/* timer mode: nothing is carried, every frame goes in at once */
	init_loop();
	assert_false(gyr_loop_rx_feed(&lp, &carry, f, 6, 0, false));
	assert_int_equal((int)carry.n, 0);
	assert_int_equal((int)lp.n.dec.rx_frames, 6);
	assert_int_equal((int)lp.n.rx_sync, 2);
}

/* STATUS: overruns as the scheduler counted them, rx_errors the error
 * frames plus the frames the loop rejected (the DBC's meaning), both
 * saturating on the wire. */
static void test_status_adapter_counts(void **state)
{
	struct gyr_can_frame f;
	struct gyr_can_msg m;
	bool found = false;

	(void)state;
	init_loop();
	send_sensor(0, 0.001, 7, 0);
	f = sensor_frame(0, 0.001, 7); /* repeated counter: 1 rejected */
	gyr_loop_rx(&lp, &f, 0);
	f.len = 7; /* bad length: 2 */
	gyr_loop_rx(&lp, &f, 0);
	f.id = 0x555; /* unknown id: 3 */
	gyr_loop_rx(&lp, &f, 0);
	assert_int_equal((int)gyr_loop_rx_rejected(&lp.n), 3);
	gyr_loop_set_adapter_counts(&lp, 42, 4);
	gyr_loop_step(&lp, 0, &out);
	for (unsigned i = 0; i < out.n_frames; i++)
		if (gyr_can_decode(NULL, &out.frames[i], &m) == 0 && m.kind == GYR_CAN_STATUS) {
			assert_int_equal((int)m.u.status.overruns, 42);
			assert_int_equal((int)m.u.status.rx_errors, 3 + 4);
			found = true;
		}
	assert_true(found);
	gyr_loop_set_adapter_counts(&lp, 100000, 1000);
	gyr_loop_step(&lp, MS, &out);
	found = false;
	for (unsigned i = 0; i < out.n_frames; i++)
		if (gyr_can_decode(NULL, &out.frames[i], &m) == 0 && m.kind == GYR_CAN_STATUS) {
			assert_int_equal((int)m.u.status.overruns, 65535);
			assert_int_equal((int)m.u.status.rx_errors, 255);
			found = true;
		}
	assert_true(found);
}

/* Identification excitation: +-excite_A added to the command, held for
 * excite_hold_s, flagged EXCITE, and fed to the observer as part of the
 * current the motor gets.  On the model's own motor (RK4, driven by the
 * applied current) the observer then keeps tracking gamma: its innovation
 * stays at what the sampled measurement leaves (the observer holds gamma
 * over the period) - ten times below that of a loop whose motor gets the
 * same excitation behind the observer's back. */
static double excite_seq[4000];

static double excite_run(bool known, double *peak)
{
	struct gyr_loop_config cfg;
	struct gyr_motor_params mp = { 0.03, 0.2, 12.0, 1.0 }; /* the default model */
	double x[2] = { 0.0, 0.0 }, worst = 0.0;
	char why[200];

	config_status_every_tick(&cfg);
	cfg.excite_A = known ? 0.01 : 0.0;
	cfg.excite_hold_s = 0.02;
	assert_int_equal(gyr_loop_init(&lp, &cfg, why, sizeof why), GYR_OK);
	*peak = 0.0;
	for (unsigned k = 0; k < 4000; k++) {
		double I;

		for (unsigned j = 0; j < 3; j++)
			send_sensor(j, j == 0 ? x[0] : 0.0, (uint8_t)k, k * MS);
		gyr_loop_step(&lp, k * MS, &out);
		if (known)
			excite_seq[k] = lp.ch[0].obs.excite;
		if (k > 500)
			worst = fmax(worst, fabs(out.obs[0].innovation));
		*peak = fmax(*peak, fabs(x[0]));
		I = out.current[0] + (known ? 0.0 : excite_seq[k]);
		assert_int_equal(gyr_plant_motor_step_rk4(&mp, x, 0.0, I, 1e-3, 10), GYR_PLANT_OK);
	}
	return worst;
}

static void test_excitation(void **state)
{
	struct gyr_loop_config cfg;
	double prev[3] = { 0, 0, 0 }, peak, peak_b, known, unknown;
	unsigned plus = 0, blocks = 0, differ = 0;
	char why[200];
	const unsigned hold = 20;

	(void)state;
	config_status_every_tick(&cfg);
	cfg.excite_A = 0.01;
	cfg.excite_hold_s = 0.02;
	assert_int_equal(gyr_loop_init(&lp, &cfg, why, sizeof why), GYR_OK);
	for (unsigned k = 0; k < 4000; k++) {
		for (unsigned j = 0; j < 3; j++)
			send_sensor(j, 0.0, (uint8_t)k, k * MS);
		gyr_loop_step(&lp, k * MS, &out);
		if (k == 0) /* zero estimates: the command is the excitation alone */
			for (unsigned j = 0; j < 3; j++)
				assert_true(fabs(fabs(out.current[j]) - 0.01) < 1e-15);
		for (unsigned j = 0; j < 3; j++) {
			assert_true(status_flags(j) & GYR_CAN_CH_EXCITE);
			assert_true(fabs(fabs(lp.ch[j].obs.excite) - 0.01) < 1e-15);
		}
		if (k % hold == 0) {
			plus += lp.ch[0].obs.excite > 0.0;
			differ += (lp.ch[0].obs.excite > 0.0) != (lp.ch[1].obs.excite > 0.0);
			blocks++;
		} else {
			for (unsigned j = 0; j < 3; j++) /* constant within a block */
				assert_true(fabs(lp.ch[j].obs.excite - prev[j]) < 1e-300);
		}
		for (unsigned j = 0; j < 3; j++)
			prev[j] = lp.ch[j].obs.excite;
	}
	/* balanced and uncorrelated between channels: 200 blocks, 5 sigma */
	assert_true(fabs((double)plus - 0.5 * blocks) < 5.0 * sqrt(0.25 * blocks));
	assert_true(fabs((double)differ - 0.5 * blocks) < 5.0 * sqrt(0.25 * blocks));
	/* the excitation moves the motor (10 mA against the controlled loop's
	 * static stiffness m + chi p1 = 12 + 90 cN*cm/rad: ~1e-4 rad); the
	 * observer fed it follows, one not fed it does not */
	known = excite_run(true, &peak);
	unknown = excite_run(false, &peak_b);
	assert_true(peak > 5e-5 && peak_b > 5e-5);
	assert_true(known < 0.05 * peak);
	assert_true(unknown > 10.0 * known);
	/* off: no flag, nothing added */
	config_status_every_tick(&cfg);
	assert_int_equal(gyr_loop_init(&lp, &cfg, why, sizeof why), GYR_OK);
	for (unsigned j = 0; j < 3; j++)
		send_sensor(j, 0.0, 0, 0);
	gyr_loop_step(&lp, 0, &out);
	assert_false(status_flags(0) & GYR_CAN_CH_EXCITE);
	assert_true(fabs(out.current[0]) < 1e-300);
	/* above the current limit: refused */
	cfg.excite_A = 2.0 * cfg.i_limit_A;
	assert_int_not_equal(gyr_loop_init(&lp, &cfg, why, sizeof why), GYR_OK);
}

int main(void)
{
	const struct CMUnitTest tests[] = {
		cmocka_unit_test(test_excitation),
		cmocka_unit_test(test_closed_loop_through_codec_matches_offline),
		cmocka_unit_test(test_stale_predict_then_zero_then_recover),
		cmocka_unit_test(test_hold_judged_on_the_logged_age),
		cmocka_unit_test(test_stuck_sender),
		cmocka_unit_test(test_divergence_and_superseded),
		cmocka_unit_test(test_rejections_are_counted),
		cmocka_unit_test(test_saturation_flagged),
		cmocka_unit_test(test_schedule_skips_never_bursts),
		cmocka_unit_test(test_sched_cpus_but),
		cmocka_unit_test(test_comp_removes_output_axis_term),
		cmocka_unit_test(test_comp_friction_window_converges),
		cmocka_unit_test(test_comp_circuit_corrects_in_the_plant),
		cmocka_unit_test(test_time_true_steps_keep_control),
		cmocka_unit_test(test_catch_up_keeps_the_damping),
		cmocka_unit_test(test_catch_up_needs_a_sample_on_time),
		cmocka_unit_test(test_supervisor_trips_and_recovers),
		cmocka_unit_test(test_babbling_sensor_is_gated),
		cmocka_unit_test(test_babble_across_an_outage),
		cmocka_unit_test(test_restart_after_outage),
		cmocka_unit_test(test_lost_frames_are_not_a_second_sender),
		cmocka_unit_test(test_step_periods_follow_the_clock),
		cmocka_unit_test(test_tx_schedule),
		cmocka_unit_test(test_comp_circuit_held_correction),
		cmocka_unit_test(test_lsb_below_noise),
		cmocka_unit_test(test_sync_carry_over),
		cmocka_unit_test(test_status_adapter_counts),
	};
	return cmocka_run_group_tests(tests, NULL, NULL);
}
