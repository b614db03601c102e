/*
 * gyr_config.h - gyrod's configuration: an INI text held in memory parsed
 * into a struct gyr_loop_config plus the daemon's own options, with the
 * line of every error.  Pure: no file access, no allocation, no globals
 * (the daemon reads the file and hands the bytes over; the fuzz harness
 * hands over anything).
 *
 * Grammar (strict):
 *   - lines end with LF (a CR before it is dropped); a NUL byte is an error;
 *   - blank lines and lines whose first non-blank character is '#' or ';'
 *     are comments; a '#' or ';' preceded by a blank starts a trailing
 *     comment on a key line;
 *   - "[section]" opens one of: loop, can, lcm, log, rt, comp, channel.0, channel.1,
 *     channel.2 (each at most once);
 *   - "key = value" inside a section; the key must be one of that
 *     section's (see etc/gyrod.ini), at most once per section; the value
 *     is the trimmed rest of the line and may not be empty.
 * Numbers are decimal (strtod syntax, finite); integers are decimal, CAN
 * identifiers also 0x-hex; booleans true/false, yes/no, on/off, 1/0.
 *
 * Usage:
 *   gyr_config_default(&c);                  built-in defaults (the paper's run)
 *   gyr_config_parse(&c, text, len, &err);   the file, over the defaults
 *   gyr_config_set(&c, "loop", "rate_hz", "500", 0, &err);  command-line overrides
 *   gyr_config_finish(&c, d, &err);          cross-checks and the designs
 * Every error carries the line it was found on (0: not from the file, i.e.
 * the defaults or the command line) and a reason.
 */
#ifndef GYR_CONFIG_H
#define GYR_CONFIG_H

#include <stdbool.h>
#include <stddef.h>

#include "gyr_design.h"
#include "gyr_loop.h"

#define GYR_CONFIG_IFACE_MAX 16u  /* IFNAMSIZ, with the NUL */
/* = GYR_LCM_BATCH_MAX (gyr_lcm.h asserts it) */
#define GYR_CONFIG_LCM_BATCH_MAX 32
#define GYR_CONFIG_URL_MAX   256u
#define GYR_CONFIG_PATH_MAX  256u  /* [log] dir, with the NUL */
#define GYR_CONFIG_LINE_MAX  1024u
#define GYR_CONFIG_REASON_MAX 256u
#define GYR_CONFIG_WARN_MAX  4u
#define GYR_CONFIG_HOLD_DEFAULT_S 0.020 /* hold_max_s unless given (at least stale_after_s) */

enum gyr_config_mode { GYR_CONFIG_MODE_TIMER, GYR_CONFIG_MODE_SYNC };

/* Every key, in file order within its section (the table in gyr_config.c
 * follows this order). */
enum gyr_config_key {
	/* [loop] */
	GYR_CK_RATE_HZ, GYR_CK_MODE, GYR_CK_I_LIMIT_A, GYR_CK_GAMMA_MAX_RAD,
	GYR_CK_STALE_AFTER_PERIODS, GYR_CK_STALE_AFTER_S, GYR_CK_HOLD_MAX_S, GYR_CK_SYNC_TIMEOUT_S,
	GYR_CK_INNOVATION_MAX_RAD, GYR_CK_STUCK_AFTER_S, GYR_CK_SUPERVISE, GYR_CK_STRIDE_GAIN,
	GYR_CK_RESTART_X3_TAU_S, GYR_CK_GAMMA_RATE_MAX_RAD_S, GYR_CK_EXCITE_A,
	GYR_CK_EXCITE_HOLD_S,
	/* [channel.N] */
	GYR_CK_J, GYR_CK_N, GYR_CK_M, GYR_CK_CHI, GYR_CK_OBSERVER_FORM, GYR_CK_T,
	GYR_CK_CONTROL_FORM, GYR_CK_W0, GYR_CK_H_NOM, GYR_CK_K_D,
	/* [can] */
	GYR_CK_INTERFACE, GYR_CK_FD, GYR_CK_ID_SYNC, GYR_CK_ID_SENSOR0, GYR_CK_ID_SENSOR1,
	GYR_CK_ID_SENSOR2, GYR_CK_ID_SENSOR_FD, GYR_CK_ID_COMMAND, GYR_CK_ID_CORRECTION,
	GYR_CK_ID_COMMAND_FD, GYR_CK_ID_RATE, GYR_CK_ID_ACCEL,
	GYR_CK_ID_STATUS, GYR_CK_BITRATE, GYR_CK_DATA_BITRATE, GYR_CK_TX_CORRECTION_HZ,
	GYR_CK_TX_RATE_HZ, GYR_CK_TX_ACCEL_HZ, GYR_CK_TX_STATUS_HZ,
	/* [lcm] */
	GYR_CK_LCM_URL, GYR_CK_LCM_DECIMATE, GYR_CK_LCM_SPLIT, GYR_CK_LCM_SLOTS, GYR_CK_LCM_BATCH,
	/* [log] */
	GYR_CK_LOG_DIR, GYR_CK_LOG_MAX_SIZE_MB, GYR_CK_LOG_MAX_AGE_S, GYR_CK_LOG_KEEP,
	/* [rt] */
	GYR_CK_RT_PRIORITY, GYR_CK_RT_CPU, GYR_CK_RT_MLOCK,
	/* [comp] */
	GYR_CK_COMP_MODE, GYR_CK_COMP_FRICTION, GYR_CK_COMP_TRACK_TAU_S, GYR_CK_COMP_ACCEL,
	GYR_CK_COMP_FUSE_ORDER, GYR_CK_COMP_FUSE_TAU_S, GYR_CK_COMP_FUSE_X3,
	GYR_CK_COMP_FUSE_LEAD, GYR_CK_COMP_GATE_NOISE_RAD_S, GYR_CK_COMP_GATE_FACTOR,
	GYR_CK_COMP_GATE_TAU_S, GYR_CK_COMP_GATE_BAND_HZ,
	GYR_CK_COUNT
};

enum gyr_config_section {
	GYR_CS_LOOP, GYR_CS_CAN, GYR_CS_LCM, GYR_CS_RT, GYR_CS_COMP, GYR_CS_CHANNEL0,
	GYR_CS_CHANNEL1, GYR_CS_CHANNEL2, GYR_CS_LOG, GYR_CS_COUNT
};

/* [rt] cpu = auto (gyr_sched_pick_cpu resolves it at start) */
#define GYR_CONFIG_CPU_AUTO (-2)

struct gyr_config {
	struct gyr_loop_config loop;  /* design, limits, timeouts, ids, fd */
	enum gyr_config_mode mode;
	double sync_timeout_s;        /* sync mode: give up after this long without SYNC */
	char iface[GYR_CONFIG_IFACE_MAX];
	double can_bitrate;           /* the bus's (arbitration) bit rate, bit/s */
	double can_data_bitrate;      /* CAN FD's data-phase bit rate, bit/s */
	char lcm_url[GYR_CONFIG_URL_MAX]; /* "" = do not publish ("none" in the file) */
	unsigned lcm_decimate;        /* GYROD_CYCLE every N cycles, >= 1 */
	unsigned lcm_split;           /* per-type channels every N cycles, 0 = never */
	unsigned lcm_slots;           /* ring slots, a power of two */
	unsigned lcm_batch;           /* GYROD_CYCLE cycles per message, 1..GYR_CONFIG_LCM_BATCH_MAX */
	/* [log]: gyrod's own LCM event log (docs/lcm.md, "gyrod's own log") */
	char log_dir[GYR_CONFIG_PATH_MAX]; /* "" = off ("none"); "auto" = $STATE_DIRECTORY if set, else off */
	double log_max_size_mb;       /* a new file after this many MB (1e6 bytes) */
	double log_max_age_s;         /* a new file after this long */
	unsigned log_keep;            /* gyrod's own files kept in dir, the current one included */
	int rt_priority;              /* SCHED_FIFO priority, 0 = normal scheduling */
	int rt_cpu;                   /* CPU to pin the loop to, -1 = none,
					 GYR_CONFIG_CPU_AUTO = the last one gyrod
					 may use when it may use two or more */
	bool rt_mlock;
	double stale_after_periods;   /* stale_after_s = this / rate_hz unless given */
	/* Where each value came from: its line in the file, 0 = default or
	 * command line.  Index [key][channel] (channel 0 for the other keys). */
	unsigned line[GYR_CK_COUNT][GYR_LOOP_CHANNELS];
	unsigned section_line[GYR_CS_COUNT];
	bool explicit_value[GYR_CK_COUNT]; /* set by the file or the command line */
	/* Which override (gyr_config_set with line 0, counted from 1 in the
	 * order of the calls) set each key last; 0: the file or the default. */
	unsigned set_by[GYR_CK_COUNT];
	unsigned n_sets;              /* overrides applied so far */
};

struct gyr_config_error {
	unsigned line;                     /* 0: not a line of the file */
	unsigned set;                      /* the override (set_by's number) the error
	                                      is about; 0: none (see line) */
	char reason[GYR_CONFIG_REASON_MAX];
};

/* What gyr_config_finish accepted but finds suspicious: a key that
 * contradicts the rate (a stale_after_s under one period, a hold_max_s
 * under two).  line as in an error. */
struct gyr_config_warnings {
	unsigned n;
	struct gyr_config_error w[GYR_CONFIG_WARN_MAX];
};

/* Built-in defaults: the paper's run on all three channels, 1 kHz timer
 * mode, 1 A, gamma_max 0.5 rad, stale after 1.5 periods, hold 20 ms (at
 * least the stale time), default CAN ids on vcan0 without FD, LCM on its
 * default URL. */
void gyr_config_default(struct gyr_config *c);

/* Parse len bytes of INI text over *c (which holds defaults or an earlier
 * layer).  0, or -1 with err filled (the first error stops the parse; *c
 * may then be partly updated).  text need not be NUL-terminated. */
int gyr_config_parse(struct gyr_config *c, const char *text, size_t len,
		     struct gyr_config_error *err);

/* Set one key as a file line would (line > 0) or as an override (line 0:
 * never a duplicate; numbered in set_by, and an error gyr_config_finish
 * finds in it carries that number in err.set).  section is "loop",
 * "channel.1", ...; a channel key with section "channel" sets all three
 * channels.  Blanks around section, key and value are ignored (as in the
 * file).  0 or -1 with err. */
int gyr_config_set(struct gyr_config *c, const char *section, const char *key,
		   const char *value, unsigned line, struct gyr_config_error *err);

/* Split "SECTION.KEY=VALUE" (--set) at the '=' and at the last '.' before
 * it, each part without the blanks around it, into the three buffers.  0,
 * or -1 with the reason in err (line 0) when a part is missing or does not
 * fit. */
int gyr_config_split_assignment(const char *s, char *section, size_t section_len, char *key,
				size_t key_len, char *value, size_t value_len,
				struct gyr_config_error *err);

/* Derive what was left implicit or "auto" (stale_after_s =
 * stale_after_periods / rate_hz unless stale_after_s is a number,
 * hold_max_s = 20 ms but at least that), check what spans keys (hold >=
 * stale, distinct CAN ids, the worst-case bus load at most
 * GYR_LOOP_BUS_MAX of the bit rate: gyr_config_bus_load) and design every
 * channel at the rate (gyr_loop_prepare's rules: a design unstable,
 * without margin, or too slow for the period is refused).  The error's
 * line is the offending key's, or the channel's section header.  d (may
 * be NULL) receives the discrete designs; warn (may be NULL) what is
 * accepted but contradicts the rate.  0 or -1. */
int gyr_config_finish(struct gyr_config *c, struct gyr_discrete d[GYR_LOOP_CHANNELS],
		      struct gyr_config_error *err);
int gyr_config_finish_warn(struct gyr_config *c, struct gyr_discrete d[GYR_LOOP_CHANNELS],
			   struct gyr_config_error *err, struct gyr_config_warnings *warn);

/* The configured traffic's worst-case bus load (gyr_loop_bus_load at the
 * configured bit rates and mode).  0 or GYR_EINVAL. */
int gyr_config_bus_load(const struct gyr_config *c, struct gyr_loop_bus *b);

/* Name of a key ("rate_hz") and of its section ("loop", "channel"). */
const char *gyr_config_key_name(enum gyr_config_key k);
const char *gyr_config_key_section(enum gyr_config_key k);

/* What a reload may not change (the socket, the schedule, the publisher
 * and the real-time setup are acquired once; each key's flag in the key
 * table says which): the first such key whose value differs between the
 * running configuration a and the new one b, in enum order, or
 * GYR_CK_COUNT when a reload may apply b.  Name it with
 * gyr_config_key_section / gyr_config_key_name. */
enum gyr_config_key gyr_config_restart_key(const struct gyr_config *a, const struct gyr_config *b);

/* Whether key k needs a restart to change (false for a bad k). */
bool gyr_config_key_restart(enum gyr_config_key k);

#endif
