/*
 * test_baseline.c - the cycle benchmark's RK4 baseline (bench/baseline.c)
 * computes what gyrod computes: fed the same SENSOR frames, its observers,
 * integrated by RK4 from the continuous model, agree with gyrod's
 * zero-order-hold observers to BASE_AGREE_MAX, and it publishes the same
 * rates.  A ratio in `make bench` rests on this (bench/report.py prints
 * INVALID where the measured agreement exceeds the bound).
 *
 * The disagreement of a baseline that misses its samples (it once read the
 * channel's last used sample, which gyr_loop_rx no longer sets) is checked
 * too, so the bound is known to catch it.
 */
#include <math.h>
#include <setjmp.h>
#include <stdbool.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#include <cmocka.h>

#include "baseline.h"
#include "gyr_can.h"
#include "gyr_loop.h"

#define CYCLES 3000u

static struct gyr_loop lp;
static struct gyr_loop_output out;
static struct base_loop base;
static unsigned rates_compared; /* ticks where both sent RATE */
static double rate_diff;        /* the largest difference of their rates */

/* The RATE frame of a tick's frames, decoded; false when there is none. */
static bool rate_of(const struct gyr_can_frame *f, unsigned n, struct gyr_can_msg *m)
{
	for (unsigned i = 0; i < n; i++)
		if (f[i].id == GYR_CAN_ID_RATE)
			return gyr_can_decode(NULL, &f[i], m) == 0;
	return false;
}

/* Channel j's sample at cycle k: hunting-like, two sines. */
static void frames_at(uint64_t k, struct gyr_can_frame f[GYR_LOOP_CHANNELS])
{
	const double pi = 3.14159265358979323846;
	double t = (double)k * 1e-3;

	for (unsigned j = 0; j < GYR_LOOP_CHANNELS; j++) {
		struct gyr_can_sensor s = {
			.tr_current_A = 2e-4 * sin(2.0 * pi * 3.0 * t + 0.7 * j),
			.gamma_rad = 8e-3 * sin(2.0 * pi * 5.0 * t + 0.7 * j) +
				     1.5e-3 * sin(2.0 * pi * 37.0 * t),
			.counter = (uint8_t)k,
		};
		assert_int_equal(gyr_can_encode_sensor(NULL, j, &s, &f[j]), 0);
	}
}

/* Largest |x_gyrod - x_base| / max |x_gyrod| per state, over all channels;
 * starve: the baseline gets no frames (a baseline that misses its samples). */
static void run(bool starve, double rel[3], double xmax[3])
{
	struct gyr_loop_config cfg;
	char why[256];
	double dmax[3] = { 0 };

	gyr_loop_config_default(&cfg);
	assert_int_equal(gyr_loop_init(&lp, &cfg, why, sizeof why), GYR_OK);
	assert_int_equal(base_loop_init(&base, &cfg, why, sizeof why), 0);
	xmax[0] = xmax[1] = xmax[2] = 0.0;
	rates_compared = 0;
	rate_diff = 0.0;
	for (uint64_t k = 0; k < CYCLES; k++) {
		struct gyr_can_frame f[GYR_LOOP_CHANNELS];
		uint64_t now = k * 1000000u;

		frames_at(k, f);
		for (unsigned j = 0; j < GYR_LOOP_CHANNELS; j++)
			gyr_loop_rx(&lp, &f[j], now);
		gyr_loop_step(&lp, now, &out);
		base_loop_cycle(&base, f, starve ? 0u : GYR_LOOP_CHANNELS, now);
		{
			struct gyr_can_msg g, b;
			bool hg = rate_of(out.frames, out.n_frames, &g);

			/* both send RATE on the same ticks */
			assert_int_equal(hg, rate_of(base.frames, base.n_frames, &b));
			if (hg) {
				rates_compared++;
				for (unsigned a = 0; a < 3; a++)
					rate_diff = fmax(rate_diff, fabs(g.u.rate.v[a] - b.u.rate.v[a]));
			}
		}
		for (unsigned j = 0; j < GYR_LOOP_CHANNELS; j++)
			for (unsigned r = 0; r < 3; r++) {
				double a = lp.ch[j].obs.x[r], b = base.bc[j].x[r];
				dmax[r] = fmax(dmax[r], fabs(a - b));
				xmax[r] = fmax(xmax[r], fabs(a));
			}
	}
	for (unsigned r = 0; r < 3; r++)
		rel[r] = dmax[r] / xmax[r];
}

static void test_agrees(void **state)
{
	double rel[3], xmax[3];

	(void)state;
	run(false, rel, xmax);
	/* the observers track the input (gamma peaks near 9.5e-3 rad) */
	assert_true(xmax[0] > 5e-3 && xmax[0] < 2e-2);
	assert_true(xmax[1] > 0.0 && xmax[2] > 0.0);
	for (unsigned r = 0; r < 3; r++)
		assert_true(rel[r] < BASE_AGREE_MAX);
}

static void test_same_rates(void **state)
{
	double rel[3], xmax[3];

	(void)state;
	run(false, rel, xmax);
	/* RATE at its default 100 Hz: every 10th of the 3000 ticks, the same
	 * k_d i / H_nom on both sides */
	assert_int_equal(rates_compared, CYCLES / 10u);
	assert_true(rate_diff < 1e-12);
}

static void test_starved_disagrees(void **state)
{
	double rel[3], xmax[3];

	(void)state;
	run(true, rel, xmax);
	for (unsigned r = 0; r < 3; r++)
		assert_true(rel[r] > 0.5);
}

int main(void)
{
	const struct CMUnitTest tests[] = {
		cmocka_unit_test(test_agrees),
		cmocka_unit_test(test_same_rates),
		cmocka_unit_test(test_starved_disagrees),
	};
	return cmocka_run_group_tests(tests, NULL, NULL);
}
