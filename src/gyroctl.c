/*
 * gyroctl - design, offline simulation and protocol tool for gyrod.
 *
 *   gyroctl gains    [design options] [--rate HZ]
 *   gyroctl simulate --scenario paper [--csv FILE|-] [--plot DIR] [--force] [--rate HZ]
 *                    [--delay N | --skip N | --stride N [--step-one | --blind-coast]]
 *                    [design options]
 *                    [plant options] [--M TORQUE] [--duration S]
 *   gyroctl dbc [--config FILE]  (the DBC text of the CAN protocol, from the
 *                    codec's table; with FILE's identifiers)
 *   gyroctl log2csv LOG CHANNEL [--out FILE|-] [--force]  (one channel of an LCM log as CSV)
 *   gyroctl log2csv LOG [--all DIR [--force]]  (its channels; every channel as CSV)
 *   gyroctl evaluate [--scenario NAME|all | --sine F[:AMP] | --sweep F1:F2[:N]
 *                    [--plot DIR [--force]]] [--json] [--seed N] [--draws N]
 *                    [--no-noise] [--duration S] [--stall CH:AT_S:TICKS]
 *                    [design options] [plant options]
 *                    [--config FILE] [--set S.K=V] [--accel x3|fused]
 *                    [--fuse-order N] [--fuse-tau S] [--fuse-x3 K] [--fuse-lead L]
 *                    [--gate-noise S] [--gate-factor B] [--gate-tau S] [--gate-band HZ]
 *                    [--track-tau S]
 *                    [--log FILE [--force]]  (the CONTROL run as gyrod's LCM log,
 *                    GYROD_CONFIG first)
 *   gyroctl identify LOG [--channel J] [--json] [--config FILE]
 *                    (each motor's n/J, m/J, chi/J, M/J fitted from a gyrod log,
 *                    the model and the design they give; gyr_ident.h; the
 *                    design from --config, else the log's GYROD_CONFIG)
 *
 * Outputs (gyr_output.h): an existing file is overwritten only with --force,
 * the input never; "-" is stdout.
 *                    (rate compensation, gyr_eval.h)
 *
 * Design options set the observer's model and the design for all three
 * channels: --J --n --m --chi --T --w0
 * --observer-form paper|binomial|butterworth|itae
 * --control-form binomial|butterworth|itae.  The plant (the true motor) is
 * the paper's unless simulate / evaluate get --plant-J --plant-n --plant-m
 * --plant-chi: a model != plant is always explicit.  evaluate also takes
 * --config FILE and --set SECTION.KEY=VALUE (gyrod's keys) and the
 * compensation's --accel x3|fused --fuse-order --fuse-tau --fuse-x3.
 * Everything in the paper's units.
 */
#include <complex.h>
#include <stddef.h>
#include <errno.h>
#include <float.h>
#include <inttypes.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include <sys/stat.h>

#include <lcm/eventlog.h>

#include "gyr_can.h"
#include "gyr_config.h"
#include "gyr_configmsg.h"
#include "gyr_design.h"
#include "gyr_design_json.h"
#include "gyr_eval.h"
#include "gyr_file.h"
#include "gyr_ident.h"
#include "gyr_json.h"
#include "gyr_lcm.h"
#include "gyr_lcmcsv.h"
#include "gyr_opt.h"
#include "gyr_output.h"
#include "gyr_sim.h"
#include "gyr_telemetry.h"
#include "lcmtypes/gyrod_cycle_batch_t.h"

#define CHANNELS 3

/* A design option or the rate takes the limits gyrod's configuration
 * sets for its key (gyr_config), so that what gyroctl designs gyrod would
 * accept.  --rate 0 (the continuous loop) is gyroctl's own.  0, or -1
 * with why. */
static int check_like_gyrod(const char *section, const char *key, const char *value, double v,
			    char *why, size_t why_len)
{
	static struct gyr_config scratch;
	struct gyr_config_error e;

	if (!strcmp(key, "rate_hz") && !(v > 0.0 || v < 0.0))
		return 0;
	gyr_config_default(&scratch);
	if (gyr_config_set(&scratch, section, key, value, 0, &e) != 0) {
		snprintf(why, why_len, "%s (gyrod's [%s] %s)", e.reason, section, key);
		return -1;
	}
	return 0;
}

struct opts {
	struct gyr_sim_config sim;
	const char *scenario, *csv, *plot;
	double delay; /* simulate --delay, periods */
	double skip;  /* simulate --skip, periods */
	bool force;   /* simulate --force: overwrite existing outputs */
	bool step_one;
	const char *schedule; /* simulate --schedule FILE */
	bool blind_coast;     /* simulate --blind-coast */
};

/* A number into the double at row->off; row->data "SECTION.KEY": checked
 * as gyrod's key. */
static int opt_num(void *dst, const struct gyr_opt *row, const char *v, char *why, size_t n)
{
	char sec[16];
	const char *dot = row->data ? strchr(row->data, '.') : NULL;
	double x;

	if (gyr_opt_number(v, -DBL_MAX, DBL_MAX, &x, why, n))
		return -1;
	if (dot) {
		snprintf(sec, sizeof sec, "%.*s", (int)(dot - row->data), row->data);
		if (check_like_gyrod(sec, dot + 1, v, x, why, n))
			return -1;
	}
	*(double *)(void *)((char *)dst + row->off) = x;
	return 0;
}

static int opt_form(void *dst, const struct gyr_opt *row, const char *v, char *why, size_t n)
{
	if (gyr_form_parse(v, (enum gyr_form *)(void *)((char *)dst + row->off)) != GYR_OK) {
		snprintf(why, n, "unknown form (paper binomial butterworth itae)");
		return -1;
	}
	return 0;
}

/* --skip N / --stride N: the same member, a random or a fixed stride. */
static int opt_skip(void *dst, const struct gyr_opt *row, const char *v, char *why, size_t n)
{
	struct opts *o = dst;

	o->sim.skip_fixed = row->name[1] == 't';
	return gyr_opt_number(v, 0.0, 1000.0, &o->skip, why, n);
}

#define OFF(m) offsetof(struct opts, m)
#define DESIGN_ROWS                                                                        \
	{ "J", "X", "the observer's model: J (cN*cm*s^2)", GYR_OPT_CALL, .fn = opt_num,        \
	  .off = OFF(sim.spec.model.J), .data = "channel.J" },                                  \
	{ "n", "X", "n", GYR_OPT_CALL, .fn = opt_num, .off = OFF(sim.spec.model.n),           \
	  .data = "channel.n" },                                                                \
	{ "m", "X", "m", GYR_OPT_CALL, .fn = opt_num, .off = OFF(sim.spec.model.m),           \
	  .data = "channel.m" },                                                                \
	{ "chi", "X", "chi", GYR_OPT_CALL, .fn = opt_num, .off = OFF(sim.spec.model.chi),     \
	  .data = "channel.chi" },                                                              \
	{ "T", "S", "the control's settling time", GYR_OPT_CALL, .fn = opt_num,                \
	  .off = OFF(sim.spec.T), .data = "channel.T" },                                        \
	{ "w0", "RAD_S", "the observer's pole radius", GYR_OPT_CALL, .fn = opt_num,            \
	  .off = OFF(sim.spec.w0), .data = "channel.w0" },                                      \
	{ "observer-form", "F", "paper | binomial | butterworth | itae", GYR_OPT_CALL,          \
	  .fn = opt_form, .off = OFF(sim.spec.observer_form) },                                 \
	{ "control-form", "F", "binomial | butterworth | itae", GYR_OPT_CALL, .fn = opt_form,   \
	  .off = OFF(sim.spec.control_form) }

static const struct gyr_opt gains_opts[] = {
	DESIGN_ROWS,
	{ "rate", "HZ",
	  "also the sampled loop's poles and its delay margin\n"
	  "(periods of command delay it tolerates); 0: continuous",
	  GYR_OPT_CALL, .fn = opt_num, .off = OFF(sim.rate_hz), .data = "loop.rate_hz" },
};

static const struct gyr_opt simulate_opts[] = {
	{ "scenario", "paper", "the only offline single-motor scenario (the block's\n"
	  "scenarios run in gyrosim and gyroctl evaluate)",
	  GYR_OPT_STRING, .off = OFF(scenario) },
	{ "csv", "FILE|-", "the trajectory as CSV (-: on stdout, the summary on stderr)",
	  GYR_OPT_STRING, .off = OFF(csv) },
	{ "plot", "DIR", "plots into DIR (made if missing)", GYR_OPT_STRING, .off = OFF(plot) },
	{ "force", NULL, "overwrite existing outputs", GYR_OPT_FLAG, .off = OFF(force) },
	{ "rate", "HZ", "the sampled loop at HZ (0: continuous)", GYR_OPT_CALL, .fn = opt_num,
	  .off = OFF(sim.rate_hz), .data = "loop.rate_hz" },
	{ "delay", "N", "the motor gets each command N periods late (needs --rate)",
	  GYR_OPT_DOUBLE, .off = OFF(delay), .lo = 0.0, .hi = GYR_SIM_MAX_DELAY },
	{ "skip", "N", "each step comes a random 1..N periods after the last (a\n"
	  "loop that falls behind), the observer catching up on the periods skipped",
	  GYR_OPT_CALL, .fn = opt_skip, .excludes = "delay" },
	{ "stride", "N", "every step N periods after the last", GYR_OPT_CALL, .fn = opt_skip,
	  .excludes = "skip" },
	{ "step-one", NULL, "it steps one period whatever passed (gyrod before\n"
	  "time-true steps)", GYR_OPT_FLAG, .off = OFF(step_one), .excludes = "blind-coast" },
	{ "blind-coast", NULL, "it coasts the periods skipped and corrects once a step\n"
	  "(the earlier rule; [loop] stride_gain = false)", GYR_OPT_FLAG, .off = OFF(blind_coast) },
	{ "schedule", "FILE", "it steps at the periods listed in FILE (increasing\n"
	  "integers, e.g. the steps of a logged run); 0 A before the first",
	  GYR_OPT_STRING, .off = OFF(schedule), .excludes = "skip" },
	{ "M", "TORQUE", "the disturbance step (cN*cm)", GYR_OPT_CALL, .fn = opt_num,
	  .off = OFF(sim.M) },
	{ "i-limit", "A", "the current limit (gyrod's [loop] i_limit_A; default none)",
	  GYR_OPT_CALL, .fn = opt_num, .off = OFF(sim.i_limit), .data = "loop.i_limit_A" },
	{ "duration", "S", "simulated time", GYR_OPT_CALL, .fn = opt_num, .off = OFF(sim.duration) },
	DESIGN_ROWS,
	{ "plant-J", "X", "the plant (the true motor), the paper's unless given", GYR_OPT_CALL,
	  .fn = opt_num, .off = OFF(sim.plant.J) },
	{ "plant-n", "X", NULL, GYR_OPT_CALL, .fn = opt_num, .off = OFF(sim.plant.n) },
	{ "plant-m", "X", NULL, GYR_OPT_CALL, .fn = opt_num, .off = OFF(sim.plant.m) },
	{ "plant-chi", "X", NULL, GYR_OPT_CALL, .fn = opt_num, .off = OFF(sim.plant.chi) },
};
#undef OFF

static const struct gyr_opt_cmd gains_cmd = {
	"gyroctl gains", "[OPTIONS]",
	"The continuous design's gains and poles (and the sampled loop's with --rate), as JSON.",
	"Units are the paper's: cN*cm, s, rad, A.", gains_opts, GYR_OPT_N(gains_opts), 0, 0,
};

static const struct gyr_opt_cmd simulate_cmd = {
	"gyroctl simulate", "--scenario paper [OPTIONS]",
	"One motor and its observer offline; the summary as JSON.",
	"Existing output files are overwritten only with --force, an input never.\n"
	"Units are the paper's: cN*cm, s, rad, A.",
	simulate_opts, GYR_OPT_N(simulate_opts), 0, 0,
};

/* The options of gains and simulate.  GYR_OPT_GO, or the exit status. */
static int parse_opts(int argc, char **argv, struct opts *o, int simulate)
{
	const struct gyr_opt_cmd *cmd = simulate ? &simulate_cmd : &gains_cmd;
	int rc;

	memset(o, 0, sizeof *o);
	gyr_sim_config_default(&o->sim);
	o->sim.time_true = true;
	o->sim.seed = 1;
	rc = gyr_opt_parse(cmd, argc, argv, o, NULL);
	if (rc != GYR_OPT_GO)
		return rc == GYR_OPT_DONE ? -1 : 2;
	if (o->sim.rate_hz < 0.0)
		return gyr_opt_usage(cmd, "--rate must be >= 0");
	o->sim.time_true = !o->step_one;
	o->sim.stride_gain = !o->blind_coast;
	if (fabs(o->delay - floor(o->delay)) > 0.0 || (o->delay > 0.0 && !(o->sim.rate_hz > 0.0)))
		return gyr_opt_usage(cmd, "--delay must be an integer 0..%d and needs --rate > 0",
				     GYR_SIM_MAX_DELAY);
	o->sim.delay_ticks = (unsigned)o->delay;
	if (fabs(o->skip - floor(o->skip)) > 0.0 ||
	    (o->skip > 1.0 && (!(o->sim.rate_hz > 0.0) || o->delay > 0.0)))
		return gyr_opt_usage(cmd, "--skip must be an integer 0..1000, needs --rate > 0 and "
				     "excludes --delay");
	o->sim.skip_max = (unsigned)o->skip;
	if (o->schedule && (!(o->sim.rate_hz > 0.0) || o->delay > 0.0 || o->skip > 1.0))
		return gyr_opt_usage(cmd, "--schedule needs --rate > 0 and excludes --delay and "
				     "--stride");
	return GYR_OPT_GO;
}

/* --schedule FILE: whitespace-separated tick numbers, strictly increasing,
 * each below 2^32.  A malloc'd array into *out, or -1 with why. */
static int read_schedule(const char *path, uint32_t **out, size_t *n, char *why, size_t wn)
{
	FILE *f = fopen(path, "r");
	uint32_t *v = NULL;
	size_t cap = 0, len = 0;
	char tok[32];
	int rc = 0;

	if (!f) {
		snprintf(why, wn, "%s: %s", path, strerror(errno));
		return -1;
	}
	while (rc == 0 && fscanf(f, "%31s", tok) == 1) {
		char *end;
		unsigned long long t;

		errno = 0;
		t = strtoull(tok, &end, 10);
		if (errno || *end || tok[0] == '-' || t > UINT32_MAX) {
			snprintf(why, wn, "%s: entry %zu '%s': not a tick number", path, len + 1, tok);
			rc = -1;
		} else if (len > 0 && t <= v[len - 1]) {
			snprintf(why, wn, "%s: entry %zu (%llu): not after the one before", path,
				 len + 1, t);
			rc = -1;
		} else {
			if (len == cap) {
				size_t nc = cap ? 2 * cap : 1024;
				uint32_t *nv = realloc(v, nc * sizeof *v);

				if (!nv) {
					snprintf(why, wn, "%s: out of memory", path);
					rc = -1;
					break;
				}
				v = nv;
				cap = nc;
			}
			v[len++] = (uint32_t)t;
		}
	}
	if (rc == 0 && ferror(f)) {
		snprintf(why, wn, "%s: read error", path);
		rc = -1;
	}
	if (rc == 0 && len == 0) {
		snprintf(why, wn, "%s: no tick numbers", path);
		rc = -1;
	}
	fclose(f);
	if (rc != 0) {
		free(v);
		return -1;
	}
	*out = v;
	*n = len;
	return 0;
}

/* The stride-m loop's spectral radius per step, m = 1..64
 * (gyr_design_stride_rho), with the stride gain (gyrod's default) and with
 * the blind coast ([loop] stride_gain = false); null where it failed. */
static void stride_table(struct gyr_json *j, const struct gyr_design_spec *spec,
			 const struct gyr_discrete *d)
{
	struct gyr_discrete blind = *d;

	gyr_design_coast_strides(&blind);
	for (unsigned v = 0; v < 2; v++) {
		gyr_json_arr(j, v ? "stride_rho_blind_coast" : "stride_rho");
		for (unsigned m = 1; m <= GYR_DESIGN_MAX_STRIDE; m++) {
			double rho;

			if (gyr_design_stride_rho(spec, v ? &blind : d, m, &rho) == GYR_OK)
				gyr_json_num(j, NULL, rho);
			else
				gyr_json_null(j, NULL);
		}
		gyr_json_end(j);
	}
}

static int cmd_gains(int argc, char **argv)
{
	struct opts o;
	struct gyr_gains g;
	struct gyr_discrete d;
	char why[256];
	int rc;
	struct gyr_delay_margin dm = { 0 };
	struct gyr_json j;

	rc = parse_opts(argc, argv, &o, 0);
	if (rc != GYR_OPT_GO)
		return rc < 0 ? 0 : rc;
	rc = gyr_design_gains(&o.sim.spec, &g, why, sizeof why);
	if (rc != GYR_OK) {
		fprintf(stderr, "gyroctl: design rejected: %s\n", why);
		return 1;
	}
	if (o.sim.rate_hz > 0.0) {
		rc = gyr_design_discretize(&o.sim.spec, &g, 1.0 / o.sim.rate_hz, &d, why,
					   sizeof why);
		if (rc != GYR_OK) {
			fprintf(stderr, "gyroctl: design rejected at %g Hz: %s\n", o.sim.rate_hz,
				why);
			return 1;
		}
		if (gyr_design_delay_margin(&o.sim.spec, &d, &dm) != GYR_OK) {
			fprintf(stderr, "gyroctl: delay margin: the delay-free loop is not stable\n");
			return 1;
		}
	}
	gyr_json_begin(&j, stdout, false);
	gyr_json_obj(&j, NULL);
	gyr_json_arr(&j, "channels");
	for (unsigned ch = 0; ch < CHANNELS; ch++) {
		gyr_json_obj(&j, NULL);
		gyr_design_json(&j, &g, o.sim.rate_hz, o.sim.rate_hz > 0.0 ? &d : NULL,
				o.sim.rate_hz > 0.0 ? &dm : NULL);
		if (o.sim.rate_hz > 0.0)
			stride_table(&j, &o.sim.spec, &d);
		gyr_json_end(&j);
	}
	gyr_json_end(&j);
	gyr_json_end(&j);
	if (gyr_json_finish(&j) != 0)
		return 1;
	return 0;
}

static void csv_row(void *ctx, const struct gyr_sim_row *r)
{
	fprintf((FILE *)ctx, "%.6f,%.10g,%.10g,%.10g,%.10g,%.10g,%.10g,%.10g,%.10g\n", r->t,
		r->gamma_ol, r->gammadot_ol, r->gamma, r->gammadot, r->gamma_est, r->gammadot_est,
		r->x3_est, r->current);
}

/* gnuplot with the common settings sent; NULL after a message. */
static FILE *gnuplot_open(void)
{
	/* gnuplot writes a plot it cannot put in a file to its stdout: never ours */
	FILE *gp = popen("gnuplot >/dev/null", "w");

	if (!gp)
		fprintf(stderr, "gyroctl: cannot run gnuplot: %s\n", strerror(errno));
	else
		fputs("set terminal pngcairo size 900,540 noenhanced\n"
		      "set datafile separator ','\nset grid\nset key top right\n",
		      gp);
	return gp;
}

static int gnuplot_close(FILE *gp)
{
	int rc = pclose(gp);

	if (rc != 0) {
		fprintf(stderr, "gyroctl: gnuplot failed (status %d); is gnuplot installed?\n", rc);
		return -1;
	}
	return 0;
}

/* Fig. 2 and Fig. 3 of the paper from the CSV, with gnuplot. */
static int plot(const char *csv, const char *dir)
{
	FILE *gp = gnuplot_open();

	if (!gp)
		return -1;
	fprintf(gp,
		"set xlabel 't, s'\n"
		"set output '%s/fig2_gamma.png'\n"
		"set title 'Fig. 2: rotor hunting angle gamma (step M at t = 0)'\n"
		"set ylabel 'gamma, rad'\n"
		"plot '%s' every ::1 using 1:2 with lines dt 2 lw 2 title 'without observer', "
		"'' every ::1 using 1:4 with lines lw 2 title 'with observer and control', "
		"'' every ::1 using 1:6 with lines lw 1 title 'estimate gamma^o'\n"
		"set output '%s/fig3_gammadot.png'\n"
		"set title 'Fig. 3: rotor hunting rate gamma'' (step M at t = 0)'\n"
		"set ylabel 'gamma'', rad/s'\n"
		"plot '%s' every ::1 using 1:3 with lines dt 2 lw 2 title 'without observer', "
		"'' every ::1 using 1:5 with lines lw 2 title 'with observer and control', "
		"'' every ::1 using 1:7 with lines lw 1 title 'estimate gamma''^o'\n"
		"set output '%s/x3_estimate.png'\n"
		"set title 'Disturbance estimate X3^o against M/J'\n"
		"set ylabel 'X3, rad/s^2'\n"
		"plot '%s' every ::1 using 1:8 with lines lw 2 title 'X3 estimate'\n",
		dir, csv, dir, csv, dir, csv);
	return gnuplot_close(gp);
}

static const char *const plot_files[] = { "fig2_gamma.png", "fig3_gammadot.png",
					    "x3_estimate.png" };

/* --plot DIR: DIR exists (made here if its parent does), is writable, the
 * plots may be written there (gyr_output_check), and gnuplot can be given
 * the paths.  0, or -1 with why. */
static int prepare_plot(const char *dir, const char *csv, bool force, char *why, size_t why_len)
{
	struct stat st;
	char path[4096];

	if (strpbrk(dir, "'\n") || strpbrk(csv, "'\n")) {
		snprintf(why, why_len, "%s: a quote or newline in the path cannot be passed to "
				       "gnuplot", strpbrk(dir, "'\n") ? dir : csv);
		return -1;
	}
	if (!strcmp(csv, "-")) {
		snprintf(why, why_len, "gnuplot reads the CSV from a file, not from --csv -");
		return -1;
	}
	if (stat(dir, &st) != 0 && (errno != ENOENT || mkdir(dir, 0777) != 0)) {
		snprintf(why, why_len, "%s: %s", dir, strerror(errno));
		return -1;
	}
	if (stat(dir, &st) != 0 || !S_ISDIR(st.st_mode) || access(dir, W_OK | X_OK) != 0) {
		snprintf(why, why_len, "%s: not a writable directory", dir);
		return -1;
	}
	for (size_t i = 0; i < sizeof plot_files / sizeof plot_files[0]; i++) {
		snprintf(path, sizeof path, "%s/%s", dir, plot_files[i]);
		if (gyr_output_check(path, NULL, 0, force, why, why_len) != 0)
			return -1;
	}
	return 0;
}

static int cmd_simulate(int argc, char **argv)
{
	struct opts o;
	struct gyr_sim_summary s;
	char why[4400], csvbuf[4096];
	const char *csv;
	FILE *f = NULL;
	int rc;
	struct gyr_json j;
	uint32_t *sched = NULL;

	rc = parse_opts(argc, argv, &o, 1);
	if (rc != GYR_OPT_GO)
		return rc < 0 ? 0 : rc;
	if (!o.scenario || strcmp(o.scenario, "paper") != 0) {
		fprintf(stderr, "gyroctl: simulate needs --scenario paper (the only offline "
				"single-motor scenario; the block scenarios run in gyrosim)\n");
		return 2;
	}
	if (o.schedule && read_schedule(o.schedule, &sched, &o.sim.schedule_n, why, sizeof why) != 0) {
		fprintf(stderr, "gyroctl: simulate --schedule %s\n", why);
		return 1;
	}
	o.sim.schedule = sched;
	csv = o.csv;
	if (!csv && o.plot) {
		snprintf(csvbuf, sizeof csvbuf, "%s/paper.csv", o.plot);
		csv = csvbuf;
	}
	/* Everything that could fail is checked before anything is written. */
	if (csv && gyr_output_check(csv, NULL, 0, o.force, why, sizeof why) != 0) {
		fprintf(stderr, "gyroctl: simulate: %s\n", why);
		free(sched);
		return 1;
	}
	if (o.plot && prepare_plot(o.plot, csv, o.force, why, sizeof why) != 0) {
		fprintf(stderr, "gyroctl: simulate --plot: %s\n", why);
		free(sched);
		return 1;
	}
	if (csv) {
		f = gyr_output_open(csv, NULL, 0, o.force, why, sizeof why);
		if (!f) {
			fprintf(stderr, "gyroctl: simulate --csv: %s\n", why);
			free(sched);
			return 1;
		}
		fprintf(f, "t,gamma_ol,gammadot_ol,gamma,gammadot,gamma_est,gammadot_est,x3_est,"
			   "current\n");
	}
	rc = gyr_sim_paper(&o.sim, f ? csv_row : NULL, f, &s, why, sizeof why);
	free(sched);
	o.sim.schedule = NULL;
	if (f && gyr_output_close(f) != 0) {
		fprintf(stderr, "gyroctl: %s: write failed\n", csv);
		return 1;
	}
	if (rc != GYR_OK) {
		fprintf(stderr, "gyroctl: simulation rejected: %s\n", why);
		return 1;
	}
	/* the CSV on stdout (--csv -): the summary goes to stderr */
	gyr_json_begin(&j, f == stdout ? stderr : stdout, false);
	gyr_json_obj(&j, NULL);
	gyr_json_str(&j, "scenario", "paper");
	gyr_json_str(&j, "mode", o.sim.rate_hz > 0.0 ? "sampled" : "continuous");
	gyr_json_num(&j, "rate_hz", o.sim.rate_hz);
	gyr_json_num(&j, "peak_gamma_ol", s.peak_gamma_ol);
	gyr_json_num(&j, "peak_gamma", s.peak_gamma);
	gyr_json_num(&j, "ratio_gamma", s.ratio_gamma);
	gyr_json_num(&j, "peak_gammadot_ol", s.peak_gammadot_ol);
	gyr_json_num(&j, "peak_gammadot", s.peak_gammadot);
	gyr_json_num(&j, "ratio_gammadot", s.ratio_gammadot);
	gyr_json_num(&j, "x3_final", s.x3_final);
	gyr_json_num(&j, "settling_ol", s.settling_ol);
	gyr_json_num(&j, "settling", s.settling);
	if (o.sim.rate_hz > 0.0) {
		gyr_json_num(&j, "sampling_error", s.sampling_error);
		gyr_json_u64(&j, "delay_ticks", o.sim.delay_ticks);
		gyr_json_u64(&j, "skip_max", o.sim.skip_max);
		gyr_json_bool(&j, "skip_fixed", o.sim.skip_fixed);
		gyr_json_bool(&j, "time_true", o.sim.time_true);
		gyr_json_bool(&j, "stride_gain", o.sim.stride_gain);
		gyr_json_num(&j, "periods_per_cycle", s.periods_per_cycle);
		gyr_json_u64(&j, "schedule_steps", o.sim.schedule_n);
	}
	gyr_json_u64(&j, "rows", s.rows);
	gyr_json_end(&j);
	if (gyr_json_finish(&j) != 0)
		return 1;
	if (o.plot && plot(csv, o.plot) != 0)
		return 1;
	return 0;
}

/* dbc [--config FILE]: the DBC with the file's [can] identifiers. */
static const struct gyr_opt dbc_opts[] = {
	{ "config", "FILE", "FILE's [can] identifiers (else the defaults)", GYR_OPT_STRING,
	  .off = 0 },
};
static const struct gyr_opt_cmd dbc_cmd = {
	"gyroctl dbc", "[--config FILE]",
	"The DBC text of the CAN protocol (from the codec's table) on stdout.", NULL, dbc_opts,
	GYR_OPT_N(dbc_opts), 0, 0,
};

static int cmd_dbc(int argc, char **argv)
{
	static char buf[65536];
	static struct gyr_config cfg;
	struct gyr_config_error err;
	const struct gyr_can_ids *ids = NULL;
	const char *config = NULL;
	size_t n;
	int rc = gyr_opt_parse(&dbc_cmd, argc, argv, &config, NULL);

	if (rc != GYR_OPT_GO)
		return rc == GYR_OPT_DONE ? 0 : 2;
	if (config) {
		char why[300];
		size_t len = 0;
		char *text = gyr_file_read(config, 1u << 20, &len, why, sizeof why);

		if (!text) {
			fprintf(stderr, "gyroctl: %s\n", why);
			return 1;
		}
		gyr_config_default(&cfg);
		rc = gyr_config_parse(&cfg, text, len, &err);
		free(text);
		if (rc) {
			fprintf(stderr, "gyroctl: %s:%u: %s\n", config, err.line, err.reason);
			return 1;
		}
		if (gyr_can_ids_validate(&cfg.loop.ids) != 0) {
			fprintf(stderr, "gyroctl: %s: CAN identifiers duplicate or above 0x7FF\n",
				config);
			return 1;
		}
		ids = &cfg.loop.ids;
	}
	n = gyr_can_dbc_write_ids(ids, buf, sizeof buf);
	if (n >= sizeof buf) {
		fprintf(stderr, "gyroctl: DBC text too long (%zu)\n", n);
		return 1;
	}
	fwrite(buf, 1, n, stdout);
	return 0;
}

/* The type of an encoded message: its first 8 bytes are the type's hash. */
static const struct gyr_lcmcsv_type *type_of(const uint8_t *data, int len)
{
	uint64_t h = 0;

	if (len < 8)
		return NULL;
	for (int i = 0; i < 8; i++)
		h = (h << 8) | data[i];
	for (const struct gyr_lcmcsv_type *t = gyr_lcmcsv_types; t->name; t++)
		if ((uint64_t)t->fingerprint() == h)
			return t;
	return NULL;
}

/* The channels of a log: name, messages, the type of the first that
 * decodes (NULL: none known), whether others differ. */
#define LOG2CSV_MAX_CHANNELS 256
struct log_channel {
	char name[128];
	unsigned long messages, rows, bad;
	const struct gyr_lcmcsv_type *type;
	bool mixed;
	FILE *out;
	char path[1024];
};

static int scan_channels(const char *path, struct log_channel *ch, unsigned *n_ch)
{
	lcm_eventlog_t *log = lcm_eventlog_create(path, "r");
	lcm_eventlog_event_t *ev;
	unsigned long skipped = 0;

	*n_ch = 0;
	if (!log) {
		fprintf(stderr, "gyroctl: cannot read the LCM log %s\n", path);
		return -1;
	}
	while ((ev = lcm_eventlog_read_next_event(log)) != NULL) {
		const struct gyr_lcmcsv_type *t = type_of(ev->data, ev->datalen);
		unsigned i;

		for (i = 0; i < *n_ch && strcmp(ch[i].name, ev->channel); i++)
			;
		if (i == *n_ch) {
			if (*n_ch == LOG2CSV_MAX_CHANNELS || strlen(ev->channel) >= sizeof ch[i].name) {
				skipped++;
				lcm_eventlog_free_event(ev);
				continue;
			}
			memset(&ch[i], 0, sizeof ch[i]);
			snprintf(ch[i].name, sizeof ch[i].name, "%s", ev->channel);
			(*n_ch)++;
		}
		ch[i].messages++;
		if (t && !ch[i].type)
			ch[i].type = t;
		else if (ch[i].type && t != ch[i].type)
			ch[i].mixed = true;
		lcm_eventlog_free_event(ev);
	}
	lcm_eventlog_destroy(log);
	if (*n_ch == 0 && !skipped) {
		fprintf(stderr, "gyroctl: %s: no LCM events (empty, or not an LCM log)\n", path);
		return -1;
	}
	if (skipped)
		fprintf(stderr, "gyroctl: %lu messages on channels past %u or with names over %zu "
				"characters: not counted\n",
			skipped, LOG2CSV_MAX_CHANNELS, sizeof ch[0].name - 1);
	return 0;
}

/* gyroctl log2csv LOG: the channels, their message counts and types. */
static int list_channels(const char *path)
{
	static struct log_channel ch[LOG2CSV_MAX_CHANNELS];
	unsigned n;

	if (scan_channels(path, ch, &n))
		return 1;
	printf("channel,messages,type\n");
	for (unsigned i = 0; i < n; i++)
		printf("%s,%lu,%s%s\n", ch[i].name, ch[i].messages,
		       ch[i].type ? ch[i].type->name : "unknown", ch[i].mixed ? "+others" : "");
	return 0;
}

/* A channel name as a file name: letters, digits, '_', '-', '.' (not
 * first); anything else is not exported. */
static bool file_safe(const char *s)
{
	if (!s[0] || s[0] == '.')
		return false;
	for (; *s; s++)
		if (!((*s >= 'A' && *s <= 'Z') || (*s >= 'a' && *s <= 'z') ||
		      (*s >= '0' && *s <= '9') || *s == '_' || *s == '-' || *s == '.'))
			return false;
	return true;
}

/* gyroctl log2csv LOG --all DIR: DIR/CHANNEL.csv for every channel of a
 * known type; every output checked before any is written. */
static int export_all(const char *path, const char *dir, bool force)
{
	static struct log_channel ch[LOG2CSV_MAX_CHANNELS];
	const char *inputs[1] = { path };
	lcm_eventlog_t *log;
	lcm_eventlog_event_t *ev;
	unsigned n, files = 0;
	char why[1200];
	int rc = 0;

	if (scan_channels(path, ch, &n))
		return 1;
	if (mkdir(dir, 0777) != 0 && errno != EEXIST) {
		fprintf(stderr, "gyroctl: log2csv --all %s: %s\n", dir, strerror(errno));
		return 1;
	}
	for (unsigned i = 0; i < n; i++) {
		if (!ch[i].type)
			continue;
		if (!file_safe(ch[i].name)) {
			fprintf(stderr, "gyroctl: log2csv --all: channel '%s' is not a file name; "
					"not exported (export it alone with --out)\n",
				ch[i].name);
			ch[i].type = NULL;
			continue;
		}
		/* through a buffer of its own: the name and the path are one struct's */
		char file[sizeof ch[i].path];

		if (snprintf(file, sizeof file, "%s/%s.csv", dir, ch[i].name) >= (int)sizeof file) {
			fprintf(stderr, "gyroctl: log2csv --all %s: the path is too long\n", dir);
			return 1;
		}
		memcpy(ch[i].path, file, sizeof file);
		if (gyr_output_check(ch[i].path, inputs, 1, force, why, sizeof why)) {
			fprintf(stderr, "gyroctl: log2csv: %s\n", why);
			return 1;
		}
	}
	log = lcm_eventlog_create(path, "r");
	if (!log) {
		fprintf(stderr, "gyroctl: cannot read the LCM log %s\n", path);
		return 1;
	}
	while ((ev = lcm_eventlog_read_next_event(log)) != NULL) {
		unsigned i;

		for (i = 0; i < n && strcmp(ch[i].name, ev->channel); i++)
			;
		if (i < n && ch[i].type) {
			const struct gyr_lcmcsv_type *t = type_of(ev->data, ev->datalen);
			if (!ch[i].out) {
				ch[i].out = gyr_output_open(ch[i].path, inputs, 1, force, why,
							    sizeof why);
				if (!ch[i].out) {
					fprintf(stderr, "gyroctl: log2csv: %s\n", why);
					ch[i].type = NULL;
					rc = 1;
				} else {
					ch[i].type->header(ch[i].out);
					files++;
				}
			}
			int r = (ch[i].out && t == ch[i].type)
					? t->row(ch[i].out, ev->data, ev->datalen)
					: -1;
			if (r >= 0)
				ch[i].rows += (unsigned long)r;
			else
				ch[i].bad++;
		}
		lcm_eventlog_free_event(ev);
	}
	lcm_eventlog_destroy(log);
	for (unsigned i = 0; i < n; i++) {
		if (ch[i].out) {
			if (gyr_output_close(ch[i].out) != 0) {
				fprintf(stderr, "gyroctl: %s: write failed\n", ch[i].path);
				rc = 1;
			}
			fprintf(stderr, "gyroctl: %s: %lu rows of %s, %lu messages skipped\n",
				ch[i].path, ch[i].rows, ch[i].type->name, ch[i].bad);
		} else if (!ch[i].path[0]) {
			fprintf(stderr, "gyroctl: %s: %lu messages of no known type: not exported\n",
				ch[i].name, ch[i].messages);
		}
	}
	fprintf(stderr, "gyroctl: %u channels exported into %s\n", files, dir);
	return rc;
}

struct log2csv_opts {
	const char *out, *all;
	bool force;
};

static const struct gyr_opt log2csv_opts[] = {
	{ "out", "FILE|-", "the CSV into FILE (a new file unless --force; -: stdout,\n"
	  "the default)", GYR_OPT_STRING, .off = offsetof(struct log2csv_opts, out),
	  .excludes = "all" },
	{ "all", "DIR", "every channel of a known type into DIR/CHANNEL.csv (LOG alone)",
	  GYR_OPT_STRING, .off = offsetof(struct log2csv_opts, all) },
	{ "force", NULL, "--out or --all may overwrite existing files (never the log)",
	  GYR_OPT_FLAG, .off = offsetof(struct log2csv_opts, force) },
};
static const struct gyr_opt_cmd log2csv_cmd = {
	"gyroctl log2csv", "LOG [CHANNEL] [OPTIONS]",
	"One channel of an LCM log as CSV; with LOG alone, its channels (messages and\n"
	"type of each), or with --all DIR every channel into DIR.", NULL,
	log2csv_opts, GYR_OPT_N(log2csv_opts), 1, 2,
};

static int cmd_log2csv(int argc, char **argv)
{
	const struct gyr_lcmcsv_type *type = NULL;
	const char *out_path, *pos[2];
	lcm_eventlog_t *log;
	lcm_eventlog_event_t *ev;
	unsigned long rows = 0, bad = 0;
	bool force;
	char why[600];
	FILE *out;

	struct log2csv_opts lo = { "-", NULL, false };
	struct gyr_opt_args args;
	int rc = gyr_opt_parse(&log2csv_cmd, argc, argv, &lo, &args);

	if (rc != GYR_OPT_GO)
		return rc == GYR_OPT_DONE ? 0 : 2;
	if (args.n == 1 && lo.all)
		return export_all(args.v[0], lo.all, lo.force);
	if (args.n == 1 && gyr_opt_given(&log2csv_cmd, "out"))
		return gyr_opt_usage(&log2csv_cmd, "--out needs a CHANNEL");
	if (args.n == 1 && lo.force)
		return gyr_opt_usage(&log2csv_cmd, "--force needs --out or --all");
	if (args.n == 1)
		return list_channels(args.v[0]);
	if (lo.all)
		return gyr_opt_usage(&log2csv_cmd, "--all DIR takes LOG alone, no CHANNEL");
	if (lo.force && !gyr_opt_given(&log2csv_cmd, "out"))
		return gyr_opt_usage(&log2csv_cmd, "--force needs --out or --all");
	out_path = lo.out;
	force = lo.force;
	pos[0] = args.v[0];
	pos[1] = args.v[1];
	log = lcm_eventlog_create(pos[0], "r");
	if (!log) {
		fprintf(stderr, "gyroctl: cannot read the LCM log %s\n", pos[0]);
		return 1;
	}
	out = gyr_output_open(out_path, pos, 1, force, why, sizeof why);
	if (!out) {
		fprintf(stderr, "gyroctl: log2csv: %s\n", why);
		lcm_eventlog_destroy(log);
		return 1;
	}
	while ((ev = lcm_eventlog_read_next_event(log)) != NULL) {
		if (!strcmp(ev->channel, pos[1])) {
			const struct gyr_lcmcsv_type *t = type_of(ev->data, ev->datalen);
			if (t && !type) {
				type = t;
				type->header(out);
			}
			int r = (t && t == type) ? t->row(out, ev->data, ev->datalen) : -1;
			if (r >= 0)
				rows += (unsigned long)r;
			else
				bad++;
		}
		lcm_eventlog_free_event(ev);
	}
	lcm_eventlog_destroy(log);
	if (gyr_output_close(out) != 0) {
		fprintf(stderr, "gyroctl: %s: write failed\n", out_path);
		return 1;
	}
	fprintf(stderr, "gyroctl: %s: %lu rows of %s%s", pos[1], rows, type ? type->name : "?",
		bad ? "" : "\n");
	if (bad)
		fprintf(stderr, ", %lu messages of another or unknown type skipped\n", bad);
	if (!type) {
		fprintf(stderr, "gyroctl: no message of a known type on channel %s\n", pos[1]);
		return 1;
	}
	return 0;
}

/* ---- evaluate ---- */

static const char *const run_names[GYR_EVAL_NRUNS] = { "open", "control", "algorithmic",
							 "circuit" };
static const char *const term_names[GYR_EVAL_NTERMS] = { "e_sf", "e_cross", "e_out", "e_spin",
							  "e_h" };
static const char *const axis_names[3] = { "xi", "eta", "zeta" };

static double ratio_of(double a, double b)
{
	return b > 0.0 ? a / b : (double)NAN;
}

static void json_stat(struct gyr_json *j, const char *key, const struct gyr_eval_stat *s)
{
	gyr_json_obj(j, key);
	gyr_json_num(j, "rms", s->rms);
	gyr_json_num(j, "peak", s->peak);
	gyr_json_end(j);
}

static void json_spread(struct gyr_json *j, const char *key, const struct gyr_eval_spread *s)
{
	gyr_json_obj(j, key);
	gyr_json_num(j, "mean", s->mean);
	gyr_json_num(j, "min", s->min);
	gyr_json_num(j, "max", s->max);
	gyr_json_end(j);
}

static void json_ratio(struct gyr_json *j, const char *key, double a, double b)
{
	gyr_json_num(j, key, ratio_of(a, b));
}

static void print_json(struct gyr_json *j, const struct gyr_eval_result *r,
		       const struct gyr_eval_config *c)
{
	gyr_json_obj(j, NULL);
	gyr_json_str(j, "scenario", r->sc->name);
	gyr_json_str(j, "what", r->sc->what);
	gyr_json_num(j, "rate_hz", c->loop.rate_hz);
	gyr_json_bool(j, "noise", c->noise);
	gyr_json_u64(j, "seed", c->seed);
	gyr_json_num(j, "skip_s", c->skip_s);
	gyr_json_num(j, "track_tau_s", c->loop.comp.track_tau_s);
	gyr_json_str(j, "friction", r->sc->friction_startup ? "startup" : "config");
	gyr_json_u64(j, "samples", r->samples);
	gyr_json_str(j, "accel", c->loop.comp.accel_mode == GYR_COMP_ACCEL_X3 ? "x3" : "fused");
	gyr_json_u64(j, "fuse_order", c->loop.comp.fuse_order);
	gyr_json_num(j, "fuse_tau_s", c->loop.comp.fuse_tau_s);
	gyr_json_num(j, "fuse_x3", c->loop.comp.fuse_x3);
	gyr_json_num(j, "fuse_lead", c->loop.comp.fuse_lead);
	gyr_json_num(j, "gate_noise_rad_s", c->loop.comp.gate_noise_rad_s);
	gyr_json_num(j, "gate_factor", c->loop.comp.gate_factor);
	gyr_json_num(j, "gate_tau_s", c->loop.comp.gate_tau_s);
	gyr_json_num(j, "gate_band_hz", c->loop.comp.gate_band_hz);
	gyr_json_obj(j, "model");
	gyr_json_num(j, "J", c->loop.spec[0].model.J);
	gyr_json_num(j, "n", c->loop.spec[0].model.n);
	gyr_json_num(j, "m", c->loop.spec[0].model.m);
	gyr_json_num(j, "chi", c->loop.spec[0].model.chi);
	gyr_json_end(j);
	gyr_json_obj(j, "plant"); /* channel 0's; plant_channels: all three */
	gyr_json_num(j, "J", c->plant[0].J);
	gyr_json_num(j, "n", c->plant[0].n);
	gyr_json_num(j, "m", c->plant[0].m);
	gyr_json_num(j, "chi", c->plant[0].chi);
	gyr_json_end(j);
	gyr_json_arr(j, "plant_channels");
	for (unsigned ch = 0; ch < 3; ch++) {
		gyr_json_obj(j, NULL);
		gyr_json_num(j, "J", c->plant[ch].J);
		gyr_json_num(j, "n", c->plant[ch].n);
		gyr_json_num(j, "m", c->plant[ch].m);
		gyr_json_num(j, "chi", c->plant[ch].chi);
		gyr_json_end(j);
	}
	gyr_json_end(j);
	gyr_json_arr(j, "axes");
	for (unsigned a = 0; a < 3; a++) {
		const struct gyr_eval_stat(*e)[3] = r->rate_err;

		gyr_json_obj(j, NULL);
		gyr_json_str(j, "axis", axis_names[a]);
		json_stat(j, "rate_true", &r->rate_true[a]);
		for (unsigned k = 0; k < GYR_EVAL_NRUNS; k++) {
			char key[32];

			snprintf(key, sizeof key, "rate_err_%s", run_names[k]);
			json_stat(j, key, &e[k][a]);
		}
		gyr_json_obj(j, "ratio_rms");
		json_ratio(j, "open_control", e[0][a].rms, e[1][a].rms);
		json_ratio(j, "open_algorithmic", e[0][a].rms, e[2][a].rms);
		json_ratio(j, "control_algorithmic", e[1][a].rms, e[2][a].rms);
		json_ratio(j, "open_circuit", e[0][a].rms, e[3][a].rms);
		gyr_json_end(j);
		gyr_json_obj(j, "ratio_peak");
		json_ratio(j, "open_control", e[0][a].peak, e[1][a].peak);
		json_ratio(j, "open_algorithmic", e[0][a].peak, e[2][a].peak);
		json_ratio(j, "open_circuit", e[0][a].peak, e[3][a].peak);
		gyr_json_end(j);
		gyr_json_obj(j, "terms");
		for (unsigned q = 0; q < GYR_EVAL_NTERMS; q++) {
			gyr_json_obj(j, term_names[q]);
			for (unsigned k = 0; k < GYR_EVAL_NRUNS; k++)
				json_stat(j, run_names[k], &r->term[k][q][a]);
			gyr_json_end(j);
		}
		gyr_json_end(j);
		json_stat(j, "accel_true", &r->accel_true[a]);
		json_stat(j, "accel_err", &r->accel_err[a]);
		gyr_json_obj(j, "gammadot_peak_motor");
		gyr_json_num(j, "open", r->gammadot_peak[0][a]);
		gyr_json_num(j, "control", r->gammadot_peak[1][a]);
		gyr_json_end(j);
		gyr_json_obj(j, "friction_x3_motor");
		gyr_json_num(j, "estimate", r->friction_est[a]);
		gyr_json_num(j, "true", r->friction_true[a]);
		gyr_json_end(j);
		gyr_json_arr(j, "robustness");
		for (unsigned l = 0; l < r->n_levels; l++) {
			gyr_json_obj(j, NULL);
			gyr_json_num(j, "level", r->level[l]);
			gyr_json_u64(j, "draws", r->draws);
			gyr_json_u64(j, "failed", r->draws_failed[l]);
			json_spread(j, "open_algorithmic", &r->robust_open_algo[l][a]);
			json_spread(j, "control_algorithmic", &r->robust_ctl_algo[l][a]);
			json_spread(j, "accel_err_rms", &r->robust_accel_rms[l][a]);
			gyr_json_end(j);
		}
		gyr_json_end(j);
		gyr_json_end(j);
	}
	gyr_json_end(j);
	gyr_json_u64(j, "icorr_clamped", r->icorr_clamped);
	if (c->stall_ticks) {
		gyr_json_obj(j, "stall");
		gyr_json_u64(j, "channel", c->stall_ch);
		gyr_json_num(j, "at_s", c->stall_at_s);
		gyr_json_u64(j, "ticks", c->stall_ticks);
		gyr_json_num(j, "restart_x3_tau_s", c->loop.restart_x3_tau_s);
		gyr_json_obj(j, "after");
		gyr_json_u64(j, "samples", r->after_stall.samples);
		gyr_json_num(j, "peak_gamma", r->after_stall.peak_gamma);
		gyr_json_num(j, "rms_gamma", r->after_stall.rms_gamma);
		gyr_json_arr(j, "rate_err_rms");
		for (unsigned a = 0; a < 3; a++)
			gyr_json_num(j, NULL, r->after_stall.rate_err[a].rms);
		gyr_json_end(j);
		gyr_json_end(j);
		gyr_json_end(j);
	}
	gyr_json_end(j);
}

static void print_table(const struct gyr_eval_result *r, const struct gyr_eval_config *c)
{
	const struct gyr_comp_config *cc = &c->loop.comp;

	printf("== %s: %s (%u samples from t = %g s, %s, friction %s%s)\n", r->sc->name,
	       r->sc->what, r->samples, c->skip_s, c->noise ? "noise" : "no noise",
	       r->sc->friction_startup ? "start-up window" : "config",
	       cc->accel_mode == GYR_COMP_ACCEL_X3 && cc->track_tau_s > 0.0 ? " + tracking" : "");
	if (!strcmp(r->sc->name, "sine"))
		printf("sine: %g Hz, peak w' %g rad/s^2\n", c->sine_hz, c->sine_dw);
	if (cc->accel_mode == GYR_COMP_ACCEL_X3)
		printf("acceleration: x3 (the paper)\n");
	else
		printf("acceleration: fused, order %u, tau %g s, X3 weight %g, lead %g, gate %g x "
		       "noise %g rad/s, tau %g s, band %g Hz\n",
		       cc->fuse_order, cc->fuse_tau_s, cc->fuse_x3, cc->fuse_lead, cc->gate_factor,
		       cc->gate_noise_rad_s, cc->gate_tau_s, cc->gate_band_hz);
	printf("rate error, rad/s  rms / peak:\n");
	printf("  axis  %-19s %-19s %-19s %-19s  open/ctl open/alg ctl/alg open/circ (rms)\n",
	       "open", "control", "algorithmic", "circuit");
	for (unsigned a = 0; a < 3; a++) {
		printf("  %-5s", axis_names[a]);
		for (unsigned k = 0; k < GYR_EVAL_NRUNS; k++)
			printf(" %8.2e/%8.2e  ", r->rate_err[k][a].rms, r->rate_err[k][a].peak);
		printf(" %7.2f  %7.2f  %7.2f  %7.2f\n",
		       ratio_of(r->rate_err[0][a].rms, r->rate_err[1][a].rms),
		       ratio_of(r->rate_err[0][a].rms, r->rate_err[2][a].rms),
		       ratio_of(r->rate_err[1][a].rms, r->rate_err[2][a].rms),
		       ratio_of(r->rate_err[0][a].rms, r->rate_err[3][a].rms));
	}
	printf("error terms per gyro, rms rad/s (open, control: the term; algorithmic, circuit: "
	       "the residual):\n");
	for (unsigned q = 0; q < GYR_EVAL_NTERMS; q++) {
		if (q == GYR_EVAL_T_H)
			continue; /* H = H_nom in every scenario: e_h = 0 */
		printf("  %-8s", term_names[q]);
		for (unsigned a = 0; a < 3; a++)
			printf(" g%u %8.2e %8.2e %8.2e %8.2e |", a, r->term[0][q][a].rms,
			       r->term[1][q][a].rms, r->term[2][q][a].rms, r->term[3][q][a].rms);
		printf("\n");
	}
	printf("scale factor: peak |gamma'| open/control per motor:");
	for (unsigned j = 0; j < 3; j++)
		printf(" %.4f/%.4f (%.2fx)", r->gammadot_peak[0][j], r->gammadot_peak[1][j],
		       ratio_of(r->gammadot_peak[0][j], r->gammadot_peak[1][j]));
	printf("\n  peak e_sf open/control/algo-residual:");
	for (unsigned j = 0; j < 3; j++)
		printf(" g%u %.2e/%.2e/%.2e", j, r->term[0][0][j].peak, r->term[1][0][j].peak,
		       r->term[2][0][j].peak);
	printf("\naccel estimate (the acceleration source) vs true w', rad/s^2: "
	       "true rms / err rms / err peak\n");
	for (unsigned a = 0; a < 3; a++)
		printf("  %-5s %8.3f %8.3f %8.3f   friction M_O/J motor %u: est %.4f true %.4f\n",
		       axis_names[a], r->accel_true[a].rms, r->accel_err[a].rms,
		       r->accel_err[a].peak, a, r->friction_est[a], r->friction_true[a]);
	for (unsigned l = 0; l < r->n_levels; l++) {
		printf("robustness: model off by %g%% (%u draws, %u failed): open/alg and ctl/alg "
		       "rms ratio mean [min max], accel err rms mean\n",
		       100.0 * r->level[l], r->draws, r->draws_failed[l]);
		for (unsigned a = 0; a < 3; a++) {
			const struct gyr_eval_spread *o = &r->robust_open_algo[l][a];
			const struct gyr_eval_spread *b = &r->robust_ctl_algo[l][a];

			printf("  %-5s %7.2f [%7.2f %7.2f]   %7.2f [%7.2f %7.2f]   %8.3f\n",
			       axis_names[a], o->mean, o->min, o->max, b->mean, b->min, b->max,
			       r->robust_accel_rms[l][a].mean);
		}
	}
	if (r->icorr_clamped)
		printf("circuit: %llu correction currents clamped\n",
		       (unsigned long long)r->icorr_clamped);
	if (c->stall_ticks)
		printf("stall: sensor %u silent %u ticks from %g s (restart_x3_tau_s %g); the second "
		       "after: peak |gamma%u| %.5f rad, rms %.5f rad, rate error rms %.3e %.3e %.3e "
		       "rad/s (%u ticks)\n",
		       c->stall_ch, c->stall_ticks, c->stall_at_s, c->loop.restart_x3_tau_s,
		       c->stall_ch, r->after_stall.peak_gamma, r->after_stall.rms_gamma,
		       r->after_stall.rate_err[0].rms,
		       r->after_stall.rate_err[1].rms, r->after_stall.rate_err[2].rms,
		       r->after_stall.samples);
}

#define EVAL_MAX_SETS 64
#define SWEEP_MAX 200u

struct eval_set {
	char opt[24];
	char section[32], key[48];
	char value[GYR_CONFIG_URL_MAX];
};

struct eval_opts {
	struct gyr_eval_config *cfg;
	const char *scenario, *config, *plot, *log;
	bool json, force, sweep, no_noise;
	double sweep_f1, sweep_f2;
	unsigned sweep_n;
	struct eval_set set[EVAL_MAX_SETS];
	unsigned n_set;
};

static int add_set(struct eval_opts *o, const char *opt, const char *section, const char *key,
		   const char *value, char *why, size_t why_len)
{
	struct eval_set *s = &o->set[o->n_set];

	if (o->n_set >= EVAL_MAX_SETS || strlen(section) >= sizeof s->section ||
	    strlen(key) >= sizeof s->key || strlen(value) >= sizeof s->value) {
		snprintf(why, why_len, "too many or too long");
		return -1;
	}
	snprintf(s->opt, sizeof s->opt, "--%s", opt);
	snprintf(s->section, sizeof s->section, "%s", section);
	snprintf(s->key, sizeof s->key, "%s", key);
	snprintf(s->value, sizeof s->value, "%s", value);
	o->n_set++;
	return 0;
}

/* A design option: row->data is the configuration key "SECTION.KEY",
 * applied after --config FILE in the order given, as --set would be. */
static int opt_eval_key(void *dst, const struct gyr_opt *row, const char *v, char *why,
			size_t n)
{
	char sec[16];
	const char *dot = strchr(row->data, '.');

	snprintf(sec, sizeof sec, "%.*s", (int)(dot - row->data), row->data);
	return add_set(dst, row->name, sec, dot + 1, v, why, n);
}

/* --set SECTION.KEY=VALUE: the section is what precedes the last '.'
 * before the '=' (channel.1.T = section channel.1, key T). */
static int opt_eval_set(void *dst, const struct gyr_opt *row, const char *v, char *why,
			size_t n)
{
	char sec[32], key[48], val[GYR_CONFIG_URL_MAX];
	struct gyr_config_error err;

	(void)row;
	if (gyr_config_split_assignment(v, sec, sizeof sec, key, sizeof key, val, sizeof val,
					&err)) {
		snprintf(why, n, "%s", err.reason);
		return -1;
	}
	return add_set(dst, "set", sec, key, val, why, n);
}

/* "A[:B[:C]]": up to n numbers separated by ':' (at least one); how many, or
 * -1 with why. */
static int parse_list_sep(const char *s, char sep, double *v, int n, char *why, size_t why_len)
{
	char buf[128], *p = buf;
	int k = 0;

	if (strlen(s) >= sizeof buf) {
		snprintf(why, why_len, "too long");
		return -1;
	}
	strcpy(buf, s);
	while (p) {
		char *q = strchr(p, sep);

		if (q)
			*q++ = '\0';
		if (k == n) {
			snprintf(why, why_len, "at most %d values", n);
			return -1;
		}
		if (gyr_opt_number(p, -DBL_MAX, DBL_MAX, &v[k++], why, why_len))
			return -1;
		p = q;
	}
	return k;
}

/* F1:F2[:N] and the like. */
static int parse_list(const char *s, double *v, int n, char *why, size_t why_len)
{
	return parse_list_sep(s, ':', v, n, why, why_len);
}

/* --plant-J/-n/-m/-chi X (all three channels) or X0,X1,X2 (one each). */
static int opt_plant(void *dst, const struct gyr_opt *row, const char *v, char *why, size_t n)
{
	struct gyr_motor_params *pl = ((struct eval_opts *)dst)->cfg->plant;
	size_t off = row->data[0] == 'J' ? offsetof(struct gyr_motor_params, J)
		     : row->data[0] == 'n' ? offsetof(struct gyr_motor_params, n)
		     : row->data[0] == 'm' ? offsetof(struct gyr_motor_params, m)
					   : offsetof(struct gyr_motor_params, chi);
	double x[3];
	int k = parse_list_sep(v, ',', x, 3, why, n);

	if (k < 0)
		return -1;
	if (k == 2) {
		snprintf(why, n, "one value or three (X or X0,X1,X2)");
		return -1;
	}
	for (unsigned j = 0; j < 3; j++)
		*(double *)(void *)((char *)&pl[j] + off) = x[k == 1 ? 0 : j];
	return 0;
}

static int opt_sine(void *dst, const struct gyr_opt *row, const char *v, char *why, size_t n)
{
	struct eval_opts *o = dst;
	double fa[2] = { 0.0, o->cfg->sine_dw };

	(void)row;
	if (parse_list(v, fa, 2, why, n) < 0)
		return -1;
	o->cfg->sine_hz = fa[0];
	o->cfg->sine_dw = fa[1];
	o->scenario = "sine";
	return 0;
}

static int opt_stall(void *dst, const struct gyr_opt *row, const char *v, char *why, size_t n)
{
	struct gyr_eval_config *cfg = ((struct eval_opts *)dst)->cfg;
	double st[3] = { 0.0, 0.0, 0.0 };

	(void)row;
	if (parse_list(v, st, 3, why, n) != 3 || !(st[0] >= 0.0 && st[0] <= 2.0) ||
	    fabs(st[0] - floor(st[0])) > 0.0 || !(st[1] >= 0.0 && st[1] <= 1e6) ||
	    !(st[2] >= 1.0 && st[2] <= 1e6) || fabs(st[2] - floor(st[2])) > 0.0) {
		snprintf(why, n, "CH:AT_S:TICKS with CH 0..2, AT_S >= 0, TICKS an integer >= 1");
		return -1;
	}
	cfg->stall_ch = (unsigned)st[0];
	cfg->stall_at_s = st[1];
	cfg->stall_ticks = (unsigned)st[2];
	return 0;
}

static int opt_sweep(void *dst, const struct gyr_opt *row, const char *v, char *why, size_t n)
{
	struct eval_opts *o = dst;
	double fs[3] = { 0.0, 0.0, (double)o->sweep_n };
	int got = parse_list(v, fs, 3, why, n);

	(void)row;
	if (got < 2 || !(fs[0] > 0.0 && fs[1] > fs[0]) || fs[2] < 2.0 || fs[2] > SWEEP_MAX ||
	    fabs(fs[2] - floor(fs[2])) > 0.0) {
		snprintf(why, n, "F1:F2[:N] with 0 < F1 < F2, N an integer 2..%u", SWEEP_MAX);
		return -1;
	}
	o->sweep = true;
	o->sweep_f1 = fs[0];
	o->sweep_f2 = fs[1];
	o->sweep_n = (unsigned)fs[2];
	return 0;
}

/* --seed, --draws, --duration: row->data names the member. */
static int opt_eval_num(void *dst, const struct gyr_opt *row, const char *v, char *why,
			size_t n)
{
	struct gyr_eval_config *cfg = ((struct eval_opts *)dst)->cfg;
	double x;

	if (gyr_opt_number(v, row->lo, row->hi, &x, why, n))
		return -1;
	if (row->data[0] == 's')
		cfg->seed = (uint64_t)x;
	else if (row->data[1] == 'r')
		cfg->mc_draws = (unsigned)x;
	else
		cfg->duration_s = x;
	return 0;
}

#define OFF(m) offsetof(struct eval_opts, m)
#define EVAL_KEY(name, arg, help, key)                                                     \
	{ name, arg, help, GYR_OPT_CALL, .fn = opt_eval_key, .data = key }
static const struct gyr_opt eval_opts_table[] = {
	{ "scenario", "NAME|all", "one scenario, or all of them (all)", GYR_OPT_STRING,
	  .off = OFF(scenario), .excludes = "sine" },
	{ "sine", "F[:AMP]", "sines of F Hz, peak w' AMP (2.5 rad/s^2) on every axis",
	  GYR_OPT_CALL, .fn = opt_sine },
	{ "sweep", "F1:F2[:N]",
	  "the control/compensated ratio over N (13) log-spaced\nfrequencies", GYR_OPT_CALL,
	  .fn = opt_sweep, .excludes = "scenario" },
	{ "plot", "DIR", "with --sweep: DIR/sweep.csv and DIR/sweep.png (kept if\n"
	  "present, unless --force)", GYR_OPT_STRING, .off = OFF(plot), .needs = "sweep" },
	{ "force", NULL, "--plot or --log may overwrite its files", GYR_OPT_FLAG,
	  .off = OFF(force) },
	{ "log", "FILE", "the CONTROL run of one --scenario as gyrod's LCM log\n"
	  "(GYROD_CONFIG, then GYROD_CYCLE), for identify (a new file unless --force)",
	  GYR_OPT_STRING,
	  .off = OFF(log), .excludes = "sweep" },
	{ "json", NULL, "the results as JSON", GYR_OPT_FLAG, .off = OFF(json) },
	{ "seed", "N", "noise and Monte-Carlo seed (1)", GYR_OPT_CALL, .fn = opt_eval_num,
	  .data = "seed", .lo = 0.0, .hi = 1e15 },
	{ "draws", "N", "robustness draws per level (20)", GYR_OPT_CALL, .fn = opt_eval_num,
	  .data = "draws", .lo = 0.0, .hi = 10000.0 },
	{ "no-noise", NULL, "no measurement noise", GYR_OPT_FLAG, .off = OFF(no_noise) },
	{ "duration", "S", "simulated time (the scenario's)", GYR_OPT_CALL, .fn = opt_eval_num,
	  .data = "duration", .lo = 0.0, .hi = 1e15 },
	{ "stall", "CH:AT_S:TICKS", "sensor CH silent TICKS ticks from AT_S, and the\n"
	  "second after it measured", GYR_OPT_CALL, .fn = opt_stall },
	{ "config", "FILE", "gyrod's configuration (its design and [comp] keys)", GYR_OPT_STRING,
	  .off = OFF(config) },
	{ "set", "SECTION.KEY=VALUE", "one of gyrod's keys, after --config", GYR_OPT_CALL,
	  .fn = opt_eval_set },
	EVAL_KEY("J", "X", "the observer's model (all channels): J", "channel.J"),
	EVAL_KEY("n", "X", "n", "channel.n"),
	EVAL_KEY("m", "X", "m", "channel.m"),
	EVAL_KEY("chi", "X", "chi", "channel.chi"),
	EVAL_KEY("T", "S", "the control's settling time", "channel.T"),
	EVAL_KEY("w0", "RAD_S", "the observer's pole radius", "channel.w0"),
	EVAL_KEY("observer-form", "F", "paper | binomial | butterworth | itae",
		 "channel.observer_form"),
	EVAL_KEY("control-form", "F", "binomial | butterworth | itae", "channel.control_form"),
	EVAL_KEY("rate", "HZ", "loop rate", "loop.rate_hz"),
	EVAL_KEY("accel", "x3|fused", "the compensation's acceleration source", "comp.accel"),
	EVAL_KEY("fuse-order", "1|2", NULL, "comp.fuse_order"),
	EVAL_KEY("fuse-tau", "S", NULL, "comp.fuse_tau_s"),
	EVAL_KEY("fuse-x3", "K", NULL, "comp.fuse_x3"),
	EVAL_KEY("fuse-lead", "L", NULL, "comp.fuse_lead"),
	EVAL_KEY("gate-noise", "RAD_S", "the gate's rate noise (0: no gate)", "comp.gate_noise_rad_s"),
	EVAL_KEY("gate-factor", "B", NULL, "comp.gate_factor"),
	EVAL_KEY("gate-tau", "S", NULL, "comp.gate_tau_s"),
	EVAL_KEY("gate-band", "HZ", "the band limit (0: none)", "comp.gate_band_hz"),
	EVAL_KEY("track-tau", "S", NULL, "comp.track_tau_s"),
	{ "plant-J", "X", "the true motors, the paper's unless given", GYR_OPT_CALL,
	  .fn = opt_plant, .data = "J" },
	{ "plant-n", "X", NULL, GYR_OPT_CALL, .fn = opt_plant, .data = "n" },
	{ "plant-m", "X", NULL, GYR_OPT_CALL, .fn = opt_plant, .data = "m" },
	{ "plant-chi", "X", NULL, GYR_OPT_CALL, .fn = opt_plant, .data = "chi" },
};
#undef EVAL_KEY
#undef OFF

static const struct gyr_opt_cmd evaluate_cmd = {
	"gyroctl evaluate", "[OPTIONS]",
	"The block's closed loop offline (rate compensation, gyr_eval.h): per scenario the\n"
	"control and compensation figures, model errors, the circuit variant.",
	"Units are the paper's: cN*cm, s, rad, A.", eval_opts_table, GYR_OPT_N(eval_opts_table),
	0, 0,
};

/* GYR_OPT_GO, or -1 (help printed) / GYR_OPT_USAGE. */
static int parse_eval(int argc, char **argv, struct eval_opts *o, struct gyr_eval_config *cfg)
{
	int rc;

	memset(o, 0, sizeof *o);
	o->cfg = cfg;
	o->scenario = "all";
	o->sweep_n = 13;
	rc = gyr_opt_parse(&evaluate_cmd, argc, argv, o, NULL);
	if (rc != GYR_OPT_GO)
		return rc == GYR_OPT_DONE ? -1 : rc;
	if (o->force && !o->plot && !o->log)
		return gyr_opt_usage(&evaluate_cmd, "--force needs --plot or --log");
	if (o->no_noise)
		cfg->noise = false;
	return GYR_OPT_GO;
}

/* The whole of a small text file into buf; its length, or -1 after a message. */
static long read_text(const char *path, char *buf, size_t cap)
{
	FILE *f = fopen(path, "rb");
	size_t n;

	if (!f) {
		fprintf(stderr, "gyroctl: %s: %s\n", path, strerror(errno));
		return -1;
	}
	n = fread(buf, 1, cap, f);
	if (ferror(f) || n == cap) {
		fprintf(stderr, "gyroctl: %s: %s\n", path, ferror(f) ? "read error" : "too large");
		fclose(f);
		return -1;
	}
	fclose(f);
	return (long)n;
}

/* Defaults, --config FILE, then the design options and --set in order;
 * the designs checked as gyrod checks them.  0 or -1 after a message. */
/* The design evaluate ran, for the GYROD_CONFIG that --log writes first:
 * the file's text as read, the options as "section.key=value" lines in the
 * order applied, the finished configuration and its designs. */
static struct {
	struct gyr_config c;
	struct gyr_discrete d[GYR_LOOP_CHANNELS];
	char text[1u << 20];
	char overrides[EVAL_MAX_SETS * sizeof(struct eval_set)];
} eval_used;

static int eval_design(const struct eval_opts *o, struct gyr_eval_config *cfg)
{
	static struct gyr_config c;
	char *text = eval_used.text;
	struct gyr_config_error err;
	size_t ov = 0;

	gyr_config_default(&c);
	text[0] = '\0';
	if (o->config) {
		long n = read_text(o->config, text, sizeof eval_used.text);

		if (n < 0)
			return -1;
		text[n] = '\0';
		if (gyr_config_parse(&c, text, (size_t)n, &err)) {
			fprintf(stderr, "gyroctl: %s:%u: %s\n", o->config, err.line, err.reason);
			return -1;
		}
	}
	for (unsigned i = 0; i < o->n_set; i++) {
		const struct eval_set *s = &o->set[i];

		if (gyr_config_set(&c, s->section, s->key, s->value, 0, &err)) {
			fprintf(stderr, "gyroctl: evaluate: %s %s.%s=%s: %s\n", s->opt, s->section,
				s->key, s->value, err.reason);
			return -1;
		}
		int w = snprintf(eval_used.overrides + ov, sizeof eval_used.overrides - ov,
				 "%s.%s=%s\n", s->section, s->key, s->value);
		if (w < 0 || (size_t)w >= sizeof eval_used.overrides - ov) {
			fprintf(stderr, "gyroctl: evaluate: too many or too long design options\n");
			return -1;
		}
		ov += (size_t)w;
	}
	eval_used.overrides[ov] = '\0';
	if (gyr_config_finish(&c, eval_used.d, &err)) {
		/* the overrides are numbered from 1 in the order applied above */
		if (err.set >= 1 && err.set <= o->n_set)
			fprintf(stderr, "gyroctl: evaluate: %s %s.%s=%s: %s\n",
				o->set[err.set - 1].opt, o->set[err.set - 1].section,
				o->set[err.set - 1].key, o->set[err.set - 1].value, err.reason);
		else if (o->config && err.line)
			fprintf(stderr, "gyroctl: %s:%u: %s\n", o->config, err.line, err.reason);
		else
			fprintf(stderr, "gyroctl: evaluate: %s\n", err.reason);
		return -1;
	}
	eval_used.c = c;
	cfg->loop = c.loop;
	return 0;
}

static bool exists(const char *path)
{
	FILE *f = fopen(path, "rb");

	if (f)
		fclose(f);
	return f != NULL;
}

/* The sweep's plot files DIR/sweep.csv and DIR/sweep.png (DIR made if
 * missing, its parent must exist): an existing one is
 * kept unless --force (checked before the sweep runs, and the CSV opened
 * exclusively).  0 or -1 after a message. */
static int sweep_paths(const char *dir, bool force, char *csv, char *png, size_t len)
{
	if ((size_t)snprintf(csv, len, "%s/sweep.csv", dir) >= len ||
	    (size_t)snprintf(png, len, "%s/sweep.png", dir) >= len) {
		fprintf(stderr, "gyroctl: --plot: directory name too long\n");
		return -1;
	}
	if (mkdir(dir, 0777) != 0 && errno != EEXIST) {
		fprintf(stderr, "gyroctl: %s: %s\n", dir, strerror(errno));
		return -1;
	}
	if (!force && (exists(csv) || exists(png))) {
		fprintf(stderr, "gyroctl: %s or %s exists; not overwritten (use --force)\n", csv,
			png);
		return -1;
	}
	return 0;
}

static int sweep_plot(const char *csv, const char *png, bool force, const double *f,
		      double (*ratio)[3], unsigned n)
{
	FILE *out, *gp;

	out = fopen(csv, force ? "w" : "wx");
	if (!out) {
		fprintf(stderr, "gyroctl: %s: %s\n", csv, strerror(errno));
		return -1;
	}
	fprintf(out, "f_hz,ratio_xi,ratio_eta,ratio_zeta\n");
	for (unsigned i = 0; i < n; i++)
		fprintf(out, "%.6g,%.6g,%.6g,%.6g\n", f[i], ratio[i][0], ratio[i][1], ratio[i][2]);
	if (fclose(out) != 0) {
		fprintf(stderr, "gyroctl: %s: write failed\n", csv);
		return -1;
	}
	gp = gnuplot_open();
	if (!gp)
		return -1;
	fprintf(gp,
		"set logscale xy\nset xlabel 'sine frequency, Hz'\n"
		"set ylabel 'rate error rms: control / compensated'\n"
		"set title 'Compensation gain against frequency (peak w'' per axis as given)'\n"
		"set output '%s'\n"
		"plot '%s' every ::1 using 1:2 with linespoints title 'xi', "
		"'' every ::1 using 1:3 with linespoints title 'eta', "
		"'' every ::1 using 1:4 with linespoints title 'zeta', 1 with lines dt 2 "
		"title '1', 2 with lines dt 3 title '2'\n",
		png, csv);
	return gnuplot_close(gp);
}

/* Control / compensated rate-error ratio against frequency. */
static int eval_sweep(const struct eval_opts *o, struct gyr_eval_config *cfg,
		      struct gyr_eval_result *res)
{
	static double f[SWEEP_MAX], ratio[SWEEP_MAX][3];
	static char csv[4096], png[4096];
	double worst = INFINITY, band_lo = NAN, band_hi = NAN;
	char why[256];
	struct gyr_json j;

	if (o->plot && sweep_paths(o->plot, o->force, csv, png, sizeof csv))
		return 1;
	gyr_json_begin(&j, stdout, false);
	j.num_fmt = "%.6g";

	if (!gyr_opt_given(&evaluate_cmd, "draws"))
		cfg->mc_draws = 0;
	cfg->circuit = false;
	if (!o->json)
		printf("sweep: peak w' %g rad/s^2 per axis, %u points from %g to %g Hz\n"
		       "  f_hz      ctl/alg rms ratio  xi      eta     zeta    min\n",
		       cfg->sine_dw, o->sweep_n, o->sweep_f1, o->sweep_f2);
	else {
		gyr_json_obj(&j, NULL);
		gyr_json_obj(&j, "sweep");
		gyr_json_num(&j, "sine_dw", cfg->sine_dw);
		gyr_json_arr(&j, "points");
	}
	for (unsigned i = 0; i < o->sweep_n; i++) {
		double m = INFINITY;

		f[i] = o->sweep_f1 *
		       pow(o->sweep_f2 / o->sweep_f1, (double)i / (double)(o->sweep_n - 1));
		cfg->sine_hz = f[i];
		if (gyr_eval_run(cfg, "sine", res, why, sizeof why) != GYR_EVAL_OK) {
			fprintf(stderr, "gyroctl: evaluate --sweep at %g Hz: %s\n", f[i], why);
			return 1;
		}
		for (unsigned a = 0; a < 3; a++) {
			ratio[i][a] = ratio_of(res->rate_err[GYR_EVAL_CONTROL][a].rms,
					       res->rate_err[GYR_EVAL_ALGO][a].rms);
			m = fmin(m, ratio[i][a]);
		}
		worst = fmin(worst, m);
		if (m >= 2.0) {
			if (isnan(band_lo))
				band_lo = f[i];
			band_hi = f[i];
		}
		if (o->json) {
			gyr_json_obj(&j, NULL);
			gyr_json_num(&j, "f_hz", f[i]);
			gyr_json_arr(&j, "ratio");
			for (unsigned a = 0; a < 3; a++)
				gyr_json_num(&j, NULL, ratio[i][a]);
			gyr_json_end(&j);
			gyr_json_end(&j);
		} else
			printf("  %-9.4g %24.3f %7.3f %7.3f %7.3f\n", f[i], ratio[i][0], ratio[i][1],
			       ratio[i][2], m);
		fflush(stdout);
	}
	if (o->json) {
		gyr_json_end(&j);
		gyr_json_num(&j, "min_ratio", worst);
		gyr_json_arr(&j, "band_2x_hz");
		gyr_json_num(&j, NULL, band_lo);
		gyr_json_num(&j, NULL, band_hi);
		gyr_json_end(&j);
		gyr_json_end(&j);
		gyr_json_end(&j);
		if (gyr_json_finish(&j) != 0)
			return 1;
	} else {
		printf("minimum ratio %.3f; ratio >= 2 on every axis ", worst);
		if (isnan(band_lo))
			printf("at no point\n");
		else
			printf("from %.4g to %.4g Hz (the points of the sweep)\n", band_lo, band_hi);
	}
	if (o->plot && sweep_plot(csv, png, o->force, f, ratio, o->sweep_n) != 0)
		return 1;
	return 0;
}

/* evaluate --log FILE: the design as GYROD_CONFIG, then the CONTROL run's
 * cycles as gyrod logs them (GYROD_CYCLE batches of LOG_BATCH), for
 * gyroctl identify offline. */
#define LOG_BATCH 10
struct eval_log {
	lcm_eventlog_t *log;
	struct gyr_telemetry t;
	gyrod_cycle_t cycle[LOG_BATCH];
	int n;
	int64_t period_ns, eventnum;
	bool failed;
};

static void eval_log_flush(struct eval_log *l)
{
	static uint8_t buf[LOG_BATCH * GYR_LCM_SLOT_BYTES];
	gyrod_cycle_batch_t b;
	lcm_eventlog_event_t ev;
	int len;

	if (l->n == 0)
		return;
	b.utime = l->cycle[l->n - 1].utime;
	b.n = l->n;
	b.cycle = l->cycle;
	len = gyrod_cycle_batch_t_encode(buf, 0, (int)sizeof buf, &b);
	l->n = 0;
	if (len < 0) {
		l->failed = true;
		return;
	}
	memset(&ev, 0, sizeof ev);
	ev.eventnum = l->eventnum++;
	ev.timestamp = b.utime;
	ev.channellen = (int32_t)strlen(GYR_LCM_CH_CYCLE);
	ev.channel = (char *)GYR_LCM_CH_CYCLE;
	ev.datalen = len;
	ev.data = buf;
	if (lcm_eventlog_write_event(l->log, &ev) != 0)
		l->failed = true;
}

/* The log's first event, as gyrod's own log has it: GYROD_CONFIG (seq 0,
 * utime 0 like the cycles' clock), the design evaluate ran, so identify
 * reads the model's J, the rate and FD from it.  0, or -1 after a message. */
static int eval_log_config(struct eval_log *l, const char *config)
{
	gyrod_config_t m;
	lcm_eventlog_event_t ev;
	unsigned char *buf;
	size_t len;
	int rc;

	gyr_configmsg_fill(&m, &eval_used.c, eval_used.d, 0, 0, GYR_VERSION,
			   config ? config : "built-in defaults", eval_used.text,
			   eval_used.overrides);
	buf = gyr_configmsg_encode(&m, &len);
	if (!buf) {
		fprintf(stderr, "gyroctl: evaluate: --log: cannot encode %s\n",
			GYR_CONFIGMSG_CHANNEL);
		return -1;
	}
	memset(&ev, 0, sizeof ev);
	ev.eventnum = l->eventnum++;
	ev.timestamp = 0;
	ev.channellen = (int32_t)strlen(GYR_CONFIGMSG_CHANNEL);
	ev.channel = (char *)GYR_CONFIGMSG_CHANNEL;
	ev.datalen = (int32_t)len;
	ev.data = buf;
	rc = lcm_eventlog_write_event(l->log, &ev);
	free(buf);
	return rc == 0 ? 0 : -1;
}

static void eval_log_tick(void *ctx, const struct gyr_loop_output *out)
{
	struct eval_log *l = ctx;
	int64_t utime = (int64_t)out->tick * l->period_ns / 1000;

	gyr_telemetry_fill_cycle(&l->t, out, utime);
	memset(&l->t.timing, 0, sizeof l->t.timing);
	l->t.timing.utime = utime;
	l->t.timing.tick = (int64_t)out->tick;
	l->t.timing.period_ns = l->period_ns;
	l->t.timing.nominal_period_ns = l->period_ns;
	l->t.timing.cycles = (int64_t)out->tick + 1;
	gyr_telemetry_fill_aggregate(&l->t);
	l->cycle[l->n++] = l->t.cycle;
	if (l->n == LOG_BATCH)
		eval_log_flush(l);
}

static int cmd_evaluate(int argc, char **argv)
{
	static struct eval_log elog;
	static struct gyr_eval_result res;
	static struct eval_opts o;
	struct gyr_eval_config cfg;
	char why[256];
	struct gyr_json j;

	gyr_eval_config_default(&cfg);
	int rc = parse_eval(argc, argv, &o, &cfg);

	if (rc != GYR_OPT_GO)
		return rc < 0 ? 0 : rc;
	if (eval_design(&o, &cfg))
		return 2;
	if (cfg.duration_s > 0.0 && cfg.duration_s < cfg.skip_s) {
		fprintf(stderr, "gyroctl: evaluate: --duration %g s ends before the statistics "
				"start at %g s: no sample would be evaluated\n",
			cfg.duration_s, cfg.skip_s);
		return 2;
	}
	if (o.sweep)
		return eval_sweep(&o, &cfg, &res);
	if (o.log) {
		if (!strcmp(o.scenario, "all")) {
			fprintf(stderr, "gyroctl: evaluate: --log needs one --scenario\n");
			return 2;
		}
		if (gyr_output_check(o.log, NULL, 0, o.force, why, sizeof why) != 0 ||
		    !strcmp(o.log, "-")) {
			fprintf(stderr, "gyroctl: evaluate: --log: %s\n",
				strcmp(o.log, "-") ? why : "a log goes to a file, not stdout");
			return 2;
		}
		elog.log = lcm_eventlog_create(o.log, "w");
		if (!elog.log) {
			fprintf(stderr, "gyroctl: evaluate: cannot write %s\n", o.log);
			return 1;
		}
		elog.period_ns = (int64_t)llround(1e9 / cfg.loop.rate_hz);
		if (eval_log_config(&elog, o.config) != 0) {
			fprintf(stderr, "gyroctl: evaluate: writing %s failed\n", o.log);
			lcm_eventlog_destroy(elog.log);
			return 1;
		}
		cfg.tick_fn = eval_log_tick;
		cfg.tick_ctx = &elog;
	}
	if (strcmp(o.scenario, "all") != 0 && strcmp(o.scenario, "sine") != 0 &&
	    !gyr_eval_scenario_find(o.scenario)) {
		fprintf(stderr, "gyroctl: evaluate: unknown scenario '%s'; one of:", o.scenario);
		for (unsigned i = 0; i < gyr_eval_scenario_count(); i++)
			fprintf(stderr, " %s", gyr_eval_scenario_at(i)->name);
		fprintf(stderr, " all (or --sine F[:AMP])\n");
		return 2;
	}
	gyr_json_begin(&j, stdout, false);
	j.num_fmt = "%.6g";
	if (o.json) {
		gyr_json_obj(&j, NULL);
		gyr_json_arr(&j, "scenarios");
	}
	for (unsigned i = 0; i <= gyr_eval_scenario_count(); i++) {
		const char *name = i < gyr_eval_scenario_count() ? gyr_eval_scenario_at(i)->name
								: "sine";

		if (strcmp(o.scenario, "all") ? strcmp(o.scenario, name) != 0
					      : i == gyr_eval_scenario_count())
			continue;
		if (gyr_eval_run(&cfg, name, &res, why, sizeof why) != GYR_EVAL_OK) {
			fprintf(stderr, "gyroctl: evaluate %s: %s\n", name, why);
			return 1;
		}
		if (res.samples == 0) {
			fprintf(stderr, "gyroctl: evaluate %s: no sample after t = %g s (the "
					"statistics' start): nothing evaluated; a longer --duration\n",
				name, cfg.skip_s);
			return 1;
		}
		if (o.json) {
			print_json(&j, &res, &cfg);
		} else {
			print_table(&res, &cfg);
		}
		fflush(stdout);
	}
	if (o.json) {
		gyr_json_end(&j);
		gyr_json_end(&j);
		if (gyr_json_finish(&j) != 0)
			return 1;
	}
	if (elog.log) {
		eval_log_flush(&elog);
		lcm_eventlog_destroy(elog.log);
		if (elog.failed) {
			fprintf(stderr, "gyroctl: evaluate: writing %s failed\n", o.log);
			return 1;
		}
	}
	return 0;
}

/* ------------------------------------------------------------------ */
/* identify: fit each motor's ratios to J from a gyrod log             */

/* One channel's data from the log, per tick of the longest run of
 * consecutive ticks that each advanced one period. */
struct ident_log {
	double *gamma[CHANNELS], *current[CHANNELS];
	int64_t *tick;
	size_t n, cap;
	int64_t nominal_ns;
	size_t cycles, stale[CHANNELS];
	size_t *run, runs, run_cap;    /* each run's first index */
	bool saw_excite;               /* a cycle flagged GYR_CAN_CH_EXCITE */
	bool fd;                       /* the commands went in COMMAND_FD */
};

/* The currents as the motor got them: through the COMMAND frame's
 * quantisation (4e-5 A classic), as the log holds the unquantised ones. */
static void ident_as_sent(bool fd, const double in[CHANNELS], double out[CHANNELS])
{
	struct gyr_can_command cmd[GYR_CAN_CHANNELS];
	struct gyr_can_frame f;
	struct gyr_can_msg msg;
	double ic[CHANNELS];

	memset(cmd, 0, sizeof cmd);
	for (unsigned j = 0; j < CHANNELS; j++) {
		cmd[j].stator_current_A = in[j];
		out[j] = in[j];
	}
	if ((fd ? gyr_can_encode_command_fd(NULL, cmd, &f) : gyr_can_encode_command(NULL, cmd, &f)) <
		    0 ||
	    gyr_can_decode(NULL, &f, &msg) != 0)
		return; /* beyond the frame's range: as logged */
	gyr_can_msg_currents(&msg, out, ic);
}

static int ident_push(struct ident_log *l, const gyrod_cycle_t *c)
{
	if (l->n == l->cap) {
		size_t cap = l->cap ? 2 * l->cap : 16384;
		int64_t *t = realloc(l->tick, cap * sizeof *t);

		if (!t)
			return -1;
		l->tick = t;
		for (unsigned j = 0; j < CHANNELS; j++) {
			double *g = realloc(l->gamma[j], cap * sizeof *g);
			double *i;

			if (!g)
				return -1;
			l->gamma[j] = g;
			i = realloc(l->current[j], cap * sizeof *i);
			if (!i)
				return -1;
			l->current[j] = i;
		}
		l->cap = cap;
	}
	double sent[CHANNELS];

	ident_as_sent(l->fd, c->observer.current, sent);
	l->tick[l->n] = c->tick;
	for (unsigned j = 0; j < CHANNELS; j++) {
		bool ok = c->raw.fresh[j] && isfinite(c->raw.gamma[j]);

		l->gamma[j][l->n] = ok ? c->raw.gamma[j] : (double)NAN;
		l->current[j][l->n] = sent[j];
		if (!ok)
			l->stale[j]++;
		if (c->raw.ch_flags[j] & GYR_CAN_CH_EXCITE)
			l->saw_excite = true;
	}
	l->n++;
	return 0;
}

/* A new run starts at cycle c (not the tick after the last, or the loop
 * advanced more than one period). */
static int ident_run_start(struct ident_log *l)
{
	if (l->runs == l->run_cap) {
		size_t cap = l->run_cap ? 2 * l->run_cap : 64;
		size_t *r = realloc(l->run, cap * sizeof *r);

		if (!r)
			return -1;
		l->run = r;
		l->run_cap = cap;
	}
	l->run[l->runs++] = l->n;
	return 0;
}

static int ident_cycle(struct ident_log *l, const gyrod_cycle_t *c, int64_t *last)
{
	if (!l->nominal_ns)
		l->nominal_ns = c->timing.nominal_period_ns;
	if ((l->n == 0 || c->tick != *last + 1 || c->raw.periods != 1) && ident_run_start(l) != 0)
		return -1;
	*last = c->tick;
	l->cycles++;
	return ident_push(l, c);
}

/* Read every GYROD_CYCLE cycle of path, split into runs of consecutive
 * ticks (one period each; a log loses batches).  0, or -1 after a message. */
static int ident_read(const char *path, struct ident_log *l)
{
	lcm_eventlog_t *log = lcm_eventlog_create(path, "r");
	lcm_eventlog_event_t *ev;
	int64_t last = 0;
	int rc = 0;

	if (!log) {
		fprintf(stderr, "gyroctl: identify: cannot read the LCM log %s\n", path);
		return -1;
	}
	while (rc == 0 && (ev = lcm_eventlog_read_next_event(log)) != NULL) {
		if (!strcmp(ev->channel, GYR_LCM_CH_CYCLE)) {
			gyrod_cycle_batch_t b;
			gyrod_cycle_t one;

			if (gyrod_cycle_batch_t_decode(ev->data, 0, ev->datalen, &b) >= 0) {
				for (int i = 0; rc == 0 && i < b.n; i++)
					rc = ident_cycle(l, &b.cycle[i], &last);
				gyrod_cycle_batch_t_decode_cleanup(&b);
			} else if (gyrod_cycle_t_decode(ev->data, 0, ev->datalen, &one) >= 0) {
				rc = ident_cycle(l, &one, &last);
				gyrod_cycle_t_decode_cleanup(&one);
			}
		}
		lcm_eventlog_free_event(ev);
	}
	lcm_eventlog_destroy(log);
	if (rc != 0) {
		fprintf(stderr, "gyroctl: identify: out of memory\n");
		return -1;
	}
	if (l->n == 0) {
		fprintf(stderr, "gyroctl: identify: no %s cycle in %s\n", GYR_LCM_CH_CYCLE, path);
		return -1;
	}
	return 0;
}

static void ident_free(struct ident_log *l)
{
	free(l->run);
	free(l->tick);
	for (unsigned j = 0; j < CHANNELS; j++) {
		free(l->gamma[j]);
		free(l->current[j]);
	}
}

static const char *const ident_names[GYR_IDENT_NP] = { "n/J", "m/J", "chi/J", "M/J",
							"gamma0", "gammadot0" };
static const char *const ident_keys[GYR_IDENT_NP] = { "n_J", "m_J", "chi_J", "M_J",
						       "gamma0", "gammadot0" };
static const char *const ident_units[GYR_IDENT_NP] = { "1/s", "1/s^2", "rad/(s^2 A)",
							"rad/s^2", "rad", "rad/s" };

struct identify_opts {
	int channel;
	bool json;
	const char *config;
};

static int opt_channel(void *dst, const struct gyr_opt *row, const char *v, char *why, size_t n)
{
	uint64_t ch;

	(void)row;
	if (gyr_opt_integer(v, 0, CHANNELS - 1, &ch, why, n))
		return -1;
	((struct identify_opts *)dst)->channel = (int)ch;
	return 0;
}

static const struct gyr_opt identify_opts[] = {
	{ "channel", "J", "fit channel J only (0, 1 or 2; all by default)", GYR_OPT_CALL,
	  .fn = opt_channel },
	{ "json", NULL, "the result as JSON", GYR_OPT_FLAG,
	  .off = offsetof(struct identify_opts, json) },
	{ "config", "FILE",
	  "gyrod's configuration: the model's J, the rate, FD (default: the log's GYROD_CONFIG, "
	  "else the built-in defaults)", GYR_OPT_STRING,
	  .off = offsetof(struct identify_opts, config) },
};
static const struct gyr_opt_cmd identify_cmd = {
	"gyroctl identify", "LOG [OPTIONS]",
	"Each motor's n/J, m/J, chi/J and load M/J fitted from a gyrod log's GYROD_CYCLE\n"
	"(gamma and the applied current; only ratios to J are identifiable): 95 % intervals,\n"
	"the residual, a warning when the motor is not excited enough, the model at the\n"
	"configured J (INI and --set lines), its gains and poles.",
	NULL, identify_opts, GYR_OPT_N(identify_opts), 1, 1,
};

/* Where identify's design came from: --config FILE (it wins), else the
 * log's first GYROD_CONFIG (gyrod's own log, lcm-logger's of its traffic,
 * evaluate --log), else the built-in defaults. */
struct ident_design {
	enum { IDENT_FROM_DEFAULTS, IDENT_FROM_CONFIG, IDENT_FROM_LOG } from;
	char source[512];     /* the file, or the log's message's source */
	char version[64];     /* the logging gyrod's (from the log) */
	int seq;              /* the message's (from the log) */
	unsigned in_log;      /* GYROD_CONFIG messages in the log */
	char differs[300];    /* from the log: the logged gains and poles differ ("" same) */
};

static const char *const ident_from_names[] = { "defaults", "config", "log" };

/* c: the design identify fits around and designs with.  0, or the exit
 * status after a message. */
static int ident_design(const char *config, const char *path, struct gyr_config *c,
			struct ident_design *o)
{
	static char text[1u << 20];
	struct gyr_discrete d[GYR_LOOP_CHANNELS];
	struct gyr_config_error err;
	gyrod_config_t m;
	char why[300];
	int found;

	memset(o, 0, sizeof *o);
	gyr_config_default(c);
	found = gyr_configmsg_find(path, &m, &o->in_log);
	if (found <= 0)
		o->in_log = 0; /* none, or unreadable: ident_read says why */
	if (config) {
		long n = read_text(config, text, sizeof text);

		o->from = IDENT_FROM_CONFIG;
		snprintf(o->source, sizeof o->source, "%s", config);
		if (found > 0)
			gyrod_config_t_decode_cleanup(&m);
		if (n < 0)
			return 2;
		if (gyr_config_parse(c, text, (size_t)n, &err)) {
			fprintf(stderr, "gyroctl: %s:%u: %s\n", config, err.line, err.reason);
			return 2;
		}
		if (gyr_config_finish(c, NULL, &err)) {
			fprintf(stderr, "gyroctl: identify: %s\n", err.reason);
			return 2;
		}
		return 0;
	}
	if (found <= 0) {
		if (gyr_config_finish(c, NULL, &err)) {
			fprintf(stderr, "gyroctl: identify: %s\n", err.reason);
			return 2;
		}
		return 0;
	}
	o->from = IDENT_FROM_LOG;
	snprintf(o->source, sizeof o->source, "%s", m.source);
	snprintf(o->version, sizeof o->version, "%s", m.version);
	o->seq = m.seq;
	why[0] = '\0';
	if (gyr_configmsg_load(&m, c, why, sizeof why) != 0) {
		if (!why[0])
			snprintf(why, sizeof why, "its configuration does not parse");
	} else if (gyr_config_finish(c, d, &err)) {
		snprintf(why, sizeof why, "%s", err.reason);
	}
	if (why[0]) {
		fprintf(stderr, "gyroctl: identify: the log's %s: %s; give the design with "
				"--config FILE\n", GYR_CONFIGMSG_CHANNEL, why);
		gyrod_config_t_decode_cleanup(&m);
		return 1;
	}
	if (gyr_configmsg_check(&m, c, d, o->differs, sizeof o->differs) != 0 &&
	    o->differs[0] == '\0')
		snprintf(o->differs, sizeof o->differs, "the logged gains or poles");
	gyrod_config_t_decode_cleanup(&m);
	return 0;
}

/* The text output's line on where the model's J, the rate and FD came from. */
static void ident_say_design(const struct ident_design *o, const struct gyr_config *c)
{
	printf("Design (the model's J, the rate, FD; %g Hz, %s): ", c->loop.rate_hz,
	       c->loop.fd ? "FD" : "classic CAN");
	switch (o->from) {
	case IDENT_FROM_LOG:
		printf("from the log's %s (gyrod %s, %s, seq %d)", GYR_CONFIGMSG_CHANNEL,
		       o->version, o->source, o->seq);
		if (o->in_log > 1)
			printf("; %u in the log: the first's, not the reloads'", o->in_log);
		break;
	case IDENT_FROM_CONFIG:
		printf("from --config %s", o->source);
		if (o->in_log)
			printf(", not from the log's %s", GYR_CONFIGMSG_CHANNEL);
		break;
	case IDENT_FROM_DEFAULTS:
		printf("the built-in defaults (no %s in the log, no --config)",
		       GYR_CONFIGMSG_CHANNEL);
		break;
	}
	printf("\n");
}

static int cmd_identify(int argc, char **argv)
{
	static struct gyr_config c;
	struct ident_design des;
	struct ident_log l;
	const char *path = NULL, *config = NULL;
	int channel = -1, status = 0;
	bool json = false;
	double h, rate_log;
	size_t min_run, fitted_runs = 0, fitted_ticks = 0;
	struct gyr_ident_result *runfit;
	struct gyr_json j;

	{
		struct identify_opts io = { -1, false, NULL };
		struct gyr_opt_args args;
		int prc = gyr_opt_parse(&identify_cmd, argc, argv, &io, &args);

		if (prc != GYR_OPT_GO)
			return prc == GYR_OPT_DONE ? 0 : 2;
		channel = io.channel;
		json = io.json;
		config = io.config;
		path = args.v[0];
	}
	if ((status = ident_design(config, path, &c, &des)) != 0)
		return status;
	if (des.differs[0])
		fprintf(stderr, "gyroctl: identify: warning: the log's %s does not give its "
				"logged design here: %s\n",
			GYR_CONFIGMSG_CHANNEL, des.differs);
	memset(&l, 0, sizeof l);
	l.fd = c.loop.fd;
	if (ident_read(path, &l) != 0) {
		ident_free(&l);
		return 1;
	}
	h = l.nominal_ns > 0 ? (double)l.nominal_ns * 1e-9 : 1.0 / c.loop.rate_hz;
	rate_log = 1.0 / h;
	/* runs of at least half a second (and the fit's minimum) */
	min_run = (size_t)llround(0.5 * rate_log);
	if (min_run < GYR_IDENT_MIN_SAMPLES)
		min_run = GYR_IDENT_MIN_SAMPLES;
	for (size_t q = 0; q < l.runs; q++) {
		size_t len = (q + 1 < l.runs ? l.run[q + 1] : l.n) - l.run[q];

		if (len >= min_run) {
			fitted_runs++;
			fitted_ticks += len;
		}
	}
	runfit = calloc(fitted_runs ? fitted_runs : 1, sizeof *runfit);
	if (!runfit) {
		fprintf(stderr, "gyroctl: identify: out of memory\n");
		ident_free(&l);
		return 1;
	}
	if (fabs(rate_log / c.loop.rate_hz - 1.0) > 1e-6)
		fprintf(stderr, "gyroctl: identify: the log ran at %g Hz, the configuration "
				"at %g Hz: fitted at the log's, designed at the configuration's\n",
			rate_log, c.loop.rate_hz);
	gyr_json_begin(&j, stdout, true);
	j.num_fmt = "%.8g";
	if (json) {
		gyr_json_obj(&j, NULL);
		gyr_json_str(&j, "log", path);
		gyr_json_num(&j, "rate_hz", rate_log);
		gyr_json_u64(&j, "cycles", l.cycles);
		gyr_json_u64(&j, "runs", l.runs);
		gyr_json_bool(&j, "excitation", l.saw_excite);
		gyr_json_u64(&j, "runs_fitted", fitted_runs);
		gyr_json_u64(&j, "ticks_fitted", fitted_ticks);
		gyr_json_str(&j, "identifiable",
			     "ratios to J only: n/J, m/J, chi/J, M/J (J is the configured model's)");
		gyr_json_obj(&j, "design");
		gyr_json_str(&j, "from", ident_from_names[des.from]);
		if (des.from != IDENT_FROM_DEFAULTS)
			gyr_json_str(&j, "source", des.source);
		if (des.from == IDENT_FROM_LOG) {
			gyr_json_str(&j, "version", des.version);
			gyr_json_u64(&j, "seq", (uint64_t)(des.seq < 0 ? 0 : des.seq));
		}
		gyr_json_u64(&j, "configs_in_log", des.in_log);
		gyr_json_num(&j, "rate_hz", c.loop.rate_hz);
		gyr_json_bool(&j, "fd", c.loop.fd);
		gyr_json_end(&j);
		gyr_json_arr(&j, "channels");
	} else {
		printf("%s: %zu cycles at %g Hz in %zu run%s of consecutive ticks; fitted: the "
		       "%zu of at least %zu ticks (%zu ticks, %.3f s), each with its own initial "
		       "state, combined\n",
		       path, l.cycles, rate_log, l.runs, l.runs == 1 ? "" : "s", fitted_runs,
		       min_run, fitted_ticks, (double)fitted_ticks * h);
		ident_say_design(&des, &c);
		printf("Identification excitation: %s\n",
		       l.saw_excite ? "on (flag EXCITE in the log)" : "off (start-up and control only)");
		printf("From gamma and the current only the ratios to J are identifiable: n/J, "
		       "m/J, chi/J and the load M/J.\nThe model below keeps the configured J.\n");
	}
	for (unsigned ch = 0; ch < CHANNELS; ch++) {
		struct gyr_design_spec spec = c.loop.spec[ch];
		struct gyr_ident_result r;
		struct gyr_motor_params fit;
		struct gyr_gains g;
		struct gyr_discrete dd;
		char why[256];
		int rc, drc;

		if (channel >= 0 && (unsigned)channel != ch)
			continue;
		{
			unsigned ok = 0;

			rc = GYR_IDENT_EINVAL;
			snprintf(why, sizeof why, "no run of consecutive ticks of at least %zu ticks",
				 min_run);
			for (size_t q = 0; q < l.runs; q++) {
				size_t a = l.run[q], b = q + 1 < l.runs ? l.run[q + 1] : l.n;
				struct gyr_ident_data d = { l.gamma[ch] + a, l.current[ch] + a, b - a,
							    h };

				if (b - a < min_run)
					continue;
				rc = gyr_ident_fit(&d, &spec.model, &runfit[ok], why, sizeof why);
				if (rc == GYR_IDENT_OK)
					ok++;
				else
					fprintf(stderr, "gyroctl: identify: channel %u: run at tick %"
						PRId64 " left out: %s\n", ch, l.tick[a], why);
			}
			if (ok > 0)
				rc = gyr_ident_combine(runfit, ok, &r) == 0 ? GYR_IDENT_OK
									    : GYR_IDENT_ESINGULAR;
			if (ok > 0 && rc != GYR_IDENT_OK)
				snprintf(why, sizeof why, "the runs' fits do not combine");
		}
		if (rc != GYR_IDENT_OK) {
			fprintf(stderr, "gyroctl: identify: channel %u: %s\n", ch, why);
			status = 1;
			if (json) {
				gyr_json_obj(&j, NULL);
				gyr_json_u64(&j, "channel", ch);
				gyr_json_str(&j, "error", why);
				gyr_json_end(&j);
			}
			continue;
		}
		if (gyr_ident_motor(&r, spec.model.J, &fit) != 0) {
			fprintf(stderr, "gyroctl: identify: channel %u: the fit is not a physical "
					"motor (n < 0, m <= 0 or chi = 0)\n", ch);
			status = 1;
			continue;
		}
		spec.model = fit;
		rc = gyr_design_gains(&spec, &g, why, sizeof why);
		drc = rc == GYR_OK ? gyr_design_discretize(&spec, &g, 1.0 / c.loop.rate_hz, &dd,
							   why, sizeof why)
				   : rc;
		if (json) {
			gyr_json_obj(&j, NULL);
			gyr_json_u64(&j, "channel", ch);
			gyr_json_u64(&j, "samples", r.used);
			gyr_json_u64(&j, "stale", l.stale[ch]);
			gyr_json_num(&j, "residual_rms_rad", r.rms_residual);
			gyr_json_u64(&j, "iterations", r.iterations);
			gyr_json_bool(&j, "weak_excitation", r.weak);
			for (unsigned q = 0; q < GYR_IDENT_NP; q++) {
				gyr_json_obj(&j, ident_keys[q]);
				gyr_json_num(&j, "value", r.p[q]);
				gyr_json_num(&j, "ci95", r.ci95[q]);
				if (q < 4)
					gyr_json_bool(&j, "weak", r.weak_p[q]);
				gyr_json_end(&j);
			}
			gyr_json_num(&j, "zeta", r.zeta);
			gyr_json_num(&j, "wn_rad_s", r.wn);
			gyr_json_obj(&j, "model");
			gyr_json_num(&j, "J", fit.J);
			gyr_json_num(&j, "n", fit.n);
			gyr_json_num(&j, "m", fit.m);
			gyr_json_num(&j, "chi", fit.chi);
			gyr_json_end(&j);
			if (rc == GYR_OK) {
				gyr_json_obj(&j, "gains");
				gyr_json_num(&j, "k1", g.k1);
				gyr_json_num(&j, "k2", g.k2);
				gyr_json_num(&j, "k3", g.k3);
				gyr_json_num(&j, "p1", g.p1);
				gyr_json_num(&j, "p2", g.p2);
				gyr_json_end(&j);
				if (drc == GYR_OK)
					gyr_json_num(&j, "sampled_rho", dd.rho);
			} else {
				gyr_json_str(&j, "design_error", why);
			}
			gyr_json_end(&j);
			continue;
		}
		printf("\nchannel %u: %zu samples (%zu without a fresh gamma), residual rms %.3g rad, "
		       "%u iterations\n", ch, r.used, l.stale[ch], r.rms_residual, r.iterations);
		for (unsigned q = 0; q < GYR_IDENT_NP; q++)
			printf("  %-10s = %12.6g %-12s +- %.3g (95 %%, %.2g %%)%s\n", ident_names[q],
			       r.p[q], ident_units[q], r.ci95[q],
			       fabs(r.p[q]) > 0.0 ? 100.0 * r.ci95[q] / fabs(r.p[q]) : (double)INFINITY,
			       q < 4 && r.weak_p[q] ? "  weak" : "");
		printf("  zeta = %.4g, wn = %.4g rad/s\n", r.zeta, r.wn);
		if (r.weak)
			printf("  warning: the data do not excite the motor enough: an interval above "
			       "%.0f %% of its value (longer log, the start-up transient, or [ident] "
			       "excitation)\n", 100.0 * GYR_IDENT_WEAK_REL);
		if (r.rms_residual > 10.0 * 2.0e-5)
			printf("  warning: the residual is far above the sensor's noise: the motor "
			       "may not follow the model (saturation, a load that varies)\n");
		printf("  [channel.%u]\n  J = %.8g\n  n = %.8g\n  m = %.8g\n  chi = %.8g\n", ch, fit.J,
		       fit.n, fit.m, fit.chi);
		printf("  --set channel.%u.n=%.8g --set channel.%u.m=%.8g --set channel.%u.chi=%.8g\n",
		       ch, fit.n, ch, fit.m, ch, fit.chi);
		if (rc != GYR_OK) {
			printf("  design: %s\n", why);
			status = 1;
			continue;
		}
		printf("  gains: k1 = %.6g 1/s, k2 = %.6g 1/s^2, k3 = %.6g 1/s^3, p1 = %.6g A/rad, "
		       "p2 = %.6g A*s/rad\n", g.k1, g.k2, g.k3, g.p1, g.p2);
		printf("  observer poles:");
		for (unsigned q = 0; q < 3; q++)
			printf(" %.4g%+.4gj", creal(g.observer_poles[q]), cimag(g.observer_poles[q]));
		printf("\n  control poles:");
		for (unsigned q = 0; q < 2; q++)
			printf(" %.4g%+.4gj", creal(g.control_poles[q]), cimag(g.control_poles[q]));
		if (drc == GYR_OK)
			printf("\n  sampled loop at %g Hz: max |z| = %.6f\n", c.loop.rate_hz, dd.rho);
		else
			printf("\n  sampled loop at %g Hz: %s\n", c.loop.rate_hz, why);
	}
	if (json) {
		gyr_json_end(&j);
		gyr_json_end(&j);
		if (gyr_json_finish(&j) != 0)
			status = 1;
	}
	free(runfit);
	ident_free(&l);
	return status;
}

static const struct {
	const char *name;
	int (*run)(int argc, char **argv);
	const char *about;
} commands[] = {
	{ "gains", cmd_gains, "the design's gains and poles (and the sampled loop's)" },
	{ "simulate", cmd_simulate, "one motor and its observer offline" },
	{ "dbc", cmd_dbc, "the DBC text of the CAN protocol" },
	{ "log2csv", cmd_log2csv, "one channel of an LCM log as CSV" },
	{ "evaluate", cmd_evaluate, "the block's closed loop offline (rate compensation)" },
	{ "identify", cmd_identify, "each motor's ratios to J fitted from a gyrod log" },
};
#define N_COMMANDS (sizeof commands / sizeof commands[0])

static void usage(FILE *f)
{
	fputs("usage: gyroctl COMMAND [OPTIONS]\n"
	      "Design, offline simulation and protocol tool for gyrod.\n\n",
	      f);
	for (size_t i = 0; i < N_COMMANDS; i++)
		fprintf(f, "  %-10s %s\n", commands[i].name, commands[i].about);
	fputs("\n'gyroctl COMMAND --help' gives a command's options.\n"
	      "  -h, --help     this text\n"
	      "  -V, --version  the version\n"
	      "Exit status: 0 success, 1 failure, 2 usage error.\n",
	      f);
}

int main(int argc, char **argv)
{
	if (argc < 2) {
		usage(stderr);
		return 2;
	}
	if (!strcmp(argv[1], "--help") || !strcmp(argv[1], "-h")) {
		usage(stdout);
		return 0;
	}
	if (!strcmp(argv[1], "--version") || !strcmp(argv[1], "-V")) {
		printf("gyroctl %s\n", GYR_VERSION);
		return 0;
	}
	for (size_t i = 0; i < N_COMMANDS; i++)
		if (!strcmp(argv[1], commands[i].name))
			return commands[i].run(argc - 1, argv + 1);
	fprintf(stderr, "gyroctl: unknown command '%s'\nTry 'gyroctl --help'.\n", argv[1]);
	return 2;
}
