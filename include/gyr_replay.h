/*
 * gyr_replay.h - run the observers and controls offline on a recorded LCM
 * log's raw inputs (GYROD_CYCLE batches, or GYROD_RAW in a log without), with the
 * same or other parameters, and write what they compute to a new log
 * (GYROD_RAW, GYROD_OBSERVER, GYROD_COMMAND, GYROD_RATE every tick); compare
 * tick by tick with the live estimates the log holds.
 *
 * This runs on an ordinary thread, never in the cycle: it allocates (LCM's
 * eventlog API does) and does file I/O.
 */
#ifndef GYR_REPLAY_H
#define GYR_REPLAY_H

#include <stdint.h>
#include <stdio.h>

#include "gyr_loop.h"

struct gyr_replay_report {
	uint64_t raw_events;      /* GYROD_RAW messages replayed */
	uint64_t gap_ticks;       /* ticks missing from the log */
	uint64_t resyncs;         /* gaps bridged by restarting from the logged estimates */
	uint64_t compared;        /* ticks whose live estimates were found and compared */
	uint64_t undecodable;     /* messages of the replayed channel that did not decode */
	double max_diff_gamma;    /* max |replayed - logged| gamma estimate, rad */
	double max_diff_gammadot; /* rad/s */
	double max_diff_x3;       /* rad/s^2 */
	double max_diff_current;  /* A */
	double max_diff_rate;     /* compensated body rate, rad/s (GYROD_CYCLE logs only) */
	double max_diff_accel;    /* body angular acceleration, rad/s^2 (same) */
	int64_t first_diff_tick;  /* first compared tick that differed (-1: none) */
	uint8_t first_diff_flags[GYR_LOOP_CHANNELS]; /* its logged ch_flags */
};

/* Replay in_path into out_path (NULL: no output log).  Returns 0, or -1 with
 * a message in why. */
int gyr_replay_run(const char *in_path, const char *out_path, const struct gyr_loop_config *cfg,
		   struct gyr_replay_report *rep, char *why, size_t why_len);

/* The report as JSON ({"replay":{...}}) on f; 0, or -1 if writing failed. */
int gyr_replay_print(FILE *f, const struct gyr_replay_report *rep);

#endif
