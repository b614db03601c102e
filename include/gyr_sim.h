/*
 * gyr_sim.h - the paper's single-motor experiment, offline (gyroctl simulate).
 *
 * Two runs of one gyromotor from zero initial conditions under a step
 * disturbance M at t = 0: without observer and control (open loop), and with
 * them.  Continuous mode integrates eq. (12) as the paper did (classical RK4,
 * fixed step).  Sampled mode runs the loop gyrod runs: the motor continuous
 * (RK4 sub-steps), the discrete observer and control (gyr_observer) at the
 * loop rate with the current held between ticks; it also integrates the
 * continuous closed loop beside it so the cost of sampling is measured in
 * the same run.
 *
 * Pure: no I/O, no allocation; rows go to a caller's callback.
 */
#ifndef GYR_SIM_H
#define GYR_SIM_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "gyr_design.h"
#include "gyr_motor.h"

struct gyr_sim_config {
	struct gyr_motor_params plant; /* the true motor */
	struct gyr_design_spec spec;   /* observer model, forms, T, w0 */
	double M;                      /* step disturbance at t = 0, cN*cm */
	double duration;               /* s, > 0 */
	double rate_hz;                /* 0: continuous eq. (12); > 0: sampled loop */
	double dt;                     /* continuous RK4 step, s */
	double out_dt;                 /* row spacing in continuous mode, s */
	unsigned substeps;             /* motor RK4 sub-steps per period (sampled) */
	double i_limit;                /* current limit, A; <= 0 for none */
	unsigned delay_ticks;          /* sampled: the motor gets each command this many
					  periods late (<= GYR_SIM_MAX_DELAY; 0 before) */
	unsigned skip_max;             /* sampled: each cycle comes a random 1..skip_max
					  periods after the last (a loop that falls
					  behind; 0 or 1: every period).  Not with
					  delay_ticks. */
	bool skip_fixed;               /* every step exactly skip_max periods after the
					  last (a loop running at rate / skip_max) */
	bool time_true;                /* with skips: the observer coasts the periods
					  skipped (gyrod's rule); false: it steps one
					  period a cycle whatever passed */
	bool stride_gain;              /* with time_true: it predicts over them with
					  the stride's own gain (gyr_observer_catch_up;
					  gyr_loop_config's stride_gain, the default);
					  false: it coasts them, one correction a step */
	uint64_t seed;                 /* of the skips (gyr_plant_rng, nonzero) */
	/* sampled: the periods at which the loop steps (a schedule a real loop
	 * kept, e.g. from gyrod's log), strictly increasing; before the first
	 * the motor gets 0 A and the observer has not started, after the last
	 * it steps every period.  NULL / 0: every period (or skip_max).  Not
	 * with delay_ticks or skip_max. */
	const uint32_t *schedule;
	size_t schedule_n;
};

#define GYR_SIM_MAX_DELAY 64

struct gyr_sim_row {
	double t;
	double gamma_ol, gammadot_ol;          /* open loop */
	double gamma, gammadot;                /* with observer and control */
	double gamma_est, gammadot_est, x3_est;
	double current;                        /* A */
};

struct gyr_sim_summary {
	double peak_gamma_ol, peak_gamma, ratio_gamma;
	double peak_gammadot_ol, peak_gammadot, ratio_gammadot;
	double x3_final;                       /* last X3 estimate, rad/s^2 */
	double settling_ol, settling;          /* 5% band about the final value, s */
	double sampling_error;  /* sampled mode: max |gamma - gamma_cont| / peak_gamma_cont */
	double periods_per_cycle; /* sampled mode: mean periods between steps */
	size_t rows;
};

typedef void (*gyr_sim_row_fn)(void *ctx, const struct gyr_sim_row *row);

/* The paper's inputs: paper motor as plant and model, M = 0.12, 1 s,
 * continuous with dt = 1e-5 s, rows every 1 ms, 10 sub-steps, no limit. */
void gyr_sim_config_default(struct gyr_sim_config *cfg);

/* Run; row may be NULL.  GYR_OK, or an error from the design (why says). */
int gyr_sim_paper(const struct gyr_sim_config *cfg, gyr_sim_row_fn row, void *ctx,
		  struct gyr_sim_summary *sum, char *why, size_t why_len);

#endif
