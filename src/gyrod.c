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
#include "gyr_configmsg.h"
#include "gyr_file.h"
#include "gyr_flightlog.h"
#include "gyr_journal.h"
#include "gyr_lcm.h"
#include "gyr_loop.h"
#include "gyr_notify.h"
#include "gyr_output.h"
#include "gyr_replay.h"
#include "gyr_opt.h"
#include "gyr_socketcan.h"
#include "gyrod.h"

_Static_assert(GYR_CONFIG_LCM_BATCH_MAX == GYR_LCM_BATCH_MAX,
	       "[lcm] batch range must be what the publisher can carry");

#define MAX_OVERRIDES 64
#define CONFIG_MAX_BYTES (1u << 20)

/* One command-line option that overrides the file: applied after it. */
struct override {
	char text[GYR_CONFIG_URL_MAX + 40]; /* for messages: "--rate 500" */
	char section[32], key[48];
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

/* An override's text for messages: "--set can.id_sensor0=0x101", "--rate abc". */
static void override_text(struct override *ov, const char *option, const char *arg)
{
	snprintf(ov->text, sizeof ov->text, "--%s%s%s", option, arg ? " " : "", arg ? arg : "");
}

/* One override into the list, the value checked as the key checks it (a
 * value the key refuses is a usage error, like any bad option value).  0,
 * or -1 with why. */
static int add_override(struct options *o, const char *option, const char *arg,
			const char *section, const char *key, const char *value, char *why,
			size_t why_len)
{
	static struct gyr_config scratch;
	struct gyr_config_error err;
	struct override *ov;

	if (o->n_ov >= MAX_OVERRIDES || strlen(value) >= sizeof ov->value ||
	    strlen(section) >= sizeof ov->section || strlen(key) >= sizeof ov->key) {
		snprintf(why, why_len, "too many options or value too long");
		return -1;
	}
	gyr_config_default(&scratch);
	if (gyr_config_set(&scratch, section, key, value, 0, &err)) {
		snprintf(why, why_len, "%s (the configuration's [%s] %s)", err.reason, section, key);
		return -1;
	}
	ov = &o->ov[o->n_ov++];
	override_text(ov, option, arg);
	snprintf(ov->section, sizeof ov->section, "%s", section);
	snprintf(ov->key, sizeof ov->key, "%s", key);
	snprintf(ov->value, sizeof ov->value, "%s", value);
	return 0;
}

/* --set SECTION.KEY=VALUE (blanks around the parts ignored). */
static int opt_set(void *dst, const struct gyr_opt *row, const char *arg, char *why,
		   size_t why_len)
{
	char sec[32], key[48], val[GYR_CONFIG_URL_MAX];
	struct gyr_config_error err;

	(void)row;
	if (gyr_config_split_assignment(arg, sec, sizeof sec, key, sizeof key, val, sizeof val,
					&err)) {
		snprintf(why, why_len, "%s", err.reason);
		return -1;
	}
	return add_override(dst, "set", arg, sec, key, val, why, why_len);
}

/* An option that sets a config key: row->data is "SECTION.KEY", or
 * "SECTION.KEY=VALUE" for an option without a value.  lo..hi (when hi >
 * 0): the option's own range, narrower than the key's. */
static int opt_key(void *dst, const struct gyr_opt *row, const char *arg, char *why,
		   size_t why_len)
{
	char sec[32], key[48];
	const char *dot = strchr(row->data, '.'), *eq = strchr(row->data, '=');
	size_t klen = eq ? (size_t)(eq - dot - 1) : strlen(dot + 1);
	double v;

	snprintf(sec, sizeof sec, "%.*s", (int)(dot - row->data), row->data);
	snprintf(key, sizeof key, "%.*s", (int)klen, dot + 1);
	if (row->hi > 0.0 && gyr_opt_number(arg, row->lo, row->hi, &v, why, why_len))
		return -1;
	return add_override(dst, row->name, arg, sec, key, eq ? eq + 1 : arg, why, why_len);
}

#define OFF(m) offsetof(struct options, m)
static const struct gyr_opt opt_defs[] = {
	{ "config", "FILE",
	  "read the configuration from FILE (INI, see etc/gyrod.ini);\n"
	  "without it the built-in defaults (the paper's run) apply;\n"
	  "the options below override the file",
	  GYR_OPT_STRING, .off = OFF(config), .excludes = "check-config" },
	{ "check-config", "FILE",
	  "validate FILE, print the derived gains and poles as JSON\n"
	  "and exit (1 with FILE:LINE: reason on any error)",
	  GYR_OPT_STRING, .off = OFF(check), .excludes = "replay" },
	{ "set", "SECTION.KEY=VALUE",
	  "one configuration key (e.g. channel.0.T=0.04,\n"
	  "channel.T=0.04 for all channels)",
	  GYR_OPT_CALL, .fn = opt_set },
	{ "iface", "NAME", "CAN interface (vcan0)              [can] interface", GYR_OPT_CALL,
	  .fn = opt_key, .data = "can.interface" },
	{ "rate", "HZ", "loop rate (1000)                   [loop] rate_hz", GYR_OPT_CALL,
	  .fn = opt_key, .data = "loop.rate_hz" },
	{ "mode", "timer|sync",
	  "timer: absolute-time sleeps on CLOCK_MONOTONIC (default);\n"
	  "sync: one cycle per SYNC frame      [loop] mode",
	  GYR_OPT_CALL, .fn = opt_key, .data = "loop.mode" },
	{ "fd", NULL, "CAN FD: one COMMAND_FD frame, accept SENSOR_FD  [can] fd", GYR_OPT_CALL,
	  .fn = opt_key, .data = "can.fd=true" },
	{ "rt-prio", "N", "SCHED_FIFO priority N (1..99), falls back if not permitted\n"
	  "                                   [rt] priority",
	  GYR_OPT_CALL, .fn = opt_key, .data = "rt.priority", .lo = 1.0, .hi = 99.0 },
	{ "cpu", "N", "pin the loop to CPU N, other threads off it; best effort  [rt] cpu", GYR_OPT_CALL,
	  .fn = opt_key, .data = "rt.cpu" },
	{ "mlock", NULL, "lock memory (mlockall), falls back if not permitted  [rt] mlock",
	  GYR_OPT_CALL, .fn = opt_key, .data = "rt.mlock=true" },
	{ "sync-timeout", "S", "sync mode: stop after S seconds without SYNC (10)\n"
	  "                                   [loop] sync_timeout_s",
	  GYR_OPT_CALL, .fn = opt_key, .data = "loop.sync_timeout_s" },
	{ "lcm-url", "URL",
	  "LCM provider (" GYR_LCM_URL_DEFAULT ");\n"
	  "ttl=1 reaches a ground station on the network  [lcm] url",
	  GYR_OPT_CALL, .fn = opt_key, .data = "lcm.url" },
	{ "lcm-decimate", "N", "publish GYROD_CYCLE (the whole cycle) every N cycles (1)",
	  GYR_OPT_CALL, .fn = opt_key, .data = "lcm.decimate" },
	{ "lcm-batch", "N", "GYROD_CYCLE: N cycles per message, 1..32 (10)", GYR_OPT_CALL,
	  .fn = opt_key, .data = "lcm.batch" },
	{ "lcm-split", "N",
	  "publish GYROD_RAW/OBSERVER/COMMAND/RATE/TIMING every\n"
	  "N cycles, for viewing (100; 0: never)",
	  GYR_OPT_CALL, .fn = opt_key, .data = "lcm.split" },
	{ "lcm-slots", "N", "LCM ring slots, a power of two (8192)", GYR_OPT_CALL, .fn = opt_key,
	  .data = "lcm.slots" },
	{ "no-lcm", NULL, "do not publish                     [lcm] url = none", GYR_OPT_CALL,
	  .fn = opt_key, .data = "lcm.url=none" },
	{ "duration", "S", "stop after S seconds (0: run until SIGINT/SIGTERM)", GYR_OPT_DOUBLE,
	  .off = OFF(duration_s), .lo = 0.0, .hi = 1e9, .excludes = "replay" },
	{ "summary", "FILE", "write the run's summary as JSON to FILE", GYR_OPT_STRING,
	  .off = OFF(summary), .excludes = "check-config" },
	{ "replay", "LOG",
	  "offline: run the observers on LOG's GYROD_CYCLE (else its\n"
	  "GYROD_RAW: exit 3, a partial comparison), compare with\n"
	  "the logged estimates, print the comparison as JSON; a\n"
	  "corrupted log or one recorded at another --rate: exit 1",
	  GYR_OPT_STRING, .off = OFF(replay) },
	{ "replay-out", "FILE",
	  "with --replay: write the recomputed channels to FILE\n"
	  "(a new file: an existing one needs --force, the log\n"
	  "itself is refused)",
	  GYR_OPT_STRING, .off = OFF(replay_out), .needs = "replay" },
	{ "force", NULL, "--replay-out may overwrite an existing file", GYR_OPT_FLAG,
	  .off = OFF(force), .needs = "replay-out" },
};
#undef OFF

static const struct gyr_opt_cmd opt_cmd = {
	"gyrod", "[OPTIONS]",
	"Gyro-block hunting damping: Luenberger observers + modal control over SocketCAN.",
	"Signals: SIGTERM/SIGINT stop (zero currents sent first), SIGHUP reloads --config.\n"
	"--replay exits 3 for a partial comparison (a log without GYROD_CYCLE).",
	opt_defs, GYR_OPT_N(opt_defs), 0, 0,
};

/* GYR_OPT_GO, GYR_OPT_DONE (help, version) or GYR_OPT_USAGE. */
static int parse_args(int argc, char **argv, struct options *o)
{
	return gyr_opt_parse(&opt_cmd, argc, argv, o, NULL);
}

/* Defaults, then the file (if any), then the command line; then the
 * cross-checks and the designs.  0, or -1 with "FILE:LINE: reason" in why.
 * Warnings go to stderr as "FILE:LINE: warning: ...", and into warn (may
 * be NULL). */
/* The text of the configuration file last loaded successfully (for
 * GYROD_CONFIG), and the one being loaded; owned by the loading thread
 * (main, then the helper). */
static char *loaded_text, *loading_text;

static int load_config(const char *path, const struct options *o, struct gyr_config *c,
		       struct gyr_discrete d[GYR_LOOP_CHANNELS], struct gyr_config_warnings *warn,
		       char *why, size_t why_len)
{
	struct gyr_config_error err;
	struct gyr_config_warnings local;

	gyr_config_default(c);
	free(loading_text);
	loading_text = NULL;
	if (path) {
		size_t len = 0;
		char *text = gyr_file_read(path, CONFIG_MAX_BYTES, &len, why, why_len);
		int rc;

		if (!text)
			return -1;
		rc = gyr_config_parse(c, text, len, &err);
		/* kept as a string when it is one (a NUL inside fails the parse) */
		char *kept = rc ? NULL : malloc(len + 1);
		if (kept) {
			memcpy(kept, text, len);
			kept[len] = '\0';
		}
		loading_text = kept;
		free(text);
		if (rc) {
			snprintf(why, why_len, "%s:%u: %s", path, err.line, err.reason);
			return -1;
		}
	}
	for (unsigned i = 0; i < o->n_ov; i++) {
		const struct override *ov = &o->ov[i];
		if (gyr_config_set(c, ov->section, ov->key, ov->value, 0, &err)) {
			snprintf(why, why_len, "%s: %s", ov->text, err.reason);
			return -1;
		}
	}
	if (!warn)
		warn = &local;
	if (gyr_config_finish_warn(c, d, &err, warn)) {
		/* overrides are numbered from 1 in the order applied above */
		if (err.set >= 1 && err.set <= o->n_ov)
			snprintf(why, why_len, "%s: %s", o->ov[err.set - 1].text, err.reason);
		else if (path && err.line)
			snprintf(why, why_len, "%s:%u: %s", path, err.line, err.reason);
		else
			snprintf(why, why_len, "%s: %s", path ? path : "configuration", err.reason);
		return -1;
	}
	for (unsigned i = 0; i < warn->n; i++) {
		if (path && warn->w[i].line)
			fprintf(stderr, GYR_LOG_WARN "%s:%u: %s\n", path, warn->w[i].line,
				warn->w[i].reason);
		else
			fprintf(stderr, GYR_LOG_WARN "gyrod: %s\n", warn->w[i].reason);
	}
	return 0;
}

/* ---- real-time options ------------------------------------------------------ */

/* Real-time options are best effort: a clear message, then go on without. */
static void apply_rt_options(const struct gyr_config *c, int cpu)
{
	if (c->rt_mlock && mlockall(MCL_CURRENT | MCL_FUTURE) != 0)
		fprintf(stderr, GYR_LOG_WARN "gyrod: mlockall: %s; continuing without locked memory\n",
			strerror(errno));
	if (cpu >= 0) {
		cpu_set_t set;
		CPU_ZERO(&set);
		CPU_SET((size_t)cpu, &set);
		if (sched_setaffinity(0, sizeof set, &set) != 0)
			fprintf(stderr, GYR_LOG_WARN "gyrod: CPU affinity %d: %s; continuing unpinned\n",
				cpu, strerror(errno));
	}
	if (c->rt_priority > 0) {
		struct sched_param sp = { .sched_priority = c->rt_priority };
		if (sched_setscheduler(0, SCHED_FIFO, &sp) != 0)
			fprintf(stderr,
				GYR_LOG_WARN "gyrod: SCHED_FIFO priority %d: %s; continuing with normal "
				"scheduling\n",
				c->rt_priority, strerror(errno));
	}
}

/* [rt] cpu resolved against the CPUs gyrod may use (auto: the last of two
 * or more, gyr_sched_pick_cpu), before the other threads start: with a CPU
 * to pin to, they inherit the allowed CPUs but that one (apply_rt_options
 * then pins the loop's thread, the main one, to it alone).  The loop's CPU,
 * or -1. */
static int place_threads(int want)
{
	cpu_set_t allowed, others;
	int cpu;

	if (want == -1 || sched_getaffinity(0, sizeof allowed, &allowed) != 0)
		return want == GYR_CONFIG_CPU_AUTO ? -1 : want;
	cpu = gyr_sched_pick_cpu(&allowed, want);
	if (cpu >= 0 && gyr_sched_cpus_but(&allowed, cpu, &others) > 0 &&
	    sched_setaffinity(0, sizeof others, &others) != 0)
		fprintf(stderr, GYR_LOG_WARN "gyrod: keeping threads off CPU %d: %s\n", cpu,
			strerror(errno));
	return cpu;
}

static void sleep_ms(long ms)
{
	struct timespec ts = { .tv_sec = ms / 1000, .tv_nsec = (ms % 1000) * 1000000L };
	nanosleep(&ts, NULL);
}

/* ---- reload (helper thread) ------------------------------------------------- */

static void publish_config(struct gyrod *d, const struct options *o, const struct gyr_config *c,
			   const struct gyr_discrete *dd, int32_t seq);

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
		fprintf(stderr, GYR_LOG_WARN "gyrod: SIGHUP: no --config file; nothing to reload\n");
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
		fprintf(stderr, GYR_LOG_WARN "gyrod: reload refused: %s; the running configuration "
				"stays\n",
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
	publish_config(d, o, &nc, dd, (int32_t)++d->configs_sent);
	fprintf(stderr, GYR_LOG_NOTICE "gyrod: reloaded %s: new design handed to the loop\n",
		o->config);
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

/* GYROD_CONFIG (lcmtypes/config_t.lcm): the configuration just loaded
 * (loading_text, which becomes loaded_text), the command line's overrides
 * and the designs, handed to the publisher's thread, which publishes it and
 * writes it first in each of its log files.  Off the cycle (main, helper). */
static void publish_config(struct gyrod *d, const struct options *o, const struct gyr_config *c,
			   const struct gyr_discrete *dd, int32_t seq)
{
	gyrod_config_t m;
	char ovr[MAX_OVERRIDES * (GYR_CONFIG_URL_MAX + 48)];
	size_t used = 0, len = 0;
	unsigned char *buf;

	free(loaded_text);
	loaded_text = loading_text;
	loading_text = NULL;
	if (!d->lcm_on)
		return;
	ovr[0] = '\0';
	for (unsigned i = 0; i < o->n_ov && used < sizeof ovr; i++) {
		int n = snprintf(ovr + used, sizeof ovr - used, "%s.%s=%s\n", o->ov[i].section,
				 o->ov[i].key, o->ov[i].value);
		used += n > 0 ? (size_t)n : 0u;
	}
	gyr_configmsg_fill(&m, c, dd, seq, gyr_lcm_utime_now(), GYR_VERSION,
			   o->config ? o->config : "built-in defaults", loaded_text, ovr);
	buf = gyr_configmsg_encode(&m, &len);
	if (!buf || gyr_lcm_pub_config(&d->pub, buf, len) != 0)
		fprintf(stderr, GYR_LOG_WARN "gyrod: GYROD_CONFIG %d could not be handed over\n", (int)seq);
	free(buf);
}

/* --replay without --config: the design from the log's first GYROD_CONFIG
 * when it has one (its text and overrides, then this command line's
 * options on top), else the current behaviour (the built-in defaults and
 * the options).  0, or -1 with why. */
static int replay_config_from_log(const struct options *o, struct gyr_config *out,
				  struct gyr_discrete d[GYR_LOOP_CHANNELS], char *why, size_t why_len)
{
	gyrod_config_t m;
	struct gyr_config_error err;
	struct gyr_config c;
	unsigned count = 0;
	char chk[300];
	int found;

	found = gyr_configmsg_find(o->replay, &m, &count);
	if (o->config) { /* an explicit file wins */
		if (found > 0) {
			fprintf(stderr, "gyrod: replay: the design from --config %s, not from the "
					"log's %s\n",
				o->config, GYR_CONFIGMSG_CHANNEL);
			gyrod_config_t_decode_cleanup(&m);
		}
		return 0;
	}
	if (found <= 0) {
		if (found == 0)
			fprintf(stderr, "gyrod: replay: %s has no %s: the design from the "
					"built-in defaults and the command line\n",
				o->replay, GYR_CONFIGMSG_CHANNEL);
		return 0; /* unreadable: gyr_replay_run says why */
	}
	int rc = gyr_configmsg_load(&m, &c, why, why_len);
	for (unsigned i = 0; rc == 0 && i < o->n_ov; i++) {
		const struct override *ov = &o->ov[i];
		if (gyr_config_set(&c, ov->section, ov->key, ov->value, 0, &err)) {
			snprintf(why, why_len, "%s: %s", ov->text, err.reason);
			rc = -1;
		}
	}
	if (rc == 0 && gyr_config_finish(&c, d, &err)) {
		snprintf(why, why_len, "the log's %s: %s", GYR_CONFIGMSG_CHANNEL, err.reason);
		rc = -1;
	}
	if (rc == 0) {
		*out = c;
		fprintf(stderr, "gyrod: replay: the design from the log's %s (gyrod %s, %s, seq %d)"
				"%s; %u in the log%s\n",
			GYR_CONFIGMSG_CHANNEL, m.version, m.source, (int)m.seq,
			o->n_ov ? " with this command line's options on top" : "", count,
			count > 1 ? ": the reloads after the first are not replayed" : "");
		if (gyr_configmsg_check(&m, &c, d, chk, sizeof chk) != 0)
			fprintf(stderr, GYR_LOG_WARN "gyrod: replay: the design differs from the logged one: %s\n",
				chk);
	}
	gyrod_config_t_decode_cleanup(&m);
	return rc;
}

/* --replay: offline, no bus.  The exit status. */
static int replay(const struct options *o, struct gyr_config *c)
{
	struct gyr_discrete dd[GYR_LOOP_CHANNELS];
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
	if (replay_config_from_log(o, c, dd, why, sizeof why) != 0) {
		fprintf(stderr, "gyrod: replay: %s\n", why);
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
	int rc, cpu;

	gyr_journal_init(); /* "<N>" priorities: to the journal, else dropped */
	gyrod_init(d);
	rc = parse_args(argc, argv, &cli);
	if (rc != GYR_OPT_GO)
		return rc == GYR_OPT_DONE ? 0 : 2;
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
		fprintf(stderr, GYR_LOG_ERR "gyrod: %s\n", why);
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
		fprintf(stderr, GYR_LOG_ERR "gyrod: design rejected: %s\n", why);
		return 1;
	}
	for (unsigned j = 0; j < GYR_LOOP_CHANNELS; j++)
		ids[n_ids++] = d->cfg.loop.ids.sensor[j];
	ids[n_ids++] = d->cfg.loop.ids.sensor_fd;
	ids[n_ids++] = d->cfg.loop.ids.sync;
	if (gyr_socketcan_open(&can, d->cfg.iface, ids, n_ids, d->cfg.loop.fd, why, sizeof why) != 0) {
		fprintf(stderr, GYR_LOG_ERR "gyrod: %s\n", why);
		return 1;
	}
	d->port = gyr_socketcan_port(&can);
	if (gyr_notify_open(&d->notify, getenv("NOTIFY_SOCKET"), getenv("WATCHDOG_USEC"),
			    getenv("WATCHDOG_PID"), (long)getpid(), why, sizeof why) != 0)
		fprintf(stderr, GYR_LOG_WARN "gyrod: %s\n", why);
	block_signals();
	/* The publisher's and the helper's threads start before the real-time
	 * options, so that they keep normal priority; with the cycle pinned,
	 * on the other CPUs (docs/daemon.md): the publisher's writes of the
	 * own log are then never on the cycle's CPU. */
	cpu = place_threads(d->cfg.rt_cpu);
	if (d->cfg.lcm_url[0]) {
		struct gyr_flightlog_config lc;

		if (gyr_flightlog_config_from(&lc, d->cfg.log_dir, d->cfg.log_max_size_mb,
					      d->cfg.log_max_age_s, d->cfg.log_keep,
					      getenv("STATE_DIRECTORY")) != 0) {
			fprintf(stderr, GYR_LOG_ERR "gyrod: [log] dir '%s': too long\n", d->cfg.log_dir);
			return 1;
		}
		rc = gyr_lcm_pub_start_log(&d->pub, d->cfg.lcm_url, d->cfg.lcm_slots,
					   d->cfg.lcm_batch, &lc);
		if (rc != 0) {
			fprintf(stderr, GYR_LOG_ERR "gyrod: LCM %s: %s\n", d->cfg.lcm_url,
				strerror(-rc));
			return 1;
		}
		d->lcm_on = true;
		if (lc.dir[0])
			fprintf(stderr, "gyrod: logging to %s/gyrod-NNNNNN.lcm (%g MB, %g s a file, "
					"keeping %u)\n",
				lc.dir, d->cfg.log_max_size_mb, d->cfg.log_max_age_s, d->cfg.log_keep);
		publish_config(d, &cli, &d->cfg, dd, 0);
		/* STATUS tells a change of the log's state, not its start */
		d->log_state_told = atomic_load(&d->pub.flog.state);
	} else if (strcmp(d->cfg.log_dir, "auto") && d->cfg.log_dir[0]) {
		fprintf(stderr, GYR_LOG_WARN "gyrod: [log] dir needs [lcm] url (memq:// logs "
				"without a network); not logging\n");
	}
	rc = pthread_create(&d->helper, NULL, helper_main, d);
	if (rc != 0)
		fprintf(stderr, GYR_LOG_WARN "gyrod: reload thread: %s; SIGHUP will be ignored\n",
			strerror(rc));
	d->helper_on = rc == 0;
	unblock_stops();
	apply_rt_options(&d->cfg, cpu);

	mode = d->cfg.mode == GYR_CONFIG_MODE_TIMER ? "timer" : "sync";
	fprintf(stderr, "gyrod %s: %s mode at %g Hz on %s%s, config %s\n", GYR_VERSION, mode,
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
		} else if ((gyrod_write_summary(f, d, GYR_VERSION) != 0) | (fclose(f) != 0)) {
			fprintf(stderr, "gyrod: %s: write failed\n", cli.summary);
		}
	}
	gyrod_write_summary(stdout, d, GYR_VERSION);
	gyr_socketcan_close(&can);
	gyr_notify_close(&d->notify);
	return 0;
}
