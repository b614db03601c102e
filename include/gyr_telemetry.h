/*
 * gyr_telemetry.h - the LCM messages of one gyrod cycle, filled from the
 * loop's output (no allocation, no I/O): shared by the live daemon, which
 * pushes them into the publisher's ring, and by replay, which writes them
 * to a log.
 */
#ifndef GYR_TELEMETRY_H
#define GYR_TELEMETRY_H

#include <stdint.h>

#include <stdbool.h>

#include "gyr_counters.h"
#include "gyr_loop.h"
#include "lcmtypes/gyrod_command_t.h"
#include "lcmtypes/gyrod_cycle_t.h"
#include "lcmtypes/gyrod_health_t.h"
#include "lcmtypes/gyrod_observer_t.h"
#include "lcmtypes/gyrod_rate_t.h"
#include "lcmtypes/gyrod_raw_t.h"
#include "lcmtypes/gyrod_timing_t.h"

struct gyr_telemetry {
	gyrod_raw_t raw;
	gyrod_observer_t obs;
	gyrod_command_t cmd;
	gyrod_rate_t rate;
	gyrod_timing_t timing;
	gyrod_health_t health;
	gyrod_cycle_t cycle;
};

/* raw, obs, cmd and rate from one cycle's output; utime in us. */
void gyr_telemetry_fill_cycle(struct gyr_telemetry *t, const struct gyr_loop_output *out,
			      int64_t utime);

/* cycle from raw, obs, cmd, rate and timing as they stand. */
void gyr_telemetry_fill_aggregate(struct gyr_telemetry *t);

/* health from the counter list's values (gyr_counters.h: every row, by
 * name), the link state and the cycle's tick and state; the LCM
 * publisher's arrays are gyr_lcm_pub_fill_health's. */
void gyr_telemetry_fill_health(struct gyr_telemetry *t, const struct gyr_counters *c, bool link_up,
			       const struct gyr_loop_output *out, int64_t utime);

#endif
