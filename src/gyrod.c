/*
 * gyrod - the fixed-rate gyro loop: reads the block's sensor frames from
 * SocketCAN, runs the three observers and modal controls (gyr_loop), sends
 * the stator commands, the body rate, acceleration and status.
 *
 * This file holds the options, main and run; the cycle is gyrod_cycle.c
 * (which a unit test runs on an in-memory CAN port), the reports
 * gyrod_report.c, the decisions the core's (gyr_loop, gyr_link, gyr_sched,
 * gyr_config), the systemd protocol src/io/gyr_notify.c.
 *
 * Everything is acquired before the first cycle (socket, filters, memory
 * lock, priority, histograms); the cycle itself neither allocates nor
 * blocks: it drains the non-blocking socket, steps the pure loop, sends
 * with MSG_DONTWAIT, and sleeps to an absolute deadline (timer mode) or
 * waits for the next SYNC frame (sync mode).
 *
 * Daemon side (docs/daemon.md): the configuration is an INI file
 * (--config, parsed by the pure gyr_config from a buffer read here) under
 * the command line's options; systemd is told READY/STATUS/WATCHDOG over
 * the notify socket; SIGHUP reloads the file in a helper thread, which
 * designs the new gains and hands them to the cycle through an atomic flag;
 * every 100 ms, after a cycle's timed part, a housekeeping step kicks the
 * watchdog and checks the CAN link, reopening the socket when the
 * interface came back as a new one.
 */
#include <errno.h>
#include <getopt.h>
#include <math.h>
#include <pthread.h>
#include <sched.h>
#include <signal.h>
#include <stdatomic.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/mman.h>
#include <time.h>
#include <unistd.h>

#include "gyr_clock.h"
#include "gyr_config.h"
#include "gyr_file.h"
#include "gyr_lcm.h"
#include "gyr_loop.h"
#include "gyr_notify.h"
#include "gyr_output.h"
#include "gyr_replay.h"
#include "gyr_socketcan.h"
#include "gyrod.h"

_Static_assert(GYR_CONFIG_LCM_BATCH_MAX == GYR_LCM_BATCH_MAX,
	       "[lcm] batch range must be what the publisher can carry");

#define GYROD_VERSION "0.2.0"
#define MAX_OVERRIDES 64
#define CONFIG_MAX_BYTES (1u << 20)

/* One command-line option that overrides the file: applied after it. */
struct override {
	const char *option; /* for messages: "--rate" */
	const char *section, *key;
	char value[GYR_CONFIG_URL_MAX];
};

/* What only the command line sets. */
struct options {
	const char *config;      /* --config FILE (NULL: built-in defaults) */
	const char *check;       /* --check-config FILE */
	double duration_s;       /* 0: until a signal */
	const char *summary;
	const char *replay, *replay_out;
	bool force;              /* --force: --replay-out may overwrite a file */
	struct override ov[MAX_OVERRIDES];
	unsigned n_ov;
};

/* All of the daemon's state (gyrod.h), zeroed at start-up, and what only the
 * command line sets. */
static struct gyrod D;
static struct options cli;
static struct gyr_socketcan can;

static volatile sig_atomic_t stop_requested;

static void on_signal(int sig)
{
	(void)sig;
	stop_requested = 1;
}

/* ---- options and configuration -------------------------------------------- */

static void usage(FILE *f)
{
	fprintf(f,
		"usage: gyrod [options]\n"
		"  --config FILE       read the configuration from FILE (INI, see etc/gyrod.ini);\n"
		"                      without it the built-in defaults (the paper's run) apply;\n"
		"                      the options below override the file\n"
		"  --check-config FILE validate FILE, print the derived gains and poles as JSON\n"
		"                      and exit (non-zero with FILE:LINE: reason on any error)\n"
		"  --set SECTION.KEY=VALUE  one configuration key (e.g. channel.0.T=0.04,\n"
		"                      channel.T=0.04 for all channels)\n"
		"  --iface NAME        CAN interface (vcan0)                  [can] interface\n"
		"  --rate HZ           loop rate (1000)                       [loop] rate_hz\n"
		"  --mode timer|sync   timer: absolute-time sleeps on CLOCK_MONOTONIC (default);\n"
		"                      sync: one cycle per SYNC frame          [loop] mode\n"
		"  --fd                CAN FD: one COMMAND_FD frame, accept SENSOR_FD  [can] fd\n"
		"  --rt-prio N         SCHED_FIFO priority N (1..99), falls back if not permitted\n"
		"  --cpu N             pin to CPU N, falls back if not permitted\n"
		"  --mlock             lock memory (mlockall), falls back if not permitted\n"
		"  --sync-timeout S    sync mode: stop after S seconds without SYNC (10)\n"
		"  --lcm-url URL       LCM provider (" GYR_LCM_URL_DEFAULT ");\n"
		"                      ttl=1 reaches a ground station on the network\n"
		"  --lcm-decimate N    publish GYROD_CYCLE (the whole cycle) every N cycles (1)\n"
		"  --lcm-batch N       GYROD_CYCLE: N cycles per message, 1..32 (10)\n"
		"  --lcm-split N       publish GYROD_RAW/OBSERVER/COMMAND/RATE/TIMING every\n"
		"                      N cycles, for viewing (100; 0: never)\n"
		"  --lcm-slots N       LCM ring slots, a power of two (8192)\n"
		"  --no-lcm            do not publish\n"
		"  --duration S        stop after S seconds (0: run until SIGINT/SIGTERM)\n"
		"  --summary FILE      write the run's summary as JSON to FILE\n"
		"  --replay LOG        offline: run the observers on LOG's GYROD_CYCLE (else its\n"
		"                      GYROD_RAW: exit 3, a partial comparison), compare with\n"
		"                      the logged estimates, print the comparison as JSON; a\n"
		"                      corrupted log or one recorded at another --rate: exit 1\n"
		"  --replay-out FILE   with --replay: write the recomputed channels to FILE\n"
		"                      (a new file: an existing one needs --force, the log\n"
		"                      itself is refused)\n"
		"  --force             --replay-out may overwrite an existing file\n"
		"  --version, --help\n"
		"signals: SIGTERM/SIGINT stop (zero currents sent first), SIGHUP reloads --config\n");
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

static int add_override(struct options *o, const char *option, const char *section,
			const char *key, const char *value)
{
	struct override *ov;

	if (o->n_ov >= MAX_OVERRIDES || strlen(value) >= sizeof ov->value) {
		fprintf(stderr, "gyrod: %s: too many options or value too long\n", option);
		return -1;
	}
	ov = &o->ov[o->n_ov++];
	ov->option = option;
	ov->section = section;
	ov->key = key;
	snprintf(ov->value, sizeof ov->value, "%s", value);
	return 0;
}

/* --set SECTION.KEY=VALUE: split at the last '.' before the '='. */
static int add_set(struct options *o, char *arg)
{
	char *eq = strchr(arg, '='), *dot;

	if (!eq) {
		fprintf(stderr, "gyrod: --set: '%s' is not SECTION.KEY=VALUE\n", arg);
		return -1;
	}
	*eq = '\0';
	dot = strrchr(arg, '.');
	if (!dot || dot == arg || !dot[1]) {
		fprintf(stderr, "gyrod: --set: '%s' is not SECTION.KEY\n", arg);
		return -1;
	}
	*dot = '\0';
	return add_override(o, "--set", arg, dot + 1, eq + 1);
}

/* The options that set a config key: option, section, key, and the value a
 * flag stands for (NULL: the option's argument). */
struct key_opt {
	int c;
	const char *opt, *sec, *key, *value;
};

static const struct key_opt key_opts[] = {
	{ 'i', "--iface", "can", "interface", NULL },
	{ 'r', "--rate", "loop", "rate_hz", NULL },
	{ 'm', "--mode", "loop", "mode", NULL },
	{ 'F', "--fd", "can", "fd", "true" },
	{ 'C', "--cpu", "rt", "cpu", NULL },
	{ 'L', "--mlock", "rt", "mlock", "true" },
	{ 'T', "--sync-timeout", "loop", "sync_timeout_s", NULL },
	{ 'U', "--lcm-url", "lcm", "url", NULL },
	{ 'D', "--lcm-decimate", "lcm", "decimate", NULL },
	{ 'X', "--lcm-split", "lcm", "split", NULL },
	{ 'S', "--lcm-slots", "lcm", "slots", NULL },
	{ 'B', "--lcm-batch", "lcm", "batch", NULL },
	{ 'N', "--no-lcm", "lcm", "url", "none" },
};

static const struct key_opt *find_key_opt(int c)
{
	for (size_t i = 0; i < sizeof key_opts / sizeof key_opts[0]; i++)
		if (key_opts[i].c == c)
			return &key_opts[i];
	return NULL;
}

static int parse_args(int argc, char **argv, struct options *o)
{
	static const struct option longopts[] = {
		{ "config", required_argument, 0, 'c' },
		{ "check-config", required_argument, 0, 'k' },
		{ "set", required_argument, 0, 'e' },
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
		{ "lcm-batch", required_argument, 0, 'B' },
		{ "lcm-split", required_argument, 0, 'X' },
		{ "no-lcm", no_argument, 0, 'N' },
		{ "replay", required_argument, 0, 'R' },
		{ "replay-out", required_argument, 0, 'O' },
		{ "force", no_argument, 0, 'f' },
		{ "version", no_argument, 0, 'V' },
		{ "help", no_argument, 0, 'h' },
		{ 0, 0, 0, 0 },
	};
	double v;
	int c, rc = 0;

	while (rc == 0 && (c = getopt_long(argc, argv, "", longopts, NULL)) != -1) {
		const struct key_opt *ko = find_key_opt(c);

		if (ko) {
			rc = add_override(o, ko->opt, ko->sec, ko->key, ko->value ? ko->value : optarg);
			continue;
		}
		switch (c) {
		case 'c':
			o->config = optarg;
			break;
		case 'k':
			o->check = optarg;
			break;
		case 'e':
			rc = add_set(o, optarg);
			break;
		case 'd':
			rc = parse_num("duration", optarg, 0.0, 1e9, &o->duration_s);
			break;
		case 's':
			o->summary = optarg;
			break;
		case 'P':
			if (parse_num("rt-prio", optarg, 1.0, 99.0, &v))
				return -1;
			rc = add_override(o, "--rt-prio", "rt", "priority", optarg);
			break;
		case 'R':
			o->replay = optarg;
			break;
		case 'O':
			o->replay_out = optarg;
			break;
		case 'f':
			o->force = true;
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
	if (rc)
		return -1;
	if (optind < argc) {
		fprintf(stderr, "gyrod: unexpected argument '%s'\n", argv[optind]);
		return -1;
	}
	if (o->replay_out && !o->replay) {
		fprintf(stderr, "gyrod: --replay-out needs --replay\n");
		return -1;
	}
	return 0;
}

/* Defaults, then the file (if any), then the command line; then the
 * cross-checks and the designs.  0, or -1 with "FILE:LINE: reason" in why.
 * Warnings go to stderr as "FILE:LINE: warning: ...", and into warn (may
 * be NULL). */
static int load_config(const char *path, const struct options *o, struct gyr_config *c,
		       struct gyr_discrete d[GYR_LOOP_CHANNELS], struct gyr_config_warnings *warn,
		       char *why, size_t why_len)
{
	struct gyr_config_error err;
	struct gyr_config_warnings local;

	gyr_config_default(c);
	if (path) {
		size_t len = 0;
		char *text = gyr_file_read(path, CONFIG_MAX_BYTES, &len, why, why_len);
		int rc;

		if (!text)
			return -1;
		rc = gyr_config_parse(c, text, len, &err);
		free(text);
		if (rc) {
			snprintf(why, why_len, "%s:%u: %s", path, err.line, err.reason);
			return -1;
		}
	}
	for (unsigned i = 0; i < o->n_ov; i++) {
		const struct override *ov = &o->ov[i];
		if (gyr_config_set(c, ov->section, ov->key, ov->value, 0, &err)) {
			snprintf(why, why_len, "%s %s.%s=%s: %s", ov->option, ov->section, ov->key,
				 ov->value, err.reason);
			return -1;
		}
	}
	if (!warn)
		warn = &local;
	if (gyr_config_finish_warn(c, d, &err, warn)) {
		if (path && err.line)
			snprintf(why, why_len, "%s:%u: %s", path, err.line, err.reason);
		else
			snprintf(why, why_len, "%s: %s", path ? path : "configuration", err.reason);
		return -1;
	}
	for (unsigned i = 0; i < warn->n; i++) {
		if (path && warn->w[i].line)
			fprintf(stderr, "%s:%u: %s\n", path, warn->w[i].line, warn->w[i].reason);
		else
			fprintf(stderr, "gyrod: %s\n", warn->w[i].reason);
	}
	return 0;
}

/* ---- real-time options ------------------------------------------------------ */

/* Real-time options are best effort: a clear message, then go on without. */
static void apply_rt_options(const struct gyr_config *c)
{
	if (c->rt_mlock && mlockall(MCL_CURRENT | MCL_FUTURE) != 0)
		fprintf(stderr, "gyrod: mlockall: %s; continuing without locked memory\n",
			strerror(errno));
	if (c->rt_cpu >= 0) {
		cpu_set_t set;
		CPU_ZERO(&set);
		CPU_SET((size_t)c->rt_cpu, &set);
		if (sched_setaffinity(0, sizeof set, &set) != 0)
			fprintf(stderr, "gyrod: CPU affinity %d: %s; continuing unpinned\n",
				c->rt_cpu, strerror(errno));
	}
	if (c->rt_priority > 0) {
		struct sched_param sp = { .sched_priority = c->rt_priority };
		if (sched_setscheduler(0, SCHED_FIFO, &sp) != 0)
			fprintf(stderr,
				"gyrod: SCHED_FIFO priority %d: %s; continuing with normal "
				"scheduling\n",
				c->rt_priority, strerror(errno));
	}
}

static void sleep_ms(long ms)
{
	struct timespec ts = { .tv_sec = ms / 1000, .tv_nsec = (ms % 1000) * 1000000L };
	nanosleep(&ts, NULL);
}

/* ---- reload (helper thread) ------------------------------------------------- */

/* Parse, validate and design here; the cycle only copies the result in. */
static void reload(struct gyrod *d, const struct options *o, struct gyr_config *running)
{
	struct gyr_config nc;
	struct gyr_discrete dd[GYR_LOOP_CHANNELS];
	struct gyr_loop_strides strides;
	char why[512], msg[600];
	enum gyr_config_key fixed;

	snprintf(msg, sizeof msg, "RELOADING=1\nMONOTONIC_USEC=%lld",
		 (long long)(gyr_clock_mono_ns() / 1000));
	gyr_notify_send(&d->notify, msg);
	if (!o->config) {
		fprintf(stderr, "gyrod: SIGHUP: no --config file; nothing to reload\n");
		gyr_notify_send(&d->notify, "READY=1\nSTATUS=running (no config file to reload)");
		return;
	}
	why[0] = '\0';
	if (load_config(o->config, o, &nc, dd, NULL, why, sizeof why) == 0) {
		if ((fixed = gyr_config_restart_key(running, &nc)) != GYR_CK_COUNT)
			snprintf(why, sizeof why, "%s: [%s] %s changed: that needs a restart",
				 o->config, gyr_config_key_section(fixed), gyr_config_key_name(fixed));
		else if (gyr_loop_strides(&nc.loop, dd, &strides) != GYR_OK)
			snprintf(why, sizeof why, "%s: the supervisor's stride table failed",
				 o->config);
	}
	if (why[0]) {
		atomic_fetch_add_explicit(&d->reloads_refused, 1, memory_order_relaxed);
		fprintf(stderr, "gyrod: reload refused: %s; the running configuration stays\n",
			why);
		snprintf(msg, sizeof msg, "READY=1\nSTATUS=running; reload refused: %.500s", why);
		gyr_notify_send(&d->notify, msg);
		return;
	}
	while (atomic_load_explicit(&d->swap_ready, memory_order_acquire) &&
	       !atomic_load(&d->helper_stop))
		sleep_ms(1);
	d->swap_cfg = nc.loop;
	memcpy(d->swap_d, dd, sizeof dd);
	d->swap_strides = strides;
	atomic_store_explicit(&d->swap_ready, 1, memory_order_release);
	*running = nc;
	fprintf(stderr, "gyrod: reloaded %s: new design handed to the loop\n", o->config);
	gyr_notify_send(&d->notify, "READY=1\nSTATUS=running; configuration reloaded");
}

static void *helper_main(void *arg)
{
	static struct gyr_config running; /* the helper thread's copy */
	struct gyrod *d = arg;
	sigset_t hup;

	running = d->cfg;
	sigemptyset(&hup);
	sigaddset(&hup, SIGHUP);
	while (!atomic_load(&d->helper_stop)) {
		struct timespec ts = { .tv_sec = 0, .tv_nsec = 200000000L };
		if (sigtimedwait(&hup, NULL, &ts) == SIGHUP)
			reload(d, &cli, &running);
		gyrod_rt_log_flush(d);
	}
	return NULL;
}

/* ---- run ------------------------------------------------------------------------ */

static int64_t clock_now(void *ctx)
{
	(void)ctx;
	return gyr_clock_mono_ns();
}

static int clock_sleep_until(void *ctx, int64_t t_ns)
{
	(void)ctx;
	return gyr_clock_sleep_until(t_ns);
}

static void run(struct gyrod *d)
{
	gyrod_start(d);
	while (!stop_requested && gyrod_cycle(d) == 0)
		;
	gyrod_finish(d);
}

/* --replay: offline, no bus.  The exit status. */
static int replay(const struct options *o, const struct gyr_config *c)
{
	const char *inputs[] = { o->replay, o->config };
	struct gyr_replay_report rep;
	char why[600];

	if (o->replay_out && !strcmp(o->replay_out, "-")) {
		fprintf(stderr, "gyrod: --replay-out -: stdout carries the report; give a file\n");
		return 1;
	}
	if (o->replay_out && gyr_output_check(o->replay_out, inputs, 2, o->force, why, sizeof why)) {
		fprintf(stderr, "gyrod: --replay-out %s\n", why);
		return 1;
	}
	if (gyr_replay_run(o->replay, o->replay_out, &c->loop, &rep, why, sizeof why)) {
		fprintf(stderr, "gyrod: replay: %s\n", why);
		return 1;
	}
	if (gyr_replay_print(stdout, &rep) != 0)
		return 1;
	if (rep.raw_only) {
		fprintf(stderr, "gyrod: replay: %s has no %s: replayed from %s, which may "
				"be a decimated copy and holds no rates: the comparison is "
				"partial (exit 3)\n",
			o->replay, GYR_LCM_CH_CYCLE, GYR_LCM_CH_RAW);
		return 3;
	}
	return 0;
}

/* Threads start with SIGHUP, SIGTERM and SIGINT blocked: SIGHUP is taken by
 * the helper (sigtimedwait), the stops by the cycle's thread, whose sleep
 * they interrupt. */
static void block_signals(void)
{
	struct sigaction sa;
	sigset_t block;

	memset(&sa, 0, sizeof sa);
	sa.sa_handler = on_signal;
	sigemptyset(&sa.sa_mask);
	sigaction(SIGINT, &sa, NULL);
	sigaction(SIGTERM, &sa, NULL);
	sigemptyset(&block);
	sigaddset(&block, SIGHUP);
	sigaddset(&block, SIGINT);
	sigaddset(&block, SIGTERM);
	pthread_sigmask(SIG_BLOCK, &block, NULL);
}

static void unblock_stops(void)
{
	sigset_t stops;

	sigemptyset(&stops);
	sigaddset(&stops, SIGINT);
	sigaddset(&stops, SIGTERM);
	pthread_sigmask(SIG_UNBLOCK, &stops, NULL);
}

int main(int argc, char **argv)
{
	struct gyrod *d = &D;
	struct gyr_discrete dd[GYR_LOOP_CHANNELS];
	const char *mode;
	uint32_t ids[8];
	unsigned n_ids = 0;
	char why[600];
	int rc;

	gyrod_init(d);
	if (parse_args(argc, argv, &cli))
		return 2;
	if (cli.check) {
		struct gyr_config_warnings warn;

		if (load_config(cli.check, &cli, &d->cfg, dd, &warn, why, sizeof why)) {
			fprintf(stderr, "%s\n", why);
			return 1;
		}
		if (gyrod_print_check(stdout, cli.check, &d->cfg, dd, &warn) != 0)
			return 1;
		gyrod_print_bus_line(&d->cfg);
		return 0;
	}
	if (load_config(cli.config, &cli, &d->cfg, dd, NULL, why, sizeof why)) {
		fprintf(stderr, "gyrod: %s\n", why);
		return 1;
	}
	if (cli.replay)
		return replay(&cli, &d->cfg);
	gyrod_print_bus_line(&d->cfg);
	d->config_path = cli.config;
	d->duration_s = cli.duration_s;
	d->stop = &stop_requested;
	d->clock = (struct gyrod_clock){ clock_now, clock_sleep_until, NULL };
	if (gyr_loop_init(&d->loop, &d->cfg.loop, why, sizeof why) != GYR_OK) {
		fprintf(stderr, "gyrod: design rejected: %s\n", why);
		return 1;
	}
	for (unsigned j = 0; j < GYR_LOOP_CHANNELS; j++)
		ids[n_ids++] = d->cfg.loop.ids.sensor[j];
	ids[n_ids++] = d->cfg.loop.ids.sensor_fd;
	ids[n_ids++] = d->cfg.loop.ids.sync;
	if (gyr_socketcan_open(&can, d->cfg.iface, ids, n_ids, d->cfg.loop.fd, why, sizeof why) != 0) {
		fprintf(stderr, "gyrod: %s\n", why);
		return 1;
	}
	d->port = gyr_socketcan_port(&can);
	if (gyr_notify_open(&d->notify, getenv("NOTIFY_SOCKET"), getenv("WATCHDOG_USEC"),
			    getenv("WATCHDOG_PID"), (long)getpid(), why, sizeof why) != 0)
		fprintf(stderr, "gyrod: %s\n", why);
	block_signals();
	/* The publisher's and the helper's threads start before the real-time
	 * options, so that they keep normal priority and no CPU pinning. */
	if (d->cfg.lcm_url[0]) {
		rc = gyr_lcm_pub_start(&d->pub, d->cfg.lcm_url, d->cfg.lcm_slots, d->cfg.lcm_batch);
		if (rc != 0) {
			fprintf(stderr, "gyrod: LCM %s: %s\n", d->cfg.lcm_url, strerror(-rc));
			return 1;
		}
		d->lcm_on = true;
	}
	rc = pthread_create(&d->helper, NULL, helper_main, d);
	if (rc != 0)
		fprintf(stderr, "gyrod: reload thread: %s; SIGHUP will be ignored\n", strerror(rc));
	d->helper_on = rc == 0;
	unblock_stops();
	apply_rt_options(&d->cfg);

	mode = d->cfg.mode == GYR_CONFIG_MODE_TIMER ? "timer" : "sync";
	fprintf(stderr, "gyrod %s: %s mode at %g Hz on %s%s, config %s\n", GYROD_VERSION, mode,
		d->cfg.loop.rate_hz, d->cfg.iface, d->cfg.loop.fd ? " (CAN FD)" : "",
		cli.config ? cli.config : "built-in defaults");
	snprintf(why, sizeof why, "READY=1\nSTATUS=running: %s mode at %g Hz on %.16s\nMAINPID=%ld",
		 mode, d->cfg.loop.rate_hz, d->cfg.iface, (long)getpid());
	gyr_notify_send(&d->notify, why);
	run(d);
	gyr_notify_send(&d->notify, "STOPPING=1\nSTATUS=stopping: zero currents sent");
	gyrod_stop_outputs(d);
	if (d->helper_on) {
		atomic_store(&d->helper_stop, true);
		pthread_join(d->helper, NULL);
		gyrod_rt_log_flush(d);
	}
	if (d->lcm_on)
		gyr_lcm_pub_stop(&d->pub);
	if (cli.summary) {
		FILE *f = fopen(cli.summary, "w");
		if (!f) {
			fprintf(stderr, "gyrod: %s: %s\n", cli.summary, strerror(errno));
		} else if ((gyrod_write_summary(f, d, GYROD_VERSION) != 0) | (fclose(f) != 0)) {
			fprintf(stderr, "gyrod: %s: write failed\n", cli.summary);
		}
	}
	gyrod_write_summary(stdout, d, GYROD_VERSION);
	gyr_socketcan_close(&can);
	gyr_notify_close(&d->notify);
	return 0;
}
