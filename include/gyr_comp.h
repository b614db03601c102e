/*
 * gyr_comp.h - rate compensation across the block of three gyros (issue 5):
 * the inversion of eq. (2)-(4) with the three observers' estimates.
 *
 * Pure: no I/O, no allocation, no clock.  One gyr_comp_step() per cycle,
 * constant time.  Units are the paper's (cN*cm, cN*cm*s, cN*cm*s^2, s, rad, A).
 *
 * Axes (eq. 1): gyro j has input axis j, output axis o = (j+1)%3, spin axis
 * s = (j+2)%3; motor j spins about s, so its observer's X3 = M_O,j/J + w'_s.
 * The body acceleration about axis a therefore comes from motor (a+1)%3:
 *   a_hat[a] = X3[(a+1)%3] - f[(a+1)%3],      f = M_O/J (bearing friction).
 *
 * Gyro j in steady state (the rebalance loop is fast: beta'' ~ beta' ~ 0 and
 * beta ~ 0 by its integral action):
 *   k_d (i_j + icorr_j) = S_j (w_j - theta_O,j w_s) + J_O a_o + J_S theta_R a_s
 *   S_j = H_j + J_S gamma'_j            (the hunting rotor's true momentum)
 * Solved for the rates (algorithmic path):
 *   R_j = [k_d (i_j + icorr_j) - J_O a_o - J_S theta_R a_s] / S_j
 *   w_j = R_j + theta_O,j w_(j+2)%3     (a cyclic 3x3 system, solved exactly)
 *   w_j = (R_j + th_j R_s + th_j th_s R_(j+1)%3) / (1 - th_0 th_1 th_2)
 * with s = (j+2)%3, th = theta_O.  See docs/compensation.md.
 *
 * Predicted error terms, in the definitions of gyr_plant_truth (rate, i.e.
 * torque / H_nom) evaluated with the estimates (w_hat = corrected rates):
 *   e_sf    =  J_S gamma' w_j / H_nom
 *   e_cross = -S_j w_s theta_O / H_nom
 *   e_out   =  J_O a_o / H_nom
 *   e_spin  =  J_S theta_R a_s / H_nom
 *   e_h     = (H - H_nom) w_j / H_nom
 * so that k_d i / H_nom = w_j + e_sf + e_cross + e_out + e_spin + e_h exactly.
 *
 * Circuit path: the correction current into the torque sensor's extra
 * winding cancels the predicted error torque,
 *   icorr_j = H_nom (e_sf + e_cross + e_out + e_spin + e_h) / k_d
 * computed from the published rate k_d i / H_nom (already corrected by the
 * winding one period earlier), clamped to +-icorr_max_A; the published rate
 * is then the plain k_d i / H_nom.
 *
 * Friction M_O/J per motor: from the config, or the time-weighted mean of X3
 * over a start-up window (ticks [settle, settle + window), a step of in.dt_s
 * counting as round(dt_s / cfg.dt_s) ticks) while the body is not
 * accelerating; before the window is complete the config value is used.
 * Optionally (track_tau_s > 0) the estimate then keeps tracking slow changes
 * of M_O (a motor torque step is otherwise taken for a lasting acceleration):
 * with first-order low-passes LP (time constant tau) of motor m's X3 and of
 * the raw rate w about its spin axis a = (m+2)%3,
 *   f_m = LP(X3_m) - (w_a - LP(w_a)) / tau      (= LP(X3_m) - LP(w'_a))
 * which makes the acceleration X3 - f a complementary filter: the gyros'
 * own rate derivative below 1/(2 pi tau), the observer's X3 above.
 *
 * Acceleration source (accel_mode).  ACCEL_X3 is the paper's a = X3 - f
 * above.  ACCEL_FUSED (the default) differentiates the block's own rates
 * w0 (the inversion with the acceleration terms left out: cross-axis and
 * scale factor removed) through N = fuse_order first-order low-passes of
 * time constant tau = fuse_tau_s, and adds the complement of X3 - f with
 * weight k = fuse_x3:
 *   a_hat = s/(1 + s tau)^N w0 + k [1 - 1/(1 + s tau)^N] (X3 - f)
 * The low-passes are advanced over in.dt_s exactly for inputs linear
 * between samples (exp(-dt/tau), no fixed coefficient), so a step that
 * covers several periods is handled as such.  The default N = 1, tau = 2 ms,
 * k = 0 was chosen by measurement (docs/compensation.md): X3's lag and its
 * load torque cost more than its lower noise gains, and N = 2 lags past
 * 90 degrees (worse than no correction) from about 55 Hz.  A motor torque step
 * therefore does not enter the acceleration at all.
 *
 * Two refinements of ACCEL_FUSED (issue 11, docs/compensation.md):
 * - Lead.  The difference of the last two samples is the rate's slope at
 *   the middle of the step, half a step late.  a_hat is extrapolated by
 *   fuse_lead (0.5 by default) of its change over the last step, which takes
 *   that lag back for a step of any length.
 * - Gate.  At rest the estimate is the rates' noise, differentiated: using
 *   it adds noise and removes nothing.  The mean square P of each axis'
 *   estimate (time constant gate_tau_s, weighted by time) is compared with
 *   N, its value for white rate noise of std gate_noise_rad_s alone (the
 *   filter's noise gain, summed from its impulse response at init).  The
 *   terms use g a_hat with the Wiener-like weight
 *     g = 1 - gate_factor N / P   (0 while P <= gate_factor N),
 *   so the acceleration terms switch off where the estimate is noise and
 *   are whole where it is signal.  P starts at N (g = 0).  The cross term
 *   -S_j w_s theta_O takes the same gate on the rate w_s (N = the rate
 *   noise's variance): at rest it would add theta_O times another gyro's
 *   noise.
 * - Band.  Above ~105 Hz any correction is worse than none (the rebalance
 *   loop's own lag, outside eq. (2)'s steady state, and the estimate's; see
 *   docs/compensation.md).  The dominant frequency of each axis' estimate
 *   is read from rho = (mean square of its change per period) / (its mean
 *   square), both averaged through two stages of 2 periods of
 *   gate_band_hz: rho =
 *   4 sin^2(pi f dt) for a sine of f.  The acceleration weight is
 *   multiplied by a fade, linear in rho, from 1 at gate_band_hz to 0 at
 *   1.15 gate_band_hz.
 * accel = x3 (the paper) has neither lead, gate nor band.
 */
#ifndef GYR_COMP_H
#define GYR_COMP_H

#include <stdbool.h>
#include <stdint.h>

#include "gyr_err.h"

/* Return codes: the compensation's block of gyr_err.h's one family. */
#define GYR_COMP_OK      0
#define GYR_COMP_EINVAL (GYR_E_COMP_BASE - 1)

/* Codec limit of COMMAND.correction_current (A). */
#define GYR_COMP_ICORR_MAX_A 0.008388607

/* The band limit: full weight up to gate_band_hz, none from this many times
 * it; its mean squares average through two stages of this many periods of
 * gate_band_hz each (their ripple at twice a 100 Hz signal's frequency is
 * then ~0.1 %, and a transient clears in ~8 stage time constants). */
#define GYR_COMP_BAND_FADE    1.15
#define GYR_COMP_BAND_PERIODS 2.0

/* The block's rate noise per sample (gate_noise_rad_s' default): gyrosim's
 * current noise, 2e-6 A, times the scale factor k_d/H_nom = 13.263 rad/s/A. */
#define GYR_COMP_RATE_NOISE_RAD_S 2.65e-5

enum gyr_comp_mode {
	GYR_COMP_NONE = 0,    /* publish k_d i / H_nom, no correction current */
	GYR_COMP_ALGORITHMIC, /* publish the inverted rates */
	GYR_COMP_CIRCUIT      /* command icorr, publish k_d i / H_nom */
};

/* Source of the body acceleration the e_out / e_spin terms use. */
enum gyr_comp_accel {
	GYR_COMP_ACCEL_X3 = 0, /* the paper: a = X3 - f (f: config / start-up window,
	                          optionally tracked, track_tau_s) */
	GYR_COMP_ACCEL_FUSED   /* complementary: the derivative of the block's own
	                          rates, low-passed, plus the X3 rest (fuse_*) */
};

enum gyr_comp_friction {
	GYR_COMP_FRICTION_CONFIG = 0, /* f = friction_x3 from the config */
	GYR_COMP_FRICTION_STARTUP     /* mean X3 over the start-up window */
};

/* Calibration of one gyro (values of the plant's struct gyr_plant_gyro). */
struct gyr_comp_gyro {
	double H;       /* calibrated angular momentum, cN*cm*s, > 0 */
	double H_nom;   /* nominal momentum the raw rate is scaled with, > 0 */
	double k_d;     /* torque-sensor gain (both windings), cN*cm/A, > 0 */
	double J_S;     /* rotor polar inertia, cN*cm*s^2, >= 0 */
	double J_O;     /* float inertia about the output axis, cN*cm*s^2, >= 0 */
	double theta_O; /* mounting angle about the output axis, rad, |.| <= 0.1 */
	double theta_R; /* spin-axis misalignment, rad, |.| <= 0.1 */
};

struct gyr_comp_config {
	enum gyr_comp_mode mode;
	struct gyr_comp_gyro gyro[3];
	enum gyr_comp_friction friction_mode;
	double friction_x3[3];  /* M_O/J of motor j, rad/s^2 (config, or the prior) */
	uint32_t settle_ticks;  /* start-up: ticks ignored while the observer settles */
	uint32_t window_ticks;  /* start-up: ticks averaged (>= 1 in STARTUP mode) */
	double icorr_max_A;     /* |icorr| clamp, A, > 0 */
	double dt_s;            /* cycle period, s (> 0 when tracking) */
	double track_tau_s;     /* friction tracking time constant, s; 0 = off,
	                           else >= 2 dt_s (ACCEL_X3 only) */
	enum gyr_comp_accel accel_mode;
	unsigned fuse_order;    /* ACCEL_FUSED: 1 or 2 (the filter's order) */
	double fuse_tau_s;      /* ACCEL_FUSED: time constant of each stage, s, > 0 */
	double fuse_x3;         /* ACCEL_FUSED: weight of the X3 complement, [0, 1] */
	double fuse_lead;       /* ACCEL_FUSED: extrapolation by this fraction of the
	                           last step, [0, 1] (0.5: the half-step lag of the
	                           rate difference taken back) */
	double gate_noise_rad_s; /* ACCEL_FUSED: std of the rate noise per sample,
	                            rad/s, >= 0; 0 = no gate */
	double gate_factor;     /* ACCEL_FUSED: the gate opens above this many times
	                           the noise power, [1, 100] */
	double gate_tau_s;      /* ACCEL_FUSED: time constant of the power estimate,
	                           s, (0, 10] */
	double gate_band_hz;    /* ACCEL_FUSED: the acceleration terms fade out
	                           from 1 to GYR_COMP_BAND_FADE times this dominant
	                           frequency, Hz, >= 0; 0 = no band limit (nor is
	                           one at or above the Nyquist frequency) */
	/* Terms applied (all true by default; the evaluation switches them). */
	bool use_sf, use_cross, use_out, use_spin;
};

struct gyr_comp {
	struct gyr_comp_config cfg;
	uint32_t ticks;         /* periods since init (a step counts round(dt_s / cfg.dt_s)) */
	double sum[3];          /* start-up window sums of X3 */
	uint32_t n_sum;
	bool friction_ready;    /* the window is complete (or CONFIG mode) */
	struct gyr_comp_cascade {
		double z[2];    /* stage outputs */
		double u;       /* last input */
	} lp_w[3], lp_x[3];     /* per body axis: rate and X3 - f low-passes */
	bool lp_on[3];          /* the axis' low-passes are running */
	double friction[3];     /* f = M_O/J from the config / window, rad/s^2 (tracked:
	                           X3 - accel is the tracked f) */
	uint64_t icorr_clamped; /* ticks x channels clamped to icorr_max_A */
	struct gyr_comp_decay {
		double h, tau, e; /* e = exp(-h/tau) of the last (h, tau); h 0: none */
	} lp_decay, gate_decay, band_decay; /* the low-passes', the gate's, the band's */
	double band_tau_s;      /* the band's averaging time constant,
	                           GYR_COMP_BAND_PERIODS / gate_band_hz */
	double band_p[3][2], band_pd[3][2]; /* mean squares of the estimate and of
	                                       its change per second: two stages */
	double band_rho[2];     /* 4 sin^2(pi f dt) at f = 1 and FADE x gate_band_hz */
	double lead_out[3];     /* the last estimate, led */
	double lead_prev[3];    /* ACCEL_FUSED: the last step's estimate, before the lead */
	double gate_power[3];   /* ACCEL_FUSED: mean square of the estimate, (rad/s^2)^2 */
	double rate_power[3];   /* ACCEL_FUSED: mean square of each rate, (rad/s)^2 */
	double gate_noise2;     /* its value for the rate noise alone (one-period
	                           steps), (rad/s^2)^2; 0 = no gate */
};

/* One cycle's inputs, per channel j (motor j / gyro j). */
struct gyr_comp_in {
	double i_A[3];        /* torque-rebalance current i_j (the SENSOR sample), A */
	double icorr_A[3];    /* correction current applied over the last period, A
	                         (circuit mode; 0 otherwise) */
	double gammadot[3];   /* observer gamma' estimate of motor j, rad/s */
	double x3[3];         /* observer X3 estimate of motor j, rad/s^2 */
	bool valid[3];        /* motor j's observer is running (not NO_DATA) */
	double dt_s;          /* time since the last step, s (> 0) */
};

struct gyr_comp_out {
	double rate[3];        /* published body rate (xi, eta, zeta), rad/s */
	double rate_raw[3];    /* k_d i / H_nom, rad/s */
	double accel[3];       /* body acceleration estimate, friction removed, rad/s^2 */
	double accel_gain[3];  /* the gate's weight of accel[] in the terms, [0, 1]
	                          (1 without a gate) */
	double rate_gain[3];   /* the gate's weight of the rate about axis j in the
	                          cross term (1 without a gate) */
	double icorr_A[3];     /* correction current to command, A (0 unless circuit) */
	double e_sf[3], e_cross[3], e_out[3], e_spin[3], e_h[3]; /* predicted, rad/s */
	bool friction_ready;
};

/* Mode NONE, the plant's default gyro calibration (gyr_plant_params_default),
 * friction from the config = 0, start-up window 200 + 300 ticks, no tracking
 * (dt 1 ms), acceleration FUSED with N = 1, tau = 2 ms, k = 0, lead 0.5, gate
 * on (rate noise GYR_COMP_RATE_NOISE_RAD_S, factor 2, 0.1 s), band 95 Hz,
 * all terms on,
 * icorr clamp = the codec's limit. */
void gyr_comp_config_default(struct gyr_comp_config *cfg);

/* GYR_COMP_OK or GYR_COMP_EINVAL (a value out of the ranges above, a mode or
 * friction mode not in the enums, or 1 - th_0 th_1 th_2 <= 0.5). */
int gyr_comp_config_validate(const struct gyr_comp_config *cfg);

/* Copy cfg (validated by the caller), zero the start-up state. */
void gyr_comp_init(struct gyr_comp *c, const struct gyr_comp_config *cfg);

/* The exact steady-state inversion of eq. (2)-(4), stateless: rates w from
 * the currents, the hunting rates and the body accelerations a (body axes).
 * Ignores cfg->mode and the use_* switches. */
void gyr_comp_invert(const struct gyr_comp_config *cfg, const double i_total_A[3],
		     const double gammadot[3], const double accel[3], double w[3]);

/* Predicted error terms (rad/s, definitions above) at rates w. */
void gyr_comp_terms(const struct gyr_comp_config *cfg, const double w[3],
		    const double gammadot[3], const double accel[3], struct gyr_comp_out *out);

/* One cycle of in->dt_s: friction window, acceleration vector, rates and
 * (circuit) the correction currents, by cfg.mode.  Constant time, no
 * allocation.  A dt_s that is not > 0 holds the filters (no time passed). */
void gyr_comp_step(struct gyr_comp *c, const struct gyr_comp_in *in, struct gyr_comp_out *out);

#endif
