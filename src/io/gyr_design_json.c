/* gyr_design_json.c - a channel's design as JSON (see gyr_design_json.h). */
#include "gyr_design_json.h"

#include <complex.h>
#include <math.h>

static void poles(FILE *f, const char *name, const double complex *p, unsigned n)
{
	fprintf(f, "\"%s\":[", name);
	for (unsigned i = 0; i < n; i++)
		fprintf(f, "%s[%.10g,%.10g]", i ? "," : "", creal(p[i]), cimag(p[i]));
	fprintf(f, "]");
}

void gyr_design_json(FILE *f, const struct gyr_gains *g, double rate_hz,
		     const struct gyr_discrete *d, const struct gyr_delay_margin *dm)
{
	fprintf(f, "\"k1\":%.10g,\"k2\":%.10g,\"k3\":%.10g,\"p1\":%.10g,\"p2\":%.10g,", g->k1,
		g->k2, g->k3, g->p1, g->p2);
	poles(f, "observer_poles", g->observer_poles, 3);
	fprintf(f, ",");
	poles(f, "control_poles", g->control_poles, 2);
	if (d) {
		fprintf(f,
			",\"rate_hz\":%.10g,\"discrete_rho\":%.10g,\"discrete_rho_limit\":%.10g,"
			"\"wh\":%.10g,\"wh_limit\":%.10g,",
			rate_hz, d->rho, d->rho_limit, d->wh, GYR_DESIGN_MAX_WH);
		poles(f, "discrete_poles", d->cl_poles, 5);
	}
	if (dm && isfinite(dm->tau_periods))
		fprintf(f,
			",\"delay_margin_periods\":%d,\"delay_critical_periods\":%.10g,"
			"\"delay_critical_s\":%.10g,\"delay_crossover_rad_s\":%.10g",
			dm->periods, dm->tau_periods, dm->tau_s, dm->crossover_rad_s);
}
