/* gyr_sched.c - schedule arithmetic and histogram (see gyr_sched.h). */
#include "gyr_sched.h"

#include <string.h>

int gyr_sched_pick_cpu(const cpu_set_t *allowed, int want)
{
	if (want >= -1)
		return want;
	if (CPU_COUNT(allowed) < 2)
		return -1;
	for (int c = CPU_SETSIZE - 1; c >= 0; c--)
		if (CPU_ISSET((size_t)c, allowed))
			return c;
	return -1;
}

int gyr_sched_cpus_but(const cpu_set_t *allowed, int cpu, cpu_set_t *out)
{
	*out = *allowed;
	if (cpu >= 0 && cpu < CPU_SETSIZE)
		CPU_CLR((size_t)cpu, out);
	return CPU_COUNT(out);
}

void gyr_sched_start(struct gyr_sched *s, int64_t period_ns, int64_t now_ns)
{
	memset(s, 0, sizeof *s);
	s->period_ns = period_ns;
	s->next_ns = now_ns + period_ns;
}

uint64_t gyr_sched_before_sleep(struct gyr_sched *s, int64_t now_ns)
{
	uint64_t missed;

	if (now_ns <= s->next_ns)
		return 0;
	missed = (uint64_t)((now_ns - s->next_ns) / s->period_ns) + 1u;
	s->next_ns += (int64_t)missed * s->period_ns;
	s->overruns++;
	s->skipped += missed;
	return missed;
}

int64_t gyr_sched_after_wake(struct gyr_sched *s, int64_t now_ns)
{
	int64_t late = now_ns - s->next_ns;

	s->next_ns += s->period_ns;
	s->cycles++;
	return late;
}

uint32_t gyr_sched_step_periods(struct gyr_sched *s, int64_t now_ns)
{
	int64_t k;

	if (s->step_ns == 0 || s->period_ns <= 0) {
		s->step_ns = now_ns;
		return 1u;
	}
	/* C division truncates toward zero: a numerator below one period,
	 * negative ones included, gives k < 1 */
	k = (now_ns - s->step_ns + s->period_ns / 2) / s->period_ns;
	if (k < 1)
		k = 1;
	if (k > (int64_t)UINT32_MAX)
		k = (int64_t)UINT32_MAX;
	s->step_ns += k * s->period_ns;
	return (uint32_t)k;
}

void gyr_hist_reset(struct gyr_hist *h)
{
	memset(h, 0, sizeof *h);
	h->min_ns = INT64_MAX;
}

void gyr_hist_add(struct gyr_hist *h, int64_t ns)
{
	uint64_t b;

	if (ns < 0)
		ns = 0;
	b = (uint64_t)ns / 1000u;
	if (b >= GYR_HIST_BINS)
		b = GYR_HIST_BINS - 1;
	h->bin[b]++;
	h->count++;
	h->sum_ns += (double)ns;
	if (ns > h->max_ns)
		h->max_ns = ns;
	if (ns < h->min_ns)
		h->min_ns = ns;
}

int64_t gyr_hist_quantile_ns(const struct gyr_hist *h, double q)
{
	uint64_t want, acc = 0;

	if (h->count == 0)
		return 0;
	if (q >= 1.0)
		return h->max_ns;
	want = (uint64_t)(q * (double)h->count);
	if (want < 1)
		want = 1;
	for (unsigned b = 0; b < GYR_HIST_BINS; b++) {
		acc += h->bin[b];
		if (acc >= want) {
			int64_t edge = (int64_t)(b + 1) * 1000;
			return edge < h->max_ns ? edge : h->max_ns;
		}
	}
	return h->max_ns;
}
