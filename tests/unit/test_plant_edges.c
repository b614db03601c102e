/*
 * test_plant_edges.c - the plant model's API at its edges
 * (src/core/gyr_plant.c): every NULL and non-finite argument its header
 * says is refused comes back with its code and leaves the outputs alone;
 * full profiles say ENOSPACE; the motor's derivative is the equation of
 * its header, worked by hand.  test_plant.c checks the dynamics against
 * closed-form responses and fine-step RK4.
 */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#include <cmocka.h>

#include "gyr_plant.h"

static struct gyr_plant_params par;
static struct gyr_plant_state st;

static int setup(void **state)
{
	(void)state;
	if (gyr_plant_params_default(&par) != GYR_PLANT_OK)
		return -1;
	return gyr_plant_state_init(&st, 0.0);
}

/* dgammadot = (M - n gammadot - m gamma - chi I)/J with the paper's motor
 * (J 0.03, n 0.2, m 12, chi 1): gamma 0.01, gammadot -0.5, M 0.12, I 0.02:
 * (0.12 + 0.1 - 0.12 - 0.02)/0.03 = 0.08/0.03. */
static void test_motor_deriv(void **state)
{
	const struct gyr_motor_params m = { .J = 0.03, .n = 0.2, .m = 12.0, .chi = 1.0 };
	double dg = 7.0, dgd = 7.0, x[2] = { 0.0, 0.0 };

	(void)state;
	assert_int_equal(gyr_plant_motor_deriv(&m, 0.01, -0.5, 0.12, 0.02, &dg, &dgd),
			 GYR_PLANT_OK);
	assert_true(fabs(dg - -0.5) < 1e-15);
	assert_true(fabs(dgd - 0.08 / 0.03) < 1e-12);
	dg = dgd = 7.0;
	assert_int_equal(gyr_plant_motor_deriv(NULL, 0, 0, 0, 0, &dg, &dgd), GYR_PLANT_EINVAL);
	assert_int_equal(gyr_plant_motor_deriv(&m, 0, 0, 0, 0, NULL, &dgd), GYR_PLANT_EINVAL);
	assert_int_equal(gyr_plant_motor_deriv(&m, 0, 0, 0, 0, &dg, NULL), GYR_PLANT_EINVAL);
	assert_int_equal(gyr_plant_motor_deriv(&m, NAN, 0, 0, 0, &dg, &dgd), GYR_PLANT_EINVAL);
	assert_int_equal(gyr_plant_motor_deriv(&m, 0, INFINITY, 0, 0, &dg, &dgd), GYR_PLANT_EINVAL);
	assert_int_equal(gyr_plant_motor_deriv(&m, 0, 0, NAN, 0, &dg, &dgd), GYR_PLANT_EINVAL);
	assert_int_equal(gyr_plant_motor_deriv(&m, 0, 0, 0, NAN, &dg, &dgd), GYR_PLANT_EINVAL);
	assert_true(fabs(dg - 7.0) < 1e-300 && fabs(dgd - 7.0) < 1e-300); /* untouched */
	assert_int_equal(gyr_plant_motor_validate(NULL), GYR_PLANT_EINVAL);
	assert_int_equal(gyr_plant_motor_step_rk4(NULL, x, 0, 0, 1e-3, 1), GYR_PLANT_EINVAL);
	assert_int_equal(gyr_plant_motor_step_rk4(&m, NULL, 0, 0, 1e-3, 1), GYR_PLANT_EINVAL);
	assert_int_equal(gyr_plant_motor_step_rk4(&m, x, NAN, 0, 1e-3, 1), GYR_PLANT_EINVAL);
	assert_int_equal(gyr_plant_motor_step_rk4(&m, x, 0, INFINITY, 1e-3, 1), GYR_PLANT_EINVAL);
	x[1] = NAN;
	assert_int_equal(gyr_plant_motor_step_rk4(&m, x, 0, 0, 1e-3, 1), GYR_PLANT_EINVAL);
	/* a state that overflows in one step: diverged */
	x[0] = 1e306;
	x[1] = 1e306;
	assert_int_equal(gyr_plant_motor_step_rk4(&m, x, 0, 0, 1.0, 1), GYR_PLANT_EDIVERGED);
}

static void test_rebalance_refuses(void **state)
{
	struct gyr_plant_rebalance w;

	(void)state;
	assert_int_equal(gyr_plant_rebalance_design(0.0, 0.1, 1.0, 10.0, &w), GYR_PLANT_EPARAM);
	assert_int_equal(gyr_plant_rebalance_design(1.0, -0.1, 1.0, 10.0, &w), GYR_PLANT_EPARAM);
	assert_int_equal(gyr_plant_rebalance_design(1.0, 0.1, 0.0, 10.0, &w), GYR_PLANT_EPARAM);
	assert_int_equal(gyr_plant_rebalance_design(1.0, 0.1, 1.0, 0.0, &w), GYR_PLANT_EPARAM);
	/* w^3 overflows: the gains are not finite */
	assert_int_equal(gyr_plant_rebalance_design(1.0, 0.1, 1.0, 1e120, &w), GYR_PLANT_EPARAM);
	/* Ki = w^3 J_O / k_d = 1000 * 2 / 4 */
	assert_int_equal(gyr_plant_rebalance_design(2.0, 0.0, 4.0, 10.0, &w), GYR_PLANT_OK);
	assert_true(fabs(w.Ki - 500.0) < 1e-12);
	assert_true(fabs(w.Kp - 100.0) < 1e-12);
	assert_true(fabs(w.Kd - 10.0) < 1e-12);
}

static void test_params_refuse(void **state)
{
	struct gyr_plant_params p;

	(void)state;
	assert_int_equal(gyr_plant_params_default(NULL), GYR_PLANT_EINVAL);
	assert_int_equal(gyr_plant_params_validate(NULL), GYR_PLANT_EINVAL);
	p = par;
	p.gyro[1].theta_O = NAN;
	assert_int_equal(gyr_plant_params_validate(&p), GYR_PLANT_EPARAM);
	p = par;
	p.gyro[2].W.Kd = INFINITY;
	assert_int_equal(gyr_plant_params_validate(&p), GYR_PLANT_EPARAM);
	p = par;
	p.gyro[0].W.Ki = NAN;
	assert_int_equal(gyr_plant_params_validate(&p), GYR_PLANT_EPARAM);
	p = par;
	p.gyro[0].J_S = 0.0;
	assert_int_equal(gyr_plant_params_validate(&p), GYR_PLANT_EPARAM);
	p = par;
	p.dist[1].ripple_hz = -1.0;
	assert_int_equal(gyr_plant_params_validate(&p), GYR_PLANT_EPARAM);
	p = par;
	p.dist[0].step_time = NAN;
	assert_int_equal(gyr_plant_params_validate(&p), GYR_PLANT_EPARAM);
	/* a rebalance loop whose Routh-Hurwitz condition a2 a1 > a3 a0 fails:
	 * a huge integral gain */
	p = par;
	p.gyro[0].W.Ki *= 1e6;
	assert_int_equal(gyr_plant_params_validate(&p), GYR_PLANT_EUNSTABLE);
}

static void test_profiles_refuse_and_fill(void **state)
{
	struct gyr_profile p;
	const double w[3] = { 0.1, NAN, 0.0 };
	double out[3] = { 9, 9, 9 };

	(void)state;
	assert_int_equal(gyr_profile_init(NULL, NULL), GYR_PLANT_EINVAL);
	assert_int_equal(gyr_profile_init(&p, w), GYR_PLANT_EPARAM);
	assert_int_equal(gyr_profile_init(&p, NULL), GYR_PLANT_OK);
	assert_int_equal(gyr_profile_add_step(NULL, 0, 0.1, 0.0, 0.1), GYR_PLANT_EINVAL);
	assert_int_equal(gyr_profile_add_sine(NULL, 0, 0.1, 1.0, 0.0), GYR_PLANT_EINVAL);
	assert_int_equal(gyr_profile_add_sine(&p, 3, 0.1, 1.0, 0.0), GYR_PLANT_EINVAL);
	assert_int_equal(gyr_profile_add_sine(&p, 0, 0.1, -1.0, 0.0), GYR_PLANT_EPARAM);
	assert_int_equal(gyr_profile_add_manoeuvre(NULL, 0.0, 0.1, 0.1), GYR_PLANT_EINVAL);
	assert_int_equal(gyr_profile_add_manoeuvre(&p, NAN, 0.1, 0.1), GYR_PLANT_EPARAM);
	assert_int_equal(gyr_profile_add_manoeuvre(&p, 0.0, INFINITY, 0.1), GYR_PLANT_EPARAM);
	assert_int_equal(gyr_profile_add_manoeuvre(&p, 0.0, 0.1, 0.0), GYR_PLANT_EPARAM);
	assert_int_equal(gyr_profile_validate(NULL), GYR_PLANT_EINVAL);
	assert_int_equal(gyr_profile_eval(NULL, 0.0, out, NULL), GYR_PLANT_EINVAL);
	assert_int_equal(gyr_profile_eval(&p, NAN, out, NULL), GYR_PLANT_EINVAL);
	assert_true(fabs(out[0] - 9.0) < 1e-300);
	/* two manoeuvres (12 ramps) fit 16; a third does not; 4 steps do */
	assert_int_equal(gyr_profile_add_manoeuvre(&p, 0.0, 0.1, 0.1), GYR_PLANT_OK);
	assert_int_equal(gyr_profile_add_manoeuvre(&p, 1.0, 0.1, 0.1), GYR_PLANT_OK);
	assert_int_equal(gyr_profile_add_manoeuvre(&p, 2.0, 0.1, 0.1), GYR_PLANT_ENOSPACE);
	for (unsigned k = 0; k < 4; k++)
		assert_int_equal(gyr_profile_add_step(&p, k % 3, 0.1, 3.0 + k, 0.1), GYR_PLANT_OK);
	assert_int_equal(gyr_profile_add_step(&p, 0, 0.1, 9.0, 0.1), GYR_PLANT_ENOSPACE);
	for (unsigned k = 0; k < GYR_PROFILE_MAX_SINES; k++)
		assert_int_equal(gyr_profile_add_sine(&p, k % 3, 0.01, 2.0, 0.0), GYR_PLANT_OK);
	assert_int_equal(gyr_profile_add_sine(&p, 0, 0.01, 2.0, 0.0), GYR_PLANT_ENOSPACE);
	assert_int_equal(gyr_profile_validate(&p), GYR_PLANT_OK);
	/* w' alone may be asked for; a corrupted profile is refused */
	assert_int_equal(gyr_profile_eval(&p, 0.05, NULL, out), GYR_PLANT_OK);
	p.w0[2] = NAN;
	assert_int_equal(gyr_profile_validate(&p), GYR_PLANT_EPARAM);
	p.w0[2] = 0.0;
	p.sine[3].freq_hz = -2.0;
	assert_int_equal(gyr_profile_validate(&p), GYR_PLANT_EPARAM);
	p.sine[3].freq_hz = 2.0;
	p.n_ramps = GYR_PROFILE_MAX_RAMPS + 1;
	assert_int_equal(gyr_profile_validate(&p), GYR_PLANT_EPARAM);
}

static void test_step_measure_truth_refuse(void **state)
{
	struct gyr_plant_input in;
	struct gyr_plant_meas m;
	struct gyr_plant_truth t;
	struct gyr_plant_meas_cfg cfg = { 0.0, 0.0, 0.0, 0.0 };
	struct gyr_plant_state s = st;
	double i[3];

	(void)state;
	memset(&in, 0, sizeof in);
	assert_int_equal(gyr_plant_state_init(NULL, 0.0), GYR_PLANT_EINVAL);
	assert_int_equal(gyr_plant_state_init(&s, NAN), GYR_PLANT_EINVAL);
	assert_int_equal(gyr_plant_step(NULL, &s, &in, NULL, 1e-3, 5), GYR_PLANT_EINVAL);
	assert_int_equal(gyr_plant_step(&par, NULL, &in, NULL, 1e-3, 5), GYR_PLANT_EINVAL);
	in.I_ctl[1] = NAN;
	assert_int_equal(gyr_plant_step(&par, &s, &in, NULL, 1e-3, 5), GYR_PLANT_EINVAL);
	in.I_ctl[1] = 0.0;
	in.i_corr[2] = INFINITY;
	assert_int_equal(gyr_plant_step(&par, &s, &in, NULL, 1e-3, 5), GYR_PLANT_EINVAL);
	in.i_corr[2] = 0.0;
	assert_int_equal(gyr_plant_step(&par, &s, &in, NULL, 1e-3, 0), GYR_PLANT_EINVAL);
	assert_int_equal(gyr_plant_step(&par, &s, &in, NULL, 0.0, 5), GYR_PLANT_EINVAL);
	/* a current that drives the state past a double: diverged, with the
	 * time of the last finite substep */
	in.I_ctl[0] = 1e305;
	assert_int_equal(gyr_plant_step(&par, &s, &in, NULL, 10.0, 1), GYR_PLANT_EDIVERGED);
	s = st;
	assert_int_equal(gyr_plant_current(NULL, &s, i), GYR_PLANT_EINVAL);
	assert_int_equal(gyr_plant_current(&par, NULL, i), GYR_PLANT_EINVAL);
	assert_int_equal(gyr_plant_current(&par, &s, NULL), GYR_PLANT_EINVAL);
	assert_int_equal(gyr_plant_measure(NULL, &s, NULL, NULL, &m), GYR_PLANT_EINVAL);
	assert_int_equal(gyr_plant_measure(&par, NULL, NULL, NULL, &m), GYR_PLANT_EINVAL);
	assert_int_equal(gyr_plant_measure(&par, &s, NULL, NULL, NULL), GYR_PLANT_EINVAL);
	cfg.i_std = -1.0;
	assert_int_equal(gyr_plant_measure(&par, &s, &cfg, NULL, &m), GYR_PLANT_EPARAM);
	cfg.i_std = 0.0;
	cfg.gamma_lsb = NAN;
	assert_int_equal(gyr_plant_measure(&par, &s, &cfg, NULL, &m), GYR_PLANT_EPARAM);
	cfg.gamma_lsb = 0.0;
	cfg.gamma_std = 1e-6; /* noise without a generator */
	assert_int_equal(gyr_plant_measure(&par, &s, &cfg, NULL, &m), GYR_PLANT_EINVAL);
	assert_int_equal(gyr_plant_truth(NULL, &s, NULL, &t), GYR_PLANT_EINVAL);
	assert_int_equal(gyr_plant_truth(&par, NULL, NULL, &t), GYR_PLANT_EINVAL);
	assert_int_equal(gyr_plant_truth(&par, &s, NULL, NULL), GYR_PLANT_EINVAL);
	s.t = NAN;
	assert_int_equal(gyr_plant_truth(&par, &s, NULL, &t), GYR_PLANT_EINVAL);
	/* NULL generator: no-ops and zeros */
	gyr_plant_rng_seed(NULL, 1);
	assert_int_equal(gyr_plant_rng_u64(NULL), 0);
	assert_true(fabs(gyr_plant_rng_uniform(NULL)) < 1e-300);
	assert_true(fabs(gyr_plant_rng_normal(NULL)) < 1e-300);
}

int main(void)
{
	const struct CMUnitTest tests[] = {
		cmocka_unit_test(test_motor_deriv),
		cmocka_unit_test(test_rebalance_refuses),
		cmocka_unit_test(test_params_refuse),
		cmocka_unit_test(test_profiles_refuse_and_fill),
		cmocka_unit_test(test_step_measure_truth_refuse),
	};
	return cmocka_run_group_tests(tests, setup, NULL);
}
