/* gyr_eval.c - offline closed-loop evaluation of the block (see gyr_eval.h). */
#include "gyr_eval.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "gyr_can.h"
#include "gyr_comp.h"
#include "gyr_loop.h"

#define EVAL_PI 3.14159265358979323846

/* The measurement noise (gyr_eval_noise): std, and SENSOR's LSBs. */
#define NOISE_I_STD     2.0e-6 /* A, = 2.7e-5 rad/s of rate */
#define NOISE_GAMMA_STD 2.0e-5 /* rad, phase-detector noise of the hunting angle */
#define NOISE_I_LSB     1.0e-9 /* A, SENSOR.tr_current LSB */
#define NOISE_GAMMA_LSB 1.0e-7 /* rad, SENSOR.gamma LSB */

void gyr_eval_noise(bool quantise, struct gyr_plant_meas_cfg *m)
{
	m->i_std = NOISE_I_STD;
	m->gamma_std = NOISE_GAMMA_STD;
	m->i_lsb = quantise ? NOISE_I_LSB : 0.0;
	m->gamma_lsb = quantise ? NOISE_GAMMA_LSB : 0.0;
}

/* ---- scenarios ---- */

static const struct gyr_eval_scenario scenarios[] = {
	{ "paper", "0.12 cN cm step on every motor at t = 0, body at rest", 2.0, true },
	{ "rest", "body at rest, no disturbance (noise floor)", 1.5, true },
	{ "manoeuvre", "3-axis manoeuvre, 1 rad/s, ramps 0.5 s from t = 0.5 s; friction", 3.5,
	  true },
	{ "vibration", "sines 5/12/20 Hz on xi/eta/zeta (w' 2.5 rad/s^2); motor ripple", 3.0,
	  false },
	{ "combined", "manoeuvre + vibration + motor steps at 1, 2, 3 s", 4.0, false },
	{ "scale", "constant rate (1, -0.6, 0.8) rad/s; 0.12 cN cm motor steps at 0.6 s", 2.0,
	  true },
	{ "steps", "0.3 rad/s rate steps (40 ms ramps) about xi, eta, zeta in turn", 4.2, true },
	{ "sine1", "1 Hz sines on every axis, w' 2.5 rad/s^2, phases 0, 120, 240 deg", 3.5,
	  false },
	{ "sine2", "2 Hz sines on every axis, w' 2.5 rad/s^2", 2.5, false },
	{ "sine5", "5 Hz sines on every axis, w' 2.5 rad/s^2", 2.0, false },
	{ "sine10", "10 Hz sines on every axis, w' 2.5 rad/s^2", 2.0, false },
	{ "sine20", "20 Hz sines on every axis, w' 2.5 rad/s^2", 2.0, false },
};
#define N_SCENARIOS (sizeof scenarios / sizeof scenarios[0])

unsigned gyr_eval_scenario_count(void)
{
	return (unsigned)N_SCENARIOS;
}

const struct gyr_eval_scenario *gyr_eval_scenario_at(unsigned i)
{
	return i < N_SCENARIOS ? &scenarios[i] : NULL;
}

const struct gyr_eval_scenario *gyr_eval_scenario_find(const char *name)
{
	for (unsigned i = 0; name && i < N_SCENARIOS; i++)
		if (!strcmp(scenarios[i].name, name))
			return &scenarios[i];
	return NULL;
}

/* The constants of sim/gyrosim.c's scenarios (docs/gyrosim.md). */
static const double vib_hz[3] = { 5.0, 12.0, 20.0 };
static const double vib_amp[3] = { 0.08, 0.033, 0.02 };
static const double ripple_amp = 0.02;
static const double ripple_hz[3] = { 10.0, 13.0, 16.0 };
static const double phase3[3] = { 0.0, 2.0943951023931957, 4.1887902047863905 };
static const double friction[3] = { 0.010, 0.012, 0.008 };
static const double comb_step_amp[3] = { 0.12, -0.08, 0.10 };
static const double comb_step_t[3] = { 1.0, 2.0, 3.0 };
/* scale: body rate, motor step time */
static const double scale_w[3] = { 1.0, -0.6, 0.8 };
#define SCALE_STEP_T 0.6
/* steps: rate, ramp, start times (the returns 1.8 s later) */
#define STEPS_RATE 0.3
#define STEPS_RAMP 0.04
static const double steps_t[3] = { 0.6, 1.2, 1.8 };
/* sines: peak acceleration */
#define SINE_DW 2.5

/* Sines of peak acceleration dw at f Hz on every axis, phases 0/120/240 deg. */
static int sines(struct gyr_profile *prof, double f, double dw)
{
	int rc = GYR_PLANT_OK;

	for (unsigned a = 0; a < 3 && rc == GYR_PLANT_OK; a++)
		rc = gyr_profile_add_sine(prof, a, dw / (2.0 * EVAL_PI * f), f, phase3[a]);
	return rc;
}

static const struct gyr_eval_scenario custom_sine = {
	"sine", "sines at sine_hz on every axis, peak w' sine_dw, phases 0, 120, 240 deg", 0.0,
	false
};

int gyr_eval_sine_setup(double f_hz, double dw, double rate_hz, struct gyr_plant_params *p,
			struct gyr_profile *prof)
{
	int rc;

	if (!p || !prof || !(rate_hz > 0.0) || !(f_hz > 0.0) || !(f_hz < 0.5 * rate_hz) ||
	    !(dw > 0.0) || !isfinite(dw) || gyr_plant_params_default(p) != 0 ||
	    gyr_profile_init(prof, NULL) != 0)
		return GYR_EVAL_EINVAL;
	rc = sines(prof, f_hz, dw);
	for (unsigned j = 0; j < 3; j++)
		p->dist[j].friction = friction[j];
	if (rc == GYR_PLANT_OK)
		rc = gyr_profile_validate(prof);
	return rc == GYR_PLANT_OK ? GYR_EVAL_OK : GYR_EVAL_EINVAL;
}

double gyr_eval_sine_duration(double f_hz)
{
	return 0.5 + fmax(1.5, 3.0 / f_hz);
}

static double on_grid(double t, double rate_hz)
{
	return floor(t * rate_hz + 0.5) / rate_hz;
}

int gyr_eval_scenario_setup(const char *name, double rate_hz, struct gyr_plant_params *p,
			    struct gyr_profile *prof)
{
	const struct gyr_eval_scenario *sc = gyr_eval_scenario_find(name);
	bool man = false, vib = false, fric = true;
	int rc = GYR_PLANT_OK;

	if (!sc || !p || !prof || !(rate_hz > 0.0) || gyr_plant_params_default(p) != 0 ||
	    gyr_profile_init(prof, NULL) != 0)
		return GYR_EVAL_EINVAL;
	if (!strcmp(name, "paper") || !strcmp(name, "rest")) {
		fric = false;
		for (unsigned j = 0; j < 3 && name[0] == 'p'; j++) {
			p->dist[j].step_amp = GYR_MOTOR_PAPER_STEP_M;
			p->dist[j].step_time = 0.0;
		}
	} else if (!strcmp(name, "manoeuvre")) {
		man = true;
	} else if (!strcmp(name, "vibration")) {
		vib = true;
		fric = false;
	} else if (!strcmp(name, "combined")) {
		man = vib = true;
		for (unsigned j = 0; j < 3; j++) {
			p->dist[j].step_amp = comb_step_amp[j];
			p->dist[j].step_time = on_grid(comb_step_t[j], rate_hz);
		}
	} else if (!strcmp(name, "scale")) {
		rc = gyr_profile_init(prof, scale_w);
		for (unsigned j = 0; j < 3; j++) {
			p->dist[j].step_amp = GYR_MOTOR_PAPER_STEP_M;
			p->dist[j].step_time = on_grid(SCALE_STEP_T, rate_hz);
		}
	} else if (!strcmp(name, "steps")) {
		for (unsigned a = 0; a < 3 && rc == GYR_PLANT_OK; a++) {
			rc = gyr_profile_add_step(prof, a, STEPS_RATE, steps_t[a], STEPS_RAMP);
			if (rc == GYR_PLANT_OK)
				rc = gyr_profile_add_step(prof, a, -STEPS_RATE, steps_t[a] + 1.8,
							  STEPS_RAMP);
		}
	} else { /* sineF */
		rc = sines(prof, strtod(name + 4, NULL), SINE_DW);
	}
	if (rc == GYR_PLANT_OK && man)
		rc = gyr_profile_add_manoeuvre(prof, 0.5, 1.0, 0.5);
	for (unsigned a = 0; vib && a < 3 && rc == GYR_PLANT_OK; a++)
		rc = gyr_profile_add_sine(prof, a, vib_amp[a], vib_hz[a], 0.0);
	for (unsigned j = 0; j < 3; j++) {
		if (fric || man)
			p->dist[j].friction = friction[j];
		if (vib) {
			p->dist[j].ripple_amp = ripple_amp;
			p->dist[j].ripple_hz = ripple_hz[j];
			p->dist[j].ripple_phase = phase3[j];
		}
	}
	if (rc == GYR_PLANT_OK)
		rc = gyr_plant_params_validate(p);
	if (rc == GYR_PLANT_OK)
		rc = gyr_profile_validate(prof);
	return rc == GYR_PLANT_OK ? GYR_EVAL_OK : GYR_EVAL_EINVAL;
}

/* ---- evaluation ---- */

void gyr_eval_config_default(struct gyr_eval_config *cfg)
{
	struct gyr_plant_params p;

	memset(cfg, 0, sizeof *cfg);
	gyr_loop_config_default(&cfg->loop);
	gyr_plant_params_default(&p);
	for (unsigned j = 0; j < 3; j++)
		cfg->plant[j] = p.motor[j];
	cfg->substeps = 10;
	cfg->noise = true;
	cfg->seed = 1;
	cfg->duration_s = 0.0;
	cfg->skip_s = 0.5;
	cfg->circuit = true;
	cfg->mc_draws = 20;
	cfg->n_levels = 2;
	cfg->level[0] = 0.1;
	cfg->level[1] = 0.2;
	cfg->stall_ch = 0;
	cfg->stall_ticks = 0;
	cfg->stall_at_s = 0.0;
	cfg->sine_hz = 5.0;
	cfg->sine_dw = SINE_DW;
}

struct acc {
	double s2, peak;
	unsigned n;
};

static void acc_add(struct acc *a, double e)
{
	a->s2 += e * e;
	a->peak = fmax(a->peak, fabs(e));
	a->n++;
}

static struct gyr_eval_stat acc_stat(const struct acc *a)
{
	struct gyr_eval_stat s = { 0.0, 0.0 };

	if (a->n > 0) {
		s.rms = sqrt(a->s2 / (double)a->n);
		s.peak = a->peak;
	}
	return s;
}

/* What one closed-loop run yields. */
struct run {
	struct acc rate_raw[3], rate_pub[3], rate_true[3];
	struct acc term_true[GYR_EVAL_NTERMS][3], term_res[GYR_EVAL_NTERMS][3];
	struct acc accel_err[3], accel_true[3];
	double gd_peak[3];
	double friction_est[3], friction_true[3];
	uint64_t clamped;
	double post_peak_gamma;  /* the second after a stall */
	struct acc post_rate[3], post_gamma;
};

struct setup {
	const struct gyr_eval_config *cfg;
	const struct gyr_eval_scenario *sc;
	struct gyr_plant_params p;
	struct gyr_profile prof;
	uint64_t n_ticks;
};

static double term_of(const struct gyr_plant_truth *tr, unsigned t, unsigned j)
{
	const double *v[GYR_EVAL_NTERMS] = { tr->e_sf, tr->e_cross, tr->e_out, tr->e_spin,
					     tr->e_h };
	return v[t][j];
}

static double pred_of(const struct gyr_comp_out *c, unsigned t, unsigned j)
{
	const double *v[GYR_EVAL_NTERMS] = { c->e_sf, c->e_cross, c->e_out, c->e_spin, c->e_h };
	return v[t][j];
}

/* One run: mode NONE / ALGORITHMIC / CIRCUIT, control on or off, the
 * observer's model (NULL: the configured one). */
static int run_once(const struct setup *su, enum gyr_comp_mode mode, bool control,
		    const struct gyr_motor_params *model, struct run *r, char *why,
		    size_t why_len)
{
	const struct gyr_eval_config *cfg = su->cfg;
	const struct gyr_plant_params *p = &su->p;
	struct gyr_plant_meas_cfg noise;
	struct gyr_loop_config lc;
	struct gyr_loop lp;
	struct gyr_loop_output out;
	struct gyr_plant_state st;
	struct gyr_plant_input in;
	struct gyr_plant_rng rng;
	double rate_hz = cfg->loop.rate_hz, h = 1.0 / rate_hz, win_sum[3] = { 0.0, 0.0, 0.0 };
	unsigned win_n = 0;
	uint64_t stall_k0 = (uint64_t)llround(cfg->stall_at_s * rate_hz);
	uint64_t stall_k1 = stall_k0 + cfg->stall_ticks;
	int rc;

	gyr_eval_noise(false, &noise);

	memset(r, 0, sizeof *r);
	lc = cfg->loop;
	lc.stale_after_s = 1.5 * h;
	if (lc.hold_max_s < lc.stale_after_s)
		lc.hold_max_s = lc.stale_after_s;
	lc.comp.mode = mode;
	lc.comp.settle_ticks = (uint32_t)lround(0.2 * rate_hz);
	lc.comp.window_ticks = (uint32_t)lround(0.3 * rate_hz);
	lc.comp.friction_mode = su->sc->friction_startup ? GYR_COMP_FRICTION_STARTUP
							 : GYR_COMP_FRICTION_CONFIG;
	for (unsigned j = 0; j < 3; j++) {
		const struct gyr_plant_gyro *g = &p->gyro[j];

		if (model)
			lc.spec[j].model = model[j];
		lc.H_nom[j] = g->H_nom;
		lc.k_d[j] = g->k_d;
		lc.comp.gyro[j].H = g->H;
		lc.comp.gyro[j].J_S = g->J_S;
		lc.comp.gyro[j].J_O = g->J_O;
		lc.comp.gyro[j].theta_O = g->theta_O;
		lc.comp.gyro[j].theta_R = g->theta_R;
		lc.comp.friction_x3[j] = p->dist[j].friction / p->motor[j].J;
	}
	rc = gyr_loop_init(&lp, &lc, why, why_len);
	if (rc != GYR_OK)
		return GYR_EVAL_EDESIGN;
	gyr_plant_state_init(&st, 0.0);
	memset(&in, 0, sizeof in);
	gyr_plant_rng_seed(&rng, cfg->seed);
	for (uint64_t k = 0; k < su->n_ticks; k++) {
		uint64_t now = (uint64_t)llround((double)k * 1e9 / rate_hz);
		struct gyr_plant_meas m;
		struct gyr_plant_truth tr;
		double t = (double)k * h;

		st.t = t;
		rc = gyr_plant_measure(p, &st, cfg->noise ? &noise : NULL, &rng, &m);
		if (rc == GYR_PLANT_OK)
			rc = gyr_plant_truth(p, &st, &su->prof, &tr);
		if (rc != GYR_PLANT_OK)
			break;
		for (unsigned j = 0; j < 3; j++) {
			struct gyr_can_sensor s = { m.i[j], m.gamma[j], (uint8_t)(k & 0xFFu) };
			struct gyr_can_frame f;

			if (gyr_can_encode_sensor(NULL, j, &s, &f) < 0)
				return GYR_EVAL_EPLANT;
			if (j == cfg->stall_ch && k >= stall_k0 && k < stall_k1)
				continue; /* the sensor is silent */
			gyr_loop_rx(&lp, &f, now);
		}
		gyr_loop_step(&lp, now, &out);
		for (unsigned i = 0; i < out.n_frames; i++) {
			struct gyr_can_msg msg;

			if (gyr_can_decode(NULL, &out.frames[i], &msg) == 0)
				gyr_can_msg_currents(&msg, in.I_ctl, in.i_corr);
		}
		if (!control)
			in.I_ctl[0] = in.I_ctl[1] = in.I_ctl[2] = 0.0;
		else if (cfg->tick_fn && !model && mode == GYR_COMP_ALGORITHMIC)
			cfg->tick_fn(cfg->tick_ctx, &out);
		for (unsigned j = 0; j < 3; j++)
			r->gd_peak[j] = fmax(r->gd_peak[j], fabs(tr.gammadot[j]));
		if (cfg->stall_ticks && k >= stall_k1 && (double)(k - stall_k1) < rate_hz) {
			r->post_peak_gamma = fmax(r->post_peak_gamma, fabs(tr.gamma[cfg->stall_ch]));
			acc_add(&r->post_gamma, tr.gamma[cfg->stall_ch]);
			for (unsigned a = 0; a < 3; a++)
				acc_add(&r->post_rate[a], out.rate[a] - tr.w[a]);
		}
		if (k >= lc.comp.settle_ticks && win_n < lc.comp.window_ticks) {
			for (unsigned j = 0; j < 3; j++)
				win_sum[j] += tr.M_O[j] / p->motor[j].J;
			win_n++;
		}
		if (t >= cfg->skip_s - 0.5 * h) {
			for (unsigned a = 0; a < 3; a++) {
				acc_add(&r->rate_raw[a], out.rate_uncorrected[a] - tr.w[a]);
				acc_add(&r->rate_pub[a], out.rate[a] - tr.w[a]);
				acc_add(&r->rate_true[a], tr.w[a]);
				acc_add(&r->accel_err[a], out.accel[a] - tr.dw[a]);
				acc_add(&r->accel_true[a], tr.dw[a]);
			}
			for (unsigned q = 0; q < GYR_EVAL_NTERMS; q++)
				for (unsigned j = 0; j < 3; j++) {
					acc_add(&r->term_true[q][j], term_of(&tr, q, j));
					acc_add(&r->term_res[q][j],
						term_of(&tr, q, j) - pred_of(&out.comp, q, j));
				}
		}
		rc = gyr_plant_step(p, &st, &in, &su->prof, h, cfg->substeps);
		if (rc != GYR_PLANT_OK)
			break;
	}
	if (rc != GYR_PLANT_OK) {
		if (why)
			snprintf(why, why_len, "plant failed (%s) in scenario %s", gyr_strerror(rc),
				 su->sc->name);
		return GYR_EVAL_EPLANT;
	}
	for (unsigned j = 0; j < 3; j++) {
		r->friction_est[j] = lp.comp.friction[j];
		r->friction_true[j] = su->sc->friction_startup && win_n
					      ? win_sum[j] / (double)win_n
					      : p->dist[j].friction / p->motor[j].J;
	}
	r->clamped = lp.n.icorr_clamped;
	return GYR_EVAL_OK;
}

static void spread_add(struct gyr_eval_spread *s, double v, unsigned n_before)
{
	if (n_before == 0) {
		s->mean = s->min = s->max = v;
		return;
	}
	s->mean += (v - s->mean) / (double)(n_before + 1);
	s->min = fmin(s->min, v);
	s->max = fmax(s->max, v);
}

static double ratio(double a, double b)
{
	return b > 0.0 ? a / b : (double)NAN;
}

int gyr_eval_run(const struct gyr_eval_config *cfg, const char *scenario,
		 struct gyr_eval_result *res, char *why, size_t why_len)
{
	struct setup su;
	struct run r;
	double dur;
	int rc;

	if (!cfg || !res || !(cfg->loop.rate_hz > 0.0) || !isfinite(cfg->loop.rate_hz) ||
	    cfg->substeps < 1 || cfg->substeps > GYR_PLANT_MAX_SUBSTEPS ||
	    cfg->n_levels > GYR_EVAL_MAX_LEVELS || !(cfg->duration_s >= 0.0) ||
	    !(cfg->skip_s >= 0.0) || !isfinite(cfg->duration_s) || cfg->stall_ch > 2u ||
	    !(cfg->stall_at_s >= 0.0) || !isfinite(cfg->stall_at_s)) {
		if (why)
			snprintf(why, why_len, "evaluation settings out of range");
		return GYR_EVAL_EINVAL;
	}
	memset(res, 0, sizeof *res);
	su.cfg = cfg;
	if (scenario && !strcmp(scenario, custom_sine.name)) {
		su.sc = &custom_sine;
		if (gyr_eval_sine_setup(cfg->sine_hz, cfg->sine_dw, cfg->loop.rate_hz, &su.p,
					&su.prof) != GYR_EVAL_OK) {
			if (why)
				snprintf(why, why_len,
					 "sine: %g Hz, %g rad/s^2 out of range (0 < f < rate/2)",
					 cfg->sine_hz, cfg->sine_dw);
			return GYR_EVAL_EINVAL;
		}
	} else {
		su.sc = gyr_eval_scenario_find(scenario);
		if (!su.sc ||
		    gyr_eval_scenario_setup(scenario, cfg->loop.rate_hz, &su.p, &su.prof) != 0) {
			if (why)
				snprintf(why, why_len, "unknown scenario '%s'",
					 scenario ? scenario : "");
			return GYR_EVAL_EINVAL;
		}
	}
	for (unsigned j = 0; j < 3; j++)
		su.p.motor[j] = cfg->plant[j];
	if (gyr_plant_params_validate(&su.p) != GYR_PLANT_OK) {
		if (why)
			snprintf(why, why_len, "plant motor out of range");
		return GYR_EVAL_EINVAL;
	}
	dur = su.sc == &custom_sine ? gyr_eval_sine_duration(cfg->sine_hz) : su.sc->duration_s;
	if (cfg->duration_s > 0.0)
		dur = cfg->duration_s;
	su.n_ticks = (uint64_t)llround(dur * cfg->loop.rate_hz) + 1u;
	res->sc = su.sc;

	/* OPEN */
	rc = run_once(&su, GYR_COMP_NONE, false, NULL, &r, why, why_len);
	if (rc != GYR_EVAL_OK)
		return rc;
	res->samples = r.rate_raw[0].n;
	for (unsigned a = 0; a < 3; a++) {
		res->rate_err[GYR_EVAL_OPEN][a] = acc_stat(&r.rate_raw[a]);
		res->rate_true[a] = acc_stat(&r.rate_true[a]);
		res->accel_true[a] = acc_stat(&r.accel_true[a]);
		res->gammadot_peak[0][a] = r.gd_peak[a];
		for (unsigned q = 0; q < GYR_EVAL_NTERMS; q++)
			res->term[GYR_EVAL_OPEN][q][a] = acc_stat(&r.term_true[q][a]);
	}
	/* CONTROL and ALGO: one closed loop (the algorithmic path does not act
	 * on the plant) */
	rc = run_once(&su, GYR_COMP_ALGORITHMIC, true, NULL, &r, why, why_len);
	if (rc != GYR_EVAL_OK)
		return rc;
	for (unsigned a = 0; a < 3; a++) {
		res->rate_err[GYR_EVAL_CONTROL][a] = acc_stat(&r.rate_raw[a]);
		res->rate_err[GYR_EVAL_ALGO][a] = acc_stat(&r.rate_pub[a]);
		res->accel_err[a] = acc_stat(&r.accel_err[a]);
		res->gammadot_peak[1][a] = r.gd_peak[a];
		res->friction_est[a] = r.friction_est[a];
		res->friction_true[a] = r.friction_true[a];
		res->after_stall.rate_err[a] = acc_stat(&r.post_rate[a]);
		for (unsigned q = 0; q < GYR_EVAL_NTERMS; q++) {
			res->term[GYR_EVAL_CONTROL][q][a] = acc_stat(&r.term_true[q][a]);
			res->term[GYR_EVAL_ALGO][q][a] = acc_stat(&r.term_res[q][a]);
		}
	}
	res->after_stall.samples = r.post_rate[0].n;
	res->after_stall.peak_gamma = r.post_peak_gamma;
	res->after_stall.rms_gamma = acc_stat(&r.post_gamma).rms;
	if (cfg->circuit) {
		rc = run_once(&su, GYR_COMP_CIRCUIT, true, NULL, &r, why, why_len);
		if (rc != GYR_EVAL_OK)
			return rc;
		for (unsigned a = 0; a < 3; a++) {
			res->rate_err[GYR_EVAL_CIRCUIT][a] = acc_stat(&r.rate_pub[a]);
			for (unsigned q = 0; q < GYR_EVAL_NTERMS; q++)
				res->term[GYR_EVAL_CIRCUIT][q][a] = acc_stat(&r.term_res[q][a]);
		}
		res->icorr_clamped = r.clamped;
	}
	/* robustness */
	res->n_levels = cfg->n_levels;
	res->draws = cfg->mc_draws;
	for (unsigned l = 0; l < cfg->n_levels; l++) {
		struct gyr_plant_rng mc;
		unsigned ok = 0;

		res->level[l] = cfg->level[l];
		gyr_plant_rng_seed(&mc, cfg->seed * 0x9E3779B97F4A7C15ull + l + 1u);
		for (unsigned d = 0; d < cfg->mc_draws; d++) {
			struct gyr_motor_params model[3];

			for (unsigned j = 0; j < 3; j++) {
				double *v[4] = { &model[j].J, &model[j].n, &model[j].m,
						 &model[j].chi };

				model[j] = cfg->loop.spec[j].model;
				for (unsigned q = 0; q < 4; q++) {
					double sgn = (gyr_plant_rng_u64(&mc) >> 63) ? 1.0 : -1.0;
					*v[q] *= 1.0 + sgn * cfg->level[l];
				}
			}
			if (run_once(&su, GYR_COMP_ALGORITHMIC, true, model, &r, NULL, 0) !=
			    GYR_EVAL_OK) {
				res->draws_failed[l]++;
				continue;
			}
			for (unsigned a = 0; a < 3; a++) {
				struct gyr_eval_stat b = acc_stat(&r.rate_raw[a]);
				struct gyr_eval_stat c = acc_stat(&r.rate_pub[a]);

				spread_add(&res->robust_open_algo[l][a],
					   ratio(res->rate_err[GYR_EVAL_OPEN][a].rms, c.rms), ok);
				spread_add(&res->robust_ctl_algo[l][a], ratio(b.rms, c.rms), ok);
				spread_add(&res->robust_accel_rms[l][a],
					   acc_stat(&r.accel_err[a]).rms, ok);
			}
			ok++;
		}
	}
	return GYR_EVAL_OK;
}
