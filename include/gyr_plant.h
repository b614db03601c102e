/*
 * gyr_plant.h - the "plant": true physics of the block of three rate gyros and
 * their three hysteresis synchronous gyromotors (paper eq. 1-8, 12), for the
 * simulator and the offline paper runs.
 *
 * Pure module: no I/O, no allocation, no global state.  Time is an argument,
 * noise comes from a caller-owned seeded generator, every array is size 3.
 *
 * Units are the paper's throughout:
 *   torque          cN*cm            (1 cN*cm = 1e-4 N*m)
 *   inertia         cN*cm*s^2        (1 cN*cm*s^2 = 1e-4 kg*m^2)
 *   angular momentum cN*cm*s
 *   time s, angle rad, rate rad/s, acceleration rad/s^2, current A.
 *
 * Axes (eq. 1): body axis 0 = xi, 1 = eta, 2 = zeta.  Gyro/motor j = 0,1,2
 * (the paper's 1,2,3) has input axis j, output axis (j+1)%3, spin axis (j+2)%3.
 *
 * Motor j (eq. 5-7 with the control current of eq. 12):
 *   J gamma'' + n gamma' + m gamma = M_O,j(t) + J w'_spin(j) - chi I_j
 * Gyro j (eq. 2-4), a = input, o = output, s = spin axis:
 *   J_O beta'' + lambda beta' + k_d (i_j + i_corr,j)
 *     = (H + J_S gamma_j') [w_a - w_s (theta_O + beta)] + J_O w'_o
 *       + J_S theta_R w'_s
 * Torque rebalance W_el(s) (eq. 8), an analog PID inside the plant:
 *   i_j = Kp beta + Ki q + Kd beta',   q' = beta.
 * Rate output: w_meas,j = k_d i_j / H_nom (nominal angular momentum).
 *
 * Every function returning int returns GYR_PLANT_OK (0) or a negative
 * GYR_PLANT_E* code; on error the outputs are left unmodified unless stated.
 */
#ifndef GYR_PLANT_H
#define GYR_PLANT_H

#include <stdint.h>

#include "gyr_err.h"
#include "gyr_motor.h"

/* Return codes: the plant's block of gyr_err.h's one family. */
#define GYR_PLANT_OK         0
#define GYR_PLANT_EINVAL    (GYR_E_PLANT_BASE - 1) /* NULL pointer or bad argument (h, substeps, axis) */
#define GYR_PLANT_EPARAM    (GYR_E_PLANT_BASE - 2) /* parameter out of range or not finite */
#define GYR_PLANT_EUNSTABLE (GYR_E_PLANT_BASE - 3) /* rebalance loop gains give an unstable loop */
#define GYR_PLANT_ENOSPACE  (GYR_E_PLANT_BASE - 4) /* profile has no free slot */
#define GYR_PLANT_EDIVERGED (GYR_E_PLANT_BASE - 5) /* integration produced a non-finite state */

/* ---- default parameter values (reasoning in docs/plant-model.md) ---- */
/* Synchronous speed 24000 rpm (400 Hz supply, 2-pole hysteresis motor). */
#define GYR_PLANT_DEFAULT_OMEGA   2513.2741228718346 /* rad/s = 2*pi*400 */
#define GYR_PLANT_DEFAULT_J_S     0.03   /* cN*cm*s^2 = the paper's motor J */
#define GYR_PLANT_DEFAULT_H       (GYR_PLANT_DEFAULT_J_S * GYR_PLANT_DEFAULT_OMEGA)
                                         /* = 75.398 cN*cm*s */
#define GYR_PLANT_DEFAULT_J_O     0.03   /* cN*cm*s^2, float about output axis */
#define GYR_PLANT_DEFAULT_LAMBDA  0.5    /* cN*cm*s, float damping */
#define GYR_PLANT_DEFAULT_K_D     1000.0 /* cN*cm/A, torque sensor gain */
#define GYR_PLANT_DEFAULT_BW_HZ   200.0  /* Hz, rebalance loop standard-form omega/2pi */

/* Largest accepted |theta_O|, |theta_R| (small-angle model), rad. */
#define GYR_PLANT_THETA_MAX 0.1
/* Largest accepted substep count per gyr_plant_step / motor step call. */
#define GYR_PLANT_MAX_SUBSTEPS 100000u

/* ---- parameters ---- */

/* Torque-rebalance loop W_el(s) = Kp + Ki/s + Kd s (beta -> i). */
struct gyr_plant_rebalance {
	double Kp; /* A/rad */
	double Ki; /* A/(rad*s) */
	double Kd; /* A*s/rad */
};

/* One rate gyro (sensing element + torque sensor + W_el). */
struct gyr_plant_gyro {
	double J_O;     /* float inertia about the output axis, cN*cm*s^2, > 0 */
	double lambda;  /* float damping, cN*cm*s, >= 0 */
	double k_d;     /* torque-sensor gain, cN*cm/A, > 0 (same for the
	                   correction winding) */
	double H;       /* TRUE angular momentum J_S*Omega, cN*cm*s, > 0 */
	double H_nom;   /* NOMINAL angular momentum used to scale the output,
	                   cN*cm*s, > 0 */
	double J_S;     /* rotor polar inertia in the (H + J_S gamma') term,
	                   cN*cm*s^2, > 0 (physically the motor's J) */
	double theta_O; /* mounting non-orthogonality about the output axis, rad,
	                   |.| <= GYR_PLANT_THETA_MAX */
	double theta_R; /* spin-axis non-orthogonality, rad, |.| <= THETA_MAX */
	struct gyr_plant_rebalance W; /* rebalance gains; must give a stable loop */
};

/* Motor disturbance torque M_O,j(t), cN*cm:
 *   friction + (t >= step_time ? step_amp : 0)
 *            + ripple_amp * sin(2 pi ripple_hz t + ripple_phase)
 * All finite; ripple_hz >= 0.  The step is a true step (the paper's run).
 * gyr_plant_step holds the step's value from each substep's start for all
 * four RK4 stages, so a step on a substep boundary keeps full RK4 accuracy;
 * a step inside a substep acts from the nearest substep boundary. */
struct gyr_plant_dist {
	double friction;     /* constant bearing friction, cN*cm */
	double step_amp;     /* cN*cm */
	double step_time;    /* s */
	double ripple_amp;   /* cN*cm */
	double ripple_hz;    /* Hz, >= 0 */
	double ripple_phase; /* rad */
};

struct gyr_plant_params {
	struct gyr_motor_params motor[3]; /* TRUE motor parameters */
	struct gyr_plant_dist dist[3];    /* motor disturbance torques */
	struct gyr_plant_gyro gyro[3];
};

/* ---- state, input ---- */

struct gyr_plant_state {
	double t;           /* s */
	double gamma[3];    /* rotor hunting angle, rad */
	double gammadot[3]; /* rad/s */
	double beta[3];     /* precession angle of the sensing element, rad */
	double betadot[3];  /* rad/s */
	double integ[3];    /* W_el integrator q = int beta dt, rad*s */
};

/* Held constant over one gyr_plant_step (zero-order hold). */
struct gyr_plant_input {
	double I_ctl[3];  /* stator control current I_j, A */
	double i_corr[3]; /* correction current into the extra winding, A */
};

/* ---- body angular-velocity profile ----
 * w(t) = w0 + sum of ramps + sum of sines, each with its exact derivative.
 * A ramp is a raised-cosine rate change of `delta` rad/s starting at t0 and
 * lasting `duration` s: delta * (1 - cos(pi u))/2, u = (t - t0)/duration
 * clamped to [0,1]; its derivative delta*pi/(2 duration) sin(pi u) is
 * continuous (zero at both ends).  A "step" is a ramp with a short duration. */
#define GYR_PROFILE_MAX_RAMPS 16
#define GYR_PROFILE_MAX_SINES 8

struct gyr_profile_ramp {
	unsigned axis;   /* 0..2 */
	double delta;    /* rad/s, finite */
	double t0;       /* s, finite */
	double duration; /* s, > 0 */
};

struct gyr_profile_sine {
	unsigned axis;   /* 0..2 */
	double amp;      /* rad/s, finite */
	double freq_hz;  /* Hz, >= 0 (vibration band of interest: 1-20 Hz) */
	double phase;    /* rad */
};

struct gyr_profile {
	double w0[3]; /* constant part, rad/s */
	unsigned n_ramps;
	struct gyr_profile_ramp ramp[GYR_PROFILE_MAX_RAMPS];
	unsigned n_sines;
	struct gyr_profile_sine sine[GYR_PROFILE_MAX_SINES];
};

/* ---- measurements ---- */

/* Caller-owned generator (splitmix64 + Box-Muller). */
struct gyr_plant_rng {
	uint64_t s;
	double spare;
	int have_spare;
};

/* Noise std and quantisation LSB per signal type (same for the 3 channels).
 * All >= 0 and finite; 0 disables.  Noise is drawn only when std > 0, so the
 * stream advances by one normal deviate per noisy signal per channel.
 * Quantisation rounds to the nearest multiple of the LSB (half away from 0).
 * CAN codec LSBs: current 1e-9 A, gamma 1e-7 rad. */
struct gyr_plant_meas_cfg {
	double i_std;     /* A */
	double gamma_std; /* rad */
	double i_lsb;     /* A */
	double gamma_lsb; /* rad */
};

struct gyr_plant_meas {
	double i[3];      /* torque-rebalance current i_j, A (noisy, quantised) */
	double gamma[3];  /* hunting angle from the stator phase signal, rad */
	double w_meas[3]; /* k_d * i[j] / H_nom, rad/s (from the measured i) */
};

/* Truth for judging estimators and compensation.  Rate-error terms are the
 * right-hand-side torques of eq. 2-4 divided by H_nom (rad/s), split so that
 *   RHS = H w_in + H_nom (e_sf + e_cross + e_out + e_spin)  exactly:
 *   e_sf    =  J_S gamma' w_in / H_nom                (scale factor, hunting)
 *   e_cross = -(H + J_S gamma') w_spin (theta_O + beta) / H_nom
 *   e_out   =  J_O w'_out / H_nom
 *   e_spin  =  J_S theta_R w'_spin / H_nom
 * and e_h = (H - H_nom) w_in / H_nom (momentum mismatch). */
struct gyr_plant_truth {
	double t;
	double gamma[3], gammadot[3]; /* rad, rad/s */
	double w[3], dw[3];           /* body rate rad/s and acceleration rad/s^2 */
	double M_O[3];                /* motor disturbance torque, cN*cm */
	double x3[3];                 /* M_O,j/J_j + w'_spin(j), rad/s^2: what the
	                                 paper's observer X3o estimates */
	double i[3];                  /* true rebalance current, A */
	double w_meas[3];             /* noise-free k_d i / H_nom, rad/s */
	double e_sf[3], e_cross[3], e_out[3], e_spin[3], e_h[3]; /* rad/s */
};

/* ---- axis mapping ---- */
unsigned gyr_plant_axis_in(unsigned j);    /* j */
unsigned gyr_plant_axis_out(unsigned j);   /* (j+1)%3 */
unsigned gyr_plant_axis_spin(unsigned j);  /* (j+2)%3 */

/* ---- parameters ---- */

/* Rebalance design: matches J_O s^3 + (lambda + k_d Kd) s^2 + k_d Kp s + k_d Ki
 * to J_O (s^3 + 2 w s^2 + 2 w^2 s + w^3) = J_O (s + w)(s^2 + w s + w^2),
 * the 3rd-order Butterworth form (the paper's eq. 19 with w = 2/T):
 *   Kd = (2 w J_O - lambda)/k_d,  Kp = 2 w^2 J_O/k_d,  Ki = w^3 J_O/k_d.
 * omega (rad/s) > 0, J_O > 0, lambda >= 0, k_d > 0, all finite.
 * Kd may come out negative if lambda > 2 w J_O (still a valid design). */
int gyr_plant_rebalance_design(double J_O, double lambda, double k_d,
                               double omega, struct gyr_plant_rebalance *out);

/* Paper motors (J 0.03, n 0.2, m 12, chi 1) for all three, no disturbance,
 * the default gyro values above with W from gyr_plant_rebalance_design at
 * 2*pi*GYR_PLANT_DEFAULT_BW_HZ, and per-gyro calibration angles
 * theta_O = {1.0e-3, -0.8e-3, 1.2e-3}, theta_R = {0.7e-3, 1.1e-3, -0.9e-3}. */
int gyr_plant_params_default(struct gyr_plant_params *p);

int gyr_plant_motor_validate(const struct gyr_motor_params *m);
/* Checks everything, including Routh-Hurwitz stability of each gyro loop
 * (-> GYR_PLANT_EUNSTABLE). */
int gyr_plant_params_validate(const struct gyr_plant_params *p);

/* ---- single motor (the offline paper simulation) ---- */

/* dgamma = gammadot;
 * dgammadot = (M - n gammadot - m gamma - chi I_ctl)/J.
 * M total torque cN*cm (M_O + J w'_spin), I_ctl control current A. */
int gyr_plant_motor_deriv(const struct gyr_motor_params *p, double gamma,
                          double gammadot, double M, double I_ctl,
                          double *dgamma, double *dgammadot);

/* Classical RK4 over h (> 0) in `substeps` (1..GYR_PLANT_MAX_SUBSTEPS) equal
 * substeps, M and I_ctl constant; state = {gamma, gammadot} updated in place.
 * gyr_plant_step with the body at rest and only a constant M_O on a motor
 * integrates that motor with bit-identical arithmetic. */
int gyr_plant_motor_step_rk4(const struct gyr_motor_params *p, double state[2],
                             double M, double I_ctl, double h,
                             unsigned substeps);

/* ---- profiles ---- */

/* Constant rate w (NULL = zero), no ramps, no sines. */
int gyr_profile_init(struct gyr_profile *p, const double w[3]);
/* Smoothed step: rate change delta on axis over [t0, t0 + ramp], ramp > 0. */
int gyr_profile_add_step(struct gyr_profile *p, unsigned axis, double delta,
                         double t0, double ramp);
/* amp sin(2 pi freq_hz t + phase) on axis; several may be summed. */
int gyr_profile_add_sine(struct gyr_profile *p, unsigned axis, double amp,
                         double freq_hz, double phase);
/* Smooth combined 3-axis manoeuvre (6 ramps, each of length `ramp` > 0):
 *   xi   +rate      at t0,            eta -0.6 rate at t0 + 0.5 ramp,
 *   zeta +0.8 rate  at t0 + ramp,     hold,
 *   then back: xi at t0 + 3 ramp, eta at t0 + 3.5 ramp, zeta at t0 + 4 ramp.
 * Rates return to their previous values at t0 + 5 ramp. */
int gyr_profile_add_manoeuvre(struct gyr_profile *p, double t0, double rate,
                              double ramp);
int gyr_profile_validate(const struct gyr_profile *p);
/* w(t) rad/s and its exact derivative w'(t) rad/s^2; either output may be
 * NULL.  t finite. */
int gyr_profile_eval(const struct gyr_profile *p, double t, double w[3],
                     double dw[3]);

/* ---- integration ---- */

/* All zero, time t0 (finite). */
int gyr_plant_state_init(struct gyr_plant_state *s, double t0);

/* Advance s from s->t to s->t + h (h > 0) with classical RK4 in `substeps`
 * equal substeps (1..GYR_PLANT_MAX_SUBSTEPS).  `in` is held over the whole
 * period (NULL = all zero); the profile (NULL = body at rest) and the
 * disturbances' friction and ripple are evaluated at the RK4 stage times, the
 * disturbance steps once per substep, at its start (see gyr_plant_dist).  The rebalance loop's
 * poles sit at |s| = omega (~1257 rad/s by default): keep h/substeps below
 * ~2e-4 s for accuracy (1 kHz loop: substeps >= 5).  On GYR_PLANT_EDIVERGED
 * the state is left at the last finite substep. */
int gyr_plant_step(const struct gyr_plant_params *p, struct gyr_plant_state *s,
                   const struct gyr_plant_input *in,
                   const struct gyr_profile *prof, double h, unsigned substeps);

/* ---- measurement and truth ---- */

/* NULL r: seed is a no-op, the draws return 0. */
void gyr_plant_rng_seed(struct gyr_plant_rng *r, uint64_t seed);
uint64_t gyr_plant_rng_u64(struct gyr_plant_rng *r);
double gyr_plant_rng_uniform(struct gyr_plant_rng *r); /* (0, 1] */
double gyr_plant_rng_normal(struct gyr_plant_rng *r);  /* N(0, 1) */

/* Rebalance current i_j = Kp beta + Ki q + Kd beta' of the state (true). */
int gyr_plant_current(const struct gyr_plant_params *p,
                      const struct gyr_plant_state *s, double i[3]);

/* Measured signals of the state.  cfg NULL = ideal; rng may be NULL only if
 * both std are 0. */
int gyr_plant_measure(const struct gyr_plant_params *p,
                      const struct gyr_plant_state *s,
                      const struct gyr_plant_meas_cfg *cfg,
                      struct gyr_plant_rng *rng, struct gyr_plant_meas *out);

/* Truth at s->t (profile NULL = body at rest). */
int gyr_plant_truth(const struct gyr_plant_params *p,
                    const struct gyr_plant_state *s,
                    const struct gyr_profile *prof,
                    struct gyr_plant_truth *out);

#endif
