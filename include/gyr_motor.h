/*
 * gyr_motor.h - parameters of one hysteresis synchronous gyromotor (paper eq. 5-7, 12).
 *
 * Units are the paper's throughout: torque in cN*cm, time in s, angle in rad,
 * current in A.  The same struct holds a motor's true parameters (the plant)
 * and an observer's model of them (the paper's starred J*, n*, m*, chi*).
 */
#ifndef GYR_MOTOR_H
#define GYR_MOTOR_H

/* Rotor hunting dynamics about synchronous rotation:
 *   J gamma'' + n gamma' + m gamma = M - chi * I
 * M is the disturbance torque (bearing friction M_O plus J w'_spin), I the
 * stator control current. */
struct gyr_motor_params {
	double J;   /* rotor polar moment of inertia, cN*cm*s^2, > 0 */
	double n;   /* damping coefficient, cN*cm*s, >= 0 */
	double m;   /* synchronising torque stiffness, cN*cm/rad, > 0 */
	double chi; /* control-current torque gain, cN*cm/A, != 0 */
};

/* The paper's run (section 5): J = 0.03, n = 0.2, m = 12, chi = 1. */
#define GYR_MOTOR_PAPER_J   0.03
#define GYR_MOTOR_PAPER_N   0.2
#define GYR_MOTOR_PAPER_M   12.0
#define GYR_MOTOR_PAPER_CHI 1.0
/* The paper's step disturbance, cN*cm: M/J = 4 rad/s^2. */
#define GYR_MOTOR_PAPER_STEP_M 0.12

#endif
