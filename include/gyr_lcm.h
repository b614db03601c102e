/*
 * gyr_lcm.h - LCM publisher of gyrod (adapter, docs/lcm.md).
 *
 * The real-time thread must not call lcm_publish() (it takes a mutex and
 * may block in sendmsg) nor the generated gyrod_*_t_publish() (which also
 * mallocs).  Instead it encodes each message with the generated
 * gyrod_*_t_encode() into a stack buffer and pushes the bytes into a
 * lock-free SPSC ring (gyr_ring.h); a normal-priority thread started here
 * pops them and calls lcm_publish().  The push side never blocks, never
 * allocates and never makes a system call; a full ring drops the message and
 * counts it per channel.
 *
 * GYROD_CYCLE: the real-time side pushes one gyrod_cycle_t per published
 * cycle; the drainer gathers `batch` consecutive ones into one
 * gyrod_cycle_batch_t (published when full, when the oldest has waited
 * GYR_LCM_BATCH_AGE_NS, and at stop).  Its counters count cycles.
 *
 * Threads: gyr_lcm_pub_start/stop from a control thread; the gyr_lcm_pub_*
 * push functions from ONE producer thread (the real-time loop) between
 * start and stop; gyr_lcm_pub_stats/fill_health/summary from any thread.
 */
#ifndef GYR_LCM_H
#define GYR_LCM_H

#include <pthread.h>
#include <stdatomic.h>
#include <stdbool.h>
#include <stdint.h>
#include <stdio.h>

#include <lcm/lcm.h>

#include "gyr_flightlog.h"
#include "gyr_ring.h"
#include "lcmtypes/gyrod_command_t.h"
#include "lcmtypes/gyrod_cycle_batch_t.h"
#include "lcmtypes/gyrod_cycle_t.h"
#include "lcmtypes/gyrod_health_t.h"
#include "lcmtypes/gyrod_observer_t.h"
#include "lcmtypes/gyrod_rate_t.h"
#include "lcmtypes/gyrod_raw_t.h"
#include "lcmtypes/gyrod_timing_t.h"
#include "lcmtypes/gyrod_truth_t.h"

/* Default provider: UDP multicast, ttl=0 = this host only.  ttl=1 reaches
 * hosts on the local network (a ground station); see docs/lcm.md. */
#define GYR_LCM_URL_DEFAULT "udpm://239.255.76.67:7667?ttl=0"

/* Channel names. */
#define GYR_LCM_CH_RAW      "GYROD_RAW"
#define GYR_LCM_CH_OBSERVER "GYROD_OBSERVER"
#define GYR_LCM_CH_COMMAND  "GYROD_COMMAND"
#define GYR_LCM_CH_RATE     "GYROD_RATE"
#define GYR_LCM_CH_TIMING   "GYROD_TIMING"
#define GYR_LCM_CH_HEALTH   "GYROD_HEALTH"
#define GYR_LCM_CH_TRUTH    "GYROSIM_TRUTH"
#define GYR_LCM_CH_CYCLE    "GYROD_CYCLE"
#define GYR_LCM_CH_CONFIG   "GYROD_CONFIG" /* config_t: not through the ring (gyr_lcm_pub_config); = GYR_CONFIGMSG_CHANNEL */

/* Channel index: ring channel id and index of the health_t lcm_* arrays. */
enum gyr_lcm_chan {
	GYR_LCM_RAW = 0,     /* gyrod_raw_t */
	GYR_LCM_OBSERVER,    /* gyrod_observer_t */
	GYR_LCM_COMMAND,     /* gyrod_command_t */
	GYR_LCM_RATE,        /* gyrod_rate_t */
	GYR_LCM_TIMING,      /* gyrod_timing_t */
	GYR_LCM_HEALTH,      /* gyrod_health_t */
	GYR_LCM_TRUTH,       /* gyrod_truth_t (gyrosim) */
	GYR_LCM_CYCLE,       /* gyrod_cycle_t pushed, gyrod_cycle_batch_t published */
	GYR_LCM_NCHAN
};

#define GYR_LCM_SLOT_BYTES     1024u    /* largest encoded message (cycle_t: ~530 B) */
#define GYR_LCM_SLOTS_DEFAULT  2048u    /* ~0.3 s of 6 messages per 1 ms tick */
/* The drainer's nap when the ring is empty.  2 ms: telemetry waits at most
 * that long, and the drainer wakes 500 times a second instead of once per
 * message (context switches are what cost, on a small CPU or in an emulator). */
#define GYR_LCM_DRAIN_SLEEP_NS 2000000L
/* GYROD_CYCLE batches: cycles per batch by default and at most (the most
 * is 15796 bytes encoded, one datagram), and the longest a cycle waits in a partial
 * batch before it is published anyway. */
#define GYR_LCM_BATCH_DEFAULT  10u
#define GYR_LCM_BATCH_MAX      32u
#define GYR_LCM_BATCH_AGE_NS   50000000L

/* Encoder and encoded-size functions of one message type, with the
 * signatures of the generated ones but taking the message as const void *
 * (gyr_lcm.c wraps each generated gyrod_*_t pair; calling the generated
 * functions through a cast pointer would be undefined behaviour). */
typedef int (*gyr_lcm_encode_fn)(void *buf, int offset, int maxlen, const void *msg);
typedef int (*gyr_lcm_size_fn)(const void *msg);

struct gyr_lcm_stats {
	uint64_t pushed;         /* queued in the ring */
	uint64_t published;      /* handed to lcm_publish, which returned 0 */
	uint64_t dropped;        /* ring full: dropped by the real-time side */
	uint64_t rejected;       /* not queued: encode failed / larger than a slot */
	uint64_t publish_errors; /* lcm_publish failed (the message is lost) */
	uint64_t batches;        /* GYROD_CYCLE: batches published (else 0) */
};

/* Treat as opaque. */
struct gyr_lcm_pub {
	struct gyr_ring ring;
	lcm_t *lcm;
	void *storage;
	unsigned slots;
	pthread_t thread;
	bool started;
	atomic_bool stop;
	atomic_uint_least64_t rejected[GYR_LCM_NCHAN];       /* producer */
	atomic_uint_least64_t published[GYR_LCM_NCHAN];      /* drainer */
	atomic_uint_least64_t publish_errors[GYR_LCM_NCHAN]; /* drainer */
	atomic_uint_least64_t batches;                       /* drainer */
	/* GYROD_CYCLE batch being gathered (drainer only) */
	unsigned batch;             /* cycles per batch */
	unsigned batch_n;           /* cycles gathered */
	int64_t batch_t0_ns;        /* CLOCK_MONOTONIC when the first was gathered */
	gyrod_cycle_t *batch_cycles; /* [batch] */
	unsigned char *batch_buf;   /* encoded batch */
	int batch_buf_len;
	/* gyrod's own log, written by the drainer (gyr_flightlog.h) */
	struct gyr_flightlog flog;
	bool flog_on;
	/* GYROD_CONFIG handed over by a control thread: the drainer publishes
	 * it, and logs it first in every file (config_lock guards config_*) */
	pthread_mutex_t config_lock;
	unsigned char *config_msg;  /* encoded, malloc'd; NULL: nothing new */
	size_t config_len;
	atomic_uint_least64_t configs; /* drainer: GYROD_CONFIG messages published */
};

/* Create the lcm_t for url (NULL: GYR_LCM_URL_DEFAULT), allocate and
 * pre-fault the ring storage for `slots` slots (0: GYR_LCM_SLOTS_DEFAULT;
 * else a power of two >= 2) of GYR_LCM_SLOT_BYTES and the GYROD_CYCLE batch
 * of `batch` cycles (0: GYR_LCM_BATCH_DEFAULT; 1..GYR_LCM_BATCH_MAX; 1
 * publishes every cycle as it comes), check every message type
 * fits a slot, and start the drainer thread (SCHED_OTHER, explicitly, even
 * if the caller runs SCHED_FIFO; all signals blocked; it inherits the
 * caller's CPU affinity, so start it before pinning the real-time thread).
 * Nothing is allocated after this.  0, or -EINVAL (bad argument), -ENOMEM,
 * -EMSGSIZE (a type is larger than a slot), -EIO (lcm_create failed), or
 * -errno of pthread_create; on error nothing is left allocated. */
int gyr_lcm_pub_start(struct gyr_lcm_pub *pub, const char *url, unsigned slots,
		      unsigned batch);

/* gyr_lcm_pub_start, and the drainer writes every message it publishes
 * into gyrod's own log too (log NULL or log->dir "": no log).  -EINVAL
 * also for a bad log configuration. */
int gyr_lcm_pub_start_log(struct gyr_lcm_pub *pub, const char *url, unsigned slots,
			  unsigned batch, const struct gyr_flightlog_config *log);

/* From a control thread (never the cycle): hand an encoded GYROD_CONFIG
 * message (copied) to the drainer, which publishes it and makes it the
 * first message of every log file (and writes it into the open one).  A
 * message not yet taken is replaced.  0, -EINVAL, -ENOMEM. */
int gyr_lcm_pub_config(struct gyr_lcm_pub *pub, const void *msg, size_t len);

/* The log's counters (all zero when there is no log). */
void gyr_lcm_pub_log_stats(const struct gyr_lcm_pub *pub, struct gyr_flightlog_stats *out);

/* Stop: the drainer publishes what is still in the ring, exits and is
 * joined; the lcm_t is destroyed and the storage freed.  The producer must
 * have stopped pushing.  Counters stay readable.  0, or -EINVAL (not
 * started). */
int gyr_lcm_pub_stop(struct gyr_lcm_pub *pub);

/* Real-time side, generic: encode msg with enc into a stack buffer (after
 * checking size(msg) <= GYR_LCM_SLOT_BYTES if size is not NULL) and queue
 * it on channel chan.  Never blocks, no allocation, no system call.
 *   0          queued
 *   -ENOSPC    ring full: dropped (stats.dropped)
 *   -EMSGSIZE  too large or encode failed (stats.rejected)
 *   -EINVAL    pub not started, chan >= GYR_LCM_NCHAN, msg or enc NULL
 *              (counted in stats.rejected when chan is valid) */
int gyr_lcm_pub_push(struct gyr_lcm_pub *pub, unsigned chan, const void *msg,
		     gyr_lcm_encode_fn enc, gyr_lcm_size_fn size);

/* Real-time side, one per type (gyr_lcm_pub_push on the type's channel). */
int gyr_lcm_pub_raw(struct gyr_lcm_pub *pub, const gyrod_raw_t *msg);
int gyr_lcm_pub_observer(struct gyr_lcm_pub *pub, const gyrod_observer_t *msg);
int gyr_lcm_pub_command(struct gyr_lcm_pub *pub, const gyrod_command_t *msg);
int gyr_lcm_pub_rate(struct gyr_lcm_pub *pub, const gyrod_rate_t *msg);
int gyr_lcm_pub_timing(struct gyr_lcm_pub *pub, const gyrod_timing_t *msg);
int gyr_lcm_pub_health(struct gyr_lcm_pub *pub, const gyrod_health_t *msg);
int gyr_lcm_pub_truth(struct gyr_lcm_pub *pub, const gyrod_truth_t *msg);
int gyr_lcm_pub_cycle(struct gyr_lcm_pub *pub, const gyrod_cycle_t *msg);

/* Counters of channel chan (all zero for chan out of range or pub NULL). */
void gyr_lcm_pub_stats(const struct gyr_lcm_pub *pub, unsigned chan, struct gyr_lcm_stats *out);

/* Fill h->lcm_published, lcm_dropped and lcm_errors (= rejected +
 * publish_errors) for every channel, and the log_* fields; the other
 * fields are untouched. */
void gyr_lcm_pub_fill_health(const struct gyr_lcm_pub *pub, gyrod_health_t *h);

/* Print a per-channel table of the counters and the ring's high water mark
 * (e.g. at exit, after gyr_lcm_pub_stop). */
void gyr_lcm_pub_summary(const struct gyr_lcm_pub *pub, FILE *f);

/* The lcm_t (e.g. to subscribe in-process on memq://), NULL if not started.
 * Do not publish on it from the real-time thread. */
lcm_t *gyr_lcm_pub_lcm(struct gyr_lcm_pub *pub);

/* Channel name of chan (GYR_LCM_CH_*), or NULL. */
const char *gyr_lcm_channel_name(unsigned chan);

/* Encode msg, of chan's type (GYR_LCM_RAW, ...), into buf: the encoded
 * length, or -1 when chan is unknown or the message does not fit in maxlen.
 * No allocation. */
int gyr_lcm_encode(unsigned chan, const void *msg, void *buf, int maxlen);

/* CLOCK_REALTIME in microseconds (the utime of every message; vDSO, no
 * system call on the usual clock sources). */
int64_t gyr_lcm_utime_now(void);

#endif
