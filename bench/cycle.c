/*
 * bench/cycle.c - compute cost of one gyrod cycle, and of a straightforward
 * baseline, for 1, 2 and 4 independent loops (3, 6, 12 channels).
 *
 * One cycle of one loop = what src/gyrod.c does between its wake-up and the
 * send, minus the system calls: three SENSOR frames decoded and checked
 * (gyr_loop_rx), gyr_loop_step (three observers, controls, rates, and the
 * COMMAND x3, RATE, ACCEL, STATUS frames encoded).
 *
 * The baseline (baseline.c) does the same decode and encode, but advances
 * each channel's observer by integrating its continuous model (paper eq. 12)
 * with classical RK4, BASE_SUBSTEPS sub-steps per period, instead of the
 * precomputed zero-order-hold update x' = ad x + by y + bi I.  The two
 * estimates are compared over the run (reported as baseline_agreement, with
 * its bound BASE_AGREE_MAX; bench/report.py prints INVALID for a ratio whose
 * baseline exceeds it); tests/unit/test_baseline.c checks the agreement.
 *
 *   cycle time [--runs R] [--run-ms MS] [--cpu N]   ns per cycle, JSON on stdout
 *   cycle count [--cycles N]      under callgrind: one dump per measurement,
 *                                 named by CALLGRIND_DUMP_STATS_AT(label)
 *
 * The codec alone, against cantools' generated C code (cantools
 * generate_c_source on can/gyrod.dbc, generated into $(BUILD)/gen/cantools
 * at build time, never committed): the same frames each way, the three
 * SENSOR frames unpacked, decoded and range-checked, then COMMAND, RATE,
 * ACCEL and STATUS encoded and packed.  gyrod's codec rounds, saturates and
 * counts; the generated encoders only cast.
 *
 * Numbers are reported, never checked.
 */
#include <errno.h>
#include <math.h>
#include <sched.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

/* Callgrind's client requests (valgrind's header); without it the count
 * mode still runs, and says so (client_requests 0). */
#if defined(__has_include)
#if __has_include(<valgrind/callgrind.h>)
#include <valgrind/callgrind.h>
#define HAVE_CALLGRIND_H 1
#endif
#endif
#ifndef HAVE_CALLGRIND_H
#define HAVE_CALLGRIND_H 0
#define CALLGRIND_ZERO_STATS
#define CALLGRIND_DUMP_STATS_AT(label) ((void)(label))
#define RUNNING_ON_VALGRIND 0
#endif

#include "gyr_can.h"
#include "gyr_design.h"
#include "gyr_json.h"
#include "gyr_loop.h"
#include "gyr_observer.h"

#include "baseline.h"
#include "cantools/gyrod.h"

#define RING 256u          /* cycles of pre-encoded input; counters wrap with it */
#define MAX_LOOPS 4u
#define MAX_RUNS 31

static const unsigned loop_counts[] = { 1, 2, 4 };
#define N_SCALES (sizeof loop_counts / sizeof loop_counts[0])

/* Input frames of one loop: RING cycles x 3 SENSOR frames. */
static struct gyr_can_frame ring[MAX_LOOPS][RING][GYR_LOOP_CHANNELS];

struct inst {
	struct gyr_loop lp;          /* gyrod's cycle */
	struct gyr_loop_output out;
	struct base_loop base;       /* the baseline (baseline.h) */
};

static struct inst insts[MAX_LOOPS];
static volatile uint8_t sink; /* keeps results observable */

static void die(const char *what)
{
	fprintf(stderr, "bench-cycle: %s\n", what);
	exit(1);
}

static int64_t mono_ns(void)
{
	struct timespec ts;

	clock_gettime(CLOCK_MONOTONIC, &ts);
	return (int64_t)ts.tv_sec * 1000000000LL + ts.tv_nsec;
}

/* A hunting-like input: two sines per channel, different per loop.  Their
 * frequencies are whole cycles over the RING periods (1, 2 and 9 cycles in
 * 256 ms: 3.9, 7.8 and 35.2 Hz), so the input repeats without a jump: a
 * jump of gamma at the wrap is a sample gyrod's step gate rejects (the
 * baseline takes it), and the two would no longer compute the same thing. */
static void make_inputs(void)
{
	const double pi = 3.14159265358979323846, f0 = 1.0 / (RING * 1e-3);

	for (unsigned l = 0; l < MAX_LOOPS; l++)
		for (unsigned k = 0; k < RING; k++)
			for (unsigned j = 0; j < GYR_LOOP_CHANNELS; j++) {
				double t = (double)k * 1e-3;
				double ph = (double)(l * 3u + j) * 0.7;
				struct gyr_can_sensor s = {
					.tr_current_A = 2e-4 * sin(2.0 * pi * f0 * t + ph),
					.gamma_rad = 8e-3 * sin(2.0 * pi * 2.0 * f0 * t + ph) +
						     1.5e-3 * sin(2.0 * pi * 9.0 * f0 * t),
					.counter = (uint8_t)k,
				};
				if (gyr_can_encode_sensor(NULL, j, &s, &ring[l][k][j]) < 0)
					die("encode_sensor failed");
			}
}

/* Loop l from zero (both variants). */
static void inst_init(unsigned l)
{
	struct gyr_loop_config cfg;
	struct inst *in = &insts[l];
	char why[256];

	gyr_loop_config_default(&cfg);
	memset(in, 0, sizeof *in);
	if (gyr_loop_init(&in->lp, &cfg, why, sizeof why) != GYR_OK ||
	    base_loop_init(&in->base, &cfg, why, sizeof why) != 0)
		die(why);
}

static void setup(void)
{
	make_inputs();
	for (unsigned l = 0; l < MAX_LOOPS; l++)
		inst_init(l);
}

/* ---- gyrod's cycle ---- */

static void cycle_zoh(struct inst *in, unsigned l, uint64_t k)
{
	const struct gyr_can_frame *f = ring[l][k % RING];
	uint64_t now = k * 1000000u;

	for (unsigned j = 0; j < GYR_LOOP_CHANNELS; j++)
		gyr_loop_rx(&in->lp, &f[j], now);
	gyr_loop_step(&in->lp, now, &in->out);
	sink = (uint8_t)(sink ^ in->out.frames[0].data[0]);
}

/* ---- the baseline: the same cycle with the observer integrated by RK4 ---- */

static void cycle_rk4(struct inst *in, unsigned l, uint64_t k)
{
	base_loop_cycle(&in->base, ring[l][k % RING], GYR_LOOP_CHANNELS, k * 1000000u);
	sink = (uint8_t)(sink ^ in->base.frames[0].data[0] ^ (uint8_t)in->base.n_frames);
}

/* ---- the observer update alone (one channel) ---- */

static struct gyr_observer obs_zoh;
static struct base_channel obs_rk4;
static double obs_y[RING];
/* The decode part alone: three SENSOR frames into a loop of its own. */
static struct gyr_loop dec_lp;

static void obs_setup(void)
{
	struct gyr_loop *lp = &insts[0].lp;

	gyr_observer_init(&obs_zoh, &lp->ch[0].obs.d, 1.0);
	obs_rk4 = insts[0].base.bc[0];
	dec_lp = *lp;
	for (unsigned k = 0; k < RING; k++)
		obs_y[k] = 8e-3 * sin(2.0 * 3.14159265358979323846 * 5.0 * (double)k * 1e-3);
}

static void obs_step_zoh(uint64_t k)
{
	struct gyr_observer_out o;

	gyr_observer_step(&obs_zoh, obs_y[k % RING], &o);
	sink = (uint8_t)(sink ^ (o.saturated ? 1 : 0));
}

static void obs_step_rk4(uint64_t k)
{
	bool sat;

	base_observer_step(&obs_rk4, obs_y[k % RING], 1e-3, &sat);
	sink = (uint8_t)(sink ^ (sat ? 1 : 0));
}

/* ---- measurements ---- */

enum variant { V_ZOH, V_RK4, V_OBS_ZOH, V_OBS_RK4, V_DECODE, V_CODEC, V_CANTOOLS };
static const char *const variant_name[] = { "gyrod", "baseline_rk4", "observer_zoh",
					    "observer_rk4", "decode3", "codec", "cantools" };

static void decode3(uint64_t k)
{
	const struct gyr_can_frame *f = ring[0][k % RING];

	for (unsigned j = 0; j < GYR_LOOP_CHANNELS; j++)
		gyr_loop_rx(&dec_lp, &f[j], k * 1000000u);
	dec_lp.ch[0].have_sample = false;
	sink = (uint8_t)(sink ^ dec_lp.ch[0].counter);
}

/* ---- the codec alone, gyrod's and cantools' (the same frames) ---- */

static struct gyr_can_frame codec_out[4];
static uint8_t ct_out[4][8];

static void codec3(uint64_t k)
{
	const struct gyr_can_frame *f = ring[0][k % RING];
	struct gyr_can_command cmd[GYR_LOOP_CHANNELS];
	struct gyr_can_vec3 rate, accel;
	struct gyr_can_status st = { GYR_CAN_STATE_RUN, { 0, 0, 0 }, 0, 0, (uint8_t)k };
	struct gyr_can_msg m;
	unsigned bad = 0;

	for (unsigned j = 0; j < GYR_LOOP_CHANNELS; j++) {
		bad += gyr_can_decode(NULL, &f[j], &m) != 0;
		cmd[j].stator_current_A = 100.0 * m.u.sensor.gamma_rad;
		cmd[j].correction_current_A = 0.0;
		cmd[j].flags = GYR_CAN_CMD_VALID;
		cmd[j].counter = (uint8_t)k;
		rate.v[j] = 3.77 * m.u.sensor.tr_current_A;
		accel.v[j] = 1e3 * m.u.sensor.gamma_rad;
		st.ch_flags[j] = m.u.sensor.counter;
	}
	rate.counter = accel.counter = (uint8_t)k;
	st.rx_errors = bad;
	bad += gyr_can_encode_command(NULL, cmd, &codec_out[0]) != 0;
	bad += gyr_can_encode_rate(NULL, &rate, &codec_out[1]) != 0;
	bad += gyr_can_encode_accel(NULL, &accel, &codec_out[2]) != 0;
	bad += gyr_can_encode_status(NULL, &st, &codec_out[3]) != 0;
	sink = (uint8_t)(sink ^ codec_out[0].data[0] ^ codec_out[1].data[7] ^ (uint8_t)bad);
}

/* One SENSOR_j through the generated code: unpack, decode, range check. */
#define CT_SENSOR(j)                                                                     \
	do {                                                                             \
		struct gyrod_sensor_##j##_t s;                                           \
		bad += gyrod_sensor_##j##_unpack(&s, f[j].data, 8) != 0;                 \
		bad += !gyrod_sensor_##j##_tr_current_is_in_range(s.tr_current);         \
		bad += !gyrod_sensor_##j##_gamma_is_in_range(s.gamma);                   \
		bad += !gyrod_sensor_##j##_counter_is_in_range(s.counter);               \
		tr[j] = gyrod_sensor_##j##_tr_current_decode(s.tr_current);              \
		ga[j] = gyrod_sensor_##j##_gamma_decode(s.gamma);                        \
		ctr[j] = (uint8_t)gyrod_sensor_##j##_counter_decode(s.counter);          \
	} while (0)

static void cantools3(uint64_t k)
{
	const struct gyr_can_frame *f = ring[0][k % RING];
	double tr[3], ga[3];
	uint8_t ctr[3];
	unsigned bad = 0;
	struct gyrod_command_t c;
	struct gyrod_rate_t r;
	struct gyrod_accel_t a;
	struct gyrod_status_t st;

	CT_SENSOR(0);
	CT_SENSOR(1);
	CT_SENSOR(2);
	c.stator_current_0 = gyrod_command_stator_current_0_encode(100.0 * ga[0]);
	c.stator_current_1 = gyrod_command_stator_current_1_encode(100.0 * ga[1]);
	c.stator_current_2 = gyrod_command_stator_current_2_encode(100.0 * ga[2]);
	c.flags_0 = c.flags_1 = c.flags_2 = GYR_CAN_CMD_VALID;
	c.counter = (uint8_t)(k & 0x0Fu);
	r.w_xi = gyrod_rate_w_xi_encode(3.77 * tr[0]);
	r.w_eta = gyrod_rate_w_eta_encode(3.77 * tr[1]);
	r.w_zeta = gyrod_rate_w_zeta_encode(3.77 * tr[2]);
	r.counter = (uint8_t)(k & 0x0Fu);
	a.dw_xi = gyrod_accel_dw_xi_encode(1e3 * ga[0]);
	a.dw_eta = gyrod_accel_dw_eta_encode(1e3 * ga[1]);
	a.dw_zeta = gyrod_accel_dw_zeta_encode(1e3 * ga[2]);
	a.counter = (uint8_t)(k & 0x0Fu);
	st.state = GYR_CAN_STATE_RUN;
	st.ch0_flags = ctr[0];
	st.ch1_flags = ctr[1];
	st.ch2_flags = ctr[2];
	st.overruns = 0;
	st.rx_errors = (uint8_t)bad;
	st.counter = (uint8_t)k;
	bad += gyrod_command_pack(ct_out[0], &c, 8) != 8;
	bad += gyrod_rate_pack(ct_out[1], &r, 8) != 8;
	bad += gyrod_accel_pack(ct_out[2], &a, 8) != 8;
	bad += gyrod_status_pack(ct_out[3], &st, 8) != 8;
	sink = (uint8_t)(sink ^ ct_out[0][0] ^ ct_out[1][7] ^ (uint8_t)bad);
}

static uint64_t tick_of[MAX_LOOPS * 2]; /* running cycle index per (variant, loop) */

/* n cycles of variant v with nl loops. */
static void run(enum variant v, unsigned nl, uint64_t n)
{
	for (uint64_t c = 0; c < n; c++) {
		switch (v) {
		case V_ZOH:
			for (unsigned l = 0; l < nl; l++)
				cycle_zoh(&insts[l], l, tick_of[l]++);
			break;
		case V_RK4:
			for (unsigned l = 0; l < nl; l++)
				cycle_rk4(&insts[l], l, tick_of[MAX_LOOPS + l]++);
			break;
		case V_OBS_ZOH:
			obs_step_zoh(c);
			break;
		case V_OBS_RK4:
			obs_step_rk4(c);
			break;
		case V_DECODE:
			decode3(c);
			break;
		case V_CODEC:
			codec3(c);
			break;
		case V_CANTOOLS:
			cantools3(c);
			break;
		}
	}
}

/* Max |x_zoh - x_rk4| / max |x_zoh| per state over n cycles from zero,
 * loop 0, the same frames. */
static void agreement(uint64_t n, double rel[3])
{
	double dmax[3] = { 0 }, xmax[3] = { 0 };
	struct inst *in = &insts[0];

	inst_init(0);
	tick_of[0] = tick_of[MAX_LOOPS] = 0;
	for (uint64_t k = 0; k < n; k++) {
		cycle_zoh(in, 0, tick_of[0]++);
		cycle_rk4(in, 0, tick_of[MAX_LOOPS]++);
		for (unsigned r = 0; r < 3; r++) {
			double a = in->lp.ch[0].obs.x[r], b = in->base.bc[0].x[r];
			dmax[r] = fmax(dmax[r], fabs(a - b));
			xmax[r] = fmax(xmax[r], fabs(a));
		}
	}
	for (unsigned r = 0; r < 3; r++)
		rel[r] = xmax[r] > 0.0 ? dmax[r] / xmax[r] : 0.0;
}

static int cmp_double(const void *a, const void *b)
{
	double x = *(const double *)a, y = *(const double *)b;

	return (x > y) - (x < y);
}

struct series {
	enum variant v;
	unsigned nl;
	uint64_t n;         /* cycles per run */
	double ns[MAX_RUNS];
};

static double time_once(enum variant v, unsigned nl, uint64_t n)
{
	int64_t t0 = mono_ns();

	run(v, nl, n);
	return (double)(mono_ns() - t0) / (double)n;
}

static void print_series(struct gyr_json *j, const struct series *s, int runs)
{
	double sorted[MAX_RUNS];
	/* the observer series run one channel; the others whole loops */
	unsigned ch = (s->v == V_OBS_ZOH || s->v == V_OBS_RK4) ? 1u : s->nl * GYR_LOOP_CHANNELS;

	memcpy(sorted, s->ns, sizeof sorted);
	qsort(sorted, (size_t)runs, sizeof sorted[0], cmp_double);
	gyr_json_obj(j, NULL);
	gyr_json_str(j, "variant", variant_name[s->v]);
	gyr_json_u64(j, "loops", s->nl);
	gyr_json_u64(j, "channels", ch);
	gyr_json_u64(j, "cycles_per_run", s->n);
	gyr_json_i64(j, "runs", runs);
	gyr_json_numf(j, "ns_median", "%.2f", sorted[runs / 2]);
	gyr_json_numf(j, "ns_min", "%.2f", sorted[0]);
	gyr_json_numf(j, "ns_max", "%.2f", sorted[runs - 1]);
	gyr_json_end(j);
}

/* 0, or -1 if writing failed. */
static int cmd_time(int runs, double run_ms, int cpu)
{
	struct gyr_json j;
	struct series s[2 * N_SCALES + 5];
	unsigned ns = 0;
	double rel[3];

	if (cpu >= 0) {
		cpu_set_t set;
		CPU_ZERO(&set);
		CPU_SET((size_t)cpu, &set);
		if (sched_setaffinity(0, sizeof set, &set) != 0)
			fprintf(stderr, "bench-cycle: affinity %d: %s (unpinned)\n", cpu,
				strerror(errno));
	}
	for (unsigned i = 0; i < N_SCALES; i++) {
		s[ns++] = (struct series){ .v = V_ZOH, .nl = loop_counts[i] };
		s[ns++] = (struct series){ .v = V_RK4, .nl = loop_counts[i] };
	}
	s[ns++] = (struct series){ .v = V_OBS_ZOH, .nl = 1 };
	s[ns++] = (struct series){ .v = V_OBS_RK4, .nl = 1 };
	s[ns++] = (struct series){ .v = V_DECODE, .nl = 1 };
	s[ns++] = (struct series){ .v = V_CODEC, .nl = 1 };
	s[ns++] = (struct series){ .v = V_CANTOOLS, .nl = 1 };
	/* Calibrate: cycles for about run_ms per run (after a warm-up). */
	for (unsigned i = 0; i < ns; i++) {
		double est;

		run(s[i].v, s[i].nl, 2000);
		est = time_once(s[i].v, s[i].nl, 5000);
		s[i].n = (uint64_t)fmax(1000.0, run_ms * 1e6 / fmax(est, 1.0));
	}
	/* Interleaved: run r of every series, then run r + 1, so that machine
	 * noise reaches all of them alike. */
	for (int r = 0; r < runs; r++)
		for (unsigned i = 0; i < ns; i++)
			s[i].ns[r] = time_once(s[i].v, s[i].nl, s[i].n);
	agreement(3000, rel);
	gyr_json_begin(&j, stdout, true);
	gyr_json_obj(&j, NULL);
	gyr_json_str(&j, "program", "bench-cycle");
	gyr_json_str(&j, "clock", "CLOCK_MONOTONIC");
	gyr_json_u64(&j, "baseline_substeps", BASE_SUBSTEPS);
	gyr_json_arr(&j, "series");
	for (unsigned i = 0; i < ns; i++)
		print_series(&j, &s[i], runs);
	gyr_json_end(&j);
	gyr_json_obj(&j, "baseline_agreement");
	gyr_json_u64(&j, "cycles", 3000);
	gyr_json_numf(&j, "rel_err_x1", "%.3g", rel[0]);
	gyr_json_numf(&j, "rel_err_x2", "%.3g", rel[1]);
	gyr_json_numf(&j, "rel_err_x3", "%.3g", rel[2]);
	gyr_json_numf(&j, "max", "%.3g", BASE_AGREE_MAX);
	gyr_json_end(&j);
	gyr_json_u64(&j, "sink", (unsigned)sink);
	gyr_json_end(&j);
	return gyr_json_finish(&j);
}

/* Under callgrind: zero the counters, run, dump with a label; the driver
 * reads each dump's total Ir.  Outside valgrind the requests do nothing. */
/* 0, or -1 if writing failed. */
static int cmd_count(uint64_t n)
{
	struct gyr_json j;
	char label[64];

	for (unsigned i = 0; i < N_SCALES; i++) {
		for (int v = V_ZOH; v <= V_RK4; v++) {
			run((enum variant)v, loop_counts[i], 500); /* warm */
			snprintf(label, sizeof label, "%s:%u:%llu", variant_name[v], loop_counts[i],
				 (unsigned long long)n);
			CALLGRIND_ZERO_STATS;
			run((enum variant)v, loop_counts[i], n);
			CALLGRIND_DUMP_STATS_AT(label);
		}
	}
	for (int v = V_OBS_ZOH; v <= V_CANTOOLS; v++) {
		run((enum variant)v, 1, 500);
		snprintf(label, sizeof label, "%s:1:%llu", variant_name[v], (unsigned long long)n);
		CALLGRIND_ZERO_STATS;
		run((enum variant)v, 1, n);
		CALLGRIND_DUMP_STATS_AT(label);
	}
	gyr_json_begin(&j, stdout, false);
	gyr_json_obj(&j, NULL);
	gyr_json_str(&j, "program", "bench-cycle");
	gyr_json_str(&j, "mode", "count");
	gyr_json_u64(&j, "cycles", n);
	gyr_json_i64(&j, "client_requests", HAVE_CALLGRIND_H);
	gyr_json_u64(&j, "on_valgrind", (unsigned)RUNNING_ON_VALGRIND);
	gyr_json_u64(&j, "sink", (unsigned)sink);
	gyr_json_end(&j);
	return gyr_json_finish(&j);
}

static void usage(FILE *f)
{
	fprintf(f, "usage: cycle time [--runs R] [--run-ms MS] [--cpu N]\n"
		   "       cycle count [--cycles N]   (run it under valgrind --tool=callgrind)\n");
}

int main(int argc, char **argv)
{
	int runs = 7, cpu = -1;
	double run_ms = 60.0;
	uint64_t cycles = 20000;

	if (argc < 2) {
		usage(stderr);
		return 2;
	}
	for (int i = 2; i < argc; i++) {
		const char *a = argv[i], *v = i + 1 < argc ? argv[i + 1] : NULL;

		if (!v) {
			usage(stderr);
			return 2;
		}
		if (!strcmp(a, "--runs"))
			runs = atoi(v);
		else if (!strcmp(a, "--run-ms"))
			run_ms = atof(v);
		else if (!strcmp(a, "--cpu"))
			cpu = atoi(v);
		else if (!strcmp(a, "--cycles"))
			cycles = strtoull(v, NULL, 10);
		else {
			usage(stderr);
			return 2;
		}
		i++;
	}
	if (runs < 1 || runs > MAX_RUNS || !(run_ms > 0.0) || cycles < 1)
		die("bad --runs (1..31), --run-ms or --cycles");
	setup();
	obs_setup();
	if (!strcmp(argv[1], "time"))
		return cmd_time(runs, run_ms, cpu) == 0 ? 0 : 1;
	if (!strcmp(argv[1], "count"))
		return cmd_count(cycles) == 0 ? 0 : 1;
	usage(stderr);
	return 2;
}
