/*
 * gyr_ident.c - output-error identification of one gyromotor from gamma and
 * the applied current (include/gyr_ident.h).
 */
#include "gyr_ident.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

#include "gyr_mat.h"

#define NP GYR_IDENT_NP
#define NLIN 4 /* chi/J, M/J, gamma(0), gamma'(0): the linear parameters */

/* The grid the start is chosen on: n/J and m/J over these factors of the
 * guess (log-spaced), each point with its best linear parameters. */
#define GRID_NJ 9
#define GRID_MJ 21
#define GRID_NJ_SPAN 2.5 /* n/J in [guess / 2.5, guess * 2.5] */
#define GRID_MJ_SPAN 2.0 /* m/J in [guess / 2, guess * 2] (wn +-41 %) */
#define LM_MAX_ITER 200u

static void flag_weak(struct gyr_ident_result *r);

static void say(char *why, size_t len, const char *msg)
{
	if (why && len)
		snprintf(why, len, "%s", msg);
}

/* The model's exact ZOH step over h at (n/J, m/J) = (a, b):
 *   x[k+1] = phi x[k] + gam u[k],  x = [gamma, gamma'], u = M/J - chi/J I. */
struct zoh {
	double phi[2][2], gam[2];
};

static int discretize(double a, double b, double h, struct zoh *z)
{
	struct gyr_mat m, e;

	if (gyr_mat_zero(&m, 3, 3) != 0)
		return -1;
	m.a[0][1] = h;
	m.a[1][0] = -b * h;
	m.a[1][1] = -a * h;
	m.a[1][2] = h;
	if (gyr_mat_expm(&m, &e) != 0)
		return -1;
	for (unsigned i = 0; i < 2; i++) {
		z->phi[i][0] = e.a[i][0];
		z->phi[i][1] = e.a[i][1];
		z->gam[i] = e.a[i][2];
	}
	return 0;
}

static void advance(const struct zoh *z, double x[2], double u)
{
	double x0 = z->phi[0][0] * x[0] + z->phi[0][1] * x[1] + z->gam[0] * u;
	double x1 = z->phi[1][0] * x[0] + z->phi[1][1] * x[1] + z->gam[1] * u;

	x[0] = x0;
	x[1] = x1;
}

/* One pass over the data at p: the normal equations of the linearised
 * problem (A = J'J, g = J'r, J the model output's Jacobian, r = y - yhat),
 * the squared residual and the samples used.  The linear parameters'
 * columns are the responses of the model to each of them (exact); n/J and
 * m/J by central differences. */
struct pass {
	double A[NP][NP], g[NP], ssr, yy;
	size_t used;
};

static int run_pass(const struct gyr_ident_data *d, const double p[NP], struct pass *o)
{
	double da = 1e-5 * (fabs(p[GYR_IDENT_NJ]) + sqrt(fabs(p[GYR_IDENT_MJ])));
	double db = 1e-5 * fabs(p[GYR_IDENT_MJ]);
	struct zoh z0, zp[4];
	double xg0[2] = { 1.0, 0.0 }, xgd0[2] = { 0.0, 1.0 }, xmu[2] = { 0.0, 0.0 },
	       xka[2] = { 0.0, 0.0 }, xp[4][2];
	double mu = p[GYR_IDENT_LOADJ], ka = p[GYR_IDENT_CHIJ];

	memset(o, 0, sizeof *o);
	if (discretize(p[GYR_IDENT_NJ], p[GYR_IDENT_MJ], d->h, &z0) != 0 ||
	    discretize(p[GYR_IDENT_NJ] + da, p[GYR_IDENT_MJ], d->h, &zp[0]) != 0 ||
	    discretize(p[GYR_IDENT_NJ] - da, p[GYR_IDENT_MJ], d->h, &zp[1]) != 0 ||
	    discretize(p[GYR_IDENT_NJ], p[GYR_IDENT_MJ] + db, d->h, &zp[2]) != 0 ||
	    discretize(p[GYR_IDENT_NJ], p[GYR_IDENT_MJ] - db, d->h, &zp[3]) != 0)
		return -1;
	for (unsigned q = 0; q < 4; q++) {
		xp[q][0] = p[GYR_IDENT_G0];
		xp[q][1] = p[GYR_IDENT_GD0];
	}
	for (size_t k = 0; k < d->n; k++) {
		double y = d->gamma[k], I = d->current[k];

		if (isfinite(y)) {
			double jr[NP], yhat, r;

			yhat = p[GYR_IDENT_G0] * xg0[0] + p[GYR_IDENT_GD0] * xgd0[0] + mu * xmu[0] +
			       ka * xka[0];
			r = y - yhat;
			jr[GYR_IDENT_NJ] = (xp[0][0] - xp[1][0]) / (2.0 * da);
			jr[GYR_IDENT_MJ] = (xp[2][0] - xp[3][0]) / (2.0 * db);
			jr[GYR_IDENT_CHIJ] = xka[0];
			jr[GYR_IDENT_LOADJ] = xmu[0];
			jr[GYR_IDENT_G0] = xg0[0];
			jr[GYR_IDENT_GD0] = xgd0[0];
			for (unsigned i = 0; i < NP; i++) {
				o->g[i] += jr[i] * r;
				for (unsigned j = 0; j <= i; j++)
					o->A[i][j] += jr[i] * jr[j];
			}
			o->ssr += r * r;
			o->yy += y * y;
			o->used++;
		}
		advance(&z0, xg0, 0.0);
		advance(&z0, xgd0, 0.0);
		advance(&z0, xmu, 1.0);
		advance(&z0, xka, -I);
		for (unsigned q = 0; q < 4; q++)
			advance(&zp[q], xp[q], mu - ka * I);
	}
	for (unsigned i = 0; i < NP; i++)
		for (unsigned j = i + 1; j < NP; j++)
			o->A[i][j] = o->A[j][i];
	return isfinite(o->ssr) ? 0 : -1;
}

/* Solve (A + lambda diag A) x = g over the parameters idx[0..n-1], with the
 * columns scaled to unit diagonal.  0, or -1 when singular. */
static int solve_scaled(const struct pass *o, const double g[NP], const unsigned *idx,
			unsigned n, double lambda, double x[NP])
{
	const double(*A)[NP] = o->A;
	struct gyr_mat m, b, s;
	double sc[NP];

	if (gyr_mat_zero(&m, n, n) != 0 || gyr_mat_zero(&b, n, 1) != 0)
		return -1;
	for (unsigned i = 0; i < n; i++) {
		double a = A[idx[i]][idx[i]];

		if (!(a > 0.0) || !isfinite(a))
			return -1;
		sc[i] = 1.0 / sqrt(a);
	}
	for (unsigned i = 0; i < n; i++) {
		for (unsigned j = 0; j < n; j++)
			m.a[i][j] = A[idx[i]][idx[j]] * sc[i] * sc[j];
		m.a[i][i] += lambda;
		b.a[i][0] = g[idx[i]] * sc[i];
	}
	if (gyr_mat_solve(&m, &b, &s) != 0)
		return -1;
	for (unsigned i = 0; i < n; i++)
		x[idx[i]] = s.a[i][0] * sc[i];
	return 0;
}

/* The best linear parameters at p's (n/J, m/J), into p; *ssr the residual
 * they leave.  0 or -1. */
static int project(const struct gyr_ident_data *d, double p[NP], double *ssr)
{
	static const unsigned lin[NLIN] = { GYR_IDENT_CHIJ, GYR_IDENT_LOADJ, GYR_IDENT_G0,
					    GYR_IDENT_GD0 };
	struct pass o;
	double x[NP] = { 0 };

	for (unsigned i = 0; i < NLIN; i++)
		p[lin[i]] = 0.0;
	/* at zero linear parameters the model output is 0 and r = y */
	if (run_pass(d, p, &o) != 0 || solve_scaled(&o, o.g, lin, NLIN, 0.0, x) != 0)
		return -1;
	*ssr = o.yy;
	for (unsigned i = 0; i < NLIN; i++) {
		p[lin[i]] = x[lin[i]];
		*ssr -= x[lin[i]] * o.g[lin[i]];
	}
	return 0;
}

static bool physical(const double p[NP])
{
	for (unsigned i = 0; i < NP; i++)
		if (!isfinite(p[i]))
			return false;
	return p[GYR_IDENT_MJ] > 0.0 && p[GYR_IDENT_NJ] > -sqrt(p[GYR_IDENT_MJ]);
}

int gyr_ident_fit(const struct gyr_ident_data *d, const struct gyr_motor_params *guess,
		  struct gyr_ident_result *r, char *why, size_t why_len)
{
	static const unsigned all[NP] = { 0, 1, 2, 3, 4, 5 };
	struct gyr_motor_params paper = { GYR_MOTOR_PAPER_J, GYR_MOTOR_PAPER_N, GYR_MOTOR_PAPER_M,
					  GYR_MOTOR_PAPER_CHI };
	struct gyr_ident_result res;
	struct pass o, on;
	double p[NP] = { 0 }, best[NP] = { 0 }, best_ssr = INFINITY, a0, b0, lambda = 1e-3;
	size_t valid = 0;
	unsigned it;

	if (!d || !r || !d->gamma || !d->current || !(d->h > 0.0) || !isfinite(d->h)) {
		say(why, why_len, "no data, or the period is not > 0");
		return GYR_IDENT_EINVAL;
	}
	for (size_t k = 0; k < d->n; k++) {
		if (!isfinite(d->current[k])) {
			say(why, why_len, "a current that is not finite");
			return GYR_IDENT_EINVAL;
		}
		valid += isfinite(d->gamma[k]) ? 1u : 0u;
	}
	if (valid < GYR_IDENT_MIN_SAMPLES) {
		say(why, why_len, "too few samples of gamma to fit");
		return GYR_IDENT_EINVAL;
	}
	if (!guess)
		guess = &paper;
	if (!(guess->J > 0.0) || !(guess->m > 0.0) || !(guess->n >= 0.0) ||
	    !isfinite(guess->J) || !isfinite(guess->m) || !isfinite(guess->n)) {
		say(why, why_len, "the starting model is not physical");
		return GYR_IDENT_EINVAL;
	}
	a0 = fmax(guess->n / guess->J, 1e-3 * sqrt(guess->m / guess->J));
	b0 = guess->m / guess->J;
	/* the start: the grid point with the least projected residual */
	for (unsigned i = 0; i < GRID_NJ; i++)
		for (unsigned j = 0; j < GRID_MJ; j++) {
			double ssr;

			p[GYR_IDENT_NJ] = a0 * pow(GRID_NJ_SPAN, 2.0 * i / (GRID_NJ - 1.0) - 1.0);
			p[GYR_IDENT_MJ] = b0 * pow(GRID_MJ_SPAN, 2.0 * j / (GRID_MJ - 1.0) - 1.0);
			if (project(d, p, &ssr) == 0 && ssr < best_ssr) {
				best_ssr = ssr;
				memcpy(best, p, sizeof best);
			}
		}
	if (!isfinite(best_ssr)) {
		say(why, why_len, "the data determine no fit (gamma and the current show no "
				  "response)");
		return GYR_IDENT_ESINGULAR;
	}
	memcpy(p, best, sizeof p);
	if (run_pass(d, p, &o) != 0) {
		say(why, why_len, "the model cannot be simulated at the start");
		return GYR_IDENT_ENOCONV;
	}
	/* Levenberg-Marquardt */
	for (it = 0; it < LM_MAX_ITER; it++) {
		double x[NP], pn[NP];
		bool ok;

		if (solve_scaled(&o, o.g, all, NP, lambda, x) != 0) {
			say(why, why_len, "the data do not determine all parameters (no "
					  "excitation)");
			return GYR_IDENT_ESINGULAR;
		}
		for (unsigned i = 0; i < NP; i++)
			pn[i] = p[i] + x[i];
		ok = physical(pn) && run_pass(d, pn, &on) == 0 && on.ssr <= o.ssr;
		if (ok) {
			double gain = o.ssr - on.ssr;

			memcpy(p, pn, sizeof p);
			o = on;
			lambda = fmax(lambda * 0.1, 1e-15);
			if (gain <= 1e-13 * o.ssr || o.ssr <= 1e-28 * o.yy)
				break;
		} else {
			lambda *= 10.0;
			if (lambda > 1e10)
				break; /* no step lowers the residual: at the minimum */
		}
	}
	if (it == LM_MAX_ITER) {
		say(why, why_len, "the fit did not converge");
		return GYR_IDENT_ENOCONV;
	}
	memset(&res, 0, sizeof res);
	memcpy(res.p, p, sizeof p);
	res.used = o.used;
	res.iterations = it + 1u;
	res.rms_residual = sqrt(fmax(o.ssr, 0.0) / (double)o.used);
	{
		double s2 = fmax(o.ssr, 0.0) / (double)(o.used - NP);

		for (unsigned i = 0; i < NP; i++) {
			double e[NP] = { 0 }, col[NP];

			e[i] = 1.0;
			if (solve_scaled(&o, e, all, NP, 0.0, col) != 0) {
				say(why, why_len, "the data do not determine all parameters (no "
						  "excitation)");
				return GYR_IDENT_ESINGULAR;
			}
			res.ci95[i] = 1.96 * sqrt(fmax(col[i], 0.0) * s2);
		}
	}
	flag_weak(&res);
	*r = res;
	return GYR_IDENT_OK;
}

static void flag_weak(struct gyr_ident_result *r)
{
	r->weak = false;
	for (unsigned i = 0; i < 4; i++) {
		double scale = i == GYR_IDENT_LOADJ
				       ? fmax(fabs(r->p[i]), 1e-4 * r->p[GYR_IDENT_MJ])
				       : fabs(r->p[i]);

		r->weak_p[i] = !(r->ci95[i] <= GYR_IDENT_WEAK_REL * scale);
		r->weak = r->weak || r->weak_p[i];
	}
	r->wn = sqrt(r->p[GYR_IDENT_MJ]);
	r->zeta = r->p[GYR_IDENT_NJ] / (2.0 * r->wn);
}

int gyr_ident_combine(const struct gyr_ident_result *r, unsigned n, struct gyr_ident_result *out)
{
	struct gyr_ident_result c;
	double ss = 0.0;

	if (!r || !out || n == 0)
		return -1;
	c = r[0];
	c.used = 0;
	c.iterations = 0;
	for (unsigned i = 0; i < 4; i++) {
		double sw = 0.0, swp = 0.0;

		for (unsigned k = 0; k < n; k++) {
			double w;

			if (!(r[k].ci95[i] > 0.0) || !isfinite(r[k].ci95[i]))
				return -1;
			w = (1.96 / r[k].ci95[i]) * (1.96 / r[k].ci95[i]);
			sw += w;
			swp += w * r[k].p[i];
		}
		c.p[i] = swp / sw;
		c.ci95[i] = 1.96 / sqrt(sw);
	}
	for (unsigned k = 0; k < n; k++) {
		c.used += r[k].used;
		c.iterations += r[k].iterations;
		ss += r[k].rms_residual * r[k].rms_residual * (double)r[k].used;
	}
	c.rms_residual = c.used ? sqrt(ss / (double)c.used) : 0.0;
	flag_weak(&c);
	*out = c;
	return 0;
}

int gyr_ident_motor(const struct gyr_ident_result *r, double J, struct gyr_motor_params *out)
{
	struct gyr_motor_params m;

	if (!r || !out || !(J > 0.0) || !isfinite(J))
		return -1;
	m.J = J;
	m.n = r->p[GYR_IDENT_NJ] * J;
	m.m = r->p[GYR_IDENT_MJ] * J;
	m.chi = r->p[GYR_IDENT_CHIJ] * J;
	if (!(m.n >= 0.0) || !(m.m > 0.0) || !(fabs(m.chi) > 0.0) || !isfinite(m.n) ||
	    !isfinite(m.m) || !isfinite(m.chi))
		return -1;
	*out = m;
	return 0;
}
