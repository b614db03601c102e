/*
 * gyr_ident.h - identify one gyromotor from sampled data: the hunting angle
 * gamma[k] measured at t_k = k h and the stator current I[k] applied over
 * [t_k, t_k+1) (zero-order hold), as gyrod logs them (GYROD_CYCLE).
 *
 * The model is the motor the observer runs on (gyr_design_model, eq. 5-7
 * with the control current of eq. 12), divided by J:
 *   gamma'' = -(n/J) gamma' - (m/J) gamma - (chi/J) I + M/J
 * with M the (constant) disturbance torque.  From gamma and I alone only the
 * ratios to J are identifiable (scaling J, n, m, chi and M together leaves
 * gamma unchanged), so the fit estimates
 *   p = [n/J, m/J, chi/J, M/J, gamma(0), gamma'(0)].
 *
 * Method: output error, the maximum-likelihood estimate for white noise on
 * the measured gamma.  The model is simulated with its exact ZOH
 * discretisation (x[k+1] = Phi x[k] + Gamma (M/J - chi/J I[k]), Phi and
 * Gamma from one matrix exponential), so sampling costs nothing, and the
 * sum of squared output errors over the valid samples is minimised by
 * Levenberg-Marquardt.  The start comes from a grid over (n/J, m/J) around
 * the caller's guess, each point with its optimal linear parameters
 * (variable projection).  Unlike an equation-error (ARX) fit it is not
 * biased by the measurement noise, also in closed loop: the residual at the
 * true parameters is the noise itself, white and independent of the current
 * that was computed from earlier samples.
 *
 * Confidence intervals: sigma^2 (J'J)^-1 at the optimum (J the residuals'
 * Jacobian, sigma^2 = SSR/(N - 6)); 95 % = 1.96 standard errors.  They hold
 * for white noise and a motor inside the model; a residual far above the
 * sensor noise says the model does not fit.
 *
 * Pure: no I/O, no allocation, no global state; the data are the caller's.
 * Offline only (design time): a fit runs a few hundred passes over the data.
 */
#ifndef GYR_IDENT_H
#define GYR_IDENT_H

#include <stdbool.h>
#include <stddef.h>

#include "gyr_motor.h"

#define GYR_IDENT_OK        0
#define GYR_IDENT_EINVAL   (-1) /* NULL, h not > 0, a current not finite, too few samples */
#define GYR_IDENT_ESINGULAR (-2) /* the data determine no fit (no excitation at all) */
#define GYR_IDENT_ENOCONV  (-3) /* the fit diverged or left the physical range */

enum { GYR_IDENT_NJ, GYR_IDENT_MJ, GYR_IDENT_CHIJ, GYR_IDENT_LOADJ, GYR_IDENT_G0,
       GYR_IDENT_GD0, GYR_IDENT_NP };

/* Fewest valid samples a fit takes. */
#define GYR_IDENT_MIN_SAMPLES 50u
/* An estimate whose 95 % half-width exceeds this fraction of its value is
 * reported as not excited enough (n/J, m/J, chi/J; M/J against m/J * 1e-4
 * rad, its scale at a hunting angle of 0.1 mrad). */
#define GYR_IDENT_WEAK_REL 0.01

struct gyr_ident_data {
	const double *gamma;   /* rad, sample at t_k; NaN: none (not in the fit) */
	const double *current; /* A, applied over [t_k, t_k+1); all finite */
	size_t n;              /* samples */
	double h;              /* s, the period, > 0 */
};

struct gyr_ident_result {
	double p[GYR_IDENT_NP];    /* the estimates (units: 1/s, 1/s^2, rad/(s^2 A),
	                              rad/s^2, rad, rad/s) */
	double ci95[GYR_IDENT_NP]; /* 95 % half-widths */
	double rms_residual;       /* rad, over the samples used */
	size_t used;               /* valid samples in the fit */
	unsigned iterations;       /* Levenberg-Marquardt iterations */
	bool weak;                 /* some half-width above GYR_IDENT_WEAK_REL */
	bool weak_p[GYR_IDENT_NP]; /* which (the first four only) */
	double zeta, wn;           /* the fitted motor's damping ratio, natural
	                              frequency rad/s (from n/J, m/J) */
};

/* Fit d starting near guess (its ratios n/J, m/J, chi/J; NULL: the paper's
 * motor).  GYR_IDENT_OK with r filled, or an error with the reason in why
 * (may be NULL); r is then untouched. */
int gyr_ident_fit(const struct gyr_ident_data *d, const struct gyr_motor_params *guess,
		  struct gyr_ident_result *r, char *why, size_t why_len);

/* Combine fits of separate runs of one motor (a log with gaps: each run
 * has its own initial state, the ratios are shared): each of n/J, m/J,
 * chi/J, M/J is the inverse-variance weighted mean of the runs' (weights
 * (1.96 / ci95)^2), its half-width 1.96 / sqrt(sum of weights); the
 * correlations between the parameters are left out of the weighting (an
 * approximation: the mean stays consistent).  The initial states are the
 * first run's; used, iterations are summed, the residual is the rms over
 * all samples; weak flags, zeta and wn follow from the combination.
 * 0, or -1 (n == 0, a half-width not > 0). */
int gyr_ident_combine(const struct gyr_ident_result *r, unsigned n, struct gyr_ident_result *out);

/* The motor whose ratios r estimates, at inertia J (> 0, e.g. the
 * configured model's: only the ratios are known).  0, or -1 (bad J, or a
 * fit outside the physical range n >= 0, m > 0, chi != 0). */
int gyr_ident_motor(const struct gyr_ident_result *r, double J, struct gyr_motor_params *out);

#endif
