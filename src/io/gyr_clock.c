/* gyr_clock.c - monotonic clock and absolute sleeps (see gyr_clock.h). */
#include "gyr_clock.h"

#include <errno.h>
#include <time.h>

static int64_t read_clock(clockid_t id)
{
	struct timespec ts;

	clock_gettime(id, &ts);
	return (int64_t)ts.tv_sec * 1000000000LL + ts.tv_nsec;
}

int64_t gyr_clock_mono_ns(void)
{
	return read_clock(CLOCK_MONOTONIC);
}

int64_t gyr_clock_real_ns(void)
{
	return read_clock(CLOCK_REALTIME);
}

int gyr_clock_sleep_until(int64_t t_ns)
{
	struct timespec ts = { .tv_sec = (time_t)(t_ns / 1000000000LL),
			       .tv_nsec = (long)(t_ns % 1000000000LL) };
	int rc = clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, NULL);

	return rc == 0 ? 0 : -rc;
}
