/*
 * test_plant.c - unit tests of the plant model (src/core/gyr_plant.c).
 * Every expected value comes from an independent derivation (closed form,
 * hand-derived equilibrium, finite differences, statistics), never from the
 * module's own output.
 */
#include <stdarg.h>
#include <stddef.h>
#include <setjmp.h>
#include <stdint.h>
#include <cmocka.h>

#include <complex.h>
#include <math.h>
#include <string.h>

#include "gyr_plant.h"

#define TPI 3.14159265358979323846

static const double DNAN = (double)NAN;
static const double DINF = (double)INFINITY;

static struct gyr_motor_params paper_motor(void)
{
	struct gyr_motor_params m;

	m.J = 0.03;
	m.n = 0.2;
	m.m = 12.0;
	m.chi = 1.0;
	return m;
}

/* Closed-form step response of J g'' + n g' + m g = M, zero start. */
static void motor_exact(double t, double M, double *g, double *gd)
{
	const double J = 0.03, n = 0.2, m = 12.0;
	double wn = sqrt(m / J);
	double z = n / (2.0 * sqrt(m * J));
	double r = sqrt(1.0 - z * z);
	double wd = wn * r;
	double e = exp(-z * wn * t);

	*g = M / m * (1.0 - e * (cos(wd * t) + z / r * sin(wd * t)));
	*gd = M / m * wn / r * e * sin(wd * t);
}

/* ---------------------------------------------------------------- */

static void test_motor_closed_form(void **state)
{
	struct gyr_motor_params mp = paper_motor();
	double x[2] = { 0.0, 0.0 };
	double worst = 0.0;
	int k;

	(void)state;
	for (k = 1; k <= 1000; k++) {
		double g, gd;

		assert_int_equal(gyr_plant_motor_step_rk4(&mp, x, 0.12, 0.0, 1e-3, 4),
		                 GYR_PLANT_OK);
		motor_exact(1e-3 * k, 0.12, &g, &gd);
		worst = fmax(worst, fabs(x[0] - g));
		assert_true(fabs(x[1] - gd) < 1e-8);
	}
	assert_true(worst < 1e-9);
	/* sanity: the response is really there (final value M/m = 0.01) */
	assert_true(fabs(x[0] - 0.01) < 2e-3);
}

static double motor_err_at_1s(double h, unsigned sub)
{
	struct gyr_motor_params mp = paper_motor();
	double x[2] = { 0.0, 0.0 };
	double g, gd;
	int k, nsteps = (int)lround(1.0 / h);

	for (k = 0; k < nsteps; k++)
		assert_int_equal(gyr_plant_motor_step_rk4(&mp, x, 0.12, 0.0, h, sub),
		                 GYR_PLANT_OK);
	motor_exact(1.0, 0.12, &g, &gd);
	return fabs(x[0] - g) + fabs(x[1] - gd) / 20.0;
}

static void test_motor_rk4_order(void **state)
{
	double e1, e2, e3, r1, r2;

	(void)state;
	e1 = motor_err_at_1s(0.01, 1);
	e2 = motor_err_at_1s(0.01, 2);   /* halves the substep */
	e3 = motor_err_at_1s(0.0025, 1); /* and again, via h */
	r1 = e1 / e2;
	r2 = e2 / e3;
	print_message("RK4 error ratios: %.2f %.2f (errors %.3e %.3e %.3e)\n",
	              r1, r2, e1, e2, e3);
	assert_true(e3 > 1e-13); /* still above round-off */
	assert_true(r1 > 14.0 && r1 < 18.0);
	assert_true(r2 > 14.0 && r2 < 18.0);
}

static void test_plant_motor_matches_helper(void **state)
{
	struct gyr_plant_params p;
	struct gyr_plant_state s;
	struct gyr_profile prof;
	double x[2] = { 0.0, 0.0 };
	int k;

	(void)state;
	assert_int_equal(gyr_plant_params_default(&p), GYR_PLANT_OK);
	p.dist[0].friction = 0.12;
	assert_int_equal(gyr_profile_init(&prof, NULL), GYR_PLANT_OK);
	assert_int_equal(gyr_plant_state_init(&s, 0.0), GYR_PLANT_OK);
	for (k = 0; k < 500; k++) {
		assert_int_equal(gyr_plant_step(&p, &s, NULL, &prof, 1e-3, 4),
		                 GYR_PLANT_OK);
		assert_int_equal(gyr_plant_motor_step_rk4(&p.motor[0], x, 0.12, 0.0,
		                                          1e-3, 4), GYR_PLANT_OK);
		assert_memory_equal(&s.gamma[0], &x[0], sizeof(double));
		assert_memory_equal(&s.gammadot[0], &x[1], sizeof(double));
	}
	assert_true(fabs(s.t - 0.5) < 1e-12);
	/* motors 1, 2 and all gyros untouched: body at rest, no torque */
	assert_true(fabs(s.gamma[1]) + fabs(s.gamma[2]) < 1e-300);
	assert_true(fabs(s.beta[0]) + fabs(s.integ[1]) < 1e-300);
	assert_true(fabs(s.gamma[0]) > 1e-3);
}

/* A disturbance step in the full plant against the closed form: motor 0 at
 * rest, body at rest, step of 0.12 cN*cm at t_s; for t >= t_s,
 * gamma = motor_exact(t - t_s).  The step is held from a substep's start
 * for all four RK4 stages, so a step on a substep boundary keeps RK4's
 * accuracy (1e-12 here), and one inside a substep acts from the nearest
 * boundary.  Testing the step at every stage time made the last stage of the
 * substep ending at t_s see it: gamma' off by hs/6 dM/J = 6.7e-5 rad/s. */
static double plant_step_err(double t_s, double t_act)
{
	struct gyr_plant_params p;
	struct gyr_plant_state s;
	double worst = 0.0;
	int k;

	assert_int_equal(gyr_plant_params_default(&p), GYR_PLANT_OK);
	p.dist[0].step_amp = 0.12;
	p.dist[0].step_time = t_s;
	assert_int_equal(gyr_plant_state_init(&s, 0.0), GYR_PLANT_OK);
	for (k = 1; k <= 600; k++) {
		double g = 0.0, gd = 0.0, t = 1e-3 * k;

		assert_int_equal(gyr_plant_step(&p, &s, NULL, NULL, 1e-3, 10),
		                 GYR_PLANT_OK);
		if (t > t_act)
			motor_exact(t - t_act, 0.12, &g, &gd);
		/* gamma' scaled by 1/wn = 0.05 s to compare as an angle */
		worst = fmax(worst, fmax(fabs(s.gamma[0] - g),
		                         0.05 * fabs(s.gammadot[0] - gd)));
	}
	assert_true(fabs(s.gamma[0]) > 1e-3); /* the step really acted */
	return worst;
}

static void test_plant_dist_step_closed_form(void **state)
{
	const double hs = 1e-4;

	(void)state;
	/* on a loop-period boundary (also a substep boundary) */
	assert_true(plant_step_err(0.2, 0.2) < 1e-11);
	/* on a substep boundary inside a loop period */
	assert_true(plant_step_err(0.2 + 3.0 * hs, 0.2 + 3.0 * hs) < 1e-11);
	/* inside a substep: acts from the nearest boundary */
	assert_true(plant_step_err(0.2 + 0.3 * hs, 0.2) < 1e-11);
	assert_true(plant_step_err(0.2 + 0.7 * hs, 0.2 + hs) < 1e-11);
	/* sanity: a step taken one substep off is seen (1 substep of 0.12/0.03
	 * rad/s^2 leaves gamma' off by 4e-4 rad/s, 2e-5 rad scaled) */
	assert_true(plant_step_err(0.2, 0.2 + hs) > 1e-6);
}

/* ---------------------------------------------------------------- */

static void run_plant(const struct gyr_plant_params *p,
                      struct gyr_plant_state *s,
                      const struct gyr_plant_input *in,
                      const struct gyr_profile *prof, int nsteps)
{
	int k;

	for (k = 0; k < nsteps; k++)
		assert_int_equal(gyr_plant_step(p, s, in, prof, 1e-3, 10),
		                 GYR_PLANT_OK);
}

/* Steady state with constant w, beta = beta' = 0 (integral action), so
 * eq. (2): k_d (i + i_corr) = H [w_in - w_spin theta_O], gamma' = 0, and
 * w_meas = k_d i / H_nom = (H/H_nom)(w_in - w_spin theta_O) - k_d i_corr/H_nom. */
static void test_gyro_steady_state(void **state)
{
	static const double w[3] = { 0.7, -0.4, 1.3 };
	static const double th[3] = { 1.0e-3, -0.8e-3, 1.2e-3 };
	struct gyr_plant_params p;
	struct gyr_plant_state s;
	struct gyr_plant_input in;
	struct gyr_plant_meas m;
	struct gyr_plant_truth tr;
	struct gyr_profile prof;
	unsigned j;

	(void)state;
	assert_int_equal(gyr_plant_params_default(&p), GYR_PLANT_OK);
	assert_int_equal(gyr_profile_init(&prof, w), GYR_PLANT_OK);

	/* nominal H, no correction: exactly w_in minus the cross-axis term */
	assert_int_equal(gyr_plant_state_init(&s, 0.0), GYR_PLANT_OK);
	run_plant(&p, &s, NULL, &prof, 60);
	assert_int_equal(gyr_plant_measure(&p, &s, NULL, NULL, &m), GYR_PLANT_OK);
	assert_int_equal(gyr_plant_truth(&p, &s, &prof, &tr), GYR_PLANT_OK);
	for (j = 0; j < 3u; j++) {
		double cross = w[(j + 2u) % 3u] * th[j];

		assert_true(fabs(m.w_meas[j] - (w[j] - cross)) < 1e-12);
		assert_true(fabs(s.beta[j]) < 1e-13);
		assert_true(fabs(s.gammadot[j]) < 1e-300);
		/* truth's cross-axis term is the same number */
		assert_true(fabs(tr.e_cross[j] + cross) < 1e-15);
		assert_true(fabs(tr.e_sf[j]) + fabs(tr.e_out[j]) +
		            fabs(tr.e_spin[j]) < 1e-300);
		/* the current stays well inside the codec's +-2.147 A */
		assert_true(fabs(m.i[j]) < 0.5);
	}

	/* true H 0.1 % above nominal, plus a correction current */
	for (j = 0; j < 3u; j++)
		p.gyro[j].H *= 1.001;
	memset(&in, 0, sizeof in);
	in.i_corr[0] = 1e-3;
	in.i_corr[1] = -2e-3;
	in.i_corr[2] = 5e-4;
	assert_int_equal(gyr_plant_state_init(&s, 0.0), GYR_PLANT_OK);
	run_plant(&p, &s, &in, &prof, 60);
	assert_int_equal(gyr_plant_measure(&p, &s, NULL, NULL, &m), GYR_PLANT_OK);
	for (j = 0; j < 3u; j++) {
		double Hn = 0.03 * 2.0 * TPI * 400.0;
		double cross = w[(j + 2u) % 3u] * th[j];
		double expect = 1.001 * (w[j] - cross) - 1000.0 * in.i_corr[j] / Hn;

		assert_true(fabs(m.w_meas[j] - expect) < 1e-11);
	}
}

/* Slow hunting (3 Hz << 200 Hz loop): the scale factor follows
 * (H + J_S gamma')/H_nom; theta = 0 isolates it. */
static void test_gyro_hunting_scale_factor(void **state)
{
	static const double w[3] = { 1.5, 0.0, 0.0 };
	struct gyr_plant_params p;
	struct gyr_plant_state s;
	struct gyr_plant_meas m;
	struct gyr_profile prof;
	double worst = 0.0, peak = 0.0;
	unsigned j;
	int k;

	(void)state;
	assert_int_equal(gyr_plant_params_default(&p), GYR_PLANT_OK);
	for (j = 0; j < 3u; j++) {
		p.gyro[j].theta_O = 0.0;
		p.gyro[j].theta_R = 0.0;
	}
	p.dist[0].step_amp = 0.12;
	assert_int_equal(gyr_profile_init(&prof, w), GYR_PLANT_OK);
	assert_int_equal(gyr_plant_state_init(&s, 0.0), GYR_PLANT_OK);
	for (k = 0; k < 600; k++) {
		double g, gd, dev, expect;

		run_plant(&p, &s, NULL, &prof, 1);
		if (k < 50)
			continue;
		assert_int_equal(gyr_plant_measure(&p, &s, NULL, NULL, &m),
		                 GYR_PLANT_OK);
		/* independent gamma' from the closed form */
		motor_exact(s.t, 0.12, &g, &gd);
		expect = 0.03 * gd * 1.5 / p.gyro[0].H_nom;
		dev = m.w_meas[0] - 1.5;
		worst = fmax(worst, fabs(dev - expect));
		peak = fmax(peak, fabs(expect));
	}
	print_message("hunting: peak scale-factor error %.3e rad/s, model "
	              "residual %.3e\n", peak, worst);
	assert_true(peak > 5e-5);
	assert_true(worst < 1e-2 * peak);
}

/* Sinusoidal rates on the output and spin axes of gyro 0 (5 Hz, far below
 * the loop): w_meas,0 ~ w_in - w_s theta_O + J_O w'_o/H + J_S theta_R w'_s/H
 * (the motor 0 hunting excited by w'_spin enters via the state's gamma'). */
static void test_gyro_acceleration_terms(void **state)
{
	struct gyr_plant_params p;
	struct gyr_plant_state s;
	struct gyr_plant_meas m;
	struct gyr_plant_truth tr;
	struct gyr_profile prof;
	double w0[3] = { 0.2, 0.0, 0.0 };
	double worst = 0.0, peak = 0.0;
	int k;

	(void)state;
	assert_int_equal(gyr_plant_params_default(&p), GYR_PLANT_OK);
	p.gyro[0].theta_R = 5e-3; /* make the spin term visible */
	assert_int_equal(gyr_profile_init(&prof, w0), GYR_PLANT_OK);
	assert_int_equal(gyr_profile_add_sine(&prof, 1, 0.3, 5.0, 0.4),
	                 GYR_PLANT_OK);
	assert_int_equal(gyr_profile_add_sine(&prof, 2, 0.5, 5.0, -1.0),
	                 GYR_PLANT_OK);
	assert_int_equal(gyr_plant_state_init(&s, 0.0), GYR_PLANT_OK);
	for (k = 0; k < 400; k++) {
		double om = 2.0 * TPI * 5.0, t, H, wo_d, ws, ws_d, expect;

		run_plant(&p, &s, NULL, &prof, 1);
		if (k < 100)
			continue;
		assert_int_equal(gyr_plant_measure(&p, &s, NULL, NULL, &m),
		                 GYR_PLANT_OK);
		assert_int_equal(gyr_plant_truth(&p, &s, &prof, &tr), GYR_PLANT_OK);
		t = s.t;
		H = p.gyro[0].H;
		wo_d = 0.3 * om * cos(om * t + 0.4);
		ws = 0.5 * sin(om * t - 1.0);
		ws_d = 0.5 * om * cos(om * t - 1.0);
		expect = (H + 0.03 * s.gammadot[0]) * (0.2 - ws * 1.0e-3) / H +
		         0.03 * wo_d / H + 0.03 * 5e-3 * ws_d / H;
		worst = fmax(worst, fabs(m.w_meas[0] - expect));
		peak = fmax(peak, fabs(0.03 * wo_d / H));
		/* truth terms agree with the hand formulas */
		assert_true(fabs(tr.e_out[0] - 0.03 * wo_d / H) < 1e-15);
		assert_true(fabs(tr.e_spin[0] - 0.03 * 5e-3 * ws_d / H) < 1e-15);
	}
	print_message("accel terms: peak J_O w'/H %.3e rad/s, residual %.3e\n",
	              peak, worst);
	assert_true(worst < 1e-3 * peak);
}

/* ---------------------------------------------------------------- */

static void test_rebalance_design(void **state)
{
	const double J_O = 0.03, lam = 0.5, kd = 1000.0;
	const double w = 2.0 * TPI * 200.0;
	struct gyr_plant_rebalance W;
	struct gyr_plant_params p;
	double complex r[3], c2, c1, c0;
	double a3, a2, a1, a0, T;
	int k;

	(void)state;
	assert_int_equal(gyr_plant_rebalance_design(J_O, lam, kd, w, &W),
	                 GYR_PLANT_OK);
	a3 = J_O;
	a2 = lam + kd * W.Kd;
	a1 = kd * W.Kp;
	a0 = kd * W.Ki;

	/* 3rd-order Butterworth roots, radius w */
	r[0] = -w;
	r[1] = w * CMPLX(-0.5, 0.5 * sqrt(3.0));
	r[2] = w * CMPLX(-0.5, -0.5 * sqrt(3.0));
	/* P(root) = 0 */
	for (k = 0; k < 3; k++) {
		double complex s = r[k];
		double complex P = ((a3 * s + a2) * s + a1) * s + a0;

		assert_true(cabs(P) < 1e-12 * a3 * w * w * w);
	}
	/* monic coefficients from the product of the root factors */
	c2 = -(r[0] + r[1] + r[2]);
	c1 = r[0] * r[1] + r[0] * r[2] + r[1] * r[2];
	c0 = -(r[0] * r[1] * r[2]);
	assert_true(fabs(a2 / a3 - creal(c2)) < 1e-12 * w);
	assert_true(fabs(a1 / a3 - creal(c1)) < 1e-12 * w * w);
	assert_true(fabs(a0 / a3 - creal(c0)) < 1e-12 * w * w * w);
	/* the paper's eq. (19) form with T = 2/w: P/a0 = T^3 s^3/8 + T^2 s^2/2
	 * + T s + 1 */
	T = 2.0 / w;
	assert_true(fabs(a3 / a0 - T * T * T / 8.0) < 1e-12 * T * T * T);
	assert_true(fabs(a2 / a0 - T * T / 2.0) < 1e-12 * T * T);
	assert_true(fabs(a1 / a0 - T) < 1e-12 * T);

	/* the defaults use this design */
	assert_int_equal(gyr_plant_params_default(&p), GYR_PLANT_OK);
	assert_true(fabs(p.gyro[1].W.Kp - W.Kp) < 1e-12 * W.Kp);
	assert_true(fabs(p.gyro[1].W.Ki - W.Ki) < 1e-12 * W.Ki);
	assert_true(fabs(p.gyro[1].W.Kd - W.Kd) < 1e-12 * W.Kd);
	print_message("W_el @200 Hz: Kp %.6g A/rad, Ki %.6g A/(rad s), "
	              "Kd %.6g A s/rad\n", W.Kp, W.Ki, W.Kd);

	assert_int_equal(gyr_plant_rebalance_design(J_O, lam, kd, 0.0, &W),
	                 GYR_PLANT_EPARAM);
	assert_int_equal(gyr_plant_rebalance_design(-J_O, lam, kd, w, &W),
	                 GYR_PLANT_EPARAM);
	assert_int_equal(gyr_plant_rebalance_design(J_O, lam, kd, w, NULL),
	                 GYR_PLANT_EINVAL);
}

/* The loop design in action: an impulse-free start with a rate step; the
 * response's slowest mode decays like exp(-w t / 2).  After 10 ms the error
 * is below exp(-6.28) of the initial one. */
static void test_rebalance_settling(void **state)
{
	static const double w[3] = { 1.0, 0.0, 0.0 };
	struct gyr_plant_params p;
	struct gyr_plant_state s;
	struct gyr_plant_meas m;
	struct gyr_profile prof;
	unsigned j;

	(void)state;
	assert_int_equal(gyr_plant_params_default(&p), GYR_PLANT_OK);
	for (j = 0; j < 3u; j++)
		p.gyro[j].theta_O = 0.0;
	assert_int_equal(gyr_profile_init(&prof, w), GYR_PLANT_OK);
	assert_int_equal(gyr_plant_state_init(&s, 0.0), GYR_PLANT_OK);
	run_plant(&p, &s, NULL, &prof, 10);
	assert_int_equal(gyr_plant_measure(&p, &s, NULL, NULL, &m), GYR_PLANT_OK);
	assert_true(fabs(m.w_meas[0] - 1.0) < 2.0 * exp(-0.5 * 2.0 * TPI * 200.0 *
	                                                 0.01));
}

/* ---------------------------------------------------------------- */

static void test_profile_derivatives(void **state)
{
	static const double w0[3] = { 0.1, -0.2, 0.3 };
	struct gyr_profile p;
	const double d = 1e-6;
	int k;

	(void)state;
	assert_int_equal(gyr_profile_init(&p, w0), GYR_PLANT_OK);
	assert_int_equal(gyr_profile_add_step(&p, 0, 0.8, 0.1, 0.02), GYR_PLANT_OK);
	assert_int_equal(gyr_profile_add_step(&p, 2, -0.5, 0.15, 0.05),
	                 GYR_PLANT_OK);
	assert_int_equal(gyr_profile_add_sine(&p, 0, 0.05, 20.0, 0.3), GYR_PLANT_OK);
	assert_int_equal(gyr_profile_add_sine(&p, 1, 0.2, 1.0, -0.7), GYR_PLANT_OK);
	assert_int_equal(gyr_profile_add_sine(&p, 1, 0.1, 7.5, 2.0), GYR_PLANT_OK);
	assert_int_equal(gyr_profile_add_manoeuvre(&p, 0.05, 0.6, 0.04),
	                 GYR_PLANT_OK);
	for (k = 0; k < 997; k++) {
		double t = 0.3 * (k + 0.5) / 997.0;
		double w[3], dw[3], wp[3], wm[3];
		unsigned a, r;
		int near_kink = 0;

		/* w'' jumps at ramp ends: a central difference across one is
		 * only O(d) accurate, so skip those few points */
		for (r = 0; r < p.n_ramps; r++)
			if (fabs(t - p.ramp[r].t0) < 10.0 * d ||
			    fabs(t - p.ramp[r].t0 - p.ramp[r].duration) < 10.0 * d)
				near_kink = 1;
		if (near_kink)
			continue;
		assert_int_equal(gyr_profile_eval(&p, t, w, dw), GYR_PLANT_OK);
		assert_int_equal(gyr_profile_eval(&p, t + d, wp, NULL), GYR_PLANT_OK);
		assert_int_equal(gyr_profile_eval(&p, t - d, wm, NULL), GYR_PLANT_OK);
		for (a = 0; a < 3u; a++) {
			double fd = (wp[a] - wm[a]) / (2.0 * d);

			assert_true(fabs(fd - dw[a]) < 1e-6 + 1e-7 * fabs(dw[a]));
		}
	}
}

static void test_profile_shapes(void **state)
{
	struct gyr_profile p;
	double w[3], dw[3];
	unsigned a;

	(void)state;
	assert_int_equal(gyr_profile_init(&p, NULL), GYR_PLANT_OK);
	assert_int_equal(gyr_profile_add_step(&p, 1, 2.0, 1.0, 0.1), GYR_PLANT_OK);
	assert_int_equal(gyr_profile_eval(&p, 1.0, w, dw), GYR_PLANT_OK);
	assert_true(fabs(w[1]) < 1e-15 && fabs(dw[1]) < 1e-12);
	assert_int_equal(gyr_profile_eval(&p, 1.05, w, dw), GYR_PLANT_OK);
	/* midpoint: half the step, peak slope pi*delta/(2*ramp) */
	assert_true(fabs(w[1] - 1.0) < 1e-12);
	assert_true(fabs(dw[1] - TPI * 2.0 / 0.2) < 1e-9);
	assert_int_equal(gyr_profile_eval(&p, 1.1 + 1e-12, w, dw), GYR_PLANT_OK);
	assert_true(fabs(w[1] - 2.0) < 1e-12 && fabs(dw[1]) < 1e-12);

	/* manoeuvre returns all rates to zero after t0 + 5 ramp */
	assert_int_equal(gyr_profile_init(&p, NULL), GYR_PLANT_OK);
	assert_int_equal(gyr_profile_add_manoeuvre(&p, 0.5, 1.0, 0.2), GYR_PLANT_OK);
	assert_int_equal(gyr_profile_eval(&p, 0.5 + 2.5 * 0.2, w, dw), GYR_PLANT_OK);
	assert_true(fabs(w[0] - 1.0) < 1e-12 && fabs(w[1] + 0.6) < 1e-12 &&
	            fabs(w[2] - 0.8) < 1e-12);
	assert_int_equal(gyr_profile_eval(&p, 0.5 + 5.0 * 0.2 + 1e-9, w, dw),
	                 GYR_PLANT_OK);
	for (a = 0; a < 3u; a++)
		assert_true(fabs(w[a]) < 1e-12 && fabs(dw[a]) < 1e-12);
	assert_int_equal(p.n_ramps, 6);
}

/* ---------------------------------------------------------------- */

static void test_noise_statistics(void **state)
{
	struct gyr_plant_params p;
	struct gyr_plant_state s;
	struct gyr_plant_meas_cfg cfg = { 1e-4, 2e-5, 0.0, 0.0 };
	struct gyr_plant_rng rng;
	struct gyr_plant_meas m;
	double si = 0.0, si2 = 0.0, sg = 0.0, sg2 = 0.0, n, in1 = 0.0;
	double mi, sdi, mg, sdg, frac;
	int k;
	unsigned j;

	(void)state;
	assert_int_equal(gyr_plant_params_default(&p), GYR_PLANT_OK);
	assert_int_equal(gyr_plant_state_init(&s, 0.0), GYR_PLANT_OK);
	gyr_plant_rng_seed(&rng, 12345u);
	for (k = 0; k < 10000; k++) {
		assert_int_equal(gyr_plant_measure(&p, &s, &cfg, &rng, &m),
		                 GYR_PLANT_OK);
		for (j = 0; j < 3u; j++) {
			si += m.i[j];
			si2 += m.i[j] * m.i[j];
			sg += m.gamma[j];
			sg2 += m.gamma[j] * m.gamma[j];
			if (fabs(m.i[j]) < 1e-4)
				in1 += 1.0;
		}
	}
	n = 30000.0;
	mi = si / n;
	sdi = sqrt((si2 - n * mi * mi) / (n - 1.0));
	mg = sg / n;
	sdg = sqrt((sg2 - n * mg * mg) / (n - 1.0));
	frac = in1 / n;
	print_message("noise: i mean %.3e std %.4e; gamma mean %.3e std %.4e; "
	              "P(|x|<1 sd) %.4f\n", mi, sdi, mg, sdg, frac);
	/* 5-sigma bounds: mean SE sd/sqrt(n), std SE ~ sd/sqrt(2n) */
	assert_true(fabs(mi) < 5.0 * 1e-4 / sqrt(n));
	assert_true(fabs(mg) < 5.0 * 2e-5 / sqrt(n));
	assert_true(fabs(sdi / 1e-4 - 1.0) < 5.0 / sqrt(2.0 * n));
	assert_true(fabs(sdg / 2e-5 - 1.0) < 5.0 / sqrt(2.0 * n));
	/* Gaussian shape: P(|x| < sigma) = erf(1/sqrt 2) = 0.682689 */
	assert_true(fabs(frac - 0.682689) <
	            5.0 * sqrt(0.682689 * 0.317311 / n));
	/* w_meas is the measured current scaled by k_d/H_nom */
	assert_true(fabs(m.w_meas[2] - 1000.0 * m.i[2] / p.gyro[2].H_nom) < 1e-15);
}

static void test_noise_deterministic(void **state)
{
	struct gyr_plant_params p;
	struct gyr_plant_state s;
	struct gyr_plant_meas_cfg cfg = { 1e-4, 2e-5, 0.0, 0.0 };
	struct gyr_plant_rng r1, r2, r3;
	struct gyr_plant_meas m1, m2, m3;
	int k, differ = 0;

	(void)state;
	assert_int_equal(gyr_plant_params_default(&p), GYR_PLANT_OK);
	assert_int_equal(gyr_plant_state_init(&s, 0.0), GYR_PLANT_OK);
	gyr_plant_rng_seed(&r1, 7u);
	gyr_plant_rng_seed(&r2, 7u);
	gyr_plant_rng_seed(&r3, 8u);
	for (k = 0; k < 100; k++) {
		assert_int_equal(gyr_plant_measure(&p, &s, &cfg, &r1, &m1), 0);
		assert_int_equal(gyr_plant_measure(&p, &s, &cfg, &r2, &m2), 0);
		assert_int_equal(gyr_plant_measure(&p, &s, &cfg, &r3, &m3), 0);
		assert_memory_equal(&m1, &m2, sizeof m1);
		if (memcmp(&m1, &m3, sizeof m1) != 0)
			differ = 1;
	}
	assert_true(differ);
	/* splitmix64 reference: seed 0 -> first output 0xE220A8397B1DCDAF */
	gyr_plant_rng_seed(&r1, 0u);
	assert_true(gyr_plant_rng_u64(&r1) == UINT64_C(0xE220A8397B1DCDAF));
}

static int on_grid(double x, double lsb)
{
	double q = x / lsb;

	return fabs(q - round(q)) < 1e-6;
}

static void test_quantisation(void **state)
{
	struct gyr_plant_params p;
	struct gyr_plant_state s;
	struct gyr_plant_meas_cfg cfg = { 3e-6, 4e-5, 1e-9, 1e-7 };
	struct gyr_plant_meas_cfg qonly = { 0.0, 0.0, 1e-9, 1e-7 };
	struct gyr_plant_rng rng;
	struct gyr_plant_meas m;
	double itrue[3];
	unsigned j;
	int k;

	(void)state;
	assert_int_equal(gyr_plant_params_default(&p), GYR_PLANT_OK);
	assert_int_equal(gyr_plant_state_init(&s, 0.0), GYR_PLANT_OK);
	s.integ[0] = 1.234567e-6;
	s.beta[1] = -3.3e-4;
	s.betadot[2] = 0.0123;
	s.gamma[0] = 0.0123456789;
	s.gamma[1] = -0.00987654321;
	s.gamma[2] = 1.5e-8;
	for (j = 0; j < 3u; j++) /* independent current from the PID law */
		itrue[j] = p.gyro[j].W.Kp * s.beta[j] + p.gyro[j].W.Ki * s.integ[j] +
		           p.gyro[j].W.Kd * s.betadot[j];
	gyr_plant_rng_seed(&rng, 99u);
	for (k = 0; k < 200; k++) {
		assert_int_equal(gyr_plant_measure(&p, &s, &cfg, &rng, &m), 0);
		for (j = 0; j < 3u; j++) {
			assert_true(on_grid(m.i[j], 1e-9));
			assert_true(on_grid(m.gamma[j], 1e-7));
		}
	}
	assert_int_equal(gyr_plant_measure(&p, &s, &qonly, NULL, &m), 0);
	for (j = 0; j < 3u; j++) {
		assert_true(on_grid(m.i[j], 1e-9) && on_grid(m.gamma[j], 1e-7));
		assert_true(fabs(m.i[j] - itrue[j]) <= 0.5e-9 * (1.0 + 1e-9));
		assert_true(fabs(m.gamma[j] - s.gamma[j]) <= 0.5e-7 * (1.0 + 1e-9));
	}
	assert_true(fabs(m.gamma[2]) < 1e-300); /* 1.5e-8 rounds to 0 */
	assert_true(fabs(m.gamma[0] - 0.0123457) < 1e-12);
}

/* ---------------------------------------------------------------- */

static void test_param_validation(void **state)
{
	struct gyr_plant_params p0, p;
	struct gyr_plant_state s;
	struct gyr_profile prof;
	struct gyr_plant_meas m;
	struct gyr_plant_meas_cfg bad = { -1.0, 0.0, 0.0, 0.0 };
	struct gyr_plant_meas_cfg noisy = { 1e-3, 0.0, 0.0, 0.0 };
	struct gyr_motor_params mp = paper_motor();
	double x[2] = { 0.0, 0.0 }, d1, d2;

	(void)state;
	assert_int_equal(gyr_plant_params_default(&p0), GYR_PLANT_OK);
	assert_int_equal(gyr_plant_params_validate(&p0), GYR_PLANT_OK);
	assert_int_equal(gyr_plant_params_validate(NULL), GYR_PLANT_EINVAL);
	assert_int_equal(gyr_plant_params_default(NULL), GYR_PLANT_EINVAL);

#define EXPECT_BAD(stmt, code)                                          \
	do {                                                            \
		p = p0;                                                 \
		stmt;                                                   \
		assert_int_equal(gyr_plant_params_validate(&p), (code)); \
	} while (0)
	EXPECT_BAD(p.motor[0].J = 0.0, GYR_PLANT_EPARAM);
	EXPECT_BAD(p.motor[1].J = -0.03, GYR_PLANT_EPARAM);
	EXPECT_BAD(p.motor[2].J = DNAN, GYR_PLANT_EPARAM);
	EXPECT_BAD(p.motor[0].n = -0.1, GYR_PLANT_EPARAM);
	EXPECT_BAD(p.motor[0].m = 0.0, GYR_PLANT_EPARAM);
	EXPECT_BAD(p.motor[0].chi = 0.0, GYR_PLANT_EPARAM);
	EXPECT_BAD(p.motor[0].chi = DINF, GYR_PLANT_EPARAM);
	EXPECT_BAD(p.gyro[0].J_O = 0.0, GYR_PLANT_EPARAM);
	EXPECT_BAD(p.gyro[1].lambda = -1.0, GYR_PLANT_EPARAM);
	EXPECT_BAD(p.gyro[2].k_d = 0.0, GYR_PLANT_EPARAM);
	EXPECT_BAD(p.gyro[0].H = DNAN, GYR_PLANT_EPARAM);
	EXPECT_BAD(p.gyro[0].H_nom = -1.0, GYR_PLANT_EPARAM);
	EXPECT_BAD(p.gyro[0].J_S = 0.0, GYR_PLANT_EPARAM);
	EXPECT_BAD(p.gyro[0].theta_O = 0.2, GYR_PLANT_EPARAM);
	EXPECT_BAD(p.gyro[0].theta_R = DNAN, GYR_PLANT_EPARAM);
	EXPECT_BAD(p.gyro[0].W.Kp = DNAN, GYR_PLANT_EPARAM);
	EXPECT_BAD(p.gyro[1].W.Ki = -1.0, GYR_PLANT_EUNSTABLE);
	/* Routh: a2 a1 > a3 a0 violated by a huge integral gain */
	EXPECT_BAD(p.gyro[2].W.Ki *= 10.0, GYR_PLANT_EUNSTABLE);
	EXPECT_BAD(p.dist[0].ripple_hz = -1.0, GYR_PLANT_EPARAM);
	EXPECT_BAD(p.dist[1].friction = DINF, GYR_PLANT_EPARAM);
	EXPECT_BAD(p.dist[2].step_time = DNAN, GYR_PLANT_EPARAM);
#undef EXPECT_BAD

	/* a bad parameter stops gyr_plant_step and leaves the state alone */
	assert_int_equal(gyr_plant_state_init(&s, 0.25), GYR_PLANT_OK);
	p = p0;
	p.motor[1].J = 0.0;
	assert_int_equal(gyr_plant_step(&p, &s, NULL, NULL, 1e-3, 4),
	                 GYR_PLANT_EPARAM);
	assert_true(fabs(s.t - 0.25) < 1e-300);
	assert_int_equal(gyr_plant_step(&p0, &s, NULL, NULL, 0.0, 4),
	                 GYR_PLANT_EINVAL);
	assert_int_equal(gyr_plant_step(&p0, &s, NULL, NULL, -1e-3, 4),
	                 GYR_PLANT_EINVAL);
	assert_int_equal(gyr_plant_step(&p0, &s, NULL, NULL, 1e-3, 0),
	                 GYR_PLANT_EINVAL);
	assert_int_equal(gyr_plant_step(&p0, &s, NULL, NULL, DNAN, 1),
	                 GYR_PLANT_EINVAL);
	assert_int_equal(gyr_plant_step(NULL, &s, NULL, NULL, 1e-3, 1),
	                 GYR_PLANT_EINVAL);
	s.beta[0] = DNAN;
	assert_int_equal(gyr_plant_step(&p0, &s, NULL, NULL, 1e-3, 1),
	                 GYR_PLANT_EINVAL);
	assert_int_equal(gyr_plant_state_init(&s, DNAN), GYR_PLANT_EINVAL);

	/* single-motor helpers */
	mp.J = 0.0;
	assert_int_equal(gyr_plant_motor_step_rk4(&mp, x, 0.1, 0.0, 1e-3, 1),
	                 GYR_PLANT_EPARAM);
	assert_int_equal(gyr_plant_motor_deriv(&mp, 0.0, 0.0, 0.1, 0.0, &d1, &d2),
	                 GYR_PLANT_EPARAM);
	mp = paper_motor();
	assert_int_equal(gyr_plant_motor_step_rk4(&mp, x, DNAN, 0.0, 1e-3, 1),
	                 GYR_PLANT_EINVAL);
	assert_int_equal(gyr_plant_motor_step_rk4(&mp, x, 0.1, 0.0, 1e-3, 0),
	                 GYR_PLANT_EINVAL);
	assert_int_equal(gyr_plant_motor_deriv(&mp, 0.01, 0.2, 0.12, 0.05, &d1,
	                                       &d2), GYR_PLANT_OK);
	/* hand value: (0.12 - 0.2*0.2 - 12*0.01 - 1*0.05)/0.03 */
	assert_true(fabs(d1 - 0.2) < 1e-15);
	assert_true(fabs(d2 - (0.12 - 0.04 - 0.12 - 0.05) / 0.03) < 1e-12);

	/* profiles */
	assert_int_equal(gyr_profile_init(&prof, NULL), GYR_PLANT_OK);
	assert_int_equal(gyr_profile_add_step(&prof, 3, 1.0, 0.0, 0.1),
	                 GYR_PLANT_EINVAL);
	assert_int_equal(gyr_profile_add_step(&prof, 0, 1.0, 0.0, 0.0),
	                 GYR_PLANT_EPARAM);
	assert_int_equal(gyr_profile_add_step(&prof, 0, DNAN, 0.0, 0.1),
	                 GYR_PLANT_EPARAM);
	assert_int_equal(gyr_profile_add_sine(&prof, 1, 1.0, -2.0, 0.0),
	                 GYR_PLANT_EPARAM);
	assert_int_equal(gyr_profile_add_manoeuvre(&prof, 0.0, 1.0, -0.1),
	                 GYR_PLANT_EPARAM);
	prof.n_sines = GYR_PROFILE_MAX_SINES + 1u;
	assert_int_equal(gyr_profile_validate(&prof), GYR_PLANT_EPARAM);
	assert_int_equal(gyr_plant_step(&p0, &s, NULL, &prof, 1e-3, 1),
	                 GYR_PLANT_EPARAM);
	assert_int_equal(gyr_profile_init(&prof, NULL), GYR_PLANT_OK);
	prof.ramp[0].axis = 5;
	prof.ramp[0].duration = 0.1;
	prof.n_ramps = 1;
	assert_int_equal(gyr_profile_eval(&prof, 0.0, NULL, NULL), GYR_PLANT_EPARAM);

	/* measurement config */
	assert_int_equal(gyr_plant_state_init(&s, 0.0), GYR_PLANT_OK);
	assert_int_equal(gyr_plant_measure(&p0, &s, &bad, NULL, &m),
	                 GYR_PLANT_EPARAM);
	assert_int_equal(gyr_plant_measure(&p0, &s, &noisy, NULL, &m),
	                 GYR_PLANT_EINVAL);
}

int main(void)
{
	const struct CMUnitTest tests[] = {
		cmocka_unit_test(test_motor_closed_form),
		cmocka_unit_test(test_motor_rk4_order),
		cmocka_unit_test(test_plant_motor_matches_helper),
		cmocka_unit_test(test_plant_dist_step_closed_form),
		cmocka_unit_test(test_gyro_steady_state),
		cmocka_unit_test(test_gyro_hunting_scale_factor),
		cmocka_unit_test(test_gyro_acceleration_terms),
		cmocka_unit_test(test_rebalance_design),
		cmocka_unit_test(test_rebalance_settling),
		cmocka_unit_test(test_profile_derivatives),
		cmocka_unit_test(test_profile_shapes),
		cmocka_unit_test(test_noise_statistics),
		cmocka_unit_test(test_noise_deterministic),
		cmocka_unit_test(test_quantisation),
		cmocka_unit_test(test_param_validation),
	};

	return cmocka_run_group_tests(tests, NULL, NULL);
}
