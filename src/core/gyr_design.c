/* gyr_design.c - gains from standard forms, Ackermann, ZOH discretisation. */
#include "gyr_design.h"

#include <complex.h>
#include <limits.h>
#include <stdbool.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>

static int fail(int rc, char *why, size_t why_len, const char *fmt, ...)
{
	va_list ap;

	if (why && why_len > 0) {
		va_start(ap, fmt);
		vsnprintf(why, why_len, fmt, ap);
		va_end(ap);
	}
	return rc;
}

void gyr_design_spec_default(struct gyr_design_spec *spec)
{
	spec->model.J = GYR_MOTOR_PAPER_J;
	spec->model.n = GYR_MOTOR_PAPER_N;
	spec->model.m = GYR_MOTOR_PAPER_M;
	spec->model.chi = GYR_MOTOR_PAPER_CHI;
	spec->observer_form = GYR_FORM_PAPER;
	spec->T = 0.05;
	spec->control_form = GYR_FORM_BINOMIAL;
	spec->w0 = 50.0;
}

static int check_spec(const struct gyr_design_spec *s, char *why, size_t why_len)
{
	const struct gyr_motor_params *p = &s->model;

	if (!isfinite(p->J) || p->J <= 0.0)
		return fail(GYR_EINVAL, why, why_len, "J must be finite and > 0 (got %g)", p->J);
	if (!isfinite(p->n) || p->n < 0.0)
		return fail(GYR_EINVAL, why, why_len, "n must be finite and >= 0 (got %g)", p->n);
	if (!isfinite(p->m) || p->m <= 0.0)
		return fail(GYR_EINVAL, why, why_len, "m must be finite and > 0 (got %g)", p->m);
	if (!isfinite(p->chi) || !(fabs(p->chi) > 0.0))
		return fail(GYR_EINVAL, why, why_len, "chi must be finite and non-zero (got %g)",
			    p->chi);
	if (!isfinite(s->T) || s->T <= 0.0)
		return fail(GYR_EINVAL, why, why_len, "T must be finite and > 0 (got %g)", s->T);
	if (!isfinite(s->w0) || s->w0 <= 0.0)
		return fail(GYR_EINVAL, why, why_len, "w0 must be finite and > 0 (got %g)", s->w0);
	if ((unsigned)s->observer_form > GYR_FORM_ITAE)
		return fail(GYR_EINVAL, why, why_len, "unknown observer form");
	if ((unsigned)s->control_form > GYR_FORM_ITAE || s->control_form == GYR_FORM_PAPER)
		return fail(GYR_EINVAL, why, why_len,
			    "the control form must be binomial, butterworth or itae");
	return GYR_OK;
}

int gyr_design_gains(const struct gyr_design_spec *spec, struct gyr_gains *gains, char *why,
		     size_t why_len)
{
	const struct gyr_motor_params *p;
	double a[4], c[3], w_obs;
	struct gyr_gains g;
	int rc;

	if (!spec || !gains)
		return fail(GYR_EINVAL, why, why_len, "null argument");
	rc = check_spec(spec, why, why_len);
	if (rc != GYR_OK)
		return rc;
	p = &spec->model;
	w_obs = 1.0 / spec->T;
	if (gyr_form_poly(spec->observer_form, 3, w_obs, a) != GYR_OK ||
	    gyr_form_poly(spec->control_form, 2, spec->w0, c) != GYR_OK)
		return fail(GYR_EINVAL, why, why_len, "form not defined at this order");

	g.k1 = a[2] - p->n / p->J;
	g.k2 = a[1] - (p->m + p->n * g.k1) / p->J;
	g.k3 = a[0];
	g.p1 = (c[0] * p->J - p->m) / p->chi;
	g.p2 = (c[1] * p->J - p->n) / p->chi;
	if (gyr_poly_roots(a, 3, g.observer_poles) != GYR_OK ||
	    gyr_poly_roots(c, 2, g.control_poles) != GYR_OK)
		return fail(GYR_ENOCONV, why, why_len, "root finder did not converge");
	if (!isfinite(g.k1) || !isfinite(g.k2) || !isfinite(g.k3) || !isfinite(g.p1) ||
	    !isfinite(g.p2))
		return fail(GYR_EINVAL, why, why_len, "gains overflow for these parameters");
	*gains = g;
	return GYR_OK;
}

/* phi(A) = A^n + poly[n-1] A^(n-1) + ... + poly[0] I, by Horner. */
static void poly_of_matrix(const struct gyr_mat *a, const double *poly, struct gyr_mat *r)
{
	unsigned n = a->rows;
	struct gyr_mat t;

	gyr_mat_identity(r, n);
	for (unsigned k = n; k-- > 0;) {
		gyr_mat_mul(r, a, &t);
		for (unsigned i = 0; i < n; i++)
			t.a[i][i] += poly[k];
		*r = t;
	}
}

int gyr_ackermann(const struct gyr_mat *a, const struct gyr_mat *b, const double *poly,
		  struct gyr_mat *k)
{
	struct gyr_mat ctrb, ab, ctrb_t, en, q, phi;
	unsigned n;
	int rc;

	if (!a || !b || !poly || !k || a->rows != a->cols || b->rows != a->rows || b->cols != 1)
		return GYR_EINVAL;
	n = a->rows;
	/* Controllability matrix [b, Ab, ..., A^(n-1) b]. */
	gyr_mat_zero(&ctrb, n, n);
	ab = *b;
	for (unsigned j = 0; j < n; j++) {
		struct gyr_mat next;
		for (unsigned i = 0; i < n; i++)
			ctrb.a[i][j] = ab.a[i][0];
		gyr_mat_mul(a, &ab, &next);
		ab = next;
	}
	/* k = e_n^T ctrb^-1 phi(A): solve ctrb^T q = e_n, then k = q^T phi(A). */
	gyr_mat_zero(&ctrb_t, n, n);
	for (unsigned i = 0; i < n; i++)
		for (unsigned j = 0; j < n; j++)
			ctrb_t.a[i][j] = ctrb.a[j][i];
	gyr_mat_zero(&en, n, 1);
	en.a[n - 1][0] = 1.0;
	rc = gyr_mat_solve(&ctrb_t, &en, &q);
	if (rc != GYR_OK)
		return rc;
	poly_of_matrix(a, poly, &phi);
	gyr_mat_zero(k, 1, n);
	for (unsigned j = 0; j < n; j++)
		for (unsigned i = 0; i < n; i++)
			k->a[0][j] += q.a[i][0] * phi.a[i][j];
	return GYR_OK;
}

int gyr_ackermann_observer(const struct gyr_mat *a, const struct gyr_mat *c, const double *poly,
			   struct gyr_mat *l)
{
	struct gyr_mat at, ct, kt;
	int rc;

	if (!a || !c || !l || c->rows != 1 || c->cols != a->cols || a->rows != a->cols)
		return GYR_EINVAL;
	/* Duality: the observer of (A, c) is the state feedback of (A^T, c^T). */
	gyr_mat_zero(&at, a->rows, a->cols);
	gyr_mat_zero(&ct, c->cols, 1);
	for (unsigned i = 0; i < a->rows; i++) {
		for (unsigned j = 0; j < a->cols; j++)
			at.a[i][j] = a->a[j][i];
		ct.a[i][0] = c->a[0][i];
	}
	rc = gyr_ackermann(&at, &ct, poly, &kt);
	if (rc != GYR_OK)
		return rc;
	gyr_mat_zero(l, a->rows, 1);
	for (unsigned i = 0; i < a->rows; i++)
		l->a[i][0] = kt.a[0][i];
	return GYR_OK;
}

void gyr_design_model(const struct gyr_motor_params *p, struct gyr_mat *a, struct gyr_mat *b,
		      struct gyr_mat *c)
{
	gyr_mat_zero(a, 3, 3);
	a->a[0][1] = 1.0;
	a->a[1][0] = -p->m / p->J;
	a->a[1][1] = -p->n / p->J;
	a->a[1][2] = 1.0;
	gyr_mat_zero(b, 3, 1);
	b->a[1][0] = -p->chi / p->J;
	gyr_mat_zero(c, 1, 3);
	c->a[0][0] = 1.0;
}

/* [e f] with e = exp(a h), f = integral_0^h exp(a t) dt b, via the exponential
 * of the block matrix [[a, b], [0, 0]] h. */
static int zoh(const struct gyr_mat *a, const struct gyr_mat *b, double h, struct gyr_mat *e,
	       struct gyr_mat *f)
{
	unsigned n = a->rows, m = b->cols;
	struct gyr_mat blk, ex;
	int rc;

	if (n + m > GYR_MAT_MAX)
		return GYR_EINVAL;
	gyr_mat_zero(&blk, n + m, n + m);
	for (unsigned i = 0; i < n; i++) {
		for (unsigned j = 0; j < n; j++)
			blk.a[i][j] = a->a[i][j] * h;
		for (unsigned j = 0; j < m; j++)
			blk.a[i][n + j] = b->a[i][j] * h;
	}
	rc = gyr_mat_expm(&blk, &ex);
	if (rc != GYR_OK)
		return rc;
	gyr_mat_zero(e, n, n);
	gyr_mat_zero(f, n, m);
	for (unsigned i = 0; i < n; i++) {
		for (unsigned j = 0; j < n; j++)
			e->a[i][j] = ex.a[i][j];
		for (unsigned j = 0; j < m; j++)
			f->a[i][j] = ex.a[i][n + j];
	}
	return GYR_OK;
}

/* The model's motor [gamma, gamma'] (the first two states of a, b) under a
 * current held over h: x[k+1] = f x[k] + gp I[k]. */
static int motor_zoh(const struct gyr_mat *a, const struct gyr_mat *b, double h,
		     struct gyr_mat *f, struct gyr_mat *gp)
{
	struct gyr_mat ap, bp;

	gyr_mat_zero(&ap, 2, 2);
	ap.a[0][1] = 1.0;
	ap.a[1][0] = a->a[1][0];
	ap.a[1][1] = a->a[1][1];
	gyr_mat_zero(&bp, 2, 1);
	bp.a[1][0] = b->a[1][0];
	return zoh(&ap, &bp, h, f, gp);
}

/* The eigenvalues z of the n x n map m of one step of length h, as
 * z = 1 + h mu, mu those of (m - I)/h: near the continuous poles, spread
 * out where the z crowd near 1 (the characteristic polynomial in z loses
 * ~1/h^5 of its precision there).  m is overwritten. */
static int map_poles(struct gyr_mat *m, unsigned n, double h, double complex *poles)
{
	double cp[GYR_MAT_MAX + 1];

	for (unsigned i = 0; i < n; i++) {
		m->a[i][i] -= 1.0;
		for (unsigned j = 0; j < n; j++)
			m->a[i][j] /= h;
	}
	if (gyr_mat_charpoly(m, cp) != GYR_OK)
		return GYR_EINVAL;
	if (gyr_poly_roots(cp, n, poles) != GYR_OK)
		return GYR_ENOCONV;
	for (unsigned i = 0; i < n; i++)
		poles[i] = 1.0 + h * poles[i];
	return GYR_OK;
}

/* The largest |z| of n poles. */
static double radius(const double complex *poles, unsigned n)
{
	double r = 0.0;

	for (unsigned i = 0; i < n; i++)
		r = fmax(r, cabs(poles[i]));
	return r;
}

/* The poles of the sampled-data loop of d, with the command reaching the
 * motor `late` periods after it was computed (0 <= late <= GYR_MAT_MAX - 5)
 * while the observer is fed the command as computed.  States: the motor
 * [gamma, gamma'] under a held current, the discrete observer, and the
 * `late` commands in flight, u1(k+1) = p xo(k), u(i+1)(k+1) = ui(k), the
 * motor driven by the last.  The poles are z = 1 + h mu, mu the
 * eigenvalues of (M - I)/h: near the continuous poles, spread out where
 * the z crowd near 1 (the characteristic polynomial in z loses ~1/h^5 of
 * its precision there, enough to call a 50 kHz design unstable).  The
 * commands in flight add poles near z = 0 (mu near -1/h). */
static int sampled_loop_poles(const struct gyr_motor_params *model, const struct gyr_discrete *d,
			      unsigned late, double complex *poles)
{
	struct gyr_mat a, b, c, f, gp, m;
	const unsigned n = 5 + late;
	const double h = d->h;

	if (n > GYR_MAT_MAX)
		return GYR_EINVAL;
	gyr_design_model(model, &a, &b, &c);
	if (motor_zoh(&a, &b, h, &f, &gp) != GYR_OK)
		return GYR_EINVAL;
	gyr_mat_zero(&m, n, n);
	for (unsigned i = 0; i < 2; i++) {
		for (unsigned j = 0; j < 2; j++)
			m.a[i][j] = f.a[i][j];
		if (late == 0) {
			m.a[i][2] = gp.a[i][0] * d->p1;
			m.a[i][3] = gp.a[i][0] * d->p2;
		} else {
			m.a[i][n - 1] = gp.a[i][0];
		}
	}
	for (unsigned i = 0; i < 3; i++) {
		m.a[2 + i][0] = d->by[i];
		for (unsigned j = 0; j < 3; j++)
			m.a[2 + i][2 + j] = d->ad[i][j];
		m.a[2 + i][2] += d->bi[i] * d->p1;
		m.a[2 + i][3] += d->bi[i] * d->p2;
	}
	if (late > 0) {
		m.a[5][2] = d->p1;
		m.a[5][3] = d->p2;
		for (unsigned k = 6; k < n; k++)
			m.a[k][k - 1] = 1.0;
	}
	return map_poles(&m, n, h, poles);
}

int gyr_design_late_rho(const struct gyr_design_spec *spec, const struct gyr_discrete *d,
			unsigned late, double *rho)
{
	double complex poles[GYR_MAT_MAX];
	int rc;

	if (!spec || !d || !rho || late > GYR_DESIGN_MAX_LATE || !(d->h > 0.0))
		return GYR_EINVAL;
	rc = sampled_loop_poles(&spec->model, d, late, poles);
	if (rc != GYR_OK)
		return rc;
	*rho = radius(poles, 5 + late);
	return GYR_OK;
}

int gyr_design_stride_rho(const struct gyr_design_spec *spec, const struct gyr_discrete *d,
			  unsigned stride, double *rho)
{
	struct gyr_mat a, b, c, f, gp, an, sn, m;
	double p[2];
	double complex poles[5];
	double hs;
	bool pred;
	int rc;

	if (!spec || !d || !rho || stride < 1 || stride > GYR_DESIGN_MAX_STRIDE || !(d->h > 0.0))
		return GYR_EINVAL;
	hs = d->h * (double)stride;
	pred = stride > 1 && !isnan(d->lk[stride][0]);
	gyr_design_model(&spec->model, &a, &b, &c);
	if (motor_zoh(&a, &b, hs, &f, &gp) != GYR_OK)
		return GYR_EINVAL;
	/* an, sn: am^n, S(n) over the stride (the predictor) or over the
	 * stride's coast */
	if (pred || stride > 1) {
		if (zoh(&a, &b, pred ? hs : d->h * (double)(stride - 1), &an, &sn) != GYR_OK)
			return GYR_EINVAL;
	} else {
		gyr_mat_identity(&an, 3);
		gyr_mat_zero(&sn, 3, 1);
	}
	p[0] = d->p1;
	p[1] = d->p2;
	gyr_mat_zero(&m, 5, 5);
	for (unsigned i = 0; i < 3; i++) {
		/* the observer's row i: e xo + ey gamma + eb I */
		double e[3], ey = 0.0, eb = sn.a[i][0];

		for (unsigned j = 0; j < 3; j++) {
			e[j] = an.a[i][j];
			if (!pred) { /* am^(stride-1) ad, am^(stride-1) by, am^(stride-1) bi */
				e[j] = 0.0;
				for (unsigned k = 0; k < 3; k++)
					e[j] += an.a[i][k] * d->ad[k][j];
				ey += an.a[i][j] * d->by[j];
				eb += an.a[i][j] * d->bi[j];
			}
		}
		if (pred) { /* am^stride - lk c, lk, S(stride) */
			e[0] -= d->lk[stride][i];
			ey = d->lk[stride][i];
		}
		m.a[2 + i][0] = ey;
		for (unsigned j = 0; j < 3; j++)
			m.a[2 + i][2 + j] = e[j];
		m.a[2 + i][2] += eb * p[0];
		m.a[2 + i][3] += eb * p[1];
	}
	for (unsigned i = 0; i < 2; i++) {
		m.a[i][0] = f.a[i][0];
		m.a[i][1] = f.a[i][1];
		m.a[i][2] = gp.a[i][0] * p[0];
		m.a[i][3] = gp.a[i][0] * p[1];
	}
	rc = map_poles(&m, 5, hs, poles);
	if (rc == GYR_OK)
		*rho = radius(poles, 5);
	return rc;
}

/* d->lk (gyr_design.h): per stride k, Ackermann on (exp(A k h), c) for the
 * roots z_i = exp(s_i k h), monic z^3 - e1 z^2 + e2 z - e3 with e1, e2, e3
 * their elementary symmetric functions (real: the s_i are real or pairs).
 * An unobservable (am^k, c) leaves NaN: that stride coasts. */
static int stride_gains(const struct gyr_mat *a, const struct gyr_mat *b, const struct gyr_mat *c,
			const double complex *s, double h, struct gyr_discrete *d)
{
	gyr_design_coast_strides(d); /* lk[0], lk[1] stay NaN */
	for (unsigned k = 2; k <= GYR_DESIGN_MAX_STRIDE; k++) {
		struct gyr_mat ak, bk, l;
		double complex z[3];
		double poly[3];
		bool ok;

		if (zoh(a, b, h * (double)k, &ak, &bk) != GYR_OK)
			return GYR_EINVAL;
		for (unsigned i = 0; i < 3; i++)
			z[i] = cexp(s[i] * h * (double)k);
		poly[0] = -creal(z[0] * z[1] * z[2]);
		poly[1] = creal(z[0] * z[1] + z[0] * z[2] + z[1] * z[2]);
		poly[2] = -creal(z[0] + z[1] + z[2]);
		ok = gyr_ackermann_observer(&ak, c, poly, &l) == GYR_OK;
		for (unsigned i = 0; ok && i < 3; i++)
			ok = isfinite(l.a[i][0]);
		for (unsigned i = 0; i < 3; i++)
			d->lk[k][i] = ok ? l.a[i][0] : (double)NAN;
	}
	return GYR_OK;
}

void gyr_design_coast_strides(struct gyr_discrete *d)
{
	for (unsigned k = 0; k <= GYR_DESIGN_MAX_STRIDE; k++)
		for (unsigned i = 0; i < 3; i++)
			d->lk[k][i] = (double)NAN;
}

int gyr_design_discretize(const struct gyr_design_spec *spec, const struct gyr_gains *g,
			  double h, struct gyr_discrete *d, char *why, size_t why_len)
{
	struct gyr_mat a, b, c, ao, bo, ad, bd, am, bm;
	double wmax = 0.0, sigma = INFINITY;
	int rc;

	if (!spec || !g || !d)
		return fail(GYR_EINVAL, why, why_len, "null argument");
	if (!isfinite(h) || h <= 0.0)
		return fail(GYR_EINVAL, why, why_len, "period must be finite and > 0 (got %g s)", h);
	rc = check_spec(spec, why, why_len);
	if (rc != GYR_OK)
		return rc;

	/* Observer: xo' = (A - l c) xo + [l b] [gamma; I]. */
	gyr_design_model(&spec->model, &a, &b, &c);
	ao = a;
	ao.a[0][0] -= g->k1;
	ao.a[1][0] -= g->k2;
	ao.a[2][0] -= g->k3;
	gyr_mat_zero(&bo, 3, 2);
	bo.a[0][0] = g->k1;
	bo.a[1][0] = g->k2;
	bo.a[2][0] = g->k3;
	bo.a[1][1] = b.a[1][0];
	if (zoh(&ao, &bo, h, &ad, &bd) != GYR_OK || zoh(&a, &b, h, &am, &bm) != GYR_OK)
		return fail(GYR_EINVAL, why, why_len, "matrix exponential failed at h = %g s", h);
	d->h = h;
	d->p1 = g->p1;
	d->p2 = g->p2;
	for (unsigned i = 0; i < 3; i++) {
		for (unsigned j = 0; j < 3; j++) {
			d->ad[i][j] = ad.a[i][j];
			d->am[i][j] = am.a[i][j];
		}
		d->by[i] = bd.a[i][0];
		d->bi[i] = bd.a[i][1];
		d->bm[i] = bm.a[i][0];
	}
	for (unsigned k = 0; k < GYR_COAST_BITS; k++) {
		struct gyr_mat ak, bk;

		if (zoh(&a, &b, h * (double)(1ul << k), &ak, &bk) != GYR_OK)
			return fail(GYR_EINVAL, why, why_len, "matrix exponential failed at h = %g s", h);
		for (unsigned i = 0; i < 3; i++) {
			for (unsigned j = 0; j < 3; j++)
				d->am_pow[k][i][j] = ak.a[i][j];
			d->bm_pow[k][i] = bk.a[i][0];
		}
	}

	if (stride_gains(&a, &b, &c, g->observer_poles, h, d) != GYR_OK)
		return fail(GYR_EINVAL, why, why_len, "matrix exponential failed at h = %g s", h);

	/* The sampled-data loop: the model's motor [gamma, gamma'] under a held
	 * current, the discrete observer, I = p1 xo1 + p2 xo2. */
	rc = sampled_loop_poles(&spec->model, d, 0, d->cl_poles);
	if (rc == GYR_EINVAL)
		return fail(GYR_EINVAL, why, why_len, "matrix exponential failed at h = %g s", h);
	if (rc != GYR_OK)
		return fail(GYR_ENOCONV, why, why_len, "root finder did not converge");
	d->rho = radius(d->cl_poles, 5);

	for (unsigned i = 0; i < 3; i++) {
		wmax = fmax(wmax, cabs(g->observer_poles[i]));
		sigma = fmin(sigma, fabs(creal(g->observer_poles[i])));
	}
	for (unsigned i = 0; i < 2; i++) {
		wmax = fmax(wmax, cabs(g->control_poles[i]));
		sigma = fmin(sigma, fabs(creal(g->control_poles[i])));
	}
	d->wh = wmax * h;
	d->rho_limit = exp(-GYR_DESIGN_MIN_MARGIN * sigma * h);
	if (d->wh > GYR_DESIGN_MAX_WH)
		return fail(GYR_EPERIOD, why, why_len,
			    "period %g s too long for the poles: h*max|s| = %.3f > %.2f "
			    "(fastest pole %.1f rad/s needs h <= %.3g s)",
			    h, d->wh, GYR_DESIGN_MAX_WH, wmax, GYR_DESIGN_MAX_WH / wmax);
	if (!(d->rho <= d->rho_limit))
		return fail(GYR_EUNSTABLE, why, why_len,
			    "sampled loop at h = %g s lacks margin: max|z| = %.6f > %.6f "
			    "(= exp(-%.1f * %.1f rad/s * h))",
			    h, d->rho, d->rho_limit, GYR_DESIGN_MIN_MARGIN, sigma);
	return GYR_OK;
}

/* det(zI - a) and det(zI - a + b c) - det(zI - a) for an n-state SISO
 * system: its transfer function c (zI - a)^-1 b = num / den (n <= 3). */
static int siso_tf(const struct gyr_mat *a, const double *b, const double *c, unsigned n,
		   double *num, double *den)
{
	struct gyr_mat abc = *a;
	double p[GYR_MAT_MAX + 1];

	if (gyr_mat_charpoly(a, den) != GYR_OK)
		return GYR_EINVAL;
	for (unsigned i = 0; i < n; i++)
		for (unsigned j = 0; j < n; j++)
			abc.a[i][j] -= b[i] * c[j];
	if (gyr_mat_charpoly(&abc, p) != GYR_OK)
		return GYR_EINVAL;
	for (unsigned i = 0; i <= n; i++)
		num[i] = p[i] - den[i];
	return GYR_OK;
}

int gyr_design_delay_rho(const struct gyr_design_spec *spec, const struct gyr_discrete *d,
			 unsigned delay, double *rho)
{
	struct gyr_mat a, b, c, f, gp, mc;
	double ng[3], dg[3], nc[4], dc[4], pa[6], pb[6], cp[GYR_POLY_MAX_DEG + 1];
	double gpv[2], cpv[2] = { 1.0, 0.0 }, byv[3], pv[3];

	if (!spec || !d || !rho || delay > GYR_DESIGN_MAX_DELAY || !(d->h > 0.0))
		return GYR_EINVAL;
	/* G: the model's motor [gamma, gamma'] under a held current. */
	gyr_design_model(&spec->model, &a, &b, &c);
	if (motor_zoh(&a, &b, d->h, &f, &gp) != GYR_OK)
		return GYR_EINVAL;
	gpv[0] = gp.a[0][0];
	gpv[1] = gp.a[1][0];
	/* C: x' = (ad + bi p) x + by gamma, I = p x. */
	gyr_mat_zero(&mc, 3, 3);
	pv[0] = d->p1;
	pv[1] = d->p2;
	pv[2] = 0.0;
	for (unsigned i = 0; i < 3; i++) {
		byv[i] = d->by[i];
		for (unsigned j = 0; j < 3; j++)
			mc.a[i][j] = d->ad[i][j] + d->bi[i] * pv[j];
	}
	if (siso_tf(&f, gpv, cpv, 2, ng, dg) != GYR_OK ||
	    siso_tf(&mc, byv, pv, 3, nc, dc) != GYR_OK)
		return GYR_EINVAL;
	/* z^delay dg dc - ng nc */
	gyr_poly_mul(dg, 2, dc, 3, pa);
	gyr_poly_mul(ng, 2, nc, 3, pb);
	for (unsigned i = 0; i <= 5 + delay; i++)
		cp[i] = (i >= delay ? pa[i - delay] : 0.0) - (i <= 5 ? pb[i] : 0.0);
	return gyr_poly_spectral_radius(cp, 5 + delay, rho) == GYR_OK ? GYR_OK : GYR_ENOCONV;
}

/* x = (zI - a)^-1 b for an n x n real a (n <= 3) and complex z, by
 * Gaussian elimination with partial pivoting. */
static int csolve(const struct gyr_mat *a, unsigned n, double complex z, const double *b,
		  double complex *x)
{
	double complex m[3][4];

	for (unsigned i = 0; i < n; i++) {
		for (unsigned j = 0; j < n; j++)
			m[i][j] = (i == j ? z : 0.0) - a->a[i][j];
		m[i][n] = b[i];
	}
	for (unsigned c = 0; c < n; c++) {
		unsigned piv = c;
		for (unsigned r = c + 1; r < n; r++)
			if (cabs(m[r][c]) > cabs(m[piv][c]))
				piv = r;
		if (!(cabs(m[piv][c]) > 0.0))
			return GYR_ESINGULAR;
		for (unsigned j = 0; j <= n; j++) {
			double complex t = m[c][j];
			m[c][j] = m[piv][j];
			m[piv][j] = t;
		}
		for (unsigned r = c + 1; r < n; r++) {
			double complex f = m[r][c] / m[c][c];
			for (unsigned j = c; j <= n; j++)
				m[r][j] -= f * m[c][j];
		}
	}
	for (unsigned i = n; i-- > 0;) {
		double complex acc = m[i][n];
		for (unsigned j = i + 1; j < n; j++)
			acc -= m[i][j] * x[j];
		x[i] = acc / m[i][i];
	}
	return GYR_OK;
}

struct loop_fr {
	struct gyr_mat f, mc; /* motor ZOH, observer-controller closed on itself */
	double gp[2], by[3], p[3];
	double h;
};

/* L(e^{jwh}) = C G, or NAN on a singular point. */
static double complex loop_gain(const struct loop_fr *lf, double w)
{
	double complex z = cexp(CMPLX(0.0, w * lf->h)), xg[2], xc[3], c;

	if (csolve(&lf->f, 2, z, lf->gp, xg) != GYR_OK || csolve(&lf->mc, 3, z, lf->by, xc) != GYR_OK)
		return NAN;
	c = lf->p[0] * xc[0] + lf->p[1] * xc[1] + lf->p[2] * xc[2];
	return c * xg[0]; /* G's output is gamma, the first motor state */
}

int gyr_design_delay_margin(const struct gyr_design_spec *spec, const struct gyr_discrete *d,
			    struct gyr_delay_margin *m)
{
	enum { GRID = 20000 };
	struct gyr_mat a, b, c, gp;
	struct loop_fr lf;
	double w_lo = 1e-3, w_hi, prev_w = 0.0, prev_f = 0.0;

	if (!spec || !d || !m || !(d->h > 0.0) || !(d->rho < 1.0))
		return GYR_EINVAL;
	gyr_design_model(&spec->model, &a, &b, &c);
	if (motor_zoh(&a, &b, d->h, &lf.f, &gp) != GYR_OK)
		return GYR_EINVAL;
	lf.gp[0] = gp.a[0][0];
	lf.gp[1] = gp.a[1][0];
	lf.p[0] = d->p1;
	lf.p[1] = d->p2;
	lf.p[2] = 0.0;
	gyr_mat_zero(&lf.mc, 3, 3);
	for (unsigned i = 0; i < 3; i++) {
		lf.by[i] = d->by[i];
		for (unsigned j = 0; j < 3; j++)
			lf.mc.a[i][j] = d->ad[i][j] + d->bi[i] * lf.p[j];
	}
	lf.h = d->h;
	m->tau_periods = INFINITY;
	m->crossover_rad_s = NAN;
	w_hi = M_PI / d->h;
	/* crossovers |L| = 1 on a log grid up to Nyquist, each refined by
	 * bisection */
	for (unsigned k = 0; k <= GRID; k++) {
		double w = w_lo * pow(w_hi / w_lo, (double)k / GRID);
		double fk = cabs(loop_gain(&lf, w)) - 1.0;

		if (k > 0 && isfinite(fk) && isfinite(prev_f) && (fk > 0.0) != (prev_f > 0.0)) {
			double lo = prev_w, hi = w, flo = prev_f;
			for (int it = 0; it < 100; it++) {
				double mid = 0.5 * (lo + hi);
				double fm = cabs(loop_gain(&lf, mid)) - 1.0;
				if ((fm > 0.0) == (flo > 0.0)) {
					lo = mid;
					flo = fm;
				} else {
					hi = mid;
				}
			}
			double wc = 0.5 * (lo + hi);
			double ph = carg(loop_gain(&lf, wc));
			double tau = (ph >= 0.0 ? ph : ph + 2.0 * M_PI) / (wc * d->h);
			if (tau < m->tau_periods) {
				m->tau_periods = tau;
				m->crossover_rad_s = wc;
			}
		}
		prev_w = w;
		prev_f = fk;
	}
	m->tau_s = m->tau_periods * d->h;
	m->periods = isfinite(m->tau_periods)
			     ? (m->tau_periods > (double)INT_MAX ? INT_MAX
								  : (int)ceil(m->tau_periods) - 1)
			     : INT_MAX;
	return GYR_OK;
}
