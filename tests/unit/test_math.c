/*
 * test_math.c - the small numerical kernels at their edges: polynomials
 * (src/core/gyr_poly.c), matrices (gyr_mat.c) and the schedule's histogram
 * (gyr_sched.c).  Every bad argument each header names is refused with its
 * code; the numbers are checked against closed forms worked by hand
 * (products of binomials, roots of linear and quadratic factors, the
 * exponential of a diagonal and of a nilpotent matrix, a determinant).
 */
#include <complex.h>
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#include <cmocka.h>

#include "gyr_mat.h"
#include "gyr_poly.h"
#include "gyr_sched.h"

#define assert_near(a, b, tol)                                                              \
	do {                                                                               \
		double a_ = (a), b_ = (b);                                                 \
		if (!(fabs(a_ - b_) <= (tol)))                                             \
			fail_msg("%s = %.17g, want %.17g (tol %g)", #a, a_, b_, (double)(tol)); \
	} while (0)

static void test_forms_refuse(void **state)
{
	enum gyr_form f;
	double c[4];

	(void)state;
	assert_string_equal(gyr_form_name((enum gyr_form)7), "?");
	assert_string_equal(gyr_form_name(GYR_FORM_ITAE), "itae");
	assert_int_equal(gyr_form_parse(NULL, &f), GYR_EINVAL);
	assert_int_equal(gyr_form_parse("itae", NULL), GYR_EINVAL);
	assert_int_equal(gyr_form_poly(GYR_FORM_BINOMIAL, 2, 1.0, NULL), GYR_EINVAL);
	assert_int_equal(gyr_form_poly(GYR_FORM_BINOMIAL, 2, NAN, c), GYR_EINVAL);
	assert_int_equal(gyr_form_poly(GYR_FORM_BINOMIAL, 2, INFINITY, c), GYR_EINVAL);
	assert_int_equal(gyr_form_poly(GYR_FORM_BINOMIAL, 2, 0.0, c), GYR_EINVAL);
	assert_int_equal(gyr_form_poly(GYR_FORM_BINOMIAL, 2, -3.0, c), GYR_EINVAL);
	assert_int_equal(gyr_form_poly((enum gyr_form)9, 2, 3.0, c), GYR_EINVAL);
	assert_int_equal(gyr_form_poly(GYR_FORM_PAPER, 2, 3.0, c), GYR_EINVAL);
	assert_int_equal(gyr_form_poly(GYR_FORM_BINOMIAL, 4, 3.0, c), GYR_EINVAL);
	assert_int_equal(gyr_form_poly(GYR_FORM_BINOMIAL, 1, 3.0, c), GYR_EINVAL);
	/* (s + 3)^2 = s^2 + 6 s + 9 */
	assert_int_equal(gyr_form_poly(GYR_FORM_BINOMIAL, 2, 3.0, c), GYR_OK);
	assert_near(c[0], 9.0, 0.0);
	assert_near(c[1], 6.0, 0.0);
	assert_near(c[2], 1.0, 0.0);
}

static void test_poly_mul(void **state)
{
	const double a[] = { 1.0, 1.0 }, b[] = { 2.0, 3.0 }, big[GYR_POLY_MAX_DEG + 1] = { 1.0 };
	double r[2 * GYR_POLY_MAX_DEG + 2];

	(void)state;
	assert_int_equal(gyr_poly_mul(NULL, 1, b, 1, r), GYR_EINVAL);
	assert_int_equal(gyr_poly_mul(a, 1, NULL, 1, r), GYR_EINVAL);
	assert_int_equal(gyr_poly_mul(a, 1, b, 1, NULL), GYR_EINVAL);
	assert_int_equal(gyr_poly_mul(big, GYR_POLY_MAX_DEG, a, 1, r), GYR_EINVAL);
	/* (1 + s)(2 + 3 s) = 2 + 5 s + 3 s^2 */
	assert_int_equal(gyr_poly_mul(a, 1, b, 1, r), GYR_OK);
	assert_near(r[0], 2.0, 0.0);
	assert_near(r[1], 5.0, 0.0);
	assert_near(r[2], 3.0, 0.0);
}

static void test_roots_refuse_and_closed_forms(void **state)
{
	double complex z[GYR_POLY_MAX_DEG + 1];
	double c[GYR_POLY_MAX_DEG + 2] = { 0 }, rad;

	(void)state;
	c[0] = 2.0;
	c[1] = 4.0;
	assert_int_equal(gyr_poly_roots(NULL, 1, z), GYR_EINVAL);
	assert_int_equal(gyr_poly_roots(c, 1, NULL), GYR_EINVAL);
	assert_int_equal(gyr_poly_roots(c, 0, z), GYR_EINVAL);
	assert_int_equal(gyr_poly_roots(c, GYR_POLY_MAX_DEG + 1, z), GYR_EINVAL);
	assert_int_equal(gyr_poly_roots(c, 2, z), GYR_EINVAL); /* c[2] = 0 */
	c[2] = INFINITY;
	assert_int_equal(gyr_poly_roots(c, 2, z), GYR_EINVAL);
	c[2] = 1.0;
	c[1] = NAN;
	assert_int_equal(gyr_poly_roots(c, 2, z), GYR_EINVAL);
	/* 2 + 4 s: s = -1/2 */
	c[1] = 4.0;
	assert_int_equal(gyr_poly_roots(c, 1, z), GYR_OK);
	assert_near(creal(z[0]), -0.5, 0.0);
	assert_near(cimag(z[0]), 0.0, 0.0);
	/* s^2 = 0: the double root 0 (q = 0, the second root taken as 0) */
	c[0] = 0.0;
	c[1] = 0.0;
	c[2] = 1.0;
	assert_int_equal(gyr_poly_roots(c, 2, z), GYR_OK);
	assert_near(cabs(z[0]), 0.0, 0.0);
	assert_near(cabs(z[1]), 0.0, 0.0);
	/* (s - 2)(s - 3) = s^2 - 5 s + 6: radius 3 */
	c[0] = 6.0;
	c[1] = -5.0;
	assert_int_equal(gyr_poly_spectral_radius(c, 2, &rad), GYR_OK);
	assert_near(rad, 3.0, 1e-15);
	/* (s + 1)(s^2 + 4) = s^3 + s^2 + 4 s + 4: roots -1, +-2i, radius 2 */
	c[0] = 4.0;
	c[1] = 4.0;
	c[2] = 1.0;
	c[3] = 1.0;
	assert_int_equal(gyr_poly_spectral_radius(c, 3, &rad), GYR_OK);
	assert_near(rad, 2.0, 1e-12);
	assert_int_equal(gyr_poly_spectral_radius(c, 0, &rad), GYR_EINVAL);
}

static void test_mat_refuse(void **state)
{
	struct gyr_mat a, b, x;
	double c[GYR_MAT_MAX + 1];

	(void)state;
	assert_int_equal(gyr_mat_zero(NULL, 2, 2), GYR_EINVAL);
	assert_int_equal(gyr_mat_zero(&a, 0, 2), GYR_EINVAL);
	assert_int_equal(gyr_mat_zero(&a, 2, 0), GYR_EINVAL);
	assert_int_equal(gyr_mat_zero(&a, GYR_MAT_MAX + 1, 2), GYR_EINVAL);
	assert_int_equal(gyr_mat_zero(&a, 2, GYR_MAT_MAX + 1), GYR_EINVAL);
	assert_int_equal(gyr_mat_identity(&a, GYR_MAT_MAX + 1), GYR_EINVAL);
	assert_int_equal(gyr_mat_identity(&a, 2), GYR_OK);
	assert_int_equal(gyr_mat_zero(&b, 3, 2), GYR_OK);
	assert_int_equal(gyr_mat_mul(NULL, &b, &x), GYR_EINVAL);
	assert_int_equal(gyr_mat_mul(&a, NULL, &x), GYR_EINVAL);
	assert_int_equal(gyr_mat_mul(&a, &b, NULL), GYR_EINVAL);
	assert_int_equal(gyr_mat_mul(&a, &a, &a), GYR_EINVAL); /* r aliases a */
	assert_int_equal(gyr_mat_mul(&b, &a, &a), GYR_EINVAL); /* r aliases b */
	assert_int_equal(gyr_mat_mul(&a, &b, &x), GYR_EINVAL); /* 2x2 * 3x2 */
	assert_int_equal(gyr_mat_solve(NULL, &b, &x), GYR_EINVAL);
	assert_int_equal(gyr_mat_solve(&a, NULL, &x), GYR_EINVAL);
	assert_int_equal(gyr_mat_solve(&a, &b, NULL), GYR_EINVAL);
	assert_int_equal(gyr_mat_solve(&b, &b, &x), GYR_EINVAL); /* not square */
	assert_int_equal(gyr_mat_solve(&a, &b, &x), GYR_EINVAL); /* rows differ */
	assert_int_equal(gyr_mat_expm(NULL, &x), GYR_EINVAL);
	assert_int_equal(gyr_mat_expm(&a, NULL), GYR_EINVAL);
	assert_int_equal(gyr_mat_expm(&b, &x), GYR_EINVAL);
	a.a[0][1] = INFINITY;
	assert_int_equal(gyr_mat_expm(&a, &x), GYR_EINVAL);
	assert_int_equal(gyr_mat_charpoly(NULL, c), GYR_EINVAL);
	assert_int_equal(gyr_mat_charpoly(&a, NULL), GYR_EINVAL);
	assert_int_equal(gyr_mat_charpoly(&b, c), GYR_EINVAL);
}

/* Singular systems: the zero matrix, an infinite one, and rows in
 * proportion [[1, 2], [2, 4]] (determinant 0). */
static void test_mat_singular(void **state)
{
	struct gyr_mat a, b, x;

	(void)state;
	gyr_mat_zero(&a, 2, 2);
	gyr_mat_zero(&b, 2, 1);
	b.a[0][0] = 1.0;
	assert_int_equal(gyr_mat_solve(&a, &b, &x), GYR_ESINGULAR);
	a.a[0][0] = INFINITY;
	assert_int_equal(gyr_mat_solve(&a, &b, &x), GYR_ESINGULAR);
	a.a[0][0] = 1.0;
	a.a[0][1] = 2.0;
	a.a[1][0] = 2.0;
	a.a[1][1] = 4.0;
	assert_int_equal(gyr_mat_solve(&a, &b, &x), GYR_ESINGULAR);
	/* [[0, 1], [1, 0]] x = [3, 5]: x = [5, 3] (a row swap) */
	a.a[0][0] = 0.0;
	a.a[0][1] = 1.0;
	a.a[1][0] = 1.0;
	a.a[1][1] = 0.0;
	b.a[0][0] = 3.0;
	b.a[1][0] = 5.0;
	assert_int_equal(gyr_mat_solve(&a, &b, &x), GYR_OK);
	assert_near(x.a[0][0], 5.0, 0.0);
	assert_near(x.a[1][0], 3.0, 0.0);
}

/* exp of diag(1, -2) is diag(e, e^-2); exp of [[0, t], [0, 0]] is
 * [[1, t], [0, 1]] (nilpotent: the series stops); a norm of 4e3 needs
 * squarings: exp(diag(-40, ...)) stays e^-40; charpoly of [[1,2],[3,4]]
 * is s^2 - 5 s - 2. */
static void test_mat_exp_and_charpoly(void **state)
{
	struct gyr_mat a, e;
	double c[3];

	(void)state;
	gyr_mat_zero(&a, 2, 2);
	a.a[0][0] = 1.0;
	a.a[1][1] = -2.0;
	assert_int_equal(gyr_mat_expm(&a, &e), GYR_OK);
	assert_near(e.a[0][0], exp(1.0), 1e-14);
	assert_near(e.a[1][1], exp(-2.0), 1e-15);
	assert_near(e.a[0][1], 0.0, 0.0);
	gyr_mat_zero(&a, 2, 2);
	a.a[0][1] = 4000.0;
	assert_int_equal(gyr_mat_expm(&a, &e), GYR_OK);
	assert_near(e.a[0][0], 1.0, 0.0);
	assert_near(e.a[0][1], 4000.0, 1e-9);
	assert_near(e.a[1][0], 0.0, 0.0);
	assert_near(e.a[1][1], 1.0, 0.0);
	gyr_mat_zero(&a, 1, 1);
	a.a[0][0] = -40.0;
	assert_int_equal(gyr_mat_expm(&a, &e), GYR_OK);
	assert_near(e.a[0][0] / exp(-40.0), 1.0, 1e-12);
	gyr_mat_zero(&a, 2, 2);
	a.a[0][0] = 1.0;
	a.a[0][1] = 2.0;
	a.a[1][0] = 3.0;
	a.a[1][1] = 4.0;
	assert_int_equal(gyr_mat_charpoly(&a, c), GYR_OK);
	assert_near(c[2], 1.0, 0.0);
	assert_near(c[1], -5.0, 1e-15);
	assert_near(c[0], -2.0, 1e-14);
}

/* The histogram at its ends: a negative duration counts as 0, one past the
 * last bin lands in it and stays exact as the max; an empty histogram's
 * quantiles are 0; a quantile below one sample is the first sample's bin. */
static void test_hist_edges(void **state)
{
	static struct gyr_hist h;

	(void)state;
	gyr_hist_reset(&h);
	assert_int_equal(gyr_hist_quantile_ns(&h, 0.5), 0);
	gyr_hist_add(&h, -5);
	assert_int_equal(h.bin[0], 1);
	assert_int_equal(h.min_ns, 0);
	gyr_hist_add(&h, 123456789012); /* 123 s */
	assert_int_equal(h.bin[GYR_HIST_BINS - 1], 1);
	assert_int_equal(h.max_ns, 123456789012);
	assert_int_equal(h.count, 2);
	/* q * count < 1: the first sample, in bin 0: its upper edge 1 us */
	assert_int_equal(gyr_hist_quantile_ns(&h, 0.1), 1000);
	assert_int_equal(gyr_hist_quantile_ns(&h, 1.0), 123456789012);
	/* nearest rank floor(q n) = 1 of 2 up to q = 1 */
	assert_int_equal(gyr_hist_quantile_ns(&h, 0.99), 1000);
	/* a smaller third value never lowers the max; rank 2 of 3 is its bin */
	gyr_hist_add(&h, 2500);
	assert_int_equal(h.max_ns, 123456789012);
	assert_int_equal(h.bin[2], 1);
	assert_int_equal(gyr_hist_quantile_ns(&h, 0.7), 3000);
	/* four samples, rank 3: the last bin, whose edge (20 ms) is below the max */
	gyr_hist_add(&h, 99999999999);
	assert_int_equal(gyr_hist_quantile_ns(&h, 0.75), (int64_t)GYR_HIST_BINS * 1000);
	/* a bin's edge past the max: the max */
	gyr_hist_reset(&h);
	gyr_hist_add(&h, 2500);
	assert_int_equal(gyr_hist_quantile_ns(&h, 0.5), 2500);
}

int main(void)
{
	const struct CMUnitTest tests[] = {
		cmocka_unit_test(test_forms_refuse),
		cmocka_unit_test(test_poly_mul),
		cmocka_unit_test(test_roots_refuse_and_closed_forms),
		cmocka_unit_test(test_mat_refuse),
		cmocka_unit_test(test_mat_singular),
		cmocka_unit_test(test_mat_exp_and_charpoly),
		cmocka_unit_test(test_hist_edges),
	};
	return cmocka_run_group_tests(tests, NULL, NULL);
}
