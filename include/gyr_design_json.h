/*
 * gyr_design_json.h - one channel's design as JSON members: what
 * `gyroctl gains [--rate]` and `gyrod --check-config` print per channel,
 * written by one function so that the two always say the same thing.
 */
#ifndef GYR_DESIGN_JSON_H
#define GYR_DESIGN_JSON_H

#include "gyr_design.h"
#include "gyr_json.h"

/* Writes the members (no braces) k1, k2, k3, p1, p2, observer_poles,
 * control_poles; with d (the sampled loop at rate_hz; may be NULL) also
 * rate_hz, discrete_rho, discrete_rho_limit, wh, wh_limit, discrete_poles;
 * and with dm (may be NULL; skipped when it has no finite critical delay)
 * delay_margin_periods, delay_critical_periods, delay_critical_s and
 * delay_crossover_rad_s, into the object j has open.  Poles are [re, im]
 * pairs.  Numbers %.10g (j's default). */
void gyr_design_json(struct gyr_json *j, const struct gyr_gains *g, double rate_hz,
		     const struct gyr_discrete *d, const struct gyr_delay_margin *dm);

#endif
