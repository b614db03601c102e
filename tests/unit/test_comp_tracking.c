/*
 * test_comp_tracking.c - the compensation's slow friction tracking
 * (src/core/gyr_comp.c, track_tau_s > 0), against the first-order
 * low-pass it is: started from the configured friction f0 on the first
 * valid tick, then x3_lp[k+1] = x3_lp[k] + a (x3 - x3_lp[k]), a = dt/tau,
 * so with a constant X3 input and the body at rest (zero currents, so the
 * rate term is zero) f[k] = X3 + (f0 - X3)(1 - a)^k.  Ticks with a motor
 * not valid leave it alone.  test_comp.c checks the other terms.
 */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#include <cmocka.h>

#include "gyr_comp.h"

static void test_friction_tracks_x3(void **state)
{
	struct gyr_comp_config cfg;
	struct gyr_comp c;
	struct gyr_comp_in in;
	struct gyr_comp_out out;
	const double x3 = 2.0, f0 = 0.5, tau = 0.1, dt = 1e-3, a = dt / tau;

	(void)state;
	gyr_comp_config_default(&cfg);
	cfg.mode = GYR_COMP_ALGORITHMIC;
	cfg.friction_mode = GYR_COMP_FRICTION_CONFIG;
	cfg.track_tau_s = tau;
	cfg.dt_s = dt;
	for (unsigned j = 0; j < 3; j++)
		cfg.friction_x3[j] = f0;
	assert_int_equal(gyr_comp_config_validate(&cfg), GYR_COMP_OK);
	gyr_comp_init(&c, &cfg);
	memset(&in, 0, sizeof in);
	for (unsigned j = 0; j < 3; j++) {
		in.x3[j] = x3;
		in.valid[j] = true;
	}
	/* motor 1 not valid: nothing starts */
	in.valid[1] = false;
	gyr_comp_step(&c, &in, &out);
	assert_false(c.tracking);
	in.valid[1] = true;
	gyr_comp_step(&c, &in, &out); /* the tracker starts from f0 */
	assert_true(c.tracking);
	for (unsigned j = 0; j < 3; j++)
		assert_true(fabs(c.friction[j] - f0) < 1e-15);
	for (unsigned k = 1; k <= 300; k++) {
		gyr_comp_step(&c, &in, &out);
		for (unsigned j = 0; j < 3; j++) {
			double want = x3 + (f0 - x3) * pow(1.0 - a, (double)k);
			if (!(fabs(c.friction[j] - want) < 1e-12))
				fail_msg("tick %u motor %u: %.15g, want %.15g", k, j,
					 c.friction[j], want);
		}
	}
	/* a tick without motor 2 holds every motor's estimate */
	double held = c.friction[0];
	in.valid[2] = false;
	gyr_comp_step(&c, &in, &out);
	assert_true(fabs(c.friction[0] - held) < 1e-300);
	/* the acceleration published is X3 less the friction in use (the body
	 * at rest: the spin-axis terms vanish) */
	in.valid[2] = true;
	gyr_comp_step(&c, &in, &out);
	for (unsigned j = 0; j < 3; j++)
		assert_true(fabs(out.accel[(j + 2) % 3] - (x3 - c.friction[j])) < 1e-12);
}

/* What the validation refuses of the tracking: a time constant under two
 * periods, a period that is not positive when tracking. */
static void test_tracking_settings_refused(void **state)
{
	struct gyr_comp_config cfg;

	(void)state;
	gyr_comp_config_default(&cfg);
	cfg.track_tau_s = 0.0015;
	cfg.dt_s = 1e-3;
	assert_int_equal(gyr_comp_config_validate(&cfg), GYR_COMP_EINVAL);
	cfg.track_tau_s = 0.1;
	cfg.dt_s = 0.0;
	assert_int_equal(gyr_comp_config_validate(&cfg), GYR_COMP_EINVAL);
	cfg.dt_s = 1e-3;
	assert_int_equal(gyr_comp_config_validate(&cfg), GYR_COMP_OK);
	cfg.track_tau_s = -1.0;
	assert_int_equal(gyr_comp_config_validate(&cfg), GYR_COMP_EINVAL);
	assert_int_equal(gyr_comp_config_validate(NULL), GYR_COMP_EINVAL);
	gyr_comp_config_default(&cfg);
	cfg.mode = (enum gyr_comp_mode)7;
	assert_int_equal(gyr_comp_config_validate(&cfg), GYR_COMP_EINVAL);
	gyr_comp_config_default(&cfg);
	cfg.friction_mode = (enum gyr_comp_friction)7;
	assert_int_equal(gyr_comp_config_validate(&cfg), GYR_COMP_EINVAL);
	gyr_comp_config_default(&cfg);
	cfg.icorr_max_A = 0.0;
	assert_int_equal(gyr_comp_config_validate(&cfg), GYR_COMP_EINVAL);
}

int main(void)
{
	const struct CMUnitTest tests[] = {
		cmocka_unit_test(test_friction_tracks_x3),
		cmocka_unit_test(test_tracking_settings_refused),
	};
	return cmocka_run_group_tests(tests, NULL, NULL);
}
