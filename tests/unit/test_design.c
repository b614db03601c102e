/*
 * test_design.c - gains, poles, separation, discretisation and the paper's
 * run, each checked against an independent derivation: fractions worked by
 * hand, characteristic polynomials expanded by hand and compared through a
 * determinant computed here (not by the code under test), closed forms, and
 * a fine-step RK4 reference.
 */
#include <complex.h>
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#include <cmocka.h>

#include "gyr_design.h"
#include "gyr_observer.h"
#include "gyr_sim.h"

#define IM ((double complex)_Complex_I)
#define J0 0.03
#define N0 0.2
#define M0 12.0
#define CHI0 1.0

static void assert_close(double got, double want, double tol)
{
	if (!(fabs(got - want) <= tol))
		fail_msg("got %.15g, want %.15g (tol %.3g)", got, want, tol);
}

/* det(s I - a) of an n x n real matrix at complex s, by Gaussian elimination
 * with partial pivoting: written here so the test does not lean on gyr_mat. */
static double complex det_si_minus(unsigned n, double a[][6], double complex s)
{
	double complex m[6][6], det = 1.0;

	for (unsigned i = 0; i < n; i++)
		for (unsigned j = 0; j < n; j++)
			m[i][j] = (i == j ? s : 0.0) - a[i][j];
	for (unsigned c = 0; c < n; c++) {
		unsigned p = c;
		for (unsigned r = c + 1; r < n; r++)
			if (cabs(m[r][c]) > cabs(m[p][c]))
				p = r;
		if (p != c) {
			for (unsigned j = 0; j < n; j++) {
				double complex t = m[c][j];
				m[c][j] = m[p][j];
				m[p][j] = t;
			}
			det = -det;
		}
		det *= m[c][c];
		if (!(cabs(m[c][c]) > 0.0))
			return 0.0;
		for (unsigned r = c + 1; r < n; r++) {
			double complex f = m[r][c] / m[c][c];
			for (unsigned j = c; j < n; j++)
				m[r][j] -= f * m[c][j];
		}
	}
	return det;
}

static double complex horner(const double *c, unsigned deg, double complex s)
{
	double complex v = c[deg];
	for (unsigned i = deg; i-- > 0;)
		v = v * s + c[i];
	return v;
}

static void paper_gains(struct gyr_design_spec *spec, struct gyr_gains *g)
{
	gyr_design_spec_default(spec);
	assert_int_equal(gyr_design_gains(spec, g, NULL, 0), GYR_OK);
}

/* k1 = 4/T - n/J = 80 - 20/3 = 220/3; k2 = 8/T^2 - m/J - 4n/(TJ) + n^2/J^2
 * = 3200 - 400 - 1600/3 + 400/9 = 20800/9; k3 = 8/T^3 = 64000;
 * p1 = (2500*0.03 - 12)/1 = 63; p2 = (100*0.03 - 0.2)/1 = 2.8. */
static void test_paper_gains_by_hand(void **state)
{
	struct gyr_design_spec spec;
	struct gyr_gains g;

	(void)state;
	paper_gains(&spec, &g);
	assert_close(g.k1, 220.0 / 3.0, 1e-12);
	assert_close(g.k2, 20800.0 / 9.0, 1e-9);
	assert_close(g.k3, 64000.0, 1e-9);
	assert_close(g.p1, 63.0, 1e-12);
	assert_close(g.p2, 2.8, 1e-12);
	/* The paper's printed k2 (with -n^2/J^2) would be 80/9 = 8.9 lower. */
	assert_true(fabs(g.k2 - (3200.0 - 400.0 - 1600.0 / 3.0 - 400.0 / 9.0)) > 88.0);
}

/* The observer error matrix A - l c (paper eq. 15) for model (J, n, m). */
static void error_matrix(const struct gyr_design_spec *s, const struct gyr_gains *g,
			 double a[][6])
{
	const struct gyr_motor_params *p = &s->model;
	double e[3][3] = {
		{ -g->k1, 1.0, 0.0 },
		{ -p->m / p->J - g->k2, -p->n / p->J, 1.0 },
		{ -g->k3, 0.0, 0.0 },
	};
	for (unsigned i = 0; i < 3; i++)
		for (unsigned j = 0; j < 3; j++)
			a[i][j] = e[i][j];
}

/* Each form's roots are the error matrix's eigenvalues: det(sI - (A - lc))
 * vanishes at every root given by the closed forms below. */
static void test_observer_poles_every_form(void **state)
{
	const double T = 0.05, w = 1.0 / T, r3 = sqrt(3.0);
	struct {
		enum gyr_form form;
		double complex root[3];
	} cases[] = {
		{ GYR_FORM_PAPER, { -2.0 / T, (-1.0 - IM * r3) / T, (-1.0 + IM * r3) / T } },
		{ GYR_FORM_BINOMIAL, { -w, -w, -w } },
		{ GYR_FORM_BUTTERWORTH, { -w, w * (-0.5 - IM * r3 / 2), w * (-0.5 + IM * r3 / 2) } },
	};
	(void)state;
	for (unsigned c = 0; c < sizeof cases / sizeof cases[0]; c++) {
		struct gyr_design_spec spec;
		struct gyr_gains g;
		double a[6][6] = { { 0 } };

		gyr_design_spec_default(&spec);
		spec.observer_form = cases[c].form;
		spec.model.n = 0.35; /* off the paper's value so n-terms matter */
		assert_int_equal(gyr_design_gains(&spec, &g, NULL, 0), GYR_OK);
		error_matrix(&spec, &g, a);
		for (unsigned k = 0; k < 3; k++) {
			double complex d = det_si_minus(3, a, cases[c].root[k]);
			/* scale: |s|^3 ~ 8e5 for the paper form */
			assert_true(cabs(d) < 1e-7 * pow(cabs(cases[c].root[k]), 3.0));
		}
		/* and the code's reported poles are those roots */
		for (unsigned k = 0; k < 3; k++) {
			double best = INFINITY;
			for (unsigned q = 0; q < 3; q++)
				best = fmin(best, cabs(g.observer_poles[k] - cases[c].root[q]));
			assert_true(best < 1e-4 * cabs(cases[c].root[k]));
		}
	}
	/* ITAE: s^3 + 1.75 w s^2 + 2.15 w^2 s + w^3; compare det at 4 points */
	{
		struct gyr_design_spec spec;
		struct gyr_gains g;
		double a[6][6] = { { 0 } };
		double itae[4] = { w * w * w, 2.15 * w * w, 1.75 * w, 1.0 };
		double complex pts[4] = { 1.0, -7.0 + 3.0 * IM, 11.0 * IM, -40.0 };

		gyr_design_spec_default(&spec);
		spec.observer_form = GYR_FORM_ITAE;
		assert_int_equal(gyr_design_gains(&spec, &g, NULL, 0), GYR_OK);
		error_matrix(&spec, &g, a);
		for (unsigned k = 0; k < 4; k++) {
			double complex want = horner(itae, 3, pts[k]);
			assert_true(cabs(det_si_minus(3, a, pts[k]) - want) < 1e-9 * cabs(want));
		}
	}
}

/* Separation (paper eq. 13): the 5x5 closed loop of motor, observer and
 * control has det(sI - A) = (s^2 + 100 s + 2500)(s^3 + 80 s^2 + 3200 s + 64000),
 * the product expanded by hand; two degree-5 monic polynomials that agree at
 * 6 points are equal. */
static void test_separation_principle(void **state)
{
	struct gyr_design_spec spec;
	struct gyr_gains g;
	const double J = J0, n = N0, m = M0, chi = CHI0;
	/* (s^2+100s+2500)(s^3+80s^2+3200s+64000):
	 * s^5 + 180 s^4 + (3200+8000+2500) s^3 + (64000+320000+200000) s^2
	 * + (6400000+8000000) s + 160000000 */
	const double want[6] = { 160000000.0, 14400000.0, 584000.0, 13700.0, 180.0, 1.0 };
	const double complex pts[6] = { 0.0, 1.0, -10.0 + 5.0 * IM, 20.0 * IM, -100.0, 3.0 - 60.0 * IM };
	double a[6][6] = { { 0 } };

	(void)state;
	paper_gains(&spec, &g);
	/* states X1, X2, X1o, X2o, X3o; eq. 12 with I = p1 X1o + p2 X2o */
	a[0][1] = 1.0;
	a[1][0] = -m / J;
	a[1][1] = -n / J;
	a[1][2] = -chi * g.p1 / J;
	a[1][3] = -chi * g.p2 / J;
	a[2][0] = g.k1;
	a[2][2] = -g.k1;
	a[2][3] = 1.0;
	a[3][0] = g.k2;
	a[3][2] = -m / J - g.k2 - chi * g.p1 / J;
	a[3][3] = -n / J - chi * g.p2 / J;
	a[3][4] = 1.0;
	a[4][0] = g.k3;
	a[4][2] = -g.k3;
	for (unsigned k = 0; k < 6; k++) {
		double complex w = horner(want, 5, pts[k]);
		double complex d = det_si_minus(5, a, pts[k]);
		assert_true(cabs(d - w) <= 1e-9 * fmax(cabs(w), 1.0));
	}
}

/* Ackermann's formula agrees with the closed-form gains (two independent
 * routes to the same poles). */
static void test_ackermann_matches_closed_form(void **state)
{
	struct gyr_design_spec spec;
	struct gyr_gains g;
	struct gyr_mat a, b, c, a2, b2, k, l;
	double obs[4], ctl[3];

	(void)state;
	paper_gains(&spec, &g);
	gyr_design_model(&spec.model, &a, &b, &c);
	assert_int_equal(gyr_form_poly(GYR_FORM_PAPER, 3, 1.0 / spec.T, obs), GYR_OK);
	assert_int_equal(gyr_ackermann_observer(&a, &c, obs, &l), GYR_OK);
	assert_close(l.a[0][0], g.k1, 1e-9);
	assert_close(l.a[1][0], g.k2, 1e-7);
	assert_close(l.a[2][0], g.k3, 1e-6);

	/* The current enters as -chi I / J: with u = I, A - (-b) K. */
	gyr_mat_zero(&a2, 2, 2);
	a2.a[0][1] = 1.0;
	a2.a[1][0] = -M0 / J0;
	a2.a[1][1] = -N0 / J0;
	gyr_mat_zero(&b2, 2, 1);
	b2.a[1][0] = CHI0 / J0;
	assert_int_equal(gyr_form_poly(GYR_FORM_BINOMIAL, 2, spec.w0, ctl), GYR_OK);
	assert_int_equal(gyr_ackermann(&a2, &b2, ctl, &k), GYR_OK);
	assert_close(k.a[0][0], g.p1, 1e-9);
	assert_close(k.a[0][1], g.p2, 1e-9);

	/* uncontrollable pair -> refused */
	b2.a[1][0] = 0.0;
	assert_int_equal(gyr_ackermann(&a2, &b2, ctl, &k), GYR_ESINGULAR);
}

static void test_control_forms(void **state)
{
	struct gyr_design_spec spec;
	struct gyr_gains g;

	(void)state;
	gyr_design_spec_default(&spec);
	spec.control_form = GYR_FORM_BUTTERWORTH;
	assert_int_equal(gyr_design_gains(&spec, &g, NULL, 0), GYR_OK);
	/* s^2 + sqrt2 w0 s + w0^2: p2 = (sqrt2*50*0.03 - 0.2), p1 = 63 */
	assert_close(g.p1, 63.0, 1e-12);
	assert_close(g.p2, sqrt(2.0) * 1.5 - 0.2, 1e-12);
	assert_close(creal(g.control_poles[0]), -50.0 / sqrt(2.0), 1e-9);
	assert_close(fabs(cimag(g.control_poles[0])), 50.0 / sqrt(2.0), 1e-9);
	spec.control_form = GYR_FORM_ITAE;
	assert_int_equal(gyr_design_gains(&spec, &g, NULL, 0), GYR_OK);
	assert_close(g.p2, 1.4 * 1.5 - 0.2, 1e-12);
}

static void test_rejects_bad_parameters(void **state)
{
	struct gyr_design_spec base, s;
	struct gyr_gains g = { 0 };
	char why[128];
	double bad[] = { 0.0, -1.0, NAN, INFINITY };

	(void)state;
	gyr_design_spec_default(&base);
	for (unsigned i = 0; i < 4; i++) {
		s = base;
		s.model.J = bad[i];
		assert_int_equal(gyr_design_gains(&s, &g, why, sizeof why), GYR_EINVAL);
		s = base;
		s.T = bad[i];
		assert_int_equal(gyr_design_gains(&s, &g, why, sizeof why), GYR_EINVAL);
		s = base;
		s.w0 = bad[i];
		assert_int_equal(gyr_design_gains(&s, &g, why, sizeof why), GYR_EINVAL);
		s = base;
		s.model.m = bad[i];
		assert_int_equal(gyr_design_gains(&s, &g, why, sizeof why), GYR_EINVAL);
	}
	s = base;
	s.model.chi = 0.0;
	assert_int_equal(gyr_design_gains(&s, &g, why, sizeof why), GYR_EINVAL);
	assert_non_null(strstr(why, "chi"));
	s = base;
	s.model.n = -0.1;
	assert_int_equal(gyr_design_gains(&s, &g, why, sizeof why), GYR_EINVAL);
	s = base;
	s.control_form = GYR_FORM_PAPER;
	assert_int_equal(gyr_design_gains(&s, &g, why, sizeof why), GYR_EINVAL);
	assert_true(!(fabs(g.k1) > 0.0) && !(fabs(g.p1) > 0.0)); /* untouched: never gains */
}

/* The ZOH step equals the continuous observer, integrated here by RK4 at
 * h/2000 with the inputs held over each period. */
static void obs_deriv(const struct gyr_design_spec *s, const struct gyr_gains *g, const double *x,
		      double y, double i, double *dx)
{
	const struct gyr_motor_params *p = &s->model;
	double e = y - x[0];
	dx[0] = x[1] + g->k1 * e;
	dx[1] = x[2] - p->n / p->J * x[1] - p->m / p->J * x[0] - p->chi * i / p->J + g->k2 * e;
	dx[2] = g->k3 * e;
}

static void test_discrete_step_matches_rk4(void **state)
{
	struct gyr_design_spec spec;
	struct gyr_gains g;
	struct gyr_discrete d;
	struct gyr_observer obs;
	struct gyr_observer_out out;
	const double h = 1e-3;
	double x[3] = { 0 }, maxerr = 0.0, maxval = 0.0;

	(void)state;
	paper_gains(&spec, &g);
	assert_int_equal(gyr_design_discretize(&spec, &g, h, &d, NULL, 0), GYR_OK);
	gyr_observer_init(&obs, &d, 0.0);
	for (unsigned k = 0; k < 300; k++) {
		double y = 0.01 * sin(0.05 * k) + 0.002 * cos(0.31 * k);
		double i = gyr_observer_step(&obs, y, &out);
		double want_i = g.p1 * x[0] + g.p2 * x[1];
		assert_close(i, want_i, 1e-12 + 1e-9 * fabs(want_i));
		for (unsigned f = 0; f < 2000; f++) {
			const double dt = h / 2000.0;
			double k1[3], k2[3], k3[3], k4[3], t[3];
			obs_deriv(&spec, &g, x, y, i, k1);
			for (unsigned r = 0; r < 3; r++)
				t[r] = x[r] + 0.5 * dt * k1[r];
			obs_deriv(&spec, &g, t, y, i, k2);
			for (unsigned r = 0; r < 3; r++)
				t[r] = x[r] + 0.5 * dt * k2[r];
			obs_deriv(&spec, &g, t, y, i, k3);
			for (unsigned r = 0; r < 3; r++)
				t[r] = x[r] + dt * k3[r];
			obs_deriv(&spec, &g, t, y, i, k4);
			for (unsigned r = 0; r < 3; r++)
				x[r] += dt / 6.0 * (k1[r] + 2 * k2[r] + 2 * k3[r] + k4[r]);
		}
		for (unsigned r = 0; r < 3; r++) {
			maxerr = fmax(maxerr, fabs(obs.x[r] - x[r]) / (1.0 + fabs(x[r])));
			maxval = fmax(maxval, fabs(x[r]));
		}
	}
	assert_true(maxval > 1.0);   /* the inputs really moved the estimates */
	assert_true(maxerr < 1e-10);
}

/* Sampled-data design check: the period rule and the margin rule. */
static void test_discretize_refuses_long_period(void **state)
{
	struct gyr_design_spec spec;
	struct gyr_gains g;
	struct gyr_discrete d;
	char why[256];

	(void)state;
	paper_gains(&spec, &g);
	assert_int_equal(gyr_design_discretize(&spec, &g, 1e-3, &d, why, sizeof why), GYR_OK);
	assert_true(d.rho < d.rho_limit && d.rho < 1.0);
	/* fastest pole 50 rad/s: h = 20 ms gives h*|s| = 1 > 0.5 */
	assert_int_equal(gyr_design_discretize(&spec, &g, 0.02, &d, why, sizeof why), GYR_EPERIOD);
	assert_non_null(strstr(why, "too long"));
	assert_int_equal(gyr_design_discretize(&spec, &g, NAN, &d, why, sizeof why), GYR_EINVAL);
	assert_int_equal(gyr_design_discretize(&spec, &g, -1e-3, &d, why, sizeof why), GYR_EINVAL);
	/* At small h the sampled loop's poles approach exp(s_i h) of the design:
	 * the radius is within O(h) of exp(-20 h) (the slowest design pole). */
	assert_int_equal(gyr_design_discretize(&spec, &g, 1e-4, &d, why, sizeof why), GYR_OK);
	assert_close(d.rho, exp(-20.0 * 1e-4), 2e-4);
}

/* The paper's run: peaks, ratios, X3 -> M/J = 4 and the cost of sampling. */
static void test_paper_run(void **state)
{
	struct gyr_sim_config cfg;
	struct gyr_sim_summary c, s1, s10;

	(void)state;
	gyr_sim_config_default(&cfg);
	assert_int_equal(gyr_sim_paper(&cfg, NULL, NULL, &c, NULL, 0), GYR_OK);
	/* Open loop: zeta = n/(2 sqrt(mJ)) = 1/6, peak = M/m (1 + exp(-pi zeta/
	 * sqrt(1 - zeta^2))) = 0.01 (1 + exp(-pi/sqrt(35))) = 0.0158799 */
	assert_close(c.peak_gamma_ol, 0.01 * (1.0 + exp(-M_PI / sqrt(35.0))), 2e-7);
	assert_true(c.ratio_gamma > 3.6 && c.ratio_gamma < 3.9);
	assert_true(c.ratio_gammadot > 1.7 && c.ratio_gammadot < 1.95);
	assert_close(c.x3_final, 0.12 / 0.03, 1e-6);

	cfg.rate_hz = 1000.0;
	assert_int_equal(gyr_sim_paper(&cfg, NULL, NULL, &s1, NULL, 0), GYR_OK);
	assert_close(s1.x3_final, 4.0, 1e-6);
	assert_true(s1.sampling_error > 0.005 && s1.sampling_error < 0.025);
	cfg.rate_hz = 10000.0;
	assert_int_equal(gyr_sim_paper(&cfg, NULL, NULL, &s10, NULL, 0), GYR_OK);
	/* first-order in h: ten times the rate, about a tenth of the error */
	assert_true(s10.sampling_error < 0.15 * s1.sampling_error);
	assert_true(s10.sampling_error > 0.05 * s1.sampling_error);
}

/* The delay analysis (a polynomial's roots) against the time domain: the
 * sampled loop simulated with the motor's RK4 and the command held d ticks
 * late.  Its error from the final value shrinks or grows per tick by the
 * largest |root| of z^d den_G den_C - num_G num_C. */
struct envelope {
	double fin, m0, m1;
};

static void on_row_envelope(void *ctx, const struct gyr_sim_row *r)
{
	struct envelope *e = ctx;
	double x = fabs(r->gamma - e->fin);
	if (r->t >= 1.0 && r->t < 1.2)
		e->m0 = fmax(e->m0, x);
	if (r->t >= 2.5 && r->t < 2.7)
		e->m1 = fmax(e->m1, x);
}

static double measured_rho(unsigned delay, const struct gyr_gains *g)
{
	struct gyr_sim_config cfg;
	struct gyr_sim_summary s;
	struct envelope e = { 0.0, 0.0, 0.0 };

	gyr_sim_config_default(&cfg);
	cfg.rate_hz = 1000.0;
	cfg.duration = 2.8;
	cfg.delay_ticks = delay;
	e.fin = cfg.M / (cfg.plant.m + cfg.plant.chi * g->p1);
	assert_int_equal(gyr_sim_paper(&cfg, on_row_envelope, &e, &s, NULL, 0), GYR_OK);
	assert_true(e.m0 > 1e-6); /* well above rounding: the rate is measurable */
	return pow(e.m1 / e.m0, 1.0 / 1500.0); /* 1.5 s = 1500 ticks apart */
}

/* The loop with its commands late, from the state-space loop (the commands
 * in flight as states), against the transfer-function polynomial
 * z^d den_G den_C - num_G num_C where that is well conditioned, and against
 * the frequency-response margin: one period late is stable exactly when the
 * critical delay exceeds one period. */
static void test_late_rho(void **state)
{
	struct gyr_design_spec spec;
	struct gyr_gains g;
	struct gyr_discrete d;
	struct gyr_delay_margin dm;
	double ss, poly;

	(void)state;
	gyr_design_spec_default(&spec);
	assert_int_equal(gyr_design_gains(&spec, &g, NULL, 0), GYR_OK);
	const double rates[] = { 100.0, 101.0, 102.0, 120.0, 200.0, 500.0, 1000.0, 2000.0 };
	for (unsigned r = 0; r < 8; r++) {
		assert_int_equal(gyr_design_discretize(&spec, &g, 1.0 / rates[r], &d, NULL, 0),
				 GYR_OK);
		for (unsigned late = 0; late <= GYR_DESIGN_MAX_LATE; late++) {
			assert_int_equal(gyr_design_late_rho(&spec, &d, late, &ss), GYR_OK);
			assert_int_equal(gyr_design_delay_rho(&spec, &d, late, &poly), GYR_OK);
			assert_close(ss, poly, 1e-8);
		}
		assert_int_equal(gyr_design_late_rho(&spec, &d, 0, &ss), GYR_OK);
		assert_close(ss, d.rho, 1e-12);
	}
	/* the boundary: 101 Hz (critical 0.998 periods) unstable one period
	 * late, 102 Hz (1.015) stable; and the same side of one period for
	 * every rate from 100 to 130 Hz in quarter steps */
	for (unsigned q = 0; q <= 120; q++) {
		double rate = 100.0 + 0.25 * q;
		assert_int_equal(gyr_design_discretize(&spec, &g, 1.0 / rate, &d, NULL, 0), GYR_OK);
		assert_int_equal(gyr_design_late_rho(&spec, &d, 1, &ss), GYR_OK);
		assert_int_equal(gyr_design_delay_margin(&spec, &d, &dm), GYR_OK);
		if ((ss < 1.0) != (dm.periods >= 1))
			fail_msg("%g Hz: one period late max|z| %.9f, margin %.6f periods", rate, ss,
				 dm.tau_periods);
		if (q == 4) /* 101 Hz */
			assert_true(ss > 1.0);
		if (q == 8) /* 102 Hz */
			assert_true(ss < 1.0);
	}
	/* where the polynomial in z fails (it gives max|z| > 1 at 50 kHz), the
	 * state-space loop stays near the delay-free exp(-20 h) */
	const double fast[] = { 5e4, 1e5 };
	for (unsigned r = 0; r < 2; r++) {
		double h = 1.0 / fast[r];
		assert_int_equal(gyr_design_discretize(&spec, &g, h, &d, NULL, 0), GYR_OK);
		assert_close(d.rho, exp(-20.0 * h), 5e-7); /* to O(h^2) */
		for (unsigned late = 1; late <= GYR_DESIGN_MAX_LATE; late++) {
			assert_int_equal(gyr_design_late_rho(&spec, &d, late, &ss), GYR_OK);
			assert_true(ss < 1.0);
			assert_close(ss, d.rho, 2e-5);
		}
	}
	/* arguments */
	assert_int_equal(gyr_design_late_rho(&spec, &d, GYR_DESIGN_MAX_LATE + 1, &ss), GYR_EINVAL);
	assert_int_equal(gyr_design_late_rho(NULL, &d, 1, &ss), GYR_EINVAL);
}

/* The continuous loop's critical delay, derived on its own: the motor
 * G(s) = [1 0] (sI - Ap)^-1 bp and the observer-controller
 * C(s) = p (sI - A + l c - b p)^-1 l from the continuous matrices (Cramer's
 * rule), L = C G, tau = (arg L mod 2 pi) / w at |L| = 1.  The sampled
 * loop's critical delay must tend to it as h -> 0. */
static double complex det3(double complex m[3][3])
{
	return m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1]) -
	       m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0]) +
	       m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0]);
}

static double complex cont_loop(const struct gyr_design_spec *spec, const struct gyr_gains *g,
				double w)
{
	struct gyr_mat a, b, c;
	double complex s = CMPLX(0.0, w), m[3][3], mk[3][3], den, ga, cs = 0.0;
	double l[3] = { g->k1, g->k2, g->k3 }, p[3] = { g->p1, g->p2, 0.0 };

	gyr_design_model(&spec->model, &a, &b, &c);
	/* G = [1 0] (sI - Ap)^-1 bp, 2 x 2 by hand: bp = [0; b1] */
	den = (s - a.a[0][0]) * (s - a.a[1][1]) - a.a[0][1] * a.a[1][0];
	ga = a.a[0][1] * b.a[1][0] / den;
	/* C = p (sI - M)^-1 l, M = A - l c + b p, by Cramer's rule */
	for (unsigned i = 0; i < 3; i++)
		for (unsigned j = 0; j < 3; j++)
			m[i][j] = (i == j ? s : 0.0) -
				  (a.a[i][j] - l[i] * c.a[0][j] + b.a[i][0] * p[j]);
	den = det3(m);
	for (unsigned k = 0; k < 3; k++) {
		memcpy(mk, m, sizeof mk);
		for (unsigned i = 0; i < 3; i++)
			mk[i][k] = l[i];
		cs += p[k] * det3(mk) / den;
	}
	return cs * ga;
}

static double cont_critical_delay(const struct gyr_design_spec *spec, const struct gyr_gains *g)
{
	double lo = 1.0, hi = 1000.0, tau = INFINITY;

	assert_true(cabs(cont_loop(spec, g, lo)) > 1.0 && cabs(cont_loop(spec, g, hi)) < 1.0);
	for (int it = 0; it < 200; it++) {
		double mid = 0.5 * (lo + hi);
		if (cabs(cont_loop(spec, g, mid)) > 1.0)
			lo = mid;
		else
			hi = mid;
	}
	double ph = carg(cont_loop(spec, g, lo));
	tau = (ph >= 0.0 ? ph : ph + 2.0 * M_PI) / lo;
	return tau;
}

static void test_delay_margin(void **state)
{
	struct gyr_design_spec spec;
	struct gyr_gains g;
	struct gyr_discrete d;
	struct gyr_delay_margin dm;
	double rho0, rho15, rho16, rho;

	(void)state;
	gyr_design_spec_default(&spec);
	assert_int_equal(gyr_design_gains(&spec, &g, NULL, 0), GYR_OK);
	assert_int_equal(gyr_design_discretize(&spec, &g, 1e-3, &d, NULL, 0), GYR_OK);
	/* no delay: the polynomial's radius is the 5x5 closed-loop matrix's */
	assert_int_equal(gyr_design_delay_rho(&spec, &d, 0, &rho0), GYR_OK);
	assert_close(rho0, d.rho, 1e-9);
	/* 1 kHz, from the frequency response: 15 periods tolerated, the 16th not
	 * (critical delay between the two) ... */
	assert_int_equal(gyr_design_delay_margin(&spec, &d, &dm), GYR_OK);
	assert_int_equal(dm.periods, 15);
	assert_true(dm.tau_periods > 15.0 && dm.tau_periods < 16.0);
	/* ... as the delayed loop's roots say ... */
	assert_int_equal(gyr_design_delay_rho(&spec, &d, 15, &rho15), GYR_OK);
	assert_int_equal(gyr_design_delay_rho(&spec, &d, 16, &rho16), GYR_OK);
	assert_true(rho15 < 1.0 && rho16 > 1.0);
	/* ... and the simulated loop decays and grows at those rates */
	double m15 = measured_rho(15, &g), m16 = measured_rho(16, &g);
	assert_close(m15, rho15, 2e-5);
	assert_close(m16, rho16, 2e-5);
	assert_true(m15 < 1.0 && m16 > 1.0);

	/* the two methods agree on the margin where the roots are well
	 * conditioned: 100, 200, 500 Hz */
	const double rates[] = { 100.0, 200.0, 500.0 };
	const int want[] = { 0, 2, 7 };
	for (unsigned r = 0; r < 3; r++) {
		assert_int_equal(gyr_design_discretize(&spec, &g, 1.0 / rates[r], &d, NULL, 0), GYR_OK);
		assert_int_equal(gyr_design_delay_margin(&spec, &d, &dm), GYR_OK);
		assert_int_equal(dm.periods, want[r]);
		assert_int_equal(gyr_design_delay_rho(&spec, &d, (unsigned)want[r], &rho), GYR_OK);
		assert_true(rho < 1.0);
		assert_int_equal(gyr_design_delay_rho(&spec, &d, (unsigned)want[r] + 1u, &rho), GYR_OK);
		assert_true(rho > 1.0);
	}
	/* 100 Hz passes the margin rule but one period of delay is too many */
	assert_int_equal(gyr_design_discretize(&spec, &g, 1e-2, &d, NULL, 0), GYR_OK);
	assert_int_equal(gyr_design_delay_margin(&spec, &d, &dm), GYR_OK);
	assert_true(dm.tau_periods > 0.0 && dm.tau_periods < 1.0);

	/* as h -> 0 the sampled loop's critical delay tends to the continuous
	 * loop's (16.10 ms), the difference shrinking with h (about h/2: the
	 * hold's half-period delay) */
	double tc = cont_critical_delay(&spec, &g);
	assert_true(tc > 0.015 && tc < 0.017);
	double err_prev = INFINITY;
	const double fast[] = { 1e3, 1e4, 1e5 };
	for (unsigned r = 0; r < 3; r++) {
		assert_int_equal(gyr_design_discretize(&spec, &g, 1.0 / fast[r], &d, NULL, 0), GYR_OK);
		assert_int_equal(gyr_design_delay_margin(&spec, &d, &dm), GYR_OK);
		double err = fabs(dm.tau_s - tc);
		assert_true(err < 1.0 / fast[r]); /* within one period of the limit */
		assert_true(err < err_prev);
		err_prev = err;
	}
	assert_int_equal(gyr_design_delay_rho(&spec, &d, GYR_DESIGN_MAX_DELAY + 1, &rho0),
			 GYR_EINVAL);
}

/* Saturation: the applied current is clamped and the observer advances with
 * the clamped value (checked against the matrices by hand). */
static void test_saturation_feeds_applied_current(void **state)
{
	struct gyr_design_spec spec;
	struct gyr_gains g;
	struct gyr_discrete d;
	struct gyr_observer obs;
	struct gyr_observer_out out;
	double x0[3] = { 0.01, 0.2, 3.0 }, want[3], i;

	(void)state;
	paper_gains(&spec, &g);
	assert_int_equal(gyr_design_discretize(&spec, &g, 1e-3, &d, NULL, 0), GYR_OK);
	gyr_observer_init(&obs, &d, 0.1);
	for (unsigned r = 0; r < 3; r++)
		obs.x[r] = x0[r];
	i = gyr_observer_step(&obs, 0.012, &out);
	assert_true(out.saturated);
	assert_close(i, 0.1, 0.0); /* 63*0.01 + 2.8*0.2 = 1.19 A, clamped */
	for (unsigned r = 0; r < 3; r++)
		want[r] = d.ad[r][0] * x0[0] + d.ad[r][1] * x0[1] + d.ad[r][2] * x0[2] +
			  d.by[r] * 0.012 + d.bi[r] * 0.1;
	for (unsigned r = 0; r < 3; r++)
		assert_close(obs.x[r], want[r], 1e-12 * (1.0 + fabs(want[r])));
	assert_close(out.innovation, 0.002, 1e-15);
}

static void test_poly_and_expm(void **state)
{
	/* (s+1)(s+2)(s+3)(s^2+2s+5): roots -1,-2,-3,-1+-2i */
	const double c[6] = { 30, 67, 58, 28, 8, 1 };
	double complex r[5];
	struct gyr_mat a, e;
	double cp[4];

	(void)state;
	assert_int_equal(gyr_poly_roots(c, 5, r), GYR_OK);
	{
		const double complex want[5] = { -1.0, -2.0, -3.0, -1.0 + 2.0 * IM, -1.0 - 2.0 * IM };
		for (unsigned k = 0; k < 5; k++) {
			double best = INFINITY;
			for (unsigned q = 0; q < 5; q++)
				best = fmin(best, cabs(r[q] - want[k]));
			assert_true(best < 1e-10);
		}
	}
	/* exp of [[0, w], [-w, 0]] t is a rotation by w t */
	gyr_mat_zero(&a, 2, 2);
	a.a[0][1] = 7.5;
	a.a[1][0] = -7.5;
	assert_int_equal(gyr_mat_expm(&a, &e), GYR_OK);
	assert_close(e.a[0][0], cos(7.5), 1e-13);
	assert_close(e.a[0][1], sin(7.5), 1e-13);
	/* charpoly of a companion matrix returns its polynomial */
	gyr_mat_zero(&a, 3, 3);
	a.a[0][1] = 1.0;
	a.a[1][2] = 1.0;
	a.a[2][0] = -6.0;
	a.a[2][1] = -11.0;
	a.a[2][2] = -6.0;
	assert_int_equal(gyr_mat_charpoly(&a, cp), GYR_OK);
	assert_close(cp[0], 6.0, 1e-12);
	assert_close(cp[1], 11.0, 1e-12);
	assert_close(cp[2], 6.0, 1e-12);
	assert_close(cp[3], 1.0, 0.0);
}


/* Coasting n periods (composed from the exp(A 2^i h) tables) equals n
 * explicit predictions x <- am x + bm I under the held current. */
static void test_coast_matches_repeated_prediction(void **state)
{
	struct gyr_design_spec spec;
	struct gyr_gains g;
	struct gyr_discrete d;
	struct gyr_observer obs;
	const unsigned long ns[] = { 1, 2, 3, 7, 64, 1000, 54321 };

	(void)state;
	gyr_design_spec_default(&spec);
	assert_int_equal(gyr_design_gains(&spec, &g, NULL, 0), GYR_OK);
	assert_int_equal(gyr_design_discretize(&spec, &g, 1e-3, &d, NULL, 0), GYR_OK);
	for (unsigned t = 0; t < sizeof ns / sizeof ns[0]; t++) {
		double x[3] = { 0.01, 0.2, 3.0 }, err = 0.0, scale = 0.0;

		gyr_observer_init(&obs, &d, 0.0);
		obs.x[0] = x[0];
		obs.x[1] = x[1];
		obs.x[2] = x[2];
		gyr_observer_coast(&obs, ns[t], 0.3);
		for (unsigned long k = 0; k < ns[t]; k++) {
			double n[3];

			for (unsigned r = 0; r < 3; r++)
				n[r] = d.am[r][0] * x[0] + d.am[r][1] * x[1] + d.am[r][2] * x[2] +
				       d.bm[r] * 0.3;
			memcpy(x, n, sizeof n);
		}
		for (unsigned r = 0; r < 3; r++) {
			err = fmax(err, fabs(obs.x[r] - x[r]));
			scale = fmax(scale, fabs(x[r]));
		}
		assert_true(err <= 1e-9 * scale);
	}
}

/* am^k by k single-period products (not the stride's own exponential). */
static void am_power(const struct gyr_discrete *d, unsigned k, double p[3][3])
{
	double t[3][3];

	memset(p, 0, 9 * sizeof(double));
	for (unsigned i = 0; i < 3; i++)
		p[i][i] = 1.0;
	for (unsigned q = 0; q < k; q++) {
		for (unsigned i = 0; i < 3; i++)
			for (unsigned j = 0; j < 3; j++)
				t[i][j] = d->am[i][0] * p[0][j] + d->am[i][1] * p[1][j] +
					  d->am[i][2] * p[2][j];
		memcpy(p, t, sizeof t);
	}
}

/* The stride gain lk[k] places the eigenvalues of am^k - lk[k] c at
 * exp(s_i k h).  The paper's observer form s^3 + 80 s^2 + 3200 s + 64000 =
 * (s + 40)(s^2 + 40 s + 1600) has the roots -40 and -20 +- j 20 sqrt(3);
 * with a = e^{-40 kh}, b = e^{-20 kh}, th = 20 sqrt(3) kh the wanted
 * polynomial is (z - a)(z^2 - 2 b cos(th) z + b^2) =
 * z^3 - (a + 2 b cos th) z^2 + (2 a b cos th + b^2) z - a b^2.  The matrix's
 * is z^3 - tr z^2 + (sum of principal 2x2 minors) z - det, by hand. */
static void test_stride_gain_places_the_poles(void **state)
{
	struct gyr_design_spec spec;
	struct gyr_gains g;
	struct gyr_discrete d;
	const unsigned ks[] = { 2, 3, 5, 8, 20, 21, 40, 64 };
	const double h = 1e-3;

	(void)state;
	gyr_design_spec_default(&spec);
	assert_int_equal(gyr_design_gains(&spec, &g, NULL, 0), GYR_OK);
	assert_int_equal(gyr_design_discretize(&spec, &g, h, &d, NULL, 0), GYR_OK);
	assert_true(isnan(d.lk[0][0]) && isnan(d.lk[1][0]));
	for (unsigned t = 0; t < sizeof ks / sizeof ks[0]; t++) {
		unsigned k = ks[t];
		double m[3][3], a = exp(-40.0 * k * h), b = exp(-20.0 * k * h);
		double th = 20.0 * sqrt(3.0) * k * h, tr, minors, det;

		am_power(&d, k, m);
		for (unsigned i = 0; i < 3; i++)
			m[i][0] -= d.lk[k][i];
		tr = m[0][0] + m[1][1] + m[2][2];
		minors = m[0][0] * m[1][1] - m[0][1] * m[1][0] + m[0][0] * m[2][2] -
			 m[0][2] * m[2][0] + m[1][1] * m[2][2] - m[1][2] * m[2][1];
		det = m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1]) -
		      m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0]) +
		      m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0]);
		assert_close(tr, a + 2.0 * b * cos(th), 1e-9);
		assert_close(minors, 2.0 * a * b * cos(th) + b * b, 1e-9);
		assert_close(det, a * b * b, 1e-9);
	}
	/* at 100 Hz the motor's mode (sqrt(m/J - (n/2J)^2) = 19.72 rad/s)
	 * aliases at k h = pi / 19.72: no gain can place poles for (am^16, c)
	 * unless the test's own exponentials say it is observable; every stride
	 * has a gain or a NaN, never a non-finite gain */
	assert_int_equal(gyr_design_discretize(&spec, &g, 1e-2, &d, NULL, 0), GYR_OK);
	for (unsigned k = 2; k <= GYR_DESIGN_MAX_STRIDE; k++)
		for (unsigned i = 0; i < 3; i++)
			assert_true(isnan(d.lk[k][0]) ? isnan(d.lk[k][i]) : isfinite(d.lk[k][i]));
}

/* A step k periods after the last (gyr_observer_catch_up) on the model
 * itself (the augmented state [gamma, gamma', X3] under a held current,
 * one period at a time): the estimate's error after each step is
 * (am^k - lk[k] c) times the one before, for the stride's own gain (k <=
 * 64), and am^(k-64) (am^64 - lk[64] c) beyond; after a step without a
 * sample the next catch-up only coasts. */
static void test_catch_up_error_map(void **state)
{
	struct gyr_design_spec spec;
	struct gyr_gains g;
	struct gyr_discrete d;
	struct gyr_observer obs;
	struct gyr_observer_out o;
	const unsigned ks[] = { 2, 5, 20, 64, 100 };

	(void)state;
	gyr_design_spec_default(&spec);
	assert_int_equal(gyr_design_gains(&spec, &g, NULL, 0), GYR_OK);
	assert_int_equal(gyr_design_discretize(&spec, &g, 1e-3, &d, NULL, 0), GYR_OK);
	for (unsigned t = 0; t < sizeof ks / sizeof ks[0]; t++) {
		unsigned k = ks[t], km = k < 64 ? k : 64;
		double xt[3] = { 0.004, -0.05, 4.0 }, m[3][3], rest[3][3], e[3], me[3],
		       want[3] = { 0 }, i_held = 0.0;

		am_power(&d, km, m);
		for (unsigned i = 0; i < 3; i++)
			m[i][0] -= d.lk[km][i];
		am_power(&d, k - km, rest);
		gyr_observer_init(&obs, &d, 0.0);
		for (unsigned step = 0; step < 6; step++) {
			double i_cmd;

			if (step > 0)
				gyr_observer_catch_up(&obs, k - 1u, i_held);
			for (unsigned r = 0; r < 3; r++)
				e[r] = xt[r] - obs.x[r];
			if (step > 0) {
				double err = 0.0, scale = 0.0;

				for (unsigned r = 0; r < 3; r++) {
					err = fmax(err, fabs(e[r] - want[r]));
					scale = fmax(scale, fabs(want[r]));
				}
				assert_true(err <= 1e-9 * scale);
			}
			i_cmd = gyr_observer_step(&obs, xt[0], &o);
			i_held = i_cmd;
			/* the error the next step should see: rest m e */
			for (unsigned r = 0; r < 3; r++)
				me[r] = m[r][0] * e[0] + m[r][1] * e[1] + m[r][2] * e[2];
			for (unsigned r = 0; r < 3; r++)
				want[r] = rest[r][0] * me[0] + rest[r][1] * me[1] + rest[r][2] * me[2];
			/* the model under the held command, one period at a time */
			for (unsigned q = 0; q < k; q++) {
				double n[3];

				for (unsigned r = 0; r < 3; r++)
					n[r] = d.am[r][0] * xt[0] + d.am[r][1] * xt[1] +
					       d.am[r][2] * xt[2] + d.bm[r] * i_cmd;
				memcpy(xt, n, sizeof n);
			}
		}
	}
	/* after a prediction (no sample) the catch-up is the coast */
	{
		struct gyr_observer a, b;

		gyr_observer_init(&a, &d, 0.0);
		gyr_observer_step(&a, 0.003, &o);
		gyr_observer_predict(&a, &o);
		b = a;
		gyr_observer_catch_up(&a, 9, 0.2);
		gyr_observer_coast(&b, 9, 0.2);
		assert_memory_equal(a.x, b.x, sizeof a.x);
	}
}

/* The stride-m loop's spectral radius (gyr_design_stride_rho: the stride's
 * ZOH and a characteristic polynomial) against the map built from single
 * periods, the motor's ZOH over h and the observer's single-period
 * predictions am, bm (m of them, then the stride's gain on the sample; at
 * stride 1 its own step), its radius by power iteration. */
static void test_stride_rho_by_power_iteration(void **state)
{
	struct gyr_design_spec spec;
	struct gyr_gains g;
	struct gyr_discrete d;
	struct gyr_mat a, b, c, blk, ex;
	const unsigned strides[] = { 1, 2, 3, 5, 20, 24 };
	double f[2][2], gp[2], rho;

	(void)state;
	gyr_design_spec_default(&spec);
	assert_int_equal(gyr_design_gains(&spec, &g, NULL, 0), GYR_OK);
	assert_int_equal(gyr_design_discretize(&spec, &g, 1e-3, &d, NULL, 0), GYR_OK);
	assert_int_equal(gyr_design_stride_rho(&spec, &d, 1, &rho), GYR_OK);
	assert_true(fabs(rho - d.rho) < 1e-9);
	gyr_design_model(&spec.model, &a, &b, &c);
	gyr_mat_zero(&blk, 3, 3);
	blk.a[0][1] = 1e-3;
	blk.a[1][0] = a.a[1][0] * 1e-3;
	blk.a[1][1] = a.a[1][1] * 1e-3;
	blk.a[1][2] = b.a[1][0] * 1e-3;
	assert_int_equal(gyr_mat_expm(&blk, &ex), GYR_OK);
	for (unsigned i = 0; i < 2; i++) {
		f[i][0] = ex.a[i][0];
		f[i][1] = ex.a[i][1];
		gp[i] = ex.a[i][2];
	}
	/* v 0: the coast (lk NaN, gyrod's default); v 1: the stride gain */
	for (unsigned t = 0; t < 2 * sizeof strides / sizeof strides[0]; t++) {
		unsigned m = strides[t / 2];
		struct gyr_discrete dv = d;
		bool pred = (t & 1u) && m > 1;

		if (!(t & 1u))
			gyr_design_coast_strides(&dv);
		double M[5][5], v[5] = { 1, 0.3, -0.2, 0.5, 0.1 }, logsum = 0.0, want;
		const unsigned burn = 3000, n = 30000;

		for (unsigned col = 0; col < 5; col++) {
			double x[5] = { 0 }, u;

			x[col] = 1.0;
			u = d.p1 * x[2] + d.p2 * x[3];
			{
				double xo[3], g0 = x[0];

				for (unsigned r = 0; r < 3; r++)
					xo[r] = !pred ? d.ad[r][0] * x[2] + d.ad[r][1] * x[3] +
								d.ad[r][2] * x[4] + d.by[r] * g0 +
								d.bi[r] * u
						      : x[2 + r];
				for (unsigned q = pred ? 0 : 1; q < m; q++) {
					double nx[3];

					for (unsigned r = 0; r < 3; r++)
						nx[r] = d.am[r][0] * xo[0] + d.am[r][1] * xo[1] +
							d.am[r][2] * xo[2] + d.bm[r] * u;
					memcpy(xo, nx, sizeof nx);
				}
				for (unsigned r = 0; pred && r < 3; r++)
					xo[r] += d.lk[m][r] * (g0 - x[2]);
				for (unsigned q = 0; q < m; q++) {
					double p0 = f[0][0] * x[0] + f[0][1] * x[1] + gp[0] * u;
					double p1 = f[1][0] * x[0] + f[1][1] * x[1] + gp[1] * u;

					x[0] = p0;
					x[1] = p1;
				}
				x[2] = xo[0];
				x[3] = xo[1];
				x[4] = xo[2];
			}
			for (unsigned r = 0; r < 5; r++)
				M[r][col] = x[r];
		}
		for (unsigned k = 0; k < n; k++) {
			double w[5] = { 0 }, norm = 0.0;

			for (unsigned r = 0; r < 5; r++)
				for (unsigned q = 0; q < 5; q++)
					w[r] += M[r][q] * v[q];
			for (unsigned r = 0; r < 5; r++)
				norm += w[r] * w[r];
			norm = sqrt(norm);
			for (unsigned r = 0; r < 5; r++)
				v[r] = w[r] / norm;
			if (k >= burn)
				logsum += log(norm);
		}
		want = exp(logsum / (double)(n - burn));
		assert_int_equal(gyr_design_stride_rho(&spec, &dv, m, &rho), GYR_OK);
		assert_true(fabs(rho - want) <= 1e-3 * want);
	}
	/* With the stride gain the step map's eigenvalues are the observer
	 * error's, exp(s_i m h) by placement, and the state feedback's over
	 * the held stride (separation): up to m = 15 the slowest observer
	 * pair, -20 rad/s, sets the radius exactly, exp(-20 m h). */
	for (unsigned m = 2; m <= 15; m++) {
		assert_int_equal(gyr_design_stride_rho(&spec, &d, m, &rho), GYR_OK);
		assert_true(fabs(rho - exp(-20.0 * 1e-3 * m)) < 1e-8);
	}
	/* stable up to stride 20 at 1 kHz, not at 24 (what the table shows) */
	assert_int_equal(gyr_design_stride_rho(&spec, &d, 20, &rho), GYR_OK);
	assert_true(rho < 1.0);
	assert_int_equal(gyr_design_stride_rho(&spec, &d, 24, &rho), GYR_OK);
	assert_true(rho > 1.0);
	assert_int_equal(gyr_design_stride_rho(&spec, &d, 0, &rho), GYR_EINVAL);
	assert_int_equal(gyr_design_stride_rho(&spec, &d, GYR_DESIGN_MAX_STRIDE + 1, &rho),
			 GYR_EINVAL);
}

int main(void)
{
	const struct CMUnitTest tests[] = {
		cmocka_unit_test(test_paper_gains_by_hand),
		cmocka_unit_test(test_observer_poles_every_form),
		cmocka_unit_test(test_separation_principle),
		cmocka_unit_test(test_ackermann_matches_closed_form),
		cmocka_unit_test(test_control_forms),
		cmocka_unit_test(test_rejects_bad_parameters),
		cmocka_unit_test(test_discrete_step_matches_rk4),
		cmocka_unit_test(test_discretize_refuses_long_period),
		cmocka_unit_test(test_paper_run),
		cmocka_unit_test(test_delay_margin),
		cmocka_unit_test(test_late_rho),
		cmocka_unit_test(test_saturation_feeds_applied_current),
		cmocka_unit_test(test_poly_and_expm),
		cmocka_unit_test(test_coast_matches_repeated_prediction),
		cmocka_unit_test(test_stride_gain_places_the_poles),
		cmocka_unit_test(test_catch_up_error_map),
		cmocka_unit_test(test_stride_rho_by_power_iteration),
	};
	return cmocka_run_group_tests(tests, NULL, NULL);
}
