/*
 * gyr_design.h - per-gyromotor design: observer gains k1..k3 and modal
 * control gains p1, p2 from standard forms (paper eqs. 16-23), a general
 * Ackermann pole placement, and the zero-order-hold discretisation that the
 * daemon runs at its loop period h, with the check that the sampled loop is
 * stable with margin.
 *
 * Pure: no I/O, no allocation.  Units are the paper's (cN*cm, s, rad, A).
 * Design functions run at start-up or on a reload, never in the cycle.
 *
 * The observer (paper eq. 12) estimates X1 = gamma, X2 = gamma' and
 * X3 = M/J from the measured gamma and the applied current I:
 *   X1o' = X2o + k1 (gamma - X1o)
 *   X2o' = X3o - (n* /J*) X2o - (m* /J*) X1o - (chi* /J*) I + k2 (gamma - X1o)
 *   X3o' = k3 (gamma - X1o)
 * and the control is I = p1 X1o + p2 X2o.  The observer error polynomial is
 *   s^3 + (n* /J* + k1) s^2 + ((m* + n* k1)/J* + k2) s + k3          (eq. 18)
 * so for a wanted monic s^3 + a2 s^2 + a1 s + a0:
 *   k1 = a2 - n* /J*,  k2 = a1 - (m* + n* k1)/J*,  k3 = a0.
 * With the paper's form (a2, a1, a0) = (4/T, 8/T^2, 8/T^3) this gives
 *   k2 = 8/T^2 - m* /J* - 4 n* /(T J*) + n*^2/J*^2.
 * NOTE: the paper prints "- n^2/J^2" in k2 (eq. 20).  Expanding eq. 18 gives
 * "+ n^2/J^2"; the printed sign moves the poles off the standard form.  This
 * code implements the derived sign (docs/design.md).
 * The control closes the model's loop to s^2 + c1 s + c0 (eq. 22-23):
 *   p1 = (c0 J* - m*)/chi*,  p2 = (c1 J* - n*)/chi*.
 */
#ifndef GYR_DESIGN_H
#define GYR_DESIGN_H


#include <stddef.h>

#include "gyr_mat.h"
#include "gyr_motor.h"
#include "gyr_poly.h"

/* What one channel is designed from. */
struct gyr_design_spec {
	struct gyr_motor_params model; /* the observer's model J*, n*, m*, chi* */
	enum gyr_form observer_form;   /* 3rd order; default GYR_FORM_PAPER */
	double T;                      /* observer time constant, s, > 0 */
	enum gyr_form control_form;    /* 2nd order; default GYR_FORM_BINOMIAL */
	double w0;                     /* control natural frequency, rad/s, > 0 */
};

struct gyr_gains {
	double k1, k2, k3; /* observer gains: 1/s, 1/s^2, 1/s^3 */
	double p1;         /* A/rad */
	double p2;         /* A*s/rad */
	double _Complex observer_poles[3]; /* roots of the observer's form, sorted */
	double _Complex control_poles[2];  /* roots of the control's form, sorted */
};

/* The paper's run: J = 0.03, n = 0.2, m = 12, chi = 1, paper form, T = 0.05 s,
 * binomial control, w0 = 50 rad/s. */
void gyr_design_spec_default(struct gyr_design_spec *spec);

/* Gains of spec.  On a non-physical spec (J <= 0, n < 0, m <= 0, chi = 0, T or
 * w0 <= 0, NaN/Inf, a form of the wrong order) returns GYR_EINVAL and writes a
 * reason into why (may be NULL); gains is then untouched.  GYR_OK otherwise. */
int gyr_design_gains(const struct gyr_design_spec *spec, struct gyr_gains *gains,
		     char *why, size_t why_len);

/* Ackermann's formula.  State feedback: the 1 x n row k with
 * det(sI - (A - b k)) = poly, for a (n x n), b (n x 1), poly monic of degree n.
 * Observer: the n x 1 column l with det(sI - (A - l c)) = poly, c (1 x n).
 * GYR_ESINGULAR when (A, b) is not controllable / (A, c) not observable. */
int gyr_ackermann(const struct gyr_mat *a, const struct gyr_mat *b, const double *poly,
		  struct gyr_mat *k);
int gyr_ackermann_observer(const struct gyr_mat *a, const struct gyr_mat *c, const double *poly,
			   struct gyr_mat *l);

/* The observer's continuous model of spec: a (3x3) and b (3x1, the current
 * input) of the augmented state [gamma, gamma', M/J], c = [1 0 0]. */
void gyr_design_model(const struct gyr_motor_params *model, struct gyr_mat *a, struct gyr_mat *b,
		      struct gyr_mat *c);

/* Limits of the discretisation check. */
#define GYR_DESIGN_MAX_WH     0.5 /* h * max|pole| must not exceed this */
#define GYR_DESIGN_MIN_MARGIN 0.5 /* rho <= exp(-margin * h * min|Re pole|) */

/* The discrete observer and control at period h, exact for inputs held over
 * the period (zero-order hold):
 *   x[k+1] = ad x[k] + by gamma[k] + bi I[k],   ad = exp((A - l c) h),
 * [by bi] = integral_0^h exp((A - l c) t) dt [l b].  The model alone (no
 * measurement), for predicting through a missing sample:
 *   x[k+1] = am x[k] + bm I[k],  am = exp(A h).
 * The sampled-data loop of the model's motor (continuous, ZOH current) with
 * this observer and control has 5 poles z_i; rho = max|z_i|. */
#define GYR_DESIGN_MAX_STRIDE 64 /* the longest step with its own observer gain */
#define GYR_COAST_BITS 20 /* coasts of up to 2^20 - 1 periods (17 min at 1 kHz) */
struct gyr_discrete {
	double h;          /* s */
	double ad[3][3], by[3], bi[3];
	double am[3][3], bm[3];
	/* The model over 2^i periods under a held current, for coasting over
	 * periods the loop did not run (gyr_observer_coast):
	 *   am_pow[i] = exp(A 2^i h),  bm_pow[i] = integral_0^{2^i h} exp(A t) dt b,
	 * each from its own matrix exponential (not by squaring). */
	double am_pow[GYR_COAST_BITS][3][3], bm_pow[GYR_COAST_BITS][3];
	/* The observer over a step that comes k periods after the last, 2 <= k
	 * <= GYR_DESIGN_MAX_STRIDE (gyr_observer_catch_up): a predictor from
	 * that step's estimate x and sample gamma,
	 *   x <- am^k x + S(k) I + lk[k] (gamma - x1),
	 * lk[k] placing the eigenvalues of am^k - lk[k] c at exp(s_i k h), s_i
	 * the observer's continuous poles (Ackermann on exp(A k h)).  Its error
	 * then decays over the k periods as the design's does, where the
	 * one-period step followed by k - 1 periods of coasting corrects once
	 * for k periods.  lk[k][0] is NaN where (am^k, c) is not observable
	 * (the motor's mode aliased): that stride coasts.  lk[0], lk[1] unused. */
	double lk[GYR_DESIGN_MAX_STRIDE + 1][3];
	double p1, p2;
	double _Complex cl_poles[5]; /* sampled closed loop, sorted by real part */
	double rho;                 /* max |cl_poles| */
	double rho_limit;           /* the margin rule's bound on rho */
	double wh;                  /* h * max |continuous pole| */
};

/* Discretise at h (s).  Returns GYR_OK; GYR_EINVAL on bad h or gains;
 * GYR_EPERIOD when h * max|pole| > GYR_DESIGN_MAX_WH; GYR_EUNSTABLE when
 * rho > rho_limit.  On the two last errors d is filled (so the caller can
 * report rho) and why says which rule failed and by how much. */
int gyr_design_discretize(const struct gyr_design_spec *spec, const struct gyr_gains *gains,
			  double h, struct gyr_discrete *d, char *why, size_t why_len);

/* Drop d's stride gains (every lk NaN): each stride then coasts, in
 * gyr_observer_catch_up and gyr_design_stride_rho alike ([loop]
 * stride_gain = false, the earlier rule). */
void gyr_design_coast_strides(struct gyr_discrete *d);

/* The sampled loop's spectral radius with every command reaching the
 * motor `late` periods after it was computed (0..GYR_DESIGN_MAX_LATE; 0
 * gives d->rho), from the eigenvalues of the state-space loop with the
 * commands in flight as states: exact at any rate, and cheap (one
 * characteristic polynomial), so a configuration can ask it at every
 * load.  GYR_OK, GYR_EINVAL, GYR_ENOCONV. */
#define GYR_DESIGN_MAX_LATE (GYR_MAT_MAX - 5) /* the 5 loop states + the late commands */
int gyr_design_late_rho(const struct gyr_design_spec *spec, const struct gyr_discrete *d,
			unsigned late, double *rho);

/* Delay tolerance of the sampled loop.  When the command reaches the motor
 * `delay` periods after it was computed (a late frame, a stalled loop, a
 * bus queue) while the observer is fed the command as computed, the loop of
 * the model's motor with the observer and control is
 *   1 - C(z) G(z) z^-delay = 0,
 * G the motor's ZOH transfer current -> gamma, C = p (zI - ad - bi p)^-1 by
 * the observer-controller gamma -> current, i.e. the polynomial
 *   z^delay den_G(z) den_C(z) - num_G(z) num_C(z)      (degree 5 + delay),
 * where a state-space (A, b, c) has den = det(zI - A) and
 * num = det(zI - A + b c) - det(zI - A).  *rho = its largest |root|
 * (delay 0 gives d->rho).  GYR_OK, GYR_EINVAL (delay > GYR_DESIGN_MAX_DELAY
 * or bad arguments), GYR_ENOCONV. */
#define GYR_DESIGN_MAX_DELAY 40
int gyr_design_delay_rho(const struct gyr_design_spec *spec, const struct gyr_discrete *d,
			 unsigned delay, double *rho);

/* The sampled loop when every step of the loop comes `stride` periods
 * after the last (a loop that falls behind), with the observer time-true:
 * the command computed at a step is held for the stride, and the next step
 * predicts from this step's estimate and sample over the stride with the
 * stride's own gain (gyr_observer_catch_up).  One step's map of [motor
 * gamma, gamma', observer] is
 *   motor:    x <- F(stride h) x + G(stride h) p xo
 *   observer: xo <- am^stride xo + S(stride) p xo + lk[stride] (gamma - xo1)
 * (F, G the motor's ZOH, S(n) = sum_{i<n} am^i bm); at stride 1, and at a
 * stride whose lk is NaN, the observer's one-period step and the coast,
 *   observer: xo <- am^(stride-1) (ad xo + by gamma + bi p xo) + S(stride-1) p xo.
 * *rho = its spectral radius, per step; the supervisor's table compares
 * it with d->rho_limit (gyr_loop_strides).  1 <= stride <=
 * GYR_DESIGN_MAX_STRIDE; stride 1 gives d->rho.  GYR_OK, GYR_EINVAL,
 * GYR_ENOCONV. */
int gyr_design_stride_rho(const struct gyr_design_spec *spec, const struct gyr_discrete *d,
			  unsigned stride, double *rho);

/* The polynomial above loses precision as its roots crowd near z = 1 (by
 * ~2 kHz for the paper's design); the margin itself comes from the loop's
 * frequency response, which stays well conditioned at any rate.  With
 * L(z) = C(z) G(z) on the unit circle z = e^{jwh}, a delay of tau periods
 * puts a closed-loop pole on the circle when L e^{-jwh tau} = 1, i.e. at a
 * crossover |L| = 1 with tau = (arg L mod 2 pi) / (w h).  The delay-free
 * loop being stable, the smallest such tau bounds the delays it tolerates:
 * every integer delay below it keeps the loop stable, the next one does
 * not. */
struct gyr_delay_margin {
	double tau_periods;  /* the smallest critical delay, periods (INFINITY: none) */
	double tau_s;        /* the same in seconds */
	int periods;         /* largest tolerated integer delay: ceil(tau) - 1 */
	double crossover_rad_s; /* w of the critical crossover */
};

/* GYR_OK; GYR_EINVAL (bad arguments, or the delay-free loop is not
 * stable: d->rho >= 1). */
int gyr_design_delay_margin(const struct gyr_design_spec *spec, const struct gyr_discrete *d,
			    struct gyr_delay_margin *m);

#endif
