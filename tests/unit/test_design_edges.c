/*
 * test_design_edges.c - the design module (src/core/gyr_design.c) refusing
 * what its header says it refuses, and Ackermann's formula on a double
 * integrator, whose gains are read off the characteristic polynomial by
 * hand: A = [[0, 1], [0, 0]], b = [0, 1]^T, c = [1, 0].
 *   state feedback k = [k1 k2]: det(sI - A + b k) = s^2 + k2 s + k1;
 *   observer l = [l1 l2]^T:     det(sI - A + l c) = s^2 + l1 s + l2.
 * test_design.c checks the gains, poles and margins of real designs.
 */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#include <cmocka.h>

#include "gyr_design.h"

static void double_integrator(struct gyr_mat *a, struct gyr_mat *b, struct gyr_mat *c)
{
	gyr_mat_zero(a, 2, 2);
	a->a[0][1] = 1.0;
	gyr_mat_zero(b, 2, 1);
	b->a[1][0] = 1.0;
	gyr_mat_zero(c, 1, 2);
	c->a[0][0] = 1.0;
}

static void test_ackermann_double_integrator(void **state)
{
	/* (s + 1)(s + 2) = s^2 + 3 s + 2, lowest power first */
	const double poly[] = { 2.0, 3.0, 1.0 };
	struct gyr_mat a, b, c, k, l;

	(void)state;
	double_integrator(&a, &b, &c);
	assert_int_equal(gyr_ackermann(&a, &b, poly, &k), GYR_OK);
	assert_true(fabs(k.a[0][0] - 2.0) < 1e-12 && fabs(k.a[0][1] - 3.0) < 1e-12);
	assert_int_equal(gyr_ackermann_observer(&a, &c, poly, &l), GYR_OK);
	assert_true(fabs(l.a[0][0] - 3.0) < 1e-12 && fabs(l.a[1][0] - 2.0) < 1e-12);
	/* not controllable from b = 0, not observable through c = [0 1]... of
	 * A^T: c = [0, 1] sees only gamma', never gamma */
	gyr_mat_zero(&b, 2, 1);
	assert_int_equal(gyr_ackermann(&a, &b, poly, &k), GYR_ESINGULAR);
	gyr_mat_zero(&c, 1, 2);
	c.a[0][1] = 1.0;
	assert_int_equal(gyr_ackermann_observer(&a, &c, poly, &l), GYR_ESINGULAR);
}

static void test_ackermann_refuses(void **state)
{
	const double poly[] = { 2.0, 3.0, 1.0 };
	struct gyr_mat a, b, c, k, sq3, wide;

	(void)state;
	double_integrator(&a, &b, &c);
	gyr_mat_zero(&sq3, 3, 3);
	gyr_mat_zero(&wide, 2, 2);
	assert_int_equal(gyr_ackermann(NULL, &b, poly, &k), GYR_EINVAL);
	assert_int_equal(gyr_ackermann(&a, NULL, poly, &k), GYR_EINVAL);
	assert_int_equal(gyr_ackermann(&a, &b, NULL, &k), GYR_EINVAL);
	assert_int_equal(gyr_ackermann(&a, &b, poly, NULL), GYR_EINVAL);
	assert_int_equal(gyr_ackermann(&c, &b, poly, &k), GYR_EINVAL);    /* a not square */
	assert_int_equal(gyr_ackermann(&sq3, &b, poly, &k), GYR_EINVAL); /* b rows */
	assert_int_equal(gyr_ackermann(&a, &wide, poly, &k), GYR_EINVAL); /* b cols */
	assert_int_equal(gyr_ackermann_observer(NULL, &c, poly, &k), GYR_EINVAL);
	assert_int_equal(gyr_ackermann_observer(&a, NULL, poly, &k), GYR_EINVAL);
	assert_int_equal(gyr_ackermann_observer(&a, &c, poly, NULL), GYR_EINVAL);
	assert_int_equal(gyr_ackermann_observer(&a, &wide, poly, &k), GYR_EINVAL); /* c rows */
	assert_int_equal(gyr_ackermann_observer(&sq3, &c, poly, &k), GYR_EINVAL);  /* c cols */
	gyr_mat_zero(&wide, 2, 3);
	gyr_mat_zero(&c, 1, 3);
	assert_int_equal(gyr_ackermann_observer(&wide, &c, poly, &k), GYR_EINVAL); /* a not square */
}

/* Each non-physical spec, with why NULL, with why_len 0, and named. */
static void test_gains_refuse(void **state)
{
	struct gyr_design_spec s;
	struct gyr_gains g;
	char why[128];

	(void)state;
	gyr_design_spec_default(&s);
	assert_int_equal(gyr_design_gains(NULL, &g, why, sizeof why), GYR_EINVAL);
	assert_string_equal(why, "null argument");
	assert_int_equal(gyr_design_gains(&s, NULL, why, sizeof why), GYR_EINVAL);
	s.model.n = NAN;
	assert_int_equal(gyr_design_gains(&s, &g, NULL, 0), GYR_EINVAL);
	strcpy(why, "untouched");
	assert_int_equal(gyr_design_gains(&s, &g, why, 0), GYR_EINVAL);
	assert_string_equal(why, "untouched");
	assert_int_equal(gyr_design_gains(&s, &g, why, sizeof why), GYR_EINVAL);
	assert_non_null(strstr(why, "n must be finite and >= 0"));
	gyr_design_spec_default(&s);
	s.model.chi = NAN;
	assert_int_equal(gyr_design_gains(&s, &g, why, sizeof why), GYR_EINVAL);
	assert_non_null(strstr(why, "chi must be finite and non-zero"));
	gyr_design_spec_default(&s);
	s.model.chi = -0.0;
	assert_int_equal(gyr_design_gains(&s, &g, why, sizeof why), GYR_EINVAL);
	gyr_design_spec_default(&s);
	s.observer_form = (enum gyr_form)9;
	assert_int_equal(gyr_design_gains(&s, &g, why, sizeof why), GYR_EINVAL);
	assert_string_equal(why, "unknown observer form");
	gyr_design_spec_default(&s);
	s.control_form = (enum gyr_form)9;
	assert_int_equal(gyr_design_gains(&s, &g, why, sizeof why), GYR_EINVAL);
	assert_non_null(strstr(why, "binomial, butterworth or itae"));
	/* 1/T^3 beyond a double: k3 = 8/T^3 overflows */
	gyr_design_spec_default(&s);
	s.T = 1e-110;
	assert_int_not_equal(gyr_design_gains(&s, &g, why, sizeof why), GYR_OK);
}

/* The sampled-loop functions refuse NULLs, a zero period, too many late
 * periods, and (the margin) a loop that is not stable to begin with. */
static void test_sampled_refuse(void **state)
{
	struct gyr_design_spec s;
	struct gyr_gains g;
	struct gyr_discrete d, bad;
	struct gyr_delay_margin m;
	double rho;
	char why[160];

	(void)state;
	gyr_design_spec_default(&s);
	assert_int_equal(gyr_design_gains(&s, &g, why, sizeof why), GYR_OK);
	assert_int_equal(gyr_design_discretize(&s, &g, 1e-3, &d, why, sizeof why), GYR_OK);
	assert_int_equal(gyr_design_discretize(NULL, &g, 1e-3, &d, why, sizeof why), GYR_EINVAL);
	assert_string_equal(why, "null argument");
	assert_int_equal(gyr_design_discretize(&s, NULL, 1e-3, &d, why, sizeof why), GYR_EINVAL);
	assert_int_equal(gyr_design_discretize(&s, &g, 1e-3, NULL, why, sizeof why), GYR_EINVAL);
	s.model.J = -1.0;
	assert_int_equal(gyr_design_discretize(&s, &g, 1e-3, &d, why, sizeof why), GYR_EINVAL);
	assert_non_null(strstr(why, "J must be finite and > 0"));
	gyr_design_spec_default(&s);

	assert_int_equal(gyr_design_late_rho(NULL, &d, 1, &rho), GYR_EINVAL);
	assert_int_equal(gyr_design_late_rho(&s, NULL, 1, &rho), GYR_EINVAL);
	assert_int_equal(gyr_design_late_rho(&s, &d, 1, NULL), GYR_EINVAL);
	assert_int_equal(gyr_design_late_rho(&s, &d, GYR_DESIGN_MAX_LATE + 1, &rho), GYR_EINVAL);
	bad = d;
	bad.h = 0.0;
	assert_int_equal(gyr_design_late_rho(&s, &bad, 1, &rho), GYR_EINVAL);
	/* a motor model without a finite ZOH (J = 0: m/J infinite) */
	s.model.J = 0.0;
	assert_int_equal(gyr_design_late_rho(&s, &d, 1, &rho), GYR_EINVAL);
	assert_int_equal(gyr_design_delay_rho(&s, &d, 1, &rho), GYR_EINVAL);
	assert_int_equal(gyr_design_delay_margin(&s, &d, &m), GYR_EINVAL);
	gyr_design_spec_default(&s);
	/* late 0 is the delay-free loop: d->rho */
	assert_int_equal(gyr_design_late_rho(&s, &d, 0, &rho), GYR_OK);
	assert_true(fabs(rho - d.rho) < 1e-9);

	assert_int_equal(gyr_design_delay_rho(NULL, &d, 1, &rho), GYR_EINVAL);
	assert_int_equal(gyr_design_delay_rho(&s, NULL, 1, &rho), GYR_EINVAL);
	assert_int_equal(gyr_design_delay_rho(&s, &d, 1, NULL), GYR_EINVAL);
	assert_int_equal(gyr_design_delay_rho(&s, &d, GYR_DESIGN_MAX_DELAY + 1, &rho), GYR_EINVAL);
	assert_int_equal(gyr_design_delay_rho(&s, &bad, 1, &rho), GYR_EINVAL);

	assert_int_equal(gyr_design_delay_margin(NULL, &d, &m), GYR_EINVAL);
	assert_int_equal(gyr_design_delay_margin(&s, NULL, &m), GYR_EINVAL);
	assert_int_equal(gyr_design_delay_margin(&s, &d, NULL), GYR_EINVAL);
	assert_int_equal(gyr_design_delay_margin(&s, &bad, &m), GYR_EINVAL);
	bad = d;
	bad.rho = 1.0;
	assert_int_equal(gyr_design_delay_margin(&s, &bad, &m), GYR_EINVAL);
}

int main(void)
{
	const struct CMUnitTest tests[] = {
		cmocka_unit_test(test_ackermann_double_integrator),
		cmocka_unit_test(test_ackermann_refuses),
		cmocka_unit_test(test_gains_refuse),
		cmocka_unit_test(test_sampled_refuse),
	};
	return cmocka_run_group_tests(tests, NULL, NULL);
}
