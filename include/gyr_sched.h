/*
 * gyr_sched.h - fixed-rate schedule arithmetic and a lateness histogram.
 * Pure: time comes in as an argument; the clock adapter (gyr_clock.h) sleeps.
 *
 * The schedule never bursts: a cycle whose work ends after the next
 * deadline counts one overrun and the schedule skips ahead to the first
 * deadline still in the future (the skipped deadlines are counted too).
 */
#ifndef GYR_SCHED_H
#define GYR_SCHED_H

#include <sched.h>
#include <stdint.h>

struct gyr_sched {
	int64_t period_ns;
	int64_t next_ns;     /* the deadline to wake at */
	uint64_t cycles;
	uint64_t overruns;   /* cycles that found their deadline already past */
	uint64_t skipped;    /* periods skipped by those overruns */
	int64_t step_ns;     /* the observers' time base: where the last step
	                        stands, a whole number of periods on (0: none yet) */
};

/* The CPUs for the threads that are not the cycle when the cycle is pinned
 * to `cpu`: those of `allowed` but `cpu`, into *out; their count.  0 when
 * no other CPU is allowed (one CPU; or `allowed` is `cpu` alone): then the
 * caller leaves the threads where they are (they share the cycle's CPU
 * anyway, at normal priority).  A `cpu` outside `allowed` or out of range
 * leaves `allowed` whole. */
int gyr_sched_cpus_but(const cpu_set_t *allowed, int cpu, cpu_set_t *out);

/* The CPU to pin the loop to for [rt] cpu = want (gyr_config.h): want
 * itself when >= 0, -1 (none) for -1, and for GYR_CONFIG_CPU_AUTO the
 * highest-numbered CPU of `allowed` when it holds two or more, else -1 (on
 * one CPU the loop shares it with everything anyway). */
int gyr_sched_pick_cpu(const cpu_set_t *allowed, int want);

void gyr_sched_start(struct gyr_sched *s, int64_t period_ns, int64_t now_ns);

/* Before sleeping: if now_ns is already past next_ns (the last cycle ran
 * into the next one's slot), count an overrun and move next_ns to the first
 * deadline after now_ns.  Returns the number of deadlines skipped (0
 * normally). */
uint64_t gyr_sched_before_sleep(struct gyr_sched *s, int64_t now_ns);

/* After waking at now_ns: returns the lateness (now - deadline, ns) and
 * advances next_ns by one period. */
int64_t gyr_sched_after_wake(struct gyr_sched *s, int64_t now_ns);

/* The whole periods from the last step to a step at now_ns, for the
 * time-true observers: round((now - base) / period), at least 1; the base
 * then moves on by that many periods, so the periods summed over the steps
 * follow the clock within half a period, whatever the lateness of each
 * wake-up.  The first call returns 1 and sets the base to now_ns. */
uint32_t gyr_sched_step_periods(struct gyr_sched *s, int64_t now_ns);

/* A histogram of non-negative durations in 1 us bins up to GYR_HIST_BINS us;
 * longer values land in the last bin and are kept exactly as the max. */
#define GYR_HIST_BINS 20000u
struct gyr_hist {
	uint32_t bin[GYR_HIST_BINS];
	uint64_t count;
	int64_t max_ns, min_ns;
	double sum_ns;
};

void gyr_hist_reset(struct gyr_hist *h);
void gyr_hist_add(struct gyr_hist *h, int64_t ns);  /* negative counts as 0 */
/* The q-quantile (0..1) in ns, to the bin's upper edge (1 us resolution);
 * the max for q = 1; 0 when empty. */
int64_t gyr_hist_quantile_ns(const struct gyr_hist *h, double q);

#endif
