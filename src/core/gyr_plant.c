/*
 * gyr_plant.c - true physics of the gyro block: three motors (eq. 5-7, 12),
 * three rate gyros with torque rebalance (eq. 2-4, 8), body-rate profiles,
 * fixed-step RK4, measurements and truth.  See include/gyr_plant.h and
 * docs/plant-model.md.
 */
#include "gyr_plant.h"

#include <math.h>
#include <stdbool.h>
#include <stddef.h>
#include <string.h>

#define PLANT_PI 3.14159265358979323846

/* Packed state vector used by the integrator. */
enum {
	X_GAMMA = 0,
	X_GAMMADOT = 3,
	X_BETA = 6,
	X_BETADOT = 9,
	X_INTEG = 12,
	X_N = 15
};

/* ------------------------------------------------------------------ */
/* axis mapping, eq. (1)                                               */

unsigned gyr_plant_axis_in(unsigned j)
{
	return j % 3u;
}

unsigned gyr_plant_axis_out(unsigned j)
{
	return (j + 1u) % 3u;
}

unsigned gyr_plant_axis_spin(unsigned j)
{
	return (j + 2u) % 3u;
}

/* ------------------------------------------------------------------ */
/* validation helpers                                                  */

static int fin(double x)
{
	return isfinite(x) != 0;
}

static int pos(double x)
{
	return fin(x) && x > 0.0;
}

static int nonneg(double x)
{
	return fin(x) && x >= 0.0;
}

int gyr_plant_motor_validate(const struct gyr_motor_params *m)
{
	if (m == NULL)
		return GYR_PLANT_EINVAL;
	if (!pos(m->J) || !nonneg(m->n) || !pos(m->m) || !fin(m->chi) ||
	    !(fabs(m->chi) > 0.0))
		return GYR_PLANT_EPARAM;
	return GYR_PLANT_OK;
}

static int dist_validate(const struct gyr_plant_dist *d)
{
	if (!fin(d->friction) || !fin(d->step_amp) || !fin(d->step_time) ||
	    !fin(d->ripple_amp) || !nonneg(d->ripple_hz) ||
	    !fin(d->ripple_phase))
		return GYR_PLANT_EPARAM;
	return GYR_PLANT_OK;
}

static int gyro_validate(const struct gyr_plant_gyro *g)
{
	double a3, a2, a1, a0;

	if (!pos(g->J_O) || !nonneg(g->lambda) || !pos(g->k_d) || !pos(g->H) ||
	    !pos(g->H_nom) || !pos(g->J_S) || !fin(g->theta_O) ||
	    !fin(g->theta_R) || fabs(g->theta_O) > GYR_PLANT_THETA_MAX ||
	    fabs(g->theta_R) > GYR_PLANT_THETA_MAX || !fin(g->W.Kp) ||
	    !fin(g->W.Ki) || !fin(g->W.Kd))
		return GYR_PLANT_EPARAM;
	/* Routh-Hurwitz for a3 s^3 + a2 s^2 + a1 s + a0, a3 > 0. */
	a3 = g->J_O;
	a2 = g->lambda + g->k_d * g->W.Kd;
	a1 = g->k_d * g->W.Kp;
	a0 = g->k_d * g->W.Ki;
	if (!(a2 > 0.0) || !(a1 > 0.0) || !(a0 > 0.0) || !(a2 * a1 > a3 * a0))
		return GYR_PLANT_EUNSTABLE;
	return GYR_PLANT_OK;
}

int gyr_plant_params_validate(const struct gyr_plant_params *p)
{
	unsigned j;
	int rc;

	if (p == NULL)
		return GYR_PLANT_EINVAL;
	for (j = 0; j < 3u; j++) {
		rc = gyr_plant_motor_validate(&p->motor[j]);
		if (rc != GYR_PLANT_OK)
			return rc;
		rc = dist_validate(&p->dist[j]);
		if (rc != GYR_PLANT_OK)
			return rc;
		rc = gyro_validate(&p->gyro[j]);
		if (rc != GYR_PLANT_OK)
			return rc;
	}
	return GYR_PLANT_OK;
}

/* ------------------------------------------------------------------ */
/* parameters                                                          */

int gyr_plant_rebalance_design(double J_O, double lambda, double k_d,
                               double omega, struct gyr_plant_rebalance *out)
{
	if (out == NULL)
		return GYR_PLANT_EINVAL;
	if (!pos(J_O) || !nonneg(lambda) || !pos(k_d) || !pos(omega))
		return GYR_PLANT_EPARAM;
	out->Kd = (2.0 * omega * J_O - lambda) / k_d;
	out->Kp = 2.0 * omega * omega * J_O / k_d;
	out->Ki = omega * omega * omega * J_O / k_d;
	if (!fin(out->Kd) || !fin(out->Kp) || !fin(out->Ki))
		return GYR_PLANT_EPARAM;
	return GYR_PLANT_OK;
}

int gyr_plant_params_default(struct gyr_plant_params *p)
{
	static const double theta_O[3] = { 1.0e-3, -0.8e-3, 1.2e-3 };
	static const double theta_R[3] = { 0.7e-3, 1.1e-3, -0.9e-3 };
	struct gyr_plant_rebalance W;
	unsigned j;
	int rc;

	if (p == NULL)
		return GYR_PLANT_EINVAL;
	rc = gyr_plant_rebalance_design(GYR_PLANT_DEFAULT_J_O,
	                                GYR_PLANT_DEFAULT_LAMBDA,
	                                GYR_PLANT_DEFAULT_K_D,
	                                2.0 * PLANT_PI * GYR_PLANT_DEFAULT_BW_HZ,
	                                &W);
	if (rc != GYR_PLANT_OK)
		return rc;
	memset(p, 0, sizeof *p);
	for (j = 0; j < 3u; j++) {
		p->motor[j].J = GYR_MOTOR_PAPER_J;
		p->motor[j].n = GYR_MOTOR_PAPER_N;
		p->motor[j].m = GYR_MOTOR_PAPER_M;
		p->motor[j].chi = GYR_MOTOR_PAPER_CHI;
		p->gyro[j].J_O = GYR_PLANT_DEFAULT_J_O;
		p->gyro[j].lambda = GYR_PLANT_DEFAULT_LAMBDA;
		p->gyro[j].k_d = GYR_PLANT_DEFAULT_K_D;
		p->gyro[j].H = GYR_PLANT_DEFAULT_H;
		p->gyro[j].H_nom = GYR_PLANT_DEFAULT_H;
		p->gyro[j].J_S = GYR_PLANT_DEFAULT_J_S;
		p->gyro[j].theta_O = theta_O[j];
		p->gyro[j].theta_R = theta_R[j];
		p->gyro[j].W = W;
	}
	return GYR_PLANT_OK;
}

/* ------------------------------------------------------------------ */
/* generic classical RK4 substep                                       */

typedef void (*deriv_fn)(void *ctx, double t, const double *x, double *dx);

/* One RK4 step of length hs from t; t_end is t + hs as the caller's grid
 * computes it (so that the next step's t is the same double, and a
 * derivative that caches its time functions finds them again). */
static void rk4_substep(deriv_fn f, void *ctx, double t, double t_end, double *x,
                        size_t n, double hs)
{
	double k1[X_N], k2[X_N], k3[X_N], k4[X_N], xt[X_N];
	double half = 0.5 * hs;
	double sixth = hs / 6.0;
	size_t i;

	f(ctx, t, x, k1);
	for (i = 0; i < n; i++)
		xt[i] = x[i] + half * k1[i];
	f(ctx, t + half, xt, k2);
	for (i = 0; i < n; i++)
		xt[i] = x[i] + half * k2[i];
	f(ctx, t + half, xt, k3);
	for (i = 0; i < n; i++)
		xt[i] = x[i] + hs * k3[i];
	f(ctx, t_end, xt, k4);
	for (i = 0; i < n; i++)
		x[i] += sixth * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
}

static int step_args_ok(double h, unsigned substeps)
{
	return pos(h) && substeps >= 1u && substeps <= GYR_PLANT_MAX_SUBSTEPS;
}

/* ------------------------------------------------------------------ */
/* single motor                                                        */

static void motor_deriv_raw(const struct gyr_motor_params *p, double gamma,
                            double gammadot, double M, double I,
                            double *dgamma, double *dgammadot)
{
	*dgamma = gammadot;
	*dgammadot = (M - p->n * gammadot - p->m * gamma - p->chi * I) / p->J;
}

int gyr_plant_motor_deriv(const struct gyr_motor_params *p, double gamma,
                          double gammadot, double M, double I,
                          double *dgamma, double *dgammadot)
{
	int rc;

	if (p == NULL || dgamma == NULL || dgammadot == NULL)
		return GYR_PLANT_EINVAL;
	rc = gyr_plant_motor_validate(p);
	if (rc != GYR_PLANT_OK)
		return rc;
	if (!fin(gamma) || !fin(gammadot) || !fin(M) || !fin(I))
		return GYR_PLANT_EINVAL;
	motor_deriv_raw(p, gamma, gammadot, M, I, dgamma, dgammadot);
	return GYR_PLANT_OK;
}

struct motor_ctx {
	const struct gyr_motor_params *p;
	double M, I;
};

static void motor_f(void *vctx, double t, const double *x, double *dx)
{
	const struct motor_ctx *c = vctx;

	(void)t;
	motor_deriv_raw(c->p, x[0], x[1], c->M, c->I, &dx[0], &dx[1]);
}

int gyr_plant_motor_step_rk4(const struct gyr_motor_params *p, double state[2],
                             double M, double I, double h, unsigned substeps)
{
	struct motor_ctx c;
	double x[2];
	double hs;
	unsigned k;
	int rc;

	if (p == NULL || state == NULL)
		return GYR_PLANT_EINVAL;
	rc = gyr_plant_motor_validate(p);
	if (rc != GYR_PLANT_OK)
		return rc;
	if (!step_args_ok(h, substeps) || !fin(M) || !fin(I) ||
	    !fin(state[0]) || !fin(state[1]))
		return GYR_PLANT_EINVAL;
	c.p = p;
	c.M = M;
	c.I = I;
	x[0] = state[0];
	x[1] = state[1];
	hs = h / (double)substeps;
	for (k = 0; k < substeps; k++)
		rk4_substep(motor_f, &c, 0.0, 0.0, x, 2u, hs); /* autonomous: t unused */
	if (!fin(x[0]) || !fin(x[1]))
		return GYR_PLANT_EDIVERGED;
	state[0] = x[0];
	state[1] = x[1];
	return GYR_PLANT_OK;
}

/* ------------------------------------------------------------------ */
/* profiles                                                            */

int gyr_profile_init(struct gyr_profile *p, const double w[3])
{
	unsigned a;

	if (p == NULL)
		return GYR_PLANT_EINVAL;
	if (w != NULL)
		for (a = 0; a < 3u; a++)
			if (!fin(w[a]))
				return GYR_PLANT_EPARAM;
	memset(p, 0, sizeof *p);
	if (w != NULL)
		for (a = 0; a < 3u; a++)
			p->w0[a] = w[a];
	return GYR_PLANT_OK;
}

static int ramp_ok(const struct gyr_profile_ramp *r)
{
	return r->axis < 3u && fin(r->delta) && fin(r->t0) && pos(r->duration);
}

static int sine_ok(const struct gyr_profile_sine *s)
{
	return s->axis < 3u && fin(s->amp) && nonneg(s->freq_hz) &&
	       fin(s->phase);
}

int gyr_profile_validate(const struct gyr_profile *p)
{
	unsigned k;

	if (p == NULL)
		return GYR_PLANT_EINVAL;
	if (p->n_ramps > GYR_PROFILE_MAX_RAMPS ||
	    p->n_sines > GYR_PROFILE_MAX_SINES)
		return GYR_PLANT_EPARAM;
	for (k = 0; k < 3u; k++)
		if (!fin(p->w0[k]))
			return GYR_PLANT_EPARAM;
	for (k = 0; k < p->n_ramps; k++)
		if (!ramp_ok(&p->ramp[k]))
			return GYR_PLANT_EPARAM;
	for (k = 0; k < p->n_sines; k++)
		if (!sine_ok(&p->sine[k]))
			return GYR_PLANT_EPARAM;
	return GYR_PLANT_OK;
}

int gyr_profile_add_step(struct gyr_profile *p, unsigned axis, double delta,
                         double t0, double ramp)
{
	struct gyr_profile_ramp r;

	if (p == NULL)
		return GYR_PLANT_EINVAL;
	r.axis = axis;
	r.delta = delta;
	r.t0 = t0;
	r.duration = ramp;
	if (!ramp_ok(&r))
		return axis < 3u ? GYR_PLANT_EPARAM : GYR_PLANT_EINVAL;
	if (p->n_ramps >= GYR_PROFILE_MAX_RAMPS)
		return GYR_PLANT_ENOSPACE;
	p->ramp[p->n_ramps++] = r;
	return GYR_PLANT_OK;
}

int gyr_profile_add_sine(struct gyr_profile *p, unsigned axis, double amp,
                         double freq_hz, double phase)
{
	struct gyr_profile_sine s;

	if (p == NULL)
		return GYR_PLANT_EINVAL;
	s.axis = axis;
	s.amp = amp;
	s.freq_hz = freq_hz;
	s.phase = phase;
	if (!sine_ok(&s))
		return axis < 3u ? GYR_PLANT_EPARAM : GYR_PLANT_EINVAL;
	if (p->n_sines >= GYR_PROFILE_MAX_SINES)
		return GYR_PLANT_ENOSPACE;
	p->sine[p->n_sines++] = s;
	return GYR_PLANT_OK;
}

int gyr_profile_add_manoeuvre(struct gyr_profile *p, double t0, double rate,
                              double ramp)
{
	static const double gain[3] = { 1.0, -0.6, 0.8 };
	static const double start[3] = { 0.0, 0.5, 1.0 };
	static const double back[3] = { 3.0, 3.5, 4.0 };
	unsigned a;
	int rc;

	if (p == NULL)
		return GYR_PLANT_EINVAL;
	if (!fin(t0) || !fin(rate) || !pos(ramp) ||
	    !fin(t0 + 5.0 * ramp))
		return GYR_PLANT_EPARAM;
	if (p->n_ramps > GYR_PROFILE_MAX_RAMPS - 6u)
		return GYR_PLANT_ENOSPACE;
	for (a = 0; a < 3u; a++) {
		rc = gyr_profile_add_step(p, a, gain[a] * rate,
		                          t0 + start[a] * ramp, ramp);
		if (rc != GYR_PLANT_OK)
			return rc;
		rc = gyr_profile_add_step(p, a, -gain[a] * rate,
		                          t0 + back[a] * ramp, ramp);
		if (rc != GYR_PLANT_OK)
			return rc;
	}
	return GYR_PLANT_OK;
}

/* No validation: the callers have validated the profile. */
static void profile_eval_raw(const struct gyr_profile *p, double t,
                             double w[3], double dw[3])
{
	unsigned k, a;

	for (a = 0; a < 3u; a++) {
		w[a] = p->w0[a];
		dw[a] = 0.0;
	}
	for (k = 0; k < p->n_ramps; k++) {
		const struct gyr_profile_ramp *r = &p->ramp[k];
		double u = (t - r->t0) / r->duration;

		if (u <= 0.0)
			continue;
		if (u >= 1.0) {
			w[r->axis] += r->delta;
			continue;
		}
		w[r->axis] += r->delta * 0.5 * (1.0 - cos(PLANT_PI * u));
		dw[r->axis] += r->delta * 0.5 * PLANT_PI / r->duration *
		               sin(PLANT_PI * u);
	}
	for (k = 0; k < p->n_sines; k++) {
		const struct gyr_profile_sine *s = &p->sine[k];
		double om = 2.0 * PLANT_PI * s->freq_hz;
		double ph = om * t + s->phase;

		w[s->axis] += s->amp * sin(ph);
		dw[s->axis] += s->amp * om * cos(ph);
	}
}

int gyr_profile_eval(const struct gyr_profile *p, double t, double w[3],
                     double dw[3])
{
	double wl[3], dwl[3];
	unsigned a;
	int rc;

	if (p == NULL)
		return GYR_PLANT_EINVAL;
	rc = gyr_profile_validate(p);
	if (rc != GYR_PLANT_OK)
		return rc;
	if (!fin(t))
		return GYR_PLANT_EINVAL;
	profile_eval_raw(p, t, wl, dwl);
	for (a = 0; a < 3u; a++) {
		if (w != NULL)
			w[a] = wl[a];
		if (dw != NULL)
			dw[a] = dwl[a];
	}
	return GYR_PLANT_OK;
}

static void body_eval(const struct gyr_profile *p, double t, double w[3],
                      double dw[3])
{
	unsigned a;

	if (p != NULL) {
		profile_eval_raw(p, t, w, dw);
		return;
	}
	for (a = 0; a < 3u; a++) {
		w[a] = 0.0;
		dw[a] = 0.0;
	}
}

/* ------------------------------------------------------------------ */
/* full plant                                                          */

/* The disturbance's continuous part (friction + ripple) at t. */
static double dist_smooth(const struct gyr_plant_dist *d, double t)
{
	double M = d->friction;

	if (fabs(d->ripple_amp) > 0.0)
		M += d->ripple_amp *
		     sin(2.0 * PLANT_PI * d->ripple_hz * t + d->ripple_phase);
	return M;
}

/* The whole disturbance at t, right-continuous at the step (the truth). */
static double dist_torque(const struct gyr_plant_dist *d, double t)
{
	return dist_smooth(d, t) + (t >= d->step_time ? d->step_amp : 0.0);
}

/* The step's one-sided value over the substep [t, t + hs): held for all four
 * RK4 stages, so that a step on a substep boundary is a constant input to
 * each substep and keeps full RK4 accuracy (testing the step at each stage
 * time let the last stage of the substep ending at the step see it, hs/6
 * early).  The substep grid t0 + k hs is computed in floating point, so a
 * step counts as on from the nearest boundary: step_time < t + hs/2.  A step
 * inside a substep thus acts from the nearest boundary (at most hs/2 off). */
static double dist_step_held(const struct gyr_plant_dist *d, double t, double hs)
{
	return d->step_time < t + 0.5 * hs ? d->step_amp : 0.0;
}

static double rebalance_current(const struct gyr_plant_gyro *g, double beta,
                                double betadot, double integ)
{
	return g->W.Kp * beta + g->W.Ki * integ + g->W.Kd * betadot;
}

/* The plant's inputs that depend on time alone (body rate and acceleration,
 * disturbance torques), kept for the last two times asked for: RK4 asks for
 * each substep's midpoint twice and for its end again as the next start, so
 * the sines behind them are computed twice per substep instead of four
 * times (what the emulated guest's real-time plant needs to keep up). */
struct time_inputs {
	double t;
	bool valid;
	double w[3], dw[3], M[3];
};

struct plant_ctx {
	const struct gyr_plant_params *p;
	const struct gyr_plant_input *in;
	const struct gyr_profile *prof;
	struct time_inputs tc[2];
	unsigned tc_next;
	double M_step[3]; /* the steps' held values over the current substep */
};

static const struct time_inputs *time_inputs(struct plant_ctx *c, double t)
{
	struct time_inputs *e;

	for (unsigned i = 0; i < 2u; i++)
		if (c->tc[i].valid && memcmp(&c->tc[i].t, &t, sizeof t) == 0)
			return &c->tc[i];
	e = &c->tc[c->tc_next];
	c->tc_next ^= 1u;
	e->t = t;
	e->valid = true;
	body_eval(c->prof, t, e->w, e->dw);
	for (unsigned j = 0; j < 3u; j++)
		e->M[j] = dist_smooth(&c->p->dist[j], t);
	return e;
}

static void plant_f(void *vctx, double t, const double *x, double *dx)
{
	struct plant_ctx *c = vctx;
	const struct gyr_plant_params *p = c->p;
	const struct time_inputs *ti = time_inputs(c, t);
	const double *w = ti->w, *dw = ti->dw;
	unsigned j;

	for (j = 0; j < 3u; j++) {
		const struct gyr_motor_params *mp = &p->motor[j];
		const struct gyr_plant_gyro *g = &p->gyro[j];
		unsigned ai = gyr_plant_axis_in(j);
		unsigned ao = gyr_plant_axis_out(j);
		unsigned as = gyr_plant_axis_spin(j);
		double I = c->in != NULL ? c->in->I_ctl[j] : 0.0;
		double ic = c->in != NULL ? c->in->i_corr[j] : 0.0;
		double gd = x[X_GAMMADOT + j];
		double beta = x[X_BETA + j];
		double bd = x[X_BETADOT + j];
		double M = ti->M[j] + c->M_step[j] + mp->J * dw[as];
		double i = rebalance_current(g, beta, bd, x[X_INTEG + j]);
		double rhs;

		/* motor j, eq. (5-7) + control current */
		motor_deriv_raw(mp, x[X_GAMMA + j], gd, M, I, &dx[X_GAMMA + j],
		                &dx[X_GAMMADOT + j]);
		/* gyro j, eq. (2-4) */
		rhs = (g->H + g->J_S * gd) * (w[ai] - w[as] * (g->theta_O + beta)) +
		      g->J_O * dw[ao] + g->J_S * g->theta_R * dw[as];
		dx[X_BETA + j] = bd;
		dx[X_BETADOT + j] =
			(rhs - g->lambda * bd - g->k_d * (i + ic)) / g->J_O;
		dx[X_INTEG + j] = beta;
	}
}

static void pack(const struct gyr_plant_state *s, double x[X_N])
{
	unsigned j;

	for (j = 0; j < 3u; j++) {
		x[X_GAMMA + j] = s->gamma[j];
		x[X_GAMMADOT + j] = s->gammadot[j];
		x[X_BETA + j] = s->beta[j];
		x[X_BETADOT + j] = s->betadot[j];
		x[X_INTEG + j] = s->integ[j];
	}
}

static void unpack(const double x[X_N], struct gyr_plant_state *s)
{
	unsigned j;

	for (j = 0; j < 3u; j++) {
		s->gamma[j] = x[X_GAMMA + j];
		s->gammadot[j] = x[X_GAMMADOT + j];
		s->beta[j] = x[X_BETA + j];
		s->betadot[j] = x[X_BETADOT + j];
		s->integ[j] = x[X_INTEG + j];
	}
}

static int all_finite(const double *x, size_t n)
{
	size_t i;

	for (i = 0; i < n; i++)
		if (!fin(x[i]))
			return 0;
	return 1;
}

int gyr_plant_state_init(struct gyr_plant_state *s, double t0)
{
	if (s == NULL)
		return GYR_PLANT_EINVAL;
	if (!fin(t0))
		return GYR_PLANT_EINVAL;
	memset(s, 0, sizeof *s);
	s->t = t0;
	return GYR_PLANT_OK;
}

static int state_ok(const struct gyr_plant_state *s)
{
	double x[X_N];

	pack(s, x);
	return fin(s->t) && all_finite(x, X_N);
}

int gyr_plant_step(const struct gyr_plant_params *p, struct gyr_plant_state *s,
                   const struct gyr_plant_input *in,
                   const struct gyr_profile *prof, double h, unsigned substeps)
{
	struct plant_ctx c;
	double x[X_N];
	double hs, t0;
	unsigned k, j;
	int rc;

	if (p == NULL || s == NULL)
		return GYR_PLANT_EINVAL;
	rc = gyr_plant_params_validate(p);
	if (rc != GYR_PLANT_OK)
		return rc;
	if (prof != NULL) {
		rc = gyr_profile_validate(prof);
		if (rc != GYR_PLANT_OK)
			return rc;
	}
	if (!step_args_ok(h, substeps) || !state_ok(s))
		return GYR_PLANT_EINVAL;
	if (in != NULL)
		for (j = 0; j < 3u; j++)
			if (!fin(in->I_ctl[j]) || !fin(in->i_corr[j]))
				return GYR_PLANT_EINVAL;
	memset(&c, 0, sizeof c);
	c.p = p;
	c.in = in;
	c.prof = prof;
	pack(s, x);
	t0 = s->t;
	hs = h / (double)substeps;
	for (k = 0; k < substeps; k++) {
		double xk[X_N];

		memcpy(xk, x, sizeof xk);
		for (j = 0; j < 3u; j++)
			c.M_step[j] = dist_step_held(&p->dist[j], t0 + (double)k * hs, hs);
		rk4_substep(plant_f, &c, t0 + (double)k * hs, t0 + (double)(k + 1u) * hs, xk, X_N,
			    hs);
		if (!all_finite(xk, X_N)) {
			unpack(x, s);
			s->t = t0 + (double)k * hs;
			return GYR_PLANT_EDIVERGED;
		}
		memcpy(x, xk, sizeof x);
	}
	unpack(x, s);
	s->t = t0 + h;
	return GYR_PLANT_OK;
}

/* ------------------------------------------------------------------ */
/* noise                                                               */

void gyr_plant_rng_seed(struct gyr_plant_rng *r, uint64_t seed)
{
	if (r == NULL)
		return;
	r->s = seed;
	r->spare = 0.0;
	r->have_spare = 0;
}

/* splitmix64 (Steele, Lea, Flood 2014). */
uint64_t gyr_plant_rng_u64(struct gyr_plant_rng *r)
{
	uint64_t z;

	if (r == NULL)
		return 0;
	r->s += UINT64_C(0x9E3779B97F4A7C15);
	z = r->s;
	z = (z ^ (z >> 30)) * UINT64_C(0xBF58476D1CE4E5B9);
	z = (z ^ (z >> 27)) * UINT64_C(0x94D049BB133111EB);
	return z ^ (z >> 31);
}

double gyr_plant_rng_uniform(struct gyr_plant_rng *r)
{
	if (r == NULL)
		return 0.0; /* as the header says of every draw */
	/* 53 random bits, shifted to (0, 1]. */
	return ((double)(gyr_plant_rng_u64(r) >> 11) + 1.0) *
	       (1.0 / 9007199254740992.0);
}

double gyr_plant_rng_normal(struct gyr_plant_rng *r)
{
	double u1, u2, rad;

	if (r == NULL)
		return 0.0;
	if (r->have_spare) {
		r->have_spare = 0;
		return r->spare;
	}
	u1 = gyr_plant_rng_uniform(r);
	u2 = gyr_plant_rng_uniform(r);
	rad = sqrt(-2.0 * log(u1));
	r->spare = rad * sin(2.0 * PLANT_PI * u2);
	r->have_spare = 1;
	return rad * cos(2.0 * PLANT_PI * u2);
}

/* ------------------------------------------------------------------ */
/* measurement, truth                                                  */

int gyr_plant_current(const struct gyr_plant_params *p,
                      const struct gyr_plant_state *s, double i[3])
{
	unsigned j;
	int rc;

	if (p == NULL || s == NULL || i == NULL)
		return GYR_PLANT_EINVAL;
	rc = gyr_plant_params_validate(p);
	if (rc != GYR_PLANT_OK)
		return rc;
	for (j = 0; j < 3u; j++)
		i[j] = rebalance_current(&p->gyro[j], s->beta[j], s->betadot[j],
		                         s->integ[j]);
	return GYR_PLANT_OK;
}

static double quantise(double x, double lsb)
{
	if (!(lsb > 0.0))
		return x;
	return lsb * round(x / lsb);
}

int gyr_plant_measure(const struct gyr_plant_params *p,
                      const struct gyr_plant_state *s,
                      const struct gyr_plant_meas_cfg *cfg,
                      struct gyr_plant_rng *rng, struct gyr_plant_meas *out)
{
	static const struct gyr_plant_meas_cfg ideal = { 0.0, 0.0, 0.0, 0.0 };
	struct gyr_plant_meas m;
	double i[3];
	unsigned j;
	int rc;

	if (p == NULL || s == NULL || out == NULL)
		return GYR_PLANT_EINVAL;
	if (cfg == NULL)
		cfg = &ideal;
	if (!nonneg(cfg->i_std) || !nonneg(cfg->gamma_std) ||
	    !nonneg(cfg->i_lsb) || !nonneg(cfg->gamma_lsb))
		return GYR_PLANT_EPARAM;
	if (rng == NULL && (cfg->i_std > 0.0 || cfg->gamma_std > 0.0))
		return GYR_PLANT_EINVAL;
	rc = gyr_plant_current(p, s, i);
	if (rc != GYR_PLANT_OK)
		return rc;
	for (j = 0; j < 3u; j++) {
		double ij = i[j];
		double gj = s->gamma[j];

		if (cfg->i_std > 0.0)
			ij += cfg->i_std * gyr_plant_rng_normal(rng);
		if (cfg->gamma_std > 0.0)
			gj += cfg->gamma_std * gyr_plant_rng_normal(rng);
		m.i[j] = quantise(ij, cfg->i_lsb);
		m.gamma[j] = quantise(gj, cfg->gamma_lsb);
		m.w_meas[j] = p->gyro[j].k_d * m.i[j] / p->gyro[j].H_nom;
	}
	*out = m;
	return GYR_PLANT_OK;
}

int gyr_plant_truth(const struct gyr_plant_params *p,
                    const struct gyr_plant_state *s,
                    const struct gyr_profile *prof,
                    struct gyr_plant_truth *out)
{
	struct gyr_plant_truth tr;
	double i[3];
	unsigned j;
	int rc;

	if (p == NULL || s == NULL || out == NULL)
		return GYR_PLANT_EINVAL;
	if (prof != NULL) {
		rc = gyr_profile_validate(prof);
		if (rc != GYR_PLANT_OK)
			return rc;
	}
	if (!state_ok(s))
		return GYR_PLANT_EINVAL;
	rc = gyr_plant_current(p, s, i);
	if (rc != GYR_PLANT_OK)
		return rc;
	memset(&tr, 0, sizeof tr);
	tr.t = s->t;
	body_eval(prof, s->t, tr.w, tr.dw);
	for (j = 0; j < 3u; j++) {
		const struct gyr_plant_gyro *g = &p->gyro[j];
		unsigned ai = gyr_plant_axis_in(j);
		unsigned ao = gyr_plant_axis_out(j);
		unsigned as = gyr_plant_axis_spin(j);
		double gd = s->gammadot[j];

		tr.gamma[j] = s->gamma[j];
		tr.gammadot[j] = gd;
		tr.M_O[j] = dist_torque(&p->dist[j], s->t);
		tr.x3[j] = tr.M_O[j] / p->motor[j].J + tr.dw[as];
		tr.i[j] = i[j];
		tr.w_meas[j] = g->k_d * i[j] / g->H_nom;
		tr.e_sf[j] = g->J_S * gd * tr.w[ai] / g->H_nom;
		tr.e_cross[j] = -(g->H + g->J_S * gd) * tr.w[as] *
		                (g->theta_O + s->beta[j]) / g->H_nom;
		tr.e_out[j] = g->J_O * tr.dw[ao] / g->H_nom;
		tr.e_spin[j] = g->J_S * g->theta_R * tr.dw[as] / g->H_nom;
		tr.e_h[j] = (g->H - g->H_nom) * tr.w[ai] / g->H_nom;
	}
	*out = tr;
	return GYR_PLANT_OK;
}
