/*
 * test_ident.c - unit tests of the motor identification (src/core/gyr_ident.c).
 * The data come from sources independent of the fit: the closed-form
 * solution of the underdamped motor under a current held over each period,
 * and the full plant (gyr_plant, RK4) with its seeded noise.
 */
#include <stdarg.h>
#include <stddef.h>
#include <setjmp.h>
#include <stdint.h>
#include <cmocka.h>

#include <math.h>
#include <string.h>

#include "gyr_ident.h"
#include "gyr_plant.h"

#define N_MAX 6000

static double g_gamma[N_MAX], g_cur[N_MAX];

/* A held pseudo-random square wave: +-amp, a new sign every `hold` ticks
 * (bits of a 16-bit Fibonacci LFSR, taps 16 14 13 11). */
static double prbs(unsigned k, unsigned hold, double amp)
{
	static uint16_t lfsr;
	static unsigned last = ~0u;
	unsigned step = k / hold;

	if (k == 0) {
		lfsr = 0xACE1u;
		last = 0;
	}
	while (last < step) {
		unsigned v = lfsr;
		unsigned bit = ((v >> 0) ^ (v >> 2) ^ (v >> 3) ^ (v >> 5)) & 1u;

		lfsr = (uint16_t)((v >> 1) | (bit << 15));
		last++;
	}
	return (lfsr & 1u) ? amp : -amp;
}

/* Closed form of x'' + a x' + b x = u over t (u constant, underdamped):
 * e = x - u/b decays as e^(-s t)(e0 cos wd t + (e0' + s e0)/wd sin wd t). */
static void exact_step(double a, double b, double u, double t, double x[2])
{
	double s = 0.5 * a, wd = sqrt(b - s * s), xs = u / b;
	double e0 = x[0] - xs, ed0 = x[1];
	double ex = exp(-s * t), c = cos(wd * t), sn = sin(wd * t);

	x[0] = xs + ex * (e0 * c + (ed0 + s * e0) / wd * sn);
	x[1] = ex * (ed0 * c - (s * ed0 + b * e0) / wd * sn);
}

struct truth {
	double nJ, mJ, chiJ, MJ, g0, gd0;
};

/* n samples at h of the true motor driven by I[k] held over each period. */
static void make_exact(const struct truth *tr, size_t n, double h, unsigned hold, double amp)
{
	double x[2] = { tr->g0, tr->gd0 };

	for (size_t k = 0; k < n; k++) {
		g_gamma[k] = x[0];
		g_cur[k] = prbs((unsigned)k, hold, amp);
		exact_step(tr->nJ, tr->mJ, tr->MJ - tr->chiJ * g_cur[k], h, x);
	}
}

static void test_exact_data(void **state)
{
	/* +20 % J, -15 % n, +10 % m, -20 % chi against the paper's motor */
	const double J = 0.036, n = 0.17, m = 13.2, chi = 0.8, M = 0.05;
	struct truth tr = { n / J, m / J, chi / J, M / J, 2e-3, -0.05 };
	struct gyr_ident_data d = { g_gamma, g_cur, 3000, 1e-3 };
	struct gyr_ident_result r;
	struct gyr_motor_params fit;
	char why[128];

	(void)state;
	make_exact(&tr, d.n, d.h, 20, 0.01);
	assert_int_equal(gyr_ident_fit(&d, NULL, &r, why, sizeof why), GYR_IDENT_OK);
	assert_true(fabs(r.p[GYR_IDENT_NJ] / tr.nJ - 1.0) < 1e-6);
	assert_true(fabs(r.p[GYR_IDENT_MJ] / tr.mJ - 1.0) < 1e-8);
	assert_true(fabs(r.p[GYR_IDENT_CHIJ] / tr.chiJ - 1.0) < 1e-8);
	assert_true(fabs(r.p[GYR_IDENT_LOADJ] / tr.MJ - 1.0) < 1e-6);
	assert_true(fabs(r.p[GYR_IDENT_G0] - tr.g0) < 1e-9);
	assert_true(fabs(r.p[GYR_IDENT_GD0] - tr.gd0) < 1e-7);
	assert_true(r.rms_residual < 1e-10);
	assert_int_equal(r.used, 3000);
	/* wn and zeta of the fitted motor, from the closed-form definitions */
	assert_true(fabs(r.wn - sqrt(m / J)) < 1e-6);
	assert_true(fabs(r.zeta - n / (2.0 * sqrt(m * J))) < 1e-6);
	/* only the ratios: at the true J the motor itself comes back */
	assert_int_equal(gyr_ident_motor(&r, J, &fit), 0);
	assert_true(fabs(fit.n - n) < 1e-6 && fabs(fit.m - m) < 1e-6 &&
		    fabs(fit.chi - chi) < 1e-6);
	assert_int_equal(gyr_ident_motor(&r, 0.0, &fit), -1);

	/* samples missing (NaN) are left out, the simulation runs through */
	for (size_t k = 100; k < 3000; k += 7)
		g_gamma[k] = (double)NAN;
	assert_int_equal(gyr_ident_fit(&d, NULL, &r, why, sizeof why), GYR_IDENT_OK);
	assert_true(r.used < 3000 - 400);
	assert_true(fabs(r.p[GYR_IDENT_MJ] / tr.mJ - 1.0) < 1e-8);
	assert_true(fabs(r.p[GYR_IDENT_CHIJ] / tr.chiJ - 1.0) < 1e-8);
}

/* The full plant (motor 0, body at rest, a load step at t = 0) with the
 * simulator's gamma noise: each estimate within its interval (2 half-widths,
 * about 4 standard errors), the interval tight (< 1 %), the residual the
 * noise. */
static void test_plant_noisy(void **state)
{
	const double J = 0.024, n = 0.23, m = 10.0, chi = 1.2, M = 0.12, std = 2e-5;
	const double truev[4] = { n / J, m / J, chi / J, M / J };
	const struct gyr_plant_meas_cfg mc = { 0.0, std, 0.0, 0.0 };
	struct gyr_plant_params p;
	struct gyr_plant_state s;
	struct gyr_plant_input in;
	struct gyr_plant_rng rng;
	struct gyr_ident_data d = { g_gamma, g_cur, 5000, 1e-3 };
	struct gyr_ident_result r;
	char why[128];

	(void)state;
	assert_int_equal(gyr_plant_params_default(&p), GYR_PLANT_OK);
	p.motor[0].J = J;
	p.motor[0].n = n;
	p.motor[0].m = m;
	p.motor[0].chi = chi;
	p.dist[0].step_amp = M;
	p.dist[0].step_time = 0.0;
	assert_int_equal(gyr_plant_state_init(&s, 0.0), GYR_PLANT_OK);
	memset(&in, 0, sizeof in);
	gyr_plant_rng_seed(&rng, 7);
	for (size_t k = 0; k < d.n; k++) {
		struct gyr_plant_meas me;

		assert_int_equal(gyr_plant_measure(&p, &s, &mc, &rng, &me), GYR_PLANT_OK);
		g_gamma[k] = me.gamma[0];
		g_cur[k] = in.I_ctl[0] = prbs((unsigned)k, 20, 0.02);
		assert_int_equal(gyr_plant_step(&p, &s, &in, NULL, 1e-3, 10), GYR_PLANT_OK);
	}
	assert_int_equal(gyr_ident_fit(&d, NULL, &r, why, sizeof why), GYR_IDENT_OK);
	for (unsigned i = 0; i < 4; i++) {
		assert_true(fabs(r.p[i] - truev[i]) < 2.0 * r.ci95[i]);
		assert_true(r.ci95[i] < 0.01 * truev[i]);
		assert_false(r.weak_p[i]);
	}
	assert_false(r.weak);
	assert_true(fabs(r.rms_residual / std - 1.0) < 0.05);

	/* the same with a hundredth of the excitation: flagged as weak */
	gyr_plant_state_init(&s, 0.0);
	gyr_plant_rng_seed(&rng, 7);
	p.dist[0].step_amp = 0.0012;
	for (size_t k = 0; k < d.n; k++) {
		struct gyr_plant_meas me;

		assert_int_equal(gyr_plant_measure(&p, &s, &mc, &rng, &me), GYR_PLANT_OK);
		g_gamma[k] = me.gamma[0];
		g_cur[k] = in.I_ctl[0] = prbs((unsigned)k, 20, 0.0002);
		assert_int_equal(gyr_plant_step(&p, &s, &in, NULL, 1e-3, 10), GYR_PLANT_OK);
	}
	assert_int_equal(gyr_ident_fit(&d, NULL, &r, why, sizeof why), GYR_IDENT_OK);
	assert_true(r.weak);
}

/* Two halves fitted apart and combined against the whole: the combination
 * is within the intervals of the whole's fit, its half-widths close to the
 * whole's (the information adds up), and the second half's initial state
 * is its own. */
static void test_combine_runs(void **state)
{
	const double J = 0.024, n = 0.23, m = 10.0, chi = 1.2, std = 2e-5;
	const struct gyr_plant_meas_cfg mc = { 0.0, std, 0.0, 0.0 };
	struct gyr_plant_params p;
	struct gyr_plant_state s;
	struct gyr_plant_input in;
	struct gyr_plant_rng rng;
	struct gyr_ident_data whole = { g_gamma, g_cur, 6000, 1e-3 };
	struct gyr_ident_data half[2] = { { g_gamma, g_cur, 3000, 1e-3 },
					  { g_gamma + 3000, g_cur + 3000, 3000, 1e-3 } };
	struct gyr_ident_result rw, rh[2], rc;
	char why[128];

	(void)state;
	gyr_plant_params_default(&p);
	p.motor[0].J = J;
	p.motor[0].n = n;
	p.motor[0].m = m;
	p.motor[0].chi = chi;
	p.dist[0].step_amp = 0.12;
	gyr_plant_state_init(&s, 0.0);
	memset(&in, 0, sizeof in);
	gyr_plant_rng_seed(&rng, 11);
	for (size_t k = 0; k < whole.n; k++) {
		struct gyr_plant_meas me;

		assert_int_equal(gyr_plant_measure(&p, &s, &mc, &rng, &me), GYR_PLANT_OK);
		g_gamma[k] = me.gamma[0];
		g_cur[k] = in.I_ctl[0] = prbs((unsigned)k, 50, 0.01);
		assert_int_equal(gyr_plant_step(&p, &s, &in, NULL, 1e-3, 10), GYR_PLANT_OK);
	}
	assert_int_equal(gyr_ident_fit(&whole, NULL, &rw, why, sizeof why), GYR_IDENT_OK);
	for (unsigned h = 0; h < 2; h++)
		assert_int_equal(gyr_ident_fit(&half[h], NULL, &rh[h], why, sizeof why),
				 GYR_IDENT_OK);
	assert_int_equal(gyr_ident_combine(rh, 2, &rc), 0);
	for (unsigned i = 0; i < 4; i++) {
		assert_true(fabs(rc.p[i] - rw.p[i]) < rw.ci95[i]);
		assert_true(rc.ci95[i] < 1.3 * rw.ci95[i] && rc.ci95[i] > 0.7 * rw.ci95[i]);
		assert_true(rc.ci95[i] < rh[0].ci95[i] && rc.ci95[i] < rh[1].ci95[i]);
	}
	assert_int_equal(rc.used, 6000);
	/* the second half starts where the plant was at t = 3 s */
	assert_true(fabs(rh[1].p[GYR_IDENT_G0] - g_gamma[3000]) < 5.0 * std);
	assert_int_equal(gyr_ident_combine(rh, 0, &rc), -1);
	rh[1].ci95[0] = 0.0;
	assert_int_equal(gyr_ident_combine(rh, 2, &rc), -1);
}

static void test_bad_input(void **state)
{
	struct truth tr = { 6.0, 400.0, 30.0, 4.0, 0.0, 0.0 };
	struct gyr_ident_data d = { g_gamma, g_cur, 1000, 1e-3 };
	struct gyr_ident_result r;
	char why[128] = "";

	(void)state;
	make_exact(&tr, d.n, d.h, 20, 0.01);
	assert_int_equal(gyr_ident_fit(NULL, NULL, &r, why, sizeof why), GYR_IDENT_EINVAL);
	assert_int_equal(gyr_ident_fit(&d, NULL, NULL, why, sizeof why), GYR_IDENT_EINVAL);
	d.h = 0.0;
	assert_int_equal(gyr_ident_fit(&d, NULL, &r, why, sizeof why), GYR_IDENT_EINVAL);
	d.h = (double)NAN;
	assert_int_equal(gyr_ident_fit(&d, NULL, &r, NULL, 0), GYR_IDENT_EINVAL);
	d.h = 1e-3;
	d.n = GYR_IDENT_MIN_SAMPLES - 1u;
	assert_int_equal(gyr_ident_fit(&d, NULL, &r, why, sizeof why), GYR_IDENT_EINVAL);
	d.n = 1000;
	g_cur[500] = (double)INFINITY;
	assert_int_equal(gyr_ident_fit(&d, NULL, &r, why, sizeof why), GYR_IDENT_EINVAL);
	assert_true(strlen(why) > 0);
	/* never driven: chi/J is not determined */
	for (size_t k = 0; k < d.n; k++)
		g_cur[k] = 0.0;
	tr.g0 = 1e-3;
	{
		double x[2] = { tr.g0, 0.0 };

		for (size_t k = 0; k < d.n; k++) {
			g_gamma[k] = x[0];
			exact_step(tr.nJ, tr.mJ, tr.MJ, d.h, x);
		}
	}
	assert_int_equal(gyr_ident_fit(&d, NULL, &r, why, sizeof why), GYR_IDENT_ESINGULAR);
	/* nothing at all */
	for (size_t k = 0; k < d.n; k++)
		g_gamma[k] = 0.0;
	assert_int_equal(gyr_ident_fit(&d, NULL, &r, why, sizeof why), GYR_IDENT_ESINGULAR);
	/* all samples missing */
	for (size_t k = 0; k < d.n; k++)
		g_gamma[k] = (double)NAN;
	assert_int_equal(gyr_ident_fit(&d, NULL, &r, why, sizeof why), GYR_IDENT_EINVAL);
}

int main(void)
{
	const struct CMUnitTest tests[] = {
		cmocka_unit_test(test_exact_data),
		cmocka_unit_test(test_plant_noisy),
		cmocka_unit_test(test_combine_runs),
		cmocka_unit_test(test_bad_input),
	};

	return cmocka_run_group_tests(tests, NULL, NULL);
}
