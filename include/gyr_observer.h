/*
 * gyr_observer.h - the per-channel discrete observer and modal control that
 * run in the cycle: one call a period, constant time, no allocation, no I/O.
 *
 * Timing convention (the sampled-data loop): at tick k the sample gamma[k]
 * arrives; the command I[k] = sat(p1 x1[k] + p2 x2[k]) is computed from the
 * estimate held since the last tick and applied (held) over [t_k, t_k+1);
 * then the estimate is advanced with gamma[k] and the APPLIED I[k]:
 *   x[k+1] = ad x[k] + by gamma[k] + bi I[k].
 * Feeding the saturated current back into the observer is what keeps the
 * estimates true when the current limit is hit (the observer-form
 * anti-windup): the model sees the current the motor really got.
 * Without a sample, the model alone predicts: x[k+1] = am x[k] + bm I[k].
 *
 * Time-true steps: when the loop did not run for n periods (an overrun, a
 * stalled host), the motor got the last command for all of them.  Before
 * the next step the observer catches up on them (gyr_observer_catch_up),
 * so its time base stays the plant's.  When the last step had a sample,
 * it predicts from that step over the whole stride k = n + 1 with the
 * stride's own gain,
 *   x <- am^k x_last + S(k) I + lk[k] (gamma_last - x1_last),
 * so the estimate converges as fast in time as at one step a period (the
 * one-period step followed by n periods of coasting would correct once per
 * k periods: k times slower, the first swing of a loop that falls behind
 * then goes undamped).  Past GYR_DESIGN_MAX_STRIDE, or without a sample,
 * it coasts the rest on the model, x <- am^n x + S(n) I
 * (gyr_observer_coast).  The cost is at most 2 GYR_COAST_BITS small
 * products: n is composed from the precomputed powers am^(2^i), S(2^i).
 *
 * Inhibit (the supervisor's safe output): the command applied is 0 A
 * whatever the estimate, and the observer is fed that 0 A, the current the
 * motor really gets, so its estimates stay true while the output is safe.
 */
#ifndef GYR_OBSERVER_H
#define GYR_OBSERVER_H

#include <stdbool.h>

#include "gyr_design.h"

struct gyr_observer {
	struct gyr_discrete d;
	double i_limit;     /* |I| limit, A, > 0 (INFINITY for none) */
	double x[3];        /* estimates: gamma (rad), gamma' (rad/s), X3 = M/J (rad/s^2) */
	double innovation;  /* gamma[k] - x1[k] of the last update, rad */
	bool inhibit;       /* apply 0 A (the supervisor's safe output) */
	double excite;      /* A added to the command before the limit (the
	                       identification excitation, set by gyr_loop each
	                       tick; 0 normally).  The observer is fed the sum,
	                       the current the motor gets. */
	/* the last step's estimate and sample, for the next catch-up (valid
	 * after gyr_observer_step, until anything else moves the estimate) */
	bool last_ok;
	double last_x[3], last_gamma;
};

struct gyr_observer_out {
	double current;    /* applied (saturated) command I[k], A */
	bool saturated;    /* the unsaturated command exceeded i_limit */
	double x[3];       /* estimates at tick k (before the advance) */
	double innovation; /* gamma[k] - x1[k], rad (0 when predicting) */
};

/* Zero estimates, copy the discrete design.  i_limit <= 0 or NaN -> no limit. */
void gyr_observer_init(struct gyr_observer *obs, const struct gyr_discrete *d, double i_limit);

/* Swap in a new discrete design between cycles, keeping the estimates. */
void gyr_observer_set_design(struct gyr_observer *obs, const struct gyr_discrete *d);

/* One tick with a measurement gamma (rad).  Writes out; returns out->current. */
double gyr_observer_step(struct gyr_observer *obs, double gamma, struct gyr_observer_out *out);

/* One tick with no measurement: command from the estimate, the model predicts. */
double gyr_observer_predict(struct gyr_observer *obs, struct gyr_observer_out *out);

/* Coast n periods (0 < n < 2^GYR_COAST_BITS; larger n are clamped) on the
 * model under the held current i_held (A):  x <- am^n x + S(n) i_held. */
void gyr_observer_coast(struct gyr_observer *obs, unsigned long n, double i_held);

/* The n periods (n >= 1) the loop missed since the last step, the motor
 * holding i_held (A, the current that step applied): the stride's
 * predictor from the last step's sample (see above), or the coast when
 * that step had none or the stride's gain is NaN.  n = 0 does nothing. */
void gyr_observer_catch_up(struct gyr_observer *obs, unsigned long n, double i_held);

/* Zero the estimates (after a divergence). */
void gyr_observer_reset(struct gyr_observer *obs);

#endif
