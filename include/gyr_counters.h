/*
 * gyr_counters.h - every counter gyrod publishes, listed once.
 *
 * GYR_COUNTERS(X, XC) lists the counters of GYROD_HEALTH (health_t.lcm,
 * in its field order), one per line:
 *   X(src, rej, name, unit, who, meaning)    a scalar
 *   XC(src, rej, name, unit, who, meaning)   one per channel (GYR_LOOP_CHANNELS)
 * src:  LOOP  - a field of struct gyr_loop_counters of the same name (copied
 *               by gyr_counters_from_loop);
 *       DEC   - a field of its dec (struct gyr_can_rx_counts: the decoder's
 *               outcomes, counted once by gyr_can_decode_counted);
 *       D     - the daemon's (adapters, link, reload, logging, notify),
 *               filled by gyrod (gyrod_counters, src/gyrod_cycle.c).
 * rej:  1 - a rejected received frame: summed by gyr_loop_rx_rejected into
 *           STATUS.rx_errors and the STATUS= text; 0 otherwise.
 * name: the health_t field, the key in the summary's "counters" object.
 * unit, who (what increments it), meaning: docs/lcm.md's table.
 *
 * The HEALTH fill (gyr_telemetry_fill_counters), the summary's "counters"
 * object, the STATUS sums and test_counters (which parses
 * lcmtypes/health_t.lcm against this list) all come from here.  Adding a
 * counter: one line here, the field in health_t.lcm at the same place, and
 * for a D counter its line in gyrod_counters.  Not in the list: the LCM
 * publisher's own block at the end of health_t (lcm_* per channel, and the
 * own log's log_*), which the publisher's thread fills
 * (gyr_lcm_pub_fill_health) from the counters it keeps.
 */
#ifndef GYR_COUNTERS_H
#define GYR_COUNTERS_H

#include <stdint.h>

#include "gyr_loop.h"

#define GYR_COUNTERS(X, XC) \
	X(LOOP, 0, ticks, "cycles", "gyr_loop_step", "loop cycles") \
	X(DEC, 0, rx_frames, "frames", "gyr_can_decode_counted", "frames received and decoded") \
	X(LOOP, 0, rx_samples, "samples", "gyr_loop_rx", "sensor samples accepted") \
	X(LOOP, 0, rx_sync, "frames", "gyr_loop_rx", "SYNC frames") \
	X(DEC, 1, rx_unknown_id, "frames", "gyr_can_decode_counted", "rejected: identifier of no message") \
	X(DEC, 1, rx_bad_len, "frames", "gyr_can_decode_counted", "rejected: wrong payload length") \
	X(DEC, 1, rx_bad_format, "frames", "gyr_can_decode_counted", "rejected: FD flag wrong for the message") \
	X(DEC, 1, rx_bad_value, "frames", "gyr_can_decode_counted", "rejected: value out of range") \
	X(LOOP, 1, rx_seq_repeat, "frames", "gyr_loop_rx", "rejected: repeated sequence counter") \
	X(LOOP, 0, rx_seq_jump, "frames", "gyr_loop_rx", "accepted after a counter jump (lost frames)") \
	X(LOOP, 0, rx_ignored, "frames", "gyr_loop_rx", "valid frames not for gyrod") \
	X(LOOP, 0, rx_superseded, "samples", "gyr_loop_rx", "samples replaced by a newer one before use") \
	X(LOOP, 1, rx_stuck, "samples", "gyr_loop_rx", "rejected: a frozen sender's repeats (stuck_after_s)") \
	XC(LOOP, 0, stale_ticks, "ticks", "gyr_loop_step", "ticks without a fresh sample") \
	XC(LOOP, 0, dead_ticks, "ticks", "gyr_loop_step", "ticks with the command zeroed (no data)") \
	XC(LOOP, 0, saturated_ticks, "ticks", "gyr_loop_step", "ticks with a saturated command") \
	XC(LOOP, 0, observer_restarts, "restarts", "gyr_loop_step", "observer restarts after no data") \
	XC(LOOP, 0, observer_divergences, "restarts", "gyr_loop_step", "restarts from the measurement after a divergence") \
	X(LOOP, 0, tx_saturated_signals, "signals", "gyr_loop_step", "encoder clamps on output frames") \
	X(LOOP, 0, periods_skipped, "periods", "gyr_loop_step", "periods the loop did not run (the observers coasted them)") \
	X(LOOP, 0, supervisor_trips, "events", "gyr_loop_step", "times the timing supervisor went to safe output") \
	X(LOOP, 0, safe_ticks, "ticks", "gyr_loop_step", "ticks at safe output (zero current: timing untrusted)") \
	X(LOOP, 1, rx_gated, "samples", "gyr_loop_rx", "rejected: innovation beyond the gate") \
	X(LOOP, 1, rx_distrusted, "samples", "gyr_loop_rx", "rejected: counter jump while the channel is untrusted") \
	XC(LOOP, 0, untrusted_ticks, "ticks", "gyr_loop_step", "ticks with the channel's data untrusted (zero current)") \
	X(LOOP, 0, icorr_clamped, "ticks x channels", "gyr_loop_step (gyr_comp)", "correction currents clamped to icorr_max_A (circuit mode)") \
	X(D, 0, tx_frames, "frames", "gyrod send (gyr_socketcan_tx_count)", "frames sent") \
	X(D, 0, tx_other, "frames", "gyrod send (gyr_socketcan_tx_count)", "send failures other than a full queue and the link down") \
	X(D, 0, tx_enobufs, "frames", "gyrod send (gyr_socketcan_tx_count)", "sends refused with ENOBUFS/EAGAIN (TX queue full)") \
	X(D, 0, tx_netdown, "frames", "gyrod send (gyr_socketcan_tx_count)", "sends refused because the link was down") \
	X(D, 0, rx_overflow, "frames", "CAN port (SO_RXQ_OVFL)", "frames the kernel dropped from the RX queue") \
	X(D, 0, rx_error_frames, "frames", "CAN port", "CAN error frames received") \
	X(D, 0, rx_busoff, "frames", "CAN port", "of which reported bus-off (CAN_ERR_BUSOFF)") \
	X(D, 0, rx_malformed, "reads", "CAN port", "reads of neither a CAN nor a CAN FD frame") \
	X(D, 0, rx_netdown, "calls", "gyrod drain", "receive calls that found the link down") \
	X(D, 0, rx_other_errors, "calls", "gyrod drain", "receive calls that failed otherwise") \
	X(D, 0, overruns, "cycles", "gyr_sched", "loop deadlines missed") \
	X(D, 0, sync_timeouts, "events", "gyrod wait_for_sync", "sync mode: sync_timeout_s without a SYNC (the daemon stops)") \
	X(D, 0, link_down_events, "events", "gyr_link", "up -> down transitions") \
	X(D, 0, link_recoveries, "events", "gyr_link", "down -> up transitions") \
	X(D, 0, link_reopens, "events", "gyr_link", "socket reopened on a re-created interface") \
	X(D, 0, link_reopen_failures, "events", "gyr_link", "reopen attempts that failed") \
	X(D, 0, link_down_us, "us", "gyr_link", "total time down, the current outage included") \
	X(D, 0, reloads_applied, "reloads", "gyrod cycle", "SIGHUP reloads applied between two cycles") \
	X(D, 0, reloads_refused, "reloads", "gyrod helper thread", "SIGHUP reloads refused (invalid file, or a key that needs a restart)") \
	X(D, 0, rt_log_dropped, "messages", "gyrod_rt_log", "messages of the real-time thread dropped (queue full)") \
	X(D, 0, notify_failed, "datagrams", "gyr_notify", "systemd notifications that could not be sent")

/* The values, one field per counter. */
#define GYR_COUNTERS_FIELD_(src, rej, name, unit, who, meaning) uint64_t name;
#define GYR_COUNTERS_FIELD_CH_(src, rej, name, unit, who, meaning) uint64_t name[GYR_LOOP_CHANNELS];
struct gyr_counters {
	GYR_COUNTERS(GYR_COUNTERS_FIELD_, GYR_COUNTERS_FIELD_CH_)
};

/* One row of the list, for code that walks it (tests, docs). */
struct gyr_counter_info {
	const char *name, *unit, *who, *meaning;
	unsigned channels; /* 1, or GYR_LOOP_CHANNELS */
	int from_loop;     /* src LOOP */
	int rejected;      /* rej */
};

#define GYR_COUNTERS_INFO_(src, rej, name, unit, who, meaning) \
	{ #name, unit, who, meaning, 1u, GYR_COUNTERS_SRC_##src, rej },
#define GYR_COUNTERS_INFO_CH_(src, rej, name, unit, who, meaning) \
	{ #name, unit, who, meaning, GYR_LOOP_CHANNELS, GYR_COUNTERS_SRC_##src, rej },
#define GYR_COUNTERS_SRC_LOOP 1
#define GYR_COUNTERS_SRC_D 0
#define GYR_COUNTERS_SRC_DEC 1

/* The list as a table: GYR_COUNTERS_N rows, in health_t's order. */
#define GYR_COUNTERS_TABLE { GYR_COUNTERS(GYR_COUNTERS_INFO_, GYR_COUNTERS_INFO_CH_) }
#define GYR_COUNTERS_ONE_(src, rej, name, unit, who, meaning) +1
#define GYR_COUNTERS_N (0 GYR_COUNTERS(GYR_COUNTERS_ONE_, GYR_COUNTERS_ONE_))


/*
 * gyrosim's summary counters, in its summary's order, one per line:
 *   S(when, name)                         a counter of GYR_COUNTERS above: the
 *                                         same meaning, counted by the same code
 *   X(when, name, unit, who, meaning)     gyrosim's own
 * when: ALL, LOCK (lockstep only), RT (realtime only).  gyrosim fills a
 * struct gyr_sim_counters (sim_counters in sim/gyrosim.c) and writes every
 * row of its mode; test_counters checks each S row against GYR_COUNTERS.
 */
#define GYR_SIM_COUNTERS(S, X) \
	S(ALL, rx_frames) \
	X(ALL, command_frames, "frames", "gyrosim handle_frame", "COMMAND / COMMAND_FD frames taken") \
	X(ALL, correction_frames, "frames", "gyrosim handle_frame", "CORRECTION frames taken") \
	X(ALL, command_repeats, "frames", "gyrosim handle_frame", "commands whose counter equals the last accepted one") \
	X(ALL, commands_not_valid, "commands", "gyrosim handle_frame", "accepted commands without the VALID flag") \
	X(ALL, rx_decode_errors, "frames", "gyr_can_decode_counted", "rx_unknown_id + rx_bad_len + rx_bad_format + rx_bad_value") \
	S(ALL, rx_unknown_id) \
	S(ALL, rx_bad_len) \
	S(ALL, rx_bad_format) \
	S(ALL, rx_bad_value) \
	X(ALL, rx_wrong_kind, "frames", "gyrosim handle_frame", "decodable, but not a command gyrosim expects") \
	S(ALL, rx_netdown) \
	S(ALL, rx_other_errors) \
	S(ALL, rx_error_frames) \
	S(ALL, rx_busoff) \
	S(ALL, rx_malformed) \
	S(ALL, rx_overflow) \
	S(ALL, tx_frames) \
	S(ALL, tx_other) \
	S(ALL, tx_enobufs) \
	S(ALL, tx_netdown) \
	X(ALL, tx_encode_errors, "frames", "gyrosim send_sync", "SYNC frames that could not be encoded") \
	S(ALL, tx_saturated_signals) \
	X(LOCK, command_sets, "ticks", "gyrosim lockstep", "complete command sets") \
	X(LOCK, command_timeouts, "ticks", "gyrosim lockstep", "ticks whose command set did not complete in time") \
	X(LOCK, command_partial_timeouts, "ticks", "gyrosim lockstep", "of those, with some channels") \
	X(LOCK, command_late, "frames", "gyrosim lockstep", "command frames of an earlier tick, discarded before a SYNC") \
	X(LOCK, handshake_syncs, "frames", "gyrosim lockstep", "tick-0 SYNCs sent until gyrod answered") \
	X(LOCK, sync_retries, "frames", "gyrosim send_sync", "SYNCs sent again after a full TX queue (ENOBUFS/EAGAIN)") \
	X(RT, ticks_without_new_command, "ticks", "gyrosim realtime", "I/O ticks without any new command") \
	S(RT, overruns) \
	X(RT, catchup_ticks, "ticks", "gyrosim realtime", "ticks integrated without I/O (catching up; flagged in the truth's sent column)") \
	X(RT, stalls, "events", "gyrosim realtime", "wake-ups that found ticks to catch up") \
	X(RT, longest_stall_ticks, "ticks", "gyrosim realtime", "the most ticks caught up at one wake-up")

#define GYR_SIM_COUNTERS_S_(when, name) uint64_t name;
#define GYR_SIM_COUNTERS_X_(when, name, unit, who, meaning) uint64_t name;
struct gyr_sim_counters {
	GYR_SIM_COUNTERS(GYR_SIM_COUNTERS_S_, GYR_SIM_COUNTERS_X_)
};

/* gyrosim's rows as a table: shared rows have unit, who and meaning NULL
 * (they are GYR_COUNTERS's). */
struct gyr_sim_counter_info {
	const char *name, *unit, *who, *meaning;
	char when; /* 'A' all, 'L' lockstep, 'R' realtime */
};
#define GYR_SIM_WHEN_ALL 'A'
#define GYR_SIM_WHEN_LOCK 'L'
#define GYR_SIM_WHEN_RT 'R'
#define GYR_SIM_COUNTERS_INFO_S_(when, name) { #name, NULL, NULL, NULL, GYR_SIM_WHEN_##when },
#define GYR_SIM_COUNTERS_INFO_X_(when, name, unit, who, meaning) \
	{ #name, unit, who, meaning, GYR_SIM_WHEN_##when },
#define GYR_SIM_COUNTERS_TABLE \
	{ GYR_SIM_COUNTERS(GYR_SIM_COUNTERS_INFO_S_, GYR_SIM_COUNTERS_INFO_X_) }

/* The loop's counters (the LOOP rows) into c; the D rows untouched. */
void gyr_counters_from_loop(struct gyr_counters *c, const struct gyr_loop_counters *n);

/* The sum of the rej rows of the loop's counters (gyr_loop_rx_rejected). */
uint64_t gyr_counters_rejected(const struct gyr_loop_counters *n);

#endif
