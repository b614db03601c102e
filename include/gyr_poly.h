/*
 * gyr_poly.h - real polynomials, their roots, and the standard forms that
 * the observer and the modal control are designed against.
 *
 * Pure: no I/O, no allocation.  Coefficients are stored lowest power first:
 * c[0] + c[1] s + ... + c[deg] s^deg.
 */
#ifndef GYR_POLY_H
#define GYR_POLY_H


#include <stddef.h>

#include "gyr_err.h"

#define GYR_POLY_MAX_DEG 48

/* Return codes shared by the design modules (0 is success; the core block
 * of gyr_err.h's one family). */
#define GYR_EINVAL    (GYR_E_CORE_BASE - 1) /* an argument is non-physical, NaN or out of range */
#define GYR_ENOCONV   (GYR_E_CORE_BASE - 2) /* an iteration did not converge */
#define GYR_ESINGULAR (GYR_E_CORE_BASE - 3) /* a matrix that must be invertible is not */
#define GYR_EUNSTABLE (GYR_E_CORE_BASE - 4) /* a design is unstable or lacks margin at the period */
#define GYR_EPERIOD   (GYR_E_CORE_BASE - 5) /* the loop period is too long for the poles */

/* Standard forms.  Each is a monic polynomial in s whose roots scale with a
 * frequency w0 (rad/s); forms of the 3rd order are given a time constant T
 * and use w0 = 1/T, except GYR_FORM_PAPER. */
enum gyr_form {
	GYR_FORM_PAPER,       /* 3rd order only: T^3 s^3/8 + T^2 s^2/2 + T s + 1 (eq. 19),
	                       * roots T s = -2, -1 +- i sqrt(3): a Butterworth form with w0 = 2/T */
	GYR_FORM_BINOMIAL,    /* (s + w0)^k */
	GYR_FORM_BUTTERWORTH, /* k=2: s^2 + sqrt2 w0 s + w0^2; k=3: (s + w0)(s^2 + w0 s + w0^2) */
	GYR_FORM_ITAE         /* k=2: s^2 + 1.4 w0 s + w0^2; k=3: s^3 + 1.75 w0 s^2 + 2.15 w0^2 s + w0^3 */
};

/* Name <-> form ("paper", "binomial", "butterworth", "itae").  Parse returns
 * GYR_OK or GYR_EINVAL. */
const char *gyr_form_name(enum gyr_form form);
int gyr_form_parse(const char *name, enum gyr_form *form);

/* Monic standard polynomial of order `order` (2 or 3) at frequency w0 (rad/s,
 * finite, > 0) into c[0..order], c[order] = 1.  GYR_FORM_PAPER is defined for
 * order 3 only and takes w0 = 1/T.  Returns GYR_OK or GYR_EINVAL. */
int gyr_form_poly(enum gyr_form form, unsigned order, double w0, double *c);

/* Value of the polynomial c (degree deg) at complex s (Horner). */
double _Complex gyr_poly_eval(const double *c, unsigned deg, double _Complex s);

/* r = a * b; deg(r) = da + db <= GYR_POLY_MAX_DEG.  r may not alias a or b. */
int gyr_poly_mul(const double *a, unsigned da, const double *b, unsigned db, double *r);

/* All deg roots of c (c[deg] != 0, deg <= GYR_POLY_MAX_DEG) by the
 * Aberth-Ehrlich iteration followed by Newton polishing; roots are sorted by
 * real part, then imaginary part.  Exact conjugate pairs are not enforced.
 * Returns GYR_OK, GYR_EINVAL, or GYR_ENOCONV. */
int gyr_poly_roots(const double *c, unsigned deg, double _Complex *roots);

/* Largest |root| of c. Returns GYR_OK or an error of gyr_poly_roots. */
int gyr_poly_spectral_radius(const double *c, unsigned deg, double *radius);

#endif
