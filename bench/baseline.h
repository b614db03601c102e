/*
 * bench/baseline.h - the benchmark's baseline: gyrod's cycle with each
 * observer advanced by integrating its continuous model (paper eq. 12) with
 * classical RK4, BASE_SUBSTEPS sub-steps per period, instead of the
 * precomputed zero-order-hold update.  The decode runs through a gyr_loop of
 * its own (gyr_loop_rx); the baseline takes each channel's waiting sample
 * from it as gyr_loop_step would.
 *
 * tests/unit/test_baseline.c keeps it honest: fed the same frames, its
 * observer states agree with gyrod's to better than BASE_AGREE_MAX.
 */
#ifndef BENCH_BASELINE_H
#define BENCH_BASELINE_H

#include <stdbool.h>
#include <stdint.h>

#include "gyr_can.h"
#include "gyr_loop.h"

#define BASE_SUBSTEPS 10u     /* RK4 sub-steps per period */
#define BASE_AGREE_MAX 1e-9   /* largest relative disagreement a ratio may rest on */

/* One channel's continuous observer. */
struct base_channel {
	double a[3][3]; /* model A */
	double b[3];    /* model b (current input) */
	double l[3];    /* k1, k2, k3 */
	double p1, p2, i_limit;
	double x[3];
};

struct base_loop {
	struct gyr_loop lp;                    /* the decode state */
	struct base_channel bc[GYR_LOOP_CHANNELS];
	struct gyr_can_frame frames[GYR_LOOP_MAX_FRAMES];
	unsigned n_frames;
	uint64_t tick;
};

/* 0, or -1 with the reason in why. */
int base_loop_init(struct base_loop *b, const struct gyr_loop_config *cfg, char *why,
		   size_t why_len);
/* One cycle at now_ns on the frames f[0..n-1]: decode, advance, encode. */
void base_loop_cycle(struct base_loop *b, const struct gyr_can_frame *f, unsigned n,
		     uint64_t now_ns);
/* The observer alone: one period h on the measurement y. */
void base_observer_step(struct base_channel *c, double y, double h, bool *saturated);

#endif
