/*
 * gyr_err.h - the one error-code family of gyrod's modules.
 *
 * 0 is success; a failure is a negative code, and no two meanings share a
 * number:
 *   -1 .. -4095   -errno, from the adapters (src/io: sockets, files, LCM)
 *                 and the clock (the kernel's range);
 *   below -4096   the pure core's codes, one block of 100 per module:
 *                 GYR_E*       (-4101..)  polynomials, design, observer, loop
 *                 GYR_PLANT_E* (-4201..)  plant model and profiles
 *                 GYR_CAN_E*   (-4301..)  codec and identifiers
 *                 GYR_COMP_E*  (-4401..)  rate compensation
 *                 GYR_EVAL_E*  (-4501..)  offline evaluation
 * so that a code handed up from any layer can be told apart and named
 * (gyr_strerror).  The functions documented as "0 or -1, with the reason
 * in a buffer" (gyr_config, gyr_json, gyr_opt, the outputs) are not part
 * of the family: their -1 says "see the reason".  Pure: no I/O.
 */
#ifndef GYR_ERR_H
#define GYR_ERR_H

#define GYR_OK 0

#define GYR_ERRNO_MAX    4095   /* -errno lies in [-GYR_ERRNO_MAX, -1] */
#define GYR_E_CORE_BASE  (-4100)
#define GYR_E_PLANT_BASE (-4200)
#define GYR_E_CAN_BASE   (-4300)
#define GYR_E_COMP_BASE  (-4400)
#define GYR_E_EVAL_BASE  (-4500)
#define GYR_E_LAST_BASE  (-4600) /* the blocks end above this */

/* What code means: the core's code's text, strerror's for -errno, "ok"
 * for 0, and "unknown error code" for anything else.  Never NULL. */
const char *gyr_strerror(int code);

#endif
