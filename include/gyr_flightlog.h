/*
 * gyr_flightlog.h - gyrod's own LCM event log (adapter, docs/lcm.md,
 * "gyrod's own log").
 *
 * Written by the LCM publisher's thread (gyr_lcm.c), never by the cycle:
 * every message the publisher hands to lcm_publish is also written, in
 * liblcm's event-log format (lcm_eventlog_write_event), into a file of
 * `dir`.  lcm-logplayer, lcm-spy, gyroctl log2csv and gyrod --replay read
 * it as they read lcm-logger's.
 *
 * Files: dir/gyrod-NNNNNN.lcm, NNNNNN one more than the highest number of a
 * gyrod-*.lcm file already in dir (so a restart continues the series and
 * the order does not depend on the clock, which a flight computer without a
 * real-time clock may not have), created with O_EXCL: an existing file is
 * never written over (on EEXIST the next number is tried).  A new file is
 * started when the current one holds max_bytes or is max_age_ns old; then
 * the oldest of gyrod's own files beyond `keep` (the current one included)
 * are deleted: regular files named exactly gyrod-NNNNNN.lcm, nothing else.
 *
 * The header message (GYROD_CONFIG) is written first in each file, and
 * again whenever it changes (gyr_flightlog_set_header).
 *
 * Durability (docs/lcm.md): events are buffered by stdio (a 64 KiB buffer,
 * written by stdio when full) and fflush()ed once the oldest unflushed one
 * is flush_ns old (gyrod: 100 ms, so about ten write calls a second, not
 * one per drained batch); fdatasync() when a file is closed (rotation,
 * stop).  No O_DIRECT: it needs block-aligned buffers and sizes, bypasses
 * the page cache the kernel would use to absorb a slow card, and buys
 * nothing for a file that is appended and fdatasync()ed at its end.
 *
 * Failures (a missing or read-only dir, ENOSPC, EFBIG, EIO): counted; the
 * file is closed (what was written stays readable up to the failed
 * batch's first event, which may be cut); no file is open until the next
 * attempt, after a backoff of retry_min_ns doubling to retry_max_ns (reset
 * by the first flush that reaches a file: on a full disk the open succeeds
 * and the write fails); the messages meanwhile are counted as dropped.  A
 * file an attempt created but could not write a byte into is removed.
 * Logging resumes in a new file when an attempt succeeds.
 *
 * Threads: everything from ONE thread (the publisher's), except
 * gyr_flightlog_stats, from any thread.
 */
#ifndef GYR_FLIGHTLOG_H
#define GYR_FLIGHTLOG_H

#include <stdatomic.h>
#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include <lcm/eventlog.h>

#define GYR_FLIGHTLOG_PATH_MAX 512u
#define GYR_FLIGHTLOG_RETRY_MIN_NS 250000000LL   /* 0.25 s */
#define GYR_FLIGHTLOG_RETRY_MAX_NS 8000000000LL  /* 8 s */
/* gyrod's flush interval (gyr_flightlog_config_from): the oldest event
 * waits at most this long in the stdio buffer */
#define GYR_FLIGHTLOG_FLUSH_NS 100000000LL       /* 100 ms */

struct gyr_flightlog_config {
	char dir[GYR_FLIGHTLOG_PATH_MAX]; /* "" = off */
	uint64_t max_bytes;               /* a new file past this size (>= 1) */
	int64_t max_age_ns;               /* a new file when this old (>= 1) */
	unsigned keep;                    /* gyrod's own files kept, >= 1 */
	int64_t retry_min_ns, retry_max_ns; /* 0: the defaults above */
	int64_t flush_ns;                 /* fflush once the oldest unflushed event is
					     this old; 0: at every gyr_flightlog_flush */
};

enum gyr_flightlog_state {
	GYR_FLIGHTLOG_OFF = 0,     /* no dir configured */
	GYR_FLIGHTLOG_WRITING = 1, /* a file is open */
	GYR_FLIGHTLOG_FAILING = 2, /* the last open or write failed: retrying */
};

struct gyr_flightlog_stats {
	uint64_t events;        /* events written and flushed */
	uint64_t bytes;         /* their bytes in the files (event framing included) */
	uint64_t dropped;       /* messages not logged: no file open, or lost in a failed write */
	uint64_t write_errors;  /* writes / flushes that failed */
	uint64_t open_failures; /* files that could not be created */
	uint64_t files;         /* files created */
	uint64_t deleted;       /* old files deleted (keep) */
	int state;              /* enum gyr_flightlog_state */
	int last_errno;         /* of the last failure, 0 if none */
};

/* Treat as opaque. */
struct gyr_flightlog {
	struct gyr_flightlog_config cfg;
	lcm_eventlog_t *log;
	char *iobuf;               /* the stdio buffer of the open file */
	char path[GYR_FLIGHTLOG_PATH_MAX + 32];
	unsigned next_index;       /* 0: not scanned yet */
	uint64_t file_bytes;       /* in the open file, flushed or not */
	int64_t opened_ns;
	int64_t retry_at_ns, backoff_ns;
	uint64_t pending_events, pending_bytes; /* written since the last good flush */
	int64_t first_pending_ns;  /* when the oldest of them was written */
	char header_channel[64];
	unsigned char *header;     /* written first in each file */
	size_t header_len;
	bool header_pending;       /* a new header to write into the open file */
	atomic_uint_least64_t events, bytes, dropped, write_errors, open_failures, files, deleted;
	atomic_int state, last_errno;
};

/* The configuration from [log]'s keys: dir "" = off; "auto" = state_dir
 * (gyrod passes $STATE_DIRECTORY, which systemd's StateDirectory= sets; its
 * first entry when it lists several) when set and not empty, else off.
 * 0, or -EINVAL (a limit out of range, a dir too long). */
int gyr_flightlog_config_from(struct gyr_flightlog_config *out, const char *dir, double max_mb,
			      double max_age_s, unsigned keep, const char *state_dir);

/* Take the configuration (no I/O: the first file is created by the first
 * write).  0, or -EINVAL (bad limits, a dir too long). */
int gyr_flightlog_init(struct gyr_flightlog *fl, const struct gyr_flightlog_config *cfg);

/* The message written first in every file (copied), and written now into
 * the open file.  0, -EINVAL, -ENOMEM. */
int gyr_flightlog_set_header(struct gyr_flightlog *fl, const char *channel, const void *data,
			     size_t len);

/* Log one message (utime: the event's timestamp, us).  Opens a file when
 * none is open and the retry is due (now_ns: CLOCK_MONOTONIC); counts it
 * dropped when no file is open. */
void gyr_flightlog_write(struct gyr_flightlog *fl, const char *channel, const void *data,
			 size_t len, int64_t utime, int64_t now_ns);

/* End of a batch: fflush; on failure close the file and back off; start a
 * new file when the size or age limit is reached. */
void gyr_flightlog_flush(struct gyr_flightlog *fl, int64_t now_ns);

/* Flush, fdatasync and close the open file, free the header. */
void gyr_flightlog_close(struct gyr_flightlog *fl);

void gyr_flightlog_stats(const struct gyr_flightlog *fl, struct gyr_flightlog_stats *out);

/* The path of the open file ("" if none); publisher thread only. */
const char *gyr_flightlog_path(const struct gyr_flightlog *fl);

/* "writing", "failing", "off". */
const char *gyr_flightlog_state_name(int state);

#endif
