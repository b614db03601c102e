/* gyr_replay.c - offline replay of a recorded log (see gyr_replay.h). */
#include "gyr_replay.h"

#include <math.h>
#include <stdbool.h>
#include <stdlib.h>
#include <string.h>

#include <lcm/eventlog.h>

#include "gyr_lcm.h"
#include "gyr_telemetry.h"

#define WINDOW 256u /* ticks of replayed estimates kept for the comparison */

struct slot {
	int64_t tick; /* -1: empty */
	gyrod_observer_t obs;
};

static struct slot window[WINDOW];

static int write_event(lcm_eventlog_t *log, const char *chan, int64_t utime, const void *msg,
		       int (*enc)(void *, int, int, const void *), int size)
{
	static uint8_t buf[GYR_LCM_SLOT_BYTES];
	lcm_eventlog_event_t ev;

	if (size < 0 || size > (int)sizeof buf || enc(buf, 0, (int)sizeof buf, msg) < 0)
		return -1;
	memset(&ev, 0, sizeof ev);
	ev.timestamp = utime;
	ev.channellen = (int32_t)strlen(chan);
	ev.datalen = size;
	ev.channel = (char *)chan;
	ev.data = buf;
	return lcm_eventlog_write_event(log, &ev);
}

static int enc_obs(void *b, int o, int m, const void *msg)
{
	return gyrod_observer_t_encode(b, o, m, msg);
}
static int enc_cmd(void *b, int o, int m, const void *msg)
{
	return gyrod_command_t_encode(b, o, m, msg);
}
static int enc_rate(void *b, int o, int m, const void *msg)
{
	return gyrod_rate_t_encode(b, o, m, msg);
}
static int enc_raw(void *b, int o, int m, const void *msg)
{
	return gyrod_raw_t_encode(b, o, m, msg);
}

/* One replayed tick: the raw message's fresh samples become SENSOR frames. */
static void replay_tick(struct gyr_loop *lp, const gyrod_raw_t *raw, int64_t tick, uint64_t now,
			struct gyr_loop_output *out)
{
	if (raw) {
		for (unsigned j = 0; j < GYR_LOOP_CHANNELS; j++) {
			struct gyr_can_sensor s;
			struct gyr_can_frame f;

			/* A tick without a fresh sample: the live loop's staleness
			 * decisions used the sample's age, which the log records. */
			if (!raw->fresh[j] && raw->age_us[j] >= 0 && lp->ch[j].ever)
				lp->ch[j].last_rx_ns = now - (uint64_t)raw->age_us[j] * 1000u;
			if (!raw->fresh[j])
				continue;
			s.tr_current_A = raw->tr_current[j];
			s.gamma_rad = raw->gamma[j];
			s.counter = (uint8_t)raw->counter[j];
			if (gyr_can_encode_sensor(&lp->cfg.ids, j, &s, &f) >= 0)
				gyr_loop_rx(lp, &f, now);
		}
	}
	lp->n.ticks = (uint64_t)tick;
	gyr_loop_step(lp, now, out);
}

static void compare(struct gyr_replay_report *rep, const gyrod_observer_t *live)
{
	const struct slot *s = &window[(uint64_t)live->tick % WINDOW];

	if (s->tick != live->tick)
		return;
	for (unsigned j = 0; j < GYR_LOOP_CHANNELS; j++) {
		rep->max_diff_gamma = fmax(rep->max_diff_gamma,
					   fabs(s->obs.gamma_est[j] - live->gamma_est[j]));
		rep->max_diff_gammadot = fmax(rep->max_diff_gammadot,
					      fabs(s->obs.gammadot_est[j] - live->gammadot_est[j]));
		rep->max_diff_x3 = fmax(rep->max_diff_x3, fabs(s->obs.x3_est[j] - live->x3_est[j]));
		rep->max_diff_current =
			fmax(rep->max_diff_current, fabs(s->obs.current[j] - live->current[j]));
	}
	rep->compared++;
}

int gyr_replay_run(const char *in_path, const char *out_path, const struct gyr_loop_config *cfg,
		   struct gyr_replay_report *rep, char *why, size_t why_len)
{
	static struct gyr_loop lp;
	static struct gyr_loop_output out;
	static struct gyr_telemetry tm;
	lcm_eventlog_t *in, *outlog = NULL;
	lcm_eventlog_event_t *ev;
	int64_t next_tick = -1, period_ns = (int64_t)llround(1e9 / cfg->rate_hz);
	gyrod_observer_t live;
	bool have_live = false;
	int source = 0; /* 1: GYROD_CYCLE, 2: GYROD_RAW + GYROD_OBSERVER */
	int rc = 0;

	memset(rep, 0, sizeof *rep);
	for (unsigned i = 0; i < WINDOW; i++)
		window[i].tick = -1;
	if (gyr_loop_init(&lp, cfg, why, why_len) != GYR_OK)
		return -1;
	in = lcm_eventlog_create(in_path, "r");
	if (!in) {
		snprintf(why, why_len, "cannot read the log %s", in_path);
		return -1;
	}
	if (out_path) {
		outlog = lcm_eventlog_create(out_path, "w");
		if (!outlog) {
			snprintf(why, why_len, "cannot write %s", out_path);
			lcm_eventlog_destroy(in);
			return -1;
		}
	}
	while ((ev = lcm_eventlog_read_next_event(in)) != NULL) {
		bool is_cycle = !strcmp(ev->channel, GYR_LCM_CH_CYCLE);
		bool is_raw = !strcmp(ev->channel, GYR_LCM_CH_RAW);

		/* GYROD_CYCLE holds every cycle; GYROD_RAW/OBSERVER may be a
		 * decimated copy.  Use whichever comes first (gyrod publishes the
		 * cycle first) and only that. */
		if (source == 0 && (is_cycle || is_raw))
			source = is_cycle ? 1 : 2;
		if ((is_cycle && source == 1) || (is_raw && source == 2)) {
			gyrod_raw_t raw;

			if (is_cycle) {
				gyrod_cycle_t cyc;
				if (gyrod_cycle_t_decode(ev->data, 0, ev->datalen, &cyc) < 0) {
					lcm_eventlog_free_event(ev);
					continue;
				}
				raw = cyc.raw;
				live = cyc.observer;
				have_live = true;
			} else if (gyrod_raw_t_decode(ev->data, 0, ev->datalen, &raw) < 0) {
				lcm_eventlog_free_event(ev);
				continue;
			}
			if (next_tick < 0)
				next_tick = raw.tick;
			/* Ticks missing from the log.  With GYROD_CYCLE the live
			 * estimates at this tick are known: start again from them
			 * (a resync, counted).  With GYROD_RAW alone, step the
			 * missing ticks without samples, as the model would. */
			if (next_tick < raw.tick && have_live) {
				rep->gap_ticks += (uint64_t)(raw.tick - next_tick);
				rep->resyncs++;
				for (unsigned j = 0; j < GYR_LOOP_CHANNELS; j++) {
					lp.ch[j].obs.x[0] = live.gamma_est[j];
					lp.ch[j].obs.x[1] = live.gammadot_est[j];
					lp.ch[j].obs.x[2] = live.x3_est[j];
					/* dead before this tick: still without data now,
					 * or restarted by this tick's sample */
					lp.ch[j].dead = (raw.ch_flags[j] & (GYR_CAN_CH_NO_DATA |
									 GYR_CAN_CH_OBS_RESET)) != 0;
				}
				next_tick = raw.tick;
				have_live = false; /* copied, not recomputed: not compared */
			}
			while (next_tick < raw.tick) {
				replay_tick(&lp, NULL, next_tick,
					    (uint64_t)raw.utime * 1000u -
						    (uint64_t)((raw.tick - next_tick) * period_ns),
					    &out);
				rep->gap_ticks++;
				next_tick++;
			}
			/* The tick's own time (CLOCK_REALTIME, us): the live loop's
			 * freshness and hold-time rules saw wall-clock ages, which an
			 * overrun makes longer than a tick count says. */
			replay_tick(&lp, &raw, raw.tick, (uint64_t)raw.utime * 1000u, &out);
			next_tick = raw.tick + 1;
			rep->raw_events++;
			gyr_telemetry_fill_cycle(&tm, &out, raw.utime);
			window[(uint64_t)raw.tick % WINDOW].tick = raw.tick;
			window[(uint64_t)raw.tick % WINDOW].obs = tm.obs;
			if (have_live) {
				compare(rep, &live);
				have_live = false;
			}
			if (outlog &&
			    (write_event(outlog, GYR_LCM_CH_RAW, ev->timestamp, &tm.raw, enc_raw,
					 gyrod_raw_t_encoded_size(&tm.raw)) ||
			     write_event(outlog, GYR_LCM_CH_OBSERVER, ev->timestamp, &tm.obs, enc_obs,
					 gyrod_observer_t_encoded_size(&tm.obs)) ||
			     write_event(outlog, GYR_LCM_CH_COMMAND, ev->timestamp, &tm.cmd, enc_cmd,
					 gyrod_command_t_encoded_size(&tm.cmd)) ||
			     write_event(outlog, GYR_LCM_CH_RATE, ev->timestamp, &tm.rate, enc_rate,
					 gyrod_rate_t_encoded_size(&tm.rate)))) {
				snprintf(why, why_len, "write to %s failed", out_path);
				rc = -1;
				lcm_eventlog_free_event(ev);
				break;
			}
		} else if (source == 2 && !strcmp(ev->channel, GYR_LCM_CH_OBSERVER)) {
			if (gyrod_observer_t_decode(ev->data, 0, ev->datalen, &live) >= 0)
				compare(rep, &live);
		}
		lcm_eventlog_free_event(ev);
	}
	lcm_eventlog_destroy(in);
	if (outlog)
		lcm_eventlog_destroy(outlog);
	return rc;
}

void gyr_replay_print(FILE *f, const struct gyr_replay_report *r)
{
	fprintf(f,
		"{\"replay\":{\"raw_events\":%llu,\"gap_ticks\":%llu,\"resyncs\":%llu,"
		"\"compared\":%llu,"
		"\"max_diff_gamma\":%.6g,\"max_diff_gammadot\":%.6g,\"max_diff_x3\":%.6g,"
		"\"max_diff_current\":%.6g}}\n",
		(unsigned long long)r->raw_events, (unsigned long long)r->gap_ticks,
		(unsigned long long)r->resyncs, (unsigned long long)r->compared, r->max_diff_gamma, r->max_diff_gammadot,
		r->max_diff_x3, r->max_diff_current);
}
