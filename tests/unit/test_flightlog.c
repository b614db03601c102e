/*
 * test_flightlog.c - gyrod's own event log (gyr_flightlog) on real files in
 * a temporary directory, read back with liblcm's own reader: what was
 * written, in order, header first in each file; rotation by size and by
 * age at the sizes the event framing gives (28 bytes + channel + data per
 * event, LCM's format); no file written over, nothing but gyrod's own files
 * deleted; a missing directory, a file in place of the directory and a
 * file-size limit (RLIMIT_FSIZE: the write fails with EFBIG as on a full
 * disk) counted, backed off and recovered from.
 */
#include <dirent.h>
#include <errno.h>
#include <fcntl.h>
#include <setjmp.h>
#include <signal.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cmocka.h>

#include "gyr_flightlog.h"

#define S 1000000000LL

static char tmp[256];

static int setup(void **state)
{
	(void)state;
	snprintf(tmp, sizeof tmp, "/tmp/test_flightlog.XXXXXX");
	return mkdtemp(tmp) ? 0 : -1;
}

static int teardown(void **state)
{
	char cmd[300];
	(void)state;
	snprintf(cmd, sizeof cmd, "rm -rf '%s'", tmp);
	return system(cmd) == 0 ? 0 : -1;
}

static void cfg_in(struct gyr_flightlog_config *c, const char *dir, uint64_t max_bytes,
		   int64_t max_age_ns, unsigned keep)
{
	memset(c, 0, sizeof *c);
	snprintf(c->dir, sizeof c->dir, "%s", dir);
	c->max_bytes = max_bytes;
	c->max_age_ns = max_age_ns;
	c->keep = keep;
	c->retry_min_ns = S / 10;
	c->retry_max_ns = S;
}

static char *path_of(unsigned idx)
{
	static char p[400];
	snprintf(p, sizeof p, "%s/gyrod-%06u.lcm", tmp, idx);
	return p;
}

static bool exists(const char *p)
{
	struct stat st;
	return lstat(p, &st) == 0;
}

static long size_of(const char *p)
{
	struct stat st;
	return stat(p, &st) == 0 ? (long)st.st_size : -1;
}

/* payload of message k: 72 bytes, each a function of k */
static void payload(unsigned k, unsigned char *b)
{
	for (unsigned i = 0; i < 72; i++)
		b[i] = (unsigned char)(k * 7u + i);
}

/* Read a file with liblcm: the events' channels and payload numbers.
 * Returns the count of events, checks each payload is one of payload(k),
 * writes its first byte (k * 7 mod 256; 1000 + N for header "h:N") into ks. */
static int read_back(const char *p, unsigned *ks, int max)
{
	lcm_eventlog_t *l = lcm_eventlog_create(p, "r");
	lcm_eventlog_event_t *e;
	int n = 0;

	assert_non_null(l);
	while ((e = lcm_eventlog_read_next_event(l)) != NULL) {
		assert_true(n < max);
		assert_int_equal(e->eventnum, n); /* no gap: a fresh count per file */
		if (!strcmp(e->channel, "HDR")) {
			assert_int_equal(e->datalen, 3);
			ks[n] = 1000u + (unsigned)(((char *)e->data)[2] - '0');
		} else {
			const unsigned char *d = e->data;
			assert_string_equal(e->channel, "TEST");
			assert_int_equal(e->datalen, 72);
			for (unsigned i = 1; i < 72; i++) /* payload(k) throughout */
				assert_int_equal(d[i], (unsigned char)(d[0] + i));
			ks[n] = d[0]; /* k * 7 mod 256 */
		}
		n++;
		lcm_eventlog_free_event(e);
	}
	lcm_eventlog_destroy(l);
	return n;
}

static void write_k(struct gyr_flightlog *fl, unsigned k, int64_t now)
{
	unsigned char b[72];
	payload(k, b);
	gyr_flightlog_write(fl, "TEST", b, sizeof b, 1700000000000000 + (int64_t)k, now);
}

/* One file: header first, then the messages in order, all counted. */
static void test_one_file(void **state)
{
	struct gyr_flightlog fl;
	struct gyr_flightlog_config c;
	struct gyr_flightlog_stats st;
	unsigned ks[64];
	(void)state;

	cfg_in(&c, tmp, 1000000, 3600 * S, 10);
	assert_int_equal(gyr_flightlog_init(&fl, &c), 0);
	assert_int_equal(gyr_flightlog_set_header(&fl, "HDR", "h:1", 3), 0);
	for (unsigned k = 0; k < 20; k++) {
		write_k(&fl, k, S);
		if (k % 5 == 4)
			gyr_flightlog_flush(&fl, S);
	}
	gyr_flightlog_stats(&fl, &st);
	assert_int_equal(st.events, 21);
	assert_int_equal(st.state, GYR_FLIGHTLOG_WRITING);
	assert_string_equal(gyr_flightlog_path(&fl), path_of(1));
	gyr_flightlog_close(&fl);
	gyr_flightlog_stats(&fl, &st);
	/* LCM's framing: 28 bytes + channel + payload per event */
	assert_int_equal(st.bytes, (28 + 3 + 3) + 20 * (28 + 4 + 72));
	assert_int_equal(size_of(path_of(1)), (long)st.bytes);
	assert_int_equal(st.files, 1);
	assert_int_equal(st.dropped, 0);
	assert_int_equal(read_back(path_of(1), ks, 64), 21);
	assert_int_equal(ks[0], 1001);
	for (unsigned k = 0; k < 20; k++)
		assert_int_equal(ks[k + 1], (k * 7u) & 0xFFu);
}

/* flush_ns 100 ms: the oldest unflushed event waits up to that long in the
 * stdio buffer, then all go out in one write. */
static void test_flush_interval(void **state)
{
	struct gyr_flightlog fl;
	struct gyr_flightlog_config c;
	struct gyr_flightlog_stats st;
	(void)state;

	cfg_in(&c, tmp, 1000000, 3600 * S, 10);
	c.flush_ns = S / 10;
	assert_int_equal(gyr_flightlog_init(&fl, &c), 0);
	write_k(&fl, 0, S);
	write_k(&fl, 1, S + S / 20);
	gyr_flightlog_flush(&fl, S + S / 20); /* the oldest is 50 ms old: kept */
	gyr_flightlog_stats(&fl, &st);
	assert_int_equal(st.events, 0);
	assert_int_equal(size_of(path_of(1)), 0);
	gyr_flightlog_flush(&fl, S + S / 10); /* 100 ms: both written */
	gyr_flightlog_stats(&fl, &st);
	assert_int_equal(st.events, 2);
	assert_int_equal(size_of(path_of(1)), 2 * 104);
	write_k(&fl, 2, S + S / 10 + 1); /* a new oldest: its own 100 ms */
	gyr_flightlog_flush(&fl, 2 * S / 10 + S);
	gyr_flightlog_stats(&fl, &st);
	assert_int_equal(st.events, 2);
	gyr_flightlog_close(&fl); /* close writes what is left */
	gyr_flightlog_stats(&fl, &st);
	assert_int_equal(st.events, 3);
	assert_int_equal(size_of(path_of(1)), 3 * 104);
}

/* Size: 104-byte events, 1000-byte files, a flush after each: a file is
 * closed at its 10th event (1040 >= 1000), so 35 events make 4 files of
 * 10, 10, 10 and 5, each starting with the 34-byte header; keep 3 deletes
 * the first. */
static void test_rotate_size_and_keep(void **state)
{
	struct gyr_flightlog fl;
	struct gyr_flightlog_config c;
	struct gyr_flightlog_stats st;
	unsigned ks[64];
	(void)state;

	cfg_in(&c, tmp, 1000, 3600 * S, 3);
	assert_int_equal(gyr_flightlog_init(&fl, &c), 0);
	assert_int_equal(gyr_flightlog_set_header(&fl, "HDR", "h:2", 3), 0);
	for (unsigned k = 0; k < 35; k++) {
		write_k(&fl, k, S);
		gyr_flightlog_flush(&fl, S);
	}
	gyr_flightlog_close(&fl);
	gyr_flightlog_stats(&fl, &st);
	assert_int_equal(st.files, 4);
	assert_int_equal(st.deleted, 1);
	assert_int_equal(st.events, 35 + 4);
	assert_false(exists(path_of(1)));
	/* header + 9 events = 34 + 936 = 970 < 1000; the 10th makes 1074 */
	assert_int_equal(size_of(path_of(2)), 34 + 10 * 104);
	assert_int_equal(size_of(path_of(3)), 34 + 10 * 104);
	assert_int_equal(size_of(path_of(4)), 34 + 5 * 104);
	assert_int_equal(read_back(path_of(4), ks, 64), 6);
	assert_int_equal(ks[0], 1002);
	assert_int_equal(ks[1], (30u * 7u) & 0xFFu);
}

/* Age: 1 s files; writes every 0.3 s with a flush: the flush at or past
 * opened + 1 s closes, so files hold the writes at 0, .3, .6, .9 then 1.2
 * .. 2.1, and so on. */
static void test_rotate_age(void **state)
{
	struct gyr_flightlog fl;
	struct gyr_flightlog_config c;
	struct gyr_flightlog_stats st;
	unsigned ks[64];
	(void)state;

	cfg_in(&c, tmp, 1000000, S, 100);
	assert_int_equal(gyr_flightlog_init(&fl, &c), 0);
	for (unsigned k = 0; k < 10; k++) { /* t = 0 .. 2.7 s */
		write_k(&fl, k, (int64_t)k * 3 * S / 10);
		gyr_flightlog_flush(&fl, (int64_t)k * 3 * S / 10);
	}
	gyr_flightlog_close(&fl);
	gyr_flightlog_stats(&fl, &st);
	/* opened at 0: closed at 1.2 (first >= 1.0) after 5 events (0..1.2);
	 * next opened at 1.5, closed at 2.7 after 5 events */
	assert_int_equal(st.files, 2);
	assert_int_equal(read_back(path_of(1), ks, 64), 5);
	assert_int_equal(read_back(path_of(2), ks, 64), 5);
	assert_int_equal(ks[0], (5u * 7u) & 0xFFu);
}

/* Existing files are never written over; only gyrod's own are deleted. */
static void test_never_overwrite(void **state)
{
	struct gyr_flightlog fl;
	struct gyr_flightlog_config c;
	struct gyr_flightlog_stats st;
	char p[400], q[400];
	FILE *f;
	(void)state;

	f = fopen(path_of(5), "w");
	assert_non_null(f);
	fputs("precious", f);
	fclose(f);
	snprintf(p, sizeof p, "%s/notes.txt", tmp);
	f = fopen(p, "w");
	fputs("mine", f);
	fclose(f);
	snprintf(q, sizeof q, "%s/gyrod-000001.lcm.bak", tmp);
	f = fopen(q, "w");
	fputs("mine too", f);
	fclose(f);
	/* a link named as gyrod's: not a regular file, never deleted */
	assert_int_equal(symlink(p, path_of(2)), 0);

	cfg_in(&c, tmp, 1000, 3600 * S, 2);
	assert_int_equal(gyr_flightlog_init(&fl, &c), 0);
	write_k(&fl, 0, S);
	gyr_flightlog_flush(&fl, S);
	/* the highest number was 5 (the link does not count): 6 */
	assert_string_equal(gyr_flightlog_path(&fl), path_of(6));
	assert_int_equal(size_of(path_of(5)), 8);
	/* someone creates the next name meanwhile: 7 is not written over, 8 is used */
	f = fopen(path_of(7), "w");
	fputs("theirs", f);
	fclose(f);
	for (unsigned k = 1; k < 10; k++) { /* past 1000 bytes: a new file */
		write_k(&fl, k, S);
		gyr_flightlog_flush(&fl, S);
	}
	write_k(&fl, 10, S);
	assert_string_equal(gyr_flightlog_path(&fl), path_of(8));
	gyr_flightlog_close(&fl);
	gyr_flightlog_stats(&fl, &st);
	assert_int_equal(st.files, 2);
	/* keep 2: of the regular files named as gyrod's (5, 6, 7, 8) the two
	 * oldest are deleted; 7 is intact; the link, notes.txt and the .bak stay */
	assert_false(exists(path_of(5)));
	assert_false(exists(path_of(6)));
	assert_int_equal(size_of(path_of(7)), 6);
	assert_true(exists(path_of(8)));
	assert_true(exists(path_of(2)));
	assert_int_equal(size_of(p), 4);
	assert_int_equal(size_of(q), 8);
}

/* A missing directory: counted, backed off (0.1 s doubling), resumed when
 * it appears. */
static void test_missing_dir_backoff(void **state)
{
	struct gyr_flightlog fl;
	struct gyr_flightlog_config c;
	struct gyr_flightlog_stats st;
	char d[300];
	(void)state;

	snprintf(d, sizeof d, "%s/later", tmp);
	cfg_in(&c, d, 1000000, 3600 * S, 10);
	assert_int_equal(gyr_flightlog_init(&fl, &c), 0);
	write_k(&fl, 0, 10 * S); /* attempt 1 fails: next at +0.1 s */
	gyr_flightlog_stats(&fl, &st);
	assert_int_equal(st.open_failures, 1);
	assert_int_equal(st.dropped, 1);
	assert_int_equal(st.state, GYR_FLIGHTLOG_FAILING);
	assert_int_equal(st.last_errno, ENOENT);
	write_k(&fl, 1, 10 * S + S / 20); /* before the retry: no attempt */
	gyr_flightlog_stats(&fl, &st);
	assert_int_equal(st.open_failures, 1);
	assert_int_equal(st.dropped, 2);
	write_k(&fl, 2, 10 * S + S / 10); /* attempt 2 fails: next at +0.2 s */
	write_k(&fl, 3, 10 * S + S / 10 + S / 5 - 1);
	gyr_flightlog_stats(&fl, &st);
	assert_int_equal(st.open_failures, 2);
	assert_int_equal(mkdir(d, 0755), 0);
	write_k(&fl, 4, 10 * S + S / 10 + S / 5); /* attempt 3: resumes */
	gyr_flightlog_flush(&fl, 11 * S);
	gyr_flightlog_stats(&fl, &st);
	assert_int_equal(st.open_failures, 2);
	assert_int_equal(st.dropped, 4);
	assert_int_equal(st.events, 1);
	assert_int_equal(st.state, GYR_FLIGHTLOG_WRITING);
	gyr_flightlog_close(&fl);
}

/* A file where the directory should be: ENOTDIR, counted, no crash. */
static void test_file_as_dir(void **state)
{
	struct gyr_flightlog fl;
	struct gyr_flightlog_config c;
	struct gyr_flightlog_stats st;
	char d[300];
	FILE *f;
	(void)state;

	snprintf(d, sizeof d, "%s/plain", tmp);
	f = fopen(d, "w");
	fclose(f);
	cfg_in(&c, d, 1000000, 3600 * S, 10);
	assert_int_equal(gyr_flightlog_init(&fl, &c), 0);
	write_k(&fl, 0, S);
	gyr_flightlog_flush(&fl, S);
	gyr_flightlog_stats(&fl, &st);
	assert_int_equal(st.open_failures, 1);
	assert_int_equal(st.last_errno, ENOTDIR);
	assert_int_equal(st.state, GYR_FLIGHTLOG_FAILING);
	gyr_flightlog_close(&fl);
}

/* A write that fails (RLIMIT_FSIZE 4096 bytes: EFBIG, as ENOSPC on a full
 * disk): counted; what was flushed before is in the file and readable;
 * every message is either logged or counted dropped; a new file once the
 * limit is lifted. */
static void test_write_failure_resumes(void **state)
{
	struct gyr_flightlog fl;
	struct gyr_flightlog_config c;
	struct gyr_flightlog_stats st;
	struct rlimit old, lim;
	unsigned ks[256];
	unsigned k;
	(void)state;

	signal(SIGXFSZ, SIG_IGN);
	assert_int_equal(getrlimit(RLIMIT_FSIZE, &old), 0);
	cfg_in(&c, tmp, 1000000, 3600 * S, 10);
	assert_int_equal(gyr_flightlog_init(&fl, &c), 0);
	lim = old;
	lim.rlim_cur = 4096;
	assert_int_equal(setrlimit(RLIMIT_FSIZE, &lim), 0);
	for (k = 0; k < 100; k++) { /* 10 400 bytes: past the limit */
		write_k(&fl, k, S);
		if (k % 4 == 3)
			gyr_flightlog_flush(&fl, S);
	}
	assert_int_equal(setrlimit(RLIMIT_FSIZE, &old), 0);
	gyr_flightlog_stats(&fl, &st);
	assert_true(st.write_errors >= 1);
	assert_int_equal(st.last_errno, EFBIG);
	assert_int_equal(st.state, GYR_FLIGHTLOG_FAILING);
	assert_int_equal(st.events + st.dropped, 100);
	/* 4096 / 104 = 39 whole events fit; flushed in fours: 36 confirmed */
	assert_int_equal(st.events, 36);
	assert_true(read_back(path_of(1), ks, 256) >= 36);
	/* after the backoff: a new file, writing again */
	write_k(&fl, 100, S + S / 10);
	gyr_flightlog_flush(&fl, S + S / 10);
	gyr_flightlog_stats(&fl, &st);
	assert_int_equal(st.state, GYR_FLIGHTLOG_WRITING);
	assert_int_equal(st.files, 2);
	assert_int_equal(st.events, 37);
	gyr_flightlog_close(&fl);
	assert_int_equal(read_back(path_of(2), ks, 256), 1);
}

/* A disk that stays full (RLIMIT_FSIZE 0: every write fails): each
 * attempt opens a file and fails its first flush; the backoff doubles from
 * 0.1 s to the 1 s cap all the same (an open is not a success), and the
 * empty files are removed, not left behind one per attempt. */
static void test_full_disk_backoff(void **state)
{
	struct gyr_flightlog fl;
	struct gyr_flightlog_config c;
	struct gyr_flightlog_stats st;
	struct rlimit old, lim;
	unsigned attempts = 0, left = 0;
	struct dirent *e;
	DIR *d;
	(void)state;

	signal(SIGXFSZ, SIG_IGN);
	assert_int_equal(getrlimit(RLIMIT_FSIZE, &old), 0);
	cfg_in(&c, tmp, 1000000, 3600 * S, 10);
	assert_int_equal(gyr_flightlog_init(&fl, &c), 0);
	lim = old;
	lim.rlim_cur = 0;
	assert_int_equal(setrlimit(RLIMIT_FSIZE, &lim), 0);
	/* 10 s in 10 ms steps */
	for (int64_t t = 0; t <= 10 * S; t += S / 100) {
		uint64_t before;
		gyr_flightlog_stats(&fl, &st);
		before = st.write_errors;
		write_k(&fl, 0, t);
		gyr_flightlog_flush(&fl, t);
		gyr_flightlog_stats(&fl, &st);
		attempts += (unsigned)(st.write_errors - before);
	}
	assert_int_equal(setrlimit(RLIMIT_FSIZE, &old), 0);
	gyr_flightlog_stats(&fl, &st);
	/* attempts at 0, 0.1, 0.3, 0.7, 1.5, then every 1 s: 2.5 .. 9.5 */
	assert_int_equal(attempts, 5 + 8);
	assert_int_equal(st.files, 13);
	assert_int_equal(st.deleted, 13);
	assert_int_equal(st.events, 0);
	assert_int_equal(st.dropped, 1001);
	assert_int_equal(st.last_errno, EFBIG);
	assert_int_equal(st.state, GYR_FLIGHTLOG_FAILING); /* an open is not a recovery */
	d = opendir(tmp);
	assert_non_null(d);
	while ((e = readdir(d)) != NULL)
		left += strncmp(e->d_name, "gyrod-", 6) == 0;
	closedir(d);
	assert_int_equal(left, 0);
	gyr_flightlog_close(&fl);
}

static void test_config_from(void **state)
{
	struct gyr_flightlog_config c;
	(void)state;

	assert_int_equal(gyr_flightlog_config_from(&c, "auto", 64, 3600, 48, NULL), 0);
	assert_string_equal(c.dir, "");
	assert_int_equal(gyr_flightlog_config_from(&c, "auto", 64, 3600, 48, "/var/lib/gyrod:/x"),
			 0);
	assert_string_equal(c.dir, "/var/lib/gyrod");
	assert_int_equal(c.max_bytes, 64000000u);
	assert_int_equal(c.max_age_ns, 3600 * S);
	assert_int_equal(gyr_flightlog_config_from(&c, "out/demo", 0.5, 2, 1, "/var/lib/gyrod"), 0);
	assert_string_equal(c.dir, "out/demo");
	assert_int_equal(c.max_bytes, 500000u);
	assert_int_equal(gyr_flightlog_config_from(&c, "", 1, 1, 1, "/s"), 0);
	assert_string_equal(c.dir, "");
	assert_int_equal(gyr_flightlog_config_from(&c, "x", 1, 1, 0, NULL), -EINVAL);
	assert_int_equal(gyr_flightlog_config_from(&c, "x", 0, 1, 1, NULL), -EINVAL);
	/* off: writes are ignored, nothing counted, nothing created */
	struct gyr_flightlog fl;
	struct gyr_flightlog_stats st;
	assert_int_equal(gyr_flightlog_config_from(&c, "", 1, 1, 1, NULL), 0);
	assert_int_equal(gyr_flightlog_init(&fl, &c), 0);
	write_k(&fl, 0, S);
	gyr_flightlog_flush(&fl, S);
	gyr_flightlog_stats(&fl, &st);
	assert_int_equal(st.state, GYR_FLIGHTLOG_OFF);
	assert_int_equal(st.dropped + st.events + st.open_failures, 0);
	gyr_flightlog_close(&fl);
}

int main(void)
{
	const struct CMUnitTest tests[] = {
		cmocka_unit_test_setup_teardown(test_one_file, setup, teardown),
		cmocka_unit_test_setup_teardown(test_flush_interval, setup, teardown),
		cmocka_unit_test_setup_teardown(test_rotate_size_and_keep, setup, teardown),
		cmocka_unit_test_setup_teardown(test_rotate_age, setup, teardown),
		cmocka_unit_test_setup_teardown(test_never_overwrite, setup, teardown),
		cmocka_unit_test_setup_teardown(test_missing_dir_backoff, setup, teardown),
		cmocka_unit_test_setup_teardown(test_file_as_dir, setup, teardown),
		cmocka_unit_test_setup_teardown(test_write_failure_resumes, setup, teardown),
		cmocka_unit_test_setup_teardown(test_full_disk_backoff, setup, teardown),
		cmocka_unit_test(test_config_from),
	};
	return cmocka_run_group_tests(tests, NULL, NULL);
}
