/*
 * gyr_flightlog.c - gyrod's own LCM event log, written by the publisher's
 * thread (see gyr_flightlog.h, docs/lcm.md).
 */
#include "gyr_flightlog.h"

#include <dirent.h>
#include <errno.h>
#include <fcntl.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

#define IOBUF_BYTES (64u * 1024u)
#define NAME_PREFIX "gyrod-"
#define NAME_SUFFIX ".lcm"
#define INDEX_MAX 999999999u
/* lcm_eventlog's framing: magic, event number, timestamp, two lengths */
#define EVENT_OVERHEAD 28u

static void count_add(atomic_uint_least64_t *c, uint64_t n)
{
	uint_least64_t v = atomic_load_explicit(c, memory_order_relaxed);
	atomic_store_explicit(c, v + n, memory_order_relaxed);
}

static uint64_t counter(const atomic_uint_least64_t *c)
{
	return (uint64_t)atomic_load_explicit(c, memory_order_relaxed);
}

static int64_t utime_now(void)
{
	struct timespec ts;
	clock_gettime(CLOCK_REALTIME, &ts);
	return (int64_t)ts.tv_sec * 1000000 + (int64_t)(ts.tv_nsec / 1000);
}

/* The index of a name gyrod-NNNNNN.lcm (6 to 9 digits), or 0 if the name is
 * not one of gyrod's. */
static unsigned own_index(const char *name)
{
	size_t pre = sizeof NAME_PREFIX - 1, suf = sizeof NAME_SUFFIX - 1, n = strlen(name);
	unsigned v = 0;

	if (n < pre + 6 + suf || n > pre + 9 + suf || strncmp(name, NAME_PREFIX, pre) ||
	    strcmp(name + n - suf, NAME_SUFFIX))
		return 0;
	for (size_t i = pre; i < n - suf; i++) {
		if (name[i] < '0' || name[i] > '9')
			return 0;
		v = v * 10u + (unsigned)(name[i] - '0');
	}
	return v;
}

static int cmp_unsigned(const void *a, const void *b)
{
	unsigned x = *(const unsigned *)a, y = *(const unsigned *)b;
	return (x > y) - (x < y);
}

/* gyrod's own files in dir: regular files (not links) named as gyrod
 * names them.  A malloc'd sorted array in *out (NULL when none), the count,
 * or -1 when dir cannot be read. */
static int list_own(const char *dir, unsigned **out)
{
	DIR *d = opendir(dir);
	struct dirent *e;
	unsigned *v = NULL;
	size_t n = 0, cap = 0;

	*out = NULL;
	if (!d)
		return -1;
	while ((e = readdir(d)) != NULL) {
		unsigned idx = own_index(e->d_name);
		struct stat st;

		if (!idx || fstatat(dirfd(d), e->d_name, &st, AT_SYMLINK_NOFOLLOW) != 0 ||
		    !S_ISREG(st.st_mode))
			continue;
		if (n == cap) {
			size_t nc = cap ? 2 * cap : 64;
			unsigned *nv = realloc(v, nc * sizeof *nv);
			if (!nv)
				break;
			v = nv;
			cap = nc;
		}
		v[n++] = idx;
	}
	closedir(d);
	if (n)
		qsort(v, n, sizeof *v, cmp_unsigned);
	*out = v;
	return (int)n;
}

/* Delete the oldest of gyrod's own files beyond keep (current one kept). */
static void prune(struct gyr_flightlog *fl, unsigned current)
{
	unsigned *v;
	int n = list_own(fl->cfg.dir, &v);
	char p[sizeof fl->path];

	for (int i = 0; n > 0 && (unsigned)(n - i) > fl->cfg.keep; i++) {
		if (v[i] == current)
			continue;
		snprintf(p, sizeof p, "%s/" NAME_PREFIX "%06u" NAME_SUFFIX, fl->cfg.dir, v[i]);
		if (unlink(p) == 0)
			count_add(&fl->deleted, 1);
	}
	free(v);
}

int gyr_flightlog_config_from(struct gyr_flightlog_config *out, const char *dir, double max_mb,
			      double max_age_s, unsigned keep, const char *state_dir)
{
	size_t n;

	if (!out || !dir)
		return -EINVAL;
	memset(out, 0, sizeof *out);
	if (!strcmp(dir, "auto")) {
		dir = state_dir ? state_dir : "";
		n = strcspn(dir, ":"); /* StateDirectory=a b gives "a:b" */
	} else {
		n = strlen(dir);
	}
	if (n >= sizeof out->dir)
		return -EINVAL;
	memcpy(out->dir, dir, n);
	out->dir[n] = '\0';
	if (!(max_mb >= 1e-6 && max_mb <= 1e9) || !(max_age_s >= 1e-3 && max_age_s <= 1e9) ||
	    keep == 0)
		return -EINVAL;
	out->max_bytes = (uint64_t)(max_mb * 1e6);
	out->max_age_ns = (int64_t)(max_age_s * 1e9);
	out->keep = keep;
	out->flush_ns = GYR_FLIGHTLOG_FLUSH_NS;
	return 0;
}

int gyr_flightlog_init(struct gyr_flightlog *fl, const struct gyr_flightlog_config *cfg)
{
	if (!fl || !cfg)
		return -EINVAL;
	memset(fl, 0, sizeof *fl);
	atomic_init(&fl->events, 0u);
	atomic_init(&fl->bytes, 0u);
	atomic_init(&fl->dropped, 0u);
	atomic_init(&fl->write_errors, 0u);
	atomic_init(&fl->open_failures, 0u);
	atomic_init(&fl->files, 0u);
	atomic_init(&fl->deleted, 0u);
	atomic_init(&fl->last_errno, 0);
	atomic_init(&fl->state, GYR_FLIGHTLOG_OFF);
	if (memchr(cfg->dir, '\0', sizeof cfg->dir) == NULL)
		return -EINVAL;
	if (!cfg->dir[0])
		return 0;
	if (cfg->max_bytes == 0 || cfg->max_age_ns <= 0 || cfg->keep == 0 || cfg->flush_ns < 0 ||
	    cfg->retry_min_ns < 0 || cfg->retry_max_ns < cfg->retry_min_ns)
		return -EINVAL;
	fl->cfg = *cfg;
	if (!fl->cfg.retry_min_ns)
		fl->cfg.retry_min_ns = GYR_FLIGHTLOG_RETRY_MIN_NS;
	if (!fl->cfg.retry_max_ns || fl->cfg.retry_max_ns < fl->cfg.retry_min_ns)
		fl->cfg.retry_max_ns = fl->cfg.retry_min_ns > GYR_FLIGHTLOG_RETRY_MAX_NS
					       ? fl->cfg.retry_min_ns
					       : GYR_FLIGHTLOG_RETRY_MAX_NS;
	fl->backoff_ns = fl->cfg.retry_min_ns;
	atomic_store(&fl->state, GYR_FLIGHTLOG_WRITING); /* until a failure says otherwise */
	return 0;
}

/* A failure: count it, give up the file (unsynced: it failed), back off. */
static void fail(struct gyr_flightlog *fl, int err, int64_t now_ns, bool opening)
{
	count_add(opening ? &fl->open_failures : &fl->write_errors, 1);
	if (!err)
		err = EIO;
	/* said once per outage (stderr may block: this is not the cycle), with
	 * its journal priority (gyr_journal.h: a warning) */
	if (atomic_load_explicit(&fl->state, memory_order_relaxed) != GYR_FLIGHTLOG_FAILING)
		fprintf(stderr, "<4>gyrod: log: %s %s: %s; not logging, retrying\n",
			opening ? "cannot create a file in" : "write failed on",
			opening || !fl->path[0] ? fl->cfg.dir : fl->path, strerror(err));
	atomic_store_explicit(&fl->last_errno, err, memory_order_relaxed);
	atomic_store_explicit(&fl->state, GYR_FLIGHTLOG_FAILING, memory_order_relaxed);
	if (fl->log) {
		struct stat st;

		count_add(&fl->dropped, fl->pending_events);
		fl->pending_events = fl->pending_bytes = 0;
		lcm_eventlog_destroy(fl->log); /* fclose: its own flush fails again */
		fl->log = NULL;
		/* a file this attempt created and could not put a byte in (a full
		 * disk): removed, so that retrying does not leave a trail of them */
		if (lstat(fl->path, &st) == 0 && S_ISREG(st.st_mode) && st.st_size == 0 &&
		    unlink(fl->path) == 0)
			count_add(&fl->deleted, 1);
		free(fl->iobuf);
		fl->iobuf = NULL;
		fl->path[0] = '\0';
	}
	fl->retry_at_ns = now_ns + fl->backoff_ns;
	fl->backoff_ns = fl->backoff_ns > fl->cfg.retry_max_ns / 2 ? fl->cfg.retry_max_ns
								   : 2 * fl->backoff_ns;
}

static bool put(struct gyr_flightlog *fl, const char *channel, const void *data, size_t len,
		int64_t utime, int64_t now_ns)
{
	lcm_eventlog_event_t ev;
	size_t cl = strlen(channel);

	ev.eventnum = 0; /* set by the writer */
	ev.timestamp = utime;
	ev.channellen = (int32_t)cl;
	ev.datalen = (int32_t)len;
	ev.channel = (char *)(uintptr_t)channel;
	ev.data = (void *)(uintptr_t)data;
	errno = 0;
	if (lcm_eventlog_write_event(fl->log, &ev) != 0 || ferror(fl->log->f))
		return false;
	if (fl->pending_events++ == 0)
		fl->first_pending_ns = now_ns;
	fl->pending_bytes += EVENT_OVERHEAD + cl + len;
	fl->file_bytes += EVENT_OVERHEAD + cl + len;
	return true;
}

static int open_next(struct gyr_flightlog *fl, int64_t now_ns)
{
	int fd = -1, err = 0;

	if (!fl->next_index) {
		unsigned *v;
		int n = list_own(fl->cfg.dir, &v);
		if (n < 0) {
			fail(fl, errno, now_ns, true);
			return -1;
		}
		fl->next_index = n > 0 ? v[n - 1] + 1u : 1u;
		free(v);
	}
	for (unsigned tries = 0; tries < 1000u && fl->next_index <= INDEX_MAX; tries++) {
		snprintf(fl->path, sizeof fl->path, "%s/" NAME_PREFIX "%06u" NAME_SUFFIX,
			 fl->cfg.dir, fl->next_index);
		fd = open(fl->path, O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0640);
		if (fd >= 0 || errno != EEXIST)
			break;
		fl->next_index++; /* someone else's file: never written over */
	}
	if (fd < 0) {
		err = fd < 0 && errno ? errno : EEXIST;
		fl->path[0] = '\0';
		fail(fl, err, now_ns, true);
		return -1;
	}
	close(fd);
	/* append to the file just created empty (O_EXCL): never truncates */
	fl->log = lcm_eventlog_create(fl->path, "a");
	fl->iobuf = malloc(IOBUF_BYTES);
	if (!fl->log || !fl->iobuf || setvbuf(fl->log->f, fl->iobuf, _IOFBF, IOBUF_BYTES)) {
		err = errno ? errno : ENOMEM;
		if (fl->log)
			lcm_eventlog_destroy(fl->log);
		fl->log = NULL;
		free(fl->iobuf);
		fl->iobuf = NULL;
		fl->path[0] = '\0';
		fail(fl, err, now_ns, true);
		return -1;
	}
	count_add(&fl->files, 1);
	fl->file_bytes = 0;
	fl->opened_ns = now_ns;
	/* the backoff, the state and "resumed" wait for the first good flush,
	 * not the open: on a full disk the open succeeds and the writes fail */
	prune(fl, fl->next_index);
	fl->next_index++;
	if (fl->header &&
	    !put(fl, fl->header_channel, fl->header, fl->header_len, utime_now(), now_ns)) {
		fail(fl, errno, now_ns, false);
		return -1;
	}
	return 0;
}

/* Close the open file properly: flush, fdatasync, close. */
static void close_file(struct gyr_flightlog *fl, int64_t now_ns)
{
	if (!fl->log)
		return;
	if (fflush(fl->log->f) != 0 || fdatasync(fileno(fl->log->f)) != 0) {
		fail(fl, errno, now_ns, false);
		return;
	}
	count_add(&fl->events, fl->pending_events);
	count_add(&fl->bytes, fl->pending_bytes);
	fl->pending_events = fl->pending_bytes = 0;
	lcm_eventlog_destroy(fl->log);
	fl->log = NULL;
	free(fl->iobuf);
	fl->iobuf = NULL;
	fl->path[0] = '\0';
}

int gyr_flightlog_set_header(struct gyr_flightlog *fl, const char *channel, const void *data,
			     size_t len)
{
	unsigned char *copy;

	if (!fl || !channel || (!data && len) || strlen(channel) >= sizeof fl->header_channel)
		return -EINVAL;
	copy = malloc(len ? len : 1u);
	if (!copy)
		return -ENOMEM;
	if (len)
		memcpy(copy, data, len);
	free(fl->header);
	fl->header = copy;
	fl->header_len = len;
	snprintf(fl->header_channel, sizeof fl->header_channel, "%s", channel);
	/* into the open file now; a file opened later starts with it */
	if (fl->log) {
		struct timespec ts;
		clock_gettime(CLOCK_MONOTONIC, &ts);
		int64_t now_ns = (int64_t)ts.tv_sec * 1000000000 + ts.tv_nsec;
		if (!put(fl, fl->header_channel, fl->header, fl->header_len, utime_now(), now_ns))
			fail(fl, errno, now_ns, false);
	}
	return 0;
}

void gyr_flightlog_write(struct gyr_flightlog *fl, const char *channel, const void *data,
			 size_t len, int64_t utime, int64_t now_ns)
{
	if (!fl || !fl->cfg.dir[0] || !channel || (!data && len))
		return;
	if (!fl->log && (now_ns < fl->retry_at_ns || open_next(fl, now_ns) != 0)) {
		count_add(&fl->dropped, 1);
		return;
	}
	if (!put(fl, channel, data, len, utime, now_ns)) {
		count_add(&fl->dropped, 1);
		fail(fl, errno, now_ns, false);
	}
}

void gyr_flightlog_flush(struct gyr_flightlog *fl, int64_t now_ns)
{
	if (!fl || !fl->log)
		return;
	/* flush_ns 0: every batch; else once the oldest event not yet
	 * flushed is that old (the stdio buffer writes by itself when full) */
	if (fl->pending_events && now_ns - fl->first_pending_ns >= fl->cfg.flush_ns) {
		if (fflush(fl->log->f) != 0) {
			fail(fl, errno, now_ns, false);
			return;
		}
		count_add(&fl->events, fl->pending_events);
		count_add(&fl->bytes, fl->pending_bytes);
		fl->pending_events = fl->pending_bytes = 0;
		fl->backoff_ns = fl->cfg.retry_min_ns;
		if (atomic_load_explicit(&fl->state, memory_order_relaxed) ==
		    GYR_FLIGHTLOG_FAILING) {
			fprintf(stderr, "<5>gyrod: log: resumed in %s\n", fl->path);
			atomic_store_explicit(&fl->state, GYR_FLIGHTLOG_WRITING,
					      memory_order_relaxed);
		}
	}
	if (fl->file_bytes >= fl->cfg.max_bytes || now_ns - fl->opened_ns >= fl->cfg.max_age_ns)
		close_file(fl, now_ns); /* the next message opens the next file */
}

void gyr_flightlog_close(struct gyr_flightlog *fl)
{
	struct timespec ts;

	if (!fl)
		return;
	clock_gettime(CLOCK_MONOTONIC, &ts);
	close_file(fl, (int64_t)ts.tv_sec * 1000000000 + ts.tv_nsec);
	free(fl->header);
	fl->header = NULL;
	fl->header_len = 0;
}

void gyr_flightlog_stats(const struct gyr_flightlog *fl, struct gyr_flightlog_stats *out)
{
	if (!out)
		return;
	memset(out, 0, sizeof *out);
	if (!fl)
		return;
	out->events = counter(&fl->events);
	out->bytes = counter(&fl->bytes);
	out->dropped = counter(&fl->dropped);
	out->write_errors = counter(&fl->write_errors);
	out->open_failures = counter(&fl->open_failures);
	out->files = counter(&fl->files);
	out->deleted = counter(&fl->deleted);
	out->state = atomic_load_explicit(&fl->state, memory_order_relaxed);
	out->last_errno = atomic_load_explicit(&fl->last_errno, memory_order_relaxed);
}

const char *gyr_flightlog_path(const struct gyr_flightlog *fl)
{
	return fl ? fl->path : "";
}

const char *gyr_flightlog_state_name(int state)
{
	switch (state) {
	case GYR_FLIGHTLOG_WRITING: return "writing";
	case GYR_FLIGHTLOG_FAILING: return "failing";
	default: return "off";
	}
}
