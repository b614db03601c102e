/*
 * gyrod_cycle.c - the daemon's cycle (see gyrod.h): drain the CAN port,
 * step the pure loop, send, publish, and between cycles apply a prepared
 * reload and do the housekeeping (watchdog, link check, STATUS).  Nothing
 * here allocates or blocks beyond the clock's sleep and the port's wait;
 * the decisions are the core's (gyr_loop, gyr_link, gyr_sched).
 */
#include <errno.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <string.h>

#include "gyr_flightlog.h"
#include "gyr_journal.h"
#include "gyrod.h"

static bool stopping(const struct gyrod *d)
{
	return d->stop && *d->stop;
}

void gyrod_rt_log(struct gyrod *d, const char *fmt, ...)
{
	char buf[GYROD_RT_LOG_BYTES];
	va_list ap;
	int n;

	va_start(ap, fmt);
	n = vsnprintf(buf, sizeof buf, fmt, ap);
	va_end(ap);
	if (n < 0)
		return;
	if (!d->helper_on) { /* no thread to hand it to */
		fputs(buf, stderr);
		return;
	}
	(void)gyr_ring_push(&d->rt_log, 0, buf,
			    (size_t)n < sizeof buf ? (size_t)n : sizeof buf - 1u);
}

void gyrod_rt_log_flush(struct gyrod *d)
{
	char buf[GYROD_RT_LOG_BYTES + 1];
	unsigned chan;
	size_t len;

	while (gyr_ring_pop(&d->rt_log, &chan, buf, GYROD_RT_LOG_BYTES, &len) == 1) {
		buf[len] = '\0';
		fputs(buf, stderr);
	}
}

void gyrod_init(struct gyrod *d)
{
	memset(d, 0, sizeof *d);
	gyr_notify_init(&d->notify);
	atomic_init(&d->swap_ready, 0);
	atomic_init(&d->helper_stop, false);
	gyr_ring_init(&d->rt_log, d->rt_log_storage, GYROD_RT_LOG_SLOTS, GYROD_RT_LOG_BYTES);
}

void gyrod_start(struct gyrod *d)
{
	int64_t now = d->clock.now_ns(d->clock.ctx);

	d->period_ns = (int64_t)llround(1e9 / d->cfg.loop.rate_hz);
	d->carry.n = 0;
	memset(&d->tx, 0, sizeof d->tx);
	gyr_link_init(&d->link);
	gyr_hist_reset(&d->lateness);
	gyr_hist_reset(&d->exec);
	d->last_wake_ns = d->max_late_ns = d->max_exec_ns = 0;
	d->rx_netdown = d->rx_other_err = d->sync_timeouts = 0;
	for (unsigned j = 0; j < GYR_LOOP_CHANNELS; j++)
		d->peak_gamma[j] = d->peak_current[j] = 0.0;
	d->t_start_ns = now;
	d->t_end_ns = now;
	d->hk_next_ns = now;
	/* the periodic STATUS from 10 s on: until then systemctl status shows
	 * the mode and rate announced at READY */
	d->status_next_ns = now + GYROD_STATUS_NS;
	d->end_ns = d->duration_s > 0.0 ? now + (int64_t)llround(d->duration_s * 1e9) : 0;
	gyr_sched_start(&d->sched, d->period_ns, now);
}

/* Drain the port, a batch per call.  In sync mode the frames that follow a
 * SYNC in the same batch belong to the next cycle (gyr_loop's carry). */
static void drain_rx(struct gyrod *d, int64_t now_ns, bool stop_at_sync)
{
	struct gyr_can_frame f[GYROD_RX_BATCH];

	if (gyr_loop_rx_carried(&d->loop, &d->carry, (uint64_t)now_ns, stop_at_sync))
		return;
	for (;;) {
		int n = d->port.ops->recv_many(d->port.ctx, f, GYROD_RX_BATCH);

		if (n <= 0) {
			if (n == -ENETDOWN)
				d->rx_netdown++;
			else if (n < 0 && !(n == -EBADF && d->link.down))
				d->rx_other_err++;
			return;
		}
		if (gyr_loop_rx_feed(&d->loop, &d->carry, f, (unsigned)n, (uint64_t)now_ns,
				     stop_at_sync))
			return;
	}
}

static void send_frames(struct gyrod *d, const struct gyr_can_frame *frames, unsigned n)
{
	int err[GYROD_RX_BATCH];

	for (unsigned off = 0; off < n; off += GYROD_RX_BATCH) {
		unsigned m = n - off < GYROD_RX_BATCH ? n - off : GYROD_RX_BATCH;

		(void)d->port.ops->send_many(d->port.ctx, frames + off, m, err);
		for (unsigned i = 0; i < m; i++)
			gyr_socketcan_tx_count(&d->tx, err[i], d->link.down);
	}
}

/* The CAN link, checked every GYROD_HOUSEKEEPING_NS (gyr_link decides).
 * Down (administratively, no carrier / bus-off, or gone): the loop keeps
 * running on its clock, every channel goes stale, then to zero current;
 * sends fail and are counted.  Back up: the same socket keeps working
 * unless the interface was re-created (a new index), in which case it is
 * reopened; samples are accepted again and the observers restart
 * (gyr_loop's recovery). */
static void link_check(struct gyrod *d, int64_t now)
{
	bool up = d->port.ops->link_up(d->port.ctx);
	bool same = !up || d->port.ops->same_iface(d->port.ctx);
	unsigned ev = gyr_link_check(&d->link, now, up, same);
	unsigned long long samples = (unsigned long long)d->loop.n.rx_samples;
	char why[160];

	if (ev & GYR_LINK_REOPEN) {
		int rc = d->port.ops->reopen(d->port.ctx, why, sizeof why);
		ev = gyr_link_reopened(&d->link, now, rc == 0);
	}
	if ((ev & GYR_LINK_WENT_DOWN) && !(ev & GYR_LINK_REOPEN_FAILED)) {
		gyrod_rt_log(d, GYR_LOG_WARN "gyrod: CAN %s is down; running on, retrying every %lld ms "
			     "(samples accepted so far: %llu)\n",
			     d->cfg.iface, GYROD_HOUSEKEEPING_NS / 1000000, samples);
		gyr_notify_send(&d->notify, "STATUS=CAN link down; retrying");
	}
	if (ev & GYR_LINK_REOPENED)
		gyrod_rt_log(d, GYR_LOG_WARN "gyrod: CAN %s was re-created; socket reopened (samples accepted "
			     "so far: %llu)\n",
			     d->cfg.iface, samples);
	if (ev & GYR_LINK_RECOVERED) {
		gyrod_rt_log(d, GYR_LOG_NOTICE "gyrod: CAN %s is back after %.3f s (samples accepted so far: %llu)\n",
			     d->cfg.iface, (double)d->link.last_outage_ns * 1e-9, samples);
		gyr_notify_send(&d->notify, "STATUS=running; CAN link recovered");
	}
}

/* Off the cycle's timed part, every GYROD_HOUSEKEEPING_NS (the 100th cycle
 * at 1 kHz): the watchdog, the link, and now and then a STATUS line. */
static void housekeeping(struct gyrod *d, int64_t now)
{
	if (now < d->hk_next_ns)
		return;
	d->hk_next_ns = now + GYROD_HOUSEKEEPING_NS;
	if (d->notify.watchdog_ns)
		gyr_notify_send(&d->notify, "WATCHDOG=1");
	link_check(d, now);
	/* a change of the own log's state is told at once, not at the next 10 s */
	int log_state = d->lcm_on ? atomic_load_explicit(&d->pub.flog.state, memory_order_relaxed)
				  : 0;
	bool due = now >= d->status_next_ns || log_state != d->log_state_told;

	if (gyr_notify_on(&d->notify) && due && !d->link.down) {
		char msg[224], logtxt[64] = "";
		int err = atomic_load_explicit(&d->pub.flog.last_errno, memory_order_relaxed);

		d->status_next_ns = now + GYROD_STATUS_NS;
		d->log_state_told = log_state;
		if (log_state == GYR_FLIGHTLOG_FAILING)
			snprintf(logtxt, sizeof logtxt, "; LOG FAILING (errno %d), retrying", err);
		else if (log_state == GYR_FLIGHTLOG_WRITING)
			snprintf(logtxt, sizeof logtxt, "; logging");
		snprintf(msg, sizeof msg,
			 "STATUS=running: %llu cycles, %llu overruns, %llu samples, %llu rejected%s",
			 (unsigned long long)d->sched.cycles, (unsigned long long)d->sched.overruns,
			 (unsigned long long)d->loop.n.rx_samples,
			 (unsigned long long)gyr_loop_rx_rejected(&d->loop.n), logtxt);
		gyr_notify_send(&d->notify, msg);
	}
}

/* A prepared reload, applied between two cycles. */
static void apply_reload(struct gyrod *d)
{
	if (!atomic_load_explicit(&d->swap_ready, memory_order_acquire))
		return;
	gyr_loop_swap_design(&d->loop, &d->swap_cfg, d->swap_d, &d->swap_strides);
	d->reloads_applied++;
	atomic_store_explicit(&d->swap_ready, 0, memory_order_release);
}

/* Sync mode: wait for the next SYNC, draining sensor frames as they come.
 * Time in sync mode is logical (the tick times the SYNCs stand for), so the
 * loop's freshness rules count ticks, not however long the simulator took:
 * the run is deterministic. */
static int wait_for_sync(struct gyrod *d, int64_t logical_ns)
{
	int64_t deadline = d->clock.now_ns(d->clock.ctx) + (int64_t)(d->cfg.sync_timeout_s * 1e9);

	while (!stopping(d)) {
		int64_t now = d->clock.now_ns(d->clock.ctx);
		int rc;

		drain_rx(d, logical_ns, true);
		if (d->loop.sync_seen)
			return 0;
		if (now >= deadline) {
			d->sync_timeouts++;
			return -ETIMEDOUT;
		}
		housekeeping(d, now);
		rc = d->port.ops->wait(d->port.ctx, deadline - now < GYROD_HOUSEKEEPING_NS
							    ? deadline - now
							    : GYROD_HOUSEKEEPING_NS);
		if (rc < 0 && rc != -EINTR && !d->link.down)
			return rc;
		if (rc < 0 && rc != -EINTR) /* no socket while the link recovers */
			(void)d->clock.sleep_until(d->clock.ctx,
						   d->clock.now_ns(d->clock.ctx) + 10000000LL);
		else if (rc == 0 && d->clock.now_ns(d->clock.ctx) == now)
			/* a clock that does not run by itself (the test's): move on */
			(void)d->clock.sleep_until(d->clock.ctx,
						   now + (deadline - now < GYROD_HOUSEKEEPING_NS
								  ? deadline - now
								  : GYROD_HOUSEKEEPING_NS));
	}
	return -EINTR;
}

/* Encode this cycle's messages into the ring: no lock, no allocation. */
static void publish_cycle(struct gyrod *d, int64_t now, int64_t t_exec)
{
	int64_t utime = gyr_lcm_utime_now();
	int64_t late = d->cfg.mode == GYR_CONFIG_MODE_TIMER
			       ? now - (d->sched.next_ns - d->sched.period_ns)
			       : 0;
	gyrod_timing_t *t = &d->tm.timing;
	uint64_t tick = d->out.tick;
	double health_every = d->cfg.loop.rate_hz / 10.0 > 1.0 ? d->cfg.loop.rate_hz / 10.0 : 1.0;

	d->max_late_ns = late > d->max_late_ns ? late : d->max_late_ns;
	d->max_exec_ns = t_exec > d->max_exec_ns ? t_exec : d->max_exec_ns;
	if (tick % d->cfg.lcm_decimate == 0 || (d->cfg.lcm_split && tick % d->cfg.lcm_split == 0)) {
		gyr_telemetry_fill_cycle(&d->tm, &d->out, utime);
		t->utime = utime;
		t->tick = (int64_t)tick;
		t->period_ns = d->last_wake_ns ? now - d->last_wake_ns : 0;
		t->lateness_ns = late;
		t->exec_ns = t_exec;
		t->overruns = (int64_t)d->sched.overruns;
		t->cycles = (int64_t)d->sched.cycles;
		t->max_lateness_ns = d->max_late_ns;
		t->max_exec_ns = d->max_exec_ns;
		t->nominal_period_ns = d->sched.period_ns;
	}
	/* The whole cycle in one message: what the logs are made of. */
	if (tick % d->cfg.lcm_decimate == 0) {
		gyr_telemetry_fill_aggregate(&d->tm);
		gyr_lcm_pub_cycle(&d->pub, &d->tm.cycle);
	}
	/* The same structs on a channel each, for watching (lcm-spy). */
	if (d->cfg.lcm_split && tick % d->cfg.lcm_split == 0) {
		gyr_lcm_pub_raw(&d->pub, &d->tm.raw);
		gyr_lcm_pub_observer(&d->pub, &d->tm.obs);
		gyr_lcm_pub_command(&d->pub, &d->tm.cmd);
		gyr_lcm_pub_rate(&d->pub, &d->tm.rate);
		gyr_lcm_pub_timing(&d->pub, t);
	}
	/* health at 10 Hz whatever the rate, and on the first cycle */
	if (tick % (uint64_t)health_every == 0) {
		gyrod_fill_health(d, now, utime);
		gyr_lcm_pub_health(&d->pub, &d->tm.health);
	}
	d->last_wake_ns = now;
}

int gyrod_cycle(struct gyrod *d)
{
	struct gyr_port_counts pc;
	int64_t now, t_exec, step_ns;
	uint32_t periods = 1u;

	if (d->cfg.mode == GYR_CONFIG_MODE_TIMER) {
		gyr_sched_before_sleep(&d->sched, d->clock.now_ns(d->clock.ctx));
		if (d->clock.sleep_until(d->clock.ctx, d->sched.next_ns) == -EINTR)
			return stopping(d) ? 1 : 0;
		now = d->clock.now_ns(d->clock.ctx);
		gyr_hist_add(&d->lateness, gyr_sched_after_wake(&d->sched, now));
		drain_rx(d, now, false);
		step_ns = now;
		/* time-true: the whole periods since the last step */
		periods = gyr_sched_step_periods(&d->sched, now);
	} else {
		int64_t logical = (int64_t)d->sched.cycles * d->period_ns;
		if (wait_for_sync(d, logical) != 0)
			return 1;
		now = d->clock.now_ns(d->clock.ctx);
		step_ns = logical;
		d->sched.cycles++;
	}
	d->port.ops->counts(d->port.ctx, &pc);
	gyr_loop_set_adapter_counts(&d->loop, d->sched.overruns, pc.rx_error_frames);
	gyr_loop_step_n(&d->loop, (uint64_t)step_ns, periods, &d->out);
	send_frames(d, d->out.frames, d->out.n_frames);
	for (unsigned j = 0; j < GYR_LOOP_CHANNELS; j++) {
		if (!isnan(d->out.gamma_meas[j]))
			d->peak_gamma[j] = fmax(d->peak_gamma[j], fabs(d->out.gamma_meas[j]));
		d->peak_current[j] = fmax(d->peak_current[j], fabs(d->out.current[j]));
	}
	t_exec = d->clock.now_ns(d->clock.ctx) - now;
	gyr_hist_add(&d->exec, t_exec);
	if (d->lcm_on)
		publish_cycle(d, now, t_exec);
	/* between cycles, outside the timed part */
	apply_reload(d);
	housekeeping(d, now);
	return d->end_ns && now >= d->end_ns ? 1 : 0;
}

void gyrod_finish(struct gyrod *d)
{
	d->t_end_ns = d->clock.now_ns(d->clock.ctx);
}

void gyrod_stop_outputs(struct gyrod *d)
{
	struct gyr_can_frame frames[GYR_LOOP_ZERO_FRAMES];
	unsigned n = gyr_loop_zero_commands(&d->loop, frames);

	send_frames(d, frames, n);
}

void gyrod_counters(const struct gyrod *d, int64_t now_ns, struct gyr_counters *c)
{
	struct gyr_port_counts pc;

	d->port.ops->counts(d->port.ctx, &pc);
	gyr_counters_from_loop(c, &d->loop.n);
	c->tx_frames = d->tx.frames;
	c->tx_other = d->tx.other;
	c->tx_enobufs = d->tx.enobufs;
	c->tx_netdown = d->tx.netdown;
	c->rx_overflow = pc.rx_dropped;
	c->rx_error_frames = pc.rx_error_frames;
	c->rx_busoff = pc.rx_busoff;
	c->rx_malformed = pc.rx_malformed;
	c->rx_netdown = d->rx_netdown;
	c->rx_other_errors = d->rx_other_err;
	c->overruns = d->sched.overruns;
	c->sync_timeouts = d->sync_timeouts;
	c->link_down_events = d->link.down_events;
	c->link_recoveries = d->link.recoveries;
	c->link_reopens = d->link.reopens;
	c->link_reopen_failures = d->link.reopen_failures;
	c->link_down_us = (uint64_t)(gyr_link_down_ns(&d->link, now_ns) / 1000);
	c->reloads_applied = d->reloads_applied;
	c->reloads_refused = atomic_load_explicit(&d->reloads_refused, memory_order_relaxed);
	c->rt_log_dropped = gyr_ring_drops(&d->rt_log, 0);
	c->notify_failed = atomic_load_explicit(&d->notify.failed, memory_order_relaxed);
}

void gyrod_fill_health(struct gyrod *d, int64_t now_ns, int64_t utime)
{
	struct gyr_counters c;

	gyrod_counters(d, now_ns, &c);
	gyr_telemetry_fill_health(&d->tm, &c, !d->link.down, &d->out, utime);
	if (d->lcm_on)
		gyr_lcm_pub_fill_health(&d->pub, &d->tm.health);
}
