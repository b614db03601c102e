/* gyr_replay.c - offline replay of a recorded log (see gyr_replay.h). */
#include "gyr_replay.h"

#include <math.h>
#include <stdbool.h>
#include <stdlib.h>
#include <string.h>

#include <sys/stat.h>

#include <lcm/eventlog.h>

#include "gyr_json.h"
#include "gyr_lcm.h"
#include "gyr_telemetry.h"

#define WINDOW 256u /* ticks of replayed estimates kept for the comparison */

struct slot {
	int64_t tick; /* -1: empty */
	gyrod_observer_t obs;
	gyrod_rate_t rate;
};

static struct slot window[WINDOW];

/* One message of chan's type into the log. */
static int write_event(lcm_eventlog_t *log, unsigned chan, int64_t utime, const void *msg)
{
	static uint8_t buf[GYR_LCM_SLOT_BYTES];
	lcm_eventlog_event_t ev;
	const char *name = gyr_lcm_channel_name(chan);
	int size = gyr_lcm_encode(chan, msg, buf, (int)sizeof buf);

	if (size < 0)
		return -1;
	memset(&ev, 0, sizeof ev);
	ev.timestamp = utime;
	ev.channellen = (int32_t)strlen(name);
	ev.datalen = size;
	ev.channel = (char *)name;
	ev.data = buf;
	return lcm_eventlog_write_event(log, &ev);
}

/* One replayed tick: the raw message's fresh samples become SENSOR frames. */
static void replay_tick(struct gyr_loop *lp, const gyrod_raw_t *raw, int64_t tick, uint64_t now,
			struct gyr_loop_output *out)
{
	uint32_t periods = 1u;

	/* Decisions the live loop made on frames the log does not hold come
	 * back from the log's flags: each channel's trust, and a restart from
	 * a sample the innovation gate had rejected runs of (gyr_loop.h). */
	lp->trust_from_log = true;
	if (raw) {
		periods = raw->periods > 0 ? (uint32_t)raw->periods : 1u;
		for (unsigned j = 0; j < GYR_LOOP_CHANNELS; j++) {
			struct gyr_can_sensor s;
			struct gyr_can_frame f;

			lp->ch[j].untrusted_log = (raw->ch_flags[j] & GYR_CAN_CH_UNTRUSTED) != 0;
			lp->ch[j].force_restart = raw->fresh[j] && !lp->ch[j].dead &&
						  (raw->ch_flags[j] & GYR_CAN_CH_OBS_RESET) != 0;

			/* A tick without a fresh sample: the live loop's staleness
			 * decisions used the sample's age, which the log records. */
			if (!raw->fresh[j] && raw->age_us[j] >= 0 && lp->ch[j].ever)
				lp->ch[j].last_rx_ns = now - (uint64_t)raw->age_us[j] * 1000u;
			if (!raw->fresh[j])
				continue;
			s.tr_current_A = raw->tr_current[j];
			s.gamma_rad = raw->gamma[j];
			s.counter = (uint8_t)raw->counter[j];
			/* The log holds the samples used, not every frame received:
			 * the counter checks were made live on all of them and are
			 * not made again on this subsequence (two used samples in a
			 * row may carry one counter, with a second sender between). */
			gyr_can_seq_reset(&lp->ch[j].seq);
			if (gyr_can_encode_sensor(&lp->cfg.ids, j, &s, &f) >= 0)
				gyr_loop_rx(lp, &f, now);
		}
	}
	lp->n.ticks = (uint64_t)tick;
	gyr_loop_step_n(lp, now, periods, out);
	for (unsigned j = 0; j < GYR_LOOP_CHANNELS; j++)
		lp->ch[j].force_restart = false;
}

/* |a - b|, with NaN against a number an infinite difference (fmax would
 * pass over a NaN) and NaN against NaN none. */
static double diff(double a, double b)
{
	if (isnan(a) || isnan(b))
		return isnan(a) && isnan(b) ? 0.0 : (double)INFINITY;
	return fabs(a - b);
}

/* The live estimates (and, from GYROD_CYCLE, the live rates, and the raw
 * message whose flags are reported; NULL when the log has none) against the
 * replayed ones of the same tick. */
static void compare(struct gyr_replay_report *rep, const gyrod_observer_t *live,
		    const gyrod_rate_t *live_rate, const gyrod_raw_t *raw)
{
	const struct slot *s = &window[(uint64_t)live->tick % WINDOW];

	if (s->tick != live->tick)
		return;
	for (unsigned j = 0; j < GYR_LOOP_CHANNELS; j++) {
		/* each quantity's difference, once, and the maximum it feeds */
		const double d[] = {
			diff(s->obs.gamma_est[j], live->gamma_est[j]),
			diff(s->obs.gammadot_est[j], live->gammadot_est[j]),
			diff(s->obs.x3_est[j], live->x3_est[j]),
			diff(s->obs.current[j], live->current[j]),
			live_rate ? diff(s->rate.rate[j], live_rate->rate[j]) : 0.0,
			live_rate ? diff(s->rate.accel[j], live_rate->accel[j]) : 0.0,
		};
		double *const max[] = { &rep->max_diff_gamma, &rep->max_diff_gammadot,
					&rep->max_diff_x3,    &rep->max_diff_current,
					&rep->max_diff_rate,  &rep->max_diff_accel };
		bool differs = false;

		for (unsigned k = 0; k < sizeof d / sizeof d[0]; k++) {
			*max[k] = fmax(*max[k], d[k]);
			differs = differs || d[k] > 0.0;
		}
		if (differs && rep->first_diff_tick < 0) {
			rep->first_diff_tick = live->tick;
			for (unsigned i = 0; raw && i < GYR_LOOP_CHANNELS; i++)
				rep->first_diff_flags[i] = (uint8_t)raw->ch_flags[i];
		}
	}
	rep->compared++;
}

/* ---- what makes a log unfit: corruption and a rate mismatch --------------- */

#define IMPLAUSIBLE_MAG 1e9       /* no estimate or rate of the loop comes near it */
#define RATE_TOLERANCE 0.01       /* relative period difference refused */

static bool within(double v, double lim)
{
	return isnan(v) || fabs(v) <= lim;
}

/* The magnitude a signal of the codec's table reaches (its min is the
 * larger in size): the ranges a logged value cannot exceed.  SENSOR's
 * signals 0 and 1 are tr_current and gamma; COMMAND_FD's 0 is the stator
 * current, the widest the loop sends. */
static double signal_range(enum gyr_can_kind kind, unsigned sig)
{
	return -gyr_can_message_find(kind, 0)->signals[sig].min;
}

/* NULL if raw could have been written by the loop, else what is wrong. */
static const char *implausible_raw(const gyrod_raw_t *raw)
{
	if (raw->tick < 0)
		return "negative tick";
	for (unsigned j = 0; j < GYR_LOOP_CHANNELS; j++) {
		if (!within(raw->gamma[j], signal_range(GYR_CAN_SENSOR, 1)))
			return "gamma beyond the SENSOR range";
		if (!within(raw->tr_current[j], signal_range(GYR_CAN_SENSOR, 0)))
			return "current beyond the SENSOR range";
		if (raw->counter[j] < -1 || raw->counter[j] > 255)
			return "counter outside -1..255";
		if (raw->age_us[j] < -1)
			return "negative sample age";
		if (raw->fresh[j] != 0 && raw->fresh[j] != 1)
			return "fresh flag neither true nor false";
		if (raw->ch_flags[j] < 0 || raw->ch_flags[j] > 0xFF)
			return "channel flags beyond a byte";
	}
	return NULL;
}

static const char *implausible_observer(const gyrod_observer_t *o)
{
	for (unsigned j = 0; j < GYR_LOOP_CHANNELS; j++) {
		if (!within(o->gamma_est[j], IMPLAUSIBLE_MAG) ||
		    !within(o->gammadot_est[j], IMPLAUSIBLE_MAG) ||
		    !within(o->x3_est[j], IMPLAUSIBLE_MAG))
			return "an estimate beyond 1e9";
		if (!within(o->current[j], signal_range(GYR_CAN_COMMAND_FD, 0)))
			return "a current beyond the COMMAND range";
	}
	return NULL;
}

static const char *implausible_cycle(const gyrod_cycle_t *c)
{
	const char *why = implausible_raw(&c->raw);

	if (why)
		return why;
	if (c->raw.tick != c->tick || c->observer.tick != c->tick || c->rate.tick != c->tick)
		return "the cycle's parts disagree on the tick";
	why = implausible_observer(&c->observer);
	for (unsigned j = 0; !why && j < GYR_LOOP_CHANNELS; j++)
		if (!within(c->rate.rate[j], IMPLAUSIBLE_MAG) ||
		    !within(c->rate.accel[j], IMPLAUSIBLE_MAG))
			why = "a rate beyond 1e9";
	return why;
}

/* A message of a replayed type (its first 8 bytes are the type's hash) on
 * a channel that is not the type's: the channel name was corrupted. */
static bool misnamed(const lcm_eventlog_event_t *ev)
{
	const uint8_t *d = ev->data;
	uint64_t h = 0;

	if (ev->datalen < 8)
		return false;
	for (int i = 0; i < 8; i++)
		h = (h << 8) | d[i];
	if (h == (uint64_t)__gyrod_cycle_batch_t_get_hash())
		return strcmp(ev->channel, GYR_LCM_CH_CYCLE) != 0;
	if (h == (uint64_t)__gyrod_raw_t_get_hash())
		return strcmp(ev->channel, GYR_LCM_CH_RAW) != 0;
	return false;
}

/* Count one corrupt event; the first one is described. */
static void note_corrupt(struct gyr_replay_report *rep, int64_t eventnum, const char *what)
{
	if (rep->corrupt++ == 0)
		snprintf(rep->corrupt_first, sizeof rep->corrupt_first, "event %lld: %s",
			 (long long)eventnum, what);
}

/* The recorded rate against the replay's: from a nominal period in ns (>0),
 * else from the raw ticks' times.  0, or -1 with why. */
static int check_rate(struct gyr_replay_report *rep, int64_t nominal_ns, int64_t t0_us,
		      int64_t tick0, int64_t t1_us, int64_t tick1, double rate_hz, char *why,
		      size_t why_len)
{
	double period_s = 0.0;

	if (nominal_ns > 0)
		period_s = (double)nominal_ns * 1e-9;
	else if (tick1 > tick0)
		period_s = (double)(t1_us - t0_us) * 1e-6 / (double)(tick1 - tick0);
	if (!(period_s > 0.0))
		return 0; /* one tick, no timing: nothing to tell the rate by */
	rep->log_rate_hz = 1.0 / period_s;
	if (fabs(period_s * rate_hz - 1.0) <= RATE_TOLERANCE)
		return 0;
	snprintf(why, why_len,
		 "the log was recorded at %.6g Hz (%s), the replay runs at %.6g Hz: give "
		 "--rate %.6g",
		 rep->log_rate_hz, nominal_ns > 0 ? "its nominal period" : "its ticks' times",
		 rate_hz, rep->log_rate_hz);
	return -1;
}

/* State of one replay run. */
struct replay {
	struct gyr_loop lp;
	struct gyr_loop_output out;
	struct gyr_telemetry tm;
	struct gyr_replay_report *rep;
	lcm_eventlog_t *outlog;
	int64_t next_tick;
	int64_t period_ns;
	int64_t tick0, utime0, tick1, utime1; /* first and last replayed tick, us */
};

/* One logged tick: its raw inputs, and the live estimates when the log
 * holds them with it (GYROD_CYCLE; NULL for GYROD_RAW).  0, or -1 when
 * writing the output log failed. */
static int replay_logged(struct replay *r, const gyrod_raw_t *raw, const gyrod_observer_t *live,
			 const gyrod_rate_t *live_rate, int64_t timestamp)
{
	struct gyr_replay_report *rep = r->rep;

	if (r->next_tick < 0)
		r->next_tick = raw->tick;
	/* Ticks missing from the log.  With GYROD_CYCLE the live estimates at
	 * this tick are known: start again from them (a resync, counted).
	 * With GYROD_RAW alone, step the missing ticks without samples, as the
	 * model would. */
	if (r->next_tick < raw->tick && live) {
		rep->gap_ticks += (uint64_t)(raw->tick - r->next_tick);
		rep->resyncs++;
		for (unsigned j = 0; j < GYR_LOOP_CHANNELS; j++) {
			r->lp.ch[j].obs.x[0] = live->gamma_est[j];
			r->lp.ch[j].obs.x[1] = live->gammadot_est[j];
			r->lp.ch[j].obs.x[2] = live->x3_est[j];
			r->lp.ch[j].obs.last_ok = false; /* no step to predict from */
			/* dead before this tick: still without data now, or
			 * restarted by this tick's sample */
			r->lp.ch[j].dead =
				(raw->ch_flags[j] & (GYR_CAN_CH_NO_DATA | GYR_CAN_CH_OBS_RESET)) != 0;
		}
		r->next_tick = raw->tick;
		live = NULL; /* copied, not recomputed: not compared */
	}
	while (r->next_tick < raw->tick) {
		replay_tick(&r->lp, NULL, r->next_tick,
			    (uint64_t)raw->utime * 1000u -
				    (uint64_t)((raw->tick - r->next_tick) * r->period_ns),
			    &r->out);
		rep->gap_ticks++;
		r->next_tick++;
	}
	/* The tick's own time (CLOCK_REALTIME, us): the live loop's freshness
	 * and hold-time rules saw wall-clock ages, which an overrun makes
	 * longer than a tick count says. */
	replay_tick(&r->lp, raw, raw->tick, (uint64_t)raw->utime * 1000u, &r->out);
	r->next_tick = raw->tick + 1;
	rep->raw_events++;
	gyr_telemetry_fill_cycle(&r->tm, &r->out, raw->utime);
	window[(uint64_t)raw->tick % WINDOW].tick = raw->tick;
	window[(uint64_t)raw->tick % WINDOW].obs = r->tm.obs;
	window[(uint64_t)raw->tick % WINDOW].rate = r->tm.rate;
	if (live)
		compare(rep, live, live_rate, raw);
	if (r->outlog &&
	    (write_event(r->outlog, GYR_LCM_RAW, timestamp, &r->tm.raw) ||
	     write_event(r->outlog, GYR_LCM_OBSERVER, timestamp, &r->tm.obs) ||
	     write_event(r->outlog, GYR_LCM_COMMAND, timestamp, &r->tm.cmd) ||
	     write_event(r->outlog, GYR_LCM_RATE, timestamp, &r->tm.rate)))
		return -1;
	return 0;
}

/* Replay one logged cycle unless it is corrupt (counted) or its tick goes
 * back.  0, or -1 when writing the output log failed. */
static int replay_checked(struct replay *r, int64_t eventnum, const gyrod_raw_t *raw,
			  const gyrod_observer_t *live, const gyrod_rate_t *live_rate,
			  int64_t timestamp, const char *implausible)
{
	if (!implausible && r->next_tick >= 0 && raw->tick < r->next_tick)
		implausible = "the tick goes back";
	/* an hour of ticks missing between two events: a tick corrupted, not
	 * a gap to step through */
	if (!implausible && r->next_tick >= 0 &&
	    (double)(raw->tick - r->next_tick) > 3600.0 * 1e9 / (double)r->period_ns)
		implausible = "the tick jumps by more than an hour";
	if (implausible) {
		note_corrupt(r->rep, eventnum, implausible);
		return 0;
	}
	if (r->tick0 < 0) {
		r->tick0 = raw->tick;
		r->utime0 = raw->utime;
	}
	r->tick1 = raw->tick;
	r->utime1 = raw->utime;
	return replay_logged(r, raw, live, live_rate, timestamp);
}

int gyr_replay_run(const char *in_path, const char *out_path, const struct gyr_loop_config *cfg,
		   struct gyr_replay_report *rep, char *why, size_t why_len)
{
	static struct replay r;
	struct stat st;
	lcm_eventlog_t *in;
	lcm_eventlog_event_t *ev;
	int source = 0; /* 1: GYROD_CYCLE, 2: GYROD_RAW + GYROD_OBSERVER */
	int rc = 0;
	int64_t nominal_ns = 0, next_eventnum = 0;
	off_t good_end = 0; /* where the last event read ends */

	memset(rep, 0, sizeof *rep);
	rep->first_diff_tick = -1;
	memset(&r, 0, sizeof r);
	/* read twice (which channel to use, then the replay): a file, not a pipe */
	if (stat(in_path, &st) != 0 || !S_ISREG(st.st_mode)) {
		snprintf(why, why_len, "%s: not a regular file (a log is read twice)", in_path);
		return -1;
	}
	r.rep = rep;
	r.next_tick = -1;
	r.tick0 = -1;
	r.period_ns = (int64_t)llround(1e9 / cfg->rate_hz);
	for (unsigned i = 0; i < WINDOW; i++)
		window[i].tick = -1;
	if (gyr_loop_init(&r.lp, cfg, why, why_len) != GYR_OK)
		return -1;
	in = lcm_eventlog_create(in_path, "r");
	if (!in) {
		snprintf(why, why_len, "cannot read the log %s", in_path);
		return -1;
	}
	/* GYROD_CYCLE holds every cycle; GYROD_RAW/OBSERVER may be a decimated
	 * copy (published before the batch that holds the same tick).  Use
	 * GYROD_CYCLE if the log has it anywhere, else GYROD_RAW. */
	while ((ev = lcm_eventlog_read_next_event(in)) != NULL) {
		if (!strcmp(ev->channel, GYR_LCM_CH_CYCLE))
			source = 1;
		else if (source == 0 && !strcmp(ev->channel, GYR_LCM_CH_RAW))
			source = 2;
		lcm_eventlog_free_event(ev);
		if (source == 1)
			break;
	}
	lcm_eventlog_destroy(in);
	if (source == 0) {
		snprintf(why, why_len, "%s: neither %s nor %s in the log: nothing to replay",
			 in_path, GYR_LCM_CH_CYCLE, GYR_LCM_CH_RAW);
		return -1;
	}
	rep->raw_only = source == 2;
	in = lcm_eventlog_create(in_path, "r"); /* from the start again */
	if (!in) {
		snprintf(why, why_len, "cannot read the log %s", in_path);
		return -1;
	}
	if (out_path) {
		r.outlog = lcm_eventlog_create(out_path, "w");
		if (!r.outlog) {
			snprintf(why, why_len, "cannot write %s", out_path);
			lcm_eventlog_destroy(in);
			return -1;
		}
	}
	while (rc == 0 && (ev = lcm_eventlog_read_next_event(in)) != NULL) {
		bool is_cycle = !strcmp(ev->channel, GYR_LCM_CH_CYCLE);
		bool is_raw = !strcmp(ev->channel, GYR_LCM_CH_RAW);

		good_end = ftello(in->f);
		/* the reader skips what it cannot read: a gap in the numbers */
		if (ev->eventnum != next_eventnum)
			note_corrupt(rep, next_eventnum, "unreadable events skipped");
		next_eventnum = ev->eventnum + 1;
		if (misnamed(ev))
			note_corrupt(rep, ev->eventnum, "a gyrod message on a garbled channel name");
		if (is_cycle && source == 1) {
			gyrod_cycle_batch_t b;
			gyrod_cycle_t one;
			if (gyrod_cycle_batch_t_decode(ev->data, 0, ev->datalen, &b) >= 0) {
				for (int i = 0; rc == 0 && i < b.n; i++) {
					const gyrod_cycle_t *c = &b.cycle[i];
					if (!nominal_ns)
						nominal_ns = c->timing.nominal_period_ns;
					rc = replay_checked(&r, ev->eventnum, &c->raw, &c->observer,
							    &c->rate, c->utime, implausible_cycle(c));
				}
				gyrod_cycle_batch_t_decode_cleanup(&b);
			} else if (gyrod_cycle_t_decode(ev->data, 0, ev->datalen, &one) >= 0) {
				/* a log from before batching: one cycle_t per message */
				if (!nominal_ns)
					nominal_ns = one.timing.nominal_period_ns;
				rc = replay_checked(&r, ev->eventnum, &one.raw, &one.observer,
						    &one.rate, one.utime, implausible_cycle(&one));
			} else {
				rep->undecodable++;
				note_corrupt(rep, ev->eventnum, "a GYROD_CYCLE that does not decode");
			}
		} else if (is_raw && source == 2) {
			gyrod_raw_t raw;
			if (gyrod_raw_t_decode(ev->data, 0, ev->datalen, &raw) >= 0) {
				rc = replay_checked(&r, ev->eventnum, &raw, NULL, NULL,
						    ev->timestamp, implausible_raw(&raw));
			} else {
				rep->undecodable++;
				note_corrupt(rep, ev->eventnum, "a GYROD_RAW that does not decode");
			}
		} else if (source == 2 && !strcmp(ev->channel, GYR_LCM_CH_OBSERVER)) {
			gyrod_observer_t live;
			if (gyrod_observer_t_decode(ev->data, 0, ev->datalen, &live) >= 0 &&
			    !implausible_observer(&live))
				compare(rep, &live, NULL, NULL);
		} else if (source == 2 && !nominal_ns && !strcmp(ev->channel, GYR_LCM_CH_TIMING)) {
			gyrod_timing_t t;
			if (gyrod_timing_t_decode(ev->data, 0, ev->datalen, &t) >= 0)
				nominal_ns = t.nominal_period_ns;
		}
		lcm_eventlog_free_event(ev);
	}
	/* the reader stops at an event it cannot read to its end */
	if (rc == 0 && good_end < st.st_size)
		note_corrupt(rep, next_eventnum, "the rest of the log cannot be read");
	if (rc)
		snprintf(why, why_len, "write to %s failed", out_path);
	else if (rep->corrupt)
		snprintf(why, why_len, "%s: corrupted: %llu events skipped (the first at %s)",
			 in_path, (unsigned long long)rep->corrupt, rep->corrupt_first);
	else if (rep->raw_events == 0)
		snprintf(why, why_len, "%s: nothing to replay (no %s message)", in_path,
			 source == 1 ? GYR_LCM_CH_CYCLE : GYR_LCM_CH_RAW);
	else
		rc = check_rate(rep, nominal_ns, r.utime0, r.tick0, r.utime1, r.tick1,
				cfg->rate_hz, why, why_len);
	if (rep->corrupt || rep->raw_events == 0)
		rc = -1;
	lcm_eventlog_destroy(in);
	if (r.outlog)
		lcm_eventlog_destroy(r.outlog);
	return rc;
}

/* An infinite difference (NaN against a number) is written as null, as
 * the JSON writer writes every number that is not finite. */
int gyr_replay_print(FILE *f, const struct gyr_replay_report *r)
{
	struct gyr_json j;

	gyr_json_begin(&j, f, false);
	j.num_fmt = "%.6g";
	gyr_json_obj(&j, NULL);
	gyr_json_obj(&j, "replay");
	gyr_json_u64(&j, "raw_events", r->raw_events);
	gyr_json_u64(&j, "gap_ticks", r->gap_ticks);
	gyr_json_u64(&j, "resyncs", r->resyncs);
	gyr_json_u64(&j, "compared", r->compared);
	gyr_json_u64(&j, "undecodable", r->undecodable);
	gyr_json_num(&j, "max_diff_gamma", r->max_diff_gamma);
	gyr_json_num(&j, "max_diff_gammadot", r->max_diff_gammadot);
	gyr_json_num(&j, "max_diff_x3", r->max_diff_x3);
	gyr_json_num(&j, "max_diff_current", r->max_diff_current);
	gyr_json_num(&j, "max_diff_rate", r->max_diff_rate);
	gyr_json_num(&j, "max_diff_accel", r->max_diff_accel);
	gyr_json_i64(&j, "first_diff_tick", r->first_diff_tick);
	gyr_json_arr(&j, "first_diff_flags");
	for (unsigned k = 0; k < GYR_LOOP_CHANNELS; k++)
		gyr_json_u64(&j, NULL, r->first_diff_flags[k]);
	gyr_json_end(&j);
	gyr_json_str(&j, "source", r->raw_only ? GYR_LCM_CH_RAW : GYR_LCM_CH_CYCLE);
	gyr_json_num(&j, "log_rate_hz", r->log_rate_hz > 0.0 ? r->log_rate_hz : (double)NAN);
	gyr_json_u64(&j, "corrupt", r->corrupt);
	gyr_json_end(&j);
	gyr_json_end(&j);
	return gyr_json_finish(&j);
}
