/* gyr_poly.c - polynomials, roots and standard forms (see gyr_poly.h). */
#include "gyr_poly.h"

#include <complex.h>

#include <math.h>
#include <string.h>

static const char *const form_names[] = {
	[GYR_FORM_PAPER] = "paper",
	[GYR_FORM_BINOMIAL] = "binomial",
	[GYR_FORM_BUTTERWORTH] = "butterworth",
	[GYR_FORM_ITAE] = "itae",
};

const char *gyr_form_name(enum gyr_form form)
{
	if ((unsigned)form >= sizeof form_names / sizeof form_names[0])
		return "?";
	return form_names[form];
}

int gyr_form_parse(const char *name, enum gyr_form *form)
{
	if (!name || !form)
		return GYR_EINVAL;
	for (unsigned i = 0; i < sizeof form_names / sizeof form_names[0]; i++) {
		if (strcmp(name, form_names[i]) == 0) {
			*form = (enum gyr_form)i;
			return GYR_OK;
		}
	}
	return GYR_EINVAL;
}

int gyr_form_poly(enum gyr_form form, unsigned order, double w0, double *c)
{
	/* Normalised coefficients of the monic form at w0 = 1, highest power
	 * omitted; c[i] = n[i] * w0^(order - i). */
	static const double n2[][2] = {
		[GYR_FORM_PAPER] = { 0, 0 },
		[GYR_FORM_BINOMIAL] = { 1.0, 2.0 },
		[GYR_FORM_BUTTERWORTH] = { 1.0, 1.4142135623730951 },
		[GYR_FORM_ITAE] = { 1.0, 1.4 },
	};
	static const double n3[][3] = {
		[GYR_FORM_PAPER] = { 8.0, 8.0, 4.0 },
		[GYR_FORM_BINOMIAL] = { 1.0, 3.0, 3.0 },
		[GYR_FORM_BUTTERWORTH] = { 1.0, 2.0, 2.0 },
		[GYR_FORM_ITAE] = { 1.0, 2.15, 1.75 },
	};
	const double *n;

	if (!c || !isfinite(w0) || w0 <= 0.0 || (unsigned)form > GYR_FORM_ITAE)
		return GYR_EINVAL;
	if (order == 2 && form != GYR_FORM_PAPER)
		n = n2[form];
	else if (order == 3)
		n = n3[form];
	else
		return GYR_EINVAL;
	for (unsigned i = 0; i < order; i++)
		c[i] = n[i] * pow(w0, (double)(order - i));
	c[order] = 1.0;
	return GYR_OK;
}

double complex gyr_poly_eval(const double *c, unsigned deg, double complex s)
{
	double complex v = c[deg];

	for (unsigned i = deg; i-- > 0;)
		v = v * s + c[i];
	return v;
}

int gyr_poly_mul(const double *a, unsigned da, const double *b, unsigned db, double *r)
{
	if (!a || !b || !r || da + db > GYR_POLY_MAX_DEG)
		return GYR_EINVAL;
	for (unsigned k = 0; k <= da + db; k++)
		r[k] = 0.0;
	for (unsigned i = 0; i <= da; i++)
		for (unsigned j = 0; j <= db; j++)
			r[i + j] += a[i] * b[j];
	return GYR_OK;
}

static double complex deriv_eval(const double *c, unsigned deg, double complex s)
{
	double complex v = (double)deg * c[deg];

	for (unsigned i = deg - 1; i >= 1; i--)
		v = v * s + (double)i * c[i];
	return v;
}

/* Size of the rounding error made evaluating a at s: a root is as good as
 * the arithmetic allows once |a(s)| falls below it. */
static double eval_noise(const double *a, unsigned deg, double complex s)
{
	double r = cabs(s), acc = fabs(a[deg]);

	for (unsigned i = deg; i-- > 0;)
		acc = acc * r + fabs(a[i]);
	return 32.0 * 2.220446049250313e-16 * acc;
}

static int cmp_root(double complex a, double complex b)
{
	if (creal(a) < creal(b))
		return -1;
	if (creal(a) > creal(b))
		return 1;
	return cimag(a) < cimag(b) ? -1 : (cimag(a) > cimag(b) ? 1 : 0);
}

int gyr_poly_roots(const double *c, unsigned deg, double complex *roots)
{
	double a[GYR_POLY_MAX_DEG + 1];
	double radius = 0.0;
	int converged = 0;

	if (!c || !roots || deg == 0 || deg > GYR_POLY_MAX_DEG || !(fabs(c[deg]) > 0.0) ||
	    !isfinite(c[deg]))
		return GYR_EINVAL;
	for (unsigned i = 0; i <= deg; i++) {
		if (!isfinite(c[i]))
			return GYR_EINVAL;
		a[i] = c[i] / c[deg];
	}
	if (deg == 1) {
		roots[0] = -a[0];
		return GYR_OK;
	}
	if (deg == 2) {
		/* Closed form, cancellation-free: a double root stays exact. */
		double b = a[1], c0 = a[0], disc = b * b - 4.0 * c0;
		if (disc >= 0.0) {
			double q = -0.5 * (b + copysign(sqrt(disc), b));
			double r1 = q, r2 = fabs(q) > 0.0 ? c0 / q : 0.0;
			roots[0] = fmin(r1, r2);
			roots[1] = fmax(r1, r2);
		} else {
			double im = 0.5 * sqrt(-disc);
			roots[0] = CMPLX(-0.5 * b, -im);
			roots[1] = CMPLX(-0.5 * b, im);
		}
		return GYR_OK;
	}
	/* Start on a circle of the Cauchy bound, off the real axis. */
	for (unsigned i = 0; i < deg; i++)
		radius = fmax(radius, fabs(a[i]));
	radius = fmin(1.0 + radius, 1e12);
	for (unsigned i = 0; i < deg; i++)
		{
		double phase = 2.0 * M_PI * (double)i / (double)deg + 0.4;
		roots[i] = CMPLX(0.5 * radius * cos(phase), 0.5 * radius * sin(phase));
	}

	for (int it = 0; it < 500 && !converged; it++) {
		converged = 1;
		for (unsigned i = 0; i < deg; i++) {
			double complex p = gyr_poly_eval(a, deg, roots[i]);
			double complex dp = deriv_eval(a, deg, roots[i]);
			double complex sum = 0.0;
			double complex ratio, step;

			if (cabs(p) <= eval_noise(a, deg, roots[i]))
				continue;
			for (unsigned j = 0; j < deg; j++)
				if (j != i)
					sum += 1.0 / (roots[i] - roots[j]);
			ratio = p / dp;
			step = ratio / (1.0 - ratio * sum);
			roots[i] -= step;
			if (cabs(step) > 1e-14 * fmax(1.0, cabs(roots[i])))
				converged = 0;
		}
	}
	if (!converged)
		return GYR_ENOCONV;
	/* Newton polishing on the original (unscaled) polynomial. */
	for (unsigned i = 0; i < deg; i++) {
		for (int k = 0; k < 3; k++) {
			double complex dp = deriv_eval(a, deg, roots[i]);
			if (!(cabs(dp) > 0.0))
				break;
			roots[i] -= gyr_poly_eval(a, deg, roots[i]) / dp;
		}
		if (fabs(cimag(roots[i])) < 1e-12 * fmax(1.0, cabs(roots[i])))
			roots[i] = creal(roots[i]);
	}
	for (unsigned i = 1; i < deg; i++) {
		double complex key = roots[i];
		unsigned j = i;
		while (j > 0 && cmp_root(roots[j - 1], key) > 0) {
			roots[j] = roots[j - 1];
			j--;
		}
		roots[j] = key;
	}
	return GYR_OK;
}

int gyr_poly_spectral_radius(const double *c, unsigned deg, double *radius)
{
	double complex r[GYR_POLY_MAX_DEG];
	int rc = gyr_poly_roots(c, deg, r);

	if (rc != GYR_OK)
		return rc;
	*radius = 0.0;
	for (unsigned i = 0; i < deg; i++)
		*radius = fmax(*radius, cabs(r[i]));
	return GYR_OK;
}
