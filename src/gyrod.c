/*
 * gyrod - the fixed-rate gyro loop: reads the block's sensor frames from
 * SocketCAN, runs the three observers and modal controls (gyr_loop), sends
 * the stator commands, the body rate, acceleration and status.
 *
 * Everything is acquired before the first cycle (socket, filters, memory
 * lock, priority, histograms); the cycle itself neither allocates nor
 * blocks: it drains the non-blocking socket, steps the pure loop, sends
 * with MSG_DONTWAIT, and sleeps to an absolute deadline (timer mode) or
 * waits for the next SYNC frame (sync mode).
 */
#include <errno.h>
#include <getopt.h>
#include <math.h>
#include <sched.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/mman.h>

#include "gyr_clock.h"
#include "gyr_lcm.h"
#include "gyr_loop.h"
#include "gyr_replay.h"
#include "gyr_sched.h"
#include "gyr_socketcan.h"
#include "gyr_telemetry.h"

#define GYROD_VERSION "0.1.0"
#define RX_BATCH 16

enum mode { MODE_TIMER, MODE_SYNC };

struct options {
	const char *iface;
	double rate_hz;
	enum mode mode;
	double duration_s; /* 0: until a signal */
	bool fd;
	const char *summary;
	int rt_prio;       /* 0: normal scheduling */
	int cpu;           /* -1: no affinity */
	bool mlock;
	double sync_timeout_s;
	const char *lcm_url;  /* NULL: no LCM */
	unsigned decimate;    /* publish GYROD_CYCLE every N cycles */
	unsigned split_decimate; /* the per-type channels every N cycles (0: never) */
	unsigned lcm_slots;
	const char *replay, *replay_out;
};

struct tx_counters {
	uint64_t frames, enobufs, netdown, other;
};

/* All of the daemon's state: one static struct, zeroed at start-up. */
static struct {
	struct options opt;
	struct gyr_loop loop;
	struct gyr_loop_output out;
	struct gyr_socketcan can;
	struct gyr_sched sched;
	struct gyr_hist lateness, exec;
	struct tx_counters tx;
	struct gyr_can_frame pend[RX_BATCH];
	unsigned n_pend;
	struct gyr_lcm_pub pub;
	bool lcm_on;
	struct gyr_telemetry tm;
	int64_t last_wake_ns, max_late_ns, max_exec_ns;
	int64_t wake_real_us; /* CLOCK_REALTIME at this cycle's start: its utime */
	uint64_t rx_netdown, rx_other_err, sync_timeouts;
	double peak_gamma[GYR_LOOP_CHANNELS], peak_current[GYR_LOOP_CHANNELS];
	int64_t t_start_ns, t_end_ns;
} G;

static volatile sig_atomic_t stop_requested;

static void on_signal(int sig)
{
	(void)sig;
	stop_requested = 1;
}

static void usage(FILE *f)
{
	fprintf(f,
		"usage: gyrod [options]\n"
		"  --iface NAME        CAN interface (vcan0)\n"
		"  --rate HZ           loop rate (1000)\n"
		"  --mode timer|sync   timer: absolute-time sleeps on CLOCK_MONOTONIC (default);\n"
		"                      sync: one cycle per SYNC frame from the simulator\n"
		"  --duration S        stop after S seconds (0: run until SIGINT/SIGTERM)\n"
		"  --fd                CAN FD: one COMMAND_FD frame, accept SENSOR_FD\n"
		"  --summary FILE      write the run's summary as JSON to FILE\n"
		"  --rt-prio N         SCHED_FIFO priority N (1..99), falls back if not permitted\n"
		"  --cpu N             pin to CPU N\n"
		"  --mlock             lock memory (mlockall), falls back if not permitted\n"
		"  --sync-timeout S    sync mode: stop after S seconds without SYNC (10)\n"
		"  --lcm-url URL       LCM provider (" GYR_LCM_URL_DEFAULT ");\n"
		"                      ttl=1 reaches a ground station on the network\n"
		"  --lcm-decimate N    publish GYROD_CYCLE (the whole cycle) every N cycles (1)\n"
		"  --lcm-split N       publish GYROD_RAW/OBSERVER/COMMAND/RATE/TIMING every\n"
		"                      N cycles, for viewing (10; 0: never)\n"
		"  --lcm-slots N       LCM ring slots, a power of two (8192)\n"
		"  --no-lcm            do not publish\n"
		"  --replay LOG        offline: run the observers on LOG's GYROD_RAW, compare\n"
		"                      with its GYROD_OBSERVER, print the comparison as JSON\n"
		"  --replay-out FILE   with --replay: write the recomputed channels to FILE\n"
		"  --version, --help\n");
}

static int parse_num(const char *opt, const char *s, double lo, double hi, double *v)
{
	char *end;

	errno = 0;
	*v = strtod(s, &end);
	if (errno || end == s || *end || !isfinite(*v) || *v < lo || *v > hi) {
		fprintf(stderr, "gyrod: --%s: '%s' is not a number in [%g, %g]\n", opt, s, lo, hi);
		return -1;
	}
	return 0;
}

static int parse_args(int argc, char **argv, struct options *o)
{
	static const struct option longopts[] = {
		{ "iface", required_argument, 0, 'i' },
		{ "rate", required_argument, 0, 'r' },
		{ "mode", required_argument, 0, 'm' },
		{ "duration", required_argument, 0, 'd' },
		{ "fd", no_argument, 0, 'F' },
		{ "summary", required_argument, 0, 's' },
		{ "rt-prio", required_argument, 0, 'P' },
		{ "cpu", required_argument, 0, 'C' },
		{ "mlock", no_argument, 0, 'L' },
		{ "sync-timeout", required_argument, 0, 'T' },
		{ "lcm-url", required_argument, 0, 'U' },
		{ "lcm-decimate", required_argument, 0, 'D' },
		{ "lcm-slots", required_argument, 0, 'S' },
		{ "lcm-split", required_argument, 0, 'X' },
		{ "no-lcm", no_argument, 0, 'N' },
		{ "replay", required_argument, 0, 'R' },
		{ "replay-out", required_argument, 0, 'O' },
		{ "version", no_argument, 0, 'V' },
		{ "help", no_argument, 0, 'h' },
		{ 0, 0, 0, 0 },
	};
	double v;
	int c;

	o->iface = "vcan0";
	o->rate_hz = 1000.0;
	o->mode = MODE_TIMER;
	o->duration_s = 0.0;
	o->cpu = -1;
	o->sync_timeout_s = 10.0;
	o->lcm_url = GYR_LCM_URL_DEFAULT;
	o->decimate = 1;
	o->split_decimate = 10;
	o->lcm_slots = 8192;
	while ((c = getopt_long(argc, argv, "", longopts, NULL)) != -1) {
		switch (c) {
		case 'i':
			o->iface = optarg;
			break;
		case 'r':
			if (parse_num("rate", optarg, 1.0, 100000.0, &o->rate_hz))
				return -1;
			break;
		case 'm':
			if (!strcmp(optarg, "timer"))
				o->mode = MODE_TIMER;
			else if (!strcmp(optarg, "sync"))
				o->mode = MODE_SYNC;
			else {
				fprintf(stderr, "gyrod: --mode: 'timer' or 'sync', not '%s'\n", optarg);
				return -1;
			}
			break;
		case 'd':
			if (parse_num("duration", optarg, 0.0, 1e9, &o->duration_s))
				return -1;
			break;
		case 'F':
			o->fd = true;
			break;
		case 's':
			o->summary = optarg;
			break;
		case 'P':
			if (parse_num("rt-prio", optarg, 1.0, 99.0, &v))
				return -1;
			o->rt_prio = (int)v;
			break;
		case 'C':
			if (parse_num("cpu", optarg, 0.0, 1023.0, &v))
				return -1;
			o->cpu = (int)v;
			break;
		case 'L':
			o->mlock = true;
			break;
		case 'T':
			if (parse_num("sync-timeout", optarg, 0.001, 1e6, &o->sync_timeout_s))
				return -1;
			break;
		case 'U':
			o->lcm_url = optarg;
			break;
		case 'D':
			if (parse_num("lcm-decimate", optarg, 1.0, 1e6, &v))
				return -1;
			o->decimate = (unsigned)v;
			break;
		case 'X':
			if (parse_num("lcm-split", optarg, 0.0, 1e6, &v))
				return -1;
			o->split_decimate = (unsigned)v;
			break;
		case 'S':
			if (parse_num("lcm-slots", optarg, 2.0, 1048576.0, &v))
				return -1;
			o->lcm_slots = (unsigned)v;
			break;
		case 'N':
			o->lcm_url = NULL;
			break;
		case 'R':
			o->replay = optarg;
			break;
		case 'O':
			o->replay_out = optarg;
			break;
		case 'V':
			printf("gyrod %s\n", GYROD_VERSION);
			exit(0);
		case 'h':
			usage(stdout);
			exit(0);
		default:
			usage(stderr);
			return -1;
		}
	}
	if (optind < argc) {
		fprintf(stderr, "gyrod: unexpected argument '%s'\n", argv[optind]);
		return -1;
	}
	return 0;
}

/* Real-time options are best effort: a clear message, then go on without. */
static void apply_rt_options(const struct options *o)
{
	if (o->mlock && mlockall(MCL_CURRENT | MCL_FUTURE) != 0)
		fprintf(stderr, "gyrod: mlockall: %s; continuing without locked memory\n",
			strerror(errno));
	if (o->cpu >= 0) {
		cpu_set_t set;
		CPU_ZERO(&set);
		CPU_SET((size_t)o->cpu, &set);
		if (sched_setaffinity(0, sizeof set, &set) != 0)
			fprintf(stderr, "gyrod: CPU affinity %d: %s; continuing unpinned\n", o->cpu,
				strerror(errno));
	}
	if (o->rt_prio > 0) {
		struct sched_param sp = { .sched_priority = o->rt_prio };
		if (sched_setscheduler(0, SCHED_FIFO, &sp) != 0)
			fprintf(stderr,
				"gyrod: SCHED_FIFO priority %d: %s; continuing with normal "
				"scheduling\n",
				o->rt_prio, strerror(errno));
	}
}

/* Drain the socket, a batch per system call.  In sync mode the frames that
 * follow a SYNC in the same batch belong to the next cycle: they wait in
 * G.pend until then. */
static void drain_rx(int64_t now_ns, bool stop_at_sync)
{
	struct gyr_can_frame f[RX_BATCH];
	unsigned i = 0;
	int n;

	if (G.n_pend) {
		memcpy(f, G.pend, G.n_pend * sizeof f[0]);
		n = (int)G.n_pend;
		G.n_pend = 0;
		goto feed;
	}
	for (;;) {
		n = gyr_socketcan_recv_many(&G.can, f, RX_BATCH);
		G.loop.rx_errors = (uint32_t)G.can.rx_error_frames;
		if (n <= 0) {
			if (n == -ENETDOWN)
				G.rx_netdown++;
			else if (n < 0)
				G.rx_other_err++;
			return;
		}
feed:
		for (i = 0; i < (unsigned)n; i++) {
			gyr_loop_rx(&G.loop, &f[i], (uint64_t)now_ns);
			if (stop_at_sync && G.loop.sync_seen) {
				G.n_pend = (unsigned)n - i - 1;
				memcpy(G.pend, &f[i + 1], G.n_pend * sizeof f[0]);
				return;
			}
		}
	}
}

static void send_frames(const struct gyr_can_frame *frames, unsigned n)
{
	int err[GYR_LOOP_MAX_FRAMES];

	G.tx.frames += gyr_socketcan_send_many(&G.can, frames, n, err);
	for (unsigned i = 0; i < n; i++) {
		if (err[i] == 0)
			continue;
		if (err[i] == -ENOBUFS || err[i] == -EAGAIN)
			G.tx.enobufs++;
		else if (err[i] == -ENETDOWN)
			G.tx.netdown++;
		else
			G.tx.other++;
	}
}

/* Sync mode: wait for the next SYNC, draining sensor frames as they come.
 * Time in sync mode is logical (the tick times the SYNCs stand for), so the
 * loop's freshness rules count ticks, not however long the simulator took:
 * the run is deterministic. */
static int wait_for_sync(int64_t logical_ns)
{
	int64_t deadline = gyr_clock_mono_ns() + (int64_t)(G.opt.sync_timeout_s * 1e9);

	while (!stop_requested) {
		int64_t now = gyr_clock_mono_ns();
		int rc;

		drain_rx(logical_ns, true);
		if (G.loop.sync_seen)
			return 0;
		if (now >= deadline) {
			G.sync_timeouts++;
			return -ETIMEDOUT;
		}
		rc = gyr_socketcan_wait(&G.can, deadline - now < 100000000 ? deadline - now
									  : 100000000);
		if (rc < 0 && rc != -EINTR)
			return rc;
	}
	return -EINTR;
}

/* Encode this cycle's messages into the ring: no lock, no allocation. */
static void publish_cycle(int64_t now, int64_t t_exec)
{
	const struct gyr_lcm_pub *p = &G.pub;
	int64_t utime = G.wake_real_us;
	int64_t late = G.opt.mode == MODE_TIMER ? now - (G.sched.next_ns - G.sched.period_ns) : 0;
	gyrod_timing_t *t = &G.tm.timing;
	uint64_t tick = G.out.tick;

	G.max_late_ns = late > G.max_late_ns ? late : G.max_late_ns;
	G.max_exec_ns = t_exec > G.max_exec_ns ? t_exec : G.max_exec_ns;
	if (tick % G.opt.decimate == 0 ||
	    (G.opt.split_decimate && tick % G.opt.split_decimate == 0)) {
		gyr_telemetry_fill_cycle(&G.tm, &G.out, utime);
		t->utime = utime;
		t->tick = (int64_t)tick;
		t->period_ns = G.last_wake_ns ? now - G.last_wake_ns : 0;
		t->lateness_ns = late;
		t->exec_ns = t_exec;
		t->overruns = (int64_t)G.sched.overruns;
		t->cycles = (int64_t)G.sched.cycles;
		t->max_lateness_ns = G.max_late_ns;
		t->max_exec_ns = G.max_exec_ns;
		t->nominal_period_ns = G.sched.period_ns;
	}
	/* The whole cycle in one message: what the logs are made of. */
	if (tick % G.opt.decimate == 0) {
		gyr_telemetry_fill_aggregate(&G.tm);
		gyr_lcm_pub_cycle(&G.pub, &G.tm.cycle);
	}
	/* The same structs on a channel each, for watching (lcm-spy). */
	if (G.opt.split_decimate && tick % G.opt.split_decimate == 0) {
		gyr_lcm_pub_raw(&G.pub, &G.tm.raw);
		gyr_lcm_pub_observer(&G.pub, &G.tm.obs);
		gyr_lcm_pub_command(&G.pub, &G.tm.cmd);
		gyr_lcm_pub_rate(&G.pub, &G.tm.rate);
		gyr_lcm_pub_timing(&G.pub, t);
	}
	/* health at 10 Hz whatever the rate, and on the first cycle */
	if (tick % (uint64_t)(G.opt.rate_hz / 10.0 > 1.0 ? G.opt.rate_hz / 10.0 : 1.0) == 0) {
		gyrod_health_t *h = &G.tm.health;
		gyr_telemetry_fill_health(&G.tm, &G.loop, &G.out, utime);
		h->tx_frames = (int64_t)G.tx.frames;
		h->tx_errors = (int64_t)(G.tx.other + G.tx.netdown);
		h->tx_enobufs = (int64_t)G.tx.enobufs;
		h->rx_overflow = (int64_t)G.can.rx_dropped;
		h->rx_error_frames = (int64_t)G.can.rx_error_frames;
		gyr_lcm_pub_fill_health(p, h);
		gyr_lcm_pub_health(&G.pub, h);
	}
	G.last_wake_ns = now;
}

static void run(void)
{
	int64_t end_ns = 0, period_ns = (int64_t)llround(1e9 / G.opt.rate_hz);

	G.t_start_ns = gyr_clock_mono_ns();
	if (G.opt.duration_s > 0.0)
		end_ns = G.t_start_ns + (int64_t)llround(G.opt.duration_s * 1e9);
	gyr_sched_start(&G.sched, period_ns, G.t_start_ns);

	while (!stop_requested) {
		int64_t now, t_exec, step_ns;

		if (G.opt.mode == MODE_TIMER) {
			G.loop.overruns = (uint32_t)G.sched.overruns;
			gyr_sched_before_sleep(&G.sched, gyr_clock_mono_ns());
			if (gyr_clock_sleep_until(G.sched.next_ns) == -EINTR)
				continue;
			now = gyr_clock_mono_ns();
			gyr_hist_add(&G.lateness, gyr_sched_after_wake(&G.sched, now));
			drain_rx(now, false);
			step_ns = now;
		} else {
			int64_t logical = (int64_t)G.sched.cycles * period_ns;
			if (wait_for_sync(logical) != 0)
				break;
			now = gyr_clock_mono_ns();
			step_ns = logical;
			G.sched.cycles++;
		}
		G.wake_real_us = gyr_clock_real_ns() / 1000;
		gyr_loop_step(&G.loop, (uint64_t)step_ns, &G.out);
		send_frames(G.out.frames, G.out.n_frames);
		for (unsigned j = 0; j < GYR_LOOP_CHANNELS; j++) {
			if (!isnan(G.out.gamma_meas[j]))
				G.peak_gamma[j] = fmax(G.peak_gamma[j], fabs(G.out.gamma_meas[j]));
			G.peak_current[j] = fmax(G.peak_current[j], fabs(G.out.current[j]));
		}
		t_exec = gyr_clock_mono_ns() - now;
		gyr_hist_add(&G.exec, t_exec);
		if (G.lcm_on)
			publish_cycle(now, t_exec);
		if (end_ns && now >= end_ns)
			break;
	}
	G.t_end_ns = gyr_clock_mono_ns();
}

static void stop_outputs(void)
{
	struct gyr_can_frame frames[GYR_LOOP_CHANNELS];
	unsigned n = gyr_loop_zero_commands(&G.loop, frames);

	send_frames(frames, n);
}

static void write_summary(FILE *f)
{
	const struct gyr_loop_counters *n = &G.loop.n;
	double elapsed = (double)(G.t_end_ns - G.t_start_ns) * 1e-9;

	fprintf(f, "{\"program\":\"gyrod\",\"version\":\"%s\",\"mode\":\"%s\",\"iface\":\"%s\",",
		GYROD_VERSION, G.opt.mode == MODE_TIMER ? "timer" : "sync", G.opt.iface);
	fprintf(f, "\"rate_hz_set\":%.6g,\"rate_hz\":%.6f,\"cycles\":%llu,\"elapsed_s\":%.6f,",
		G.opt.rate_hz, elapsed > 0 ? (double)G.sched.cycles / elapsed : 0.0,
		(unsigned long long)G.sched.cycles, elapsed);
	fprintf(f, "\"overruns\":%llu,\"skipped\":%llu,",
		(unsigned long long)G.sched.overruns, (unsigned long long)G.sched.skipped);
	fprintf(f,
		"\"lateness_us\":{\"p50\":%.3f,\"p99\":%.3f,\"p999\":%.3f,\"max\":%.3f,"
		"\"count\":%llu},",
		(double)gyr_hist_quantile_ns(&G.lateness, 0.5) * 1e-3,
		(double)gyr_hist_quantile_ns(&G.lateness, 0.99) * 1e-3,
		(double)gyr_hist_quantile_ns(&G.lateness, 0.999) * 1e-3,
		(double)gyr_hist_quantile_ns(&G.lateness, 1.0) * 1e-3,
		(unsigned long long)G.lateness.count);
	fprintf(f, "\"exec_us\":{\"p50\":%.3f,\"p99\":%.3f,\"max\":%.3f},",
		(double)gyr_hist_quantile_ns(&G.exec, 0.5) * 1e-3,
		(double)gyr_hist_quantile_ns(&G.exec, 0.99) * 1e-3,
		(double)gyr_hist_quantile_ns(&G.exec, 1.0) * 1e-3);
	fprintf(f,
		"\"rx\":{\"frames\":%llu,\"samples\":%llu,\"sync\":%llu,\"unknown_id\":%llu,"
		"\"bad_len\":%llu,\"bad_format\":%llu,\"bad_value\":%llu,\"seq_repeat\":%llu,"
		"\"seq_jump\":%llu,\"ignored\":%llu,\"error_frames\":%llu,\"queue_dropped\":%u,"
		"\"netdown\":%llu,\"other_errors\":%llu},",
		(unsigned long long)n->rx_frames, (unsigned long long)n->rx_samples,
		(unsigned long long)n->rx_sync, (unsigned long long)n->rx_unknown_id,
		(unsigned long long)n->rx_bad_len, (unsigned long long)n->rx_bad_format,
		(unsigned long long)n->rx_bad_value, (unsigned long long)n->rx_seq_repeat,
		(unsigned long long)n->rx_seq_jump, (unsigned long long)n->rx_ignored,
		(unsigned long long)G.can.rx_error_frames, G.can.rx_dropped,
		(unsigned long long)G.rx_netdown, (unsigned long long)G.rx_other_err);
	fprintf(f, "\"tx\":{\"frames\":%llu,\"enobufs\":%llu,\"netdown\":%llu,\"other\":%llu,"
		   "\"saturated_signals\":%llu},",
		(unsigned long long)G.tx.frames, (unsigned long long)G.tx.enobufs,
		(unsigned long long)G.tx.netdown, (unsigned long long)G.tx.other,
		(unsigned long long)n->tx_saturated_signals);
	if (G.lcm_on) {
		fprintf(f, "\"lcm\":{\"decimate\":%u,\"split\":%u", G.opt.decimate,
			G.opt.split_decimate);
		for (unsigned c = 0; gyr_lcm_channel_name(c); c++) {
			struct gyr_lcm_stats st;
			gyr_lcm_pub_stats(&G.pub, c, &st);
			fprintf(f,
				",\"%s\":{\"pushed\":%llu,\"published\":%llu,\"dropped\":%llu,"
				"\"rejected\":%llu,\"errors\":%llu}",
				gyr_lcm_channel_name(c), (unsigned long long)st.pushed,
				(unsigned long long)st.published, (unsigned long long)st.dropped,
				(unsigned long long)st.rejected, (unsigned long long)st.publish_errors);
		}
		fprintf(f, "},");
	}
	fprintf(f, "\"sync_timeouts\":%llu,\"channels\":[", (unsigned long long)G.sync_timeouts);
	for (unsigned j = 0; j < GYR_LOOP_CHANNELS; j++)
		fprintf(f,
			"%s{\"peak_gamma\":%.9g,\"peak_current\":%.9g,\"stale_ticks\":%llu,"
			"\"dead_ticks\":%llu,\"saturated_ticks\":%llu,\"observer_restarts\":%llu,"
			"\"x3_est\":%.17g}",
			j ? "," : "", G.peak_gamma[j], G.peak_current[j],
			(unsigned long long)n->stale_ticks[j], (unsigned long long)n->dead_ticks[j],
			(unsigned long long)n->saturated_ticks[j],
			(unsigned long long)n->observer_restarts[j], G.out.obs[j].x[2]);
	fprintf(f, "]}\n");
}

int main(int argc, char **argv)
{
	struct gyr_loop_config cfg;
	struct sigaction sa;
	uint32_t ids[8];
	unsigned n_ids = 0;
	char why[256];

	if (parse_args(argc, argv, &G.opt))
		return 2;
	gyr_hist_reset(&G.lateness);
	gyr_hist_reset(&G.exec);
	gyr_loop_config_default(&cfg);
	cfg.rate_hz = G.opt.rate_hz;
	cfg.fd = G.opt.fd;
	/* A sample is fresh for 1.5 periods; a stale channel predicts for 20 ms. */
	cfg.stale_after_s = 1.5 / G.opt.rate_hz;
	if (cfg.hold_max_s < cfg.stale_after_s)
		cfg.hold_max_s = cfg.stale_after_s;
	if (G.opt.replay) {
		struct gyr_replay_report rep;
		if (gyr_replay_run(G.opt.replay, G.opt.replay_out, &cfg, &rep, why, sizeof why)) {
			fprintf(stderr, "gyrod: replay: %s\n", why);
			return 1;
		}
		gyr_replay_print(stdout, &rep);
		return 0;
	}
	if (gyr_loop_init(&G.loop, &cfg, why, sizeof why) != GYR_OK) {
		fprintf(stderr, "gyrod: design rejected: %s\n", why);
		return 1;
	}
	for (unsigned j = 0; j < GYR_LOOP_CHANNELS; j++)
		ids[n_ids++] = cfg.ids.sensor[j];
	ids[n_ids++] = cfg.ids.sensor_fd;
	ids[n_ids++] = cfg.ids.sync;
	if (gyr_socketcan_open(&G.can, G.opt.iface, ids, n_ids, G.opt.fd, why, sizeof why) != 0) {
		fprintf(stderr, "gyrod: %s\n", why);
		return 1;
	}
	memset(&sa, 0, sizeof sa);
	sa.sa_handler = on_signal;
	sigemptyset(&sa.sa_mask);
	sigaction(SIGINT, &sa, NULL);
	sigaction(SIGTERM, &sa, NULL);
	/* The publisher's thread starts before the real-time options, so that
	 * it keeps normal priority and no CPU pinning. */
	if (G.opt.lcm_url) {
		int rc = gyr_lcm_pub_start(&G.pub, G.opt.lcm_url, G.opt.lcm_slots);
		if (rc != 0) {
			fprintf(stderr, "gyrod: LCM %s: %s\n", G.opt.lcm_url, strerror(-rc));
			return 1;
		}
		G.lcm_on = true;
	}
	apply_rt_options(&G.opt);

	fprintf(stderr, "gyrod: %s mode at %g Hz on %s%s\n",
		G.opt.mode == MODE_TIMER ? "timer" : "sync", G.opt.rate_hz, G.opt.iface,
		G.opt.fd ? " (CAN FD)" : "");
	run();
	stop_outputs();
	if (G.lcm_on)
		gyr_lcm_pub_stop(&G.pub);
	if (G.opt.summary) {
		FILE *f = fopen(G.opt.summary, "w");
		if (!f) {
			fprintf(stderr, "gyrod: %s: %s\n", G.opt.summary, strerror(errno));
		} else {
			write_summary(f);
			fclose(f);
		}
	}
	write_summary(stdout);
	gyr_socketcan_close(&G.can);
	return 0;
}
