/*
 * test_sim_eval_edges.c - the offline simulation (src/core/gyr_sim.c) and
 * evaluation (gyr_eval.c) refusing settings out of range, each with its
 * reason, and the sampled simulation's current limit holding on every row.
 * test_plant.c and test_eval.c check the results of valid runs.
 */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#include <cmocka.h>

#include "gyr_eval.h"
#include "gyr_sim.h"

static void expect_sim_refused(const struct gyr_sim_config *c)
{
	struct gyr_sim_summary s;
	char why[128] = "";

	assert_int_equal(gyr_sim_paper(c, NULL, NULL, &s, why, sizeof why), GYR_EINVAL);
	assert_non_null(strstr(why, "bad simulation settings"));
	assert_int_equal(gyr_sim_paper(c, NULL, NULL, &s, NULL, 0), GYR_EINVAL);
}

static void test_sim_settings_refused(void **state)
{
	struct gyr_sim_config c, d;

	(void)state;
	gyr_sim_config_default(&d);
	c = d, c.M = NAN;
	expect_sim_refused(&c);
	c = d, c.duration = 0.0;
	expect_sim_refused(&c);
	c = d, c.duration = INFINITY;
	expect_sim_refused(&c);
	c = d, c.dt = 0.0;
	expect_sim_refused(&c);
	c = d, c.substeps = 0;
	expect_sim_refused(&c);
	c = d, c.out_dt = 0.5 * d.dt;
	expect_sim_refused(&c);
	c = d, c.rate_hz = -1.0;
	expect_sim_refused(&c);
	c = d, c.rate_hz = INFINITY;
	expect_sim_refused(&c);
	c = d, c.rate_hz = 1000.0, c.delay_ticks = GYR_SIM_MAX_DELAY + 1;
	expect_sim_refused(&c);
	/* skips: not with a delay, a zero seed, more than 1000 periods */
	c = d, c.rate_hz = 1000.0, c.skip_max = 3, c.delay_ticks = 1;
	expect_sim_refused(&c);
	c = d, c.rate_hz = 1000.0, c.skip_max = 3, c.seed = 0;
	expect_sim_refused(&c);
	c = d, c.rate_hz = 1000.0, c.skip_max = 1001;
	expect_sim_refused(&c);
}

struct peak {
	double max_abs;
	size_t rows;
};

static void track(void *ctx, const struct gyr_sim_row *r)
{
	struct peak *p = ctx;

	p->max_abs = fmax(p->max_abs, fabs(r->current));
	p->rows++;
}

/* The paper's run asks for ~0.12 A at its peak: limited to 0.02 A the
 * command sits on the limit, never beyond it. */
static void test_sim_current_limit(void **state)
{
	struct gyr_sim_config c;
	struct gyr_sim_summary s;
	struct peak free_run = { 0.0, 0 }, limited = { 0.0, 0 };
	char why[128];

	(void)state;
	gyr_sim_config_default(&c);
	c.rate_hz = 1000.0;
	c.duration = 0.3;
	assert_int_equal(gyr_sim_paper(&c, track, &free_run, &s, why, sizeof why), GYR_OK);
	assert_true(free_run.max_abs > 0.05);
	c.i_limit = 0.02;
	assert_int_equal(gyr_sim_paper(&c, track, &limited, &s, why, sizeof why), GYR_OK);
	assert_int_equal(limited.rows, free_run.rows);
	assert_true(limited.max_abs <= 0.02);
	assert_true(limited.max_abs > 0.02 * (1.0 - 1e-12));
}

static void expect_eval_refused(const struct gyr_eval_config *c, const char *name,
				const char *needle)
{
	static struct gyr_eval_result r;
	char why[160] = "";

	assert_int_equal(gyr_eval_run(c, name, &r, why, sizeof why), GYR_EVAL_EINVAL);
	if (!strstr(why, needle))
		fail_msg("'%s' lacks '%s'", why, needle);
	assert_int_equal(gyr_eval_run(c, name, &r, NULL, 0), GYR_EVAL_EINVAL);
}

static void test_eval_settings_refused(void **state)
{
	static struct gyr_eval_result r;
	struct gyr_eval_config c, d;
	const char *range = "evaluation settings out of range";
	struct gyr_plant_params p;
	struct gyr_profile prof;

	(void)state;
	gyr_eval_config_default(&d);
	assert_int_equal(gyr_eval_run(NULL, "paper", &r, NULL, 0), GYR_EVAL_EINVAL);
	assert_int_equal(gyr_eval_run(&d, "paper", NULL, NULL, 0), GYR_EVAL_EINVAL);
	c = d, c.loop.rate_hz = 0.0;
	expect_eval_refused(&c, "paper", range);
	c = d, c.loop.rate_hz = INFINITY;
	expect_eval_refused(&c, "paper", range);
	c = d, c.substeps = 0;
	expect_eval_refused(&c, "paper", range);
	c = d, c.substeps = GYR_PLANT_MAX_SUBSTEPS + 1;
	expect_eval_refused(&c, "paper", range);
	c = d, c.n_levels = GYR_EVAL_MAX_LEVELS + 1;
	expect_eval_refused(&c, "paper", range);
	c = d, c.duration_s = -1.0;
	expect_eval_refused(&c, "paper", range);
	c = d, c.duration_s = INFINITY;
	expect_eval_refused(&c, "paper", range);
	c = d, c.skip_s = -0.1;
	expect_eval_refused(&c, "paper", range);
	c = d, c.stall_ch = 3;
	expect_eval_refused(&c, "paper", range);
	c = d, c.stall_at_s = -1.0;
	expect_eval_refused(&c, "paper", range);
	c = d, c.stall_at_s = INFINITY;
	expect_eval_refused(&c, "paper", range);
	expect_eval_refused(&d, "no-such-scenario", "unknown scenario 'no-such-scenario'");
	expect_eval_refused(&d, NULL, "unknown scenario ''");
	assert_null(gyr_eval_scenario_find(NULL));
	assert_int_equal(gyr_eval_scenario_setup("nope", 1000.0, &p, &prof), GYR_EVAL_EINVAL);
	assert_int_equal(gyr_eval_scenario_setup("paper", 0.0, &p, &prof), GYR_EVAL_EINVAL);
	assert_int_equal(gyr_eval_scenario_setup("paper", 1000.0, NULL, &prof), GYR_EVAL_EINVAL);
	assert_int_equal(gyr_eval_scenario_setup("paper", 1000.0, &p, NULL), GYR_EVAL_EINVAL);
}

int main(void)
{
	const struct CMUnitTest tests[] = {
		cmocka_unit_test(test_sim_settings_refused),
		cmocka_unit_test(test_sim_current_limit),
		cmocka_unit_test(test_eval_settings_refused),
	};
	return cmocka_run_group_tests(tests, NULL, NULL);
}
