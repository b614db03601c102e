/*
 * gyr_clock.h - the clock adapter: CLOCK_MONOTONIC reads and absolute-time
 * sleeps (clock_nanosleep with TIMER_ABSTIME, so that a late wake-up never
 * shifts the schedule).
 */
#ifndef GYR_CLOCK_H
#define GYR_CLOCK_H

#include <stdint.h>

int64_t gyr_clock_mono_ns(void);
int64_t gyr_clock_real_ns(void);

/* Sleep until the CLOCK_MONOTONIC time t_ns.  0 on reaching it, -EINTR when a
 * signal interrupted the sleep (the caller re-checks its stop flag and calls
 * again), other -errno on failure. */
int gyr_clock_sleep_until(int64_t t_ns);

#endif
