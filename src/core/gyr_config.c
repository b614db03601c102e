/* gyr_config.c - gyrod's INI configuration (see gyr_config.h). */
#include "gyr_config.h"

#include <errno.h>
#include <math.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "gyr_can.h"
#include "gyr_poly.h"

enum sec { S_LOOP, S_CHANNEL, S_CAN, S_LCM, S_RT, S_COMP, S_LOG };

enum type {
	T_REAL,    /* finite double in [lo, hi] (lo excluded when lo_open) */
	T_REAL_AUTO, /* as T_REAL, or "auto": derived in gyr_config_finish */
	T_NONZERO, /* finite double, != 0, |v| <= hi */
	T_UINT,    /* decimal integer in [lo, hi] */
	T_INT,     /* decimal integer, sign allowed, in [lo, hi] */
	T_POW2,    /* decimal integer in [lo, hi], a power of two */
	T_ID,      /* CAN identifier, decimal or 0x-hex, 0..0x7FF */
	T_BOOL,
	T_FORM3,   /* an observer (3rd order) form */
	T_FORM2,   /* a control (2nd order) form */
	T_MODE,
	T_IFACE,
	T_URL,
	T_PATH,    /* a directory: "none", "auto" or a path without control characters */
	T_COMP_MODE, /* none | algorithmic | circuit */
	T_FRICTION,  /* startup | config */
	T_ACCEL      /* x3 | fused */
};

struct keydef {
	const char *name;
	enum sec sec;
	enum type type;
	double lo, hi;
	bool lo_open;
	const char *unit;
	bool restart; /* a reload may not change it (gyr_config_restart_key) */
};

/* Indexed by enum gyr_config_key.  RESTART: the socket, the schedule, the
 * publisher and the real-time setup are acquired once; a reload that
 * changes such a key is refused (a new transmit schedule would also make
 * the outputs' counters jump). */
#define RESTART true
static const struct keydef keys[GYR_CK_COUNT] = {
	[GYR_CK_RATE_HZ] = { "rate_hz", S_LOOP, T_REAL, 1.0, 100000.0, false, "Hz", RESTART },
	[GYR_CK_MODE] = { "mode", S_LOOP, T_MODE, 0, 0, false, "", RESTART },
	[GYR_CK_I_LIMIT_A] = { "i_limit_A", S_LOOP, T_REAL, 0.0, 8.388607, true, "A" },
	[GYR_CK_GAMMA_MAX_RAD] = { "gamma_max_rad", S_LOOP, T_REAL, 0.0, 0.8388607, true, "rad" },
	[GYR_CK_STALE_AFTER_PERIODS] = { "stale_after_periods", S_LOOP, T_REAL, 0.0, 1e6, true,
					 "periods" },
	[GYR_CK_STALE_AFTER_S] = { "stale_after_s", S_LOOP, T_REAL_AUTO, 0.0, 10.0, true, "s" },
	[GYR_CK_HOLD_MAX_S] = { "hold_max_s", S_LOOP, T_REAL_AUTO, 0.0, 60.0, true, "s" },
	[GYR_CK_SYNC_TIMEOUT_S] = { "sync_timeout_s", S_LOOP, T_REAL, 0.001, 1e6, false, "s", RESTART },
	[GYR_CK_INNOVATION_MAX_RAD] = { "innovation_max_rad", S_LOOP, T_REAL, 0.0, 1.0, true, "rad" },
	[GYR_CK_STUCK_AFTER_S] = { "stuck_after_s", S_LOOP, T_REAL, 0.0, 60.0, false, "s" },
	[GYR_CK_SUPERVISE] = { "supervise", S_LOOP, T_BOOL, 0, 0, false, "" },
	[GYR_CK_STRIDE_GAIN] = { "stride_gain", S_LOOP, T_BOOL, 0, 0, false, "" },
	[GYR_CK_RESTART_X3_TAU_S] = { "restart_x3_tau_s", S_LOOP, T_REAL, 0.0, 1000.0, false, "s" },
	[GYR_CK_GAMMA_RATE_MAX_RAD_S] = { "gamma_rate_max_rad_s", S_LOOP, T_REAL, 0.0, 1000.0, true,
					  "rad/s" },
	[GYR_CK_EXCITE_A] = { "excite_A", S_LOOP, T_REAL, 0.0, 8.388607, false, "A" },
	[GYR_CK_EXCITE_HOLD_S] = { "excite_hold_s", S_LOOP, T_REAL, 0.0, 10.0, true, "s" },
	[GYR_CK_J] = { "J", S_CHANNEL, T_REAL, 0.0, 1e6, true, "cN*cm*s^2" },
	[GYR_CK_N] = { "n", S_CHANNEL, T_REAL, 0.0, 1e6, false, "cN*cm*s" },
	[GYR_CK_M] = { "m", S_CHANNEL, T_REAL, 0.0, 1e6, true, "cN*cm/rad" },
	[GYR_CK_CHI] = { "chi", S_CHANNEL, T_NONZERO, 0.0, 1e6, false, "cN*cm/A" },
	[GYR_CK_OBSERVER_FORM] = { "observer_form", S_CHANNEL, T_FORM3, 0, 0, false, "" },
	[GYR_CK_T] = { "T", S_CHANNEL, T_REAL, 0.0, 1000.0, true, "s" },
	[GYR_CK_CONTROL_FORM] = { "control_form", S_CHANNEL, T_FORM2, 0, 0, false, "" },
	[GYR_CK_W0] = { "w0", S_CHANNEL, T_REAL, 0.0, 1e6, true, "rad/s" },
	[GYR_CK_H_NOM] = { "H_nom", S_CHANNEL, T_REAL, 0.0, 1e9, true, "cN*cm*s" },
	[GYR_CK_K_D] = { "k_d", S_CHANNEL, T_REAL, 0.0, 1e9, true, "cN*cm/A" },
	[GYR_CK_INTERFACE] = { "interface", S_CAN, T_IFACE, 0, 0, false, "", RESTART },
	[GYR_CK_FD] = { "fd", S_CAN, T_BOOL, 0, 0, false, "", RESTART },
	[GYR_CK_ID_SYNC] = { "id_sync", S_CAN, T_ID, 0, 0x7FF, false, "", RESTART },
	[GYR_CK_ID_SENSOR0] = { "id_sensor0", S_CAN, T_ID, 0, 0x7FF, false, "", RESTART },
	[GYR_CK_ID_SENSOR1] = { "id_sensor1", S_CAN, T_ID, 0, 0x7FF, false, "", RESTART },
	[GYR_CK_ID_SENSOR2] = { "id_sensor2", S_CAN, T_ID, 0, 0x7FF, false, "", RESTART },
	[GYR_CK_ID_SENSOR_FD] = { "id_sensor_fd", S_CAN, T_ID, 0, 0x7FF, false, "", RESTART },
	[GYR_CK_ID_COMMAND] = { "id_command", S_CAN, T_ID, 0, 0x7FF, false, "", RESTART },
	[GYR_CK_ID_CORRECTION] = { "id_correction", S_CAN, T_ID, 0, 0x7FF, false, "", RESTART },
	[GYR_CK_ID_COMMAND_FD] = { "id_command_fd", S_CAN, T_ID, 0, 0x7FF, false, "", RESTART },
	[GYR_CK_ID_RATE] = { "id_rate", S_CAN, T_ID, 0, 0x7FF, false, "", RESTART },
	[GYR_CK_ID_ACCEL] = { "id_accel", S_CAN, T_ID, 0, 0x7FF, false, "", RESTART },
	[GYR_CK_ID_STATUS] = { "id_status", S_CAN, T_ID, 0, 0x7FF, false, "", RESTART },
	[GYR_CK_BITRATE] = { "bitrate", S_CAN, T_REAL, 1e4, 1e6, false, "bit/s", RESTART },
	[GYR_CK_DATA_BITRATE] = { "data_bitrate", S_CAN, T_REAL, 1e4, 8e6, false, "bit/s", RESTART },
	[GYR_CK_TX_CORRECTION_HZ] = { "tx_correction_hz", S_CAN, T_REAL, 0.0, 100000.0, true, "Hz", RESTART },
	[GYR_CK_TX_RATE_HZ] = { "tx_rate_hz", S_CAN, T_REAL, 0.0, 100000.0, true, "Hz", RESTART },
	[GYR_CK_TX_ACCEL_HZ] = { "tx_accel_hz", S_CAN, T_REAL, 0.0, 100000.0, true, "Hz", RESTART },
	[GYR_CK_TX_STATUS_HZ] = { "tx_status_hz", S_CAN, T_REAL, 0.0, 100000.0, true, "Hz", RESTART },
	[GYR_CK_LCM_URL] = { "url", S_LCM, T_URL, 0, 0, false, "", RESTART },
	[GYR_CK_LCM_DECIMATE] = { "decimate", S_LCM, T_UINT, 1, 1e6, false, "", RESTART },
	[GYR_CK_LCM_SPLIT] = { "split", S_LCM, T_UINT, 0, 1e6, false, "", RESTART },
	[GYR_CK_LCM_SLOTS] = { "slots", S_LCM, T_POW2, 2, 1048576, false, "", RESTART },
	[GYR_CK_LCM_BATCH] = { "batch", S_LCM, T_UINT, 1, GYR_CONFIG_LCM_BATCH_MAX, false, "", RESTART },
	[GYR_CK_LOG_DIR] = { "dir", S_LOG, T_PATH, 0, 0, false, "", RESTART },
	[GYR_CK_LOG_MAX_SIZE_MB] = { "max_size_mb", S_LOG, T_REAL, 0.001, 1e6, false, "MB", RESTART },
	[GYR_CK_LOG_MAX_AGE_S] = { "max_age_s", S_LOG, T_REAL, 1.0, 1e7, false, "s", RESTART },
	[GYR_CK_LOG_KEEP] = { "keep", S_LOG, T_UINT, 1, 100000, false, "", RESTART },
	[GYR_CK_RT_PRIORITY] = { "priority", S_RT, T_INT, 0, 99, false, "", RESTART },
	[GYR_CK_RT_CPU] = { "cpu", S_RT, T_INT, -1, 1023, false, "", RESTART },
	[GYR_CK_RT_MLOCK] = { "mlock", S_RT, T_BOOL, 0, 0, false, "", RESTART },
	[GYR_CK_COMP_MODE] = { "mode", S_COMP, T_COMP_MODE, 0, 0, false, "" },
	[GYR_CK_COMP_FRICTION] = { "friction", S_COMP, T_FRICTION, 0, 0, false, "" },
	[GYR_CK_COMP_TRACK_TAU_S] = { "track_tau_s", S_COMP, T_REAL, 0.0, 1e6, false, "s" },
	[GYR_CK_COMP_ACCEL] = { "accel", S_COMP, T_ACCEL, 0, 0, false, "" },
	[GYR_CK_COMP_FUSE_ORDER] = { "fuse_order", S_COMP, T_UINT, 1, 2, false, "" },
	[GYR_CK_COMP_FUSE_TAU_S] = { "fuse_tau_s", S_COMP, T_REAL, 0.0, 1.0, true, "s" },
	[GYR_CK_COMP_FUSE_X3] = { "fuse_x3", S_COMP, T_REAL, 0.0, 1.0, false, "" },
	[GYR_CK_COMP_FUSE_LEAD] = { "fuse_lead", S_COMP, T_REAL, 0.0, 1.0, false, "" },
	[GYR_CK_COMP_GATE_NOISE_RAD_S] = { "gate_noise_rad_s", S_COMP, T_REAL, 0.0, 1.0, false,
					   "rad/s" },
	[GYR_CK_COMP_GATE_FACTOR] = { "gate_factor", S_COMP, T_REAL, 1.0, 100.0, false, "" },
	[GYR_CK_COMP_GATE_TAU_S] = { "gate_tau_s", S_COMP, T_REAL, 0.0, 10.0, true, "s" },
	[GYR_CK_COMP_GATE_BAND_HZ] = { "gate_band_hz", S_COMP, T_REAL, 0.0, 1e5, false, "Hz" },
};

static const char *const sec_names[] = { "loop", "channel", "can", "lcm", "rt", "comp", "log" };

const char *gyr_config_key_name(enum gyr_config_key k)
{
	return (unsigned)k < GYR_CK_COUNT ? keys[k].name : "?";
}

const char *gyr_config_key_section(enum gyr_config_key k)
{
	return (unsigned)k < GYR_CK_COUNT ? sec_names[keys[k].sec] : "?";
}

#if defined(__GNUC__)
__attribute__((format(printf, 3, 4)))
#endif
static int fail(struct gyr_config_error *err, unsigned line, const char *fmt, ...)
{
	va_list ap;

	if (err) {
		err->line = line;
		err->set = 0;
		va_start(ap, fmt);
		vsnprintf(err->reason, sizeof err->reason, fmt, ap);
		va_end(ap);
	}
	return -1;
}

void gyr_config_default(struct gyr_config *c)
{
	memset(c, 0, sizeof *c);
	gyr_loop_config_default(&c->loop);
	c->stale_after_periods = 1.5;
	c->loop.stale_after_s = c->stale_after_periods / c->loop.rate_hz;
	c->mode = GYR_CONFIG_MODE_TIMER;
	c->sync_timeout_s = 10.0;
	c->can_bitrate = 1e6;
	c->can_data_bitrate = 2e6;
	snprintf(c->iface, sizeof c->iface, "vcan0");
	snprintf(c->lcm_url, sizeof c->lcm_url, "udpm://239.255.76.67:7667?ttl=0");
	c->lcm_decimate = 1;
	c->lcm_split = 100;
	c->lcm_slots = 8192;
	c->lcm_batch = 10;
	snprintf(c->log_dir, sizeof c->log_dir, "auto");
	c->log_max_size_mb = 64.0;
	c->log_max_age_s = 3600.0;
	c->log_keep = 48;
	c->rt_priority = 0;
	c->rt_cpu = GYR_CONFIG_CPU_AUTO;
	c->rt_mlock = false;
}

/* ---- values --------------------------------------------------------------- */

static bool parse_bool(const char *v, bool *b)
{
	static const char *const yes[] = { "true", "yes", "on", "1" };
	static const char *const no[] = { "false", "no", "off", "0" };

	for (unsigned i = 0; i < 4; i++) {
		if (!strcmp(v, yes[i])) {
			*b = true;
			return true;
		}
		if (!strcmp(v, no[i])) {
			*b = false;
			return true;
		}
	}
	return false;
}

/* A whole decimal (or, with hex, 0x-hex) integer into *out. */
static bool parse_int(const char *v, bool hex, bool sign, long long *out)
{
	const char *p = v;
	char *end;
	int base = 10;

	if (*p == '-' || *p == '+') {
		if (!sign)
			return false;
		p++;
	}
	if (hex && p[0] == '0' && (p[1] == 'x' || p[1] == 'X')) {
		base = 16;
		p += 2;
	}
	if (!((*p >= '0' && *p <= '9') || (base == 16 && ((*p >= 'a' && *p <= 'f') ||
							  (*p >= 'A' && *p <= 'F')))))
		return false;
	errno = 0;
	*out = strtoll(p, &end, base);
	if (errno || *end)
		return false;
	if (v[0] == '-')
		*out = -*out;
	return true;
}

static bool parse_real(const char *v, double *out)
{
	char *end;

	/* strtod also takes "inf", "nan" and hex floats: only plain decimals here */
	for (const char *p = v; *p; p++)
		if (!strchr("0123456789+-.eE", *p))
			return false;
	errno = 0;
	*out = strtod(v, &end);
	return end != v && !*end && errno != ERANGE && isfinite(*out);
}

static double *real_field(struct gyr_config *c, enum gyr_config_key k, unsigned ch)
{
	struct gyr_design_spec *s = &c->loop.spec[ch];

	switch (k) {
	case GYR_CK_RATE_HZ: return &c->loop.rate_hz;
	case GYR_CK_I_LIMIT_A: return &c->loop.i_limit_A;
	case GYR_CK_GAMMA_MAX_RAD: return &c->loop.gamma_max_rad;
	case GYR_CK_STALE_AFTER_PERIODS: return &c->stale_after_periods;
	case GYR_CK_STALE_AFTER_S: return &c->loop.stale_after_s;
	case GYR_CK_HOLD_MAX_S: return &c->loop.hold_max_s;
	case GYR_CK_SYNC_TIMEOUT_S: return &c->sync_timeout_s;
	case GYR_CK_INNOVATION_MAX_RAD: return &c->loop.innovation_max_rad;
	case GYR_CK_STUCK_AFTER_S: return &c->loop.stuck_after_s;
	case GYR_CK_RESTART_X3_TAU_S: return &c->loop.restart_x3_tau_s;
	case GYR_CK_GAMMA_RATE_MAX_RAD_S: return &c->loop.gamma_rate_max_rad_s;
	case GYR_CK_EXCITE_A: return &c->loop.excite_A;
	case GYR_CK_EXCITE_HOLD_S: return &c->loop.excite_hold_s;
	case GYR_CK_J: return &s->model.J;
	case GYR_CK_N: return &s->model.n;
	case GYR_CK_M: return &s->model.m;
	case GYR_CK_CHI: return &s->model.chi;
	case GYR_CK_T: return &s->T;
	case GYR_CK_W0: return &s->w0;
	case GYR_CK_H_NOM: return &c->loop.H_nom[ch];
	case GYR_CK_K_D: return &c->loop.k_d[ch];
	case GYR_CK_COMP_TRACK_TAU_S: return &c->loop.comp.track_tau_s;
	case GYR_CK_COMP_FUSE_TAU_S: return &c->loop.comp.fuse_tau_s;
	case GYR_CK_COMP_FUSE_X3: return &c->loop.comp.fuse_x3;
	case GYR_CK_COMP_FUSE_LEAD: return &c->loop.comp.fuse_lead;
	case GYR_CK_COMP_GATE_NOISE_RAD_S: return &c->loop.comp.gate_noise_rad_s;
	case GYR_CK_COMP_GATE_FACTOR: return &c->loop.comp.gate_factor;
	case GYR_CK_COMP_GATE_TAU_S: return &c->loop.comp.gate_tau_s;
	case GYR_CK_COMP_GATE_BAND_HZ: return &c->loop.comp.gate_band_hz;
	case GYR_CK_BITRATE: return &c->can_bitrate;
	case GYR_CK_DATA_BITRATE: return &c->can_data_bitrate;
	case GYR_CK_LOG_MAX_SIZE_MB: return &c->log_max_size_mb;
	case GYR_CK_LOG_MAX_AGE_S: return &c->log_max_age_s;
	case GYR_CK_TX_CORRECTION_HZ: return &c->loop.tx_hz[GYR_LOOP_TX_CORRECTION];
	case GYR_CK_TX_RATE_HZ: return &c->loop.tx_hz[GYR_LOOP_TX_RATE];
	case GYR_CK_TX_ACCEL_HZ: return &c->loop.tx_hz[GYR_LOOP_TX_ACCEL];
	case GYR_CK_TX_STATUS_HZ: return &c->loop.tx_hz[GYR_LOOP_TX_STATUS];
	case GYR_CK_COMP_MODE: case GYR_CK_COMP_FRICTION: case GYR_CK_COMP_ACCEL:
	case GYR_CK_COMP_FUSE_ORDER:
	case GYR_CK_MODE: case GYR_CK_OBSERVER_FORM: case GYR_CK_CONTROL_FORM:
	case GYR_CK_SUPERVISE: case GYR_CK_STRIDE_GAIN: case GYR_CK_LOG_DIR: case GYR_CK_LOG_KEEP:
	case GYR_CK_INTERFACE: case GYR_CK_FD: case GYR_CK_ID_SYNC: case GYR_CK_ID_SENSOR0:
	case GYR_CK_ID_SENSOR1: case GYR_CK_ID_SENSOR2: case GYR_CK_ID_SENSOR_FD:
	case GYR_CK_ID_COMMAND: case GYR_CK_ID_CORRECTION:
	case GYR_CK_ID_COMMAND_FD: case GYR_CK_ID_RATE: case GYR_CK_ID_ACCEL:
	case GYR_CK_ID_STATUS: case GYR_CK_LCM_URL: case GYR_CK_LCM_DECIMATE:
	case GYR_CK_LCM_SPLIT: case GYR_CK_LCM_SLOTS: case GYR_CK_LCM_BATCH: case GYR_CK_RT_PRIORITY:
	case GYR_CK_RT_CPU: case GYR_CK_RT_MLOCK: case GYR_CK_COUNT:
		break;
	}
	return NULL;
}

static uint32_t *id_field(struct gyr_can_ids *ids, enum gyr_config_key k)
{
	switch (k) {
	case GYR_CK_ID_SYNC: return &ids->sync;
	case GYR_CK_ID_SENSOR0: return &ids->sensor[0];
	case GYR_CK_ID_SENSOR1: return &ids->sensor[1];
	case GYR_CK_ID_SENSOR2: return &ids->sensor[2];
	case GYR_CK_ID_SENSOR_FD: return &ids->sensor_fd;
	case GYR_CK_ID_COMMAND: return &ids->command;
	case GYR_CK_ID_CORRECTION: return &ids->correction;
	case GYR_CK_ID_COMMAND_FD: return &ids->command_fd;
	case GYR_CK_ID_RATE: return &ids->rate;
	case GYR_CK_ID_ACCEL: return &ids->accel;
	case GYR_CK_ID_STATUS: return &ids->status;
	case GYR_CK_RATE_HZ: case GYR_CK_MODE: case GYR_CK_I_LIMIT_A:
	case GYR_CK_GAMMA_MAX_RAD: case GYR_CK_STALE_AFTER_PERIODS: case GYR_CK_STALE_AFTER_S:
	case GYR_CK_HOLD_MAX_S:
	case GYR_CK_SYNC_TIMEOUT_S: case GYR_CK_INNOVATION_MAX_RAD: case GYR_CK_STUCK_AFTER_S: case GYR_CK_J: case GYR_CK_N: case GYR_CK_M:
	case GYR_CK_SUPERVISE: case GYR_CK_STRIDE_GAIN: case GYR_CK_RESTART_X3_TAU_S:
	case GYR_CK_GAMMA_RATE_MAX_RAD_S:
	case GYR_CK_EXCITE_A: case GYR_CK_EXCITE_HOLD_S:
	case GYR_CK_CHI: case GYR_CK_OBSERVER_FORM: case GYR_CK_T: case GYR_CK_CONTROL_FORM:
	case GYR_CK_W0: case GYR_CK_H_NOM: case GYR_CK_K_D: case GYR_CK_INTERFACE:
	case GYR_CK_FD: case GYR_CK_LCM_URL: case GYR_CK_LCM_DECIMATE: case GYR_CK_LCM_SPLIT:
	case GYR_CK_LCM_SLOTS: case GYR_CK_LCM_BATCH: case GYR_CK_RT_PRIORITY: case GYR_CK_RT_CPU:
	case GYR_CK_RT_MLOCK: case GYR_CK_COMP_MODE: case GYR_CK_COMP_FRICTION:
	case GYR_CK_COMP_TRACK_TAU_S: case GYR_CK_COMP_ACCEL: case GYR_CK_COMP_FUSE_ORDER:
	case GYR_CK_COMP_FUSE_TAU_S: case GYR_CK_COMP_FUSE_X3: case GYR_CK_COMP_FUSE_LEAD:
	case GYR_CK_COMP_GATE_NOISE_RAD_S: case GYR_CK_COMP_GATE_FACTOR:
	case GYR_CK_COMP_GATE_TAU_S: case GYR_CK_COMP_GATE_BAND_HZ: case GYR_CK_BITRATE:
	case GYR_CK_DATA_BITRATE: case GYR_CK_TX_CORRECTION_HZ: case GYR_CK_TX_RATE_HZ:
	case GYR_CK_TX_ACCEL_HZ: case GYR_CK_TX_STATUS_HZ: case GYR_CK_LOG_DIR:
	case GYR_CK_LOG_MAX_SIZE_MB: case GYR_CK_LOG_MAX_AGE_S: case GYR_CK_LOG_KEEP:
	case GYR_CK_COUNT:
		break;
	}
	return NULL;
}

static bool in_range(const struct keydef *kd, double v)
{
	return (kd->lo_open ? v > kd->lo : v >= kd->lo) && v <= kd->hi;
}

static const char *range_text(const struct keydef *kd, char *buf, size_t n)
{
	snprintf(buf, n, "%s%.10g, %.10g]%s%s", kd->lo_open ? "(" : "[", kd->lo, kd->hi,
		 kd->unit[0] ? " " : "", kd->unit);
	return buf;
}

/* Why v is not a name Linux gives a network interface (dev_valid_name:
 * 1..IFNAMSIZ-1 bytes, not "." or "..", no '/', ':' or white space), or
 * one gyrod refuses (quotes: a value is not quoted in this file), or NULL. */
static const char *iface_problem(const char *v)
{
	if (strlen(v) >= GYR_CONFIG_IFACE_MAX)
		return "is longer than 15 characters (IFNAMSIZ - 1)";
	if (!strcmp(v, ".") || !strcmp(v, ".."))
		return "is not an interface name";
	if (strpbrk(v, "\"'"))
		return "holds a quote: values are not quoted (interface = can0)";
	for (const unsigned char *p = (const unsigned char *)v; *p; p++)
		if (*p == '/' || *p == ':' || *p <= ' ' || *p == 0x7f)
			return "holds '/', ':', a blank or a control character: not an interface "
			       "name";
	return NULL;
}

/* The digits of v up to stop (or the end) as a number in [lo, hi]. */
static bool url_number(const char *v, const char *stop, long lo, long hi)
{
	long n = 0;

	if (v == stop || !*v)
		return false;
	for (; *v && v != stop; v++) {
		if (*v < '0' || *v > '9' || n > hi)
			return false;
		n = n * 10 + (*v - '0');
	}
	return n >= lo && n <= hi;
}

/* udpm's network: a multicast IPv4 address (224..239.x.x.x) and a port. */
static bool udpm_network_ok(const char *net, const char *end)
{
	const char *p = net;
	unsigned part = 0;

	if (net == end)
		return true; /* LCM's default group */
	for (; part < 4; part++) {
		const char *q = p;
		while (q < end && *q >= '0' && *q <= '9')
			q++;
		if (q == p || q - p > 3 || !url_number(p, q, part ? 0 : 224, part ? 255 : 239))
			return false;
		if (part < 3 && (q >= end || *q != '.'))
			return false;
		p = q + 1;
	}
	return p[-1] == ':' && url_number(p, end, 1, 65535);
}

/* udpm's options: ttl=0..255, recv_buf_size=N, transmit_only=true|false. */
static bool udpm_options_ok(const char *o)
{
	while (*o) {
		const char *amp = strchr(o, '&'), *end = amp ? amp : o + strlen(o);
		const char *eq = memchr(o, '=', (size_t)(end - o));

		if (!eq)
			return false;
		if (!strncmp(o, "ttl=", 4) && eq == o + 3) {
			if (!url_number(eq + 1, end, 0, 255))
				return false;
		} else if (!strncmp(o, "recv_buf_size=", 14) && eq == o + 13) {
			if (!url_number(eq + 1, end, 1, 1L << 30))
				return false;
		} else if (!strncmp(o, "transmit_only=", 14) && eq == o + 13) {
			size_t n = (size_t)(end - eq - 1);
			if (!(n == 4 && !strncmp(eq + 1, "true", 4)) &&
			    !(n == 5 && !strncmp(eq + 1, "false", 5)))
				return false;
		} else {
			return false;
		}
		o = amp ? amp + 1 : end;
	}
	return true;
}

/* Why v is not an LCM URL liblcm would open (provider://network?options,
 * its providers, and udpm's address and options, which it would reject
 * only at start), or NULL. */
static const char *url_problem(const char *v)
{
	static const char *const providers[] = { "udpm", "mpudpm", "tcpq", "memq", "file" };
	const char *sep = strstr(v, "://"), *net, *q;
	size_t plen;
	unsigned i;

	if (!sep)
		return "is not an LCM URL (provider://...) or none";
	plen = (size_t)(sep - v);
	for (i = 0; i < sizeof providers / sizeof providers[0]; i++)
		if (strlen(providers[i]) == plen && !strncmp(v, providers[i], plen))
			break;
	if (i == sizeof providers / sizeof providers[0])
		return "has no LCM provider (udpm, mpudpm, tcpq, memq, file)";
	net = sep + 3;
	q = strchr(net, '?');
	if (i == 0 && !udpm_network_ok(net, q ? q : net + strlen(net)))
		return "is not udpm://GROUP:PORT with a multicast group (224..239.x.x.x) and a "
		       "port 1..65535";
	if (i == 0 && q && !udpm_options_ok(q + 1))
		return "has an option udpm does not take (ttl=0..255, recv_buf_size=N, "
		       "transmit_only=true|false, joined by &)";
	if (i == 4 && (net[0] == '\0' || net[0] == '?'))
		return "names no file";
	return NULL;
}

/* Store value into key k of channel ch.  0 or -1 with err at line. */
static int store(struct gyr_config *c, enum gyr_config_key k, unsigned ch, const char *v,
		 unsigned line, struct gyr_config_error *err)
{
	const struct keydef *kd = &keys[k];
	char rng[96];
	long long iv;
	double dv;
	bool bv;

	switch (kd->type) {
	case T_REAL_AUTO:
		if (!strcmp(v, "auto"))
			break; /* derived by gyr_config_finish */
		/* fall through */
	case T_REAL:
		if (!parse_real(v, &dv))
			return fail(err, line, "%s: '%s' is not a number", kd->name, v);
		if (!in_range(kd, dv))
			return fail(err, line, "%s: %s is out of range %s", kd->name, v,
				    range_text(kd, rng, sizeof rng));
		*real_field(c, k, ch) = dv;
		break;
	case T_NONZERO:
		if (!parse_real(v, &dv))
			return fail(err, line, "%s: '%s' is not a number", kd->name, v);
		if (!(dv < 0.0 || dv > 0.0) || fabs(dv) > kd->hi)
			return fail(err, line, "%s: %s is out of range (0 < |%s| <= %.10g %s)",
				    kd->name, v, kd->name, kd->hi, kd->unit);
		*real_field(c, k, ch) = dv;
		break;
	case T_UINT:
	case T_INT:
	case T_POW2:
		if (k == GYR_CK_RT_CPU && !strcmp(v, "auto")) {
			c->rt_cpu = GYR_CONFIG_CPU_AUTO;
			break;
		}
		if (!parse_int(v, false, kd->type == T_INT, &iv))
			return fail(err, line, "%s: '%s' is not an integer%s", kd->name, v,
				    k == GYR_CK_RT_CPU ? " or 'auto'" : "");
		if ((double)iv < kd->lo || (double)iv > kd->hi)
			return fail(err, line, "%s: %s is out of range [%.10g, %.10g]", kd->name, v,
				    kd->lo, kd->hi);
		if (kd->type == T_POW2 && (iv & (iv - 1)) != 0)
			return fail(err, line, "%s: %s is not a power of two", kd->name, v);
		if (k == GYR_CK_LCM_DECIMATE)
			c->lcm_decimate = (unsigned)iv;
		else if (k == GYR_CK_LCM_SPLIT)
			c->lcm_split = (unsigned)iv;
		else if (k == GYR_CK_LCM_SLOTS)
			c->lcm_slots = (unsigned)iv;
		else if (k == GYR_CK_LCM_BATCH)
			c->lcm_batch = (unsigned)iv;
		else if (k == GYR_CK_LOG_KEEP)
			c->log_keep = (unsigned)iv;
		else if (k == GYR_CK_COMP_FUSE_ORDER)
			c->loop.comp.fuse_order = (unsigned)iv;
		else if (k == GYR_CK_RT_PRIORITY)
			c->rt_priority = (int)iv;
		else
			c->rt_cpu = (int)iv;
		break;
	case T_ID:
		if (!parse_int(v, true, false, &iv))
			return fail(err, line, "%s: '%s' is not a CAN identifier (decimal or 0x-hex)",
				    kd->name, v);
		if (iv > 0x7FF)
			return fail(err, line, "%s: %s is out of range [0, 0x7FF] (11-bit ids only)",
				    kd->name, v);
		*id_field(&c->loop.ids, k) = (uint32_t)iv;
		break;
	case T_BOOL:
		if (!parse_bool(v, &bv))
			return fail(err, line, "%s: '%s' is not a boolean (true/false, yes/no, on/off, 1/0)",
				    kd->name, v);
		if (k == GYR_CK_FD)
			c->loop.fd = bv;
		else if (k == GYR_CK_SUPERVISE)
			c->loop.supervise = bv;
		else if (k == GYR_CK_STRIDE_GAIN)
			c->loop.stride_gain = bv;
		else
			c->rt_mlock = bv;
		break;
	case T_FORM3:
	case T_FORM2: {
		enum gyr_form f;
		if (gyr_form_parse(v, &f) != GYR_OK)
			return fail(err, line,
				    "%s: unknown form '%s' (paper, binomial, butterworth, itae)",
				    kd->name, v);
		if (kd->type == T_FORM2 && f == GYR_FORM_PAPER)
			return fail(err, line, "%s: form 'paper' is of the 3rd order: observer only",
				    kd->name);
		if (kd->type == T_FORM3)
			c->loop.spec[ch].observer_form = f;
		else
			c->loop.spec[ch].control_form = f;
		break;
	}
	case T_COMP_MODE:
		if (!strcmp(v, "none"))
			c->loop.comp.mode = GYR_COMP_NONE;
		else if (!strcmp(v, "algorithmic"))
			c->loop.comp.mode = GYR_COMP_ALGORITHMIC;
		else if (!strcmp(v, "circuit"))
			c->loop.comp.mode = GYR_COMP_CIRCUIT;
		else
			return fail(err, line, "mode: 'none', 'algorithmic' or 'circuit', not '%s'", v);
		break;
	case T_FRICTION:
		if (!strcmp(v, "startup"))
			c->loop.comp.friction_mode = GYR_COMP_FRICTION_STARTUP;
		else if (!strcmp(v, "config"))
			c->loop.comp.friction_mode = GYR_COMP_FRICTION_CONFIG;
		else
			return fail(err, line, "friction: 'startup' or 'config', not '%s'", v);
		break;
	case T_ACCEL:
		if (!strcmp(v, "x3"))
			c->loop.comp.accel_mode = GYR_COMP_ACCEL_X3;
		else if (!strcmp(v, "fused"))
			c->loop.comp.accel_mode = GYR_COMP_ACCEL_FUSED;
		else
			return fail(err, line, "accel: 'x3' or 'fused', not '%s'", v);
		break;
	case T_MODE:
		if (!strcmp(v, "timer"))
			c->mode = GYR_CONFIG_MODE_TIMER;
		else if (!strcmp(v, "sync"))
			c->mode = GYR_CONFIG_MODE_SYNC;
		else
			return fail(err, line, "mode: 'timer' or 'sync', not '%s'", v);
		break;
	case T_IFACE: {
		const char *why = iface_problem(v);
		if (why)
			return fail(err, line, "interface: '%s' %s", v, why);
		snprintf(c->iface, sizeof c->iface, "%s", v);
		break;
	}
	case T_PATH:
		if (strlen(v) >= GYR_CONFIG_PATH_MAX)
			return fail(err, line, "dir: longer than %u characters", GYR_CONFIG_PATH_MAX - 1);
		if (!strcmp(v, "none"))
			c->log_dir[0] = '\0';
		else
			snprintf(c->log_dir, sizeof c->log_dir, "%s", v);
		break;
	case T_URL: {
		const char *why = strcmp(v, "none") ? url_problem(v) : NULL;
		if (strlen(v) >= GYR_CONFIG_URL_MAX)
			return fail(err, line, "url: longer than %u characters", GYR_CONFIG_URL_MAX - 1);
		if (why)
			return fail(err, line, "url: '%s' %s", v, why);
		if (!strcmp(v, "none"))
			c->lcm_url[0] = '\0';
		else
			snprintf(c->lcm_url, sizeof c->lcm_url, "%s", v);
		break;
	}
	}
	return 0;
}

static bool find_key(enum sec s, const char *name, enum gyr_config_key *k)
{
	for (unsigned i = 0; i < GYR_CK_COUNT; i++)
		if (keys[i].sec == s && !strcmp(keys[i].name, name)) {
			*k = (enum gyr_config_key)i;
			return true;
		}
	return false;
}

/* "loop" -> S_LOOP; "channel.1" -> S_CHANNEL, ch 1; "channel" -> all (ch 3). */
static bool find_section(const char *name, enum sec *s, unsigned *ch)
{
	*ch = 0;
	if (!strncmp(name, "channel", 7)) {
		*s = S_CHANNEL;
		if (name[7] == '\0') {
			*ch = GYR_LOOP_CHANNELS;
			return true;
		}
		if (name[7] == '.' && name[8] >= '0' && name[8] < '0' + (int)GYR_LOOP_CHANNELS &&
		    name[9] == '\0') {
			*ch = (unsigned)(name[8] - '0');
			return true;
		}
		return false;
	}
	for (unsigned i = 0; i < sizeof sec_names / sizeof sec_names[0]; i++)
		if (i != S_CHANNEL && !strcmp(name, sec_names[i])) {
			*s = (enum sec)i;
			return true;
		}
	return false;
}

static bool blank(char ch)
{
	return ch == ' ' || ch == '\t';
}

/* Trim blanks on both ends of buf[0..n) in place; returns the new start. */
static char *trim(char *buf, size_t *n)
{
	char *p = buf;

	while (*n && blank(*p)) {
		p++;
		(*n)--;
	}
	while (*n && blank(p[*n - 1]))
		(*n)--;
	p[*n] = '\0';
	return p;
}

static int set_in(struct gyr_config *c, enum sec s, unsigned ch, const char *section,
		  const char *key, const char *value, unsigned line, unsigned set,
		  struct gyr_config_error *err)
{
	enum gyr_config_key k;
	unsigned from = ch, to = ch + 1;

	if (!find_key(s, key, &k))
		return fail(err, line, "unknown key '%s' in [%s]", key, section);
	if (!value[0])
		return fail(err, line, "%s: empty value", key);
	if (ch == GYR_LOOP_CHANNELS) {
		from = 0;
		to = GYR_LOOP_CHANNELS;
	}
	for (unsigned j = from; j < to; j++) {
		if (line && c->line[k][j])
			return fail(err, line, "duplicate key '%s' in [%s] (first set on line %u)",
				    key, section, c->line[k][j]);
		if (store(c, k, j, value, line, err))
			return -1;
		c->line[k][j] = line;
	}
	c->explicit_value[k] = strcmp(value, "auto") != 0; /* "auto": derived */
	c->set_by[k] = set;
	return 0;
}

int gyr_config_set(struct gyr_config *c, const char *section, const char *key,
		   const char *value, unsigned line, struct gyr_config_error *err)
{
	char sec[GYR_CONFIG_LINE_MAX + 1], k[GYR_CONFIG_LINE_MAX + 1], v[GYR_CONFIG_LINE_MAX + 1];
	size_t n;
	enum sec s;
	unsigned ch;

	if (!section || !key || !value || strlen(section) > GYR_CONFIG_LINE_MAX ||
	    strlen(key) > GYR_CONFIG_LINE_MAX || strlen(value) > GYR_CONFIG_LINE_MAX)
		return fail(err, line, "section, key or value missing or too long");
	n = strlen(section);
	section = trim(strcpy(sec, section), &n);
	n = strlen(key);
	key = trim(strcpy(k, key), &n);
	n = strlen(value);
	value = trim(strcpy(v, value), &n);
	if (!find_section(section, &s, &ch))
		return fail(err, line, "unknown section [%s]", section);
	return set_in(c, s, ch, section, key, value, line, line ? 0 : ++c->n_sets, err);
}

int gyr_config_split_assignment(const char *s, char *section, size_t section_len, char *key,
				size_t key_len, char *value, size_t value_len,
				struct gyr_config_error *err)
{
	const char *eq = s ? strchr(s, '=') : NULL, *dot = NULL;
	char buf[GYR_CONFIG_LINE_MAX + 1];
	size_t ns, nk, nv;

	for (const char *p = s; eq && p < eq; p++)
		if (*p == '.')
			dot = p;
	if (!eq || !dot)
		return fail(err, 0, "not SECTION.KEY=VALUE");
	ns = (size_t)(dot - s);
	nk = (size_t)(eq - dot - 1);
	nv = strlen(eq + 1);
	if (ns > GYR_CONFIG_LINE_MAX || nk > GYR_CONFIG_LINE_MAX || nv > GYR_CONFIG_LINE_MAX)
		return fail(err, 0, "longer than %u characters", GYR_CONFIG_LINE_MAX);
	memcpy(buf, s, ns);
	buf[ns] = '\0';
	snprintf(section, section_len, "%s", trim(buf, &ns));
	memcpy(buf, dot + 1, nk);
	buf[nk] = '\0';
	snprintf(key, key_len, "%s", trim(buf, &nk));
	memcpy(buf, eq + 1, nv);
	buf[nv] = '\0';
	snprintf(value, value_len, "%s", trim(buf, &nv));
	if (!ns || !nk || !nv)
		return fail(err, 0, "not SECTION.KEY=VALUE (a part is empty)");
	if (ns >= section_len || nk >= key_len || nv >= value_len)
		return fail(err, 0, "a part is too long");
	return 0;
}

/* ---- the text --------------------------------------------------------------- */


static int parse_line(struct gyr_config *c, char *s, size_t n, unsigned line, enum sec *cur,
		      unsigned *cur_ch, char *cur_name, struct gyr_config_error *err)
{
	char *eq, *key, *val;
	size_t kn, vn;

	s = trim(s, &n);
	if (n == 0 || s[0] == '#' || s[0] == ';')
		return 0;
	if (s[0] == '[') {
		enum sec sec;
		unsigned ch, idx;
		char *close = strchr(s, ']');
		char after;

		if (!close)
			return fail(err, line, "section header without ']'");
		after = close[1 + strspn(close + 1, " \t")];
		if (after != '\0' && after != '#' && after != ';')
			return fail(err, line, "text after the section header");
		*close = '\0';
		kn = strlen(s + 1);
		key = trim(s + 1, &kn);
		if (!find_section(key, &sec, &ch) || ch == GYR_LOOP_CHANNELS)
			return fail(err, line,
				    "unknown section [%s] (loop, can, lcm, log, rt, comp, channel.0..channel.%u)",
				    key, GYR_LOOP_CHANNELS - 1);
		idx = sec == S_CHANNEL ? GYR_CS_CHANNEL0 + ch
		      : sec == S_LOOP  ? GYR_CS_LOOP
		      : sec == S_CAN   ? GYR_CS_CAN
		      : sec == S_LCM   ? GYR_CS_LCM
		      : sec == S_COMP  ? GYR_CS_COMP
		      : sec == S_LOG   ? GYR_CS_LOG
				       : GYR_CS_RT;
		if (c->section_line[idx])
			return fail(err, line, "duplicate section [%s] (first on line %u)", key,
				    c->section_line[idx]);
		c->section_line[idx] = line;
		*cur = sec;
		*cur_ch = ch;
		snprintf(cur_name, 16, "%s", key);
		return 0;
	}
	eq = strchr(s, '=');
	if (!eq)
		return fail(err, line, "expected 'key = value' or '[section]'");
	if (!cur_name[0])
		return fail(err, line, "key outside a section");
	*eq = '\0';
	kn = (size_t)(eq - s);
	key = trim(s, &kn);
	if (kn == 0)
		return fail(err, line, "missing key before '='");
	val = eq + 1;
	/* a trailing comment starts at a blank followed by '#' or ';' */
	for (char *p = val; *p; p++)
		if ((*p == '#' || *p == ';') && (p == val || blank(p[-1]))) {
			*p = '\0';
			break;
		}
	vn = strlen(val);
	val = trim(val, &vn);
	return set_in(c, *cur, *cur_ch, cur_name, key, val, line, 0, err);
}

int gyr_config_parse(struct gyr_config *c, const char *text, size_t len,
		     struct gyr_config_error *err)
{
	char buf[GYR_CONFIG_LINE_MAX + 1];
	char cur_name[16] = "";
	enum sec cur = S_LOOP;
	unsigned cur_ch = 0, line = 0;
	size_t pos = 0;

	while (pos < len) {
		size_t end = pos, n;

		line++;
		while (end < len && text[end] != '\n')
			end++;
		n = end - pos;
		if (n && text[pos + n - 1] == '\r')
			n--;
		if (n > GYR_CONFIG_LINE_MAX)
			return fail(err, line, "line longer than %u characters", GYR_CONFIG_LINE_MAX);
		memcpy(buf, text + pos, n);
		buf[n] = '\0';
		if (memchr(buf, '\0', n))
			return fail(err, line, "NUL byte in the line");
		for (size_t i = 0; i < n; i++)
			if ((unsigned char)buf[i] < 0x20 && buf[i] != '\t')
				return fail(err, line, "control character 0x%02x in the line",
					    (unsigned)(unsigned char)buf[i]);
		if (parse_line(c, buf, n, line, &cur, &cur_ch, cur_name, err))
			return -1;
		pos = end + 1;
	}
	return 0;
}

/* ---- cross-checks and designs --------------------------------------------- */

static unsigned key_line(const struct gyr_config *c, enum gyr_config_key k)
{
	return c->line[k][0];
}

static unsigned first_line(unsigned a, unsigned b)
{
	return a ? a : b;
}

/* When key k was set last: its line, or after every line when an override
 * set it (the overrides come after the file). */
static unsigned long long key_order(const struct gyr_config *c, enum gyr_config_key k)
{
	return c->set_by[k] ? 0x100000000ULL + c->set_by[k] : c->line[k][0];
}

/* An error already in err (fail) that is about key k: when no line of the
 * file holds it, the override that set it.  -1. */
static int blame(struct gyr_config_error *err, const struct gyr_config *c, enum gyr_config_key k)
{
	if (err && !err->line)
		err->set = c->set_by[k];
	return -1;
}

/* Said after the rate in a design error when the file does not hold it. */
static const char *rate_origin(const struct gyr_config *c)
{
	return c->explicit_value[GYR_CK_RATE_HZ] && !key_line(c, GYR_CK_RATE_HZ)
		       ? " (rate_hz from the command line)"
		       : "";
}

/* A warning at line (kept while there is room). */
#if defined(__GNUC__)
__attribute__((format(printf, 3, 4)))
#endif
static void warn_at(struct gyr_config_warnings *w, unsigned line, const char *fmt, ...)
{
	va_list ap;

	if (!w || w->n >= GYR_CONFIG_WARN_MAX)
		return;
	w->w[w->n].line = line;
	va_start(ap, fmt);
	vsnprintf(w->w[w->n].reason, sizeof w->w[w->n].reason, fmt, ap);
	va_end(ap);
	w->n++;
}

/* The freshness keys: derived from the rate unless given (stale_after_s,
 * when a number, over stale_after_periods); a given one that contradicts
 * the rate is warned about. */
static int finish_freshness(struct gyr_config *c, struct gyr_config_error *err,
			    struct gyr_config_warnings *warn)
{
	const double rate = c->loop.rate_hz;
	const bool stale_s = c->explicit_value[GYR_CK_STALE_AFTER_S];
	const bool stale_p = c->explicit_value[GYR_CK_STALE_AFTER_PERIODS];

	if (!stale_s)
		c->loop.stale_after_s = c->stale_after_periods / rate;
	if (!c->explicit_value[GYR_CK_HOLD_MAX_S])
		c->loop.hold_max_s = fmax(GYR_CONFIG_HOLD_DEFAULT_S, c->loop.stale_after_s);
	if (c->loop.hold_max_s < c->loop.stale_after_s) {
		fail(err, first_line(key_line(c, GYR_CK_HOLD_MAX_S), key_line(c, GYR_CK_STALE_AFTER_S)),
		     "hold_max_s (%g s) must not be shorter than stale_after_s (%g s)",
		     c->loop.hold_max_s, c->loop.stale_after_s);
		return blame(err, c, c->set_by[GYR_CK_HOLD_MAX_S] ? GYR_CK_HOLD_MAX_S
								  : GYR_CK_STALE_AFTER_S);
	}
	if ((stale_s || stale_p) && c->loop.stale_after_s * rate < 1.0)
		warn_at(warn,
			key_line(c, stale_s ? GYR_CK_STALE_AFTER_S : GYR_CK_STALE_AFTER_PERIODS),
			"warning: stale_after %g s is %.3g periods at %g Hz: a sample goes stale "
			"before the next one is due%s",
			c->loop.stale_after_s, c->loop.stale_after_s * rate, rate,
			stale_s ? " (stale_after_periods follows the rate)" : "");
	if (c->explicit_value[GYR_CK_HOLD_MAX_S] && c->loop.hold_max_s * rate < 2.0)
		warn_at(warn, key_line(c, GYR_CK_HOLD_MAX_S),
			"warning: hold_max_s %g s is %.3g periods at %g Hz: one late sample takes "
			"the channel to zero current",
			c->loop.hold_max_s, c->loop.hold_max_s * rate, rate);
	return 0;
}

int gyr_config_finish(struct gyr_config *c, struct gyr_discrete d[GYR_LOOP_CHANNELS],
		      struct gyr_config_error *err)
{
	return gyr_config_finish_warn(c, d, err, NULL);
}

int gyr_config_finish_warn(struct gyr_config *c, struct gyr_discrete d[GYR_LOOP_CHANNELS],
			   struct gyr_config_error *err, struct gyr_config_warnings *warn)
{
	struct gyr_discrete dd[GYR_LOOP_CHANNELS];
	enum { N_IDS = GYR_CK_ID_STATUS - GYR_CK_ID_SYNC + 1 };
	const uint32_t *id[N_IDS];
	struct gyr_loop_bus bus;
	char why[200];
	int rc;

	if (warn)
		warn->n = 0;
	if (finish_freshness(c, err, warn))
		return -1;
	if (!(c->loop.excite_A <= c->loop.i_limit_A))
		return fail(err, key_line(c, GYR_CK_EXCITE_A),
			    "excite_A %g A is above i_limit_A %g A", c->loop.excite_A,
			    c->loop.i_limit_A);
	/* Distinct ids: the later of two equal ones is the error. */
	for (unsigned i = 0; i < N_IDS; i++)
		id[i] = id_field(&c->loop.ids, (enum gyr_config_key)(GYR_CK_ID_SYNC + i));
	for (unsigned i = 0; i < N_IDS; i++)
		for (unsigned j = i + 1; j < N_IDS; j++) {
			enum gyr_config_key ki = (enum gyr_config_key)(GYR_CK_ID_SYNC + i);
			enum gyr_config_key kj = (enum gyr_config_key)(GYR_CK_ID_SYNC + j);

			if (*id[i] != *id[j])
				continue;
			if (key_order(c, ki) > key_order(c, kj)) {
				enum gyr_config_key t = ki;
				ki = kj;
				kj = t;
			}
			fail(err, key_line(c, kj), "%s: 0x%03X is also %s's identifier", keys[kj].name,
			     (unsigned)*id[i], keys[ki].name);
			return blame(err, c, kj);
		}
	/* Each channel designed at the rate: the error goes to the channel's
	 * section, or to the rate when the channel is the defaults. */
	for (unsigned j = 0; j < GYR_LOOP_CHANNELS; j++) {
		struct gyr_gains g;
		unsigned line = first_line(c->section_line[GYR_CS_CHANNEL0 + j],
					   key_line(c, GYR_CK_RATE_HZ));

		rc = gyr_design_gains(&c->loop.spec[j], &g, why, sizeof why);
		if (rc != GYR_OK)
			return fail(err, line, "channel.%u: design rejected: %s", j, why);
		rc = gyr_design_discretize(&c->loop.spec[j], &g, 1.0 / c->loop.rate_hz, &dd[j], why,
					   sizeof why);
		if (rc != GYR_OK) {
			fail(err, line, "channel.%u: design rejected at %g Hz%s: %s", j,
			     c->loop.rate_hz, rate_origin(c), why);
			return blame(err, c, GYR_CK_RATE_HZ);
		}
		/* In timer mode a command reaches the motor up to a period after
		 * its sample (the loop's wake-up is not aligned with the
		 * sensor's), so the design must tolerate a full period of delay;
		 * in sync mode the plant waits for the command.  The test is the
		 * loop's radius with one period of delay (one 6x6 eigenproblem);
		 * the margin's frequency sweep, which costs ~100 times more,
		 * only words the error. */
		double rho1 = NAN;
		struct gyr_delay_margin dm;
		unsigned at = first_line(line, key_line(c, GYR_CK_MODE));
		if (c->mode != GYR_CONFIG_MODE_TIMER ||
		    (gyr_design_late_rho(&c->loop.spec[j], &dd[j], 1, &rho1) == GYR_OK &&
		     rho1 < 1.0))
			continue;
		if (gyr_design_delay_margin(&c->loop.spec[j], &dd[j], &dm) == GYR_OK &&
		    isfinite(dm.tau_periods))
			return fail(err, at,
				    "channel.%u: design rejected at %g Hz%s in timer mode: the loop "
				    "tolerates %.3g periods (%.3g ms) of command delay and timer "
				    "mode adds up to one: raise rate_hz or use sync mode",
				    j, c->loop.rate_hz, rate_origin(c), dm.tau_periods,
				    dm.tau_s * 1e3);
		return fail(err, at,
			    "channel.%u: design rejected at %g Hz%s in timer mode: one period of "
			    "command delay, which timer mode adds, leaves max|z| = %.6g: raise "
			    "rate_hz or use sync mode",
			    j, c->loop.rate_hz, rate_origin(c), rho1);
	}
	/* The loop's own rules (the same ones a reload meets). */
	rc = gyr_loop_prepare(&c->loop, dd, why, sizeof why);
	if (rc != GYR_OK)
		return fail(err, 0, "%s", why);
	/* The bus: every frame at its worst case must leave room (gyrod warns
	 * above GYR_LOOP_BUS_WARN; this refuses). */
	if (gyr_config_bus_load(c, &bus) != GYR_OK)
		return fail(err, key_line(c, GYR_CK_BITRATE), "bus load: bad bit rates");
	if (bus.load > GYR_LOOP_BUS_MAX) {
		fail(err, first_line(key_line(c, GYR_CK_BITRATE), key_line(c, GYR_CK_RATE_HZ)),
		     "worst-case bus load %.1f%% of %g bit/s%s at %g Hz is above %.0f%%: "
		     "lower rate_hz or the [can] tx_*_hz rates, use fd, or a faster bus",
		     100.0 * bus.load, c->can_bitrate, c->loop.fd ? " (CAN FD)" : "",
		     c->loop.rate_hz, 100.0 * GYR_LOOP_BUS_MAX);
		return blame(err, c, c->set_by[GYR_CK_RATE_HZ] ? GYR_CK_RATE_HZ : GYR_CK_BITRATE);
	}
	if (d)
		memcpy(d, dd, sizeof dd);
	return 0;
}

int gyr_config_bus_load(const struct gyr_config *c, struct gyr_loop_bus *b)
{
	if (c == NULL)
		return GYR_EINVAL;
	return gyr_loop_bus_load(&c->loop, c->mode == GYR_CONFIG_MODE_SYNC, c->can_bitrate,
				 c->can_data_bitrate, b) == 0
		       ? GYR_OK
		       : GYR_EINVAL;
}

/* The value of key k (channel ch) in a and b differs. */
static bool key_differs(const struct gyr_config *a, const struct gyr_config *b,
			enum gyr_config_key k, unsigned ch)
{
	/* real_field and id_field only compute addresses: nothing is written */
	struct gyr_config *wa = (struct gyr_config *)(uintptr_t)a;
	struct gyr_config *wb = (struct gyr_config *)(uintptr_t)b;
	const struct gyr_comp_config *ca = &a->loop.comp, *cb = &b->loop.comp;

	switch (keys[k].type) {
	case T_REAL:
	case T_REAL_AUTO:
	case T_NONZERO: {
		double x = *real_field(wa, k, ch), y = *real_field(wb, k, ch);
		return x < y || x > y;
	}
	case T_ID:
		return *id_field(&wa->loop.ids, k) != *id_field(&wb->loop.ids, k);
	case T_UINT:
	case T_INT:
	case T_POW2:
		if (k == GYR_CK_LCM_DECIMATE)
			return a->lcm_decimate != b->lcm_decimate;
		if (k == GYR_CK_LCM_SPLIT)
			return a->lcm_split != b->lcm_split;
		if (k == GYR_CK_LCM_SLOTS)
			return a->lcm_slots != b->lcm_slots;
		if (k == GYR_CK_LCM_BATCH)
			return a->lcm_batch != b->lcm_batch;
		if (k == GYR_CK_COMP_FUSE_ORDER)
			return ca->fuse_order != cb->fuse_order;
		if (k == GYR_CK_LOG_KEEP)
			return a->log_keep != b->log_keep;
		if (k == GYR_CK_RT_PRIORITY)
			return a->rt_priority != b->rt_priority;
		return a->rt_cpu != b->rt_cpu;
	case T_BOOL:
		if (k == GYR_CK_FD)
			return a->loop.fd != b->loop.fd;
		if (k == GYR_CK_SUPERVISE)
			return a->loop.supervise != b->loop.supervise;
		if (k == GYR_CK_STRIDE_GAIN)
			return a->loop.stride_gain != b->loop.stride_gain;
		return a->rt_mlock != b->rt_mlock;
	case T_FORM3:
		return a->loop.spec[ch].observer_form != b->loop.spec[ch].observer_form;
	case T_FORM2:
		return a->loop.spec[ch].control_form != b->loop.spec[ch].control_form;
	case T_COMP_MODE:
		return ca->mode != cb->mode;
	case T_FRICTION:
		return ca->friction_mode != cb->friction_mode;
	case T_ACCEL:
		return ca->accel_mode != cb->accel_mode;
	case T_MODE:
		return a->mode != b->mode;
	case T_IFACE:
		return strcmp(a->iface, b->iface) != 0;
	case T_URL:
		return strcmp(a->lcm_url, b->lcm_url) != 0;
	case T_PATH:
		return strcmp(a->log_dir, b->log_dir) != 0;
	}
	return true;
}

enum gyr_config_key gyr_config_restart_key(const struct gyr_config *a, const struct gyr_config *b)
{
	for (unsigned k = 0; k < GYR_CK_COUNT; k++) {
		unsigned nch = keys[k].sec == S_CHANNEL ? GYR_LOOP_CHANNELS : 1u;

		if (!keys[k].restart)
			continue;
		for (unsigned ch = 0; ch < nch; ch++)
			if (key_differs(a, b, (enum gyr_config_key)k, ch))
				return (enum gyr_config_key)k;
	}
	return GYR_CK_COUNT;
}

bool gyr_config_key_restart(enum gyr_config_key k)
{
	return (unsigned)k < GYR_CK_COUNT && keys[k].restart;
}
