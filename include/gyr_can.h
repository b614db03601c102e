/*
 * gyr_can.h - CAN protocol of gyrod (pure codec, no I/O).
 *
 * gyrod talks to a sensor block of three gyro/motor pairs ("channels"
 * j = 0, 1, 2) and reports corrected rates to the vehicle.  This module
 * converts between plain C structs holding physical values (SI units) and
 * CAN frames (struct gyr_can_frame, a neutral frame type; the SocketCAN
 * adapter converts it to/from struct can_frame / struct canfd_frame).
 *
 * One static const table of messages and signals (see gyr_can_message())
 * drives the encoder, the decoder and the DBC text produced by
 * gyr_can_dbc_write(); the committed file can/gyrod.dbc is that text.
 * docs/can-protocol.md describes every message.
 *
 * Signal rules (apply to every message):
 *   - all signals are little-endian (Intel, DBC "@1"), start bit = LSB;
 *   - raw = round((physical - offset) / scale); physical = raw * scale + offset;
 *   - encoding SATURATES to the signal's [min, max] (which, for all numeric
 *     signals, is exactly the raw range of the bit field); it never wraps;
 *   - NaN encodes as raw 0 (physical 0), +Inf as max, -Inf as min; every
 *     clamped or NaN signal is counted in the encoder's return value;
 *   - the sequence counters are the only fields that wrap: an encoder
 *     stores counter mod 2^bits (u8: mod 256, u4: mod 16), never counted
 *     as saturation.
 *
 * Thread safety: all functions are reentrant; no state besides what the
 * caller passes in.  No dynamic memory.
 */
#ifndef GYR_CAN_H
#define GYR_CAN_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "gyr_err.h"

#ifdef __cplusplus
extern "C" {
#endif

/* ---- constants --------------------------------------------------------- */

#define GYR_CAN_CHANNELS 3u    /* gyro/motor pairs in the sensor block */
#define GYR_CAN_MAX_ID 0x7FFu  /* 11-bit (base format) identifiers only */
#define GYR_CAN_MAX_DATA 64u   /* CAN FD maximum payload, bytes */
#define GYR_CAN_CLASSIC_LEN 8u /* payload of every classic data message */
#define GYR_CAN_FD_LEN 24u     /* payload of SENSOR_FD / COMMAND_FD */

/* Protocol version: the DBC's VERSION string ("gyrod-can-2") and its
 * ProtocolVersion attribute.  2: COMMAND packs the three channels' stator
 * currents into one classic frame, CORRECTION carries the correction
 * currents, RATE's LSB is 2.5e-6 rad/s; RATE, ACCEL, STATUS and
 * CORRECTION go out at their own rates (docs/can-protocol.md). */
#define GYR_CAN_PROTOCOL_VERSION_N 2 /* bare, for the DBC text */
#define GYR_CAN_PROTOCOL_VERSION 2u

/* Default identifiers (gyr_can_ids_default()). SENSOR_j: channel j adds j. */
#define GYR_CAN_ID_SYNC 0x080u
#define GYR_CAN_ID_SENSOR0 0x100u
#define GYR_CAN_ID_SENSOR_FD 0x108u
#define GYR_CAN_ID_COMMAND 0x110u
#define GYR_CAN_ID_CORRECTION 0x111u
#define GYR_CAN_ID_COMMAND_FD 0x118u
#define GYR_CAN_ID_RATE 0x120u
#define GYR_CAN_ID_ACCEL 0x121u
#define GYR_CAN_ID_STATUS 0x122u

/* Counter moduli for gyr_can_seq_check(). */
#define GYR_CAN_SEQ_MOD_U8 256u /* SYNC, SENSOR, COMMAND_FD, STATUS */
#define GYR_CAN_SEQ_MOD_U4 16u  /* COMMAND, CORRECTION, RATE, ACCEL */

/* COMMAND flags (struct gyr_can_command.flags): 3 bits per channel in
 * COMMAND; in COMMAND_FD bits 3..7 are reserved, 0. */
#define GYR_CAN_CMD_VALID 0x01u     /* channel valid / active */
#define GYR_CAN_CMD_SATURATED 0x02u /* command was limited */
#define GYR_CAN_CMD_DEGRADED 0x04u  /* channel runs in degraded mode */

/* STATUS per-channel fault bits (struct gyr_can_status.ch_flags[j]).
 */
#define GYR_CAN_CH_STALE 0x01u     /* no fresh SENSOR frame this period */
#define GYR_CAN_CH_REJECTED 0x02u  /* a frame was rejected in the last period */
#define GYR_CAN_CH_OBS_RESET 0x04u /* observer was reset */
#define GYR_CAN_CH_SATURATED 0x08u /* command or estimate saturated */
#define GYR_CAN_CH_NO_DATA 0x10u   /* no data: never received, or none for hold_max_s */
#define GYR_CAN_CH_UNTRUSTED 0x20u /* the sensor's data is not trusted: zero current */
#define GYR_CAN_CH_SAFE 0x40u      /* the loop's timing is not trusted: zero current */
#define GYR_CAN_CH_EXCITE 0x80u    /* identification excitation added to the command */

/* STATUS.state values; decode rejects larger values (GYR_CAN_EBAD_VALUE). */
enum gyr_can_state {
	GYR_CAN_STATE_INIT = 0,
	GYR_CAN_STATE_RUN = 1,
	GYR_CAN_STATE_DEGRADED = 2,
	GYR_CAN_STATE_FAULT = 3
};

/* Error codes (all negative; 0 is success): the codec's block of
 * gyr_err.h's one family. */
#define GYR_CAN_EINVAL (GYR_E_CAN_BASE - 1)      /* NULL pointer, channel > 2, bad argument */
#define GYR_CAN_EUNKNOWN_ID (GYR_E_CAN_BASE - 2) /* frame id matches no message */
#define GYR_CAN_EBAD_LEN (GYR_E_CAN_BASE - 3)    /* payload length differs from the message's */
#define GYR_CAN_EBAD_FORMAT (GYR_E_CAN_BASE - 4) /* FD flag does not match the message */
#define GYR_CAN_EBAD_VALUE (GYR_E_CAN_BASE - 5)  /* a raw value outside the signal's [min,max] */
#define GYR_CAN_EID_RANGE (GYR_E_CAN_BASE - 6)   /* an identifier > 0x7FF */
#define GYR_CAN_EID_DUP (GYR_E_CAN_BASE - 7)     /* two messages share one identifier */

/* ---- frames and identifiers ---------------------------------------------- */

/* Neutral CAN frame.  id: 11-bit identifier (0..0x7FF).  len: payload bytes
 * (classic 0..8; FD 0..8,12,16,20,24,32,48,64).  fd: true for a CAN FD frame.
 * Encoders zero data[len..63]. */
struct gyr_can_frame {
	uint32_t id;
	uint8_t len;
	bool fd;
	uint8_t data[GYR_CAN_MAX_DATA];
};

/* Identifier assignment.  Every function taking `const struct gyr_can_ids *`
 * accepts NULL meaning the defaults. */
struct gyr_can_ids {
	uint32_t sync;
	uint32_t sensor[GYR_CAN_CHANNELS];
	uint32_t sensor_fd;
	uint32_t command;
	uint32_t correction;
	uint32_t command_fd;
	uint32_t rate;
	uint32_t accel;
	uint32_t status;
};

/* Fill *ids with the default identifiers (0x080, 0x100+j, 0x108, 0x110,
 * 0x111, 0x118, 0x120, 0x121, 0x122).  NULL is ignored. */
void gyr_can_ids_default(struct gyr_can_ids *ids);

/* 0 if every id is <= 0x7FF and all 11 ids are distinct;
 * GYR_CAN_EINVAL (NULL), GYR_CAN_EID_RANGE, or GYR_CAN_EID_DUP. */
int gyr_can_ids_validate(const struct gyr_can_ids *ids);

/* ---- message payloads (physical values, SI units) ------------------------ */

/* SENSOR_j (SENSORBLOCK -> GYROD). */
struct gyr_can_sensor {
	double tr_current_A; /* torque-rebalance current, 1e-9 A, -2.147483648..2.147483647 */
	double gamma_rad;    /* rotor hunting angle, 1e-7 rad, -0.8388608..0.8388607 */
	uint8_t counter;     /* sequence counter, mod 256 */
};

/* One channel's command (GYROD -> SENSORBLOCK).  COMMAND (classic, the
 * three channels in one frame): stator 4e-5 A, -2.62144..2.6214, flags 3
 * bits, one counter mod 16 (channel 0's; the correction is not in it: it
 * goes in CORRECTION).  COMMAND_FD: stator 1e-6 A, -8.388608..8.388607,
 * correction 1e-9 A, -0.008388608..0.008388607, counter mod 256 each. */
struct gyr_can_command {
	double stator_current_A;     /* motor control current I */
	double correction_current_A; /* torque-sensor extra winding (COMMAND_FD only) */
	uint8_t flags;               /* GYR_CAN_CMD_* */
	uint8_t counter;             /* sequence counter */
};

/* RATE: v[] = w_xi, w_eta, w_zeta in rad/s (2.5e-6, -1.31072..1.3107175).
 * ACCEL: v[] = dw_xi, dw_eta, dw_zeta in rad/s^2 (1e-3, -524.288..524.287).
 * CORRECTION: v[j] = channel j's correction current in A (1e-8,
 * -0.00524288..0.00524287).
 * counter: 4 bits on the wire; encode stores counter mod 16. */
struct gyr_can_vec3 {
	double v[3];
	uint8_t counter;
};

/* STATUS (GYROD -> VEHICLE). */
struct gyr_can_status {
	uint8_t state;                      /* enum gyr_can_state; encode clamps > 3 to 3 */
	uint8_t ch_flags[GYR_CAN_CHANNELS]; /* GYR_CAN_CH_* */
	uint32_t overruns;                  /* u16 on the wire, encode saturates at 65535 */
	uint32_t rx_errors;                 /* u8 on the wire, encode saturates at 255 */
	uint8_t counter;                    /* sequence counter, mod 256 */
};

enum gyr_can_kind {
	GYR_CAN_UNKNOWN = 0,
	GYR_CAN_SYNC,
	GYR_CAN_SENSOR,
	GYR_CAN_SENSOR_FD,
	GYR_CAN_COMMAND,
	GYR_CAN_COMMAND_FD,
	GYR_CAN_CORRECTION,
	GYR_CAN_RATE,
	GYR_CAN_ACCEL,
	GYR_CAN_STATUS
};

/* Decoded message.  channel: 0..2 for SENSOR, 0 otherwise.
 * The union member in use follows kind. */
struct gyr_can_msg {
	enum gyr_can_kind kind;
	unsigned channel;
	union {
		uint8_t sync_counter;                              /* GYR_CAN_SYNC */
		struct gyr_can_sensor sensor;                      /* GYR_CAN_SENSOR */
		struct gyr_can_sensor sensor_fd[GYR_CAN_CHANNELS]; /* GYR_CAN_SENSOR_FD */
		/* GYR_CAN_COMMAND (correction_current_A 0: not carried) and
		 * GYR_CAN_COMMAND_FD */
		struct gyr_can_command commands[GYR_CAN_CHANNELS];
		struct gyr_can_vec3 correction; /* GYR_CAN_CORRECTION */
		struct gyr_can_vec3 rate;       /* GYR_CAN_RATE */
		struct gyr_can_vec3 accel;      /* GYR_CAN_ACCEL */
		struct gyr_can_status status;   /* GYR_CAN_STATUS */
	} u;
};

/* ---- encoders --------------------------------------------------------------
 * ids: NULL = defaults.  Each fills *out completely (id, len, fd, data).
 * Return: 0 = all signals exact within range; > 0 = number of signals that
 * were saturated to min/max or were NaN (encoded as 0); negative:
 * GYR_CAN_EINVAL (NULL pointer, ch > 2) or GYR_CAN_EID_RANGE (id > 0x7FF).
 * On a negative return *out is unspecified. */
int gyr_can_encode_sync(const struct gyr_can_ids *ids, uint8_t counter, struct gyr_can_frame *out);
int gyr_can_encode_sensor(const struct gyr_can_ids *ids, unsigned ch,
			  const struct gyr_can_sensor *s, struct gyr_can_frame *out);
/* s[0..2] = channels 0..2, packed at byte offsets 0, 8, 16 of a 24-byte FD frame. */
int gyr_can_encode_sensor_fd(const struct gyr_can_ids *ids,
			     const struct gyr_can_sensor s[GYR_CAN_CHANNELS],
			     struct gyr_can_frame *out);
/* c[0..2] = channels 0..2 in one classic frame: stator currents and flags
 * (correction_current_A is not carried: gyr_can_encode_correction), the
 * counter is c[0].counter mod 16. */
int gyr_can_encode_command(const struct gyr_can_ids *ids,
			   const struct gyr_can_command c[GYR_CAN_CHANNELS],
			   struct gyr_can_frame *out);
int gyr_can_encode_correction(const struct gyr_can_ids *ids, const struct gyr_can_vec3 *ic,
			      struct gyr_can_frame *out);
int gyr_can_encode_command_fd(const struct gyr_can_ids *ids,
			      const struct gyr_can_command c[GYR_CAN_CHANNELS],
			      struct gyr_can_frame *out);
int gyr_can_encode_rate(const struct gyr_can_ids *ids, const struct gyr_can_vec3 *r,
			struct gyr_can_frame *out);
int gyr_can_encode_accel(const struct gyr_can_ids *ids, const struct gyr_can_vec3 *a,
			 struct gyr_can_frame *out);
int gyr_can_encode_status(const struct gyr_can_ids *ids, const struct gyr_can_status *st,
			  struct gyr_can_frame *out);

/* ---- decoder ---------------------------------------------------------------
 * Classify and decode any frame.  ids: NULL = defaults (if ids has
 * duplicates, the first message in table order wins; validate first).
 * Return: 0 ok; GYR_CAN_EINVAL (NULL); GYR_CAN_EUNKNOWN_ID (out->kind =
 * GYR_CAN_UNKNOWN); GYR_CAN_EBAD_FORMAT (fd flag differs from the message's);
 * GYR_CAN_EBAD_LEN (len differs from the message's exact length);
 * GYR_CAN_EBAD_VALUE (a raw value outside the signal's [min,max], currently
 * only STATUS.state > 3; *out is fully decoded anyway).  On the other errors
 * out->kind/channel identify the message if the id was known, the payload
 * is zeroed. */
/* Received frames by what the decoder made of them: counted in one place
 * (gyr_can_decode_counted) for every program (gyr_loop for gyrod, gyrosim). */
struct gyr_can_rx_counts {
    uint64_t rx_frames;      /* every frame decoded */
    uint64_t rx_unknown_id;  /* GYR_CAN_EUNKNOWN_ID */
    uint64_t rx_bad_len;     /* GYR_CAN_EBAD_LEN */
    uint64_t rx_bad_format;  /* GYR_CAN_EBAD_FORMAT */
    uint64_t rx_bad_value;   /* GYR_CAN_EBAD_VALUE, and any other error */
};

/* gyr_can_decode, the outcome counted in *n (frames, and the error's class). */
int gyr_can_decode_counted(const struct gyr_can_ids *ids, const struct gyr_can_frame *f,
                           struct gyr_can_msg *out, struct gyr_can_rx_counts *n);

/* The frames *n counts as refused by the decoder. */
uint64_t gyr_can_rx_rejected(const struct gyr_can_rx_counts *n);

int gyr_can_decode(const struct gyr_can_ids *ids, const struct gyr_can_frame *f,
		   struct gyr_can_msg *out);

/* ---- sequence counters ----------------------------------------------------- */

struct gyr_can_seq_state {
	bool valid;   /* false: nothing received yet (or after a bad argument) */
	uint8_t last; /* last counter value seen */
};

enum gyr_can_seq {
	GYR_CAN_SEQ_FIRST,  /* first counter after reset: accepted, no reference */
	GYR_CAN_SEQ_OK,     /* counter == (last + 1) mod modulus (255 -> 0 is OK) */
	GYR_CAN_SEQ_REPEAT, /* counter == last (duplicate / stuck sender) */
	GYR_CAN_SEQ_JUMP    /* anything else: frames lost or reordered */
};

/* Reset to "nothing received".  NULL is ignored.  A zero-initialised
 * struct is equally a reset state. */
void gyr_can_seq_reset(struct gyr_can_seq_state *st);

/* Compare counter with the previous one and remember it.  modulus: 2..256
 * (GYR_CAN_SEQ_MOD_U8 or GYR_CAN_SEQ_MOD_U4).  After a JUMP the new value is
 * the reference (resynchronise).  Bad arguments (NULL st, modulus out of
 * 2..256, counter >= modulus) return GYR_CAN_SEQ_JUMP and reset *st. */
enum gyr_can_seq gyr_can_seq_check(struct gyr_can_seq_state *st, uint8_t counter, unsigned modulus);

/* ---- message table (read-only) -------------------------------------------- */

struct gyr_can_signal {
	const char *name;    /* DBC signal name */
	uint16_t start_bit;  /* LSB position, Intel numbering (byte*8 + bit) */
	uint8_t bit_len;     /* 1..32 */
	bool is_signed;      /* two's complement */
	bool wraps;          /* sequence counter: encoded mod 2^bit_len, never saturated */
	double scale;        /* physical per raw LSB (DBC factor) */
	double offset;       /* physical at raw 0 */
	double min, max;     /* physical range; encode saturates to it */
	const char *unit;    /* "" if dimensionless */
	const char *comment; /* DBC CM_ text (no double quotes) */
	const char *const *value_names; /* NULL, or names of raw 0, 1, ...
                                       (NULL-terminated), DBC VAL_ */
	int64_t raw_min, raw_max;       /* raw limits: round((min|max - offset) / scale),
                                   the bit field's range for counters */
};

struct gyr_can_message_desc {
	const char *name; /* DBC message name, e.g. "SENSOR_1" */
	enum gyr_can_kind kind;
	uint8_t channel; /* 0..2 for SENSOR, else 0 */
	uint32_t default_id;
	uint8_t len;             /* payload bytes */
	bool fd;                 /* CAN FD frame */
	const char *transmitter; /* DBC node */
	const char *receivers;   /* DBC node list, comma separated */
	const char *comment;
	size_t signal_count;
	const struct gyr_can_signal *signals;
};

/* Number of messages in the table (11: SYNC, SENSOR_0..2, SENSOR_FD,
 * COMMAND, CORRECTION, COMMAND_FD, RATE, ACCEL, STATUS, in that order). */
size_t gyr_can_message_count(void);
/* Message i (0 .. count-1), or NULL. */
const struct gyr_can_message_desc *gyr_can_message(size_t i);
/* The table entry for kind/channel (channel ignored unless SENSOR),
 * or NULL (GYR_CAN_UNKNOWN, channel > 2). */
const struct gyr_can_message_desc *gyr_can_message_find(enum gyr_can_kind kind, unsigned channel);
/* The identifier of message m under ids (NULL = defaults); m NULL -> 0. */
uint32_t gyr_can_message_id(const struct gyr_can_ids *ids, const struct gyr_can_message_desc *m);

/* Static string for a kind, e.g. "SENSOR"; never NULL. */
const char *gyr_can_kind_name(enum gyr_can_kind kind);
/* Static message for 0 or a GYR_CAN_E* code; never NULL. */
const char *gyr_can_strerror(int err);

/* ---- DBC -------------------------------------------------------------------- */

/* Format the complete DBC (default ids) into buf, snprintf-style: writes at
 * most cap bytes including a terminating NUL (if cap > 0) and returns the
 * length of the full text excluding the NUL (so a return >= cap means
 * truncation).  buf may be NULL when cap is 0.  Output does not depend on
 * the locale. */
size_t gyr_can_dbc_write(char *buf, size_t cap);
/* The same with the identifiers ids (NULL = defaults: gyr_can_dbc_write). */
size_t gyr_can_dbc_write_ids(const struct gyr_can_ids *ids, char *buf, size_t cap);

/* The held currents a decoded message sets: COMMAND sets stator_A[j],
 * COMMAND_FD stator_A[j] and correction_A[j], CORRECTION correction_A[j],
 * for every channel.  Returns the number of arrays set (0 for any other
 * kind, or NULL arguments). */
unsigned gyr_can_msg_currents(const struct gyr_can_msg *m, double stator_A[GYR_CAN_CHANNELS],
			      double correction_A[GYR_CAN_CHANNELS]);

/* Worst-case time on the bus of one frame of message m, s: classic frames
 * gyr_can_frame_bits_worst(len) / nominal_bps, FD frames
 * gyr_can_fd_frame_time_s(len, nominal_bps, data_bps).  Negative on bad
 * arguments (m NULL, a rate not > 0 where needed). */
double gyr_can_message_time_s(const struct gyr_can_message_desc *m, double nominal_bps,
			      double data_bps);

/* ---- bus load helpers ------------------------------------------------------ */

/* Exact worst-case length in bits of a classic CAN base-format (11-bit id)
 * data frame with len (0..8) payload bytes, including bit stuffing, the
 * 7-bit EOF and 3-bit intermission:
 *   47 + 8*len + floor((34 + 8*len - 1) / 4)    (len 8 -> 135 bits)
 * Returns 0 if len > 8. */
unsigned gyr_can_frame_bits_worst(unsigned len);

/* CAN FD base-format frame, ESTIMATE of the worst case, split by bit rate
 * phase (bit-rate switching on):
 *   nominal: SOF..BRS (17) + CRC delimiter, ACK, ACK delimiter, EOF, IFS (13)
 *            + worst dynamic stuffing in SOF..BRS (4)           = 34 bits
 *   data:    ESI + DLC (5) + 8*len + stuff count (4) + CRC (17 if len <= 16,
 *            else 21) + fixed stuff bits (6 or 7)
 *            + worst dynamic stuffing floor((5 + 8*len) / 4)
 * It ignores the exact phase boundary inside the sample point and the
 * resynchronisation of stuff runs across the BRS bit. */
struct gyr_can_fd_bits {
	unsigned nominal_bits; /* at the arbitration bit rate */
	unsigned data_bits;    /* at the data bit rate */
};
/* true if len is a valid CAN FD payload length (0..8,12,16,20,24,32,48,64). */
bool gyr_can_fd_len_valid(unsigned len);
/* 0, or GYR_CAN_EINVAL (out NULL or len not a valid FD length). */
int gyr_can_fd_frame_bits_estimate(unsigned len, struct gyr_can_fd_bits *out);
/* Estimated worst-case FD frame time in seconds; bit rates in bit/s (> 0).
 * Returns a negative value on bad arguments. */
double gyr_can_fd_frame_time_s(unsigned len, double nominal_bps, double data_bps);

#ifdef __cplusplus
}
#endif

#endif /* GYR_CAN_H */
