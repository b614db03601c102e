/*
 * test_comp_tracking.c - what the compensation's validation refuses of the
 * friction tracking (track_tau_s) and of its other settings.  The tracking
 * itself, the cascade low-passes exact in dt, is checked against its
 * closed forms in test_comp.c (run_fused_ramps).
 */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#include <cmocka.h>

#include "gyr_comp.h"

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
		cmocka_unit_test(test_tracking_settings_refused),
	};
	return cmocka_run_group_tests(tests, NULL, NULL);
}
