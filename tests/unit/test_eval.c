/*
 * test_eval.c - the offline evaluation: deterministic for a seed, the
 * compensation's ratios above 1 where the paper's method applies (a slow
 * manoeuvre), the hunting-rate ratio of the paper's run (1.84 in the paper),
 * the residual of the cross-axis term against its size, bad input refused;
 * the default (fused) acceleration against the paper's X3 on a motor torque
 * step, model and plant set apart, the sine of any frequency.
 */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#include <cmocka.h>

#include "gyr_comp.h"
#include "gyr_eval.h"

static struct gyr_eval_result r1, r2;

/* The defaults without the robustness draws and the circuit run. */
static void config_quick(struct gyr_eval_config *cfg, bool noise, double duration_s)
{
	gyr_eval_config_default(cfg);
	cfg->mc_draws = 0;
	cfg->circuit = false;
	cfg->noise = noise;
	cfg->duration_s = duration_s;
}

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
	config_quick(&cfg, false, 1.0);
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
	cfg.loop.rate_hz = 0.0;
	assert_int_equal(gyr_eval_run(&cfg, "rest", &r1, NULL, 0), GYR_EVAL_EINVAL);
}

/* scale: the body turns steadily, a 0.12 cN cm step on every motor at
 * 0.6 s.  The paper's X3 reads M/J = 0.12/0.03 = 4 rad/s^2 from then on:
 * over the statistics' 0.5..2.0 s its error rms is 4 sqrt(1.4/1.5) = 3.86
 * (less the observer's rise).  The fused default does not see the step. */
static void test_torque_step_fused_against_paper(void **state)
{
	struct gyr_eval_config cfg;
	char why[200];

	(void)state;
	config_quick(&cfg, true, 0.0);
	assert_int_equal(cfg.loop.comp.accel_mode, GYR_COMP_ACCEL_FUSED);
	assert_int_equal(gyr_eval_run(&cfg, "scale", &r1, why, sizeof why), GYR_EVAL_OK);
	cfg.loop.comp.accel_mode = GYR_COMP_ACCEL_X3;
	assert_int_equal(gyr_eval_run(&cfg, "scale", &r2, why, sizeof why), GYR_EVAL_OK);
	for (unsigned a = 0; a < 3; a++) {
		double ctl = r1.rate_err[GYR_EVAL_CONTROL][a].rms;

		print_message("      axis %u: ctl/fused %.2f ctl/x3 %.2f accel err %.4f / %.3f\n", a,
			      ctl / r1.rate_err[GYR_EVAL_ALGO][a].rms,
			      ctl / r2.rate_err[GYR_EVAL_ALGO][a].rms, r1.accel_err[a].rms,
			      r2.accel_err[a].rms);
		assert_true(r2.accel_err[a].rms > 0.9 * 4.0 * sqrt(1.4 / 1.5) &&
			    r2.accel_err[a].rms < 4.0 * sqrt(1.4 / 1.5));
		assert_true(r1.accel_err[a].rms < 0.1);     /* issue 11: <= 0.1 rad/s^2 */
		assert_true(ctl / r1.rate_err[GYR_EVAL_ALGO][a].rms > 5.0); /* >= 5x */
		assert_true(ctl / r2.rate_err[GYR_EVAL_ALGO][a].rms < 1.0); /* the paper's loss */
		/* the control itself does not depend on the acceleration source */
		assert_memory_equal(&r1.rate_err[GYR_EVAL_CONTROL][a],
				    &r2.rate_err[GYR_EVAL_CONTROL][a], sizeof(struct gyr_eval_stat));
	}
}

/* The observer's model and the plant are separate: a model J off by 20 %
 * leaves the uncontrolled (OPEN) run, which is the plant alone, bit for bit;
 * a plant J off moves it. */
static void test_model_and_plant_apart(void **state)
{
	struct gyr_eval_config cfg;
	char why[200];

	(void)state;
	config_quick(&cfg, false, 1.0);
	assert_int_equal(gyr_eval_run(&cfg, "paper", &r1, why, sizeof why), GYR_EVAL_OK);
	for (unsigned j = 0; j < 3; j++)
		cfg.loop.spec[j].model.J *= 1.2;
	assert_int_equal(gyr_eval_run(&cfg, "paper", &r2, why, sizeof why), GYR_EVAL_OK);
	assert_memory_equal(r1.gammadot_peak[0], r2.gammadot_peak[0], sizeof r1.gammadot_peak[0]);
	assert_true(fabs(r1.gammadot_peak[1][0] - r2.gammadot_peak[1][0]) > 1e-4);
	config_quick(&cfg, false, 1.0);
	cfg.plant[0].J *= 1.2;
	assert_int_equal(gyr_eval_run(&cfg, "paper", &r2, why, sizeof why), GYR_EVAL_OK);
	assert_true(fabs(r1.gammadot_peak[0][0] - r2.gammadot_peak[0][0]) > 1e-4);
	/* per channel: motor 0's plant alone changed, the motors are uncoupled
	 * with the body at rest, so motors 1 and 2 run exactly as before */
	assert_memory_equal(&r1.gammadot_peak[0][1], &r2.gammadot_peak[0][1], 2 * sizeof(double));
	cfg.plant[2].J = -1.0;
	assert_int_equal(gyr_eval_run(&cfg, "paper", &r2, NULL, 0), GYR_EVAL_EINVAL);
}

/* The "sine" scenario takes any frequency below Nyquist and its amplitude. */
static void test_sine_of_any_frequency(void **state)
{
	struct gyr_eval_config cfg;
	struct gyr_plant_params p;
	struct gyr_profile prof;
	char why[200];

	(void)state;
	assert_int_equal(gyr_eval_sine_setup(7.3, 1.5, 1000.0, &p, &prof), GYR_EVAL_OK);
	assert_int_equal((int)prof.n_sines, 3);
	for (unsigned a = 0; a < 3; a++) {
		assert_true(fabs(prof.sine[a].freq_hz - 7.3) < 1e-15);
		assert_true(fabs(2.0 * 3.141592653589793 * 7.3 * prof.sine[a].amp - 1.5) < 1e-12);
	}
	assert_int_equal(gyr_eval_sine_setup(500.0, 1.5, 1000.0, &p, &prof), GYR_EVAL_EINVAL);
	assert_int_equal(gyr_eval_sine_setup(5.0, 0.0, 1000.0, &p, &prof), GYR_EVAL_EINVAL);
	assert_true(fabs(gyr_eval_sine_duration(0.1) - 30.5) < 1e-12);
	assert_true(fabs(gyr_eval_sine_duration(50.0) - 2.0) < 1e-12);
	config_quick(&cfg, true, 0.0);
	cfg.sine_hz = 7.3;
	assert_int_equal(gyr_eval_run(&cfg, "sine", &r1, why, sizeof why), GYR_EVAL_OK);
	assert_int_equal((int)r1.samples, 1501);
	for (unsigned a = 0; a < 3; a++) /* the compensation's aim at 7 Hz: >= 2x */
		assert_true(r1.rate_err[GYR_EVAL_CONTROL][a].rms >
			    2.0 * r1.rate_err[GYR_EVAL_ALGO][a].rms);
	cfg.sine_hz = 600.0;
	assert_int_equal(gyr_eval_run(&cfg, "sine", &r1, NULL, 0), GYR_EVAL_EINVAL);
}

/*
 * Never worse than control alone, where the compensation is weakest: the
 * body at rest (its acceleration estimate is only the rates' noise, which
 * the gate keeps out), 100 Hz sines (the top of the band, where the
 * estimate's lag is largest; the lead takes half a step of it back), and
 * 150 Hz, above the band, where the acceleration terms are off.  The
 * figures themselves come from `gyroctl evaluate` (docs/compensation.md);
 * this holds the direction.
 */
static void test_never_worse_at_rest_and_at_100_hz(void **state)
{
	struct gyr_eval_config cfg;
	char why[200];

	(void)state;
	config_quick(&cfg, true, 1.5);
	assert_int_equal(gyr_eval_run(&cfg, "rest", &r1, why, sizeof why), GYR_EVAL_OK);
	for (unsigned a = 0; a < 3; a++)
		print_message("      rest, axis %u: control %.9e compensated %.9e\n", a,
			      r1.rate_err[GYR_EVAL_CONTROL][a].rms, r1.rate_err[GYR_EVAL_ALGO][a].rms);
	for (unsigned a = 0; a < 3; a++)
		/* equal to 1e-6: the one ungated term, the hunting scale factor
		 * (H + J_S gamma'), scales the noise by ~gamma'/Omega ~ 1e-5 */
		assert_true(r1.rate_err[GYR_EVAL_ALGO][a].rms <=
			    r1.rate_err[GYR_EVAL_CONTROL][a].rms * (1.0 + 1e-6));
	config_quick(&cfg, true, 2.0);
	cfg.sine_hz = 100.0;
	assert_int_equal(gyr_eval_run(&cfg, "sine", &r1, why, sizeof why), GYR_EVAL_OK);
	for (unsigned a = 0; a < 3; a++) {
		double ratio = r1.rate_err[GYR_EVAL_CONTROL][a].rms / r1.rate_err[GYR_EVAL_ALGO][a].rms;

		print_message("      100 Hz, axis %u: control / compensated %.3f\n", a, ratio);
		assert_true(ratio > 1.0);
	}
	/* above the band (1.15 x 100 Hz) the acceleration terms are off: the
	 * output-axis error is left exactly as control leaves it */
	cfg.sine_hz = 150.0;
	assert_int_equal(gyr_eval_run(&cfg, "sine", &r1, why, sizeof why), GYR_EVAL_OK);
	for (unsigned a = 0; a < 3; a++)
		assert_true(fabs(r1.term[GYR_EVAL_ALGO][GYR_EVAL_T_OUT][a].rms /
				 r1.term[GYR_EVAL_CONTROL][GYR_EVAL_T_OUT][a].rms - 1.0) < 1e-9);
	cfg.sine_hz = 100.0;
	/* without the lead (and the band, which fades 100 Hz in part) the same
	 * run is worse than control alone */
	cfg.loop.comp.fuse_lead = 0.0;
	cfg.loop.comp.gate_band_hz = 0.0;
	assert_int_equal(gyr_eval_run(&cfg, "sine", &r1, why, sizeof why), GYR_EVAL_OK);
	assert_true(r1.rate_err[GYR_EVAL_CONTROL][0].rms / r1.rate_err[GYR_EVAL_ALGO][0].rms < 1.0);
}

int main(void)
{
	const struct CMUnitTest tests[] = {
		cmocka_unit_test(test_manoeuvre_ratios_and_determinism),
		cmocka_unit_test(test_paper_hunting_rate_ratio),
		cmocka_unit_test(test_scenarios_and_refusals),
		cmocka_unit_test(test_torque_step_fused_against_paper),
		cmocka_unit_test(test_never_worse_at_rest_and_at_100_hz),
		cmocka_unit_test(test_model_and_plant_apart),
		cmocka_unit_test(test_sine_of_any_frequency),
	};
	return cmocka_run_group_tests(tests, NULL, NULL);
}
