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
 *
 * Daemon side (docs/daemon.md): the configuration is an INI file
 * (--config, parsed by the pure gyr_config from a buffer read here) under
 * the command line's options; systemd is told READY/STATUS/WATCHDOG over
 * the notify socket (a datagram sent with MSG_DONTWAIT on a socket opened
 * at start-up); SIGHUP reloads the file in a helper thread, which designs
 * the new gains and hands them to the cycle through an atomic flag; every
 * 100 ms, after a cycle's timed part, a housekeeping step kicks the
 * watchdog and checks the CAN link, reopening the socket when the
 * interface came back as a new one.
 */
#include <complex.h>
#include <errno.h>
#include <getopt.h>
#include <math.h>
#include <pthread.h>
#include <sched.h>
#include <signal.h>
#include <stdarg.h>
#include <stdatomic.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/mman.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <time.h>
#include <unistd.h>

#include "gyr_clock.h"
#include "gyr_config.h"
#include "gyr_configmsg.h"
#include "gyr_file.h"
#include "gyr_design_json.h"
#include "gyr_journal.h"
#include "gyr_json.h"
#include "gyr_lcm.h"
#include "gyr_loop.h"
#include "gyr_output.h"
#include "gyr_replay.h"
#include "gyr_ring.h"
#include "gyr_sched.h"
#include "gyr_socketcan.h"
#include "gyr_telemetry.h"

_Static_assert(GYR_CONFIG_LCM_BATCH_MAX == GYR_LCM_BATCH_MAX,
	       "[lcm] batch range must be what the publisher can carry");

#define GYROD_VERSION "0.2.0"
#define RX_BATCH 16
#define HOUSEKEEPING_NS 100000000LL /* watchdog kick and link check period */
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

struct link_counters {
	uint64_t down_events, recoveries, reopen_failures, checks_down;
	int64_t down_since_ns, down_total_ns;
	bool down;
};

/* All of the daemon's state: one static struct, zeroed at start-up. */
static struct {
	struct options opt;
	struct gyr_config cfg;  /* the configuration the loop started with */
	struct gyr_loop loop;
	struct gyr_loop_output out;
	struct gyr_socketcan can;
	struct gyr_sched sched;
	struct gyr_hist lateness, exec;
	struct gyr_socketcan_tx_stats tx;
	struct link_counters link;
	struct gyr_can_frame pend[RX_BATCH];
	unsigned n_pend;
	struct gyr_lcm_pub pub;
	bool lcm_on;
	int log_state_told; /* the log's state in the last STATUS */
	uint64_t configs_sent; /* GYROD_CONFIG reloads (the helper's) */
	struct gyr_telemetry tm;
	int64_t last_wake_ns, max_late_ns, max_exec_ns, hk_next_ns, status_next_ns;
	uint64_t rx_netdown, rx_other_err, sync_timeouts;
	double peak_gamma[GYR_LOOP_CHANNELS], peak_current[GYR_LOOP_CHANNELS];
	int64_t t_start_ns, t_end_ns;
	/* reload hand-over: the helper thread fills swap_*, then sets swap_ready
	 * (release); the cycle applies them between cycles and clears it. */
	struct gyr_loop_config swap_cfg;
	struct gyr_discrete swap_d[GYR_LOOP_CHANNELS];
	struct gyr_loop_strides swap_strides; /* the timing supervisor's table for swap_d */
	atomic_int swap_ready;
	atomic_bool helper_stop;
	uint64_t reloads_applied; /* by the cycle */
	uint64_t reloads_refused; /* by the helper; read after it is joined */
	pthread_t helper;
	bool helper_on;
} G;

static volatile sig_atomic_t stop_requested;

static void on_signal(int sig)
{
	(void)sig;
	stop_requested = 1;
}

/* ---- systemd notification (sd_notify(3)'s protocol) ------------------------ */

/* One datagram per message to $NOTIFY_SOCKET, on a socket opened once at
 * start-up and sent with MSG_DONTWAIT: the cycle never creates a socket nor
 * waits for systemd.  Not under systemd (no NOTIFY_SOCKET): all no-ops. */
static struct {
	int fd;
	struct sockaddr_un addr;
	socklen_t len;
	int64_t watchdog_ns; /* WatchdogSec, 0: none */
	atomic_ullong sent, failed; /* both threads notify */
} N = { .fd = -1 };

static void notify_open(void)
{
	const char *path = getenv("NOTIFY_SOCKET");
	const char *wd = getenv("WATCHDOG_USEC"), *wpid = getenv("WATCHDOG_PID");
	size_t n;

	if (!path || !*path)
		return;
	n = strlen(path);
	if ((path[0] != '/' && path[0] != '@') || n >= sizeof N.addr.sun_path) {
		fprintf(stderr, GYR_LOG_WARN "gyrod: NOTIFY_SOCKET '%s' not supported; not notifying\n", path);
		return;
	}
	memset(&N.addr, 0, sizeof N.addr);
	N.addr.sun_family = AF_UNIX;
	memcpy(N.addr.sun_path, path, n);
	if (path[0] == '@')
		N.addr.sun_path[0] = '\0'; /* abstract namespace */
	N.len = (socklen_t)(offsetof(struct sockaddr_un, sun_path) + n);
	N.fd = socket(AF_UNIX, SOCK_DGRAM | SOCK_CLOEXEC | SOCK_NONBLOCK, 0);
	if (N.fd < 0) {
		fprintf(stderr, GYR_LOG_WARN "gyrod: notify socket: %s; not notifying\n", strerror(errno));
		return;
	}
	if (wd && (!wpid || strtol(wpid, NULL, 10) == (long)getpid())) {
		long long us = strtoll(wd, NULL, 10);
		if (us > 0)
			N.watchdog_ns = us * 1000LL;
	}
}

static void notify(const char *msg)
{
	if (N.fd < 0)
		return;
	if (sendto(N.fd, msg, strlen(msg), MSG_DONTWAIT | MSG_NOSIGNAL,
		   (const struct sockaddr *)&N.addr, N.len) < 0)
		atomic_fetch_add_explicit(&N.failed, 1, memory_order_relaxed);
	else
		atomic_fetch_add_explicit(&N.sent, 1, memory_order_relaxed);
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
			fprintf(stderr, GYR_LOG_WARN "%s:%u: %s\n", path, warn->w[i].line,
				warn->w[i].reason);
		else
			fprintf(stderr, GYR_LOG_WARN "gyrod: %s\n", warn->w[i].reason);
	}
	return 0;
}

/* The worst-case bus load of the configuration, as JSON members of "can". */
static void print_bus_json(struct gyr_json *j, const struct gyr_config *c)
{
	struct gyr_loop_bus b;

	if (gyr_config_bus_load(c, &b) != GYR_OK) {
		gyr_json_null(j, "bus");
		return;
	}
	gyr_json_obj(j, "bus");
	gyr_json_num(j, "bitrate", c->can_bitrate);
	gyr_json_num(j, "data_bitrate", c->can_data_bitrate);
	gyr_json_numf(j, "load", "%.6f", b.load);
	gyr_json_numf(j, "bits_per_cycle", "%.2f", b.bits_per_cycle);
	gyr_json_numf(j, "warn_above", "%.2f", GYR_LOOP_BUS_WARN);
	gyr_json_numf(j, "refuse_above", "%.2f", GYR_LOOP_BUS_MAX);
	gyr_json_arr(j, "frames");
	for (unsigned i = 0; i < b.n; i++) {
		gyr_json_obj(j, NULL);
		gyr_json_str(j, "name", b.row[i].name);
		gyr_json_num(j, "per_s", b.row[i].frames_per_s);
		gyr_json_numf(j, "frame_us", "%.4f", b.row[i].frame_s * 1e6);
		gyr_json_numf(j, "load", "%.6f", b.row[i].load);
		gyr_json_end(j);
	}
	gyr_json_end(j);
	gyr_json_end(j);
}

/* One line on stderr: the bus load at start (and with --check-config), a
 * warning above GYR_LOOP_BUS_WARN (gyr_config_finish refused above
 * GYR_LOOP_BUS_MAX). */
static void print_bus_line(const struct gyr_config *c)
{
	struct gyr_loop_bus b;

	if (gyr_config_bus_load(c, &b) != GYR_OK)
		return;
	fprintf(stderr, "gyrod: %sworst-case bus load %.1f%% of %g bit/s%s (%.0f bits per %g Hz "
			"cycle)%s\n",
		b.load > GYR_LOOP_BUS_WARN ? "warning: " : "", 100.0 * b.load, c->can_bitrate,
		c->loop.fd ? " (CAN FD)" : "", b.bits_per_cycle, c->loop.rate_hz,
		b.load > GYR_LOOP_BUS_WARN ? ": above 60%, frames will be late or lost under "
					     "other traffic"
					   : "");
}

/* --check-config: the effective settings, the gains and poles per channel
 * (as `gyroctl gains --rate`), and the sampled loop's check at the rate.
 * 0, or -1 if writing failed. */
static int print_check(FILE *f, const char *path, const struct gyr_config *c,
		       const struct gyr_discrete d[GYR_LOOP_CHANNELS],
		       const struct gyr_config_warnings *warn)
{
	const struct gyr_loop_config *l = &c->loop;
	const struct gyr_can_ids *id = &l->ids;
	struct gyr_json j;

	gyr_json_begin(&j, f, false);
	gyr_json_obj(&j, NULL);
	gyr_json_str(&j, "config", path);
	gyr_json_bool(&j, "valid", true);
	gyr_json_arr(&j, "warnings");
	for (unsigned i = 0; i < warn->n; i++) {
		gyr_json_obj(&j, NULL);
		gyr_json_u64(&j, "line", warn->w[i].line);
		gyr_json_str(&j, "reason", warn->w[i].reason);
		gyr_json_end(&j);
	}
	gyr_json_end(&j);
	gyr_json_obj(&j, "loop");
	gyr_json_num(&j, "rate_hz", l->rate_hz);
	gyr_json_str(&j, "mode", c->mode == GYR_CONFIG_MODE_SYNC ? "sync" : "timer");
	gyr_json_num(&j, "i_limit_A", l->i_limit_A);
	gyr_json_num(&j, "gamma_max_rad", l->gamma_max_rad);
	gyr_json_num(&j, "stale_after_periods", l->stale_after_s * l->rate_hz);
	gyr_json_num(&j, "stale_after_s", l->stale_after_s);
	gyr_json_num(&j, "hold_max_s", l->hold_max_s);
	gyr_json_num(&j, "innovation_max_rad", l->innovation_max_rad);
	gyr_json_num(&j, "stuck_after_s", l->stuck_after_s);
	gyr_json_bool(&j, "supervise", l->supervise);
	gyr_json_num(&j, "restart_x3_tau_s", l->restart_x3_tau_s);
	gyr_json_num(&j, "gamma_rate_max_rad_s", l->gamma_rate_max_rad_s);
	gyr_json_num(&j, "sync_timeout_s", c->sync_timeout_s);
	gyr_json_end(&j);
	gyr_json_obj(&j, "can");
	gyr_json_str(&j, "interface", c->iface);
	gyr_json_bool(&j, "fd", l->fd);
	gyr_json_obj(&j, "ids");
	gyr_json_u64(&j, "sync", id->sync);
	gyr_json_arr(&j, "sensor");
	for (unsigned k = 0; k < GYR_LOOP_CHANNELS; k++)
		gyr_json_u64(&j, NULL, id->sensor[k]);
	gyr_json_end(&j);
	gyr_json_u64(&j, "sensor_fd", id->sensor_fd);
	gyr_json_u64(&j, "command", id->command);
	gyr_json_u64(&j, "correction", id->correction);
	gyr_json_u64(&j, "command_fd", id->command_fd);
	gyr_json_u64(&j, "rate", id->rate);
	gyr_json_u64(&j, "accel", id->accel);
	gyr_json_u64(&j, "status", id->status);
	gyr_json_end(&j);
	print_bus_json(&j, c);
	gyr_json_end(&j);
	gyr_json_obj(&j, "lcm");
	gyr_json_str(&j, "url", c->lcm_url[0] ? c->lcm_url : "none");
	gyr_json_u64(&j, "decimate", c->lcm_decimate);
	gyr_json_u64(&j, "split", c->lcm_split);
	gyr_json_u64(&j, "slots", c->lcm_slots);
	gyr_json_u64(&j, "batch", c->lcm_batch);
	gyr_json_end(&j);
	gyr_json_obj(&j, "rt");
	gyr_json_i64(&j, "priority", c->rt_priority);
	gyr_json_i64(&j, "cpu", c->rt_cpu);
	gyr_json_bool(&j, "mlock", c->rt_mlock);
	gyr_json_end(&j);
	gyr_json_arr(&j, "channels");
	for (unsigned k = 0; k < GYR_LOOP_CHANNELS; k++) {
		const struct gyr_design_spec *s = &l->spec[k];
		struct gyr_gains g;
		struct gyr_delay_margin dm;
		bool have_dm;

		gyr_design_gains(s, &g, NULL, 0); /* validated by gyr_config_finish */
		gyr_json_obj(&j, NULL);
		gyr_json_num(&j, "J", s->model.J);
		gyr_json_num(&j, "n", s->model.n);
		gyr_json_num(&j, "m", s->model.m);
		gyr_json_num(&j, "chi", s->model.chi);
		gyr_json_str(&j, "observer_form", gyr_form_name(s->observer_form));
		gyr_json_num(&j, "T", s->T);
		gyr_json_str(&j, "control_form", gyr_form_name(s->control_form));
		gyr_json_num(&j, "w0", s->w0);
		gyr_json_num(&j, "H_nom", l->H_nom[k]);
		gyr_json_num(&j, "k_d", l->k_d[k]);
		have_dm = gyr_design_delay_margin(s, &d[k], &dm) == GYR_OK;
		gyr_design_json(&j, &g, l->rate_hz, &d[k], have_dm ? &dm : NULL);
		if (have_dm && dm.periods < 1) /* sync mode only: timer mode refuses it */
			fprintf(stderr,
				"gyrod: warning: channel.%u at %g Hz: one period of command "
				"delay makes the loop unstable (it tolerates %.3g periods, "
				"%.3g ms)\n",
				k, l->rate_hz, dm.tau_periods, dm.tau_s * 1e3);
		gyr_json_end(&j);
	}
	gyr_json_end(&j);
	gyr_json_end(&j);
	return gyr_json_finish(&j);
}

/* ---- real-time options ------------------------------------------------------ */

/* Real-time options are best effort: a clear message, then go on without. */
static void apply_rt_options(const struct gyr_config *c)
{
	if (c->rt_mlock && mlockall(MCL_CURRENT | MCL_FUTURE) != 0)
		fprintf(stderr, GYR_LOG_WARN "gyrod: mlockall: %s; continuing without locked memory\n",
			strerror(errno));
	if (c->rt_cpu >= 0) {
		cpu_set_t set;
		CPU_ZERO(&set);
		CPU_SET((size_t)c->rt_cpu, &set);
		if (sched_setaffinity(0, sizeof set, &set) != 0)
			fprintf(stderr, GYR_LOG_WARN "gyrod: CPU affinity %d: %s; continuing unpinned\n",
				c->rt_cpu, strerror(errno));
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

/* ---- reload (helper thread) ------------------------------------------------- */

static bool differ(double a, double b)
{
	return a < b || a > b;
}

/* What a reload may not change (the socket, the schedule, the publisher
 * and the real-time setup are acquired once): NULL if nothing, else its name. */
static const char *needs_restart(const struct gyr_config *a, const struct gyr_config *b)
{
	if (differ(a->loop.rate_hz, b->loop.rate_hz))
		return "[loop] rate_hz";
	if (a->mode != b->mode)
		return "[loop] mode";
	if (differ(a->sync_timeout_s, b->sync_timeout_s))
		return "[loop] sync_timeout_s";
	if (strcmp(a->iface, b->iface))
		return "[can] interface";
	if (a->loop.fd != b->loop.fd)
		return "[can] fd";
	if (memcmp(&a->loop.ids, &b->loop.ids, sizeof a->loop.ids))
		return "[can] identifiers";
	/* a new schedule would make the outputs' counters jump */
	for (unsigned m = 0; m < GYR_LOOP_TX_N; m++)
		if (differ(a->loop.tx_hz[m], b->loop.tx_hz[m]))
			return "[can] tx_*_hz";
	if (differ(a->can_bitrate, b->can_bitrate) ||
	    differ(a->can_data_bitrate, b->can_data_bitrate))
		return "[can] bitrate";
	if (strcmp(a->lcm_url, b->lcm_url) || a->lcm_decimate != b->lcm_decimate ||
	    a->lcm_split != b->lcm_split || a->lcm_slots != b->lcm_slots ||
	    a->lcm_batch != b->lcm_batch)
		return "[lcm]";
	if (strcmp(a->log_dir, b->log_dir) || differ(a->log_max_size_mb, b->log_max_size_mb) ||
	    differ(a->log_max_age_s, b->log_max_age_s) || a->log_keep != b->log_keep)
		return "[log]";
	if (a->rt_priority != b->rt_priority || a->rt_cpu != b->rt_cpu ||
	    a->rt_mlock != b->rt_mlock)
		return "[rt]";
	return NULL;
}

static void sleep_ms(long ms)
{
	struct timespec ts = { .tv_sec = ms / 1000, .tv_nsec = (ms % 1000) * 1000000L };
	nanosleep(&ts, NULL);
}

/* Messages from the real-time thread: formatted into a stack buffer and
 * queued (no lock, no allocation, no system call); the helper thread writes
 * them to stderr, which may block (a full pipe, a slow journal).  A full
 * queue drops the message and counts it. */
#define RT_LOG_SLOTS 16u
#define RT_LOG_BYTES 256u
static unsigned char rt_log_storage[GYR_RING_STORAGE_BYTES(RT_LOG_SLOTS, RT_LOG_BYTES)]
	__attribute__((aligned(GYR_RING_CACHE_LINE)));
static struct gyr_ring rt_log_ring;

__attribute__((format(printf, 1, 2))) static void rt_log(const char *fmt, ...)
{
	char buf[RT_LOG_BYTES];
	va_list ap;
	int n;

	va_start(ap, fmt);
	n = vsnprintf(buf, sizeof buf, fmt, ap);
	va_end(ap);
	if (n < 0)
		return;
	if (!G.helper_on) { /* no thread to hand it to */
		fputs(buf, stderr);
		return;
	}
	(void)gyr_ring_push(&rt_log_ring, 0, buf,
			    (size_t)n < sizeof buf ? (size_t)n : sizeof buf - 1u);
}

/* Helper thread (and main, after the loop): write what rt_log queued. */
static void rt_log_flush(void)
{
	char buf[RT_LOG_BYTES + 1];
	unsigned chan;
	size_t len;

	while (gyr_ring_pop(&rt_log_ring, &chan, buf, RT_LOG_BYTES, &len) == 1) {
		buf[len] = '\0';
		fputs(buf, stderr);
	}
}

/* GYROD_CONFIG (lcmtypes/config_t.lcm): the configuration just loaded
 * (loading_text, which becomes loaded_text), the command line's overrides
 * and the designs, handed to the publisher's thread, which publishes it and
 * writes it first in each of its log files.  Off the cycle (main, helper). */
static void publish_config(const struct gyr_config *c, const struct gyr_discrete *d,
			   int32_t seq)
{
	gyrod_config_t m;
	char ovr[MAX_OVERRIDES * (GYR_CONFIG_URL_MAX + 48)];
	size_t used = 0, len = 0;
	unsigned char *buf;

	free(loaded_text);
	loaded_text = loading_text;
	loading_text = NULL;
	if (!G.lcm_on)
		return;
	ovr[0] = '\0';
	for (unsigned i = 0; i < G.opt.n_ov && used < sizeof ovr; i++) {
		int n = snprintf(ovr + used, sizeof ovr - used, "%s.%s=%s\n", G.opt.ov[i].section,
				 G.opt.ov[i].key, G.opt.ov[i].value);
		used += n > 0 ? (size_t)n : 0u;
	}
	gyr_configmsg_fill(&m, c, d, seq, gyr_lcm_utime_now(), GYROD_VERSION,
			   G.opt.config ? G.opt.config : "built-in defaults", loaded_text, ovr);
	buf = gyr_configmsg_encode(&m, &len);
	if (!buf || gyr_lcm_pub_config(&G.pub, buf, len) != 0)
		fprintf(stderr, GYR_LOG_WARN "gyrod: GYROD_CONFIG %d could not be handed over\n", (int)seq);
	free(buf);
}

/* --replay without --config: the design from the log's first GYROD_CONFIG
 * when it has one (its text and overrides, then this command line's
 * options on top), else the current behaviour (the built-in defaults and
 * the options).  0, or -1 with why. */
static int replay_config_from_log(struct gyr_discrete d[GYR_LOOP_CHANNELS], char *why,
				  size_t why_len)
{
	gyrod_config_t m;
	struct gyr_config_error err;
	struct gyr_config c;
	unsigned count = 0;
	char chk[300];
	int found;

	found = gyr_configmsg_find(G.opt.replay, &m, &count);
	if (G.opt.config) { /* an explicit file wins */
		if (found > 0) {
			fprintf(stderr, "gyrod: replay: the design from --config %s, not from the "
					"log's %s\n",
				G.opt.config, GYR_CONFIGMSG_CHANNEL);
			gyrod_config_t_decode_cleanup(&m);
		}
		return 0;
	}
	if (found <= 0) {
		if (found == 0)
			fprintf(stderr, "gyrod: replay: %s has no %s: the design from the "
					"built-in defaults and the command line\n",
				G.opt.replay, GYR_CONFIGMSG_CHANNEL);
		return 0; /* unreadable: gyr_replay_run says why */
	}
	int rc = gyr_configmsg_load(&m, &c, why, why_len);
	for (unsigned i = 0; rc == 0 && i < G.opt.n_ov; i++) {
		const struct override *ov = &G.opt.ov[i];
		if (gyr_config_set(&c, ov->section, ov->key, ov->value, 0, &err)) {
			snprintf(why, why_len, "%s %s.%s=%s: %s", ov->option, ov->section, ov->key,
				 ov->value, err.reason);
			rc = -1;
		}
	}
	if (rc == 0 && gyr_config_finish(&c, d, &err)) {
		snprintf(why, why_len, "the log's %s: %s", GYR_CONFIGMSG_CHANNEL, err.reason);
		rc = -1;
	}
	if (rc == 0) {
		G.cfg = c;
		fprintf(stderr, "gyrod: replay: the design from the log's %s (gyrod %s, %s, seq %d)"
				"%s; %u in the log%s\n",
			GYR_CONFIGMSG_CHANNEL, m.version, m.source, (int)m.seq,
			G.opt.n_ov ? " with this command line's options on top" : "", count,
			count > 1 ? ": the reloads after the first are not replayed" : "");
		if (gyr_configmsg_check(&m, &c, d, chk, sizeof chk) != 0)
			fprintf(stderr, GYR_LOG_WARN "gyrod: replay: the design differs from the logged one: %s\n",
				chk);
	}
	gyrod_config_t_decode_cleanup(&m);
	return rc;
}

/* Parse, validate and design here; the cycle only copies the result in. */
static void reload(struct gyr_config *running)
{
	struct gyr_config nc;
	struct gyr_discrete d[GYR_LOOP_CHANNELS];
	struct gyr_loop_strides strides;
	char why[512], msg[600];
	const char *fixed;

	snprintf(msg, sizeof msg, "RELOADING=1\nMONOTONIC_USEC=%lld",
		 (long long)(gyr_clock_mono_ns() / 1000));
	notify(msg);
	if (!G.opt.config) {
		fprintf(stderr, GYR_LOG_WARN "gyrod: SIGHUP: no --config file; nothing to reload\n");
		notify("READY=1\nSTATUS=running (no config file to reload)");
		return;
	}
	why[0] = '\0';
	if (load_config(G.opt.config, &G.opt, &nc, d, NULL, why, sizeof why) == 0) {
		if ((fixed = needs_restart(running, &nc)) != NULL)
			snprintf(why, sizeof why, "%s: %s changed: that needs a restart",
				 G.opt.config, fixed);
		else if (gyr_loop_strides(&nc.loop, d, &strides) != GYR_OK)
			snprintf(why, sizeof why, "%s: the supervisor's stride table failed",
				 G.opt.config);
	}
	if (why[0]) {
		G.reloads_refused++;
		fprintf(stderr, GYR_LOG_WARN "gyrod: reload refused: %s; the running configuration stays\n",
			why);
		snprintf(msg, sizeof msg, "READY=1\nSTATUS=running; reload refused: %.500s", why);
		notify(msg);
		return;
	}
	while (atomic_load_explicit(&G.swap_ready, memory_order_acquire) &&
	       !atomic_load(&G.helper_stop))
		sleep_ms(1);
	G.swap_cfg = nc.loop;
	memcpy(G.swap_d, d, sizeof d);
	G.swap_strides = strides;
	atomic_store_explicit(&G.swap_ready, 1, memory_order_release);
	*running = nc;
	publish_config(&nc, d, (int32_t)++G.configs_sent);
	fprintf(stderr, GYR_LOG_NOTICE "gyrod: reloaded %s: new design handed to the loop\n", G.opt.config);
	notify("READY=1\nSTATUS=running; configuration reloaded");
}

static void *helper_main(void *arg)
{
	struct gyr_config *running = arg;
	sigset_t hup;

	sigemptyset(&hup);
	sigaddset(&hup, SIGHUP);
	while (!atomic_load(&G.helper_stop)) {
		struct timespec ts = { .tv_sec = 0, .tv_nsec = 200000000L };
		if (sigtimedwait(&hup, NULL, &ts) == SIGHUP)
			reload(running);
		rt_log_flush();
	}
	return NULL;
}

/* ---- the cycle --------------------------------------------------------------- */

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
			else if (n < 0 && !(n == -EBADF && G.link.down))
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
	gyr_socketcan_send_counted(&G.can, frames, n, &G.tx, G.link.down);
}

/* The CAN link, checked every HOUSEKEEPING_NS.  Down (administratively,
 * no carrier / bus-off, or gone): the loop keeps running on its clock,
 * every channel goes stale, then to zero current; sends fail and are
 * counted.  Back up: the same socket keeps working unless the interface
 * was re-created (a new index), in which case it is reopened; samples are
 * accepted again and the observers restart (gyr_loop's recovery). */
static void link_check(int64_t now)
{
	bool up = gyr_socketcan_link_up(&G.can);
	char why[160];

	if (!up) {
		G.link.checks_down++;
		if (!G.link.down) {
			G.link.down = true;
			G.link.down_events++;
			G.link.down_since_ns = now;
			rt_log(GYR_LOG_WARN "gyrod: CAN %s is down; running on, retrying every %lld ms "
				"(samples accepted so far: %llu)\n",
				G.cfg.iface, HOUSEKEEPING_NS / 1000000,
				(unsigned long long)G.loop.n.rx_samples);
			notify("STATUS=CAN link down; retrying");
		}
		return;
	}
	if (!gyr_socketcan_same_iface(&G.can)) {
		if (gyr_socketcan_reopen(&G.can, why, sizeof why) != 0) {
			G.link.reopen_failures++;
			if (!G.link.down) {
				G.link.down = true;
				G.link.down_events++;
				G.link.down_since_ns = now;
			}
			return;
		}
		rt_log(GYR_LOG_WARN "gyrod: CAN %s was re-created; socket reopened (samples accepted so far: "
			"%llu)\n",
			G.cfg.iface, (unsigned long long)G.loop.n.rx_samples);
	}
	if (G.link.down) {
		G.link.down = false;
		G.link.recoveries++;
		G.link.down_total_ns += now - G.link.down_since_ns;
		rt_log(GYR_LOG_NOTICE "gyrod: CAN %s is back after %.3f s (samples accepted so far: %llu)\n",
			G.cfg.iface, (double)(now - G.link.down_since_ns) * 1e-9,
			(unsigned long long)G.loop.n.rx_samples);
		notify("STATUS=running; CAN link recovered");
	}
}

/* Off the cycle's timed part, every HOUSEKEEPING_NS (the 100th cycle at
 * 1 kHz): the watchdog, the link, and now and then a STATUS line. */
static void housekeeping(int64_t now)
{
	if (now < G.hk_next_ns)
		return;
	G.hk_next_ns = now + HOUSEKEEPING_NS;
	if (N.watchdog_ns)
		notify("WATCHDOG=1");
	link_check(now);
	/* a change of the log's state is told at once, not at the next 10 s */
	int log_state = G.lcm_on ? atomic_load_explicit(&G.pub.flog.state, memory_order_relaxed) : 0;
	if (N.fd >= 0 && (now >= G.status_next_ns || log_state != G.log_state_told) &&
	    !G.link.down) {
		char msg[224], logtxt[64] = "";
		G.status_next_ns = now + 10000000000LL;
		G.log_state_told = log_state;
		if (log_state == GYR_FLIGHTLOG_FAILING)
			snprintf(logtxt, sizeof logtxt, "; LOG FAILING (errno %d), retrying",
				 atomic_load_explicit(&G.pub.flog.last_errno, memory_order_relaxed));
		else if (log_state == GYR_FLIGHTLOG_WRITING)
			snprintf(logtxt, sizeof logtxt, "; logging");
		snprintf(msg, sizeof msg,
			 "STATUS=running: %llu cycles, %llu overruns, %llu samples, %llu rejected%s",
			 (unsigned long long)G.sched.cycles, (unsigned long long)G.sched.overruns,
			 (unsigned long long)G.loop.n.rx_samples,
			 (unsigned long long)(G.loop.n.rx_unknown_id + G.loop.n.rx_bad_len +
					      G.loop.n.rx_bad_format + G.loop.n.rx_bad_value +
					      G.loop.n.rx_seq_repeat + G.loop.n.rx_stuck),
			 logtxt);
		notify(msg);
	}
}

/* A prepared reload, applied between two cycles. */
static void apply_reload(void)
{
	if (!atomic_load_explicit(&G.swap_ready, memory_order_acquire))
		return;
	gyr_loop_swap_design(&G.loop, &G.swap_cfg, G.swap_d, &G.swap_strides);
	G.reloads_applied++;
	atomic_store_explicit(&G.swap_ready, 0, memory_order_release);
}

/* Sync mode: wait for the next SYNC, draining sensor frames as they come.
 * Time in sync mode is logical (the tick times the SYNCs stand for), so the
 * loop's freshness rules count ticks, not however long the simulator took:
 * the run is deterministic. */
static int wait_for_sync(int64_t logical_ns)
{
	int64_t deadline = gyr_clock_mono_ns() + (int64_t)(G.cfg.sync_timeout_s * 1e9);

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
		housekeeping(now);
		rc = gyr_socketcan_wait(&G.can, deadline - now < 100000000 ? deadline - now
									  : 100000000);
		if (rc < 0 && rc != -EINTR && !G.link.down)
			return rc;
		if (rc < 0 && rc != -EINTR)
			sleep_ms(10); /* no socket while the link recovers */
	}
	return -EINTR;
}

/* Encode this cycle's messages into the ring: no lock, no allocation. */
static void publish_cycle(int64_t now, int64_t t_exec)
{
	const struct gyr_lcm_pub *p = &G.pub;
	int64_t utime = gyr_lcm_utime_now();
	int64_t late = G.cfg.mode == GYR_CONFIG_MODE_TIMER
			       ? now - (G.sched.next_ns - G.sched.period_ns)
			       : 0;
	gyrod_timing_t *t = &G.tm.timing;
	uint64_t tick = G.out.tick;

	G.max_late_ns = late > G.max_late_ns ? late : G.max_late_ns;
	G.max_exec_ns = t_exec > G.max_exec_ns ? t_exec : G.max_exec_ns;
	if (tick % G.cfg.lcm_decimate == 0 || (G.cfg.lcm_split && tick % G.cfg.lcm_split == 0)) {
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
	if (tick % G.cfg.lcm_decimate == 0) {
		gyr_telemetry_fill_aggregate(&G.tm);
		gyr_lcm_pub_cycle(&G.pub, &G.tm.cycle);
	}
	/* The same structs on a channel each, for watching (lcm-spy). */
	if (G.cfg.lcm_split && tick % G.cfg.lcm_split == 0) {
		gyr_lcm_pub_raw(&G.pub, &G.tm.raw);
		gyr_lcm_pub_observer(&G.pub, &G.tm.obs);
		gyr_lcm_pub_command(&G.pub, &G.tm.cmd);
		gyr_lcm_pub_rate(&G.pub, &G.tm.rate);
		gyr_lcm_pub_timing(&G.pub, t);
	}
	/* health at 10 Hz whatever the rate, and on the first cycle */
	if (tick % (uint64_t)(G.cfg.loop.rate_hz / 10.0 > 1.0 ? G.cfg.loop.rate_hz / 10.0 : 1.0) ==
	    0) {
		gyrod_health_t *h = &G.tm.health;
		gyr_telemetry_fill_health(&G.tm, &G.loop, &G.out, utime);
		h->tx_frames = (int64_t)G.tx.frames;
		h->tx_errors = (int64_t)G.tx.other;
		h->tx_enobufs = (int64_t)G.tx.enobufs;
		h->tx_netdown = (int64_t)G.tx.netdown;
		h->rx_overflow = (int64_t)G.can.rx_dropped;
		h->rx_error_frames = (int64_t)G.can.rx_error_frames;
		h->rx_busoff = (int64_t)G.can.rx_busoff;
		h->rx_netdown = (int64_t)G.rx_netdown;
		h->link_up = !G.link.down;
		h->link_down_events = (int64_t)G.link.down_events;
		h->link_recoveries = (int64_t)G.link.recoveries;
		h->link_reopens = (int64_t)G.can.reopens;
		h->link_reopen_failures = (int64_t)G.link.reopen_failures;
		h->link_down_us = (G.link.down_total_ns +
				   (G.link.down ? now - G.link.down_since_ns : 0)) / 1000;
		gyr_lcm_pub_fill_health(p, h);
		gyr_lcm_pub_health(&G.pub, h);
	}
	G.last_wake_ns = now;
}

static void run(void)
{
	int64_t end_ns = 0, period_ns = (int64_t)llround(1e9 / G.cfg.loop.rate_hz);

	G.t_start_ns = gyr_clock_mono_ns();
	G.hk_next_ns = G.t_start_ns;
	if (G.opt.duration_s > 0.0)
		end_ns = G.t_start_ns + (int64_t)llround(G.opt.duration_s * 1e9);
	gyr_sched_start(&G.sched, period_ns, G.t_start_ns);

	while (!stop_requested) {
		int64_t now, t_exec, step_ns;
		uint32_t periods = 1u;

		if (G.cfg.mode == GYR_CONFIG_MODE_TIMER) {
			G.loop.overruns = (uint32_t)G.sched.overruns;
			gyr_sched_before_sleep(&G.sched, gyr_clock_mono_ns());
			if (gyr_clock_sleep_until(G.sched.next_ns) == -EINTR)
				continue;
			now = gyr_clock_mono_ns();
			gyr_hist_add(&G.lateness, gyr_sched_after_wake(&G.sched, now));
			drain_rx(now, false);
			step_ns = now;
			/* time-true: the whole periods since the last step */
			periods = gyr_sched_step_periods(&G.sched, now);
		} else {
			int64_t logical = (int64_t)G.sched.cycles * period_ns;
			if (wait_for_sync(logical) != 0)
				break;
			now = gyr_clock_mono_ns();
			step_ns = logical;
			G.sched.cycles++;
		}
		gyr_loop_step_n(&G.loop, (uint64_t)step_ns, periods, &G.out);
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
		/* between cycles, outside the timed part */
		apply_reload();
		housekeeping(now);
		if (end_ns && now >= end_ns)
			break;
	}
	G.t_end_ns = gyr_clock_mono_ns();
	if (G.link.down)
		G.link.down_total_ns += G.t_end_ns - G.link.down_since_ns;
}

static void stop_outputs(void)
{
	struct gyr_can_frame frames[GYR_LOOP_ZERO_FRAMES];
	unsigned n = gyr_loop_zero_commands(&G.loop, frames);

	send_frames(frames, n);
}

static void json_quantiles_us(struct gyr_json *j, const char *key, const struct gyr_hist *h,
			      bool tail)
{
	gyr_json_obj(j, key);
	gyr_json_numf(j, "p50", "%.3f", (double)gyr_hist_quantile_ns(h, 0.5) * 1e-3);
	gyr_json_numf(j, "p99", "%.3f", (double)gyr_hist_quantile_ns(h, 0.99) * 1e-3);
	if (tail)
		gyr_json_numf(j, "p999", "%.3f", (double)gyr_hist_quantile_ns(h, 0.999) * 1e-3);
	gyr_json_numf(j, "max", "%.3f", (double)gyr_hist_quantile_ns(h, 1.0) * 1e-3);
	if (tail)
		gyr_json_u64(j, "count", h->count);
	gyr_json_end(j);
}

static int write_summary(FILE *f)
{
	const struct gyr_loop_counters *n = &G.loop.n;
	double elapsed = (double)(G.t_end_ns - G.t_start_ns) * 1e-9;
	struct gyr_json j;

	gyr_json_begin(&j, f, false);
	gyr_json_obj(&j, NULL);
	gyr_json_str(&j, "program", "gyrod");
	gyr_json_str(&j, "version", GYROD_VERSION);
	gyr_json_str(&j, "config", G.opt.config ? G.opt.config : "");
	gyr_json_str(&j, "mode", G.cfg.mode == GYR_CONFIG_MODE_TIMER ? "timer" : "sync");
	gyr_json_str(&j, "iface", G.cfg.iface);
	gyr_json_numf(&j, "rate_hz_set", "%.6g", G.cfg.loop.rate_hz);
	gyr_json_numf(&j, "rate_hz", "%.6f", elapsed > 0 ? (double)G.sched.cycles / elapsed : 0.0);
	gyr_json_u64(&j, "cycles", G.sched.cycles);
	gyr_json_numf(&j, "elapsed_s", "%.6f", elapsed);
	gyr_json_u64(&j, "overruns", G.sched.overruns);
	gyr_json_u64(&j, "skipped", G.sched.skipped);
	json_quantiles_us(&j, "lateness_us", &G.lateness, true);
	json_quantiles_us(&j, "exec_us", &G.exec, false);
	gyr_json_obj(&j, "rx");
	gyr_json_u64(&j, "frames", n->rx_frames);
	gyr_json_u64(&j, "samples", n->rx_samples);
	gyr_json_u64(&j, "sync", n->rx_sync);
	gyr_json_u64(&j, "unknown_id", n->rx_unknown_id);
	gyr_json_u64(&j, "bad_len", n->rx_bad_len);
	gyr_json_u64(&j, "bad_format", n->rx_bad_format);
	gyr_json_u64(&j, "bad_value", n->rx_bad_value);
	gyr_json_u64(&j, "seq_repeat", n->rx_seq_repeat);
	gyr_json_u64(&j, "seq_jump", n->rx_seq_jump);
	gyr_json_u64(&j, "ignored", n->rx_ignored);
	gyr_json_u64(&j, "error_frames", G.can.rx_error_frames);
	gyr_json_u64(&j, "queue_dropped", G.can.rx_dropped);
	gyr_json_u64(&j, "netdown", G.rx_netdown);
	gyr_json_u64(&j, "other_errors", G.rx_other_err);
	gyr_json_u64(&j, "busoff", G.can.rx_busoff);
	gyr_json_u64(&j, "malformed", G.can.rx_malformed);
	gyr_json_u64(&j, "superseded", n->rx_superseded);
	gyr_json_u64(&j, "stuck", n->rx_stuck);
	gyr_json_end(&j);
	gyr_json_obj(&j, "link");
	gyr_json_bool(&j, "down", G.link.down);
	gyr_json_u64(&j, "down_events", G.link.down_events);
	gyr_json_u64(&j, "recoveries", G.link.recoveries);
	gyr_json_u64(&j, "reopens", G.can.reopens);
	gyr_json_u64(&j, "reopen_failures", G.link.reopen_failures);
	gyr_json_u64(&j, "down_checks", G.link.checks_down);
	gyr_json_numf(&j, "down_s", "%.3f", (double)G.link.down_total_ns * 1e-9);
	gyr_json_end(&j);
	gyr_json_obj(&j, "reload");
	gyr_json_u64(&j, "applied", G.reloads_applied);
	gyr_json_u64(&j, "refused", G.reloads_refused);
	gyr_json_end(&j);
	gyr_json_obj(&j, "notify");
	gyr_json_u64(&j, "sent", atomic_load(&N.sent));
	gyr_json_u64(&j, "failed", atomic_load(&N.failed));
	gyr_json_i64(&j, "watchdog_ms", N.watchdog_ns / 1000000);
	gyr_json_end(&j);
	gyr_json_obj(&j, "tx");
	gyr_json_u64(&j, "frames", G.tx.frames);
	gyr_json_u64(&j, "enobufs", G.tx.enobufs);
	gyr_json_u64(&j, "netdown", G.tx.netdown);
	gyr_json_u64(&j, "other", G.tx.other);
	gyr_json_u64(&j, "saturated_signals", n->tx_saturated_signals);
	gyr_json_end(&j);
	if (G.lcm_on) {
		struct gyr_lcm_stats cs;

		gyr_lcm_pub_stats(&G.pub, GYR_LCM_CYCLE, &cs);
		gyr_json_obj(&j, "lcm");
		gyr_json_u64(&j, "decimate", G.cfg.lcm_decimate);
		gyr_json_u64(&j, "split", G.cfg.lcm_split);
		gyr_json_u64(&j, "batch", G.cfg.lcm_batch);
		gyr_json_u64(&j, "cycle_batches", cs.batches);
		for (unsigned c = 0; gyr_lcm_channel_name(c); c++) {
			struct gyr_lcm_stats st;

			gyr_lcm_pub_stats(&G.pub, c, &st);
			gyr_json_obj(&j, gyr_lcm_channel_name(c));
			gyr_json_u64(&j, "pushed", st.pushed);
			gyr_json_u64(&j, "published", st.published);
			gyr_json_u64(&j, "dropped", st.dropped);
			gyr_json_u64(&j, "rejected", st.rejected);
			gyr_json_u64(&j, "errors", st.publish_errors);
			gyr_json_end(&j);
		}
		gyr_json_end(&j);
		/* gyrod's own log ([log], gyr_flightlog.h) */
		struct gyr_flightlog_stats ls;
		gyr_lcm_pub_log_stats(&G.pub, &ls);
		gyr_json_obj(&j, "flight_log");
		gyr_json_str(&j, "dir", G.pub.flog.cfg.dir);
		gyr_json_str(&j, "state", gyr_flightlog_state_name(ls.state));
		gyr_json_u64(&j, "events", ls.events);
		gyr_json_u64(&j, "bytes", ls.bytes);
		gyr_json_u64(&j, "files", ls.files);
		gyr_json_u64(&j, "deleted", ls.deleted);
		gyr_json_u64(&j, "dropped", ls.dropped);
		gyr_json_u64(&j, "write_errors", ls.write_errors);
		gyr_json_u64(&j, "open_failures", ls.open_failures);
		gyr_json_i64(&j, "last_errno", ls.last_errno);
		gyr_json_end(&j);
	}
	gyr_json_obj(&j, "supervisor");
	gyr_json_bool(&j, "on", G.cfg.loop.supervise);
	gyr_json_u64(&j, "stride_max", G.loop.strides.max);
	gyr_json_u64(&j, "periods_skipped", n->periods_skipped);
	gyr_json_u64(&j, "trips", n->supervisor_trips);
	gyr_json_u64(&j, "safe_ticks", n->safe_ticks);
	gyr_json_bool(&j, "safe_now", G.loop.safe);
	gyr_json_u64(&j, "rx_gated", n->rx_gated);
	gyr_json_u64(&j, "rx_distrusted", n->rx_distrusted);
	gyr_json_arr(&j, "untrusted_ticks");
	for (unsigned k = 0; k < GYR_LOOP_CHANNELS; k++)
		gyr_json_u64(&j, NULL, n->untrusted_ticks[k]);
	gyr_json_end(&j);
	gyr_json_end(&j);
	gyr_json_u64(&j, "log_dropped", gyr_ring_drops(&rt_log_ring, 0));
	gyr_json_u64(&j, "sync_timeouts", G.sync_timeouts);
	gyr_json_u64(&j, "last_tick", G.out.tick);
	gyr_json_arr(&j, "channels");
	for (unsigned k = 0; k < GYR_LOOP_CHANNELS; k++) {
		gyr_json_obj(&j, NULL);
		gyr_json_numf(&j, "peak_gamma", "%.9g", G.peak_gamma[k]);
		gyr_json_numf(&j, "peak_current", "%.9g", G.peak_current[k]);
		gyr_json_u64(&j, "stale_ticks", n->stale_ticks[k]);
		gyr_json_u64(&j, "dead_ticks", n->dead_ticks[k]);
		gyr_json_u64(&j, "saturated_ticks", n->saturated_ticks[k]);
		gyr_json_u64(&j, "observer_restarts", n->observer_restarts[k]);
		gyr_json_u64(&j, "observer_divergences", n->observer_divergences[k]);
		gyr_json_numf(&j, "x3_est", "%.17g", G.out.obs[k].x[2]);
		gyr_json_end(&j);
	}
	gyr_json_end(&j);
	gyr_json_end(&j);
	return gyr_json_finish(&j);
}

int main(int argc, char **argv)
{
	static struct gyr_config helper_cfg; /* the helper thread's copy */
	struct gyr_discrete d[GYR_LOOP_CHANNELS];
	struct sigaction sa;
	sigset_t block, stops;
	uint32_t ids[8];
	unsigned n_ids = 0;
	char why[600];
	int rc;

	gyr_journal_init(); /* "<N>" priorities: to the journal, else dropped */
	if (parse_args(argc, argv, &G.opt))
		return 2;
	if (G.opt.check) {
		struct gyr_config_warnings warn;

		if (load_config(G.opt.check, &G.opt, &G.cfg, d, &warn, why, sizeof why)) {
			fprintf(stderr, "%s\n", why);
			return 1;
		}
		if (print_check(stdout, G.opt.check, &G.cfg, d, &warn) != 0)
			return 1;
		print_bus_line(&G.cfg);
		return 0;
	}
	if (load_config(G.opt.config, &G.opt, &G.cfg, d, NULL, why, sizeof why)) {
		fprintf(stderr, GYR_LOG_ERR "gyrod: %s\n", why);
		return 1;
	}
	if (!G.opt.replay)
		print_bus_line(&G.cfg);
	gyr_hist_reset(&G.lateness);
	gyr_hist_reset(&G.exec);
	if (G.opt.replay) {
		const char *inputs[] = { G.opt.replay, G.opt.config };
		struct gyr_replay_report rep;

		if (G.opt.replay_out && !strcmp(G.opt.replay_out, "-")) {
			fprintf(stderr, "gyrod: --replay-out -: stdout carries the report; "
					"give a file\n");
			return 1;
		}
		if (G.opt.replay_out && gyr_output_check(G.opt.replay_out, inputs, 2,
							 G.opt.force, why, sizeof why)) {
			fprintf(stderr, "gyrod: --replay-out %s\n", why);
			return 1;
		}
		if (replay_config_from_log(d, why, sizeof why) != 0) {
			fprintf(stderr, "gyrod: replay: %s\n", why);
			return 1;
		}
		if (gyr_replay_run(G.opt.replay, G.opt.replay_out, &G.cfg.loop, &rep, why,
				   sizeof why)) {
			fprintf(stderr, "gyrod: replay: %s\n", why);
			return 1;
		}
		if (gyr_replay_print(stdout, &rep) != 0)
			return 1;
		if (rep.raw_only) {
			fprintf(stderr, "gyrod: replay: %s has no %s: replayed from %s, which may "
					"be a decimated copy and holds no rates: the comparison is "
					"partial (exit 3)\n",
				G.opt.replay, GYR_LCM_CH_CYCLE, GYR_LCM_CH_RAW);
			return 3;
		}
		return 0;
	}
	if (gyr_loop_init(&G.loop, &G.cfg.loop, why, sizeof why) != GYR_OK) {
		fprintf(stderr, GYR_LOG_ERR "gyrod: design rejected: %s\n", why);
		return 1;
	}
	for (unsigned j = 0; j < GYR_LOOP_CHANNELS; j++)
		ids[n_ids++] = G.cfg.loop.ids.sensor[j];
	ids[n_ids++] = G.cfg.loop.ids.sensor_fd;
	ids[n_ids++] = G.cfg.loop.ids.sync;
	if (gyr_socketcan_open(&G.can, G.cfg.iface, ids, n_ids, G.cfg.loop.fd, why,
			       sizeof why) != 0) {
		fprintf(stderr, GYR_LOG_ERR "gyrod: %s\n", why);
		return 1;
	}
	notify_open();
	/* Threads start with SIGHUP, SIGTERM and SIGINT blocked: SIGHUP is
	 * taken by the helper (sigtimedwait), the stops by the cycle's thread,
	 * whose sleep they interrupt. */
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
	/* The publisher's and the helper's threads start before the real-time
	 * options, so that they keep normal priority and no CPU pinning. */
	if (G.cfg.lcm_url[0]) {
		struct gyr_flightlog_config lc;
		if (gyr_flightlog_config_from(&lc, G.cfg.log_dir, G.cfg.log_max_size_mb,
					      G.cfg.log_max_age_s, G.cfg.log_keep,
					      getenv("STATE_DIRECTORY")) != 0) {
			fprintf(stderr, GYR_LOG_ERR "gyrod: [log] dir '%s': too long\n", G.cfg.log_dir);
			return 1;
		}
		rc = gyr_lcm_pub_start_log(&G.pub, G.cfg.lcm_url, G.cfg.lcm_slots, G.cfg.lcm_batch,
					   &lc);
		if (rc != 0) {
			fprintf(stderr, GYR_LOG_ERR "gyrod: LCM %s: %s\n", G.cfg.lcm_url, strerror(-rc));
			return 1;
		}
		G.lcm_on = true;
		if (lc.dir[0])
			fprintf(stderr, "gyrod: logging to %s/gyrod-NNNNNN.lcm (%g MB, %g s a file, "
					"keeping %u)\n",
				lc.dir, G.cfg.log_max_size_mb, G.cfg.log_max_age_s, G.cfg.log_keep);
		publish_config(&G.cfg, d, 0);
		/* STATUS tells a change of the log's state, not its start */
		G.log_state_told = atomic_load(&G.pub.flog.state);
	} else if (strcmp(G.cfg.log_dir, "auto") && G.cfg.log_dir[0]) {
		fprintf(stderr, GYR_LOG_WARN "gyrod: [log] dir needs [lcm] url (memq:// logs without a "
				"network); not logging\n");
	}
	helper_cfg = G.cfg;
	gyr_ring_init(&rt_log_ring, rt_log_storage, RT_LOG_SLOTS, RT_LOG_BYTES);
	rc = pthread_create(&G.helper, NULL, helper_main, &helper_cfg);
	if (rc != 0)
		fprintf(stderr, GYR_LOG_WARN "gyrod: reload thread: %s; SIGHUP will be ignored\n", strerror(rc));
	G.helper_on = rc == 0;
	sigemptyset(&stops);
	sigaddset(&stops, SIGINT);
	sigaddset(&stops, SIGTERM);
	pthread_sigmask(SIG_UNBLOCK, &stops, NULL);
	apply_rt_options(&G.cfg);

	fprintf(stderr, "gyrod %s: %s mode at %g Hz on %s%s, config %s\n", GYROD_VERSION,
		G.cfg.mode == GYR_CONFIG_MODE_TIMER ? "timer" : "sync", G.cfg.loop.rate_hz,
		G.cfg.iface, G.cfg.loop.fd ? " (CAN FD)" : "",
		G.opt.config ? G.opt.config : "built-in defaults");
	snprintf(why, sizeof why, "READY=1\nSTATUS=running: %s mode at %g Hz on %s\nMAINPID=%ld",
		 G.cfg.mode == GYR_CONFIG_MODE_TIMER ? "timer" : "sync", G.cfg.loop.rate_hz,
		 G.cfg.iface, (long)getpid());
	notify(why);
	/* the periodic STATUS from 10 s on: until then systemctl status shows
	 * the mode and rate just announced */
	G.status_next_ns = gyr_clock_mono_ns() + 10000000000LL;
	run();
	notify("STOPPING=1\nSTATUS=stopping: zero currents sent");
	stop_outputs();
	if (G.helper_on) {
		atomic_store(&G.helper_stop, true);
		pthread_join(G.helper, NULL);
		rt_log_flush();
	}
	if (G.lcm_on)
		gyr_lcm_pub_stop(&G.pub);
	if (G.opt.summary) {
		FILE *f = fopen(G.opt.summary, "w");
		if (!f) {
			fprintf(stderr, "gyrod: %s: %s\n", G.opt.summary, strerror(errno));
		} else if ((write_summary(f) != 0) | (fclose(f) != 0)) {
			fprintf(stderr, "gyrod: %s: write failed\n", G.opt.summary);
		}
	}
	write_summary(stdout);
	gyr_socketcan_close(&G.can);
	if (N.fd >= 0)
		close(N.fd);
	return 0;
}
