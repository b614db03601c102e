/* gyr_mat.c - small dense matrices (see gyr_mat.h). */
#include "gyr_mat.h"
#include "gyr_poly.h"

#include <math.h>

static int size_ok(unsigned rows, unsigned cols)
{
	return rows >= 1 && cols >= 1 && rows <= GYR_MAT_MAX && cols <= GYR_MAT_MAX;
}

int gyr_mat_zero(struct gyr_mat *m, unsigned rows, unsigned cols)
{
	if (!m || !size_ok(rows, cols))
		return GYR_EINVAL;
	m->rows = rows;
	m->cols = cols;
	for (unsigned i = 0; i < GYR_MAT_MAX; i++)
		for (unsigned j = 0; j < GYR_MAT_MAX; j++)
			m->a[i][j] = 0.0;
	return GYR_OK;
}

int gyr_mat_identity(struct gyr_mat *m, unsigned n)
{
	int rc = gyr_mat_zero(m, n, n);

	if (rc == GYR_OK)
		for (unsigned i = 0; i < n; i++)
			m->a[i][i] = 1.0;
	return rc;
}

int gyr_mat_mul(const struct gyr_mat *a, const struct gyr_mat *b, struct gyr_mat *r)
{
	if (!a || !b || !r || a == r || b == r || a->cols != b->rows ||
	    gyr_mat_zero(r, a->rows, b->cols) != GYR_OK)
		return GYR_EINVAL;
	for (unsigned i = 0; i < a->rows; i++)
		for (unsigned k = 0; k < a->cols; k++)
			for (unsigned j = 0; j < b->cols; j++)
				r->a[i][j] += a->a[i][k] * b->a[k][j];
	return GYR_OK;
}

double gyr_mat_norm_inf(const struct gyr_mat *a)
{
	double n = 0.0;

	for (unsigned i = 0; i < a->rows; i++) {
		double s = 0.0;
		for (unsigned j = 0; j < a->cols; j++)
			s += fabs(a->a[i][j]);
		n = fmax(n, s);
	}
	return n;
}

int gyr_mat_solve(const struct gyr_mat *a, const struct gyr_mat *b, struct gyr_mat *x)
{
	struct gyr_mat m;
	unsigned n;
	double scale;

	if (!a || !b || !x || a->rows != a->cols || b->rows != a->rows)
		return GYR_EINVAL;
	m = *a;
	n = a->rows;
	*x = *b;
	scale = 0.0;
	for (unsigned i = 0; i < n; i++)
		for (unsigned j = 0; j < n; j++)
			scale = fmax(scale, fabs(m.a[i][j]));
	if (!(scale > 0.0) || !isfinite(scale))
		return GYR_ESINGULAR;
	for (unsigned col = 0; col < n; col++) {
		unsigned piv = col;
		for (unsigned i = col + 1; i < n; i++)
			if (fabs(m.a[i][col]) > fabs(m.a[piv][col]))
				piv = i;
		if (fabs(m.a[piv][col]) < 1e-13 * scale)
			return GYR_ESINGULAR;
		if (piv != col) {
			for (unsigned j = 0; j < n; j++) {
				double t = m.a[col][j];
				m.a[col][j] = m.a[piv][j];
				m.a[piv][j] = t;
			}
			for (unsigned j = 0; j < x->cols; j++) {
				double t = x->a[col][j];
				x->a[col][j] = x->a[piv][j];
				x->a[piv][j] = t;
			}
		}
		for (unsigned i = col + 1; i < n; i++) {
			double f = m.a[i][col] / m.a[col][col];
			for (unsigned j = col; j < n; j++)
				m.a[i][j] -= f * m.a[col][j];
			for (unsigned j = 0; j < x->cols; j++)
				x->a[i][j] -= f * x->a[col][j];
		}
	}
	for (unsigned i = n; i-- > 0;) {
		for (unsigned j = 0; j < x->cols; j++) {
			double s = x->a[i][j];
			for (unsigned k = i + 1; k < n; k++)
				s -= m.a[i][k] * x->a[k][j];
			x->a[i][j] = s / m.a[i][i];
		}
	}
	return GYR_OK;
}

int gyr_mat_expm(const struct gyr_mat *a, struct gyr_mat *e)
{
	struct gyr_mat s, term, next;
	unsigned n, squarings = 0;
	double norm;

	if (!a || !e || a->rows != a->cols || !size_ok(a->rows, a->cols))
		return GYR_EINVAL;
	n = a->rows;
	norm = gyr_mat_norm_inf(a);
	if (!isfinite(norm))
		return GYR_EINVAL;
	s = *a;
	while (norm > 0.5 && squarings < 64) {
		norm *= 0.5;
		squarings++;
	}
	for (unsigned i = 0; i < n; i++)
		for (unsigned j = 0; j < n; j++)
			s.a[i][j] = ldexp(a->a[i][j], -(int)squarings);
	gyr_mat_identity(e, n);
	gyr_mat_identity(&term, n);
	for (unsigned k = 1; k <= 20; k++) {
		gyr_mat_mul(&term, &s, &next);
		for (unsigned i = 0; i < n; i++)
			for (unsigned j = 0; j < n; j++) {
				term.a[i][j] = next.a[i][j] / (double)k;
				e->a[i][j] += term.a[i][j];
			}
	}
	for (unsigned q = 0; q < squarings; q++) {
		gyr_mat_mul(e, e, &next);
		*e = next;
	}
	return GYR_OK;
}

int gyr_mat_charpoly(const struct gyr_mat *a, double *c)
{
	struct gyr_mat m, am;
	unsigned n;

	if (!a || !c || a->rows != a->cols)
		return GYR_EINVAL;
	n = a->rows;
	/* M_0 = 0, c_n = 1; M_k = A M_{k-1} + c_{n-k+1} I, c_{n-k} = -tr(A M_k)/k. */
	gyr_mat_zero(&m, n, n);
	c[n] = 1.0;
	for (unsigned k = 1; k <= n; k++) {
		double tr = 0.0;
		for (unsigned i = 0; i < n; i++)
			m.a[i][i] += c[n - k + 1];
		gyr_mat_mul(a, &m, &am);
		for (unsigned i = 0; i < n; i++)
			tr += am.a[i][i];
		c[n - k] = -tr / (double)k;
		m = am;
	}
	return GYR_OK;
}
