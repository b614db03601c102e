/*
 * gyrod.h - the daemon's state and its cycle, shared by src/gyrod.c (options,
 * main, run), src/gyrod_cycle.c (the cycle), src/gyrod_report.c (the
 * summary and --check-config) and the unit test that runs the real cycle on
 * an in-memory CAN port with a fake clock (tests/unit/test_cycle.c).
 *
 * All state lives in one struct gyrod, passed explicitly; the cycle reaches
 * the bus through a struct gyr_port and time through a struct gyrod_clock,
 * both set up before gyrod_start().
 */
#ifndef GYROD_H
#define GYROD_H

#include <pthread.h>
#include <signal.h>
#include <stdatomic.h>
#include <stdbool.h>
#include <stdint.h>
#include <stdio.h>

#include "gyr_config.h"
#include "gyr_counters.h"
#include "gyr_lcm.h"
#include "gyr_link.h"
#include "gyr_loop.h"
#include "gyr_notify.h"
#include "gyr_port.h"
#include "gyr_ring.h"
#include "gyr_sched.h"
#include "gyr_socketcan.h"
#include "gyr_telemetry.h"

#define GYROD_RX_BATCH 16u
#define GYROD_HOUSEKEEPING_NS 100000000LL /* watchdog kick and link check period */
#define GYROD_STATUS_NS 10000000000LL     /* the periodic STATUS= line */
#define GYROD_RT_LOG_SLOTS 16u
#define GYROD_RT_LOG_BYTES 256u

_Static_assert(GYROD_RX_BATCH <= GYR_LOOP_CARRY_MAX,
	       "a batch's frames after a SYNC must fit in the carry");

/* Monotonic time and absolute sleeps: gyr_clock's in the daemon, a fake one
 * in the test (which may wake late on purpose). */
struct gyrod_clock {
	int64_t (*now_ns)(void *ctx);
	int (*sleep_until)(void *ctx, int64_t t_ns); /* 0, or -EINTR */
	void *ctx;
};

struct gyrod {
	/* set up before gyrod_start */
	struct gyr_config cfg;      /* the configuration the loop started with */
	const char *config_path;    /* --config (NULL: built-in defaults) */
	double duration_s;          /* 0: until stop */
	struct gyr_port port;
	struct gyrod_clock clock;
	struct gyr_notify notify;   /* gyr_notify_init'ed at least */
	struct gyr_lcm_pub pub;
	bool lcm_on;
	int log_state_told;     /* the own log's state in the last STATUS */
	uint64_t configs_sent;  /* GYROD_CONFIG reloads (the helper's) */
	const volatile sig_atomic_t *stop; /* set by a signal handler; may be NULL */

	/* the cycle's */
	struct gyr_loop loop;
	struct gyr_loop_output out;
	struct gyr_loop_carry carry;
	struct gyr_sched sched;
	struct gyr_hist lateness, exec;
	struct gyr_socketcan_tx_stats tx;
	struct gyr_link link;
	struct gyr_telemetry tm;
	int64_t period_ns, end_ns;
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
	atomic_ullong reloads_refused; /* by the helper; the cycle reads it for HEALTH */
	pthread_t helper;
	bool helper_on;

	/* Messages from the real-time thread, queued for the helper thread
	 * (gyrod_rt_log): a full queue drops and counts (log_dropped). */
	struct gyr_ring rt_log;
	unsigned char rt_log_storage[GYR_RING_STORAGE_BYTES(GYROD_RT_LOG_SLOTS, GYROD_RT_LOG_BYTES)]
		__attribute__((aligned(GYR_RING_CACHE_LINE)));
};

/* ---- the cycle (gyrod_cycle.c) ---------------------------------------------- */

/* Everything zero, notify off, the rt_log queue ready: first, before the
 * set-up fields are filled in (and before any thread uses the queue). */
void gyrod_init(struct gyrod *d);

/* Zero the cycle's state (not the set-up fields), start the schedule and
 * the histograms at the clock's now.  The loop must be gyr_loop_init'ed. */
void gyrod_start(struct gyrod *d);

/* One cycle: timer mode sleeps to the next deadline, drains the port and
 * steps the loop the whole periods since the last step; sync mode waits for
 * the next SYNC.  Then sends, publishes, applies a prepared reload, and
 * every GYROD_HOUSEKEEPING_NS kicks the watchdog and checks the link.
 * 0: go on; 1: stop (the duration is over, a sync timeout, a port error,
 * or *stop was set while waiting). */
int gyrod_cycle(struct gyrod *d);

/* After the last cycle: the end time, the current outage added. */
void gyrod_finish(struct gyrod *d);

/* Zero current on every channel (a clean stop). */
void gyrod_stop_outputs(struct gyrod *d);

/* A message from the real-time thread: queued (no lock, no allocation, no
 * system call) while a helper thread runs, else written to stderr. */
__attribute__((format(printf, 2, 3))) void gyrod_rt_log(struct gyrod *d, const char *fmt, ...);

/* Write what gyrod_rt_log queued to stderr (the helper thread; main after it). */
void gyrod_rt_log_flush(struct gyrod *d);

/* Every counter of the list (gyr_counters.h) as it stands at now_ns: the
 * loop's rows copied, the daemon's filled here, one line each. */
void gyrod_counters(const struct gyrod *d, int64_t now_ns, struct gyr_counters *c);

/* The HEALTH message as it stands at now_ns (gyrod_counters, then the
 * publisher's own arrays). */
void gyrod_fill_health(struct gyrod *d, int64_t now_ns, int64_t utime);

/* ---- reports (gyrod_report.c) -------------------------------------------------- */

/* The run's summary as JSON.  0, or -1 if writing failed. */
int gyrod_write_summary(FILE *f, const struct gyrod *d, const char *version);

/* --check-config: the effective settings, gains and poles, the bus load.
 * 0, or -1 if writing failed. */
int gyrod_print_check(FILE *f, const char *path, const struct gyr_config *c,
		      const struct gyr_discrete d[GYR_LOOP_CHANNELS],
		      const struct gyr_config_warnings *warn);

/* The bus load line on stderr (a warning above GYR_LOOP_BUS_WARN). */
void gyrod_print_bus_line(const struct gyr_config *c);

#endif
