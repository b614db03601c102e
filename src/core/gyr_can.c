/*
 * gyr_can.c - table-driven CAN codec and DBC generator (pure, no I/O).
 * See include/gyr_can.h and docs/can-protocol.md.
 */
#include "gyr_can.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* ---- the table ------------------------------------------------------------ */

/* Largest signal count of any message (COMMAND_FD: 3 x 4). */
#define MAX_SIGNALS 12u

#define NODES_GYROD "GYROD"
#define NODES_SENSOR "SENSORBLOCK"
#define NODES_VEHICLE "VEHICLE"

/* The signal tables, one signal per row: laid out by hand. */
/* clang-format off */
/* One sequence counter of bits n at start bit b. */
#define SIG_COUNTER(name, b, n, text) \
	{ name, (b), (n), false, true, 1.0, 0.0, 0.0, (double)((1u << (n)) - 1u), "", text, NULL, \
	  0, (int64_t)((1u << (n)) - 1u) }

/* Raw limits of a signed / unsigned field of n bits (the table's min and
 * max are these times the scale; test_can checks every signal). */
#define RAW_S(n) -((int64_t)1 << ((n) - 1)), ((int64_t)1 << ((n) - 1)) - 1
#define RAW_U(n) 0, ((int64_t)1 << (n)) - 1

/* SENSOR_j layout at bit offset b (0 for SENSOR_j, 64*j inside SENSOR_FD);
 * sfx is the FD name suffix, ch the comment suffix. */
#define SIGS_SENSOR(sfx, b, ch) \
	{ "tr_current" sfx, (b) + 0, 32, true, false, 1e-9, 0.0, -2.147483648, 2.147483647, "A", \
	  "Torque-rebalance current of the gyro" ch, NULL, RAW_S(32) }, \
	{ "gamma" sfx, (b) + 32, 24, true, false, 1e-7, 0.0, -0.8388608, 0.8388607, "rad", \
	  "Rotor hunting angle from the stator phase signal" ch, NULL, RAW_S(24) }, \
	SIG_COUNTER("counter" sfx, (b) + 56, 8, "Sequence counter, +1 per frame, wraps mod 256" ch)

/* COMMAND_FD's per-channel layout at bit offset b (64*j). */
#define SIGS_COMMAND(sfx, b, ch) \
	{ "stator_current" sfx, (b) + 0, 24, true, false, 1e-6, 0.0, -8.388608, 8.388607, "A", \
	  "Motor control (stator) current I" ch, NULL, RAW_S(24) }, \
	{ "correction_current" sfx, (b) + 24, 24, true, false, 1e-9, 0.0, -0.008388608, 0.008388607, \
	  "A", "Current in the extra winding of the torque sensor" ch, NULL, RAW_S(24) }, \
	{ "flags" sfx, (b) + 48, 8, false, false, 1.0, 0.0, 0.0, 255.0, "", \
	  "bit0 channel valid/active, bit1 saturated, bit2 degraded" ch, NULL, RAW_U(8) }, \
	SIG_COUNTER("counter" sfx, (b) + 56, 8, "Sequence counter, +1 per frame, wraps mod 256" ch)

static const struct gyr_can_signal sig_sync[] = {
	SIG_COUNTER("sync_counter", 0, 8, "SYNC counter, +1 per control period, wraps mod 256"),
};
static const struct gyr_can_signal sig_sensor[] = { SIGS_SENSOR("", 0, "") };
static const struct gyr_can_signal sig_sensor_fd[] = {
	SIGS_SENSOR("_0", 0, ", channel 0"), SIGS_SENSOR("_1", 64, ", channel 1"),
	SIGS_SENSOR("_2", 128, ", channel 2"),
};
/* COMMAND (classic): the three stator currents at 17 bits each, their
 * flags at 3 bits each, one counter.  LSB 4e-5 A: a tenth of the command's
 * noise at rest with the sensor block's noise (4.0e-4 A RMS, test_loop's
 * test_lsb_below_noise, docs/can-protocol.md). */
#define SIG_STATOR(j) \
	{ "stator_current_" #j, 17 * (j), 17, true, false, 4e-5, 0.0, -2.62144, 2.6214, "A", \
	  "Motor control (stator) current I, channel " #j, NULL, RAW_S(17) }
#define SIG_CMD_FLAGS(j) \
	{ "flags_" #j, 51 + 3 * (j), 3, false, false, 1.0, 0.0, 0.0, 7.0, "", \
	  "bit0 channel valid/active, bit1 saturated, bit2 degraded, channel " #j, NULL, RAW_U(3) }
static const struct gyr_can_signal sig_command[] = {
	SIG_STATOR(0), SIG_STATOR(1), SIG_STATOR(2),
	SIG_CMD_FLAGS(0), SIG_CMD_FLAGS(1), SIG_CMD_FLAGS(2),
	SIG_COUNTER("counter", 60, 4, "Sequence counter, +1 per frame, wraps mod 16"),
};
/* CORRECTION (classic): the three correction currents, LSB 1e-8 A, a tenth
 * of their noise at rest in circuit mode (1.1e-7 A RMS). */
#define SIG_ICORR(j) \
	{ "correction_current_" #j, 20 * (j), 20, true, false, 1e-8, 0.0, -0.00524288, 0.00524287, \
	  "A", "Current in the extra winding of the torque sensor, channel " #j, NULL, RAW_S(20) }
static const struct gyr_can_signal sig_correction[] = {
	SIG_ICORR(0), SIG_ICORR(1), SIG_ICORR(2),
	SIG_COUNTER("counter", 60, 4, "Sequence counter, +1 per frame, wraps mod 16"),
};
static const struct gyr_can_signal sig_command_fd[] = {
	SIGS_COMMAND("_0", 0, ", channel 0"), SIGS_COMMAND("_1", 64, ", channel 1"),
	SIGS_COMMAND("_2", 128, ", channel 2"),
};
/* int20 limits written as exact decimals: min = -2^19 * scale,
 * max = (2^19 - 1) * scale (checked by the unit test).  RATE's LSB,
 * 2.5e-6 rad/s, is under a tenth of the at-rest error it reports
 * (2.7e-5 rad/s RMS). */
static const struct gyr_can_signal sig_rate[] = {
	{ "w_xi", 0, 20, true, false, 2.5e-6, 0.0, -1.31072, 1.3107175, "rad/s",
	  "Corrected angular rate about the xi axis", NULL, RAW_S(20) },
	{ "w_eta", 20, 20, true, false, 2.5e-6, 0.0, -1.31072, 1.3107175, "rad/s",
	  "Corrected angular rate about the eta axis", NULL, RAW_S(20) },
	{ "w_zeta", 40, 20, true, false, 2.5e-6, 0.0, -1.31072, 1.3107175, "rad/s",
	  "Corrected angular rate about the zeta axis", NULL, RAW_S(20) },
	SIG_COUNTER("counter", 60, 4, "Sequence counter, +1 per frame, wraps mod 16"),
};
static const struct gyr_can_signal sig_accel[] = {
	{ "dw_xi", 0, 20, true, false, 1e-3, 0.0, -524.288, 524.287, "rad/s^2",
	  "Angular acceleration about the xi axis", NULL, RAW_S(20) },
	{ "dw_eta", 20, 20, true, false, 1e-3, 0.0, -524.288, 524.287, "rad/s^2",
	  "Angular acceleration about the eta axis", NULL, RAW_S(20) },
	{ "dw_zeta", 40, 20, true, false, 1e-3, 0.0, -524.288, 524.287, "rad/s^2",
	  "Angular acceleration about the zeta axis", NULL, RAW_S(20) },
	SIG_COUNTER("counter", 60, 4, "Sequence counter, +1 per frame, wraps mod 16"),
};

static const char *const state_names[] = { "init", "run", "degraded", "fault", NULL };

#define CH_FLAGS_TEXT ": bit0 stale, bit1 frame rejected in last period, bit2 observer reset, " \
					  "bit3 saturated, bit4 no data, bit5 untrusted data (zero current), " \
					  "bit6 safe output: loop timing untrusted (zero current), " \
					  "bit7 identification excitation on"
static const struct gyr_can_signal sig_status[] = {
	{ "state", 0, 8, false, false, 1.0, 0.0, 0.0, 3.0, "",
	  "gyrod state: 0 init, 1 run, 2 degraded, 3 fault", state_names, 0, 3 },
	{ "ch0_flags", 8, 8, false, false, 1.0, 0.0, 0.0, 255.0, "", "Channel 0 faults" CH_FLAGS_TEXT, NULL, RAW_U(8) },
	{ "ch1_flags", 16, 8, false, false, 1.0, 0.0, 0.0, 255.0, "", "Channel 1 faults" CH_FLAGS_TEXT, NULL, RAW_U(8) },
	{ "ch2_flags", 24, 8, false, false, 1.0, 0.0, 0.0, 255.0, "", "Channel 2 faults" CH_FLAGS_TEXT, NULL, RAW_U(8) },
	{ "overruns", 32, 16, false, false, 1.0, 0.0, 0.0, 65535.0, "",
	  "Control period overruns since start, saturating at 65535", NULL, RAW_U(16) },
	{ "rx_errors", 48, 8, false, false, 1.0, 0.0, 0.0, 255.0, "",
	  "Rejected or erroneous received frames since start, saturating at 255", NULL, RAW_U(8) },
	SIG_COUNTER("counter", 56, 8, "Sequence counter, +1 per frame, wraps mod 256"),
};

#define NSIG(a) (sizeof(a) / sizeof((a)[0]))
_Static_assert(NSIG(sig_sensor_fd) <= MAX_SIGNALS, "MAX_SIGNALS too small");
_Static_assert(NSIG(sig_command_fd) <= MAX_SIGNALS, "MAX_SIGNALS too small");
_Static_assert(NSIG(sig_status) <= MAX_SIGNALS, "MAX_SIGNALS too small");

#define MSG_SENSOR(j) \
	{ "SENSOR_" #j, GYR_CAN_SENSOR, j, GYR_CAN_ID_SENSOR0 + (j), 8, false, NODES_SENSOR, NODES_GYROD, \
	  "Measurements of gyro/motor pair " #j, NSIG(sig_sensor), sig_sensor }

static const struct gyr_can_message_desc messages[] = {
	{ "SYNC", GYR_CAN_SYNC, 0, GYR_CAN_ID_SYNC, 1, false, NODES_SENSOR, NODES_GYROD,
	  "CANopen-style SYNC, sent by the plant simulator in lockstep mode once per control period",
	  NSIG(sig_sync), sig_sync },
	MSG_SENSOR(0), MSG_SENSOR(1), MSG_SENSOR(2),
	{ "SENSOR_FD", GYR_CAN_SENSOR_FD, 0, GYR_CAN_ID_SENSOR_FD, GYR_CAN_FD_LEN, true, NODES_SENSOR,
	  NODES_GYROD, "CAN FD option: SENSOR_0..2 in one frame at byte offsets 0, 8, 16",
	  NSIG(sig_sensor_fd), sig_sensor_fd },
	{ "COMMAND", GYR_CAN_COMMAND, 0, GYR_CAN_ID_COMMAND, 8, false, NODES_GYROD, NODES_SENSOR,
	  "Stator currents and flags commanded for the three gyro/motor pairs, every control period",
	  NSIG(sig_command), sig_command },
	{ "CORRECTION", GYR_CAN_CORRECTION, 0, GYR_CAN_ID_CORRECTION, 8, false, NODES_GYROD,
	  NODES_SENSOR, "Correction currents of the three torque sensors (circuit compensation), "
	  "at its own rate; the sensor block holds them", NSIG(sig_correction), sig_correction },
	{ "COMMAND_FD", GYR_CAN_COMMAND_FD, 0, GYR_CAN_ID_COMMAND_FD, GYR_CAN_FD_LEN, true, NODES_GYROD,
	  NODES_SENSOR, "CAN FD option: COMMAND_0..2 in one frame at byte offsets 0, 8, 16",
	  NSIG(sig_command_fd), sig_command_fd },
	{ "RATE", GYR_CAN_RATE, 0, GYR_CAN_ID_RATE, 8, false, NODES_GYROD, NODES_VEHICLE,
	  "Corrected vehicle angular rate", NSIG(sig_rate), sig_rate },
	{ "ACCEL", GYR_CAN_ACCEL, 0, GYR_CAN_ID_ACCEL, 8, false, NODES_GYROD, NODES_VEHICLE,
	  "Vehicle angular acceleration", NSIG(sig_accel), sig_accel },
	{ "STATUS", GYR_CAN_STATUS, 0, GYR_CAN_ID_STATUS, 8, false, NODES_GYROD, NODES_VEHICLE,
	  "gyrod state and per-channel faults", NSIG(sig_status), sig_status },
};
#define N_MESSAGES NSIG(messages)

static const struct gyr_can_ids default_ids = {
	.sync = GYR_CAN_ID_SYNC,
	.sensor = { GYR_CAN_ID_SENSOR0, GYR_CAN_ID_SENSOR0 + 1u, GYR_CAN_ID_SENSOR0 + 2u },
	.sensor_fd = GYR_CAN_ID_SENSOR_FD,
	.command = GYR_CAN_ID_COMMAND,
	.correction = GYR_CAN_ID_CORRECTION,
	.command_fd = GYR_CAN_ID_COMMAND_FD,
	.rate = GYR_CAN_ID_RATE,
	.accel = GYR_CAN_ID_ACCEL,
	.status = GYR_CAN_ID_STATUS,
};
/* clang-format on */

/* ---- table access ------------------------------------------------------------ */

size_t gyr_can_message_count(void)
{
	return N_MESSAGES;
}

const struct gyr_can_message_desc *gyr_can_message(size_t i)
{
	return i < N_MESSAGES ? &messages[i] : NULL;
}

/* Index of kind's first entry in messages[] (the table's order; test_can
 * checks gyr_can_message_find(kind, channel) for every entry). */
static size_t first_index(enum gyr_can_kind kind)
{
	switch (kind) {
	case GYR_CAN_SYNC:
		return 0;
	case GYR_CAN_SENSOR:
		return 1;
	case GYR_CAN_SENSOR_FD:
		return 4;
	case GYR_CAN_COMMAND:
		return 5;
	case GYR_CAN_CORRECTION:
		return 6;
	case GYR_CAN_COMMAND_FD:
		return 7;
	case GYR_CAN_RATE:
		return 8;
	case GYR_CAN_ACCEL:
		return 9;
	case GYR_CAN_STATUS:
		return 10;
	case GYR_CAN_UNKNOWN:
		return N_MESSAGES;
	}
	return N_MESSAGES;
}

const struct gyr_can_message_desc *gyr_can_message_find(enum gyr_can_kind kind, unsigned channel)
{
	bool per_channel = kind == GYR_CAN_SENSOR;
	if (kind == GYR_CAN_UNKNOWN || (per_channel && channel >= GYR_CAN_CHANNELS))
		return NULL;
	size_t i = first_index(kind) + (per_channel ? channel : 0u);
	if (i < N_MESSAGES && messages[i].kind == kind &&
	    messages[i].channel == (per_channel ? channel : 0u))
		return &messages[i];
	return NULL;
}

/* m's identifier under ids (not NULL); inlined into the decoder's search. */
static inline uint32_t msg_id(const struct gyr_can_ids *ids, const struct gyr_can_message_desc *m)
{
	unsigned ch = m->channel < GYR_CAN_CHANNELS ? m->channel : 0u;
	switch (m->kind) {
	case GYR_CAN_SYNC:
		return ids->sync;
	case GYR_CAN_SENSOR:
		return ids->sensor[ch];
	case GYR_CAN_SENSOR_FD:
		return ids->sensor_fd;
	case GYR_CAN_COMMAND:
		return ids->command;
	case GYR_CAN_CORRECTION:
		return ids->correction;
	case GYR_CAN_COMMAND_FD:
		return ids->command_fd;
	case GYR_CAN_RATE:
		return ids->rate;
	case GYR_CAN_ACCEL:
		return ids->accel;
	case GYR_CAN_STATUS:
		return ids->status;
	case GYR_CAN_UNKNOWN:
		return 0;
	}
	return 0;
}

uint32_t gyr_can_message_id(const struct gyr_can_ids *ids, const struct gyr_can_message_desc *m)
{
	if (m == NULL)
		return 0;
	return msg_id(ids != NULL ? ids : &default_ids, m);
}

void gyr_can_ids_default(struct gyr_can_ids *ids)
{
	if (ids != NULL)
		*ids = default_ids;
}

int gyr_can_ids_validate(const struct gyr_can_ids *ids)
{
	if (ids == NULL)
		return GYR_CAN_EINVAL;
	uint32_t all[N_MESSAGES];
	for (size_t i = 0; i < N_MESSAGES; i++) {
		all[i] = gyr_can_message_id(ids, &messages[i]);
		if (all[i] > GYR_CAN_MAX_ID)
			return GYR_CAN_EID_RANGE;
	}
	for (size_t i = 0; i < N_MESSAGES; i++)
		for (size_t k = i + 1; k < N_MESSAGES; k++)
			if (all[i] == all[k])
				return GYR_CAN_EID_DUP;
	return 0;
}

const char *gyr_can_kind_name(enum gyr_can_kind kind)
{
	switch (kind) {
	case GYR_CAN_UNKNOWN:
		return "UNKNOWN";
	case GYR_CAN_SYNC:
		return "SYNC";
	case GYR_CAN_SENSOR:
		return "SENSOR";
	case GYR_CAN_SENSOR_FD:
		return "SENSOR_FD";
	case GYR_CAN_COMMAND:
		return "COMMAND";
	case GYR_CAN_COMMAND_FD:
		return "COMMAND_FD";
	case GYR_CAN_CORRECTION:
		return "CORRECTION";
	case GYR_CAN_RATE:
		return "RATE";
	case GYR_CAN_ACCEL:
		return "ACCEL";
	case GYR_CAN_STATUS:
		return "STATUS";
	}
	return "UNKNOWN";
}

const char *gyr_can_strerror(int err)
{
	switch (err) {
	case 0:
		return "success";
	case GYR_CAN_EINVAL:
		return "invalid argument";
	case GYR_CAN_EUNKNOWN_ID:
		return "unknown CAN identifier";
	case GYR_CAN_EBAD_LEN:
		return "wrong payload length for this message";
	case GYR_CAN_EBAD_FORMAT:
		return "CAN FD / classic format mismatch";
	case GYR_CAN_EBAD_VALUE:
		return "signal value out of range";
	case GYR_CAN_EID_RANGE:
		return "CAN identifier above 0x7FF";
	case GYR_CAN_EID_DUP:
		return "duplicate CAN identifier";
	default:
		return "unknown gyr_can error";
	}
}

/* ---- raw <-> physical ----------------------------------------------------------- */

/* round() (half away from zero) of q, for |q| < 2^52: trunc by the
 * conversion, exact fraction, then the half step.  Inline: the codec's
 * hot path (libm's round is a call per signal). */
static int64_t round_small(double q)
{
	int64_t t = (int64_t)q;
	double frac = q - (double)t; /* exact: |q| < 2^52 */

	if (frac >= 0.5)
		t++;
	else if (frac <= -0.5)
		t--;
	return t;
}

/* Physical -> raw; returns 1 if v was saturated or NaN, else 0.  The limits
 * are the table's raw_min/raw_max (test_can derives them from min/max). */
static int raw_from_phys(const struct gyr_can_signal *s, double v, int64_t *raw)
{
	int64_t lo = s->raw_min, hi = s->raw_max;

	if (s->wraps) {
		if (!isfinite(v)) {
			*raw = 0;
			return 1;
		}
		if (fabs(v) < 0x1p52) {
			/* two's complement: mod 2^bits of the rounded value */
			*raw = (int64_t)((uint64_t)round_small(v) &
					 (((uint64_t)1 << s->bit_len) - 1u));
			return 0;
		}
		double m = fmod(round(v), ldexp(1.0, s->bit_len));
		if (m < 0.0)
			m += ldexp(1.0, s->bit_len);
		*raw = (int64_t)m;
		return 0;
	}
	if (isnan(v)) {
		*raw = 0 < lo ? lo : (0 > hi ? hi : 0);
		return 1;
	}
	double q = (v - s->offset) / s->scale;
	/* round(q) < lo  <=>  q <= lo - 0.5, round(q) > hi  <=>  q >= hi + 0.5
	 * (half away from zero; lo <= 0 <= hi; exact for |limits| < 2^52) */
	if (q <= (double)lo - 0.5) {
		*raw = lo;
		return 1;
	}
	if (q >= (double)hi + 0.5) {
		*raw = hi;
		return 1;
	}
	*raw = round_small(q);
	return 0;
}

/* The payload as little-endian 64-bit words: every signal lies inside one
 * word (start_bit % 64 + bit_len <= 64, checked by test_can), so a signal
 * is one shift and one mask.  Byte by byte: the same on any host. */
#define MAX_WORDS (GYR_CAN_FD_LEN / 8u)

/* Whole words as 8 explicit bytes: compilers merge them into one load or
 * store on a little-endian host. */
static uint64_t load_le64(const uint8_t *p)
{
	return (uint64_t)p[0] | (uint64_t)p[1] << 8 | (uint64_t)p[2] << 16 | (uint64_t)p[3] << 24 |
	       (uint64_t)p[4] << 32 | (uint64_t)p[5] << 40 | (uint64_t)p[6] << 48 |
	       (uint64_t)p[7] << 56;
}

static void store_le64(uint8_t *p, uint64_t u)
{
	p[0] = (uint8_t)u;
	p[1] = (uint8_t)(u >> 8);
	p[2] = (uint8_t)(u >> 16);
	p[3] = (uint8_t)(u >> 24);
	p[4] = (uint8_t)(u >> 32);
	p[5] = (uint8_t)(u >> 40);
	p[6] = (uint8_t)(u >> 48);
	p[7] = (uint8_t)(u >> 56);
}

static void words_load(const uint8_t *data, unsigned len, uint64_t *w)
{
	unsigned b = 0;

	for (unsigned k = 0; k < MAX_WORDS; k++)
		w[k] = 0;
	if (len > 8u * MAX_WORDS)
		len = 8u * MAX_WORDS;
	for (; b + 8u <= len; b += 8u)
		w[b / 8u] = load_le64(&data[b]);
	for (; b < len; b++)
		w[b / 8u] |= (uint64_t)data[b] << (8u * (b % 8u));
}

static void words_store(const uint64_t *w, unsigned len, uint8_t *data)
{
	unsigned b = 0;

	if (len > 8u * MAX_WORDS)
		len = 8u * MAX_WORDS;
	for (; b + 8u <= len; b += 8u)
		store_le64(&data[b], w[b / 8u]);
	for (; b < len; b++)
		data[b] = (uint8_t)(w[b / 8u] >> (8u * (b % 8u)));
}

static uint64_t field_mask(unsigned len)
{
	return len >= 64u ? ~(uint64_t)0 : ((uint64_t)1 << len) - 1u;
}

static int64_t get_bits(const uint64_t *w, unsigned start, unsigned len, bool is_signed)
{
	uint64_t u = (w[start / 64u] >> (start % 64u)) & field_mask(len);

	if (is_signed && ((u >> (len - 1u)) & 1u))
		return (int64_t)u - ((int64_t)1 << len);
	return (int64_t)u;
}

/* Encode phys[0 .. signal_count-1] (table order) into *out. */
static int pack(const struct gyr_can_message_desc *m, const struct gyr_can_ids *ids,
		const double *phys, struct gyr_can_frame *out)
{
	uint32_t id = gyr_can_message_id(ids, m);
	if (id > GYR_CAN_MAX_ID)
		return GYR_CAN_EID_RANGE;
	uint64_t w[MAX_WORDS] = { 0 };
	int sat = 0;
	for (size_t i = 0; i < m->signal_count; i++) {
		const struct gyr_can_signal *s = &m->signals[i];
		int64_t raw;
		sat += raw_from_phys(s, phys[i], &raw);
		w[s->start_bit / 64u] |= ((uint64_t)raw & field_mask(s->bit_len))
					 << (s->start_bit % 64u);
	}
	memset(out, 0, sizeof *out);
	out->id = id;
	out->len = m->len;
	out->fd = m->fd;
	words_store(w, m->len, out->data);
	return sat;
}

/* ---- encoders ----------------------------------------------------------------- */

int gyr_can_encode_sync(const struct gyr_can_ids *ids, uint8_t counter, struct gyr_can_frame *out)
{
	if (out == NULL)
		return GYR_CAN_EINVAL;
	double phys[1] = { (double)counter };
	return pack(gyr_can_message_find(GYR_CAN_SYNC, 0), ids, phys, out);
}

static void sensor_to_phys(const struct gyr_can_sensor *s, double *phys)
{
	phys[0] = s->tr_current_A;
	phys[1] = s->gamma_rad;
	phys[2] = (double)s->counter;
}

static void command_to_phys(const struct gyr_can_command *c, double *phys)
{
	phys[0] = c->stator_current_A;
	phys[1] = c->correction_current_A;
	phys[2] = (double)c->flags;
	phys[3] = (double)c->counter;
}

int gyr_can_encode_sensor(const struct gyr_can_ids *ids, unsigned ch,
			  const struct gyr_can_sensor *s, struct gyr_can_frame *out)
{
	if (s == NULL || out == NULL || ch >= GYR_CAN_CHANNELS)
		return GYR_CAN_EINVAL;
	double phys[3];
	sensor_to_phys(s, phys);
	return pack(gyr_can_message_find(GYR_CAN_SENSOR, ch), ids, phys, out);
}

int gyr_can_encode_sensor_fd(const struct gyr_can_ids *ids,
			     const struct gyr_can_sensor s[GYR_CAN_CHANNELS],
			     struct gyr_can_frame *out)
{
	if (s == NULL || out == NULL)
		return GYR_CAN_EINVAL;
	double phys[3 * GYR_CAN_CHANNELS];
	for (unsigned j = 0; j < GYR_CAN_CHANNELS; j++)
		sensor_to_phys(&s[j], &phys[3u * j]);
	return pack(gyr_can_message_find(GYR_CAN_SENSOR_FD, 0), ids, phys, out);
}

int gyr_can_encode_command(const struct gyr_can_ids *ids,
			   const struct gyr_can_command c[GYR_CAN_CHANNELS],
			   struct gyr_can_frame *out)
{
	if (c == NULL || out == NULL)
		return GYR_CAN_EINVAL;
	double phys[2 * GYR_CAN_CHANNELS + 1];
	for (unsigned j = 0; j < GYR_CAN_CHANNELS; j++) {
		phys[j] = c[j].stator_current_A;
		phys[GYR_CAN_CHANNELS + j] = (double)c[j].flags;
	}
	phys[2 * GYR_CAN_CHANNELS] = (double)c[0].counter;
	return pack(gyr_can_message_find(GYR_CAN_COMMAND, 0), ids, phys, out);
}

int gyr_can_encode_command_fd(const struct gyr_can_ids *ids,
			      const struct gyr_can_command c[GYR_CAN_CHANNELS],
			      struct gyr_can_frame *out)
{
	if (c == NULL || out == NULL)
		return GYR_CAN_EINVAL;
	double phys[4 * GYR_CAN_CHANNELS];
	for (unsigned j = 0; j < GYR_CAN_CHANNELS; j++)
		command_to_phys(&c[j], &phys[4u * j]);
	return pack(gyr_can_message_find(GYR_CAN_COMMAND_FD, 0), ids, phys, out);
}

static int encode_vec3(const struct gyr_can_ids *ids, enum gyr_can_kind kind,
		       const struct gyr_can_vec3 *v, struct gyr_can_frame *out)
{
	if (v == NULL || out == NULL)
		return GYR_CAN_EINVAL;
	double phys[4] = { v->v[0], v->v[1], v->v[2], (double)v->counter };
	return pack(gyr_can_message_find(kind, 0), ids, phys, out);
}

int gyr_can_encode_correction(const struct gyr_can_ids *ids, const struct gyr_can_vec3 *ic,
			      struct gyr_can_frame *out)
{
	return encode_vec3(ids, GYR_CAN_CORRECTION, ic, out);
}

int gyr_can_encode_rate(const struct gyr_can_ids *ids, const struct gyr_can_vec3 *r,
			struct gyr_can_frame *out)
{
	return encode_vec3(ids, GYR_CAN_RATE, r, out);
}

int gyr_can_encode_accel(const struct gyr_can_ids *ids, const struct gyr_can_vec3 *a,
			 struct gyr_can_frame *out)
{
	return encode_vec3(ids, GYR_CAN_ACCEL, a, out);
}

int gyr_can_encode_status(const struct gyr_can_ids *ids, const struct gyr_can_status *st,
			  struct gyr_can_frame *out)
{
	if (st == NULL || out == NULL)
		return GYR_CAN_EINVAL;
	double phys[7] = {
		(double)st->state,       (double)st->ch_flags[0], (double)st->ch_flags[1],
		(double)st->ch_flags[2], (double)st->overruns,    (double)st->rx_errors,
		(double)st->counter,
	};
	return pack(gyr_can_message_find(GYR_CAN_STATUS, 0), ids, phys, out);
}

/* ---- decoder -------------------------------------------------------------------- */

static void phys_to_sensor(const double *phys, const int64_t *raw, struct gyr_can_sensor *s)
{
	s->tr_current_A = phys[0];
	s->gamma_rad = phys[1];
	s->counter = (uint8_t)raw[2];
}

static void phys_to_command(const double *phys, const int64_t *raw, struct gyr_can_command *c)
{
	c->stator_current_A = phys[0];
	c->correction_current_A = phys[1];
	c->flags = (uint8_t)raw[2];
	c->counter = (uint8_t)raw[3];
}

int gyr_can_decode(const struct gyr_can_ids *ids, const struct gyr_can_frame *f,
		   struct gyr_can_msg *out)
{
	if (f == NULL || out == NULL)
		return GYR_CAN_EINVAL;
	memset(out, 0, sizeof *out);
	out->kind = GYR_CAN_UNKNOWN;

	const struct gyr_can_message_desc *m = NULL;
	if (ids == NULL)
		ids = &default_ids;
	for (size_t i = 0; i < N_MESSAGES && m == NULL; i++)
		if (msg_id(ids, &messages[i]) == f->id)
			m = &messages[i];
	if (m == NULL)
		return GYR_CAN_EUNKNOWN_ID;
	out->kind = m->kind;
	out->channel = m->channel;
	if (f->fd != m->fd)
		return GYR_CAN_EBAD_FORMAT;
	if (f->len != m->len)
		return GYR_CAN_EBAD_LEN;

	int64_t raw[MAX_SIGNALS] = { 0 };
	double phys[MAX_SIGNALS] = { 0.0 };
	uint64_t w[MAX_WORDS];
	bool bad = false;
	words_load(f->data, f->len, w);
	for (size_t i = 0; i < m->signal_count && i < MAX_SIGNALS; i++) {
		const struct gyr_can_signal *s = &m->signals[i];
		raw[i] = get_bits(w, s->start_bit, s->bit_len, s->is_signed);
		if (raw[i] < s->raw_min || raw[i] > s->raw_max)
			bad = true;
		phys[i] = (double)raw[i] * s->scale + s->offset;
	}

	switch (m->kind) {
	case GYR_CAN_SYNC:
		out->u.sync_counter = (uint8_t)raw[0];
		break;
	case GYR_CAN_SENSOR:
		phys_to_sensor(phys, raw, &out->u.sensor);
		break;
	case GYR_CAN_SENSOR_FD:
		for (unsigned j = 0; j < GYR_CAN_CHANNELS; j++)
			phys_to_sensor(&phys[3u * j], &raw[3u * j], &out->u.sensor_fd[j]);
		break;
	case GYR_CAN_COMMAND:
		for (unsigned j = 0; j < GYR_CAN_CHANNELS; j++) {
			out->u.commands[j].stator_current_A = phys[j];
			out->u.commands[j].correction_current_A = 0.0;
			out->u.commands[j].flags = (uint8_t)raw[GYR_CAN_CHANNELS + j];
			out->u.commands[j].counter = (uint8_t)raw[2u * GYR_CAN_CHANNELS];
		}
		break;
	case GYR_CAN_COMMAND_FD:
		for (unsigned j = 0; j < GYR_CAN_CHANNELS; j++)
			phys_to_command(&phys[4u * j], &raw[4u * j], &out->u.commands[j]);
		break;
	case GYR_CAN_CORRECTION:
	case GYR_CAN_RATE:
	case GYR_CAN_ACCEL: {
		struct gyr_can_vec3 *v = m->kind == GYR_CAN_RATE    ? &out->u.rate
					 : m->kind == GYR_CAN_ACCEL ? &out->u.accel
								    : &out->u.correction;
		for (unsigned k = 0; k < 3u; k++)
			v->v[k] = phys[k];
		v->counter = (uint8_t)raw[3];
		break;
	}
	case GYR_CAN_STATUS:
		out->u.status.state = (uint8_t)raw[0];
		for (unsigned j = 0; j < GYR_CAN_CHANNELS; j++)
			out->u.status.ch_flags[j] = (uint8_t)raw[1u + j];
		out->u.status.overruns = (uint32_t)raw[4];
		out->u.status.rx_errors = (uint32_t)raw[5];
		out->u.status.counter = (uint8_t)raw[6];
		break;
	case GYR_CAN_UNKNOWN:
		return GYR_CAN_EUNKNOWN_ID;
	}
	return bad ? GYR_CAN_EBAD_VALUE : 0;
}

/* ---- sequence counters -------------------------------------------------------- */

void gyr_can_seq_reset(struct gyr_can_seq_state *st)
{
	if (st != NULL) {
		st->valid = false;
		st->last = 0;
	}
}

enum gyr_can_seq gyr_can_seq_check(struct gyr_can_seq_state *st, uint8_t counter, unsigned modulus)
{
	if (st == NULL)
		return GYR_CAN_SEQ_JUMP;
	if (modulus < 2u || modulus > 256u || counter >= modulus) {
		gyr_can_seq_reset(st);
		return GYR_CAN_SEQ_JUMP;
	}
	enum gyr_can_seq r;
	if (!st->valid)
		r = GYR_CAN_SEQ_FIRST;
	else if (counter == st->last)
		r = GYR_CAN_SEQ_REPEAT;
	else if (counter == (st->last + 1u) % modulus)
		r = GYR_CAN_SEQ_OK;
	else
		r = GYR_CAN_SEQ_JUMP;
	st->valid = true;
	st->last = counter;
	return r;
}

/* ---- bus load helpers ------------------------------------------------------------ */

unsigned gyr_can_frame_bits_worst(unsigned len)
{
	if (len > 8u)
		return 0;
	/* SOF 1, id 11, RTR 1, IDE 1, r0 1, DLC 4, data, CRC 15 (stuffed: 34 + 8 len),
	 * CRC delimiter 1, ACK 2, EOF 7, IFS 3 (not stuffed). */
	return 47u + 8u * len + (34u + 8u * len - 1u) / 4u;
}

bool gyr_can_fd_len_valid(unsigned len)
{
	return len <= 8u || len == 12u || len == 16u || len == 20u || len == 24u || len == 32u ||
	       len == 48u || len == 64u;
}

int gyr_can_fd_frame_bits_estimate(unsigned len, struct gyr_can_fd_bits *out)
{
	if (out == NULL || !gyr_can_fd_len_valid(len))
		return GYR_CAN_EINVAL;
	unsigned crc = len <= 16u ? 17u : 21u;
	unsigned fixed_stuff = len <= 16u ? 6u : 7u;
	out->nominal_bits = 17u + 13u + 4u;
	out->data_bits = 5u + 8u * len + 4u + crc + fixed_stuff + (5u + 8u * len) / 4u;
	return 0;
}

double gyr_can_fd_frame_time_s(unsigned len, double nominal_bps, double data_bps)
{
	struct gyr_can_fd_bits b;
	if (!(nominal_bps > 0.0) || !(data_bps > 0.0) || !isfinite(nominal_bps) ||
	    !isfinite(data_bps) || gyr_can_fd_frame_bits_estimate(len, &b) != 0)
		return -1.0;
	return (double)b.nominal_bits / nominal_bps + (double)b.data_bits / data_bps;
}

/* ---- held currents, frame times ------------------------------------------------------ */

unsigned gyr_can_msg_currents(const struct gyr_can_msg *m, double stator_A[GYR_CAN_CHANNELS],
			      double correction_A[GYR_CAN_CHANNELS])
{
	if (m == NULL || stator_A == NULL || correction_A == NULL)
		return 0;
	switch (m->kind) {
	case GYR_CAN_COMMAND:
		for (unsigned j = 0; j < GYR_CAN_CHANNELS; j++)
			stator_A[j] = m->u.commands[j].stator_current_A;
		return 1;
	case GYR_CAN_COMMAND_FD:
		for (unsigned j = 0; j < GYR_CAN_CHANNELS; j++) {
			stator_A[j] = m->u.commands[j].stator_current_A;
			correction_A[j] = m->u.commands[j].correction_current_A;
		}
		return 2;
	case GYR_CAN_CORRECTION:
		for (unsigned j = 0; j < GYR_CAN_CHANNELS; j++)
			correction_A[j] = m->u.correction.v[j];
		return 1;
	case GYR_CAN_UNKNOWN:
	case GYR_CAN_SYNC:
	case GYR_CAN_SENSOR:
	case GYR_CAN_SENSOR_FD:
	case GYR_CAN_RATE:
	case GYR_CAN_ACCEL:
	case GYR_CAN_STATUS:
		break;
	}
	return 0;
}

double gyr_can_message_time_s(const struct gyr_can_message_desc *m, double nominal_bps,
			      double data_bps)
{
	if (m == NULL || !(nominal_bps > 0.0) || !isfinite(nominal_bps))
		return -1.0;
	if (m->fd)
		return gyr_can_fd_frame_time_s(m->len, nominal_bps, data_bps);
	return (double)gyr_can_frame_bits_worst(m->len) / nominal_bps;
}

/* ---- DBC writer ------------------------------------------------------------------ */

struct wr {
	char *buf;
	size_t cap;
	size_t len; /* length of the full text so far */
};

static void w_str(struct wr *w, const char *s)
{
	for (; *s != '\0'; s++) {
		if (w->cap > 0 && w->len < w->cap - 1u)
			w->buf[w->len] = *s;
		w->len++;
	}
}

static void w_uint(struct wr *w, unsigned long v)
{
	char tmp[24];
	size_t n = sizeof tmp - 1u;
	tmp[n] = '\0';
	do {
		tmp[--n] = (char)('0' + (int)(v % 10u));
		v /= 10u;
	} while (v != 0u && n > 0u);
	w_str(w, &tmp[n]);
}

/* Shortest %g form that reads back as the same double, with '.' as decimal
 * point whatever the locale. */
static void w_num(struct wr *w, double v)
{
	char tmp[40];
	if (!(v < 0.0) && !(v > 0.0)) {
		w_str(w, "0");
		return;
	}
	for (int prec = 1; prec <= 17; prec++) {
		snprintf(tmp, sizeof tmp, "%.*g", prec, v);
		double back = strtod(tmp, NULL);
		if (!(back < v) && !(back > v))
			break;
	}
	for (char *c = tmp; *c != '\0'; c++)
		if (!(*c >= '0' && *c <= '9') && *c != '-' && *c != '+' && *c != 'e')
			*c = '.';
	w_str(w, tmp);
}

static void w_quoted(struct wr *w, const char *s)
{
	w_str(w, "\"");
	w_str(w, s);
	w_str(w, "\"");
}

static const char *const ns_symbols[] = {
	"NS_DESC_",     "CM_",
	"BA_DEF_",      "BA_",
	"VAL_",         "CAT_DEF_",
	"CAT_",         "FILTER",
	"BA_DEF_DEF_",  "EV_DATA_",
	"ENVVAR_DATA_", "SGTYPE_",
	"SGTYPE_VAL_",  "BA_DEF_SGTYPE_",
	"BA_SGTYPE_",   "SIG_TYPE_REF_",
	"VAL_TABLE_",   "SIG_GROUP_",
	"SIG_VALTYPE_", "SIGTYPE_VALTYPE_",
	"BO_TX_BU_",    "BA_DEF_REL_",
	"BA_REL_",      "BA_DEF_DEF_REL_",
	"BU_SG_REL_",   "BU_EV_REL_",
	"BU_BO_REL_",   "SG_MUL_VAL_",
};

static const char *const node_comments[][2] = {
	{ NODES_GYROD, "gyrod: real-time hunting damping and rate gyro correction" },
	{ NODES_SENSOR,
	  "Block of three rate gyros with their spin motors (or the plant simulator)" },
	{ NODES_VEHICLE, "Vehicle computer, consumer of corrected rates and status" },
};

/* VFrameFormat enum; index 14 = StandardCAN_FD. */
#define VFRAME_CHOICES                                                                   \
	"\"StandardCAN\",\"ExtendedCAN\",\"reserved\",\"J1939PG\",\"reserved\","         \
	"\"reserved\",\"reserved\",\"reserved\",\"reserved\",\"reserved\",\"reserved\"," \
	"\"reserved\","                                                                  \
	"\"reserved\",\"reserved\",\"StandardCAN_FD\",\"ExtendedCAN_FD\""
#define VFRAME_STANDARD_FD 14u

#define STR_(x) #x
#define STR(x) STR_(x)

size_t gyr_can_dbc_write(char *buf, size_t cap)
{
	return gyr_can_dbc_write_ids(NULL, buf, cap);
}

size_t gyr_can_dbc_write_ids(const struct gyr_can_ids *ids, char *buf, size_t cap)
{
	struct wr w = { buf, buf != NULL ? cap : 0u, 0 };

	w_str(&w, "VERSION \"gyrod-can-" STR(GYR_CAN_PROTOCOL_VERSION_N) "\"\n\n\nNS_ :\n");
	for (size_t i = 0; i < NSIG(ns_symbols); i++) {
		w_str(&w, "\t");
		w_str(&w, ns_symbols[i]);
		w_str(&w, "\n");
	}
	w_str(&w, "\nBS_:\n\nBU_:");
	for (size_t i = 0; i < NSIG(node_comments); i++) {
		w_str(&w, " ");
		w_str(&w, node_comments[i][0]);
	}
	w_str(&w, "\n\n");

	for (size_t i = 0; i < N_MESSAGES; i++) {
		const struct gyr_can_message_desc *m = &messages[i];
		w_str(&w, "\nBO_ ");
		w_uint(&w, gyr_can_message_id(ids, m));
		w_str(&w, " ");
		w_str(&w, m->name);
		w_str(&w, ": ");
		w_uint(&w, m->len);
		w_str(&w, " ");
		w_str(&w, m->transmitter);
		w_str(&w, "\n");
		for (size_t k = 0; k < m->signal_count; k++) {
			const struct gyr_can_signal *s = &m->signals[k];
			w_str(&w, " SG_ ");
			w_str(&w, s->name);
			w_str(&w, " : ");
			w_uint(&w, s->start_bit);
			w_str(&w, "|");
			w_uint(&w, s->bit_len);
			w_str(&w, s->is_signed ? "@1- (" : "@1+ (");
			w_num(&w, s->scale);
			w_str(&w, ",");
			w_num(&w, s->offset);
			w_str(&w, ") [");
			w_num(&w, s->min);
			w_str(&w, "|");
			w_num(&w, s->max);
			w_str(&w, "] ");
			w_quoted(&w, s->unit);
			w_str(&w, " ");
			w_str(&w, m->receivers);
			w_str(&w, "\n");
		}
	}

	w_str(&w, "\n\nCM_ \"gyrod CAN protocol. Generated by gyr_can_dbc_write(); "
		  "regenerate with: gyroctl dbc > can/gyrod.dbc\";\n");
	for (size_t i = 0; i < NSIG(node_comments); i++) {
		w_str(&w, "CM_ BU_ ");
		w_str(&w, node_comments[i][0]);
		w_str(&w, " ");
		w_quoted(&w, node_comments[i][1]);
		w_str(&w, ";\n");
	}
	for (size_t i = 0; i < N_MESSAGES; i++) {
		const struct gyr_can_message_desc *m = &messages[i];
		w_str(&w, "CM_ BO_ ");
		w_uint(&w, gyr_can_message_id(ids, m));
		w_str(&w, " ");
		w_quoted(&w, m->comment);
		w_str(&w, ";\n");
		for (size_t k = 0; k < m->signal_count; k++) {
			w_str(&w, "CM_ SG_ ");
			w_uint(&w, gyr_can_message_id(ids, m));
			w_str(&w, " ");
			w_str(&w, m->signals[k].name);
			w_str(&w, " ");
			w_quoted(&w, m->signals[k].comment);
			w_str(&w, ";\n");
		}
	}

	w_str(&w, "BA_DEF_ BO_  \"VFrameFormat\" ENUM  " VFRAME_CHOICES ";\n");
	w_str(&w, "BA_DEF_ BO_  \"CANFD_BRS\" ENUM  \"0\",\"1\";\n");
	w_str(&w, "BA_DEF_  \"BusType\" STRING ;\n");
	w_str(&w, "BA_DEF_  \"ProtocolVersion\" INT 0 255;\n");
	w_str(&w, "BA_DEF_DEF_  \"VFrameFormat\" \"StandardCAN\";\n");
	w_str(&w, "BA_DEF_DEF_  \"CANFD_BRS\" \"1\";\n");
	w_str(&w, "BA_DEF_DEF_  \"BusType\" \"CAN\";\n");
	w_str(&w, "BA_DEF_DEF_  \"ProtocolVersion\" 0;\n");
	w_str(&w, "BA_ \"BusType\" \"CAN FD\";\n");
	w_str(&w, "BA_ \"ProtocolVersion\" " STR(GYR_CAN_PROTOCOL_VERSION_N) ";\n");
	for (size_t i = 0; i < N_MESSAGES; i++) {
		if (!messages[i].fd)
			continue;
		w_str(&w, "BA_ \"VFrameFormat\" BO_ ");
		w_uint(&w, gyr_can_message_id(ids, &messages[i]));
		w_str(&w, " ");
		w_uint(&w, VFRAME_STANDARD_FD);
		w_str(&w, ";\n");
	}
	for (size_t i = 0; i < N_MESSAGES; i++) {
		const struct gyr_can_message_desc *m = &messages[i];
		for (size_t k = 0; k < m->signal_count; k++) {
			const char *const *names = m->signals[k].value_names;
			if (names == NULL)
				continue;
			w_str(&w, "VAL_ ");
			w_uint(&w, gyr_can_message_id(ids, m));
			w_str(&w, " ");
			w_str(&w, m->signals[k].name);
			for (unsigned long v = 0; names[v] != NULL; v++) {
				w_str(&w, " ");
				w_uint(&w, v);
				w_str(&w, " ");
				w_quoted(&w, names[v]);
			}
			w_str(&w, " ;\n");
		}
	}

	if (w.cap > 0)
		w.buf[w.len < w.cap ? w.len : w.cap - 1u] = '\0';
	return w.len;
}

int gyr_can_decode_counted(const struct gyr_can_ids *ids, const struct gyr_can_frame *f,
                           struct gyr_can_msg *out, struct gyr_can_rx_counts *n)
{
    int rc = gyr_can_decode(ids, f, out);

    n->rx_frames++;
    if (rc == GYR_CAN_EUNKNOWN_ID)
        n->rx_unknown_id++;
    else if (rc == GYR_CAN_EBAD_LEN)
        n->rx_bad_len++;
    else if (rc == GYR_CAN_EBAD_FORMAT)
        n->rx_bad_format++;
    else if (rc != 0)
        n->rx_bad_value++;
    return rc;
}

uint64_t gyr_can_rx_rejected(const struct gyr_can_rx_counts *n)
{
    return n->rx_unknown_id + n->rx_bad_len + n->rx_bad_format + n->rx_bad_value;
}
