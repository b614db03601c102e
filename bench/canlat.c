/*
 * bench/canlat.c - latency from a SENSOR frame to the COMMAND frame that
 * answers it, both times taken by the kernel (SO_TIMESTAMPNS) on one
 * listener socket, so both come from the same clock and the same place in
 * the receive path.  Needs a CAN interface (vcan0) with gyrod, or
 * bench/canreply.c, on it.
 *
 * A transmit socket sends the stimulus (frames made with the codec); a
 * second socket, filtered to SENSOR_0 and COMMAND, sees the stimulus and
 * the reply as the bus carries them.  Latency = rx time of COMMAND minus
 * rx time of the SENSOR_0 it answers.
 *
 *   --mode sync  per stimulus SENSOR_0..2 + SYNC (one sendmmsg), then wait
 *                for COMMAND (gyrod --mode sync answers each SYNC): the
 *                reaction time.  Stimuli at --rate Hz, --count of them.
 *   --mode free  SENSOR_0..2 sets at random gaps (uniform 0.5..1.5 ms), no
 *                SYNC, for --duration s (gyrod --mode timer runs on its own
 *                clock): the age of a sample when its command goes out,
 *                which includes waiting for the next cycle.  A set
 *                overtaken by a newer one before any command is counted as
 *                superseded (gyrod uses the newest sample only).
 *
 * Prints one JSON object (percentiles in us); reports, never checks.
 */
#include <errno.h>
#include <math.h>
#include <sched.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "gyr_can.h"
#include "gyr_clock.h"
#include "gyr_json.h"
#include "gyr_socketcan.h"

#define MAX_SAMPLES 200000

static double lat_us[MAX_SAMPLES];
static unsigned n_lat;

struct opts {
	const char *iface, *label, *mode;
	unsigned count;
	double rate_hz, duration_s, timeout_ms;
	int prio;
};

static void add_sample(int64_t ns)
{
	if (n_lat < MAX_SAMPLES)
		lat_us[n_lat++] = (double)ns * 1e-3;
}

static int cmp_double(const void *a, const void *b)
{
	double x = *(const double *)a, y = *(const double *)b;

	return (x > y) - (x < y);
}

/* Nearest-rank q-quantile of the sorted samples. */
static double quantile(double q)
{
	size_t k;

	if (n_lat == 0)
		return 0.0;
	k = (size_t)ceil(q * (double)n_lat);
	if (k < 1)
		k = 1;
	if (k > n_lat)
		k = n_lat;
	return lat_us[k - 1];
}

static uint64_t rng_state = 0x9E3779B97F4A7C15ull;

static double uniform01(void)
{
	uint64_t z = (rng_state += 0x9E3779B97F4A7C15ull);

	z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
	z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
	z ^= z >> 31;
	return (double)(z >> 11) * (1.0 / 9007199254740992.0);
}

static int send_set(struct gyr_socketcan *tx, unsigned k, bool sync)
{
	struct gyr_can_frame f[4];
	unsigned n = 0;

	for (unsigned j = 0; j < GYR_CAN_CHANNELS; j++) {
		struct gyr_can_sensor s = {
			.tr_current_A = 1e-4 * sin((double)k * 0.02 + (double)j),
			.gamma_rad = 5e-3 * sin((double)k * 0.031 + (double)j),
			.counter = (uint8_t)(k & 0xFFu),
		};
		if (gyr_can_encode_sensor(NULL, j, &s, &f[n]) < 0)
			return -EINVAL;
		n++;
	}
	if (sync) {
		if (gyr_can_encode_sync(NULL, (uint8_t)(k & 0xFFu), &f[n]) < 0)
			return -EINVAL;
		n++;
	}
	return gyr_socketcan_send_many(tx, f, n, NULL) == n ? 0 : -EAGAIN;
}

/* Drain what the listener holds; sensor0_ts/cmd_ts get the rx times of the
 * last SENSOR_0 and the first COMMAND after it (-1 if none). */
struct seen {
	int64_t sensor0_ts, cmd_ts;
	unsigned sensors, superseded;
};

static void drain(struct gyr_socketcan *ls, struct seen *sn, bool free_mode)
{
	struct gyr_can_frame f;
	int64_t ts;

	for (;;) {
		int rc = gyr_socketcan_recv(ls, &f, &ts);
		if (rc == 0 || rc < 0)
			return;
		if (rc != 1)
			continue;
		if (f.id == GYR_CAN_ID_SENSOR0) {
			if (free_mode && sn->sensor0_ts >= 0)
				sn->superseded++;
			sn->sensor0_ts = ts;
			sn->sensors++;
		} else if (f.id == GYR_CAN_ID_COMMAND && sn->sensor0_ts >= 0) {
			if (free_mode) {
				add_sample(ts - sn->sensor0_ts);
				sn->sensor0_ts = -1;
			} else if (sn->cmd_ts < 0) {
				sn->cmd_ts = ts;
			}
		}
	}
}

static unsigned run_sync(const struct opts *o, struct gyr_socketcan *tx, struct gyr_socketcan *ls,
			 unsigned *lost)
{
	int64_t period = (int64_t)llround(1e9 / o->rate_hz), next = gyr_clock_mono_ns();
	unsigned warm = 20, sent = 0;

	*lost = 0;
	for (unsigned k = 0; k < o->count + warm; k++) {
		struct seen sn = { -1, -1, 0, 0 };
		int64_t deadline;

		next += period;
		gyr_clock_sleep_until(next);
		drain(ls, &sn, false); /* leftovers of the last answer */
		sn = (struct seen){ -1, -1, 0, 0 };
		if (send_set(tx, k, true) != 0) {
			(*lost)++;
			continue;
		}
		sent++;
		deadline = gyr_clock_mono_ns() + (int64_t)(o->timeout_ms * 1e6);
		while (sn.cmd_ts < 0) {
			int64_t left = deadline - gyr_clock_mono_ns();
			if (left <= 0)
				break;
			if (gyr_socketcan_wait(ls, left) > 0)
				drain(ls, &sn, false);
		}
		if (sn.cmd_ts < 0 || sn.sensor0_ts < 0) {
			if (k >= warm)
				(*lost)++;
			continue;
		}
		if (k >= warm)
			add_sample(sn.cmd_ts - sn.sensor0_ts);
		if (gyr_clock_mono_ns() > next + period)
			next = gyr_clock_mono_ns(); /* fell behind: no burst */
	}
	return sent;
}

static unsigned run_free(const struct opts *o, struct gyr_socketcan *tx, struct gyr_socketcan *ls,
			 unsigned *superseded)
{
	int64_t t0 = gyr_clock_mono_ns();
	int64_t end = t0 + (int64_t)(o->duration_s * 1e9);
	int64_t next = t0 + 1000000;
	struct seen sn = { -1, -1, 0, 0 };
	unsigned k = 0;

	for (;;) {
		int64_t now = gyr_clock_mono_ns();

		if (now >= end)
			break;
		if (now >= next) {
			if (send_set(tx, k, false) == 0)
				k++;
			next += (int64_t)((0.5 + uniform01()) * 1e6);
			if (next < now)
				next = now + (int64_t)((0.5 + uniform01()) * 1e6);
			continue;
		}
		if (gyr_socketcan_wait(ls, next - now) > 0)
			drain(ls, &sn, true);
	}
	/* answers still in flight */
	gyr_clock_sleep_until(gyr_clock_mono_ns() + 20000000);
	drain(ls, &sn, true);
	*superseded = sn.superseded;
	return k;
}

static void usage(void)
{
	fprintf(stderr, "usage: canlat [--iface IF] [--mode sync|free] [--count N] [--rate HZ]\n"
			"              [--duration S] [--timeout-ms MS] [--prio N] [--label NAME]\n");
	exit(2);
}

int main(int argc, char **argv)
{
	struct opts o = { "vcan0", "run", "sync", 1000, 500.0, 3.0, 50.0, 0 };
	uint32_t lids[2] = { GYR_CAN_ID_SENSOR0, GYR_CAN_ID_COMMAND };
	struct gyr_socketcan tx, ls;
	unsigned sent, lost = 0, superseded = 0;
	char why[256];
	double mean = 0.0;
	bool free_mode;
	struct gyr_json j;
	int rc;

	for (int i = 1; i < argc; i++) {
		const char *a = argv[i], *v = i + 1 < argc ? argv[i + 1] : NULL;
		if (!v)
			usage();
		if (!strcmp(a, "--iface"))
			o.iface = v;
		else if (!strcmp(a, "--mode"))
			o.mode = v;
		else if (!strcmp(a, "--count"))
			o.count = (unsigned)strtoul(v, NULL, 10);
		else if (!strcmp(a, "--rate"))
			o.rate_hz = atof(v);
		else if (!strcmp(a, "--duration"))
			o.duration_s = atof(v);
		else if (!strcmp(a, "--timeout-ms"))
			o.timeout_ms = atof(v);
		else if (!strcmp(a, "--prio"))
			o.prio = atoi(v);
		else if (!strcmp(a, "--label"))
			o.label = v;
		else
			usage();
		i++;
	}
	free_mode = !strcmp(o.mode, "free");
	if ((!free_mode && strcmp(o.mode, "sync")) || !(o.rate_hz > 0.0) ||
	    !(o.duration_s > 0.0) || o.count < 1)
		usage();
	if (gyr_socketcan_open(&tx, o.iface, NULL, 0, false, why, sizeof why) != 0 ||
	    gyr_socketcan_open(&ls, o.iface, lids, 2, false, why, sizeof why) != 0) {
		fprintf(stderr, "canlat: %s\n", why);
		return 1;
	}
	if (o.prio > 0) {
		struct sched_param sp = { .sched_priority = o.prio };
		if (sched_setscheduler(0, SCHED_FIFO, &sp) != 0)
			fprintf(stderr, "canlat: SCHED_FIFO %d: %s (normal scheduling)\n", o.prio,
				strerror(errno));
	}
	sent = free_mode ? run_free(&o, &tx, &ls, &superseded) : run_sync(&o, &tx, &ls, &lost);
	for (unsigned i = 0; i < n_lat; i++)
		mean += lat_us[i];
	mean = n_lat ? mean / (double)n_lat : 0.0;
	qsort(lat_us, n_lat, sizeof lat_us[0], cmp_double);
	gyr_json_begin(&j, stdout, false);
	j.num_fmt = "%.1f";
	gyr_json_obj(&j, NULL);
	gyr_json_str(&j, "program", "bench-canlat");
	gyr_json_str(&j, "label", o.label);
	gyr_json_str(&j, "mode", o.mode);
	gyr_json_str(&j, "iface", o.iface);
	gyr_json_u64(&j, "sets_sent", sent);
	gyr_json_u64(&j, "samples", n_lat);
	gyr_json_u64(&j, "lost", lost);
	gyr_json_u64(&j, "superseded", superseded);
	gyr_json_obj(&j, "latency_us");
	gyr_json_num(&j, "min", n_lat ? lat_us[0] : 0.0);
	gyr_json_num(&j, "p50", quantile(0.5));
	gyr_json_num(&j, "p90", quantile(0.9));
	gyr_json_num(&j, "p99", quantile(0.99));
	gyr_json_num(&j, "p999", quantile(0.999));
	gyr_json_num(&j, "max", n_lat ? lat_us[n_lat - 1] : 0.0);
	gyr_json_num(&j, "mean", mean);
	gyr_json_end(&j);
	gyr_json_end(&j);
	rc = gyr_json_finish(&j);
	gyr_socketcan_close(&tx);
	gyr_socketcan_close(&ls);
	return rc == 0 ? 0 : 1;
}
