/* gyr_comp.c - rate compensation across the block (see gyr_comp.h). */
#include "gyr_comp.h"

#include <math.h>
#include <string.h>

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
	cfg->accel_mode = GYR_COMP_ACCEL_FUSED;
	cfg->fuse_order = 1;
	cfg->fuse_tau_s = 2e-3;
	cfg->fuse_x3 = 0.0;
	cfg->fuse_lead = 0.5;
	cfg->gate_noise_rad_s = GYR_COMP_RATE_NOISE_RAD_S;
	cfg->gate_factor = 2.0;
	cfg->gate_tau_s = 0.1;
	cfg->gate_band_hz = 95.0;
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
	switch (cfg->accel_mode) {
	case GYR_COMP_ACCEL_X3:
		break;
	case GYR_COMP_ACCEL_FUSED:
		if (cfg->fuse_order < 1 || cfg->fuse_order > 2 || !pos(cfg->fuse_tau_s) ||
		    !(cfg->fuse_x3 >= 0.0 && cfg->fuse_x3 <= 1.0) ||
		    !(cfg->fuse_lead >= 0.0 && cfg->fuse_lead <= 1.0) ||
		    !nonneg(cfg->gate_noise_rad_s) ||
		    !(cfg->gate_factor >= 1.0 && cfg->gate_factor <= 100.0) ||
		    !(pos(cfg->gate_tau_s) && cfg->gate_tau_s <= 10.0) ||
		    !nonneg(cfg->gate_band_hz))
			return GYR_COMP_EINVAL;
		if ((cfg->gate_noise_rad_s > 0.0 || cfg->gate_band_hz > 0.0) && !pos(cfg->dt_s))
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

static void cascade_start(struct gyr_comp_cascade *f, double u, double z);
static void cascade_step(struct gyr_comp_cascade *f, unsigned order, double tau, double h,
			 double e, double u1);
static double cascade_rate(const struct gyr_comp_cascade *f, unsigned order, double tau);

/*
 * The fused estimate's mean square for white rate noise of unit variance at
 * one-period steps: the sum of the squares of its impulse response (the
 * low-passes' derivative, then the lead), summed until the tail is below
 * 1e-15 of the sum.  The tail decays as exp(-n dt/tau) (order 2: times n),
 * so at most ~80 tau/dt + 16 terms.  Run at init only.
 */
static double fused_noise_gain(const struct gyr_comp_config *cfg)
{
	struct gyr_comp_cascade f;
	double h = cfg->dt_s, tau = cfg->fuse_tau_s, e = exp(-h / tau), lead = cfg->fuse_lead;
	double prev = 0.0, sum = 0.0;
	unsigned long n_max = 16ul + (unsigned long)(80.0 * tau / h);

	cascade_start(&f, 0.0, 0.0);
	for (unsigned long n = 0; n <= n_max; n++) {
		double a, y;

		cascade_step(&f, cfg->fuse_order, tau, h, e, n == 0 ? 1.0 : 0.0);
		a = cascade_rate(&f, cfg->fuse_order, tau);
		y = a + lead * (a - prev);
		prev = a;
		sum += y * y;
		if (n > 8 && y * y < 1e-15 * sum && a * a < 1e-15 * sum)
			break;
	}
	return sum;
}

void gyr_comp_init(struct gyr_comp *c, const struct gyr_comp_config *cfg)
{
	bool gate = cfg->accel_mode == GYR_COMP_ACCEL_FUSED && cfg->gate_noise_rad_s > 0.0;

	c->cfg = *cfg;
	c->gate_noise2 = gate ? cfg->gate_noise_rad_s * cfg->gate_noise_rad_s *
					fused_noise_gain(cfg) : 0.0;
	c->lp_decay = c->gate_decay = c->band_decay = (struct gyr_comp_decay){ 0.0, 0.0, 1.0 };
	c->band_tau_s = cfg->gate_band_hz > 0.0 ? GYR_COMP_BAND_PERIODS / cfg->gate_band_hz : 0.0;
	for (unsigned k = 0; k < 2; k++) {
		/* f at or above Nyquist: rho's ceiling 4 (a band there cuts nothing) */
		double x = (k ? GYR_COMP_BAND_FADE : 1.0) * cfg->gate_band_hz * cfg->dt_s;
		double sn = x < 0.5 ? sin(3.141592653589793 * x) : 1.0;

		c->band_rho[k] = 4.0 * sn * sn;
	}

	c->ticks = 0;
	c->n_sum = 0;
	c->icorr_clamped = 0;
	for (unsigned j = 0; j < 3; j++) {
		c->sum[j] = 0.0;
		c->friction[j] = cfg->friction_x3[j];
		c->lp_on[j] = false;
		c->lead_prev[j] = 0.0;
		c->gate_power[j] = c->gate_noise2;
		memset(c->band_p[j], 0, sizeof c->band_p[j]);
		memset(c->band_pd[j], 0, sizeof c->band_pd[j]);
		c->lead_out[j] = 0.0;
		c->rate_power[j] = gate ? cfg->gate_noise_rad_s * cfg->gate_noise_rad_s : 0.0;
	}
	c->friction_ready = cfg->friction_mode == GYR_COMP_FRICTION_CONFIG;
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

/* Ticks (periods of cfg.dt_s) a step of dt_s covers: at least 1. */
static uint32_t periods_of(const struct gyr_comp_config *cfg, double dt_s)
{
	double n = pos(cfg->dt_s) && pos(dt_s) ? floor(dt_s / cfg->dt_s + 0.5) : 1.0;

	return n < 1.0 ? 1u : n > 1e6 ? 1000000u : (uint32_t)n;
}

/* The window is counted in periods and the mean is weighted by time, so a
 * step that covers several periods counts as several. */
static void friction_window(struct gyr_comp *c, const struct gyr_comp_in *in, uint32_t n)
{
	const struct gyr_comp_config *cfg = &c->cfg;

	if (c->friction_ready || c->ticks < cfg->settle_ticks)
		return;
	if (!(in->valid[0] && in->valid[1] && in->valid[2]))
		return;
	for (unsigned j = 0; j < 3; j++)
		c->sum[j] += (double)n * in->x3[j];
	c->n_sum += n;
	if (c->n_sum >= cfg->window_ticks) {
		for (unsigned j = 0; j < 3; j++)
			c->friction[j] = c->sum[j] / (double)c->n_sum;
		c->friction_ready = true;
	}
}

/*
 * A cascade of `order` first-order low-passes 1/(1 + s tau), advanced over
 * h exactly for an input that is linear between the samples (first-order
 * hold): with r = (u1 - u0)/h, the forced response to the ramp is
 * z_n = u - n r tau, and the deviations d_n = z_n - (u0 - n r tau) decay as
 * d1 e, (d2 + d1 h/tau) e with e = exp(-h/tau).  Exact for any h > 0.
 */
static void cascade_start(struct gyr_comp_cascade *f, double u, double z)
{
	f->z[0] = f->z[1] = z;
	f->u = u;
}

/* exp(-h / tau), computed once per distinct (h, tau): the cycle's steps
 * are nearly all one period (the six filter stages share one cache, the
 * gate and the band one each). */
static double decay(struct gyr_comp_decay *d, double h, double tau)
{
	if (memcmp(&h, &d->h, sizeof h) != 0 || memcmp(&tau, &d->tau, sizeof tau) != 0) {
		d->h = h;
		d->tau = tau;
		d->e = exp(-h / tau);
	}
	return d->e;
}

static void cascade_step(struct gyr_comp_cascade *f, unsigned order, double tau, double h,
			 double e, double u1)
{
	double r = (u1 - f->u) / h;
	double d1 = f->z[0] - (f->u - r * tau), d2 = f->z[1] - (f->u - 2.0 * r * tau);

	f->z[0] = u1 - r * tau + d1 * e;
	if (order > 1)
		f->z[1] = u1 - 2.0 * r * tau + (d2 + d1 * h / tau) * e;
	f->u = u1;
}

/* s/(1 + s tau)^order of the input: (z_(order-1) - z_order)/tau, z_0 = u. */
static double cascade_rate(const struct gyr_comp_cascade *f, unsigned order, double tau)
{
	return (order > 1 ? f->z[0] - f->z[1] : f->u - f->z[0]) / tau;
}

/* 1 - 1/(1 + s tau)^order of the input. */
static double cascade_rest(const struct gyr_comp_cascade *f, unsigned order)
{
	return f->u - f->z[order > 1 ? 1 : 0];
}

/*
 * The complementary estimate of axis a from its rate w (accelerations left
 * out) and x = X3 - f of the motor spinning about it:
 *   a_hat = s/(1 + s tau)^N w + k [1 - 1/(1 + s tau)^N] x
 * The rate's low-passes start at w (the body not accelerating), the X3
 * one at 0 (f right), so a_hat starts at k x.
 */
static double complementary(struct gyr_comp *c, unsigned a, unsigned order, double tau,
			    double k, double h, double w, double x)
{
	if (!c->lp_on[a]) {
		cascade_start(&c->lp_w[a], w, w);
		cascade_start(&c->lp_x[a], x, 0.0);
		c->lp_on[a] = true;
	} else if (pos(h)) {
		double e = decay(&c->lp_decay, h, tau);

		cascade_step(&c->lp_w[a], order, tau, h, e, w);
		cascade_step(&c->lp_x[a], order, tau, h, e, x);
	}
	return cascade_rate(&c->lp_w[a], order, tau) + k * cascade_rest(&c->lp_x[a], order);
}

/*
 * One gate: the mean square *power of x, advanced over h (decay e; held
 * when no time passed), against n2, the value noise alone gives; returns
 * the weight 1 - factor n2 / power, 0 while power <= factor n2.
 */
static double gate(double *power, double x, double n2, double e, double factor, bool advance)
{
	if (advance)
		*power = e * *power + (1.0 - e) * x * x;
	return *power > factor * n2 ? 1.0 - factor * n2 / *power : 0.0;
}

/*
 * The band limit's weight for axis a after a step of h with the led
 * estimate y (change dy per second): both mean squares advanced over h
 * (two stages of time constant GYR_COMP_BAND_PERIODS / gate_band_hz), then
 * 1 up to rho_lo, 0 from rho_hi,
 * linear in rho between.  Restarted (both at 0: weight 1) with the axis.
 */
static double band_step(struct gyr_comp *c, unsigned a, double h, double y, double dy,
			bool restart)
{
	const double *r = c->band_rho;
	double dt = c->cfg.dt_s, rho;

	if (restart) {
		memset(c->band_p[a], 0, sizeof c->band_p[a]);
		memset(c->band_pd[a], 0, sizeof c->band_pd[a]);
	} else if (pos(h)) {
		double e = decay(&c->band_decay, h, c->band_tau_s);

		c->band_p[a][0] = e * c->band_p[a][0] + (1.0 - e) * y * y;
		c->band_p[a][1] = e * c->band_p[a][1] + (1.0 - e) * c->band_p[a][0];
		c->band_pd[a][0] = e * c->band_pd[a][0] + (1.0 - e) * dy * dy;
		c->band_pd[a][1] = e * c->band_pd[a][1] + (1.0 - e) * c->band_pd[a][0];
	}
	rho = c->band_p[a][1] > 0.0 ? c->band_pd[a][1] * dt * dt / c->band_p[a][1] : 0.0;
	if (rho <= r[0] || !(r[1] > r[0]))
		return 1.0;
	return rho >= r[1] ? 0.0 : (r[1] - rho) / (r[1] - r[0]);
}

/* The fused estimate of axis a, led by fuse_lead of its last change, and
 * the gate's weight for it (noise gate times band limit; 1 without a
 * gate). */
static double fused_step(struct gyr_comp *c, unsigned a, double h, double w, double x,
			 double *acc)
{
	const struct gyr_comp_config *cfg = &c->cfg;
	bool restart = !c->lp_on[a];
	double raw = complementary(c, a, cfg->fuse_order, cfg->fuse_tau_s, cfg->fuse_x3, h, w, x);
	double y = restart ? raw : raw + cfg->fuse_lead * (raw - c->lead_prev[a]);
	double dy = restart || !pos(h) ? 0.0 : (y - c->lead_out[a]) / h, g;

	c->lead_prev[a] = raw;
	c->lead_out[a] = y;
	*acc = y;
	g = cfg->gate_band_hz > 0.0 ? band_step(c, a, h, y, dy, restart) : 1.0;
	if (!(c->gate_noise2 > 0.0))
		return g;
	if (restart)
		c->gate_power[a] = c->gate_noise2;
	return g * gate(&c->gate_power[a], y, c->gate_noise2,
			pos(h) ? decay(&c->gate_decay, h, cfg->gate_tau_s) : 1.0, cfg->gate_factor,
			!restart && pos(h));
}

/* Body acceleration per axis a, from motor m = (a+1)%3 and the rates w0
 * (inverted without the acceleration terms). */
static void accel_estimate(struct gyr_comp *c, const struct gyr_comp_in *in,
			   const double w0[3], double acc[3], double gain[3])
{
	const struct gyr_comp_config *cfg = &c->cfg;
	bool fused = cfg->accel_mode == GYR_COMP_ACCEL_FUSED;
	bool track = !fused && cfg->track_tau_s > 0.0 && c->friction_ready;

	for (unsigned a = 0; a < 3; a++) {
		unsigned m = (a + 1) % 3;
		double x = in->x3[m] - c->friction[m];

		gain[a] = 1.0;
		if (!in->valid[m] || !in->valid[a]) {
			c->lp_on[a] = false;
			acc[a] = in->valid[m] && !fused ? x : 0.0;
		} else if (fused) {
			gain[a] = fused_step(c, a, in->dt_s, w0[a], x, &acc[a]);
		} else if (track) {
			/* a = X3 - f_tracked: the first-order complementary filter;
			 * f as tracked is what it leaves of X3 */
			acc[a] = complementary(c, a, 1, cfg->track_tau_s, 1.0, in->dt_s, w0[a],
					       x);
		} else {
			acc[a] = x;
		}
	}
}

void gyr_comp_step(struct gyr_comp *c, const struct gyr_comp_in *in, struct gyr_comp_out *out)
{
	static const double zero[3] = { 0.0, 0.0, 0.0 };
	struct gyr_comp_config eff = c->cfg;
	double gd[3], acc[3], gain[3], used[3], itot[3], w[3];
	uint32_t n = periods_of(&c->cfg, in->dt_s);

	for (unsigned j = 0; j < 3; j++) {
		out->rate_raw[j] = c->cfg.gyro[j].k_d * in->i_A[j] / c->cfg.gyro[j].H_nom;
		gd[j] = (in->valid[j] && c->cfg.use_sf) ? in->gammadot[j] : 0.0;
		itot[j] = in->i_A[j] + (c->cfg.mode == GYR_COMP_CIRCUIT ? in->icorr_A[j] : 0.0);
	}
	friction_window(c, in, n);
	c->ticks = c->ticks > UINT32_MAX - n ? UINT32_MAX : c->ticks + n;
	out->friction_ready = c->friction_ready;
	/* the rates without the acceleration terms feed the derivative */
	gyr_comp_invert(&c->cfg, itot, gd, zero, w);
	accel_estimate(c, in, w, acc, gain);
	for (unsigned j = 0; j < 3; j++) {
		used[j] = gain[j] * acc[j];
		out->accel_gain[j] = gain[j];
		out->rate_gain[j] = 1.0;
		if (c->gate_noise2 > 0.0) {
			/* the cross term of gyro (j+1)%3 uses the rate about j */
			double n2 = c->cfg.gate_noise_rad_s * c->cfg.gate_noise_rad_s;
			bool adv = pos(in->dt_s);
			double e = adv ? decay(&c->gate_decay, in->dt_s, c->cfg.gate_tau_s) : 1.0;

			out->rate_gain[j] = gate(&c->rate_power[j], w[j], n2, e, c->cfg.gate_factor,
						 adv);
		}
	}
	for (unsigned j = 0; j < 3; j++) {
		eff.gyro[j].theta_O *= out->rate_gain[(j + 2) % 3];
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
		gyr_comp_terms(&eff, out->rate_raw, gd, used, out);
		break;
	case GYR_COMP_ALGORITHMIC:
		gyr_comp_invert(&eff, itot, gd, used, w);
		for (unsigned j = 0; j < 3; j++)
			out->rate[j] = w[j];
		gyr_comp_terms(&eff, w, gd, used, out);
		break;
	case GYR_COMP_CIRCUIT:
		gyr_comp_invert(&eff, itot, gd, used, w);
		gyr_comp_terms(&eff, w, gd, used, out);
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
