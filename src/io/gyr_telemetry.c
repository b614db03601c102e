/* gyr_telemetry.c - one cycle's LCM messages (see gyr_telemetry.h). */
#include "gyr_telemetry.h"

#include <stdint.h>
#include <string.h>

void gyr_telemetry_fill_cycle(struct gyr_telemetry *t, const struct gyr_loop_output *out,
			      int64_t utime)
{
	int64_t tick = (int64_t)out->tick;

	t->raw.utime = t->obs.utime = t->cmd.utime = t->rate.utime = utime;
	t->raw.tick = t->obs.tick = t->cmd.tick = t->rate.tick = tick;
	for (unsigned j = 0; j < GYR_LOOP_CHANNELS; j++) {
		const struct gyr_observer_out *o = &out->obs[j];

		t->raw.tr_current[j] = out->tr_current[j];
		t->raw.gamma[j] = out->gamma_meas[j];
		t->raw.counter[j] = (int16_t)out->counter[j];
		/* int32 us: ages past 2000 s (longer than any hold_max_s) clamp */
		t->raw.age_us[j] = out->age_us[j] > 2000000000LL ? 2000000000
							       : (int32_t)out->age_us[j];
		t->raw.fresh[j] = out->fresh[j];
		t->raw.ch_flags[j] = out->ch_flags[j];

		t->obs.gamma_est[j] = o->x[0];
		t->obs.gammadot_est[j] = o->x[1];
		t->obs.x3_est[j] = o->x[2];
		t->obs.innovation[j] = o->innovation;
		t->obs.current[j] = out->current[j];
		t->obs.saturated[j] = o->saturated;
		t->obs.predicted[j] = !out->fresh[j];

		t->cmd.stator_current[j] = out->current[j];
		t->cmd.correction_current[j] = out->correction[j];
		t->cmd.flags[j] = out->cmd_flags[j];
		t->cmd.counter[j] = (int16_t)(out->tick & 0xFFu);
	}
	t->raw.periods = (int32_t)(out->periods > INT32_MAX ? INT32_MAX : out->periods);
	for (unsigned a = 0; a < 3; a++) {
		t->rate.rate[a] = out->rate[a];
		t->rate.accel[a] = out->accel[a];
		t->rate.rate_uncorrected[a] = out->rate_uncorrected[a];
	}
}

#define FILL_(src, rej, name, unit, who, meaning) h->name = (int64_t)c->name;
#define FILL_CH_(src, rej, name, unit, who, meaning) \
	for (unsigned j = 0; j < GYR_LOOP_CHANNELS; j++) \
		h->name[j] = (int64_t)c->name[j];

void gyr_telemetry_fill_health(struct gyr_telemetry *t, const struct gyr_counters *c, bool link_up,
			       const struct gyr_loop_output *out, int64_t utime)
{
	gyrod_health_t *h = &t->health;

	h->utime = utime;
	h->tick = (int64_t)out->tick;
	h->state = (int8_t)out->state;
	h->link_up = link_up;
	GYR_COUNTERS(FILL_, FILL_CH_)
}

void gyr_telemetry_fill_aggregate(struct gyr_telemetry *t)
{
	t->cycle.utime = t->raw.utime;
	t->cycle.tick = t->raw.tick;
	t->cycle.raw = t->raw;
	t->cycle.observer = t->obs;
	t->cycle.command = t->cmd;
	t->cycle.rate = t->rate;
	t->cycle.timing = t->timing;
}
