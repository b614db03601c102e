/* gyr_sim.c - the paper's single-motor experiment (see gyr_sim.h). */
#include "gyr_sim.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

#include "gyr_observer.h"
#include "gyr_plant.h"

void gyr_sim_config_default(struct gyr_sim_config *cfg)
{
	gyr_design_spec_default(&cfg->spec);
	cfg->plant = cfg->spec.model;
	cfg->M = GYR_MOTOR_PAPER_STEP_M;
	cfg->duration = 1.0;
	cfg->rate_hz = 0.0;
	cfg->dt = 1e-5;
	cfg->out_dt = 1e-3;
	cfg->substeps = 10;
	cfg->i_limit = 0.0;
	cfg->delay_ticks = 0;
	cfg->skip_max = 0;
	cfg->skip_fixed = false;
	cfg->time_true = true;
	cfg->stride_gain = true;
	cfg->schedule = NULL;
	cfg->schedule_n = 0;
	cfg->seed = 1;
}

/* Eq. (12): z = [X1, X2, X1o, X2o, X3o], true motor p, model q. */
struct cl_ctx {
	const struct gyr_motor_params *p, *q;
	const struct gyr_gains *g;
	double M, i_limit;
};

static double cl_current(const struct cl_ctx *c, const double *z)
{
	double i = c->g->p1 * z[2] + c->g->p2 * z[3];

	if (c->i_limit > 0.0 && fabs(i) > c->i_limit)
		i = copysign(c->i_limit, i);
	return i;
}

static void cl_deriv(const struct cl_ctx *c, const double *z, double *dz)
{
	const struct gyr_motor_params *p = c->p, *q = c->q;
	double i = cl_current(c, z), e = z[0] - z[2];

	gyr_plant_motor_deriv(p, z[0], z[1], c->M, i, &dz[0], &dz[1]);
	dz[2] = z[3] + c->g->k1 * e;
	dz[3] = z[4] - q->n / q->J * z[3] - q->m / q->J * z[2] - q->chi * i / q->J + c->g->k2 * e;
	dz[4] = c->g->k3 * e;
}

static void cl_rk4(const struct cl_ctx *c, double *z, double dt)
{
	double k1[5], k2[5], k3[5], k4[5], t[5];

	cl_deriv(c, z, k1);
	for (unsigned i = 0; i < 5; i++)
		t[i] = z[i] + 0.5 * dt * k1[i];
	cl_deriv(c, t, k2);
	for (unsigned i = 0; i < 5; i++)
		t[i] = z[i] + 0.5 * dt * k2[i];
	cl_deriv(c, t, k3);
	for (unsigned i = 0; i < 5; i++)
		t[i] = z[i] + dt * k3[i];
	cl_deriv(c, t, k4);
	for (unsigned i = 0; i < 5; i++)
		z[i] += dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
}

/* Peaks and 5% settling against the analytic final values, with no storage:
 * settling is the first row time after the last row outside the band. */
struct tracker {
	double final_ol, final_cl;
	double last_out_ol, last_out_cl;
	int out_ol, out_cl;
};

static void track(struct tracker *tr, struct gyr_sim_summary *s, const struct gyr_sim_row *r)
{
	s->peak_gamma_ol = fmax(s->peak_gamma_ol, fabs(r->gamma_ol));
	s->peak_gamma = fmax(s->peak_gamma, fabs(r->gamma));
	s->peak_gammadot_ol = fmax(s->peak_gammadot_ol, fabs(r->gammadot_ol));
	s->peak_gammadot = fmax(s->peak_gammadot, fabs(r->gammadot));
	s->x3_final = r->x3_est;
	if (tr->out_ol)
		s->settling_ol = r->t;
	if (tr->out_cl)
		s->settling = r->t;
	tr->out_ol = fabs(r->gamma_ol - tr->final_ol) > 0.05 * fabs(tr->final_ol);
	tr->out_cl = fabs(r->gamma - tr->final_cl) > 0.05 * fabs(tr->final_cl);
	s->rows++;
}

/* A schedule, if any: increasing ticks, not with delays or skips. */
static bool schedule_ok(const struct gyr_sim_config *cfg)
{
	if (cfg->schedule_n == 0)
		return true;
	if (!cfg->schedule || cfg->delay_ticks > 0u || cfg->skip_max > 1u || !(cfg->rate_hz > 0.0))
		return false;
	for (size_t i = 1; i < cfg->schedule_n; i++)
		if (cfg->schedule[i] <= cfg->schedule[i - 1])
			return false;
	return true;
}

int gyr_sim_paper(const struct gyr_sim_config *cfg, gyr_sim_row_fn row, void *ctx,
		  struct gyr_sim_summary *sum, char *why, size_t why_len)
{
	struct gyr_gains g;
	struct gyr_sim_summary s = { 0 };
	struct tracker tr = { 0 };
	struct gyr_sim_row r = { 0 };
	struct cl_ctx c;
	double z[5] = { 0 }, ol[2] = { 0 };
	double peak_cont = 0.0, max_diff = 0.0;
	int rc;

	rc = gyr_design_gains(&cfg->spec, &g, why, why_len);
	if (rc != GYR_OK)
		return rc;
	if (!isfinite(cfg->M) || !(cfg->duration > 0.0) || !isfinite(cfg->duration) ||
	    !(cfg->dt > 0.0) || cfg->substeps == 0 || !(cfg->out_dt >= cfg->dt) ||
	    !(cfg->rate_hz >= 0.0) || !isfinite(cfg->rate_hz) ||
	    cfg->delay_ticks > GYR_SIM_MAX_DELAY ||
	    (cfg->skip_max > 1u && (cfg->delay_ticks > 0u || cfg->seed == 0u ||
				    cfg->skip_max > 1000u)) ||
	    !schedule_ok(cfg)) {
		if (why)
			snprintf(why, why_len, "bad simulation settings (M, duration, dt, rate)");
		return GYR_EINVAL;
	}
	c.p = &cfg->plant;
	c.q = &cfg->spec.model;
	c.g = &g;
	c.M = cfg->M;
	c.i_limit = cfg->i_limit;
	tr.final_ol = cfg->M / cfg->plant.m;
	tr.final_cl = cfg->M / (cfg->plant.m + cfg->plant.chi * g.p1);

	if (cfg->rate_hz > 0.0) {
		struct gyr_discrete d;
		struct gyr_observer obs;
		struct gyr_observer_out o;
		double h = 1.0 / cfg->rate_hz, x[2] = { 0 };
		double late[GYR_SIM_MAX_DELAY + 1] = { 0 }; /* commands on their way */
		unsigned long ticks = (unsigned long)floor(cfg->duration * cfg->rate_hz + 1e-9);
		unsigned long nfine = (unsigned long)ceil(h / cfg->dt - 1e-9);

		rc = gyr_design_discretize(&cfg->spec, &g, h, &d, why, why_len);
		if (rc != GYR_OK)
			return rc;
		gyr_observer_init(&obs, &d, cfg->i_limit);
		/* One step a period; or, with skips, each step a random (or fixed)
		 * 1..skip_max periods after the last (a loop that falls behind),
		 * the command held meanwhile.  A row every period, so the peaks
		 * are the plant's. */
		{
			struct gyr_plant_rng rng;
			unsigned long k = 0, k_step = 0, k_first = 0, steps = 0, n = 1;
			const unsigned long nd = cfg->delay_ticks + 1u;
			size_t si = 0; /* the schedule's next step */
			/* a schedule whose first step is late: 0 A until then */
			bool before = cfg->schedule_n > 0 && cfg->schedule[0] > 0;

			gyr_plant_rng_seed(&rng, cfg->seed);

			for (;;) {
				if (before) {
					memset(&o, 0, sizeof o);
					r.current = 0.0;
					n = cfg->schedule[0];
					before = false;
				} else {
					if (steps > 0 && n > 1u && cfg->time_true)
						(cfg->stride_gain ? gyr_observer_catch_up
								  : gyr_observer_coast)(&obs, n - 1u,
											r.current);
					r.current = gyr_observer_step(&obs, x[0], &o);
					if (steps == 0)
						k_first = k;
					k_step = k;
					steps++;
					if (cfg->skip_max > 1u) {
						n = cfg->skip_fixed
							    ? cfg->skip_max
							    : 1u + (unsigned long)(gyr_plant_rng_u64(&rng) %
										   cfg->skip_max);
					} else if (cfg->schedule_n > 0) {
						if (si < cfg->schedule_n && cfg->schedule[si] <= k)
							si++;
						n = si < cfg->schedule_n ? cfg->schedule[si] - k : 1u;
					}
				}
				for (unsigned long q = 0; q < n; q++, k++) {
					r.t = (double)k * h;
					r.gamma_ol = ol[0];
					r.gammadot_ol = ol[1];
					r.gamma = x[0];
					r.gammadot = x[1];
					r.gamma_est = o.x[0];
					r.gammadot_est = o.x[1];
					r.x3_est = o.x[2];
					peak_cont = fmax(peak_cont, fabs(z[0]));
					max_diff = fmax(max_diff, fabs(x[0] - z[0]));
					track(&tr, &s, &r);
					if (row)
						row(ctx, &r);
					if (k == ticks)
						goto done;
					late[k % nd] = r.current;
					gyr_plant_motor_step_rk4(&cfg->plant, x, cfg->M, late[(k + 1u) % nd],
								 h, cfg->substeps);
					gyr_plant_motor_step_rk4(&cfg->plant, ol, cfg->M, 0.0, h,
								 cfg->substeps);
					for (unsigned long f = 0; f < nfine; f++)
						cl_rk4(&c, z, h / (double)nfine);
				}
			}
done:
			/* the mean stride between the steps taken */
			s.periods_per_cycle =
				steps > 1u ? (double)(k_step - k_first) / (double)(steps - 1u) : 1.0;
		}
		s.sampling_error = peak_cont > 0.0 ? max_diff / peak_cont : 0.0;
	} else {
		unsigned long steps = (unsigned long)floor(cfg->duration / cfg->dt + 1e-9);
		unsigned long every = (unsigned long)floor(cfg->out_dt / cfg->dt + 1e-9);
		double ol5[5] = { 0 };
		struct gyr_gains g0 = g;
		struct cl_ctx c0 = c;

		/* The open loop is eq. (12) with the control gains zero. */
		g0.p1 = g0.p2 = 0.0;
		c0.g = &g0;
		for (unsigned long k = 0;; k++) {
			if (k % every == 0) {
				r.t = (double)k * cfg->dt;
				r.gamma_ol = ol5[0];
				r.gammadot_ol = ol5[1];
				r.gamma = z[0];
				r.gammadot = z[1];
				r.gamma_est = z[2];
				r.gammadot_est = z[3];
				r.x3_est = z[4];
				r.current = cl_current(&c, z);
				track(&tr, &s, &r);
				if (row)
					row(ctx, &r);
			}
			if (k == steps)
				break;
			cl_rk4(&c, z, cfg->dt);
			cl_rk4(&c0, ol5, cfg->dt);
		}
		(void)ol;
	}
	s.ratio_gamma = s.peak_gamma > 0.0 ? s.peak_gamma_ol / s.peak_gamma : 0.0;
	s.ratio_gammadot = s.peak_gammadot > 0.0 ? s.peak_gammadot_ol / s.peak_gammadot : 0.0;
	if (sum)
		*sum = s;
	return GYR_OK;
}
