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
	/* What makes the log unfit (gyr_replay_run refuses it) or not exactly
	 * comparable (raw_only). */
	bool raw_only;            /* no GYROD_CYCLE: replayed from GYROD_RAW */
	double log_rate_hz;       /* the rate the log was recorded at (0: unknown) */
	uint64_t corrupt;         /* events skipped as unreadable, undecodable or implausible */
	char corrupt_first[160];  /* the first of them, in words */
};

/* Replay in_path into out_path (NULL: no output log).  Returns 0, or -1 with
 * a message in why (rep still filled in as far as the replay went).  Refused
 * (-1): a log with neither GYROD_CYCLE nor GYROD_RAW; a log recorded at a
 * rate other than cfg->rate_hz (GYROD_CYCLE's or GYROD_TIMING's nominal
 * period, else the mean period of the raw ticks' times, off by more than
 * 1 %); a corrupted log: events the reader skipped (a gap in the event
 * numbers, or bytes left after the last readable event), a GYROD_CYCLE or
 * GYROD_RAW message on another channel (a garbled name), messages of the
 * replayed channel that do not decode, or that decode to values no loop
 * writes (ticks that go back, jump by over an hour or disagree within a
 * cycle, inputs outside the CAN codec's ranges, a current beyond the
 * command's range, an estimate or rate beyond 1e9 in magnitude).  A log with
 * GYROD_RAW but no GYROD_CYCLE is replayed with rep->raw_only set: its
 * GYROD_OBSERVER may be a decimated copy and it holds no rates, so the
 * comparison is partial (gyrod exits 3). */
int gyr_replay_run(const char *in_path, const char *out_path, const struct gyr_loop_config *cfg,
		   struct gyr_replay_report *rep, char *why, size_t why_len);

/* The report as JSON ({"replay":{...}}) on f; 0, or -1 if writing failed. */
int gyr_replay_print(FILE *f, const struct gyr_replay_report *rep);

#endif
