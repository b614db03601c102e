/*
 * gyr_lcm.c - LCM publisher: real-time side encodes into the SPSC ring, a
 * normal-priority drainer thread publishes (see gyr_lcm.h, docs/lcm.md).
 */
#include "gyr_lcm.h"

#include <errno.h>
#include <inttypes.h>
#include <sched.h>
#include <signal.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

_Static_assert(GYR_LCM_NCHAN <= GYR_RING_MAX_CHAN, "LCM channels must fit ring ids");
_Static_assert(GYR_LCM_NCHAN == GYROD_HEALTH_T_LCM_CHANNELS,
	       "health_t.lcm LCM_CHANNELS must equal GYR_LCM_NCHAN");
_Static_assert(sizeof(((gyrod_health_t *)0)->lcm_dropped) ==
		       GYR_LCM_NCHAN * sizeof(int64_t),
	       "health_t.lcm lcm_* arrays must have GYR_LCM_NCHAN entries");

/* ---- per-type encoder adapters (const void * -> the generated type) ---- */

#define GYR_LCM_ADAPT(T)                                                   \
	static int enc_##T(void *buf, int offset, int maxlen, const void *msg) \
	{                                                                      \
		return T##_encode(buf, offset, maxlen, (const T *)msg);        \
	}                                                                      \
	static int size_##T(const void *msg)                                   \
	{                                                                      \
		return T##_encoded_size((const T *)msg);                       \
	}

GYR_LCM_ADAPT(gyrod_raw_t)
GYR_LCM_ADAPT(gyrod_observer_t)
GYR_LCM_ADAPT(gyrod_command_t)
GYR_LCM_ADAPT(gyrod_rate_t)
GYR_LCM_ADAPT(gyrod_timing_t)
GYR_LCM_ADAPT(gyrod_health_t)
GYR_LCM_ADAPT(gyrod_truth_t)
GYR_LCM_ADAPT(gyrod_cycle_t)

struct chan_desc {
	const char *name;
	gyr_lcm_encode_fn enc;
	gyr_lcm_size_fn size;
};

static const struct chan_desc chans[GYR_LCM_NCHAN] = {
	[GYR_LCM_RAW]      = { GYR_LCM_CH_RAW,      enc_gyrod_raw_t,      size_gyrod_raw_t },
	[GYR_LCM_OBSERVER] = { GYR_LCM_CH_OBSERVER, enc_gyrod_observer_t, size_gyrod_observer_t },
	[GYR_LCM_COMMAND]  = { GYR_LCM_CH_COMMAND,  enc_gyrod_command_t,  size_gyrod_command_t },
	[GYR_LCM_RATE]     = { GYR_LCM_CH_RATE,     enc_gyrod_rate_t,     size_gyrod_rate_t },
	[GYR_LCM_TIMING]   = { GYR_LCM_CH_TIMING,   enc_gyrod_timing_t,   size_gyrod_timing_t },
	[GYR_LCM_HEALTH]   = { GYR_LCM_CH_HEALTH,   enc_gyrod_health_t,   size_gyrod_health_t },
	[GYR_LCM_TRUTH]    = { GYR_LCM_CH_TRUTH,    enc_gyrod_truth_t,    size_gyrod_truth_t },
	[GYR_LCM_CYCLE]    = { GYR_LCM_CH_CYCLE,    enc_gyrod_cycle_t,    size_gyrod_cycle_t },
};

const char *gyr_lcm_channel_name(unsigned chan)
{
	return chan < GYR_LCM_NCHAN ? chans[chan].name : NULL;
}

int gyr_lcm_encode(unsigned chan, const void *msg, void *buf, int maxlen)
{
	int size;

	if (chan >= GYR_LCM_NCHAN)
		return -1;
	size = chans[chan].size(msg);
	if (size < 0 || size > maxlen || chans[chan].enc(buf, 0, maxlen, msg) != size)
		return -1;
	return size;
}

int64_t gyr_lcm_utime_now(void)
{
	struct timespec ts;
	clock_gettime(CLOCK_REALTIME, &ts);
	return (int64_t)ts.tv_sec * 1000000 + (int64_t)(ts.tv_nsec / 1000);
}

/* Single-writer counter (see gyr_ring.c). */
static void count_one(atomic_uint_least64_t *c)
{
	uint_least64_t v = atomic_load_explicit(c, memory_order_relaxed);
	atomic_store_explicit(c, v + 1u, memory_order_relaxed);
}

static void count_add(atomic_uint_least64_t *c, unsigned n)
{
	uint_least64_t v = atomic_load_explicit(c, memory_order_relaxed);
	atomic_store_explicit(c, v + n, memory_order_relaxed);
}

static uint64_t counter(const atomic_uint_least64_t *c)
{
	return (uint64_t)atomic_load_explicit(c, memory_order_relaxed);
}

/* ---- real-time side ---- */

int gyr_lcm_pub_push(struct gyr_lcm_pub *pub, unsigned chan, const void *msg,
		     gyr_lcm_encode_fn enc, gyr_lcm_size_fn size)
{
	unsigned char buf[GYR_LCM_SLOT_BYTES];

	if (!pub || chan >= GYR_LCM_NCHAN)
		return -EINVAL;
	if (!pub->started || !msg || !enc) {
		count_one(&pub->rejected[chan]);
		return -EINVAL;
	}
	if (size) {
		int need = size(msg);
		if (need < 0 || need > (int)sizeof(buf)) {
			count_one(&pub->rejected[chan]);
			return -EMSGSIZE;
		}
	}
	int n = enc(buf, 0, (int)sizeof(buf), msg);
	if (n < 0) {
		count_one(&pub->rejected[chan]);
		return -EMSGSIZE;
	}
	/* -ENOSPC is counted by the ring (gyr_ring_drops) */
	return gyr_ring_push(&pub->ring, chan, buf, (size_t)n);
}

int gyr_lcm_pub_raw(struct gyr_lcm_pub *pub, const gyrod_raw_t *msg)
{
	return gyr_lcm_pub_push(pub, GYR_LCM_RAW, msg, enc_gyrod_raw_t, size_gyrod_raw_t);
}

int gyr_lcm_pub_observer(struct gyr_lcm_pub *pub, const gyrod_observer_t *msg)
{
	return gyr_lcm_pub_push(pub, GYR_LCM_OBSERVER, msg, enc_gyrod_observer_t,
				size_gyrod_observer_t);
}

int gyr_lcm_pub_command(struct gyr_lcm_pub *pub, const gyrod_command_t *msg)
{
	return gyr_lcm_pub_push(pub, GYR_LCM_COMMAND, msg, enc_gyrod_command_t,
				size_gyrod_command_t);
}

int gyr_lcm_pub_rate(struct gyr_lcm_pub *pub, const gyrod_rate_t *msg)
{
	return gyr_lcm_pub_push(pub, GYR_LCM_RATE, msg, enc_gyrod_rate_t, size_gyrod_rate_t);
}

int gyr_lcm_pub_timing(struct gyr_lcm_pub *pub, const gyrod_timing_t *msg)
{
	return gyr_lcm_pub_push(pub, GYR_LCM_TIMING, msg, enc_gyrod_timing_t,
				size_gyrod_timing_t);
}

int gyr_lcm_pub_health(struct gyr_lcm_pub *pub, const gyrod_health_t *msg)
{
	return gyr_lcm_pub_push(pub, GYR_LCM_HEALTH, msg, enc_gyrod_health_t,
				size_gyrod_health_t);
}

int gyr_lcm_pub_truth(struct gyr_lcm_pub *pub, const gyrod_truth_t *msg)
{
	return gyr_lcm_pub_push(pub, GYR_LCM_TRUTH, msg, enc_gyrod_truth_t, size_gyrod_truth_t);
}

int gyr_lcm_pub_cycle(struct gyr_lcm_pub *pub, const gyrod_cycle_t *msg)
{
	return gyr_lcm_pub_push(pub, GYR_LCM_CYCLE, msg, enc_gyrod_cycle_t, size_gyrod_cycle_t);
}

/* ---- drainer thread ---- */

static int64_t mono_ns(void)
{
	struct timespec ts;
	clock_gettime(CLOCK_MONOTONIC, &ts);
	return (int64_t)ts.tv_sec * 1000000000 + ts.tv_nsec;
}

/* Into gyrod's own log too, whether the network took it or not. */
static void log_one(struct gyr_lcm_pub *pub, const char *channel, const void *buf, size_t len)
{
	if (pub->flog_on)
		gyr_flightlog_write(&pub->flog, channel, buf, len, gyr_lcm_utime_now(), mono_ns());
}

static void publish_one(struct gyr_lcm_pub *pub, unsigned chan, const void *buf, size_t len)
{
	if (chan >= GYR_LCM_NCHAN)
		return; /* cannot happen: push checks chan */
	if (lcm_publish(pub->lcm, chans[chan].name, buf, (unsigned)len) == 0)
		count_one(&pub->published[chan]);
	else
		count_one(&pub->publish_errors[chan]);
	log_one(pub, chans[chan].name, buf, len);
}

/* Publish the gathered cycles as one gyrod_cycle_batch_t. */
static void flush_batch(struct gyr_lcm_pub *pub)
{
	gyrod_cycle_batch_t b;
	unsigned n = pub->batch_n;

	if (n == 0)
		return;
	b.utime = gyr_lcm_utime_now();
	b.n = (int32_t)n;
	b.cycle = pub->batch_cycles;
	pub->batch_n = 0;
	int len = gyrod_cycle_batch_t_encode(pub->batch_buf, 0, pub->batch_buf_len, &b);
	if (len >= 0 && lcm_publish(pub->lcm, GYR_LCM_CH_CYCLE, pub->batch_buf, (unsigned)len) == 0) {
		count_add(&pub->published[GYR_LCM_CYCLE], n);
		count_one(&pub->batches);
	} else {
		count_add(&pub->publish_errors[GYR_LCM_CYCLE], n);
	}
	if (len >= 0)
		log_one(pub, GYR_LCM_CH_CYCLE, pub->batch_buf, (size_t)len);
}

/* A GYROD_CONFIG handed over by gyr_lcm_pub_config: publish it, and make
 * it the log's header.  The lock is held only to take the pointer. */
static void take_config(struct gyr_lcm_pub *pub)
{
	unsigned char *msg;
	size_t len;

	pthread_mutex_lock(&pub->config_lock);
	msg = pub->config_msg;
	len = pub->config_len;
	pub->config_msg = NULL;
	pthread_mutex_unlock(&pub->config_lock);
	if (!msg)
		return;
	if (lcm_publish(pub->lcm, GYR_LCM_CH_CONFIG, msg, (unsigned)len) == 0)
		count_one(&pub->configs);
	if (pub->flog_on)
		gyr_flightlog_set_header(&pub->flog, GYR_LCM_CH_CONFIG, msg, len);
	free(msg);
}

/* One popped message: GYROD_CYCLE is gathered, the rest published. */
static void dispatch(struct gyr_lcm_pub *pub, unsigned chan, const void *buf, size_t len)
{
	if (chan != GYR_LCM_CYCLE) {
		publish_one(pub, chan, buf, len);
		return;
	}
	/* cycle_t has no variable-length member: decoding allocates nothing */
	if (gyrod_cycle_t_decode(buf, 0, (int)len, &pub->batch_cycles[pub->batch_n]) < 0) {
		count_one(&pub->publish_errors[GYR_LCM_CYCLE]);
		return;
	}
	if (pub->batch_n++ == 0)
		pub->batch_t0_ns = mono_ns();
	if (pub->batch_n == pub->batch)
		flush_batch(pub);
}

static void *drain_main(void *arg)
{
	struct gyr_lcm_pub *pub = arg;
	unsigned char buf[GYR_LCM_SLOT_BYTES];
	const struct timespec nap = { 0, GYR_LCM_DRAIN_SLEEP_NS };

	for (;;) {
		/* read stop BEFORE draining: everything pushed before stop was
		 * requested is then seen by the drain below */
		bool stopping = atomic_load_explicit(&pub->stop, memory_order_acquire);
		unsigned n = 0;
		unsigned chan;
		size_t len;

		take_config(pub);
		/* cap = slot size, so pop never returns -EMSGSIZE */
		while (gyr_ring_pop(&pub->ring, &chan, buf, sizeof(buf), &len) == 1) {
			dispatch(pub, chan, buf, len);
			n++;
		}
		if (pub->batch_n &&
		    (stopping || mono_ns() - pub->batch_t0_ns >= GYR_LCM_BATCH_AGE_NS))
			flush_batch(pub);
		/* one fflush per drained batch; rotation by size and age */
		if (pub->flog_on)
			gyr_flightlog_flush(&pub->flog, mono_ns());
		if (n == 0) {
			if (stopping)
				break;
			clock_nanosleep(CLOCK_MONOTONIC, 0, &nap, NULL);
		}
	}
	return NULL;
}

/* ---- start / stop ---- */

/* Encode a zeroed message of every type: checks each fits a slot, and makes
 * the generated code compute its lazily cached type hash here, on one
 * thread, rather than first on the real-time path. */
static int check_types(void)
{
	union {
		gyrod_raw_t raw;
		gyrod_observer_t observer;
		gyrod_command_t command;
		gyrod_rate_t rate;
		gyrod_timing_t timing;
		gyrod_health_t health;
		gyrod_truth_t truth;
		gyrod_cycle_t cycle;
	} zero;
	unsigned char buf[GYR_LCM_SLOT_BYTES];

	for (unsigned c = 0; c < GYR_LCM_NCHAN; c++) {
		memset(&zero, 0, sizeof(zero));
		int need = chans[c].size(&zero);
		if (need < 0 || need > (int)sizeof(buf))
			return -EMSGSIZE;
		if (chans[c].enc(buf, 0, (int)sizeof(buf), &zero) != need)
			return -EMSGSIZE;
	}
	return 0;
}

static int start_thread(struct gyr_lcm_pub *pub)
{
	pthread_attr_t attr;
	struct sched_param sp;
	sigset_t all, old;
	int rc;

	rc = pthread_attr_init(&attr);
	if (rc)
		return -rc;
	memset(&sp, 0, sizeof(sp));
	sp.sched_priority = 0;
	rc = pthread_attr_setinheritsched(&attr, PTHREAD_EXPLICIT_SCHED);
	if (!rc)
		rc = pthread_attr_setschedpolicy(&attr, SCHED_OTHER);
	if (!rc)
		rc = pthread_attr_setschedparam(&attr, &sp);
	if (rc) {
		pthread_attr_destroy(&attr);
		return -rc;
	}
	/* the new thread starts with every signal blocked: signals go to the
	 * daemon's own threads */
	sigfillset(&all);
	pthread_sigmask(SIG_SETMASK, &all, &old);
	rc = pthread_create(&pub->thread, &attr, drain_main, pub);
	pthread_sigmask(SIG_SETMASK, &old, NULL);
	pthread_attr_destroy(&attr);
	if (rc)
		return -rc;
	pthread_setname_np(pub->thread, "gyrod-lcm");
	return 0;
}

/* Storage of the GYROD_CYCLE batch: the cycles and the encoding of a full
 * batch of zeroed ones (every field is fixed-size, so that is the size of
 * any batch). */
static int alloc_batch(struct gyr_lcm_pub *pub, unsigned batch)
{
	gyrod_cycle_batch_t b;

	pub->batch_cycles = calloc(batch, sizeof(*pub->batch_cycles));
	if (!pub->batch_cycles)
		return -ENOMEM;
	memset(&b, 0, sizeof(b));
	b.n = (int32_t)batch;
	b.cycle = pub->batch_cycles;
	pub->batch_buf_len = gyrod_cycle_batch_t_encoded_size(&b);
	pub->batch_buf = calloc(1, (size_t)pub->batch_buf_len);
	if (!pub->batch_buf)
		return -ENOMEM;
	if (gyrod_cycle_batch_t_encode(pub->batch_buf, 0, pub->batch_buf_len, &b) !=
	    pub->batch_buf_len)
		return -EMSGSIZE;
	pub->batch = batch;
	return 0;
}

static void free_storage(struct gyr_lcm_pub *pub)
{
	free(pub->storage);
	pub->storage = NULL;
	pub->ring.storage = NULL;
	free(pub->batch_cycles);
	pub->batch_cycles = NULL;
	free(pub->batch_buf);
	pub->batch_buf = NULL;
	free(pub->config_msg);
	pub->config_msg = NULL;
}

int gyr_lcm_pub_start(struct gyr_lcm_pub *pub, const char *url, unsigned slots,
		      unsigned batch)
{
	return gyr_lcm_pub_start_log(pub, url, slots, batch, NULL);
}

int gyr_lcm_pub_start_log(struct gyr_lcm_pub *pub, const char *url, unsigned slots,
			  unsigned batch, const struct gyr_flightlog_config *log)
{
	struct gyr_flightlog_config off;
	int rc;

	if (!pub)
		return -EINVAL;
	memset(pub, 0, sizeof(*pub));
	memset(&off, 0, sizeof off);
	rc = gyr_flightlog_init(&pub->flog, log ? log : &off);
	if (rc)
		return rc;
	pub->flog_on = log && log->dir[0];
	pthread_mutex_init(&pub->config_lock, NULL);
	atomic_init(&pub->configs, 0u);
	atomic_init(&pub->stop, false);
	for (unsigned c = 0; c < GYR_LCM_NCHAN; c++) {
		atomic_init(&pub->rejected[c], 0u);
		atomic_init(&pub->published[c], 0u);
		atomic_init(&pub->publish_errors[c], 0u);
	}
	atomic_init(&pub->batches, 0u);
	if (slots == 0u)
		slots = GYR_LCM_SLOTS_DEFAULT;
	if (batch == 0u)
		batch = GYR_LCM_BATCH_DEFAULT;
	if (slots < 2u || (slots & (slots - 1u)) != 0u || slots > (1u << 24) ||
	    batch > GYR_LCM_BATCH_MAX)
		return -EINVAL;
	rc = check_types();
	if (rc)
		return rc;

	size_t bytes = GYR_RING_STORAGE_BYTES(slots, GYR_LCM_SLOT_BYTES);
	pub->storage = malloc(bytes);
	if (!pub->storage)
		return -ENOMEM;
	memset(pub->storage, 0, bytes); /* fault every page in now */
	rc = gyr_ring_init(&pub->ring, pub->storage, slots, GYR_LCM_SLOT_BYTES);
	if (!rc)
		rc = alloc_batch(pub, batch);
	if (rc)
		goto fail;
	pub->slots = slots;

	pub->lcm = lcm_create(url ? url : GYR_LCM_URL_DEFAULT);
	if (!pub->lcm) {
		rc = -EIO;
		goto fail;
	}
	/* started before the thread: the drainer never reads it, the producer
	 * may push as soon as start returns */
	pub->started = true;
	rc = start_thread(pub);
	if (rc) {
		pub->started = false;
		lcm_destroy(pub->lcm);
		pub->lcm = NULL;
		goto fail;
	}
	return 0;

fail:
	free_storage(pub);
	return rc;
}

int gyr_lcm_pub_stop(struct gyr_lcm_pub *pub)
{
	if (!pub || !pub->started)
		return -EINVAL;
	atomic_store_explicit(&pub->stop, true, memory_order_release);
	pthread_join(pub->thread, NULL);
	pub->started = false;
	take_config(pub); /* one handed over as the thread stopped */
	if (pub->flog_on)
		gyr_flightlog_close(&pub->flog);
	lcm_destroy(pub->lcm);
	pub->lcm = NULL;
	free_storage(pub);
	return 0;
}

int gyr_lcm_pub_config(struct gyr_lcm_pub *pub, const void *msg, size_t len)
{
	unsigned char *copy, *old;

	if (!pub || !pub->started || !msg || len == 0 || len > (1u << 26))
		return -EINVAL;
	copy = malloc(len);
	if (!copy)
		return -ENOMEM;
	memcpy(copy, msg, len);
	pthread_mutex_lock(&pub->config_lock);
	old = pub->config_msg;
	pub->config_msg = copy;
	pub->config_len = len;
	pthread_mutex_unlock(&pub->config_lock);
	free(old);
	return 0;
}

void gyr_lcm_pub_log_stats(const struct gyr_lcm_pub *pub, struct gyr_flightlog_stats *out)
{
	gyr_flightlog_stats(pub ? &pub->flog : NULL, out);
}

lcm_t *gyr_lcm_pub_lcm(struct gyr_lcm_pub *pub)
{
	return (pub && pub->started) ? pub->lcm : NULL;
}

/* ---- counters ---- */

void gyr_lcm_pub_stats(const struct gyr_lcm_pub *pub, unsigned chan, struct gyr_lcm_stats *out)
{
	if (!out)
		return;
	memset(out, 0, sizeof(*out));
	if (!pub || chan >= GYR_LCM_NCHAN)
		return;
	out->pushed = gyr_ring_pushed(&pub->ring, chan);
	out->published = counter(&pub->published[chan]);
	out->dropped = gyr_ring_drops(&pub->ring, chan);
	out->rejected = counter(&pub->rejected[chan]) + gyr_ring_oversize(&pub->ring, chan);
	out->publish_errors = counter(&pub->publish_errors[chan]);
	if (chan == GYR_LCM_CYCLE)
		out->batches = counter(&pub->batches);
}

static int64_t as_i64(uint64_t v)
{
	return v > (uint64_t)INT64_MAX ? INT64_MAX : (int64_t)v;
}

void gyr_lcm_pub_fill_health(const struct gyr_lcm_pub *pub, gyrod_health_t *h)
{
	if (!pub || !h)
		return;
	for (unsigned c = 0; c < GYR_LCM_NCHAN; c++) {
		struct gyr_lcm_stats st;
		gyr_lcm_pub_stats(pub, c, &st);
		h->lcm_published[c] = as_i64(st.published);
		h->lcm_dropped[c] = as_i64(st.dropped);
		h->lcm_errors[c] = as_i64(st.rejected + st.publish_errors);
	}
	struct gyr_flightlog_stats ls;
	gyr_flightlog_stats(&pub->flog, &ls);
	h->log_state = (int8_t)ls.state;
	h->log_events = as_i64(ls.events);
	h->log_bytes = as_i64(ls.bytes);
	h->log_dropped = as_i64(ls.dropped);
	h->log_write_errors = as_i64(ls.write_errors);
	h->log_open_failures = as_i64(ls.open_failures);
	h->log_files = as_i64(ls.files);
	h->log_errno = ls.last_errno;
}

void gyr_lcm_pub_summary(const struct gyr_lcm_pub *pub, FILE *f)
{
	if (!pub || !f)
		return;
	fprintf(f, "lcm: %-15s %12s %12s %10s %9s %9s\n", "channel", "pushed", "published",
		"dropped", "rejected", "pub_err");
	for (unsigned c = 0; c < GYR_LCM_NCHAN; c++) {
		struct gyr_lcm_stats st;
		gyr_lcm_pub_stats(pub, c, &st);
		fprintf(f, "lcm: %-15s %12" PRIu64 " %12" PRIu64 " %10" PRIu64 " %9" PRIu64
			   " %9" PRIu64 "\n",
			chans[c].name, st.pushed, st.published, st.dropped, st.rejected,
			st.publish_errors);
	}
	fprintf(f, "lcm: ring %u slots x %u B, high water %zu; %s in %" PRIu64
		   " batches of up to %u cycles\n",
		pub->slots, GYR_LCM_SLOT_BYTES, gyr_ring_high_water(&pub->ring), GYR_LCM_CH_CYCLE,
		counter(&pub->batches), pub->batch);
	if (pub->flog_on) {
		struct gyr_flightlog_stats ls;
		gyr_flightlog_stats(&pub->flog, &ls);
		fprintf(f, "log: %s in %s: %" PRIu64 " events, %" PRIu64 " bytes, %" PRIu64
			   " files (%" PRIu64 " old ones deleted); %" PRIu64 " dropped, %" PRIu64
			   " write errors, %" PRIu64 " open failures%s%s\n",
			gyr_flightlog_state_name(ls.state), pub->flog.cfg.dir, ls.events, ls.bytes,
			ls.files, ls.deleted, ls.dropped, ls.write_errors, ls.open_failures,
			ls.last_errno ? "; last error: " : "",
			ls.last_errno ? strerror(ls.last_errno) : "");
	}
}
