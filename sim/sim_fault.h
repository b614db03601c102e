/*
 * sim_fault.h - gyrosim's fault injection into its own sensor stream
 * (--fault KIND:CHANNEL:START:DURATION[:PARAM], docs/gyrosim.md).
 *
 * Pure: a fault set turns each tick's three SENSOR_j frames into the frames
 * that go on the bus (none, one, a corrupted one, a burst of held ones...),
 * and counts what it did.  No I/O, no allocation; the held frames of a
 * burst live in the fault itself.
 *
 *   drop     omit frames of the channel: K of every N (K/N, the first K of
 *            each group of N window ticks), or each with probability P%
 *            (P%, a seeded generator of its own: reproducible)
 *   stall    omit every frame of the window (the sensor goes silent)
 *   corrupt  replace the frame by a malformed one: len (7 bytes, the
 *            counter cut off), value (gamma = -0.8388608 rad, the int24
 *            minimum: beyond any gamma_max gyrod accepts), fd (the same 8
 *            bytes as a CAN FD frame)
 *   stuck    value: tr_current and gamma frozen at the last sample before
 *            the window, the counter still counting; frame: the last frame
 *            before the window repeated byte for byte (counter included)
 *   burst    hold the frames and send them at once: every N window ticks
 *            the N held frames (oldest first, the tick's own last), the rest
 *            at the window's last tick
 */
#ifndef SIM_FAULT_H
#define SIM_FAULT_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>

#include "gyr_can.h"
#include "gyr_json.h"

#define SIM_FAULT_CHANNELS 3u
#define SIM_FAULT_MAX 16u
#define SIM_FAULT_BURST_MAX 64u  /* frames held by one burst */
#define SIM_FAULT_SPEC_MAX 80u
/* The most frames a tick can send: every channel releasing a full burst. */
#define SIM_FAULT_TX_MAX (SIM_FAULT_CHANNELS * SIM_FAULT_BURST_MAX)

enum sim_fault_kind { SIM_FAULT_DROP, SIM_FAULT_STALL, SIM_FAULT_CORRUPT, SIM_FAULT_STUCK,
		      SIM_FAULT_BURST };
enum sim_fault_corrupt { SIM_CORRUPT_LEN, SIM_CORRUPT_VALUE, SIM_CORRUPT_FD };
enum sim_fault_stuck { SIM_STUCK_VALUE, SIM_STUCK_FRAME };

struct sim_fault {
	char spec[SIM_FAULT_SPEC_MAX];
	enum sim_fault_kind kind;
	unsigned channel;
	uint64_t start, ticks;      /* the window: ticks [start, start + ticks) */
	/* parameters */
	unsigned drop_k, drop_n;    /* drop K/N (stall: 1/1) */
	double drop_p;              /* drop P% as a probability (0: K/N) */
	enum sim_fault_corrupt corrupt;
	enum sim_fault_stuck stuck;
	unsigned burst_n;
	uint64_t rng;               /* splitmix64 state (drop P%) */
	/* state */
	struct gyr_can_frame held[SIM_FAULT_BURST_MAX];
	unsigned n_held;
	struct gyr_can_frame ref;   /* stuck: the channel's frame before the window */
	bool in_run;                /* the previous window tick was affected */
	uint64_t run_len;
	/* what was injected */
	uint64_t window_ticks;      /* window ticks that ran */
	uint64_t frames;            /* frames affected: dropped, corrupted, stuck, sent in a burst */
	uint64_t runs;              /* maximal runs of consecutive affected ticks */
	uint64_t longest_run;       /* ticks */
	uint64_t bursts;            /* burst: frame groups sent at once */
};

struct sim_faults {
	struct sim_fault f[SIM_FAULT_MAX];
	unsigned n;
	struct gyr_can_frame prev[SIM_FAULT_CHANNELS]; /* last tick's frames, unfaulted */
	bool have_prev;
};

/* Parse one spec at rate_hz into fs (appended).  seed seeds drop P% (each
 * fault its own stream).  0, or -1 with the reason in why.  Checks the
 * syntax and the ranges; sim_faults_check() then the run as a whole. */
int sim_fault_parse(struct sim_faults *fs, const char *spec, double rate_hz, uint64_t seed,
		    char *why, size_t why_len);

/* The set against a run of n_ticks: every window starts at tick >= 1 (tick
 * 0 is the lockstep handshake) and ends within the run; windows on one
 * channel do not overlap.  0, or -1 with the reason in why. */
int sim_faults_check(const struct sim_faults *fs, uint64_t n_ticks, char *why, size_t why_len);

/* Does any fault send CAN FD frames (the socket must allow them)? */
bool sim_faults_need_fd(const struct sim_faults *fs);

/* Tick k: in[j] is channel j's SENSOR frame as measured; the frames to send
 * go to out (room for SIM_FAULT_TX_MAX), in channel order.  Returns their
 * number.  Call once per tick, in tick order. */
unsigned sim_faults_apply(struct sim_faults *fs, uint64_t k,
			  const struct gyr_can_frame in[SIM_FAULT_CHANNELS],
			  struct gyr_can_frame *out);

/* The summary's "faults" member: an array of one object per fault, into
 * the object j has open. */
void sim_faults_json(const struct sim_faults *fs, struct gyr_json *j);

const char *sim_fault_kind_name(enum sim_fault_kind k);

#endif
