/*
 * test_eval.c - the offline evaluation: deterministic for a seed, the
 * compensation's ratios above 1 where the paper's method applies (a slow
 * manoeuvre), the hunting-rate ratio of the paper's run (1.84 in the paper),
 * the residual of the cross-axis term against its size, bad input refused.
 */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#include <cmocka.h>

#include "gyr_eval.h"

static struct gyr_eval_result r1, r2;

static void test_manoeuvre_ratios_and_determinism(void **state)
{
	struct gyr_eval_config cfg;
	char why[200];

	(void)state;
	gyr_eval_config_default(&cfg);
	cfg.mc_draws = 3;
	assert_int_equal(gyr_eval_run(&cfg, "manoeuvre", &r1, why, sizeof why), GYR_EVAL_OK);
	assert_int_equal(gyr_eval_run(&cfg, "manoeuvre", &r2, why, sizeof why), GYR_EVAL_OK);
	assert_memory_equal(r1.rate_err, r2.rate_err, sizeof r1.rate_err);
	assert_memory_equal(r1.term, r2.term, sizeof r1.term);
	assert_memory_equal(r1.robust_open_algo, r2.robust_open_algo, sizeof r1.robust_open_algo);
	assert_int_equal((int)r1.samples, 3001); /* 0.5 s .. 3.5 s at 1 kHz */
	for (unsigned a = 0; a < 3; a++) {
		double open = r1.rate_err[GYR_EVAL_OPEN][a].rms;

		print_message("      axis %u: open %.3e control %.3e algo %.3e circuit %.3e\n", a,
			      open, r1.rate_err[GYR_EVAL_CONTROL][a].rms,
			      r1.rate_err[GYR_EVAL_ALGO][a].rms,
			      r1.rate_err[GYR_EVAL_CIRCUIT][a].rms);
		assert_true(open / r1.rate_err[GYR_EVAL_ALGO][a].rms > 2.0);
		assert_true(open / r1.rate_err[GYR_EVAL_CIRCUIT][a].rms > 2.0);
		assert_true(r1.robust_open_algo[0][a].min > 1.0);
		assert_true(r1.robust_open_algo[1][a].min > 1.0);
		assert_true(r1.robust_open_algo[0][a].min <= r1.robust_open_algo[0][a].mean &&
			    r1.robust_open_algo[0][a].mean <= r1.robust_open_algo[0][a].max);
		/* the cross-axis term is removed to a small residual (calibrated
		 * angles exact; what is left is the beta part and noise) */
		assert_true(r1.term[GYR_EVAL_ALGO][GYR_EVAL_T_CROSS][a].rms <
			    0.05 * r1.term[GYR_EVAL_CONTROL][GYR_EVAL_T_CROSS][a].rms);
		/* the friction window found M_O/J */
		assert_true(fabs(r1.friction_est[a] - r1.friction_true[a]) <
			    0.05 * r1.friction_true[a]);
	}
	/* another seed: another noise sequence */
	cfg.seed = 2;
	cfg.mc_draws = 0;
	cfg.circuit = false;
	assert_int_equal(gyr_eval_run(&cfg, "manoeuvre", &r2, why, sizeof why), GYR_EVAL_OK);
	assert_true(fabs(r1.rate_err[0][0].rms - r2.rate_err[0][0].rms) > 0.0);
}

/* The paper's run on all three motors: peak gamma' 1.84 times lower with the
 * observer and control (the paper, continuous time; the 1 kHz loop through
 * the codec within a few per cent of it). */
static void test_paper_hunting_rate_ratio(void **state)
{
	struct gyr_eval_config cfg;
	char why[200];

	(void)state;
	gyr_eval_config_default(&cfg);
	cfg.mc_draws = 0;
	cfg.circuit = false;
	cfg.noise = false;
	cfg.duration_s = 1.0;
	assert_int_equal(gyr_eval_run(&cfg, "paper", &r1, why, sizeof why), GYR_EVAL_OK);
	for (unsigned j = 0; j < 3; j++) {
		double ratio = r1.gammadot_peak[0][j] / r1.gammadot_peak[1][j];
		assert_true(ratio > 1.84 * 0.95 && ratio < 1.84 * 1.05);
		/* open-loop peak of J g'' + n g' + m g = M: about 0.16 rad/s */
		assert_true(r1.gammadot_peak[0][j] > 0.15 && r1.gammadot_peak[0][j] < 0.17);
	}
}

static void test_scenarios_and_refusals(void **state)
{
	struct gyr_eval_config cfg;
	struct gyr_plant_params p;
	struct gyr_profile prof;

	(void)state;
	assert_true(gyr_eval_scenario_count() >= 12);
	for (unsigned i = 0; i < gyr_eval_scenario_count(); i++) {
		const struct gyr_eval_scenario *sc = gyr_eval_scenario_at(i);
		assert_non_null(sc);
		assert_ptr_equal(gyr_eval_scenario_find(sc->name), sc);
		assert_int_equal(gyr_eval_scenario_setup(sc->name, 1000.0, &p, &prof),
				 GYR_EVAL_OK);
	}
	/* sine20: 2.5 rad/s^2 peak acceleration on each axis */
	assert_int_equal(gyr_eval_scenario_setup("sine20", 1000.0, &p, &prof), GYR_EVAL_OK);
	assert_int_equal((int)prof.n_sines, 3);
	assert_true(fabs(2.0 * 3.141592653589793 * prof.sine[0].freq_hz * prof.sine[0].amp - 2.5) <
		    1e-12);
	assert_null(gyr_eval_scenario_at(gyr_eval_scenario_count()));
	assert_null(gyr_eval_scenario_find("nope"));
	gyr_eval_config_default(&cfg);
	assert_int_equal(gyr_eval_run(&cfg, "nope", &r1, NULL, 0), GYR_EVAL_EINVAL);
	cfg.rate_hz = 0.0;
	assert_int_equal(gyr_eval_run(&cfg, "rest", &r1, NULL, 0), GYR_EVAL_EINVAL);
}

int main(void)
{
	const struct CMUnitTest tests[] = {
		cmocka_unit_test(test_manoeuvre_ratios_and_determinism),
		cmocka_unit_test(test_paper_hunting_rate_ratio),
		cmocka_unit_test(test_scenarios_and_refusals),
	};
	return cmocka_run_group_tests(tests, NULL, NULL);
}
