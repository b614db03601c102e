/*
 * gyr_eval.h - offline evaluation of the whole block: gyr_plant and gyr_loop
 * in closed loop through the CAN codec's frames (SENSOR_j in, COMMAND_j out),
 * as gyrosim and gyrod run on the bus in lockstep, for one scenario.
 *
 * Pure: no I/O, no allocation (every run's state lives on the stack of
 * gyr_eval_run, about 10 kB), no clock.  Deterministic for a fixed seed.
 *
 * Runs per scenario (same noise sequence in each):
 *   OPEN     no motor control, no correction: rate = k_d i / H_nom
 *   CONTROL  observers and modal control, rate = k_d i / H_nom
 *   ALGO     the same closed loop, rates from the algorithmic compensation
 *   CIRCUIT  closed loop with the correction winding (comp_mode circuit)
 * and the robustness draws: ALGO with the observer's model (J*, n*, m*, chi*)
 * of every motor off the true values by exactly +-level (random signs).
 *
 * Statistics are taken over t >= skip_s (default 0.5 s: the start-up window
 * of the friction estimate); the hunting-rate peaks over the whole run.
 */
#ifndef GYR_EVAL_H
#define GYR_EVAL_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "gyr_loop.h"
#include "gyr_plant.h"

/* Return codes: the evaluation's block of gyr_err.h's one family. */
#define GYR_EVAL_OK       0
#define GYR_EVAL_EINVAL  (GYR_E_EVAL_BASE - 1) /* bad config or unknown scenario */
#define GYR_EVAL_EDESIGN (GYR_E_EVAL_BASE - 2) /* the loop refused its config */
#define GYR_EVAL_EPLANT  (GYR_E_EVAL_BASE - 3) /* the plant refused or diverged */

#define GYR_EVAL_MAX_LEVELS 4u

enum gyr_eval_run { GYR_EVAL_OPEN, GYR_EVAL_CONTROL, GYR_EVAL_ALGO, GYR_EVAL_CIRCUIT,
		    GYR_EVAL_NRUNS };
enum gyr_eval_term { GYR_EVAL_T_SF, GYR_EVAL_T_CROSS, GYR_EVAL_T_OUT, GYR_EVAL_T_SPIN, GYR_EVAL_T_H,
		     GYR_EVAL_NTERMS };

/* ---- scenarios ---- */

struct gyr_eval_scenario {
	const char *name;
	const char *what;       /* one line */
	double duration_s;      /* default length of an evaluation run */
	bool friction_startup;  /* no body acceleration and no motor transient in
	                           [0, 0.5 s): friction from the start-up window;
	                           otherwise from the config (the true friction) */
};

unsigned gyr_eval_scenario_count(void);
/* NULL when i >= count / the name is unknown. */
const struct gyr_eval_scenario *gyr_eval_scenario_at(unsigned i);
const struct gyr_eval_scenario *gyr_eval_scenario_find(const char *name);

/* Scenario "sine" (not in the list; gyr_eval_run with cfg->sine_hz,
 * sine_dw): sines of peak acceleration dw at f_hz on every axis, phases 0,
 * 120, 240 deg, the scenarios' bearing friction.  GYR_EVAL_OK or EINVAL
 * (f not in (0, rate/2), dw not > 0). */
int gyr_eval_sine_setup(double f_hz, double dw, double rate_hz, struct gyr_plant_params *p,
			struct gyr_profile *prof);
/* Its default run length: 0.5 s + max(1.5 s, 3 periods). */
double gyr_eval_sine_duration(double f_hz);

/* Plant parameters and body profile of a scenario (from
 * gyr_plant_params_default), disturbance step times on the tick grid of
 * rate_hz.  The one definition of every scenario: gyrosim --scenario and
 * gyroctl evaluate both call it (docs/gyrosim.md).
 * GYR_EVAL_OK or GYR_EVAL_EINVAL. */
int gyr_eval_scenario_setup(const char *name, double rate_hz, struct gyr_plant_params *p,
			    struct gyr_profile *prof);

/* The measurement noise of gyrosim --noise and of the evaluation, one
 * definition: std 2e-6 A of current (= 2.7e-5 rad/s of rate) and 2e-5 rad
 * of hunting angle (the phase detector); quantise: also rounded to
 * SENSOR's LSBs (1e-9 A, 1e-7 rad), as gyrosim sends them (the evaluation
 * hands the values to the loop without the codec: false). */
void gyr_eval_noise(bool quantise, struct gyr_plant_meas_cfg *m);

/* ---- evaluation ---- */

struct gyr_eval_config {
	/* The design under test (gyr_loop_config_default): the observer's
	 * model, forms, T, w0 per channel, loop.rate_hz, the compensation's
	 * acceleration source and filters (loop.comp.accel_mode, fuse_*,
	 * track_tau_s, use_*).  The evaluation sets the rest per run: comp.mode,
	 * the friction mode and window, the gyros' calibration (the plant's),
	 * stale_after_s / hold_max_s (1.5 periods). */
	struct gyr_loop_config loop;
	/* The true motor of each channel (gyr_plant_params_default's, the
	 * paper's): a model != plant is a mismatch under test. */
	struct gyr_motor_params plant[3];
	unsigned substeps;   /* plant RK4 substeps per period (10) */
	bool noise;          /* gyrosim --noise measurement noise (true) */
	uint64_t seed;       /* noise and Monte-Carlo seed (1) */
	double duration_s;   /* 0: the scenario's */
	double skip_s;       /* statistics from this time (0.5 s) */
	bool circuit;        /* also the CIRCUIT run (true) */
	unsigned mc_draws;   /* robustness draws per level (20; 0: none): the
	                        model (loop.spec[j].model) of every motor off by
	                        exactly +-level per parameter, random signs */
	unsigned n_levels;   /* <= GYR_EVAL_MAX_LEVELS (2) */
	double sine_hz;      /* scenario "sine": frequency, 0 < f < rate/2 (5) */
	double sine_dw;      /* scenario "sine": peak w' per axis, rad/s^2 (2.5) */
	double level[GYR_EVAL_MAX_LEVELS]; /* model errors (0.1, 0.2) */
	/* A sensor outage (gyrosim --fault stall): channel stall_ch sends no
	 * SENSOR frame for stall_ticks ticks from stall_at_s (0 ticks: none).
	 * The loop's restart after it follows loop.restart_x3_tau_s. */
	unsigned stall_ch, stall_ticks;
	double stall_at_s;
	/* Called at every tick of the CONTROL/ALGO run (the configured model)
	 * with the loop's output, after the step (NULL: none): what gyrod
	 * would log (gyroctl evaluate --log). */
	void (*tick_fn)(void *ctx, const struct gyr_loop_output *out);
	void *tick_ctx;
};

void gyr_eval_config_default(struct gyr_eval_config *cfg);

struct gyr_eval_stat {
	double rms, peak; /* over t >= skip_s */
};

struct gyr_eval_spread {
	double mean, min, max;
};

struct gyr_eval_result {
	const struct gyr_eval_scenario *sc;
	unsigned samples;                 /* ticks in the statistics */
	/* rate error (published - true body rate) per body axis */
	struct gyr_eval_stat rate_err[GYR_EVAL_NRUNS][3];
	struct gyr_eval_stat rate_true[3];
	/* per gyro j: OPEN/CONTROL the true term (gyr_plant_truth), ALGO/CIRCUIT
	 * the residual true - predicted (gyr_comp_out) */
	struct gyr_eval_stat term[GYR_EVAL_NRUNS][GYR_EVAL_NTERMS][3];
	/* acceleration estimate (X3 less friction) - true w', per body axis (ALGO) */
	struct gyr_eval_stat accel_err[3];
	struct gyr_eval_stat accel_true[3];
	double friction_est[3], friction_true[3]; /* M_O/J per motor at the end, rad/s^2 */
	/* hunting rate peaks per motor over the whole run, OPEN and CONTROL */
	double gammadot_peak[2][3];
	uint64_t icorr_clamped;           /* CIRCUIT */
	/* robustness, per level and body axis: OPEN rms / ALGO rms and
	 * CONTROL rms / ALGO rms over the draws, and the accel error rms */
	unsigned n_levels, draws, draws_failed[GYR_EVAL_MAX_LEVELS];
	double level[GYR_EVAL_MAX_LEVELS];
	struct gyr_eval_spread robust_open_algo[GYR_EVAL_MAX_LEVELS][3];
	struct gyr_eval_spread robust_ctl_algo[GYR_EVAL_MAX_LEVELS][3];
	struct gyr_eval_spread robust_accel_rms[GYR_EVAL_MAX_LEVELS][3];
	/* With a stall (CONTROL/ALGO run), over the second after it ends: the
	 * stalled motor's peak |gamma| and the published rates' error. */
	struct {
		unsigned samples;
		double peak_gamma, rms_gamma;
		struct gyr_eval_stat rate_err[3];
	} after_stall;
};

/* Evaluate one scenario.  GYR_EVAL_OK, or an error with the reason in why
 * (may be NULL).  A robustness draw whose plant diverges is counted in
 * draws_failed and left out of the spread. */
int gyr_eval_run(const struct gyr_eval_config *cfg, const char *scenario,
		 struct gyr_eval_result *res, char *why, size_t why_len);

#endif
