/* gyr_observer.c - the discrete observer/control step (see gyr_observer.h). */
#include "gyr_observer.h"

#include <limits.h>
#include <math.h>

void gyr_observer_init(struct gyr_observer *obs, const struct gyr_discrete *d, double i_limit)
{
	obs->d = *d;
	obs->i_limit = (i_limit > 0.0) ? i_limit : (double)INFINITY;
	obs->inhibit = false;
	obs->excite = 0.0;
	gyr_observer_reset(obs);
}

void gyr_observer_set_design(struct gyr_observer *obs, const struct gyr_discrete *d)
{
	obs->d = *d;
}

void gyr_observer_reset(struct gyr_observer *obs)
{
	obs->x[0] = obs->x[1] = obs->x[2] = 0.0;
	obs->innovation = 0.0;
	obs->last_ok = false;
}

static double command(const struct gyr_observer *obs, struct gyr_observer_out *out)
{
	double i = obs->d.p1 * obs->x[0] + obs->d.p2 * obs->x[1] + obs->excite;

	out->saturated = !(fabs(i) <= obs->i_limit);
	if (out->saturated)
		i = isnan(i) ? 0.0 : copysign(obs->i_limit, i);
	if (obs->inhibit) {
		i = 0.0;
		out->saturated = false;
	}
	out->current = i;
	out->x[0] = obs->x[0];
	out->x[1] = obs->x[1];
	out->x[2] = obs->x[2];
	return i;
}

static void advance(struct gyr_observer *obs, double (*a)[3], const double *bu, double u,
		    const double *by, double y)
{
	double n[3];

	for (unsigned r = 0; r < 3; r++)
		n[r] = a[r][0] * obs->x[0] + a[r][1] * obs->x[1] + a[r][2] * obs->x[2] +
		       bu[r] * u + (by ? by[r] * y : 0.0);
	obs->x[0] = n[0];
	obs->x[1] = n[1];
	obs->x[2] = n[2];
}

static void coast(struct gyr_observer *obs, unsigned long n, double i_held)
{
	const unsigned long max = (1ul << GYR_COAST_BITS) - 1u;

	if (n > max)
		n = max;
	for (unsigned k = 0; n != 0; k++, n >>= 1)
		if (n & 1u)
			advance(obs, obs->d.am_pow[k], obs->d.bm_pow[k], i_held, 0, 0.0);
}

void gyr_observer_coast(struct gyr_observer *obs, unsigned long n, double i_held)
{
	coast(obs, n, i_held);
	obs->last_ok = false;
}

void gyr_observer_catch_up(struct gyr_observer *obs, unsigned long n, double i_held)
{
	unsigned long k, m;
	double e;

	if (n == 0)
		return;
	k = n < ULONG_MAX ? n + 1u : n; /* the stride since the last step */
	m = k < GYR_DESIGN_MAX_STRIDE ? k : GYR_DESIGN_MAX_STRIDE;
	if (!obs->last_ok || isnan(obs->d.lk[m][0])) {
		gyr_observer_coast(obs, n, i_held);
		return;
	}
	/* from the last step: m periods and its sample, then the rest */
	e = obs->last_gamma - obs->last_x[0];
	for (unsigned r = 0; r < 3; r++)
		obs->x[r] = obs->last_x[r];
	coast(obs, m, i_held);
	for (unsigned r = 0; r < 3; r++)
		obs->x[r] += obs->d.lk[m][r] * e;
	coast(obs, k - m, i_held);
	obs->last_ok = false;
}

double gyr_observer_step(struct gyr_observer *obs, double gamma, struct gyr_observer_out *out)
{
	double i = command(obs, out);

	obs->innovation = gamma - obs->x[0];
	out->innovation = obs->innovation;
	obs->last_ok = true;
	obs->last_gamma = gamma;
	for (unsigned r = 0; r < 3; r++)
		obs->last_x[r] = obs->x[r];
	advance(obs, obs->d.ad, obs->d.bi, i, obs->d.by, gamma);
	return i;
}

double gyr_observer_predict(struct gyr_observer *obs, struct gyr_observer_out *out)
{
	double i = command(obs, out);

	obs->innovation = 0.0;
	out->innovation = 0.0;
	obs->last_ok = false;
	advance(obs, obs->d.am, obs->d.bm, i, 0, 0.0);
	return i;
}
