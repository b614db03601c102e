/*
 * test_comp.c - the rate compensation against derivations done here: the
 * forward eq. (2)-(4) in steady state built in the test and inverted by the
 * module, the cyclic cross-axis system solved by iteration, the friction
 * window against a signal with a known mean, the circuit path's correction
 * current against the error torque written out term by term.
 */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#include <cmocka.h>

#include "gyr_comp.h"
#include "gyr_plant.h"

/* A calibration with every term visible: H != H_nom, distinct angles. */
static void config_test(struct gyr_comp_config *c, enum gyr_comp_mode mode)
{
	gyr_comp_config_default(c);
	c->mode = mode;
	c->gyro[0].H *= 1.002;
	c->gyro[1].H *= 0.997;
	c->gyro[2].theta_O = 3.0e-3;
	c->gyro[1].theta_R = -2.0e-3;
	assert_int_equal(gyr_comp_config_validate(c), GYR_COMP_OK);
}

/* cp from c, and inputs with every channel valid and nothing else set. */
static void start(struct gyr_comp *cp, const struct gyr_comp_config *c, struct gyr_comp_in *in)
{
	gyr_comp_init(cp, c);
	memset(in, 0, sizeof *in);
	for (unsigned j = 0; j < 3; j++)
		in->valid[j] = true;
}

/* k_d i_total of gyro j by eq. (2) with beta = beta' = beta'' = 0. */
static double forward_torque(const struct gyr_comp_gyro *g, double w_in, double w_spin,
			     double a_out, double a_spin, double gd)
{
	return (g->H + g->J_S * gd) * (w_in - w_spin * g->theta_O) + g->J_O * a_out +
	       g->J_S * g->theta_R * a_spin;
}

static const double W[3] = { 1.3, -0.7, 0.45 };    /* body rate, rad/s */
static const double GD[3] = { 0.16, -0.09, 0.05 }; /* hunting rates, rad/s */
static const double A[3] = { 2.5, -12.0, 7.0 };    /* body accelerations, rad/s^2 */

static void currents_for(const struct gyr_comp_config *c, double i[3])
{
	for (unsigned j = 0; j < 3; j++) {
		unsigned o = (j + 1) % 3, s = (j + 2) % 3;

		i[j] = forward_torque(&c->gyro[j], W[j], W[s], A[o], A[s], GD[j]) / c->gyro[j].k_d;
	}
}

static void test_inversion_is_exact(void **state)
{
	struct gyr_comp_config c;
	double i[3], w[3], r[3], it[3] = { W[0], W[1], W[2] };

	(void)state;
	config_test(&c, GYR_COMP_ALGORITHMIC);
	currents_for(&c, i);
	gyr_comp_invert(&c, i, GD, A, w);
	for (unsigned j = 0; j < 3; j++)
		assert_true(fabs(w[j] - W[j]) < 1e-13);
	/* The same through an independent route: R_j by hand, then the cyclic
	 * system w_j = R_j + th_j w_(j+2)%3 by fixed-point iteration. */
	for (unsigned j = 0; j < 3; j++) {
		const struct gyr_comp_gyro *g = &c.gyro[j];
		r[j] = (g->k_d * i[j] - g->J_O * A[(j + 1) % 3] -
			g->J_S * g->theta_R * A[(j + 2) % 3]) /
		       (g->H + g->J_S * GD[j]);
		it[j] = 0.0;
	}
	for (unsigned n = 0; n < 40; n++)
		for (unsigned j = 0; j < 3; j++)
			it[j] = r[j] + c.gyro[j].theta_O * it[(j + 2) % 3];
	for (unsigned j = 0; j < 3; j++)
		assert_true(fabs(w[j] - it[j]) < 1e-14);
}

/* The scale-factor term alone: a constant rate and a constant gamma' on
 * gyro 0 with no angles or accelerations: w = k_d i / (H + J_S gamma'). */
static void test_scale_factor_closed_form(void **state)
{
	struct gyr_comp_config c;
	struct gyr_comp cp;
	struct gyr_comp_in in;
	struct gyr_comp_out out;
	double w = 1.5, gd = 0.16;

	(void)state;
	gyr_comp_config_default(&c);
	c.mode = GYR_COMP_ALGORITHMIC;
	for (unsigned j = 0; j < 3; j++)
		c.gyro[j].theta_O = c.gyro[j].theta_R = 0.0;
	start(&cp, &c, &in);
	/* i = (H + J_S gd) w / k_d: the rotor's momentum is J_S (Omega + gd) */
	in.i_A[0] = (GYR_PLANT_DEFAULT_J_S * (GYR_PLANT_DEFAULT_OMEGA + gd)) * w /
		    GYR_PLANT_DEFAULT_K_D;
	in.gammadot[0] = gd;
	gyr_comp_step(&cp, &in, &out);
	assert_true(fabs(out.rate[0] - w) < 1e-13);
	/* uncorrected, the relative error is gd / Omega = 6.4e-5 */
	assert_true(fabs((out.rate_raw[0] - w) / w - gd / GYR_PLANT_DEFAULT_OMEGA) < 1e-12);
	assert_true(fabs(out.e_sf[0] - GYR_PLANT_DEFAULT_J_S * gd * w / GYR_PLANT_DEFAULT_H) <
		    1e-15);
}

static void test_terms_sum_to_raw_rate(void **state)
{
	struct gyr_comp_config c;
	struct gyr_comp_out out;
	double i[3];

	(void)state;
	config_test(&c, GYR_COMP_ALGORITHMIC);
	currents_for(&c, i);
	gyr_comp_terms(&c, W, GD, A, &out);
	for (unsigned j = 0; j < 3; j++) {
		double raw = c.gyro[j].k_d * i[j] / c.gyro[j].H_nom;
		double sum = W[j] + out.e_sf[j] + out.e_cross[j] + out.e_out[j] + out.e_spin[j] +
			     out.e_h[j];
		assert_true(fabs(raw - sum) < 1e-13);
	}
	/* e_out of gyro 0 is J_O w'_eta / H_nom */
	assert_true(fabs(out.e_out[0] - c.gyro[0].J_O * A[1] / c.gyro[0].H_nom) < 1e-16);
}

/* Motor m's X3 is the acceleration about axis (m+2)%3, less the friction. */
static void test_axis_mapping_and_friction_window(void **state)
{
	struct gyr_comp_config c;
	struct gyr_comp cp;
	struct gyr_comp_in in;
	struct gyr_comp_out out;
	const double f[3] = { 0.3333, 0.4, 0.2667 };

	(void)state;
	gyr_comp_config_default(&c);
	c.mode = GYR_COMP_ALGORITHMIC;
	c.accel_mode = GYR_COMP_ACCEL_X3; /* the paper's a = X3 - f */
	c.friction_mode = GYR_COMP_FRICTION_STARTUP;
	c.settle_ticks = 10;
	c.window_ticks = 100;
	assert_int_equal(gyr_comp_config_validate(&c), GYR_COMP_OK);
	gyr_comp_init(&cp, &c);
	memset(&in, 0, sizeof in);
	in.dt_s = 1e-3;
	for (unsigned j = 0; j < 3; j++)
		in.valid[j] = true;
	for (unsigned k = 0; k < 110; k++) {
		/* a constant plus a sine with a whole number of periods over the
		 * window, and a large transient inside the settling ticks */
		for (unsigned m = 0; m < 3; m++)
			in.x3[m] = f[m] + 0.05 * sin(2.0 * 3.141592653589793 * 4.0 *
						     (double)(k - 10) / 100.0) +
				   (k < 10 ? 50.0 : 0.0);
		gyr_comp_step(&cp, &in, &out);
		assert_int_equal(out.friction_ready, k == 109);
	}
	for (unsigned m = 0; m < 3; m++)
		assert_true(fabs(cp.friction[m] - f[m]) < 1e-12);
	in.x3[0] = f[0] + 1.0; /* motor 0 spins about zeta */
	in.x3[1] = f[1] + 2.0; /* motor 1 about xi */
	in.x3[2] = f[2] + 3.0; /* motor 2 about eta */
	gyr_comp_step(&cp, &in, &out);
	assert_true(fabs(out.accel[0] - 2.0) < 1e-12);
	assert_true(fabs(out.accel[1] - 3.0) < 1e-12);
	assert_true(fabs(out.accel[2] - 1.0) < 1e-12);
	/* a dead motor contributes nothing */
	in.valid[1] = false;
	gyr_comp_step(&cp, &in, &out);
	assert_true(fabs(out.accel[0]) < 1e-300);
}

/* Circuit: icorr = (predicted error torque) / k_d, the torque written out. */
static void test_circuit_current_is_error_torque_over_kd(void **state)
{
	struct gyr_comp_config c;
	struct gyr_comp cp;
	struct gyr_comp_in in;
	struct gyr_comp_out out;
	double i[3], a_m[3];

	(void)state;
	config_test(&c, GYR_COMP_CIRCUIT);
	c.accel_mode = GYR_COMP_ACCEL_X3;
	gyr_comp_init(&cp, &c);
	in.dt_s = 1e-3;
	currents_for(&c, i);
	/* X3 of motor m = acceleration about (m+2)%3 (friction 0 in the config) */
	for (unsigned m = 0; m < 3; m++)
		a_m[m] = A[(m + 2) % 3];
	for (unsigned j = 0; j < 3; j++) {
		in.icorr_A[j] = 1e-4 * (double)(j + 1); /* applied last period */
		in.i_A[j] = i[j] - in.icorr_A[j];
		in.gammadot[j] = GD[j];
		in.x3[j] = a_m[j];
		in.valid[j] = true;
	}
	gyr_comp_step(&cp, &in, &out);
	for (unsigned j = 0; j < 3; j++) {
		const struct gyr_comp_gyro *g = &c.gyro[j];
		unsigned o = (j + 1) % 3, s = (j + 2) % 3;
		double torque = g->J_S * GD[j] * W[j] - (g->H + g->J_S * GD[j]) * W[s] * g->theta_O +
				g->J_O * A[o] + g->J_S * g->theta_R * A[s] + (g->H - g->H_nom) * W[j];

		assert_true(fabs(out.icorr_A[j] - torque / g->k_d) < 1e-15);
		/* the published rate is the plain one */
		assert_true(fabs(out.rate[j] - g->k_d * in.i_A[j] / g->H_nom) < 1e-15);
		/* with that correction, k_d (i_total - icorr) = H_nom w exactly */
		assert_true(fabs(g->k_d * (i[j] - out.icorr_A[j]) - g->H_nom * W[j]) < 1e-11);
	}
	/* a huge acceleration is clamped to the codec's range and counted */
	in.x3[2] = 1e5;
	gyr_comp_step(&cp, &in, &out);
	assert_true(fabs(fabs(out.icorr_A[0]) - GYR_COMP_ICORR_MAX_A) < 1e-15);
	assert_true(cp.icorr_clamped >= 1);
}

static void test_mode_none_and_switches(void **state)
{
	struct gyr_comp_config c;
	struct gyr_comp cp;
	struct gyr_comp_in in;
	struct gyr_comp_out out;
	double i[3];

	(void)state;
	config_test(&c, GYR_COMP_NONE);
	c.accel_mode = GYR_COMP_ACCEL_X3;
	gyr_comp_init(&cp, &c);
	currents_for(&c, i);
	in.dt_s = 1e-3;
	for (unsigned j = 0; j < 3; j++) {
		in.i_A[j] = i[j];
		in.icorr_A[j] = 0.0;
		in.gammadot[j] = GD[j];
		in.x3[j] = A[(j + 2) % 3];
		in.valid[j] = true;
	}
	gyr_comp_step(&cp, &in, &out);
	for (unsigned j = 0; j < 3; j++) {
		assert_true(fabs(out.rate[j] - out.rate_raw[j]) < 1e-300);
		assert_true(fabs(out.icorr_A[j]) < 1e-300);
	}
	/* only the cross-axis term on: the rest of the error stays, up to its
	 * coupling through the angles (|theta| <= 3e-3) */
	c.mode = GYR_COMP_ALGORITHMIC;
	c.use_sf = c.use_out = c.use_spin = false;
	gyr_comp_init(&cp, &c);
	gyr_comp_step(&cp, &in, &out);
	{
		double left[3], lmax = 0.0;

		for (unsigned j = 0; j < 3; j++) {
			const struct gyr_comp_gyro *g = &c.gyro[j];
			unsigned s = (j + 2) % 3;

			left[j] = (g->J_S * GD[j] * (W[j] - W[s] * g->theta_O) +
				   g->J_O * A[(j + 1) % 3] + g->J_S * g->theta_R * A[s]) /
				  g->H;
			lmax = fmax(lmax, fabs(left[j]));
		}
		for (unsigned j = 0; j < 3; j++)
			assert_true(fabs(out.rate[j] - W[j] - left[j]) < 4e-3 * lmax);
	}
	/* validation */
	c.gyro[1].H = 0.0;
	assert_int_equal(gyr_comp_config_validate(&c), GYR_COMP_EINVAL);
	config_test(&c, GYR_COMP_ALGORITHMIC);
	c.friction_mode = GYR_COMP_FRICTION_STARTUP;
	c.window_ticks = 0;
	assert_int_equal(gyr_comp_config_validate(&c), GYR_COMP_EINVAL);
	config_test(&c, GYR_COMP_ALGORITHMIC);
	c.track_tau_s = 1e-3; /* < 2 dt */
	assert_int_equal(gyr_comp_config_validate(&c), GYR_COMP_EINVAL);
	config_test(&c, GYR_COMP_ALGORITHMIC);
	c.accel_mode = GYR_COMP_ACCEL_FUSED;
	c.fuse_order = 3;
	assert_int_equal(gyr_comp_config_validate(&c), GYR_COMP_EINVAL);
	c.fuse_order = 0;
	assert_int_equal(gyr_comp_config_validate(&c), GYR_COMP_EINVAL);
	c.fuse_order = 1;
	c.fuse_tau_s = 0.0;
	assert_int_equal(gyr_comp_config_validate(&c), GYR_COMP_EINVAL);
	c.fuse_tau_s = 2e-3;
	c.fuse_x3 = 1.5;
	assert_int_equal(gyr_comp_config_validate(&c), GYR_COMP_EINVAL);
	c.fuse_x3 = 0.5;
	assert_int_equal(gyr_comp_config_validate(&c), GYR_COMP_OK);
	c.accel_mode = (enum gyr_comp_accel)7;
	assert_int_equal(gyr_comp_config_validate(&c), GYR_COMP_EINVAL);
}

/*
 * The fused acceleration against the continuous-time responses, written
 * out here.  Body axis a's estimate is s/(1 + s tau)^N of its rate plus
 * k [1 - 1/(1 + s tau)^N] of X3 - f.  Inputs that are linear between the
 * samples (a rate ramp from rest, an X3 ramp) have closed-form responses,
 * and the module discretises exactly for such inputs, so the samples agree
 * to rounding whatever the step lengths:
 *   rate ramp w = r t (t >= 0):   N = 1: r (1 - e^(-t/tau))
 *                                 N = 2: r [1 - e^(-t/tau) (1 + t/tau)]
 *   X3 ramp x = b t, weight k:    N = 1: k b tau (1 - e^(-t/tau))
 *                                 N = 2: k b [2 tau - e^(-t/tau) (2 tau + t)]
 *   X3 step x0 at t = 0 (the start: the low-passes at 0, i.e. f right):
 *                                 N = 1: k x0 e^(-t/tau)
 *                                 N = 2: k x0 e^(-t/tau) (1 + t/tau)
 */
static const double DT_IRREGULAR[] = { 1e-3, 3e-3, 0.5e-3, 2e-3, 1e-3, 7e-3, 0.25e-3, 1e-3 };

static double ramp_rate_response(unsigned order, double tau, double r, double t)
{
	double e = exp(-t / tau);

	return order == 1 ? r * (1.0 - e) : r * (1.0 - e * (1.0 + t / tau));
}

static double ramp_x3_response(unsigned order, double tau, double k, double x0, double b,
			       double t)
{
	double e = exp(-t / tau);

	return order == 1 ? k * (b * tau * (1.0 - e) + x0 * e)
			  : k * (b * (2.0 * tau - e * (2.0 * tau + t)) + x0 * e * (1.0 + t / tau));
}

/* Currents of a body turning at w[] (no acceleration terms: the estimate
 * differentiates the rate inverted without them). */
static void currents_at(const struct gyr_comp_config *c, const double w[3], double i[3])
{
	for (unsigned j = 0; j < 3; j++)
		i[j] = forward_torque(&c->gyro[j], w[j], w[(j + 2) % 3], 0.0, 0.0, 0.0) /
		       c->gyro[j].k_d;
}

/* track: the paper's X3 path with friction tracking (track_tau_s = tau),
 * which is the first-order complementary filter with k = 1. */
static void run_fused_ramps(unsigned order, double tau, double k, bool track)
{
	struct gyr_comp_config c;
	struct gyr_comp cp;
	struct gyr_comp_in in;
	struct gyr_comp_out out;
	const double r[3] = { 2.0, -1.5, 0.7 };   /* rad/s^2, from t = 0 */
	const double b[3] = { 30.0, -12.0, 5.0 }; /* X3 ramps of motors 0..2, rad/s^3 */
	double t = 0.0, worst = 0.0;

	config_test(&c, GYR_COMP_ALGORITHMIC);
	c.accel_mode = GYR_COMP_ACCEL_FUSED;
	c.fuse_order = order;
	c.fuse_tau_s = tau;
	c.fuse_x3 = k;
	c.fuse_lead = 0.0;        /* the filter alone: the lead and gate are tested below */
	c.gate_noise_rad_s = 0.0;
	if (track) {
		c.accel_mode = GYR_COMP_ACCEL_X3;
		c.track_tau_s = tau;
	}
	assert_int_equal(gyr_comp_config_validate(&c), GYR_COMP_OK);
	start(&cp, &c, &in);
	for (unsigned n = 0; n < 4 * sizeof DT_IRREGULAR / sizeof DT_IRREGULAR[0]; n++) {
		double w[3];

		for (unsigned a = 0; a < 3; a++)
			w[a] = 0.3 + r[a] * t; /* a constant rate, then the ramp */
		currents_at(&c, w, in.i_A);
		for (unsigned m = 0; m < 3; m++)
			in.x3[m] = 0.25 + b[m] * t; /* friction 0 in the config */
		gyr_comp_step(&cp, &in, &out);
		for (unsigned a = 0; a < 3; a++) {
			unsigned m = (a + 1) % 3; /* the motor spinning about a */
			double want = ramp_rate_response(order, tau, r[a], t) +
				      ramp_x3_response(order, tau, k, 0.25, b[m], t);

			worst = fmax(worst, fabs(out.accel[a] - want));
		}
		in.dt_s = DT_IRREGULAR[n % (sizeof DT_IRREGULAR / sizeof DT_IRREGULAR[0])];
		t += in.dt_s;
	}
	print_message("      order %u tau %g k %g: worst |a_hat - closed form| %.2e\n", order, tau,
		      k, worst);
	assert_true(worst < 1e-9);
}

static void test_fused_matches_closed_form_at_any_step(void **state)
{
	(void)state;
	run_fused_ramps(1, 2e-3, 0.0, false);
	run_fused_ramps(2, 2e-3, 0.0, false);
	run_fused_ramps(1, 5e-3, 1.0, false);
	run_fused_ramps(2, 1e-3, 0.6, false);
	run_fused_ramps(1, 50e-3, 1.0, true);
}

/* A motor torque step with the body turning steadily: X3 jumps by M/J, the
 * default estimate stays at 0 (the paper's path reads M/J). */
static void test_torque_step_is_not_acceleration(void **state)
{
	struct gyr_comp_config c;
	struct gyr_comp cp, cx;
	struct gyr_comp_in in;
	struct gyr_comp_out out, ox;
	const double w[3] = { 1.0, -0.6, 0.8 };

	(void)state;
	config_test(&c, GYR_COMP_ALGORITHMIC);
	assert_int_equal(c.accel_mode, GYR_COMP_ACCEL_FUSED); /* the default */
	c.gate_noise_rad_s = 0.0; /* exact rates from the first step (the gate's own test below) */
	gyr_comp_init(&cp, &c);
	c.accel_mode = GYR_COMP_ACCEL_X3;
	gyr_comp_init(&cx, &c);
	memset(&in, 0, sizeof in);
	in.dt_s = 1e-3;
	currents_at(&c, w, in.i_A);
	for (unsigned j = 0; j < 3; j++) {
		in.gammadot[j] = 0.0;
		in.valid[j] = true;
	}
	for (unsigned k = 0; k < 200; k++) {
		for (unsigned m = 0; m < 3; m++)
			in.x3[m] = k >= 100 ? 4.0 : 0.0;
		gyr_comp_step(&cp, &in, &out);
		gyr_comp_step(&cx, &in, &ox);
		for (unsigned a = 0; a < 3; a++) {
			assert_true(fabs(out.accel[a]) < 1e-9);
			assert_true(fabs(out.rate[a] - w[a]) < 1e-12);
			assert_true(fabs(ox.accel[a] - (k >= 100 ? 4.0 : 0.0)) < 1e-12);
		}
	}
}

/* A step covering n periods counts n ticks in the start-up window, and the
 * mean is weighted by time. */
static void test_friction_window_counts_periods(void **state)
{
	struct gyr_comp_config c;
	struct gyr_comp cp;
	struct gyr_comp_in in;
	struct gyr_comp_out out;
	unsigned k;

	(void)state;
	gyr_comp_config_default(&c);
	c.accel_mode = GYR_COMP_ACCEL_X3;
	c.friction_mode = GYR_COMP_FRICTION_STARTUP;
	c.settle_ticks = 10;
	c.window_ticks = 100;
	start(&cp, &c, &in);
	/* steps of 2 periods: ticks 0, 2, .., 8 settle; then 50 steps of 2
	 * periods fill the window of 100; X3 alternates 3 and 1 */
	in.dt_s = 2e-3;
	for (k = 0; !cp.friction_ready && k < 1000; k++) {
		for (unsigned m = 0; m < 3; m++)
			in.x3[m] = (k & 1u) ? 1.0 : 3.0;
		gyr_comp_step(&cp, &in, &out);
	}
	assert_int_equal(k, 55);
	for (unsigned m = 0; m < 3; m++)
		assert_true(fabs(cp.friction[m] - 2.0) < 1e-12);
	/* a 1-period step and a 3-period step: weights 1 and 3 */
	c.settle_ticks = 0;
	c.window_ticks = 4;
	gyr_comp_init(&cp, &c);
	in.dt_s = 1e-3;
	for (unsigned m = 0; m < 3; m++)
		in.x3[m] = 8.0;
	gyr_comp_step(&cp, &in, &out);
	in.dt_s = 3e-3;
	for (unsigned m = 0; m < 3; m++)
		in.x3[m] = 0.0;
	gyr_comp_step(&cp, &in, &out);
	assert_true(cp.friction_ready);
	for (unsigned m = 0; m < 3; m++)
		assert_true(fabs(cp.friction[m] - 2.0) < 1e-12); /* (8 + 3 * 0) / 4 */
}

/*
 * The lead, against closed forms.  With the rate a parabola w = J t^2 / 2
 * sampled at a fixed h, the difference quotient is J (t_n - h/2) exactly,
 * and the first-order stage (a unit-gain discrete low-pass with pole
 * e = exp(-h/tau): written out, the module's step is
 *   a_n = ((1 - e)/h) (u_n - u_(n-1)) / (1 - e z^-1))
 * lags a ramp by e/(1 - e) steps.  So in steady state
 *   a_n = J (t_n - h/2 - h e/(1 - e)) + lead J h,
 * and lead = 1/2 takes back the half step.  At irregular steps the lead is
 * lead (a(t_n) - a(t_(n-1))) on the closed-form ramp response.
 */
static void test_lead_takes_back_the_half_step(void **state)
{
	static const double leads[] = { 0.0, 0.5, 1.0 };
	const double Jr[3] = { 3.0, -2.0, 0.5 }; /* rad/s^3 */
	const double h = 1e-3, tau = 4e-3, e = exp(-h / tau);

	(void)state;
	for (unsigned l = 0; l < 3; l++) {
		struct gyr_comp_config c;
		struct gyr_comp cp;
		struct gyr_comp_in in;
		struct gyr_comp_out out;
		double t = 0.0;

		config_test(&c, GYR_COMP_ALGORITHMIC);
		c.fuse_tau_s = tau;
		c.fuse_lead = leads[l];
		c.gate_noise_rad_s = 0.0;
		assert_int_equal(gyr_comp_config_validate(&c), GYR_COMP_OK);
		start(&cp, &c, &in);
		for (unsigned n = 0; n <= 400; n++) {
			double w[3];

			t = n * h;
			for (unsigned a = 0; a < 3; a++)
				w[a] = 0.2 + 0.5 * Jr[a] * t * t;
			currents_at(&c, w, in.i_A);
			gyr_comp_step(&cp, &in, &out);
			in.dt_s = h;
		}
		for (unsigned a = 0; a < 3; a++) {
			double want = Jr[a] * (t - h / 2.0 - h * e / (1.0 - e) + leads[l] * h);

			assert_true(fabs(out.accel[a] - want) < 1e-9 * fabs(Jr[a]));
		}
	}
	/* irregular steps: the rate ramp's closed-form response, led */
	{
		struct gyr_comp_config c;
		struct gyr_comp cp;
		struct gyr_comp_in in;
		struct gyr_comp_out out;
		const double r[3] = { 2.0, -1.5, 0.7 };
		double t = 0.0, t_prev = 0.0, worst = 0.0;
		const size_t nd = sizeof DT_IRREGULAR / sizeof DT_IRREGULAR[0];

		config_test(&c, GYR_COMP_ALGORITHMIC);
		c.fuse_lead = 0.5;
		c.gate_noise_rad_s = 0.0;
		start(&cp, &c, &in);
		for (unsigned n = 0; n < 4 * nd; n++) {
			double w[3];

			for (unsigned a = 0; a < 3; a++)
				w[a] = 0.3 + r[a] * t;
			currents_at(&c, w, in.i_A);
			gyr_comp_step(&cp, &in, &out);
			for (unsigned a = 0; a < 3; a++) {
				double now = ramp_rate_response(1, c.fuse_tau_s, r[a], t);
				double before = ramp_rate_response(1, c.fuse_tau_s, r[a], t_prev);
				double want = n == 0 ? now : now + 0.5 * (now - before);

				worst = fmax(worst, fabs(out.accel[a] - want));
			}
			in.dt_s = DT_IRREGULAR[n % nd];
			t_prev = t;
			t += in.dt_s;
		}
		print_message("      lead 0.5 at irregular steps: worst %.2e rad/s^2\n", worst);
		assert_true(worst < 1e-9);
	}
}

/*
 * The gate's noise power N against its closed form.  For white rate noise
 * of variance s^2, the first-order estimate's impulse response is
 * q_0 = alpha/h, q_k = -alpha^2 e^(k-1)/h (alpha = 1 - e), so
 *   sum q^2 = 2 alpha^2 / ((1 + e) h^2)
 * and with the lead L, y = (1 + L) q_k - L q_(k-1):
 *   sum y^2 = 2 alpha^2 / ((1 + e) h^2) [(1 + L)^2 + L^2 + L (1 + L) alpha].
 */
static void test_gate_noise_closed_form(void **state)
{
	static const double taus[] = { 1e-3, 4e-3, 0.05 };
	static const double leads[] = { 0.0, 0.5, 1.0 };
	static const double hs[] = { 1e-3, 2.5e-3 };

	(void)state;
	for (unsigned i = 0; i < 3; i++)
		for (unsigned l = 0; l < 3; l++)
			for (unsigned k = 0; k < 2; k++) {
				struct gyr_comp_config c;
				struct gyr_comp cp;
				double h = hs[k], e = exp(-h / taus[i]), al = 1.0 - e, L = leads[l];
				double s = 3e-5;
				double want = s * s * 2.0 * al * al / ((1.0 + e) * h * h) *
					      ((1.0 + L) * (1.0 + L) + L * L + L * (1.0 + L) * al);

				gyr_comp_config_default(&c);
				c.fuse_tau_s = taus[i];
				c.fuse_lead = L;
				c.dt_s = h;
				c.gate_noise_rad_s = s;
				assert_int_equal(gyr_comp_config_validate(&c), GYR_COMP_OK);
				gyr_comp_init(&cp, &c);
				assert_true(fabs(cp.gate_noise2 - want) < 1e-12 * want);
			}
}

/* Rates of a body at rest plus white noise of std s on each gyro's rate. */
static void noisy_rest(const struct gyr_comp_config *c, struct gyr_plant_rng *rng, double s,
		       const double w0[3], struct gyr_comp_in *in)
{
	double w[3];

	for (unsigned a = 0; a < 3; a++)
		w[a] = w0[a];
	currents_at(c, w, in->i_A);
	for (unsigned j = 0; j < 3; j++)
		in->i_A[j] += s * c->gyro[j].H_nom / c->gyro[j].k_d * gyr_plant_rng_normal(rng);
}

/*
 * N against a measurement: white rate noise through the module at rest
 * (order 1 and 2, 200 000 steps); the sample variance of the (ungated)
 * estimate agrees with N within 4 % (the estimate's correlation time is a
 * few steps, so its relative standard error is ~1 %).
 */
static void test_gate_noise_measured(void **state)
{
	(void)state;
	for (unsigned order = 1; order <= 2; order++) {
		struct gyr_comp_config c;
		struct gyr_comp cp;
		struct gyr_comp_in in;
		struct gyr_comp_out out;
		struct gyr_plant_rng rng;
		const double zero[3] = { 0.0, 0.0, 0.0 }, s = 2.65e-5;
		double sum = 0.0, sum2 = 0.0;
		unsigned n = 0;

		gyr_comp_config_default(&c);
		c.mode = GYR_COMP_ALGORITHMIC;
		c.fuse_order = order;
		c.fuse_tau_s = order == 1 ? 4e-3 : 2e-3;
		c.gate_noise_rad_s = s;
		assert_int_equal(gyr_comp_config_validate(&c), GYR_COMP_OK);
		gyr_comp_init(&cp, &c);
		gyr_plant_rng_seed(&rng, 7);
		memset(&in, 0, sizeof in);
		in.dt_s = c.dt_s;
		for (unsigned j = 0; j < 3; j++)
			in.valid[j] = true;
		for (unsigned k = 0; k < 200000; k++) {
			noisy_rest(&c, &rng, s, zero, &in);
			gyr_comp_step(&cp, &in, &out);
			if (k >= 1000) {
				sum += out.accel[0];
				sum2 += out.accel[0] * out.accel[0];
				n++;
			}
		}
		double var = sum2 / n - (sum / n) * (sum / n);

		print_message("      order %u: measured var %.4g, N %.4g (ratio %.4f)\n", order, var,
			      cp.gate_noise2, var / cp.gate_noise2);
		assert_true(fabs(var / cp.gate_noise2 - 1.0) < 0.04);
	}
}

/*
 * The gate's behaviour.  At rest with the rate noise it was set for, both
 * weights stay 0 (at gate_factor 2 the mean square must exceed twice its
 * mean), so the published rate is the inversion without acceleration and
 * cross terms.  Under a constant acceleration r the estimate settles at r,
 * its mean square at r^2 (time constant gate_tau_s), and the weight at
 * 1 - 2 N / r^2; the rotation opens the cross term's gate to
 * 1 - 2 s^2 / P with P the rate's mean square (closed form below).
 */
static void test_gate_closed_at_rest_open_on_signal(void **state)
{
	struct gyr_comp_config c;
	struct gyr_comp cp;
	struct gyr_comp_in in;
	struct gyr_comp_out out;
	struct gyr_plant_rng rng;
	const double zero[3] = { 0.0, 0.0, 0.0 }, s = 2.65e-5;
	unsigned open_a = 0, open_w = 0, n = 3000;

	(void)state;
	gyr_comp_config_default(&c);
	c.mode = GYR_COMP_ALGORITHMIC;
	assert_true(c.gate_noise_rad_s > 0.0); /* on by default */
	gyr_comp_init(&cp, &c);
	gyr_plant_rng_seed(&rng, 11);
	memset(&in, 0, sizeof in);
	in.dt_s = c.dt_s;
	for (unsigned j = 0; j < 3; j++)
		in.valid[j] = true;
	for (unsigned k = 0; k < n; k++) {
		noisy_rest(&c, &rng, s, zero, &in);
		gyr_comp_step(&cp, &in, &out);
		for (unsigned a = 0; a < 3; a++) {
			open_a += out.accel_gain[a] > 0.0;
			open_w += out.rate_gain[a] > 0.0;
			if (!(out.accel_gain[a] > 0.0) && !(out.rate_gain[a] > 0.0) &&
			    !(out.rate_gain[(a + 1) % 3] > 0.0) && !(out.rate_gain[(a + 2) % 3] > 0.0))
				/* nothing but the momentum: w = k_d i / (H + J_S gd), gd = 0 */
				assert_true(fabs(out.rate[a] - c.gyro[a].k_d * in.i_A[a] /
							       c.gyro[a].H) < 1e-15);
		}
	}
	print_message("      at rest: accel gate open %u, rate gate open %u of %u\n", open_a,
		      open_w, 3 * n);
	assert_true(open_a * 200u < 3u * n); /* under 0.5 % */
	assert_true(open_w * 200u < 3u * n);

	/* a constant acceleration r (a rate ramp) and a steady rotation */
	{
		const double r[3] = { 0.8, -0.3, 0.05 }, w0[3] = { 0.1, -0.02, 0.5 };
		double t = 0.0;

		gyr_comp_init(&cp, &c);
		for (unsigned k = 0; k <= 3000; k++) {
			double w[3];

			t = k * c.dt_s;
			for (unsigned a = 0; a < 3; a++)
				w[a] = w0[a] + r[a] * t;
			currents_at(&c, w, in.i_A);
			gyr_comp_step(&cp, &in, &out);
		}
		for (unsigned a = 0; a < 3; a++) {
			double ga = 1.0 - c.gate_factor * cp.gate_noise2 / (r[a] * r[a]);
			/* the rate's mean square: the discrete average
			 * sum (1 - e) e^k w(t - k h)^2 of a quadratic, with lag
			 * L = h e/(1 - e) and lag variance h^2 e/(1 - e)^2 */
			double e = exp(-c.dt_s / c.gate_tau_s), L = c.dt_s * e / (1.0 - e);
			double wl = w0[a] + r[a] * (t - L);
			double p = wl * wl + r[a] * r[a] * c.dt_s * c.dt_s * e / ((1.0 - e) * (1.0 - e));
			double gw = 1.0 - c.gate_factor * s * s / p;

			assert_true(fabs(out.accel_gain[a] - ga) < 1e-6);
			assert_true(fabs(out.rate_gain[a] - gw) < 1e-6 * (1.0 - gw));
		}
	}
}

/*
 * The band limit.  For a sampled sine x_n of angular frequency w, the
 * change per period has mean square 4 sin^2(w h / 2) times that of x_n, so
 * rho = band_pd h^2 / band_p settles at 4 sin^2(pi f h) (averaged over a
 * period: the averages ripple at 2f).  A rate sine of 40 Hz (under the
 * 100 Hz band) keeps the whole weight; one of 150 Hz (over 1.15 x the
 * band) gets none.
 */
static void test_band_limit(void **state)
{
	static const double fs[] = { 40.0, 150.0 };

	(void)state;
	for (unsigned i = 0; i < 2; i++) {
		struct gyr_comp_config c;
		struct gyr_comp cp;
		struct gyr_comp_in in;
		struct gyr_comp_out out;
		const double f = fs[i], h = 1e-3, dw = 2.5; /* peak w', rad/s^2 */
		double rho_sum = 0.0, g_min = 1.0, g_max = 0.0;
		unsigned n_rho = 0, n = 2000;
		unsigned per = (unsigned)(1.0 / (f * h) + 0.5) * 10u; /* whole periods */

		gyr_comp_config_default(&c);
		c.mode = GYR_COMP_ALGORITHMIC;
		assert_true(c.gate_band_hz > 0.0); /* on by default */
		gyr_comp_init(&cp, &c);
		memset(&in, 0, sizeof in);
		in.dt_s = h;
		for (unsigned j = 0; j < 3; j++)
			in.valid[j] = true;
		for (unsigned k = 0; k < n; k++) {
			double w[3];

			for (unsigned a = 0; a < 3; a++)
				w[a] = dw / (2.0 * M_PI * f) *
				       sin(2.0 * M_PI * f * k * h + 2.0 * M_PI * a / 3.0);
			currents_at(&c, w, in.i_A);
			gyr_comp_step(&cp, &in, &out);
			if (k >= n - per) {
				rho_sum += cp.band_pd[0][1] * h * h / cp.band_p[0][1];
				n_rho++;
				g_min = fmin(g_min, out.accel_gain[0]);
				g_max = fmax(g_max, out.accel_gain[0]);
			}
		}
		double rho = rho_sum / n_rho, want = 4.0 * pow(sin(M_PI * f * h), 2.0);

		print_message("      %g Hz: rho %.4f (4 sin^2(pi f h) = %.4f), weight %.4f..%.4f\n", f,
			      rho, want, g_min, g_max);
		assert_true(fabs(rho / want - 1.0) < 0.02);
		if (f < c.gate_band_hz)
			assert_true(g_min > 0.99);
		else
			assert_true(g_max <= 0.0);
	}
}

int main(void)
{
	const struct CMUnitTest tests[] = {
		cmocka_unit_test(test_inversion_is_exact),
		cmocka_unit_test(test_scale_factor_closed_form),
		cmocka_unit_test(test_terms_sum_to_raw_rate),
		cmocka_unit_test(test_axis_mapping_and_friction_window),
		cmocka_unit_test(test_circuit_current_is_error_torque_over_kd),
		cmocka_unit_test(test_mode_none_and_switches),
		cmocka_unit_test(test_fused_matches_closed_form_at_any_step),
		cmocka_unit_test(test_torque_step_is_not_acceleration),
		cmocka_unit_test(test_friction_window_counts_periods),
		cmocka_unit_test(test_lead_takes_back_the_half_step),
		cmocka_unit_test(test_gate_noise_closed_form),
		cmocka_unit_test(test_gate_noise_measured),
		cmocka_unit_test(test_gate_closed_at_rest_open_on_signal),
		cmocka_unit_test(test_band_limit),
	};
	return cmocka_run_group_tests(tests, NULL, NULL);
}
