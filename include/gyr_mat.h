/*
 * gyr_mat.h - small dense real matrices for the design code: products,
 * solves, the matrix exponential and the characteristic polynomial.
 *
 * Pure: no I/O, no allocation; every matrix is a fixed-size value type of at
 * most GYR_MAT_MAX x GYR_MAT_MAX, row-major.  These run at design time (once
 * at start-up or on a reload), never in the cycle.
 */
#ifndef GYR_MAT_H
#define GYR_MAT_H

#define GYR_MAT_MAX 8

struct gyr_mat {
	unsigned rows, cols;
	double a[GYR_MAT_MAX][GYR_MAT_MAX];
};

/* rows x cols zero matrix / identity (n x n).  Sizes are clamped to GYR_MAT_MAX
 * by the caller's contract: the functions return GYR_EINVAL on bad sizes. */
int gyr_mat_zero(struct gyr_mat *m, unsigned rows, unsigned cols);
int gyr_mat_identity(struct gyr_mat *m, unsigned n);

/* r = a * b (r may alias neither). */
int gyr_mat_mul(const struct gyr_mat *a, const struct gyr_mat *b, struct gyr_mat *r);

/* Solve a x = b for x (b and x: a.rows x k) by Gaussian elimination with
 * partial pivoting.  GYR_ESINGULAR when a pivot is below 1e-13 * max|a|. */
int gyr_mat_solve(const struct gyr_mat *a, const struct gyr_mat *b, struct gyr_mat *x);

/* e = exp(a) by scaling and squaring of a 20-term Taylor series (the scaled
 * matrix has a norm <= 1/2, where the truncation error is below 1e-25
 * relative); a is square. */
int gyr_mat_expm(const struct gyr_mat *a, struct gyr_mat *e);

/* Characteristic polynomial det(sI - a) into c[0..n] (c[n] = 1) by the
 * Faddeev-LeVerrier recursion. */
int gyr_mat_charpoly(const struct gyr_mat *a, double *c);

/* Max absolute row sum. */
double gyr_mat_norm_inf(const struct gyr_mat *a);

#endif
