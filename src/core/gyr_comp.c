/* gyr_comp.c - rate compensation across the block (see gyr_comp.h). */
#include "gyr_comp.h"

#include <math.h>

#include "gyr_plant.h"

void gyr_comp_config_default(struct gyr_comp_config *cfg)
{
	struct gyr_plant_params p;

	gyr_plant_params_default(&p);
	cfg->mode = GYR_COMP_NONE;
	for (unsigned j = 0; j < 3; j++) {
		const struct gyr_plant_gyro *g = &p.gyro[j];

		cfg->gyro[j].H = g->H;
		cfg->gyro[j].H_nom = g->H_nom;
		cfg->gyro[j].k_d = g->k_d;
		cfg->gyro[j].J_S = g->J_S;
		cfg->gyro[j].J_O = g->J_O;
		cfg->gyro[j].theta_O = g->theta_O;
		cfg->gyro[j].theta_R = g->theta_R;
		cfg->friction_x3[j] = 0.0;
	}
	cfg->friction_mode = GYR_COMP_FRICTION_CONFIG;
	cfg->settle_ticks = 200;
	cfg->window_ticks = 300;
	cfg->icorr_max_A = GYR_COMP_ICORR_MAX_A;
	cfg->dt_s = 1e-3;
	cfg->track_tau_s = 0.0;
	cfg->use_sf = cfg->use_cross = cfg->use_out = cfg->use_spin = true;
}

static bool pos(double x)
{
	return x > 0.0 && isfinite(x);
}

static bool nonneg(double x)
{
	return x >= 0.0 && isfinite(x);
}

static bool angle(double x)
{
	return fabs(x) <= GYR_PLANT_THETA_MAX;
}

int gyr_comp_config_validate(const struct gyr_comp_config *cfg)
{
	double th = 1.0;

	if (!cfg)
		return GYR_COMP_EINVAL;
	switch (cfg->mode) {
	case GYR_COMP_NONE:
	case GYR_COMP_ALGORITHMIC:
	case GYR_COMP_CIRCUIT:
		break;
	default:
		return GYR_COMP_EINVAL;
	}
	switch (cfg->friction_mode) {
	case GYR_COMP_FRICTION_CONFIG:
		break;
	case GYR_COMP_FRICTION_STARTUP:
		if (cfg->window_ticks < 1)
			return GYR_COMP_EINVAL;
		break;
	default:
		return GYR_COMP_EINVAL;
	}
	if (!pos(cfg->icorr_max_A) || !nonneg(cfg->track_tau_s))
		return GYR_COMP_EINVAL;
	if (cfg->track_tau_s > 0.0 && !(pos(cfg->dt_s) && cfg->track_tau_s >= 2.0 * cfg->dt_s))
		return GYR_COMP_EINVAL;
	for (unsigned j = 0; j < 3; j++) {
		const struct gyr_comp_gyro *g = &cfg->gyro[j];

		if (!pos(g->H) || !pos(g->H_nom) || !pos(g->k_d) || !nonneg(g->J_S) ||
		    !nonneg(g->J_O) || !angle(g->theta_O) || !angle(g->theta_R) ||
		    !isfinite(cfg->friction_x3[j]))
			return GYR_COMP_EINVAL;
		th *= g->theta_O;
	}
	/* |theta| <= 0.1 already bounds th by 1e-3; kept as the stated rule. */
	if (!(1.0 - th > 0.5))
		return GYR_COMP_EINVAL;
	return GYR_COMP_OK;
}

void gyr_comp_init(struct gyr_comp *c, const struct gyr_comp_config *cfg)
{
	c->cfg = *cfg;
	c->ticks = 0;
	c->n_sum = 0;
	c->icorr_clamped = 0;
	for (unsigned j = 0; j < 3; j++) {
		c->sum[j] = 0.0;
		c->friction[j] = cfg->friction_x3[j];
	}
	c->friction_ready = cfg->friction_mode == GYR_COMP_FRICTION_CONFIG;
	c->tracking = false;
}

void gyr_comp_invert(const struct gyr_comp_config *cfg, const double i_total_A[3],
		     const double gammadot[3], const double accel[3], double w[3])
{
	double r[3], th[3], den;

	for (unsigned j = 0; j < 3; j++) {
		const struct gyr_comp_gyro *g = &cfg->gyro[j];
		double s = g->H + g->J_S * gammadot[j];
		double a_o = accel[(j + 1) % 3], a_s = accel[(j + 2) % 3];

		r[j] = (g->k_d * i_total_A[j] - g->J_O * a_o - g->J_S * g->theta_R * a_s) / s;
		th[j] = g->theta_O;
	}
	/* w_j = R_j + th_j w_(j+2)%3, three times around the cycle. */
	den = 1.0 - th[0] * th[1] * th[2];
	for (unsigned j = 0; j < 3; j++) {
		unsigned s = (j + 2) % 3, ss = (j + 1) % 3;

		w[j] = (r[j] + th[j] * r[s] + th[j] * th[s] * r[ss]) / den;
	}
}

void gyr_comp_terms(const struct gyr_comp_config *cfg, const double w[3],
		    const double gammadot[3], const double accel[3], struct gyr_comp_out *out)
{
	for (unsigned j = 0; j < 3; j++) {
		const struct gyr_comp_gyro *g = &cfg->gyro[j];
		double s = g->H + g->J_S * gammadot[j];
		double a_o = accel[(j + 1) % 3], a_s = accel[(j + 2) % 3];

		out->e_sf[j] = g->J_S * gammadot[j] * w[j] / g->H_nom;
		out->e_cross[j] = -s * w[(j + 2) % 3] * g->theta_O / g->H_nom;
		out->e_out[j] = g->J_O * a_o / g->H_nom;
		out->e_spin[j] = g->J_S * g->theta_R * a_s / g->H_nom;
		out->e_h[j] = (g->H - g->H_nom) * w[j] / g->H_nom;
	}
}

static void friction_window(struct gyr_comp *c, const struct gyr_comp_in *in)
{
	const struct gyr_comp_config *cfg = &c->cfg;

	if (c->friction_ready || c->ticks < cfg->settle_ticks)
		return;
	if (!(in->valid[0] && in->valid[1] && in->valid[2]))
		return;
	for (unsigned j = 0; j < 3; j++)
		c->sum[j] += in->x3[j];
	if (++c->n_sum >= cfg->window_ticks) {
		for (unsigned j = 0; j < 3; j++)
			c->friction[j] = c->sum[j] / (double)c->n_sum;
		c->friction_ready = true;
	}
}

/* Motor m spins about axis a = (m+2)%3; w_raw is indexed by body axis. */
static void friction_track(struct gyr_comp *c, const struct gyr_comp_in *in,
			   const double w_raw[3])
{
	double tau = c->cfg.track_tau_s, al;

	if (!(tau > 0.0) || !c->friction_ready ||
	    !(in->valid[0] && in->valid[1] && in->valid[2]))
		return;
	if (!c->tracking) {
		for (unsigned m = 0; m < 3; m++) {
			c->x3_lp[m] = c->friction[m];
			c->w_lp[(m + 2) % 3] = w_raw[(m + 2) % 3];
		}
		c->tracking = true;
		return;
	}
	al = c->cfg.dt_s / tau;
	for (unsigned m = 0; m < 3; m++) {
		unsigned a = (m + 2) % 3;

		c->x3_lp[m] += al * (in->x3[m] - c->x3_lp[m]);
		c->w_lp[a] += al * (w_raw[a] - c->w_lp[a]);
		c->friction[m] = c->x3_lp[m] - (w_raw[a] - c->w_lp[a]) / tau;
	}
}

void gyr_comp_step(struct gyr_comp *c, const struct gyr_comp_in *in, struct gyr_comp_out *out)
{
	struct gyr_comp_config eff = c->cfg;
	double gd[3], acc[3], itot[3], w[3];

	for (unsigned j = 0; j < 3; j++)
		out->rate_raw[j] = c->cfg.gyro[j].k_d * in->i_A[j] / c->cfg.gyro[j].H_nom;
	friction_window(c, in);
	friction_track(c, in, out->rate_raw);
	c->ticks++;
	out->friction_ready = c->friction_ready;
	for (unsigned j = 0; j < 3; j++) {
		unsigned m = (j + 1) % 3; /* the motor spinning about axis j */

		acc[j] = in->valid[m] ? in->x3[m] - c->friction[m] : 0.0;
		gd[j] = (in->valid[j] && c->cfg.use_sf) ? in->gammadot[j] : 0.0;
		itot[j] = in->i_A[j] + (c->cfg.mode == GYR_COMP_CIRCUIT ? in->icorr_A[j] : 0.0);
		if (!c->cfg.use_cross)
			eff.gyro[j].theta_O = 0.0;
		if (!c->cfg.use_spin)
			eff.gyro[j].theta_R = 0.0;
		out->accel[j] = acc[j];
		/* The same vector feeds e_out (a_o) and e_spin (a_s): a term is
		 * switched off through its coefficient. */
		if (!c->cfg.use_out)
			eff.gyro[j].J_O = 0.0;
		out->icorr_A[j] = 0.0;
	}
	switch (c->cfg.mode) {
	case GYR_COMP_NONE:
		for (unsigned j = 0; j < 3; j++)
			out->rate[j] = out->rate_raw[j];
		gyr_comp_terms(&eff, out->rate_raw, gd, acc, out);
		break;
	case GYR_COMP_ALGORITHMIC:
		gyr_comp_invert(&eff, itot, gd, acc, w);
		for (unsigned j = 0; j < 3; j++)
			out->rate[j] = w[j];
		gyr_comp_terms(&eff, w, gd, acc, out);
		break;
	case GYR_COMP_CIRCUIT:
		gyr_comp_invert(&eff, itot, gd, acc, w);
		gyr_comp_terms(&eff, w, gd, acc, out);
		for (unsigned j = 0; j < 3; j++) {
			const struct gyr_comp_gyro *g = &c->cfg.gyro[j];
			double e = out->e_sf[j] + out->e_cross[j] + out->e_out[j] + out->e_spin[j] +
				   out->e_h[j];
			double ic = g->H_nom * e / g->k_d;

			if (!(fabs(ic) <= c->cfg.icorr_max_A)) {
				ic = isnan(ic) ? 0.0 : copysign(c->cfg.icorr_max_A, ic);
				c->icorr_clamped++;
			}
			out->icorr_A[j] = ic;
			out->rate[j] = out->rate_raw[j];
		}
		break;
	}
}
