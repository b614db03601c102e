/*
 * gyr_loop.h - one cycle of gyrod, as a pure function of the frames that
 * arrived and the time: the part of the daemon that is testable without a
 * bus.  The daemon (src/gyrod.c) feeds it received frames and the clock and
 * sends the frames it returns; replay and tests call it the same way.
 *
 * Per cycle: frames since the last cycle go to gyr_loop_rx() (each decoded,
 * checked and counted; the newest valid sample per channel is kept), then
 * gyr_loop_step() runs the three observers and controls, and returns the
 * command, rate, acceleration and status frames to send.
 *
 * Time-true steps: gyr_loop_step_n() is told how many whole periods passed
 * since the last step (1 normally; k after the loop fell behind, from the
 * scheduler's time base, gyr_sched_step_periods).  Each running observer
 * first coasts the k - 1 periods the loop missed on its model under the
 * command the motor held, then takes the tick's sample: the observer's
 * time base stays the plant's however the host schedules the loop.
 *
 * Supervisor (cfg.supervise), the loop's safe output:
 *   - timing: a step `stride` periods after the last is one step of the
 *     stride loop, whose spectral radius rho(stride) gyr_design_stride_rho
 *     gives.  Each step's excess log rho(stride) - log rho_limit (worst
 *     channel), capped at the nominal margin's size |log rho(1) -
 *     log rho_limit| (one long stall is harm done, not a loop that stays
 *     unstable), is averaged over the last GYR_LOOP_SUPER_WINDOW steps.
 *     When the mean passes 0, i.e. most recent steps lose the margin the
 *     design must keep per period, every channel goes to zero current
 *     (flag SAFE, state FAULT, counters supervisor_trips, safe_ticks); the
 *     observers run on, fed the 0 A the motors get.  Back when the mean is
 *     at most half the nominal margin.  At a constant stride that trips
 *     past stride_max, 20 periods for the paper's design at 1 kHz (a loop
 *     at 50 Hz): at every stride up to it the loop damps a torque step
 *     better than no control at all (docs/design.md), and from 22 it is
 *     unstable.  The mean is per step: a loop that runs fast between long
 *     stalls keeps it low while most of the time passes in the stalls.  So
 *     it also trips when more than half the recent time passed in steps
 *     longer than stride_max (late_share, each step weighted by its
 *     periods up to 2 stride_max and forgotten over strides.window
 *     periods, two time constants of the design's slowest pole), and is
 *     back only when that is at most a quarter too.  One stall however
 *     long does not trip it (1 - e^-0.4 = 0.33); two in a row, or four
 *     steps of 21, do.  Neither rule runs before the first sample, and
 *     the mean trips only once it has its 64 steps;
 *   - data, per channel: once the observer has settled (5 T after its
 *     start or restart), a sample whose innovation |gamma - x1| exceeds
 *     innovation_max_rad, or that lies further from the last accepted one
 *     than the rotor can turn at gamma_rate_max_rad_s in the periods its
 *     counter says passed (one, for a foreign counter), is gated:
 *     rejected, never used, never restarted from (rx_gated, flag
 *     REJECTED).  The step gate needs no observer: it holds from the
 *     second sample after a start or an outage.  Over the channel's last 64 sensor
 *     frames, more than 8 rejected (gated, out of range, bad length or
 *     format, repeated counter) or more than 32 foreign counter jumps (a
 *     second sender, a babbling node: backwards, or forward further than
 *     the frames a hold can lose, hold_max_s x rate + 1; a shorter jump is
 *     frames lost on the way and counts only in rx_seq_jump) make the
 *     channel untrusted: zero current, flag UNTRUSTED, untrusted_ticks;
 *     while untrusted a sample with a foreign jump is rejected too
 *     (rx_distrusted).  Trusted again when at most 2 rejected and 8
 *     foreign jumps remain in the window (64 clean frames after the fault
 *     stops);
 *   - a real change the observer missed: a run of 8 gated samples whose
 *     counters advance as a sender's do (by 1, or by the frames a hold can
 *     lose) and which move as a rotor can (frames between them that do not
 *     continue it are left out while it is fresh) are
 *     data, not noise; data returning to an untrusted channel after an
 *     outage is taken only so, never as its first frame: the observer restarts from the last of them,
 *     x = [gamma, 0, 0] (observer_divergences, flag OBS_RESET); so does a
 *     state that is not finite.  Random payloads never agree so.
 *
 * Sensor faults, per channel:
 *   - no new sample this cycle: the observer predicts with its model
 *     (flag STALE, counter stale_ticks);
 *   - no sample for longer than hold_max_s: the command goes to zero, the
 *     channel is flagged NO_DATA/DEGRADED (counter dead_ticks) and the
 *     observer predicts on, fed the 0 A the motor gets.  When samples
 *     return (observer_restarts, flag OBS_RESET): one that agrees with the
 *     prediction within innovation_max_rad resumes the observer on it;
 *     otherwise it restarts from the measurement, gamma' = 0, with X3 (the
 *     motor's load torque, which changes slowly) kept from before the
 *     outage and decayed by exp(-outage / restart_x3_tau_s)
 *     (restart_x3_tau_s = 0: from zero, always), and the channel recovers;
 *   - a repeated counter (a stuck or duplicating sender) is rejected; a
 *     jump (lost frames) is counted and the sample used while the channel
 *     is trusted: it is the newest measurement there is;
 *   - wrong length / format / unknown id / out-of-range value: rejected and
 *     counted, the frame is not used;
 *   - a frozen sender (gamma and current bit-identical in each tick's
 *     newest sample for stuck_after_s, counter still counting; judged per
 *     tick on what the log keeps, so a replay judges alike): its samples
 *     are rejected (rx_stuck, flag REJECTED), so the channel predicts, then
 *     goes to zero current; a changed value is accepted again.  Off by
 *     default (stuck_after_s = 0): only a sensor whose noise exceeds its
 *     LSB never repeats itself while alive; a noise-free one (gyrosim
 *     without --noise) repeats for as long as the rotor is quiet;
 *   - two samples of a channel in one cycle: the newest is used, the older
 *     counted (rx_superseded).
 *
 * Replay (gyr_replay.c) sees only the samples the live loop used.  The
 * decisions made on frames it never sees are in the log's flags, and it
 * hands them back: trust_from_log makes each step take the channels'
 * UNTRUSTED state from untrusted_log[], and force_restart restarts a
 * channel from its next sample as the live loop did.
 *
 * No allocation, no I/O, no clock reads: time comes in as now_ns.
 */
#ifndef GYR_LOOP_H
#define GYR_LOOP_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "gyr_can.h"
#include "gyr_comp.h"
#include "gyr_design.h"
#include "gyr_observer.h"

#define GYR_LOOP_CHANNELS 3u
#define GYR_LOOP_MAX_FRAMES 6u

/* The messages gyrod sends at their own rates (CANopen event timers, on the
 * loop's tick grid): each every gyr_loop_tx_every(rate_hz, tx_hz[m]) ticks,
 * on the ticks that are multiples of it.  COMMAND (or COMMAND_FD) goes out
 * every tick; CORRECTION on a classic bus in every mode (zeros outside
 * circuit compensation; in FD mode COMMAND_FD carries the correction every
 * tick). */
enum gyr_loop_tx {
	GYR_LOOP_TX_CORRECTION,
	GYR_LOOP_TX_RATE,
	GYR_LOOP_TX_ACCEL,
	GYR_LOOP_TX_STATUS,
	GYR_LOOP_TX_N
};
/* Defaults, Hz: what a vehicle's navigation needs, and a bus that fits
 * (docs/can-protocol.md, "Bus load"). */
#define GYR_LOOP_TX_CORRECTION_HZ 100.0
#define GYR_LOOP_TX_RATE_HZ       100.0
#define GYR_LOOP_TX_ACCEL_HZ      100.0
#define GYR_LOOP_TX_STATUS_HZ     50.0

struct gyr_loop_config {
	struct gyr_design_spec spec[GYR_LOOP_CHANNELS]; /* per-channel design */
	double rate_hz;        /* loop rate, Hz */
	double i_limit_A;      /* |stator current| limit, A (> 0) */
	double gamma_max_rad;  /* |gamma| above this is an implausible sample */
	double stale_after_s;  /* a sample is fresh for this long after arrival */
	double hold_max_s;     /* predict at most this long, then zero current
	                          (both judged in whole us, as ages are logged) */
	double innovation_max_rad; /* |gamma - x1| above this: the observer diverged */
	double stuck_after_s;  /* identical samples this long: stuck (0: off) */
	bool supervise;        /* the supervisor's safe output (on by default) */
	bool stride_gain;      /* a step after missed periods predicts with the
	                          stride's own observer gain (gyr_observer_catch_up;
	                          the default); false: it coasts them, one
	                          correction a step, the earlier rule
	                          (gyr_loop_prepare leaves the designs' lk NaN) */
	double restart_x3_tau_s; /* X3 kept over an outage decays with this, s
	                          (0: restart from zero) */
	double gamma_rate_max_rad_s; /* the largest plausible |gamma'|: a sample
	                          further from the last than the rotor can turn
	                          is gated (2 rad/s; the hunting peaks at 0.25) */
	double excite_A;       /* identification excitation: a pseudo-random
	                          binary +-excite_A added to every stator command
	                          (0: off, the default; <= i_limit_A), flag
	                          GYR_CAN_CH_EXCITE */
	double excite_hold_s;  /* each of its bits held this long (> 0; 0.1 s),
	                          rounded to whole periods (at least one) */
	double H_nom[GYR_LOOP_CHANNELS];  /* nominal angular momentum, cN*cm*s */
	double k_d[GYR_LOOP_CHANNELS];    /* torque-sensor gain, cN*cm/A */
	struct gyr_can_ids ids;
	bool fd;               /* commands in one COMMAND_FD frame */
	double tx_hz[GYR_LOOP_TX_N]; /* each message's rate, Hz, > 0 (the loop's
	                          rate and above: every tick) */
	/* Rate compensation (gyr_comp.h): comp.mode is the comp_mode none /
	 * algorithmic / circuit; comp.gyro[j].H_nom and .k_d are taken from
	 * H_nom[j] and k_d[j] above. */
	struct gyr_comp_config comp;
};

/* The paper's design on all channels, 1 kHz, 1 A limit, gamma_max 0.5 rad,
 * stale after 1.5 periods, hold 20 ms, the plant's nominal gyro, default ids,
 * compensation off (gyr_comp_config_default: mode NONE). */
void gyr_loop_config_default(struct gyr_loop_config *cfg);

struct gyr_loop_counters {
	uint64_t ticks;
	struct gyr_can_rx_counts dec; /* every frame handed to gyr_loop_rx, by its decode */
	uint64_t rx_samples;      /* sensor samples accepted */
	uint64_t rx_sync;
	uint64_t rx_seq_repeat, rx_seq_jump;
	uint64_t rx_ignored;      /* valid frames that are not for gyrod (own TX kinds) */
	uint64_t rx_superseded;   /* accepted samples replaced by a newer one before use */
	uint64_t rx_stuck;        /* samples rejected as a frozen sensor's (<= 1 per cycle) */
	uint64_t observer_divergences[GYR_LOOP_CHANNELS];
	uint64_t stale_ticks[GYR_LOOP_CHANNELS];
	uint64_t dead_ticks[GYR_LOOP_CHANNELS];
	uint64_t saturated_ticks[GYR_LOOP_CHANNELS];
	uint64_t observer_restarts[GYR_LOOP_CHANNELS];
	uint64_t tx_saturated_signals; /* encoder clamps on output frames */
	uint64_t icorr_clamped;   /* correction currents clamped (circuit mode) */
	uint64_t periods_skipped; /* periods the loop did not run (sum of k - 1) */
	uint64_t supervisor_trips; /* times the timing supervisor went to safe output */
	uint64_t safe_ticks;      /* ticks at safe output (timing untrusted) */
	uint64_t rx_gated;        /* samples rejected by the innovation gate */
	uint64_t rx_distrusted;   /* jumping samples rejected while untrusted */
	uint64_t untrusted_ticks[GYR_LOOP_CHANNELS]; /* ticks with the data untrusted */
};

#define GYR_LOOP_SUPER_WINDOW 64u  /* steps the timing supervisor averages */
#define GYR_LOOP_GATE_RESTART 8u   /* consistent gated samples that restart */

/* The timing supervisor's table, computed off the cycle when a design is
 * prepared: per stride m (1..GYR_DESIGN_MAX_STRIDE; longer steps count as
 * the longest), the worst channel's log rho(m) - log rho_limit, and the
 * largest stride up to which it stays <= 0. */
struct gyr_loop_strides {
	unsigned max;
	double excess[GYR_DESIGN_MAX_STRIDE + 1]; /* [0] unused */
	double window; /* periods the late share forgets over: two of the
	                  slowest design pole's time constants, -1/log rho_limit
	                  (worst channel; 100 for the paper's design at 1 kHz) */
};

struct gyr_loop_channel {
	struct gyr_observer obs;
	struct gyr_can_seq_state seq;
	bool have_sample;   /* an accepted sample waits for the step (rx_*) */
	bool ever;          /* a sample taken by a step since start */
	bool dead;
	bool rejected;      /* a frame was rejected since the last step */
	double rx_gamma_rad, rx_current_A; /* the waiting sample */
	uint64_t rx_ns;     /* its arrival */
	double gamma_rad, tr_current_A; /* the sample of the last tick that had one */
	uint64_t last_rx_ns; /* arrival of the last sample that was news */
	uint32_t same_n;    /* ticks in a row whose sample equalled the one before */
	bool same;          /* this tick's sample equals the one before */
	bool stuck;         /* rejecting a frozen sensor until its value changes */
	uint32_t run_ticks; /* samples the observer used since its (re)start */
	uint8_t counter;    /* SENSOR counter of the last accepted sample */
	double i_applied;   /* the current applied at the last tick, A (held
	                       by the motor until the next) */
	uint64_t jump_bits, bad_bits; /* the last 64 sensor frames: a foreign jump,
	                                 a rejection (1 = the newest in bit 0) */
	bool untrusted;     /* the data is not trusted: zero current */
	bool untrusted_log; /* replay: the state the log says (trust_from_log) */
	bool force_restart; /* replay: restart from the next sample */
	bool restart_pending; /* the waiting sample restarts the observer */
	uint32_t gate_run;  /* gated samples in a row that agree */
	double gate_gamma;  /* the run's last sample */
	uint8_t gate_counter;
	uint64_t gate_ns;   /* its arrival */
	uint64_t quiet_periods; /* periods since the last tick that used a sample */
	uint8_t step_counter; /* the counter of the sample that tick used */
	bool step_known;      /* step_counter is set */
};

struct gyr_loop {
	struct gyr_loop_config cfg;
	struct gyr_loop_channel ch[GYR_LOOP_CHANNELS];
	struct gyr_loop_counters n;
	uint8_t sync_counter;   /* last SYNC counter seen */
	bool sync_seen;         /* a SYNC arrived since the last step */
	uint64_t overruns;      /* the scheduler's, for STATUS: gyr_loop_set_adapter_counts */
	uint64_t rx_error_frames; /* the adapter's CAN error frames, for STATUS (same) */
	struct gyr_comp comp;   /* compensation state (friction window) */
	double icorr_last[GYR_LOOP_CHANNELS]; /* correction current the winding carries
	                                         (the last one sent), A */
	double icorr_want[GYR_LOOP_CHANNELS]; /* the one the compensation wanted last
	                                         cycle (= icorr_last when sent every cycle) */
	struct gyr_loop_strides strides; /* the supervisor's table for the design */
	double stride_win[GYR_LOOP_SUPER_WINDOW]; /* excess of the last steps */
	double stride_sum;      /* their sum (recomputed each window: no drift) */
	double late_share;      /* the share of the recent time (forgotten over
	                           strides.window periods) spent in steps longer
	                           than strides.max */
	uint32_t stride_n;      /* steps in the window (<= GYR_LOOP_SUPER_WINDOW) */
	bool safe;              /* the timing supervisor holds zero current */
	bool trust_from_log;    /* replay: channels' trust from untrusted_log */
	unsigned tx_every[GYR_LOOP_TX_N]; /* gyr_loop_tx_every of each message */
	int64_t stale_us, hold_us; /* stale_after_s, hold_max_s in whole us */
	unsigned loss_max;      /* the counter jump lost frames explain (a hold's) */
	double settle_ticks[GYR_LOOP_CHANNELS]; /* 5 T of samples: settled */
	uint64_t excite_hold;   /* excite_hold_s in whole periods (>= 1) */
};

struct gyr_loop_output {
	struct gyr_can_frame frames[GYR_LOOP_MAX_FRAMES];
	unsigned n_frames;
	struct gyr_observer_out obs[GYR_LOOP_CHANNELS];
	double gamma_meas[GYR_LOOP_CHANNELS];  /* sample used (NAN when none) */
	bool fresh[GYR_LOOP_CHANNELS];         /* a new sample was used this tick */
	int counter[GYR_LOOP_CHANNELS];        /* its SENSOR counter (-1: none yet) */
	int64_t age_us[GYR_LOOP_CHANNELS];     /* now - its arrival in whole us, the
	                                          resolution it is judged at and
	                                          logged with (-1: none yet) */
	double tr_current[GYR_LOOP_CHANNELS];  /* A, last accepted */
	double current[GYR_LOOP_CHANNELS];     /* stator command sent, A */
	double correction[GYR_LOOP_CHANNELS];  /* torque-sensor correction current, A */
	uint8_t cmd_flags[GYR_LOOP_CHANNELS];  /* GYR_CAN_CMD_* sent */
	double rate[3];                        /* body rate, rad/s (xi, eta, zeta) */
	double rate_uncorrected[3];            /* k_d i / H_nom, rad/s */
	double accel[3];                       /* body angular acceleration, rad/s^2
	                                          (gyr_comp: comp.accel_mode) */
	struct gyr_comp_out comp;              /* compensation detail: predicted
	                                          error terms, friction_ready */
	uint8_t ch_flags[GYR_LOOP_CHANNELS];   /* GYR_CAN_CH_* */
	uint8_t state;                         /* enum gyr_can_state */
	uint32_t periods;                      /* periods this step advanced */
	uint64_t tick;
};

/* Design and discretise every channel; zero the state.  GYR_OK, or an error
 * of gyr_design_* with the channel and reason in why. */
int gyr_loop_init(struct gyr_loop *lp, const struct gyr_loop_config *cfg, char *why,
		  size_t why_len);

/* Check a config and compute its designs without touching a running loop
 * (for a reload: gyr_loop_swap_design() then applies them between cycles). */
int gyr_loop_prepare(const struct gyr_loop_config *cfg, struct gyr_discrete d[GYR_LOOP_CHANNELS],
		     char *why, size_t why_len);
/* The timing supervisor's table for prepared designs (struct
 * gyr_loop_strides).  GYR_OK, or the error of gyr_design_stride_rho.  Off
 * the cycle: some hundred small matrix exponentials (one set per distinct
 * channel design). */
int gyr_loop_strides(const struct gyr_loop_config *cfg, const struct gyr_discrete d[GYR_LOOP_CHANNELS],
		     struct gyr_loop_strides *st);
void gyr_loop_swap_design(struct gyr_loop *lp, const struct gyr_loop_config *cfg,
			  const struct gyr_discrete d[GYR_LOOP_CHANNELS],
			  const struct gyr_loop_strides *strides);

/* One received frame at now_ns (monotonic). Returns the decode result
 * (0 or a GYR_CAN_E* code) so the caller may log it. */
int gyr_loop_rx(struct gyr_loop *lp, const struct gyr_can_frame *f, uint64_t now_ns);

/* The frames that follow a SYNC in the batch that carried it belong to
 * the next cycle (sync mode): they wait here until then. */
#define GYR_LOOP_CARRY_MAX 16u
struct gyr_loop_carry {
	struct gyr_can_frame f[GYR_LOOP_CARRY_MAX];
	unsigned n;
};

/* Hand f[0..n) to gyr_loop_rx at now_ns, in order.  With stop_at_sync,
 * stop at the frame after which a SYNC has been seen (lp->sync_seen) and
 * keep the frames after it in *carry (those beyond GYR_LOOP_CARRY_MAX,
 * which a batch no larger than it never has, are fed now rather than
 * lost).  Returns true when it stopped at a SYNC.  carry must be empty
 * (gyr_loop_rx_carried first). */
bool gyr_loop_rx_feed(struct gyr_loop *lp, struct gyr_loop_carry *carry,
		      const struct gyr_can_frame *f, unsigned n, uint64_t now_ns, bool stop_at_sync);

/* The frames *carry holds, fed as gyr_loop_rx_feed does (the frames after
 * another SYNC among them stay carried).  Returns true when it stopped at a
 * SYNC; false when the carry is now empty. */
bool gyr_loop_rx_carried(struct gyr_loop *lp, struct gyr_loop_carry *carry, uint64_t now_ns,
			 bool stop_at_sync);

/* What the adapters count and the STATUS frame reports: the scheduler's
 * overruns and the CAN error frames.  STATUS.overruns is the former;
 * STATUS.rx_errors (the DBC: "rejected or erroneous received frames") is
 * the latter plus every frame the loop rejected (gyr_loop_rx_rejected).
 * Call between cycles; both saturate on the wire. */
void gyr_loop_set_adapter_counts(struct gyr_loop *lp, uint64_t overruns, uint64_t rx_error_frames);

/* Frames and samples the loop rejected: unknown id, bad length, format or
 * value, repeated counter, a frozen sender's, gated, distrusted. */
uint64_t gyr_loop_rx_rejected(const struct gyr_loop_counters *n);

/* One cycle at now_ns, `periods` (>= 1; 0 counts as 1) whole periods after
 * the last one. */
void gyr_loop_step_n(struct gyr_loop *lp, uint64_t now_ns, uint32_t periods,
		     struct gyr_loop_output *out);
/* The same, one period after the last (sync mode, tests). */
void gyr_loop_step(struct gyr_loop *lp, uint64_t now_ns, struct gyr_loop_output *out);

/* Frames that say "zero current" on every channel (for a clean stop): at
 * most 2 (CORRECTION and COMMAND; or COMMAND_FD). */
#define GYR_LOOP_ZERO_FRAMES 2u
unsigned gyr_loop_zero_commands(const struct gyr_loop *lp, struct gyr_can_frame *frames);

/* Ticks between two frames of a message sent at tx_hz by a loop at rate_hz:
 * floor(rate_hz / tx_hz), at least 1 (never slower than asked; the rate
 * achieved is rate_hz / every).  1 on bad arguments. */
unsigned gyr_loop_tx_every(double rate_hz, double tx_hz);
/* Whether a message sent every `every` ticks goes out on tick `tick`: tick
 * is a multiple of every (every 0 counts as 1).  Its sequence counter on
 * that tick is tick / every (mod 2^bits): +1 per frame. */
bool gyr_loop_tx_due(unsigned every, uint64_t tick);

/* ---- bus load: every frame on the bus, worst-case stuffing ---------------- */

#define GYR_LOOP_BUS_WARN 0.60  /* gyrod warns above this share of the bus */
#define GYR_LOOP_BUS_MAX  0.90  /* and refuses to start above this */
#define GYR_LOOP_BUS_ROWS 10u

struct gyr_loop_bus_row {
	const char *name;       /* the DBC message name */
	double frames_per_s;
	double frame_s;         /* worst-case time of one frame, s */
	double load;            /* frames_per_s * frame_s: share of the bus */
};

struct gyr_loop_bus {
	struct gyr_loop_bus_row row[GYR_LOOP_BUS_ROWS];
	unsigned n;
	double load;            /* the sum: share of the bus (1 = full) */
	double bits_per_cycle;  /* classic: worst-case bits per loop period
	                           (at the nominal rate; FD data bits counted at
	                           nominal_bps / data_bps) */
};

/* The configured traffic, frame by frame: the sensor block's SENSOR_j (or
 * SENSOR_FD) each period, SYNC each period in sync mode, gyrod's COMMAND
 * (or COMMAND_FD) each period and CORRECTION (classic), RATE, ACCEL,
 * STATUS at their rates, each frame at its worst case (gyr_can_message_time_s).
 * nominal_bps: the bus (arbitration) bit rate; data_bps: FD's data phase.
 * 0, or GYR_EINVAL (NULL, rates not > 0). */
int gyr_loop_bus_load(const struct gyr_loop_config *cfg, bool sync, double nominal_bps,
		      double data_bps, struct gyr_loop_bus *b);

#endif
