/*
 * gyrosim.c - the plant simulator: the sensor block (three gyromotors and
 * three rate gyros, include/gyr_plant.h) on a SocketCAN interface, closing
 * the loop with gyrod.  See docs/gyrosim.md.
 *
 * Every tick the plant is measured at t_k and the SENSOR frames are sent;
 * the stator and correction currents from gyrod's COMMAND frames are held
 * over [t_k, t_k+1) while the plant is integrated one period.
 *
 *   lockstep  (default) SENSOR + SYNC, then wait for this tick's commands;
 *             deterministic, as fast as both processes allow.
 *   realtime  a fixed-rate loop of its own (absolute sleeps), newest command
 *             per channel, no SYNC.
 *
 * Everything is set up before the first tick; the tick loop does not
 * allocate (the state lives in static storage, the truth CSV has a static
 * stdio buffer).
 */
#include <errno.h>
#include <inttypes.h>
#include <math.h>
#include <signal.h>
#include <stdarg.h>
#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "gyr_can.h"
#include "gyr_clock.h"
#include "gyr_counters.h"
#include "gyr_eval.h"
#include "gyr_json.h"
#include "gyr_opt.h"
#include "gyr_lcm.h"
#include "gyr_plant.h"
#include "gyr_sched.h"
#include "gyr_socketcan.h"
#include "sim_fault.h"

#define NCH 3u

/* Exit codes. */
#define EXIT_OK     0
#define EXIT_FAIL   1 /* start-up or run-time failure */
#define EXIT_USAGE  2

/* Start-up handshake: tick 0 is repeated at this interval. */
#define HANDSHAKE_PERIOD_NS 100000000LL
/* ENOBUFS on SYNC (lockstep): attempts and the pause between them. */
#define SYNC_ATTEMPTS 5
#define SYNC_RETRY_NS 200000LL
/* A receive error (e.g. ENETDOWN) while waiting: pause before polling again. */
#define RX_ERROR_PAUSE_NS 1000000LL
/* At most this many frames per drain call (a flood cannot starve a tick). */
#define DRAIN_MAX 256
/* Recommended largest RK4 substep (rebalance loop poles at ~1257 rad/s). */
#define SUBSTEP_MAX_S 2e-4


#define TRUTH_BUF_BYTES (1u << 20)
/* Truth rows kept in memory (~0.6 kB each); a longer run streams them. */
#define TRUTH_ROWS_MAX 200000u

/* ------------------------------------------------------------------ */
/* options                                                             */

enum sim_mode { MODE_LOCKSTEP, MODE_REALTIME };

enum scenario {
	SC_PAPER,
	SC_REST,
	SC_MANOEUVRE,
	SC_VIBRATION,
	SC_COMBINED,
	SC_SCALE,       /* all are defined in the core: gyr_eval_scenario_setup */
	SC_STEPS,
	SC_SINE1,
	SC_SINE2,
	SC_SINE5,
	SC_SINE10,
	SC_SINE20,
	SC_COUNT
};

static const char *const scenario_names[SC_COUNT] = {
	"paper", "rest", "manoeuvre", "vibration", "combined", "scale", "steps",
	"sine1", "sine2", "sine5", "sine10", "sine20"
};

struct options {
	const char *iface;
	unsigned mode;             /* enum sim_mode */
	double rate_hz;
	double duration_s;
	unsigned scenario;         /* enum scenario */
	unsigned substeps;
	bool fd;
	bool noise;
	uint64_t seed;
	const char *truth_path;
	const char *summary_path;
	double sync_timeout_s;
	unsigned start_timeout_s;
	const char *lcm_url;       /* NULL: do not publish the truth */
	unsigned lcm_decimate;     /* publish every N ticks */
	const char *fault_spec[SIM_FAULT_MAX]; /* --fault, parsed in setup() */
	unsigned n_faults;
	double plant[4][3];        /* --plant-J/-n/-m/-chi per channel */
	bool plant_set[4];         /* that option given (else the scenario's) */
};

/* ------------------------------------------------------------------ */
/* simulator state (static: nothing is allocated)                      */

/* Everything known about one tick: what publish_truth() hands on. */
struct tick_truth {
	uint64_t tick;
	struct gyr_plant_truth truth;   /* true state at t_k */
	struct gyr_plant_input in;      /* currents applied over [t_k, t_k+1) */
	double gamma_wire[NCH];         /* gamma sent in SENSOR_j, as decoded, rad */
	double tr_wire[NCH];            /* tr_current sent in SENSOR_j, as decoded, A */
	unsigned fresh;                 /* channels with a new command this tick */
	bool sent;                      /* SENSOR frames went out this tick (false:
	                                   a realtime catch-up tick after a stall) */
};

struct counters {
	struct gyr_can_rx_counts dec; /* data frames received, by their decode */
	uint64_t cmd_frames;       /* COMMAND / COMMAND_FD frames accepted */
	uint64_t corr_frames;      /* CORRECTION frames accepted */
	uint64_t cmd_late;         /* lockstep: command frames left over from an
	                              earlier tick, discarded before a SYNC */
	uint64_t cmd_repeat;       /* counter equal to the last accepted one */
	uint64_t cmd_not_valid;    /* accepted commands without the VALID flag */
	uint64_t rx_wrong_kind;    /* decodable, but not a command we expect */
	uint64_t rx_other_errors;  /* recv/poll failures other than ENETDOWN (gyrod's rx_other_errors) */
	uint64_t rx_netdown;      /* receive calls that found the link down */
	struct gyr_socketcan_tx_stats tx; /* sends: the same classes as gyrod's */
	uint64_t tx_encode_errors; /* SYNC frames that could not be encoded */
	uint64_t tx_saturated;     /* signals clamped by the encoder */
	uint64_t sync_retries;
	uint64_t cmd_sets;         /* lockstep: complete command sets */
	uint64_t cmd_timeouts;     /* lockstep: ticks whose set did not complete */
	uint64_t cmd_partial;      /* lockstep: of those, with some channels */
	uint64_t handshake_syncs;  /* lockstep: tick-0 SYNCs sent */
	uint64_t ticks_no_cmd;     /* realtime: I/O ticks without any new command */
	uint64_t catchup_ticks;    /* realtime: ticks integrated without I/O */
	uint64_t stalls;           /* realtime: wake-ups after which ticks were caught up */
	uint64_t longest_stall;    /* realtime: the most ticks caught up at once */
};

struct sim {
	struct options opt;
	struct gyr_plant_params par;
	struct gyr_profile prof;
	const struct gyr_profile *prof_ptr; /* NULL: body at rest */
	struct gyr_plant_meas_cfg meas_cfg;
	const struct gyr_plant_meas_cfg *meas_ptr; /* NULL: ideal */
	struct gyr_plant_rng rng;
	struct gyr_plant_state st;
	struct gyr_plant_input in;      /* held commands */
	struct gyr_can_ids ids;
	struct gyr_socketcan can;
	bool can_open;

	double h;                       /* period, s */
	uint64_t n_ticks;
	uint64_t ticks;                 /* ticks completed (integrated) */

	/* this tick's frames: as measured, and as sent (after the faults) */
	struct gyr_can_frame enc[NCH];
	unsigned n_enc;
	struct gyr_can_frame tx[SIM_FAULT_TX_MAX];
	unsigned n_tx;
	struct sim_faults faults;
	struct tick_truth row;

	/* commands received since the last SYNC (lockstep) / tick (realtime) */
	struct gyr_can_command rx_cmd[NCH];
	bool got[NCH];
	double rx_icorr[NCH];           /* classic: the last CORRECTION, held */
	bool got_icorr;
	bool accept_cmds;               /* false: drain before a SYNC (late) */
	bool have_last[NCH];
	uint8_t last_counter[NCH];

	struct counters n;
	double peak_gamma[NCH], peak_I[NCH];

	struct gyr_sched sched;
	struct gyr_hist late_hist;      /* realtime: wake-up lateness */
	struct gyr_hist rtt_hist;       /* lockstep: SYNC -> complete set */

	FILE *truth_f;
	struct tick_truth *rows;   /* truth kept in memory, written after the run */
	uint64_t n_rows, cap_rows;
	struct gyr_lcm_pub pub;
	bool lcm_on;
	gyrod_truth_t lcm_truth;
	FILE *summary_f;
	int64_t t_start_ns, t_end_ns;
	const char *status;
};

static struct sim g_sim;
static char g_truth_buf[TRUTH_BUF_BYTES];
static volatile sig_atomic_t g_stop;

/* ------------------------------------------------------------------ */
/* small helpers                                                       */

static void on_signal(int sig)
{
	g_stop = sig;
}

static int install_signals(void)
{
	struct sigaction sa;

	memset(&sa, 0, sizeof sa);
	sa.sa_handler = on_signal;
	sigemptyset(&sa.sa_mask);
	sa.sa_flags = 0; /* no SA_RESTART: sleeps and polls return EINTR */
	if (sigaction(SIGINT, &sa, NULL) < 0 || sigaction(SIGTERM, &sa, NULL) < 0)
		return -errno;
	return 0;
}

/* "gyrosim: MESSAGE", then tail, then exit with status. */
__attribute__((noreturn)) static void vexit(int status, const char *tail, const char *fmt,
					    va_list ap)
{
	fputs("gyrosim: ", stderr);
	vfprintf(stderr, fmt, ap);
	fputs(tail, stderr);
	exit(status);
}

static void die(const char *fmt, ...)
{
	va_list ap;

	va_start(ap, fmt);
	vexit(EXIT_FAIL, "\n", fmt, ap);
}

static void usage_error(const char *fmt, ...)
{
	va_list ap;

	va_start(ap, fmt);
	vexit(EXIT_USAGE, "\nTry 'gyrosim --help'.\n", fmt, ap);
}

static int64_t ns_from_s(double s)
{
	return (int64_t)llround(s * 1e9);
}

static double us_from_ns(int64_t ns)
{
	return (double)ns * 1e-3;
}

/* ------------------------------------------------------------------ */
/* command line                                                        */

/* The options, one row each (gyr_opt.h): the parser and --help both come
 * from this table.  Each row names the member of struct options it sets. */
static int opt_fault(void *dst, const struct gyr_opt *row, const char *v, char *why, size_t n)
{
	struct options *o = dst;

	(void)row;
	if (o->n_faults >= SIM_FAULT_MAX) {
		snprintf(why, n, "at most %u faults", SIM_FAULT_MAX);
		return -1;
	}
	o->fault_spec[o->n_faults++] = v;
	return 0;
}

static int opt_iface(void *dst, const struct gyr_opt *row, const char *v, char *why, size_t n)
{
	if (v[0] == '\0' || strlen(v) >= 16) {
		snprintf(why, n, "need an interface name of 1..15 characters");
		return -1;
	}
	((struct options *)dst)->iface = v;
	(void)row;
	return 0;
}

/* --sync-timeout-ms N, the old spelling of --sync-timeout S. */
static int opt_sync_ms(void *dst, const struct gyr_opt *row, const char *v, char *why, size_t n)
{
	uint64_t ms;

	(void)row;
	if (gyr_opt_integer(v, 1, 60000, &ms, why, n))
		return -1;
	((struct options *)dst)->sync_timeout_s = (double)ms * 1e-3;
	return 0;
}

/* --plant-J/-n/-m/-chi X or X0,X1,X2: plant[row->data][channel]. */
static int opt_plant(void *dst, const struct gyr_opt *row, const char *v, char *why, size_t n)
{
	struct options *o = dst;
	unsigned q = (unsigned)(row->data[0] - '0'), k = 0;
	char buf[128], *p = buf;

	if (strlen(v) >= sizeof buf) {
		snprintf(why, n, "value too long");
		return -1;
	}
	strcpy(buf, v);
	while (p) {
		char *next = strchr(p, ',');

		if (next)
			*next++ = '\0';
		if (k == NCH) {
			snprintf(why, n, "one value or three (X or X0,X1,X2)");
			return -1;
		}
		if (gyr_opt_number(p, -1e6, 1e6, &o->plant[q][k++], why, n))
			return -1;
		p = next;
	}
	if (k == 2) {
		snprintf(why, n, "one value or three (X or X0,X1,X2)");
		return -1;
	}
	for (; k < NCH; k++)
		o->plant[q][k] = o->plant[q][0];
	o->plant_set[q] = true;
	return 0;
}

/* gyrod's names (sync | timer), and the old ones beside them. */
static const char *const mode_names[] = { "sync", "timer", "lockstep", "realtime" };
static const unsigned mode_values[] = { MODE_LOCKSTEP, MODE_REALTIME, MODE_LOCKSTEP,
					MODE_REALTIME };

#define OFF(m) offsetof(struct options, m)
static const struct gyr_opt opt_defs[] = {
	{ "iface", "NAME", "CAN interface (vcan0)", GYR_OPT_CALL, .fn = opt_iface },
	{ "mode", "MODE",
	  "sync: per tick SENSOR frames + SYNC, then wait for\n"
	  "the COMMAND frames (gyrod --mode sync; the default);\n"
	  "timer: own fixed-rate loop, newest COMMAND per\n"
	  "channel, no SYNC (gyrod --mode timer);\n"
	  "lockstep and realtime are the old names",
	  GYR_OPT_CHOICE, .off = OFF(mode), .names = mode_names, .values = mode_values, .n_names = 4 },
	{ "rate", "HZ", "tick rate (1000)", GYR_OPT_DOUBLE, .off = OFF(rate_hz), .lo = 1.0, .hi = 1e5 },
	{ "duration", "S", "simulated time (10)", GYR_OPT_DOUBLE, .off = OFF(duration_s), .lo = 1e-6,
	  .hi = 1e7 },
	{ "scenario", "NAME",
	  "paper | rest | manoeuvre | vibration | combined | scale\n"
	  "| steps | sine1 | sine2 | sine5 | sine10 | sine20 (paper)",
	  GYR_OPT_CHOICE, .off = OFF(scenario), .names = scenario_names, .n_names = SC_COUNT },
	{ "substeps", "N", "RK4 substeps per tick (10)", GYR_OPT_UNSIGNED, .off = OFF(substeps), .lo = 1,
	  .hi = GYR_PLANT_MAX_SUBSTEPS },
	{ "fd", NULL, "sensor data in one SENSOR_FD frame; expect COMMAND_FD", GYR_OPT_FLAG,
	  .off = OFF(fd) },
	{ "noise", NULL, "measurement noise and quantisation (seeded)", GYR_OPT_FLAG,
	  .off = OFF(noise) },
	{ "seed", "N", "noise and fault seed (1)", GYR_OPT_U64, .off = OFF(seed), .hi = 2e19 },
	{ "truth", "FILE", "CSV of the true state, one row per tick", GYR_OPT_STRING,
	  .off = OFF(truth_path) },
	{ "summary", "FILE", "JSON summary at exit", GYR_OPT_STRING, .off = OFF(summary_path) },
	{ "sync-timeout", "S", "sync mode: wait S s for a tick's commands (0.1)",
	  GYR_OPT_DOUBLE, .off = OFF(sync_timeout_s), .lo = 1e-3, .hi = 60.0 },
	{ "sync-timeout-ms", "N", NULL, GYR_OPT_CALL, .fn = opt_sync_ms, .hidden = true },
	{ "start-timeout", "S", "sync mode: wait S s for gyrod at start-up (10)",
	  GYR_OPT_UNSIGNED, .off = OFF(start_timeout_s), .hi = 86400 },
	{ "start-timeout-s", "S", NULL, GYR_OPT_UNSIGNED, .off = OFF(start_timeout_s), .hi = 86400,
	  .hidden = true },
	{ "lcm-url", "URL",
	  "publish the truth on GYROSIM_TRUTH (off by default;\ne.g. " GYR_LCM_URL_DEFAULT ")",
	  GYR_OPT_STRING, .off = OFF(lcm_url) },
	{ "no-lcm", NULL, "do not publish (the default)", GYR_OPT_CLEAR, .off = OFF(lcm_url) },
	{ "lcm-decimate", "N", "publish the truth every N ticks (1)", GYR_OPT_UNSIGNED,
	  .off = OFF(lcm_decimate), .lo = 1, .hi = 1000000, .needs = "lcm-url" },
	{ "fault", "SPEC",
	  "inject a fault into the sensor frames (repeatable):\n"
	  "KIND:CHANNEL:START:DURATION[:PARAM], times in s;\n"
	  "drop[:K/N|:P%] stall corrupt[:len|value|fd]\n"
	  "stuck[:value|frame] burst[:N] (docs/gyrosim.md)",
	  GYR_OPT_CALL, .fn = opt_fault, .excludes = "fd" },
	{ "plant-J", "X[,X1,X2]", "true motor inertia J, all channels or each\n"
	  "(the scenario's: 0.03; the model is gyrod's)", GYR_OPT_CALL, .fn = opt_plant,
	  .data = "0" },
	{ "plant-n", "X[,X1,X2]", "true motor damping n (0.2)", GYR_OPT_CALL, .fn = opt_plant,
	  .data = "1" },
	{ "plant-m", "X[,X1,X2]", "true motor stiffness m (12)", GYR_OPT_CALL, .fn = opt_plant,
	  .data = "2" },
	{ "plant-chi", "X[,X1,X2]", "true motor current gain chi (1)", GYR_OPT_CALL,
	  .fn = opt_plant, .data = "3" },
};
#undef OFF

static const struct gyr_opt_cmd opt_cmd = {
	"gyrosim", "[OPTIONS]",
	"Plant simulator for gyrod: three gyromotors + three rate gyros on SocketCAN.",
	"Exit status 0 also after SIGINT/SIGTERM.",
	opt_defs, GYR_OPT_N(opt_defs), 0, 0,
};

/* GYR_OPT_GO, GYR_OPT_DONE or GYR_OPT_USAGE (gyr_opt.h). */
static int parse_options(int argc, char **argv, struct options *o)
{
	static const struct options defaults = {
		.iface = "vcan0",
		.mode = MODE_LOCKSTEP,
		.rate_hz = 1000.0,
		.duration_s = 10.0,
		.scenario = SC_PAPER,
		.substeps = 10,
		.seed = 1,
		.sync_timeout_s = 0.1,
		.start_timeout_s = 10,
		.lcm_decimate = 1,
	};
	int rc;

	*o = defaults;
	rc = gyr_opt_parse(&opt_cmd, argc, argv, o, NULL);
	if (rc != GYR_OPT_GO)
		return rc;
	if (o->mode == MODE_REALTIME &&
	    (gyr_opt_given(&opt_cmd, "sync-timeout") || gyr_opt_given(&opt_cmd, "sync-timeout-ms") ||
	     gyr_opt_given(&opt_cmd, "start-timeout") || gyr_opt_given(&opt_cmd, "start-timeout-s")))
		return gyr_opt_usage(&opt_cmd, "--sync-timeout and --start-timeout are for "
				     "--mode sync");
	return GYR_OPT_GO;
}

/* ------------------------------------------------------------------ */
/* scenarios (pure: parameters and profile only)                       */

/* Every scenario is the core's (gyr_eval_scenario_setup), the definition
 * gyroctl evaluate runs too; the body moves when the profile holds anything
 * (paper and rest: NULL, the body at rest). */
static int scenario_setup(enum scenario sc, double rate_hz, struct gyr_plant_params *p,
			  struct gyr_profile *prof, bool *has_profile, char *why, size_t why_len)
{
	if ((unsigned)sc >= SC_COUNT ||
	    gyr_eval_scenario_setup(scenario_names[sc], rate_hz, p, prof) != GYR_EVAL_OK) {
		snprintf(why, why_len, "scenario rejected");
		return GYR_PLANT_EINVAL;
	}
	*has_profile = prof->n_ramps || prof->n_sines || fabs(prof->w0[0]) > 0.0 ||
		       fabs(prof->w0[1]) > 0.0 || fabs(prof->w0[2]) > 0.0;
	return GYR_PLANT_OK;
}

/* ------------------------------------------------------------------ */
/* CAN I/O                                                             */

static int send_frame(struct sim *s, const struct gyr_can_frame *f)
{
	int rc = gyr_socketcan_send(&s->can, f);

	gyr_socketcan_tx_count(&s->n.tx, rc, false);
	return rc;
}

/* The tick's sensor frames in one system call (sendmmsg). */
static void send_sensors(struct sim *s)
{
	gyr_socketcan_send_counted(&s->can, s->tx, s->n_tx, &s->n.tx, false);
}

/* SYNC with counter k mod 256; a full transmit queue is retried a few times
 * (the SYNC is what makes gyrod run its cycle). */
static void send_sync(struct sim *s, uint64_t k)
{
	struct gyr_can_frame f;

	if (gyr_can_encode_sync(&s->ids, (uint8_t)(k & 0xFFu), &f) < 0) {
		s->n.tx_encode_errors++;
		return;
	}
	for (int attempt = 0; attempt < SYNC_ATTEMPTS; attempt++) {
		int rc = send_frame(s, &f);

		if (rc != -ENOBUFS && rc != -EAGAIN)
			return;
		if (attempt + 1 < SYNC_ATTEMPTS) {
			s->n.sync_retries++;
			(void)gyr_clock_sleep_until(gyr_clock_mono_ns() + SYNC_RETRY_NS);
		}
	}
}

static void take_command(struct sim *s, unsigned j, const struct gyr_can_command *c)
{
	if (s->have_last[j] && c->counter == s->last_counter[j]) {
		s->n.cmd_repeat++;
		return;
	}
	s->have_last[j] = true;
	s->last_counter[j] = c->counter;
	if (!(c->flags & GYR_CAN_CMD_VALID))
		s->n.cmd_not_valid++;
	s->rx_cmd[j] = *c;
	s->got[j] = true;
}

/* Any frame: decode, count, keep commands.  Never trusts the payload beyond
 * what the codec validated (all decoded values are finite and in range). */
static void handle_frame(struct sim *s, const struct gyr_can_frame *f)
{
	struct gyr_can_msg m;
	int rc = gyr_can_decode_counted(&s->ids, f, &m, &s->n.dec);

	if (rc != 0)
		return;
	switch (m.kind) {
	case GYR_CAN_COMMAND:
	case GYR_CAN_COMMAND_FD:
		/* classic: COMMAND; FD: COMMAND_FD; the three channels in one */
		if (s->opt.fd != (m.kind == GYR_CAN_COMMAND_FD)) {
			s->n.rx_wrong_kind++;
			return;
		}
		if (!s->accept_cmds) {
			s->n.cmd_late++;
			return;
		}
		s->n.cmd_frames++;
		for (unsigned j = 0; j < NCH; j++)
			take_command(s, j, &m.u.commands[j]);
		break;
	case GYR_CAN_CORRECTION:
		if (s->opt.fd) {
			s->n.rx_wrong_kind++;
			return;
		}
		if (!s->accept_cmds) {
			s->n.cmd_late++;
			return;
		}
		s->n.corr_frames++;
		for (unsigned j = 0; j < NCH; j++)
			s->rx_icorr[j] = m.u.correction.v[j];
		s->got_icorr = true;
		break;
	case GYR_CAN_UNKNOWN:
	case GYR_CAN_SYNC:
	case GYR_CAN_SENSOR:
	case GYR_CAN_SENSOR_FD:
	case GYR_CAN_RATE:
	case GYR_CAN_ACCEL:
	case GYR_CAN_STATUS:
		s->n.rx_wrong_kind++;
		break;
	}
}

/* Read what is queued (at most DRAIN_MAX frames).  Returns 0, or the
 * negative errno of a receive failure (counted). */
static int drain(struct sim *s)
{
	struct gyr_can_frame f[16];

	for (int i = 0; i < DRAIN_MAX; i += 16) {
		int n = gyr_socketcan_recv_many(&s->can, f, 16);

		if (n == 0)
			return 0;
		if (n < 0) {
			if (n == -ENETDOWN)
				s->n.rx_netdown++;
			else
				s->n.rx_other_errors++;
			return n;
		}
		for (int q = 0; q < n; q++)
			handle_frame(s, &f[q]);
	}
	return 0;
}

static bool commands_complete(const struct sim *s)
{
	return s->got[0] && s->got[1] && s->got[2];
}

static unsigned commands_got(const struct sim *s)
{
	return (unsigned)s->got[0] + (unsigned)s->got[1] + (unsigned)s->got[2];
}

/* Wait until all three channels have a command or deadline_ns passes.
 * 1 complete, 0 timed out, -1 stop requested. */
static int wait_commands(struct sim *s, int64_t deadline_ns)
{
	for (;;) {
		int64_t now;
		int rc = drain(s);

		if (commands_complete(s))
			return 1;
		if (g_stop)
			return -1;
		now = gyr_clock_mono_ns();
		if (now >= deadline_ns)
			return 0;
		if (rc < 0) {
			/* The socket reports an error (interface down...): do not
			 * spin on it, look again a little later. */
			int64_t t = now + RX_ERROR_PAUSE_NS;

			(void)gyr_clock_sleep_until(t < deadline_ns ? t : deadline_ns);
			continue;
		}
		rc = gyr_socketcan_wait(&s->can, deadline_ns - now);
		if (rc < 0 && rc != -EINTR) {
			s->n.rx_other_errors++;
			int64_t t = gyr_clock_mono_ns() + RX_ERROR_PAUSE_NS;

			(void)gyr_clock_sleep_until(t < deadline_ns ? t : deadline_ns);
		}
	}
}

/* The received commands become the held inputs; missing channels keep
 * their previous values.  Returns the number of channels updated. */
static unsigned apply_commands(struct sim *s)
{
	unsigned fresh = 0;

	for (unsigned j = 0; j < NCH; j++) {
		if (!s->got[j])
			continue;
		s->in.I_ctl[j] = s->rx_cmd[j].stator_current_A;
		if (s->opt.fd)
			s->in.i_corr[j] = s->rx_cmd[j].correction_current_A;
		s->got[j] = false;
		fresh++;
	}
	/* classic: the correction comes in CORRECTION, at its own rate, held */
	if (s->got_icorr && !s->opt.fd)
		for (unsigned j = 0; j < NCH; j++)
			s->in.i_corr[j] = s->rx_icorr[j];
	s->got_icorr = false;
	return fresh;
}

/* ------------------------------------------------------------------ */
/* the tick                                                            */

/* Measure the plant at t_k, encode the SENSOR frames (counter k mod 256)
 * and take the truth at t_k.  No I/O. */
static int prepare_tick(struct sim *s, uint64_t k)
{
	struct gyr_can_sensor sen[NCH];
	struct gyr_plant_meas meas;
	uint8_t ctr = (uint8_t)(k & 0xFFu);
	int rc;

	s->st.t = (double)k / s->opt.rate_hz; /* no drift from summing h */
	rc = gyr_plant_measure(&s->par, &s->st, s->meas_ptr, &s->rng, &meas);
	if (rc == GYR_PLANT_OK)
		rc = gyr_plant_truth(&s->par, &s->st, s->prof_ptr, &s->row.truth);
	if (rc != GYR_PLANT_OK)
		return rc;
	for (unsigned j = 0; j < NCH; j++) {
		sen[j].tr_current_A = meas.i[j];
		sen[j].gamma_rad = meas.gamma[j];
		sen[j].counter = ctr;
	}
	s->n_enc = 0;
	if (s->opt.fd) {
		rc = gyr_can_encode_sensor_fd(&s->ids, sen, &s->enc[0]);
		if (rc < 0)
			return GYR_PLANT_EINVAL;
		s->n.tx_saturated += (uint64_t)rc;
		s->n_enc = 1;
	} else {
		for (unsigned j = 0; j < NCH; j++) {
			rc = gyr_can_encode_sensor(&s->ids, j, &sen[j], &s->enc[j]);
			if (rc < 0)
				return GYR_PLANT_EINVAL;
			s->n.tx_saturated += (uint64_t)rc;
		}
		s->n_enc = NCH;
	}
	for (unsigned i = 0; i < s->n_enc; i++) {
		struct gyr_can_msg m;

		if (gyr_can_decode(&s->ids, &s->enc[i], &m) != 0)
			return GYR_PLANT_EINVAL;
	}
	/* The faults (none: the frames as measured; no --fault with --fd). */
	if (s->faults.n) {
		s->n_tx = sim_faults_apply(&s->faults, k, s->enc, s->tx);
	} else {
		memcpy(s->tx, s->enc, s->n_enc * sizeof s->enc[0]);
		s->n_tx = s->n_enc;
	}
	/* What gyrod will see: the frames sent, decoded again (the newest of a
	 * channel; NaN when none of its frames decodes). */
	for (unsigned j = 0; j < NCH; j++)
		s->row.gamma_wire[j] = s->row.tr_wire[j] = NAN;
	for (unsigned i = 0; i < s->n_tx; i++) {
		struct gyr_can_msg m;

		if (gyr_can_decode(&s->ids, &s->tx[i], &m) != 0)
			continue;
		if (m.kind == GYR_CAN_SENSOR_FD) {
			for (unsigned j = 0; j < NCH; j++) {
				s->row.gamma_wire[j] = m.u.sensor_fd[j].gamma_rad;
				s->row.tr_wire[j] = m.u.sensor_fd[j].tr_current_A;
			}
		} else if (m.kind == GYR_CAN_SENSOR && m.channel < NCH) {
			s->row.gamma_wire[m.channel] = m.u.sensor.gamma_rad;
			s->row.tr_wire[m.channel] = m.u.sensor.tr_current_A;
		}
	}
	s->row.tick = k;
	return GYR_PLANT_OK;
}

static void csv_header(FILE *f)
{
	static const char *const groups[] = {
		"gamma", "gammadot", "w", "dw", "I", "icorr", "gamma_meas", "tr",
		"i_true", "M_O", "x3_", "e_sf", "e_cross", "e_out", "e_spin", "e_h"
	};

	fputs("t", f);
	for (size_t g = 0; g < sizeof groups / sizeof groups[0]; g++)
		for (unsigned j = 0; j < NCH; j++)
			fprintf(f, ",%s%u", groups[g], j);
	fputs(",fresh,sent\n", f);
}

static void csv_vec(FILE *f, const double v[NCH])
{
	for (unsigned j = 0; j < NCH; j++)
		fprintf(f, ",%.10g", v[j]);
}

static void csv_row(FILE *f, const struct tick_truth *r)
{
	const struct gyr_plant_truth *t = &r->truth;

	fprintf(f, "%.9f", t->t);
	csv_vec(f, t->gamma);
	csv_vec(f, t->gammadot);
	csv_vec(f, t->w);
	csv_vec(f, t->dw);
	csv_vec(f, r->in.I_ctl);
	csv_vec(f, r->in.i_corr);
	csv_vec(f, r->gamma_wire);
	csv_vec(f, r->tr_wire);
	csv_vec(f, t->i);
	csv_vec(f, t->M_O);
	csv_vec(f, t->x3);
	csv_vec(f, t->e_sf);
	csv_vec(f, t->e_cross);
	csv_vec(f, t->e_out);
	csv_vec(f, t->e_spin);
	csv_vec(f, t->e_h);
	fprintf(f, ",%u,%d\n", r->fresh, r->sent ? 1 : 0);
}

/* The one place every tick's truth goes through: statistics, the CSV
 * (buffered: a write(2) happens only when the 1 MiB buffer fills), and the
 * LCM truth publisher still to come. */
static void publish_truth(struct sim *s, uint64_t tick, const struct tick_truth *truth)
{
	(void)tick; /* == truth->tick; for the publishers that key on it */
	for (unsigned j = 0; j < NCH; j++) {
		double g = fabs(truth->truth.gamma[j]), c = fabs(truth->in.I_ctl[j]);

		if (g > s->peak_gamma[j] || isnan(g))
			s->peak_gamma[j] = g;
		if (c > s->peak_I[j])
			s->peak_I[j] = c;
	}
	if (s->rows && s->n_rows < s->cap_rows)
		s->rows[s->n_rows++] = *truth;
	else if (s->truth_f)
		csv_row(s->truth_f, truth);
	if (s->lcm_on && tick % s->opt.lcm_decimate == 0) {
		gyrod_truth_t *m = &s->lcm_truth;
		const struct gyr_plant_truth *t = &truth->truth;

		m->utime = gyr_lcm_utime_now();
		m->tick = (int64_t)tick;
		m->t = t->t;
		m->sensors_sent = truth->sent;
		m->catchup_ticks = (int64_t)s->n.catchup_ticks;
		for (unsigned j = 0; j < NCH; j++) {
			m->gamma[j] = t->gamma[j];
			m->gammadot[j] = t->gammadot[j];
			m->w[j] = t->w[j];
			m->dw[j] = t->dw[j];
			m->M_O[j] = t->M_O[j];
			m->x3[j] = t->x3[j];
			m->i_rebalance[j] = t->i[j];
			m->w_meas[j] = t->w_meas[j];
			m->e_sf[j] = t->e_sf[j];
			m->e_cross[j] = t->e_cross[j];
			m->e_out[j] = t->e_out[j];
			m->e_spin[j] = t->e_spin[j];
			m->e_h[j] = t->e_h[j];
		}
		gyr_lcm_pub_truth(&s->pub, m);
	}
}

/* Hand on tick k's truth with the inputs held over [t_k, t_k+1) and
 * integrate the plant one period.  0, or a GYR_PLANT_E* code. */
static int finish_tick(struct sim *s, uint64_t k, unsigned fresh, bool sent)
{
	int rc;

	s->row.in = s->in;
	s->row.fresh = fresh;
	s->row.sent = sent;
	publish_truth(s, k, &s->row);
	rc = gyr_plant_step(&s->par, &s->st, &s->in, s->prof_ptr, s->h, s->opt.substeps);
	if (rc != GYR_PLANT_OK)
		return rc;
	s->ticks = k + 1;
	return GYR_PLANT_OK;
}

static void plant_failed(struct sim *s, uint64_t k, int rc)
{
	fprintf(stderr, "gyrosim: plant %s at tick %" PRIu64 " (t = %.6f s)\n",
		rc == GYR_PLANT_EDIVERGED ? "integration diverged" : "step failed", k,
		(double)k / s->opt.rate_hz);
	s->status = rc == GYR_PLANT_EDIVERGED ? "diverged" : "plant_error";
}

/* ------------------------------------------------------------------ */
/* lockstep                                                            */

/* Repeat tick 0 (SENSOR + SYNC) every 100 ms until a complete command set
 * arrives.  Commands keep collecting across the repeats (each repeat
 * carries the same tick-0 data).  1 ok, 0 no gyrod, -1 stop. */
static int handshake(struct sim *s)
{
	int64_t t0 = gyr_clock_mono_ns();
	int64_t end = t0 + (int64_t)s->opt.start_timeout_s * 1000000000LL;

	s->accept_cmds = true;
	for (;;) {
		int64_t t_sync;
		int rc;

		send_sensors(s);
		send_sync(s, 0);
		s->n.handshake_syncs++;
		t_sync = gyr_clock_mono_ns();
		rc = wait_commands(s, t_sync + HANDSHAKE_PERIOD_NS);
		if (rc == 1) {
			gyr_hist_add(&s->rtt_hist, gyr_clock_mono_ns() - t_sync);
			return 1;
		}
		if (rc < 0)
			return -1;
		if (gyr_clock_mono_ns() >= end)
			return 0;
	}
}

static int run_lockstep(struct sim *s)
{
	uint64_t k;
	int rc;

	rc = prepare_tick(s, 0);
	if (rc != GYR_PLANT_OK) {
		plant_failed(s, 0, rc);
		return EXIT_FAIL;
	}
	rc = handshake(s);
	if (rc == 0) {
		fprintf(stderr,
			"gyrosim: no commands from gyrod on %s (%u s, %" PRIu64 " SYNCs sent)\n",
			s->opt.iface, s->opt.start_timeout_s, s->n.handshake_syncs);
		s->status = "no_commands";
		return EXIT_FAIL;
	}
	if (rc < 0) {
		s->status = "interrupted";
		return EXIT_OK;
	}
	s->n.cmd_sets++;
	rc = finish_tick(s, 0, apply_commands(s), true);
	if (rc != GYR_PLANT_OK) {
		plant_failed(s, 0, rc);
		return EXIT_FAIL;
	}
	for (k = 1; k < s->n_ticks; k++) {
		int64_t t_sync;
		unsigned fresh;

		if (g_stop) {
			s->status = "interrupted";
			break;
		}
		rc = prepare_tick(s, k);
		if (rc != GYR_PLANT_OK) {
			plant_failed(s, k, rc);
			return EXIT_FAIL;
		}
		/* Anything queued now answered an earlier SYNC: not this tick's. */
		s->accept_cmds = false;
		(void)drain(s);
		for (unsigned j = 0; j < NCH; j++)
			s->got[j] = false;
		s->accept_cmds = true;

		send_sensors(s);
		send_sync(s, k);
		t_sync = gyr_clock_mono_ns();
		rc = wait_commands(s, t_sync + ns_from_s(s->opt.sync_timeout_s));
		if (rc < 0) {
			s->status = "interrupted";
			break;
		}
		if (rc == 1) {
			s->n.cmd_sets++;
			gyr_hist_add(&s->rtt_hist, gyr_clock_mono_ns() - t_sync);
		} else {
			s->n.cmd_timeouts++;
			if (commands_got(s) > 0)
				s->n.cmd_partial++;
		}
		fresh = apply_commands(s);
		rc = finish_tick(s, k, fresh, true);
		if (rc != GYR_PLANT_OK) {
			plant_failed(s, k, rc);
			return EXIT_FAIL;
		}
	}
	return EXIT_OK;
}

/* ------------------------------------------------------------------ */
/* realtime                                                            */

/* Sleep until the schedule's next deadline.  0 woke, -1 stop, or -errno. */
static int sleep_to_deadline(struct sim *s)
{
	for (;;) {
		int rc = gyr_clock_sleep_until(s->sched.next_ns);

		if (rc == 0)
			return 0;
		if (g_stop)
			return -1;
		if (rc != -EINTR)
			return rc;
	}
}

static int run_realtime(struct sim *s)
{
	int64_t period_ns = ns_from_s(s->h);
	uint64_t k = 0;
	int rc;

	if (period_ns < 1)
		period_ns = 1;
	s->accept_cmds = true;
	rc = prepare_tick(s, 0);
	if (rc != GYR_PLANT_OK) {
		plant_failed(s, 0, rc);
		return EXIT_FAIL;
	}
	gyr_sched_start(&s->sched, period_ns, gyr_clock_mono_ns());
	while (k < s->n_ticks) {
		unsigned fresh;
		uint64_t missed;

		rc = sleep_to_deadline(s);
		if (rc == -1 || g_stop) {
			s->status = "interrupted";
			break;
		}
		if (rc < 0) {
			fprintf(stderr, "gyrosim: clock_nanosleep: %s\n", strerror(-rc));
			s->status = "clock_error";
			return EXIT_FAIL;
		}
		gyr_hist_add(&s->late_hist, gyr_sched_after_wake(&s->sched, gyr_clock_mono_ns()));

		/* The timing-critical part: commands in, sensor frames out. */
		(void)drain(s);
		fresh = apply_commands(s);
		if (fresh == 0)
			s->n.ticks_no_cmd++;
		send_sensors(s);

		/* Then the work: truth (buffered CSV), integration, next
		 * measurement, so that the next wake-up only does I/O. */
		rc = finish_tick(s, k, fresh, true);
		if (rc == GYR_PLANT_OK && ++k < s->n_ticks)
			rc = prepare_tick(s, k);
		if (rc != GYR_PLANT_OK) {
			plant_failed(s, k, rc);
			return EXIT_FAIL;
		}
		/* Deadlines already missed: integrate them without I/O so the
		 * plant stays on wall time (counted as catch-up ticks). */
		missed = gyr_sched_before_sleep(&s->sched, gyr_clock_mono_ns());
		if (missed && k < s->n_ticks) {
			s->n.stalls++;
			if (missed > s->n.longest_stall)
				s->n.longest_stall = missed;
		}
		while (missed-- > 0 && k < s->n_ticks) {
			/* flagged, not silent: truth sent = 0, counted */
			s->n.catchup_ticks++;
			rc = finish_tick(s, k, 0, false);
			if (rc == GYR_PLANT_OK && ++k < s->n_ticks)
				rc = prepare_tick(s, k);
			if (rc != GYR_PLANT_OK) {
				plant_failed(s, k, rc);
				return EXIT_FAIL;
			}
		}
	}
	return EXIT_OK;
}

/* ------------------------------------------------------------------ */
/* summary                                                             */

static void json_vec(struct gyr_json *j, const char *key, const double v[NCH])
{
	gyr_json_arr(j, key);
	for (unsigned k = 0; k < NCH; k++)
		gyr_json_num(j, NULL, v[k]);
	gyr_json_end(j);
}

static void json_hist(struct gyr_json *j, const char *key, const struct gyr_hist *h)
{
	gyr_json_obj(j, key);
	gyr_json_u64(j, "count", h->count);
	gyr_json_num(j, "p50", us_from_ns(gyr_hist_quantile_ns(h, 0.5)));
	gyr_json_num(j, "p99", us_from_ns(gyr_hist_quantile_ns(h, 0.99)));
	gyr_json_num(j, "max", us_from_ns(h->max_ns));
	gyr_json_end(j);
}

static uint64_t rx_decode_errors(const struct sim *s)
{
	return gyr_can_rx_rejected(&s->n.dec);
}

/* Every counter of gyrosim's list (GYR_SIM_COUNTERS), one line each. */
static void sim_counters(const struct sim *s, struct gyr_sim_counters *c)
{
	const struct counters *n = &s->n;

	c->rx_frames = n->dec.rx_frames;
	c->command_frames = n->cmd_frames;
	c->correction_frames = n->corr_frames;
	c->command_repeats = n->cmd_repeat;
	c->commands_not_valid = n->cmd_not_valid;
	c->rx_decode_errors = rx_decode_errors(s);
	c->rx_unknown_id = n->dec.rx_unknown_id;
	c->rx_bad_len = n->dec.rx_bad_len;
	c->rx_bad_format = n->dec.rx_bad_format;
	c->rx_bad_value = n->dec.rx_bad_value;
	c->rx_wrong_kind = n->rx_wrong_kind;
	c->rx_netdown = n->rx_netdown;
	c->rx_other_errors = n->rx_other_errors;
	c->rx_error_frames = s->can.rx_error_frames;
	c->rx_busoff = s->can.rx_busoff;
	c->rx_malformed = s->can.rx_malformed;
	c->rx_overflow = s->can.rx_dropped;
	c->tx_frames = n->tx.frames;
	c->tx_other = n->tx.other;
	c->tx_enobufs = n->tx.enobufs;
	c->tx_netdown = n->tx.netdown;
	c->tx_encode_errors = n->tx_encode_errors;
	c->tx_saturated_signals = n->tx_saturated;
	c->command_sets = n->cmd_sets;
	c->command_timeouts = n->cmd_timeouts;
	c->command_partial_timeouts = n->cmd_partial;
	c->command_late = n->cmd_late;
	c->handshake_syncs = n->handshake_syncs;
	c->sync_retries = n->sync_retries;
	c->ticks_without_new_command = n->ticks_no_cmd;
	c->overruns = s->sched.overruns;
	c->catchup_ticks = n->catchup_ticks;
	c->stalls = n->stalls;
	c->longest_stall_ticks = n->longest_stall;
}

static bool sim_row_shown(char when, bool lock)
{
	return when == GYR_SIM_WHEN_ALL || (when == GYR_SIM_WHEN_LOCK) == lock;
}

#define JSON_ROW_(when, name) \
	if (sim_row_shown(GYR_SIM_WHEN_##when, lock)) \
		gyr_json_u64(&j, #name, c.name);
#define JSON_S_(when, name) JSON_ROW_(when, name)
#define JSON_X_(when, name, unit, who, meaning) JSON_ROW_(when, name)

static int write_summary(const struct sim *s, FILE *f)
{
	struct gyr_sim_counters c;
	bool lock = s->opt.mode == MODE_LOCKSTEP;
	double final_gamma[NCH];
	struct gyr_json j;

	for (unsigned k = 0; k < NCH; k++)
		final_gamma[k] = s->st.gamma[k];
	gyr_json_begin(&j, f, true);
	j.num_fmt = "%.9g";
	gyr_json_obj(&j, NULL);
	gyr_json_str(&j, "program", "gyrosim");
	gyr_json_str(&j, "version", GYR_VERSION);
	gyr_json_str(&j, "status", s->status);
	gyr_json_str(&j, "mode", lock ? "sync" : "timer");
	gyr_json_str(&j, "scenario", scenario_names[s->opt.scenario]);
	gyr_json_str(&j, "iface", s->opt.iface);
	gyr_json_bool(&j, "fd", s->opt.fd);
	gyr_json_bool(&j, "noise", s->opt.noise);
	gyr_json_u64(&j, "seed", s->opt.seed);
	gyr_json_num(&j, "rate_hz", s->opt.rate_hz);
	gyr_json_u64(&j, "substeps", s->opt.substeps);
	gyr_json_arr(&j, "plant"); /* the true motors */
	for (unsigned k = 0; k < NCH; k++) {
		gyr_json_obj(&j, NULL);
		gyr_json_num(&j, "J", s->par.motor[k].J);
		gyr_json_num(&j, "n", s->par.motor[k].n);
		gyr_json_num(&j, "m", s->par.motor[k].m);
		gyr_json_num(&j, "chi", s->par.motor[k].chi);
		gyr_json_end(&j);
	}
	gyr_json_end(&j);
	gyr_json_u64(&j, "ticks", s->ticks);
	gyr_json_num(&j, "duration_s", (double)s->ticks * s->h);
	gyr_json_num(&j, "wall_s", (double)(s->t_end_ns - s->t_start_ns) * 1e-9);
	json_vec(&j, "peak_abs_gamma_rad", s->peak_gamma);
	json_vec(&j, "peak_abs_I_A", s->peak_I);
	json_vec(&j, "final_gamma_rad", final_gamma);
	sim_counters(s, &c);
	GYR_SIM_COUNTERS(JSON_S_, JSON_X_)
	if (lock)
		json_hist(&j, "round_trip_us", &s->rtt_hist);
	else
		json_hist(&j, "lateness_us", &s->late_hist);
	sim_faults_json(&s->faults, &j);
	gyr_json_u64(&j, "n_ticks_planned", s->n_ticks);
	gyr_json_end(&j);
	return gyr_json_finish(&j);
}

static void summary_line(const struct sim *s)
{
	const struct counters *n = &s->n;
	bool lock = s->opt.mode == MODE_LOCKSTEP;

	fprintf(stderr,
		"gyrosim: %s %s %s: %" PRIu64 " ticks, %.3f s sim, %.3f s wall; "
		"peak|gamma| %.3e %.3e %.3e rad; %" PRIu64 " cmd frames, ",
		s->status, lock ? "sync" : "timer", scenario_names[s->opt.scenario],
		s->ticks, (double)s->ticks * s->h,
		(double)(s->t_end_ns - s->t_start_ns) * 1e-9, s->peak_gamma[0], s->peak_gamma[1],
		s->peak_gamma[2], n->cmd_frames);
	if (lock)
		fprintf(stderr, "%" PRIu64 " timeouts", n->cmd_timeouts);
	else
		fprintf(stderr, "%" PRIu64 " ticks without new cmd", n->ticks_no_cmd);
	fprintf(stderr, "; rx decode errors %" PRIu64 ", tx other %" PRIu64 " netdown %" PRIu64
		" ENOBUFS %" PRIu64 " encode %" PRIu64, rx_decode_errors(s), n->tx.other,
		n->tx.netdown, n->tx.enobufs, n->tx_encode_errors);
	if (!lock)
		fprintf(stderr, "; late p50/p99/max %.0f/%.0f/%.0f us, %" PRIu64 " catch-up ticks "
			"without sensor frames (%" PRIu64 " stalls, the longest %" PRIu64 " ticks)",
			us_from_ns(gyr_hist_quantile_ns(&s->late_hist, 0.5)),
			us_from_ns(gyr_hist_quantile_ns(&s->late_hist, 0.99)),
			us_from_ns(s->late_hist.max_ns), n->catchup_ticks, n->stalls,
			n->longest_stall);
	fputc('\n', stderr);
}

/* ------------------------------------------------------------------ */
/* start-up                                                            */

static FILE *open_output(const char *path, const char *what)
{
	FILE *f = fopen(path, "w");

	if (!f)
		die("cannot open %s file %s: %s", what, path, strerror(errno));
	return f;
}

/* GYR_OPT_GO, or GYR_OPT_DONE / GYR_OPT_USAGE from the command line. */
static int setup(struct sim *s, int argc, char **argv)
{
	uint32_t filt[NCH + 1];
	char why[256];
	bool has_profile;
	double ticks;
	int rc;

	rc = parse_options(argc, argv, &s->opt);
	if (rc != GYR_OPT_GO)
		return rc;
	s->status = "ok";
	for (unsigned i = 0; i < s->opt.n_faults; i++)
		if (sim_fault_parse(&s->faults, s->opt.fault_spec[i], s->opt.rate_hz, s->opt.seed,
				    why, sizeof why) != 0)
			usage_error("--fault %s: %s", s->opt.fault_spec[i], why);
	s->h = 1.0 / s->opt.rate_hz;
	ticks = floor(s->opt.duration_s * s->opt.rate_hz + 0.5);
	if (ticks < 1.0)
		usage_error("--duration %g at --rate %g gives no tick", s->opt.duration_s,
			    s->opt.rate_hz);
	if (ticks > 1e12)
		usage_error("--duration x --rate: too many ticks (%g)", ticks);
	s->n_ticks = (uint64_t)ticks;
	if (sim_faults_check(&s->faults, s->n_ticks, why, sizeof why) != 0)
		usage_error("--fault %s", why);
	if (s->h / (double)s->opt.substeps > SUBSTEP_MAX_S)
		fprintf(stderr,
			"gyrosim: warning: substep %.3g s > %.0e s: the rebalance loop is "
			"integrated inaccurately (raise --substeps)\n",
			s->h / (double)s->opt.substeps, SUBSTEP_MAX_S);

	rc = scenario_setup(s->opt.scenario, s->opt.rate_hz, &s->par, &s->prof, &has_profile, why,
			    sizeof why);
	if (rc != GYR_PLANT_OK)
		die("scenario %s: %s", scenario_names[s->opt.scenario], why);
	for (unsigned j = 0; j < NCH; j++) {
		double *v[4] = { &s->par.motor[j].J, &s->par.motor[j].n, &s->par.motor[j].m,
				 &s->par.motor[j].chi };

		for (unsigned q = 0; q < 4; q++)
			if (s->opt.plant_set[q])
				*v[q] = s->opt.plant[q][j];
	}
	if (gyr_plant_params_validate(&s->par) != GYR_PLANT_OK)
		usage_error("--plant-*: the motor is out of range (J > 0, n >= 0, m > 0, chi != 0)");
	s->prof_ptr = has_profile ? &s->prof : NULL;
	if (gyr_plant_state_init(&s->st, 0.0) != GYR_PLANT_OK)
		die("plant state initialisation failed");
	memset(&s->in, 0, sizeof s->in);
	gyr_plant_rng_seed(&s->rng, s->opt.seed);
	gyr_eval_noise(true, &s->meas_cfg); /* --noise: quantised to the codec's LSBs */
	s->meas_ptr = s->opt.noise ? &s->meas_cfg : NULL;
	gyr_hist_reset(&s->late_hist);
	gyr_hist_reset(&s->rtt_hist);
	gyr_can_ids_default(&s->ids);

	if (s->opt.truth_path) {
		s->truth_f = open_output(s->opt.truth_path, "truth");
		if (setvbuf(s->truth_f, g_truth_buf, _IOFBF, sizeof g_truth_buf) != 0)
			die("setvbuf on %s failed", s->opt.truth_path);
		csv_header(s->truth_f);
		/* Rows are kept in memory and formatted after the run, keeping
		 * ~50 printf conversions per tick out of the loop; beyond the cap
		 * (long soaks) they are streamed through the buffer instead. */
		s->cap_rows = s->n_ticks < TRUTH_ROWS_MAX ? s->n_ticks : TRUTH_ROWS_MAX;
		s->rows = calloc((size_t)s->cap_rows, sizeof *s->rows);
		if (!s->rows)
			die("cannot allocate %" PRIu64 " truth rows", s->cap_rows);
	}
	if (s->opt.lcm_url) {
		rc = gyr_lcm_pub_start(&s->pub, s->opt.lcm_url, 8192, 0);
		if (rc != 0)
			die("LCM %s: %s", s->opt.lcm_url, strerror(-rc));
		s->lcm_on = true;
	}
	if (s->opt.summary_path)
		s->summary_f = open_output(s->opt.summary_path, "summary");

	rc = install_signals();
	if (rc < 0)
		die("sigaction: %s", strerror(-rc));

	filt[0] = s->ids.command;
	filt[1] = s->ids.correction;
	filt[2] = s->ids.command_fd;
	rc = gyr_socketcan_open(&s->can, s->opt.iface, filt, 3,
				s->opt.fd || sim_faults_need_fd(&s->faults), why, sizeof why);
	if (rc < 0)
		die("cannot open CAN interface %s: %s", s->opt.iface, why);
	s->can_open = true;
	if (!gyr_socketcan_link_up(&s->can))
		fprintf(stderr, "gyrosim: warning: %s is not up; sending will fail until it is\n",
			s->opt.iface);
	return GYR_OPT_GO;
}

int main(int argc, char **argv)
{
	struct sim *s = &g_sim;
	int code;

	code = setup(s, argc, argv);
	if (code != GYR_OPT_GO)
		return code == GYR_OPT_DONE ? EXIT_OK : EXIT_USAGE;
	s->t_start_ns = gyr_clock_mono_ns();
	if (s->opt.mode == MODE_LOCKSTEP)
		code = run_lockstep(s);
	else
		code = run_realtime(s);
	s->t_end_ns = gyr_clock_mono_ns();
	if (g_stop && code == EXIT_OK)
		s->status = "interrupted";

	gyr_socketcan_close(&s->can);
	if (s->lcm_on)
		gyr_lcm_pub_stop(&s->pub);
	for (uint64_t i = 0; s->truth_f && i < s->n_rows; i++)
		csv_row(s->truth_f, &s->rows[i]);
	free(s->rows);
	if (s->truth_f && fclose(s->truth_f) != 0) {
		fprintf(stderr, "gyrosim: writing %s failed: %s\n", s->opt.truth_path,
			strerror(errno));
		code = EXIT_FAIL;
	}
	if (s->summary_f) {
		if ((write_summary(s, s->summary_f) != 0) | (fclose(s->summary_f) != 0)) {
			fprintf(stderr, "gyrosim: writing %s failed: %s\n", s->opt.summary_path,
				strerror(errno));
			code = EXIT_FAIL;
		}
	}
	summary_line(s);
	return code;
}
