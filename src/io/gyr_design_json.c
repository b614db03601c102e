/* gyr_design_json.c - a channel's design as JSON (see gyr_design_json.h). */
#include "gyr_design_json.h"

#include <complex.h>
#include <math.h>

static void poles(struct gyr_json *j, const char *name, const double complex *p, unsigned n)
{
	gyr_json_arr(j, name);
	for (unsigned i = 0; i < n; i++) {
		gyr_json_arr(j, NULL);
		gyr_json_num(j, NULL, creal(p[i]));
		gyr_json_num(j, NULL, cimag(p[i]));
		gyr_json_end(j);
	}
	gyr_json_end(j);
}

void gyr_design_json(struct gyr_json *j, const struct gyr_gains *g, double rate_hz,
		     const struct gyr_discrete *d, const struct gyr_delay_margin *dm)
{
	gyr_json_num(j, "k1", g->k1);
	gyr_json_num(j, "k2", g->k2);
	gyr_json_num(j, "k3", g->k3);
	gyr_json_num(j, "p1", g->p1);
	gyr_json_num(j, "p2", g->p2);
	poles(j, "observer_poles", g->observer_poles, 3);
	poles(j, "control_poles", g->control_poles, 2);
	if (d) {
		gyr_json_num(j, "rate_hz", rate_hz);
		gyr_json_num(j, "discrete_rho", d->rho);
		gyr_json_num(j, "discrete_rho_limit", d->rho_limit);
		gyr_json_num(j, "wh", d->wh);
		gyr_json_num(j, "wh_limit", GYR_DESIGN_MAX_WH);
		poles(j, "discrete_poles", d->cl_poles, 5);
	}
	if (dm && isfinite(dm->tau_periods)) {
		gyr_json_i64(j, "delay_margin_periods", dm->periods);
		gyr_json_num(j, "delay_critical_periods", dm->tau_periods);
		gyr_json_num(j, "delay_critical_s", dm->tau_s);
		gyr_json_num(j, "delay_crossover_rad_s", dm->crossover_rad_s);
	}
}
