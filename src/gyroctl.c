/*
 * gyroctl - design, offline simulation and protocol tool for gyrod.
 *
 *   gyroctl gains    [design options] [--rate HZ]
 *   gyroctl simulate --scenario paper [--csv FILE|-] [--plot DIR] [--force] [--rate HZ]
 *                    [--delay N | --skip N | --stride N [--step-one]] [design options]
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
 *                    [--fuse-order N] [--fuse-tau S] [--fuse-x3 K] [--track-tau S]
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
#include <errno.h>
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
#include "gyr_design.h"
#include "gyr_design_json.h"
#include "gyr_eval.h"
#include "gyr_file.h"
#include "gyr_json.h"
#include "gyr_lcmcsv.h"
#include "gyr_output.h"
#include "gyr_sim.h"

#define CHANNELS 3

static void usage(FILE *f)
{
	fputs("usage: gyroctl gains    [--J X] [--n X] [--m X] [--chi X] [--T S] [--w0 RAD_S]\n"
	      "                        [--observer-form F] [--control-form F] [--rate HZ]\n"
	      "       gyroctl simulate --scenario paper [--csv FILE|-] [--plot DIR] [--force]\n"
	      "                        [--rate HZ]\n"
	      "                        [--delay N | --skip N | --stride N [--step-one]]\n"
	      "                        [--M TORQUE]\n"
	      "                        [--duration S]\n"
	      "                        [design options as for gains] [plant options]\n"
	      "  design options set the observer's model; the plant (true motor) is the\n"
	      "  paper's unless --plant-J X --plant-n X --plant-m X --plant-chi X\n"
	      "  gains --rate: also the sampled loop's poles and its delay margin (periods of\n"
	      "  command delay it tolerates); simulate --delay N: the motor gets each command\n"
	      "  N periods late (needs --rate); simulate --skip N: each step comes a random\n"
	      "  1..N periods after the last (a loop that falls behind), the observer\n"
	      "  coasting the periods skipped; --stride N: every step N periods after the\n"
	      "  last; --step-one: it steps one period whatever\n"
	      "  passed (gyrod before time-true steps); --plot DIR is made if missing;\n"
	      "  --csv -: the CSV on stdout, the summary on stderr\n"
	      "       gyroctl dbc [--config FILE]   (FILE's [can] identifiers)\n"
	      "       gyroctl log2csv LOG CHANNEL [--out FILE|-] [--force]\n"
	      "       gyroctl log2csv LOG   (the channels: messages and type of each)\n"
	      "       gyroctl log2csv LOG --all DIR [--force]   (DIR/CHANNEL.csv for each)\n"
	      "  Existing output files are overwritten only with --force, an input never.\n"
	      "       gyroctl evaluate [--scenario NAME|all | --sine F[:AMP] |\n"
	      "                        --sweep F1:F2[:N] [--plot DIR [--force]]]\n"
	      "                        [--json] [--seed N] [--draws N] [--no-noise] [--duration S]\n"
	      "                        [--stall CH:AT_S:TICKS]\n"
	      "                        [design options as for gains] [plant options]\n"
	      "                        [--config FILE] [--set SECTION.KEY=VALUE]\n"
	      "                        [--accel x3|fused] [--fuse-order 1|2] [--fuse-tau S]\n"
	      "                        [--fuse-x3 K] [--track-tau S]\n"
	      "  --sine F[:AMP]: sines of F Hz, peak w' AMP (2.5 rad/s^2) on every axis;\n"
	      "  --sweep: the control/compensated ratio over N (13) log-spaced frequencies;\n"
	      "  --plot DIR: DIR/sweep.csv and DIR/sweep.png (kept if present, unless --force);\n"
	      "  --stall CH:AT_S:TICKS: sensor CH silent TICKS ticks from AT_S, and the\n"
	      "  second after it measured\n"
	      "Units are the paper's: cN*cm, s, rad, A.  Forms: paper binomial butterworth itae.\n",
	      f);
}

static int parse_double(const char *opt, const char *s, double *v)
{
	char *end;

	if (!s) {
		fprintf(stderr, "gyroctl: %s needs a value\n", opt);
		return -1;
	}
	errno = 0;
	*v = strtod(s, &end);
	if (errno || end == s || *end || !isfinite(*v)) {
		fprintf(stderr, "gyroctl: %s: not a finite number: '%s'\n", opt, s);
		return -1;
	}
	return 0;
}

/* A design option or the rate takes the limits gyrod's configuration
 * sets for its key (gyr_config), so that what gyroctl designs gyrod would
 * accept.  --rate 0 (the continuous loop) is gyroctl's own.  0, or -1
 * after a message. */
static int check_like_gyrod(const char *opt, const char *value, double v)
{
	static const char *const map[][3] = {
		{ "--J", "channel", "J" },     { "--n", "channel", "n" },
		{ "--m", "channel", "m" },     { "--chi", "channel", "chi" },
		{ "--T", "channel", "T" },     { "--w0", "channel", "w0" },
		{ "--rate", "loop", "rate_hz" },
	};
	static struct gyr_config scratch;
	struct gyr_config_error e;

	for (size_t i = 0; i < sizeof map / sizeof map[0]; i++) {
		if (strcmp(opt, map[i][0]) != 0 || (!strcmp(opt, "--rate") && !(v > 0.0 || v < 0.0)))
			continue;
		gyr_config_default(&scratch);
		if (gyr_config_set(&scratch, map[i][1], map[i][2], value, 0, &e) != 0) {
			fprintf(stderr, "gyroctl: %s: %s (gyrod's [%s] %s)\n", opt, e.reason,
				map[i][1], map[i][2]);
			return -1;
		}
	}
	return 0;
}

struct opts {
	struct gyr_sim_config sim;
	const char *scenario, *csv, *plot;
	double delay; /* simulate --delay, periods */
	double skip;  /* simulate --skip, periods */
	bool force;   /* simulate --force: overwrite existing outputs */
};

/* Parse the options common to gains and simulate.  Returns 0, or -1 after a
 * message on stderr. */
static int parse_opts(int argc, char **argv, struct opts *o, int simulate)
{
	struct gyr_motor_params *mp = &o->sim.spec.model;

	gyr_sim_config_default(&o->sim);
	o->scenario = o->csv = o->plot = NULL;
	o->delay = 0.0;
	o->skip = 0.0;
	o->sim.time_true = true;
	o->sim.seed = 1;
	o->force = false;
	for (int i = 0; i < argc; i++) {
		const char *a = argv[i], *v = i + 1 < argc ? argv[i + 1] : NULL;
		double *dst = NULL;

		if (!strcmp(a, "--J"))
			dst = &mp->J;
		else if (!strcmp(a, "--n"))
			dst = &mp->n;
		else if (!strcmp(a, "--m"))
			dst = &mp->m;
		else if (!strcmp(a, "--chi"))
			dst = &mp->chi;
		else if (!strcmp(a, "--T"))
			dst = &o->sim.spec.T;
		else if (!strcmp(a, "--w0"))
			dst = &o->sim.spec.w0;
		else if (!strcmp(a, "--rate"))
			dst = &o->sim.rate_hz;
		else if (simulate && !strcmp(a, "--M"))
			dst = &o->sim.M;
		else if (simulate && !strcmp(a, "--duration"))
			dst = &o->sim.duration;
		else if (simulate && !strcmp(a, "--delay"))
			dst = &o->delay;
		else if (simulate && (!strcmp(a, "--skip") || !strcmp(a, "--stride"))) {
			dst = &o->skip;
			o->sim.skip_fixed = a[3] == 't';
		}
		else if (simulate && !strcmp(a, "--plant-J"))
			dst = &o->sim.plant.J;
		else if (simulate && !strcmp(a, "--plant-n"))
			dst = &o->sim.plant.n;
		else if (simulate && !strcmp(a, "--plant-m"))
			dst = &o->sim.plant.m;
		else if (simulate && !strcmp(a, "--plant-chi"))
			dst = &o->sim.plant.chi;
		if (simulate && !strcmp(a, "--step-one")) {
			o->sim.time_true = false;
			continue;
		}
		if (dst) {
			if (parse_double(a, v, dst) || check_like_gyrod(a, v, *dst))
				return -1;
			i++;
			continue;
		}
		if (simulate && !strcmp(a, "--force")) {
			o->force = true;
		} else if (!strcmp(a, "--observer-form") || !strcmp(a, "--control-form")) {
			enum gyr_form *f = a[2] == 'o' ? &o->sim.spec.observer_form
						       : &o->sim.spec.control_form;
			if (!v || gyr_form_parse(v, f) != GYR_OK) {
				fprintf(stderr, "gyroctl: %s: unknown form '%s'\n", a, v ? v : "");
				return -1;
			}
			i++;
		} else if (simulate && (!strcmp(a, "--scenario") || !strcmp(a, "--csv") ||
					!strcmp(a, "--plot"))) {
			if (!v) {
				fprintf(stderr, "gyroctl: %s needs a value\n", a);
				return -1;
			}
			if (a[2] == 's')
				o->scenario = v;
			else if (a[2] == 'c')
				o->csv = v;
			else
				o->plot = v;
			i++;
		} else {
			fprintf(stderr, "gyroctl: unknown option '%s'\n", a);
			usage(stderr);
			return -1;
		}
	}
	if (o->sim.rate_hz < 0.0) {
		fprintf(stderr, "gyroctl: --rate must be >= 0\n");
		return -1;
	}
	if (fabs(o->delay - floor(o->delay)) > 0.0 || o->delay < 0.0 || o->delay > GYR_SIM_MAX_DELAY ||
	    (o->delay > 0.0 && !(o->sim.rate_hz > 0.0))) {
		fprintf(stderr, "gyroctl: --delay must be an integer 0..%d and needs --rate\n",
			GYR_SIM_MAX_DELAY);
		return -1;
	}
	o->sim.delay_ticks = (unsigned)o->delay;
	if (fabs(o->skip - floor(o->skip)) > 0.0 || o->skip < 0.0 || o->skip > 1000.0 ||
	    (o->skip > 1.0 && (!(o->sim.rate_hz > 0.0) || o->delay > 0.0))) {
		fprintf(stderr, "gyroctl: --skip must be an integer 0..1000, needs --rate and "
				"excludes --delay\n");
		return -1;
	}
	o->sim.skip_max = (unsigned)o->skip;
	return 0;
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

	if (parse_opts(argc, argv, &o, 0))
		return 2;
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

	if (parse_opts(argc, argv, &o, 1))
		return 2;
	if (!o.scenario || strcmp(o.scenario, "paper") != 0) {
		fprintf(stderr, "gyroctl: simulate needs --scenario paper (the only offline "
				"single-motor scenario; the block scenarios run in gyrosim)\n");
		return 2;
	}
	csv = o.csv;
	if (!csv && o.plot) {
		snprintf(csvbuf, sizeof csvbuf, "%s/paper.csv", o.plot);
		csv = csvbuf;
	}
	/* Everything that could fail is checked before anything is written. */
	if (csv && gyr_output_check(csv, NULL, 0, o.force, why, sizeof why) != 0) {
		fprintf(stderr, "gyroctl: simulate: %s\n", why);
		return 1;
	}
	if (o.plot && prepare_plot(o.plot, csv, o.force, why, sizeof why) != 0) {
		fprintf(stderr, "gyroctl: simulate --plot: %s\n", why);
		return 1;
	}
	if (csv) {
		f = gyr_output_open(csv, NULL, 0, o.force, why, sizeof why);
		if (!f) {
			fprintf(stderr, "gyroctl: simulate --csv: %s\n", why);
			return 1;
		}
		fprintf(f, "t,gamma_ol,gammadot_ol,gamma,gammadot,gamma_est,gammadot_est,x3_est,"
			   "current\n");
	}
	rc = gyr_sim_paper(&o.sim, f ? csv_row : NULL, f, &s, why, sizeof why);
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
		gyr_json_num(&j, "periods_per_cycle", s.periods_per_cycle);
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
static int cmd_dbc(int argc, char **argv)
{
	static char buf[65536];
	static struct gyr_config cfg;
	struct gyr_config_error err;
	const struct gyr_can_ids *ids = NULL;
	size_t n;

	if (argc == 2 && !strcmp(argv[0], "--config")) {
		char why[300];
		size_t len = 0;
		char *text = gyr_file_read(argv[1], 1u << 20, &len, why, sizeof why);
		int rc;

		if (!text) {
			fprintf(stderr, "gyroctl: %s\n", why);
			return 1;
		}
		gyr_config_default(&cfg);
		rc = gyr_config_parse(&cfg, text, len, &err);
		free(text);
		if (rc) {
			fprintf(stderr, "gyroctl: %s:%u: %s\n", argv[1], err.line, err.reason);
			return 1;
		}
		if (gyr_can_ids_validate(&cfg.loop.ids) != 0) {
			fprintf(stderr, "gyroctl: %s: CAN identifiers duplicate or above 0x7FF\n",
				argv[1]);
			return 1;
		}
		ids = &cfg.loop.ids;
	} else if (argc != 0) {
		fprintf(stderr, "gyroctl: dbc takes only --config FILE\n");
		return 2;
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
		if (snprintf(ch[i].path, sizeof ch[i].path, "%s/%s.csv", dir, ch[i].name) >=
		    (int)sizeof ch[i].path) {
			fprintf(stderr, "gyroctl: log2csv --all %s: the path is too long\n", dir);
			return 1;
		}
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

static int cmd_log2csv(int argc, char **argv)
{
	const struct gyr_lcmcsv_type *type = NULL;
	const char *out_path = "-", *pos[2] = { NULL, NULL };
	lcm_eventlog_t *log;
	lcm_eventlog_event_t *ev;
	unsigned long rows = 0, bad = 0;
	unsigned n_pos = 0;
	bool force = false;
	char why[600];
	FILE *out;

	const char *all_dir = NULL;
	bool out_given = false;

	for (int i = 0; i < argc; i++) {
		if (!strcmp(argv[i], "--out") && i + 1 < argc) {
			out_path = argv[++i];
			out_given = true;
		} else if (!strcmp(argv[i], "--all") && i + 1 < argc) {
			all_dir = argv[++i];
		} else if (!strcmp(argv[i], "--force")) {
			force = true;
		} else if (argv[i][0] != '-' && n_pos < 2) {
			pos[n_pos++] = argv[i];
		} else {
			n_pos = 3;
		}
	}
	if (n_pos == 1 && !all_dir && !out_given)
		return list_channels(pos[0]);
	if (n_pos == 1 && all_dir && !out_given)
		return export_all(pos[0], all_dir, force);
	if (n_pos != 2 || all_dir) {
		fprintf(stderr, "gyroctl: usage: gyroctl log2csv LOG CHANNEL [--out FILE|-] [--force]\n"
				"       gyroctl log2csv LOG                (its channels, counts, types)\n"
				"       gyroctl log2csv LOG --all DIR [--force]  (DIR/CHANNEL.csv each)\n");
		return 2;
	}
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
	gyr_json_obj(j, "model");
	gyr_json_num(j, "J", c->loop.spec[0].model.J);
	gyr_json_num(j, "n", c->loop.spec[0].model.n);
	gyr_json_num(j, "m", c->loop.spec[0].model.m);
	gyr_json_num(j, "chi", c->loop.spec[0].model.chi);
	gyr_json_end(j);
	gyr_json_obj(j, "plant");
	gyr_json_num(j, "J", c->plant.J);
	gyr_json_num(j, "n", c->plant.n);
	gyr_json_num(j, "m", c->plant.m);
	gyr_json_num(j, "chi", c->plant.chi);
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
		printf("acceleration: fused, order %u, tau %g s, X3 weight %g\n", cc->fuse_order,
		       cc->fuse_tau_s, cc->fuse_x3);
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

/* evaluate's design options: each is a configuration key, applied after
 * --config FILE in the order given, as --set would be. */
static const struct {
	const char *opt, *section, *key;
} eval_keys[] = {
	{ "--J", "channel", "J" },
	{ "--n", "channel", "n" },
	{ "--m", "channel", "m" },
	{ "--chi", "channel", "chi" },
	{ "--T", "channel", "T" },
	{ "--w0", "channel", "w0" },
	{ "--observer-form", "channel", "observer_form" },
	{ "--control-form", "channel", "control_form" },
	{ "--rate", "loop", "rate_hz" },
	{ "--accel", "comp", "accel" },
	{ "--fuse-order", "comp", "fuse_order" },
	{ "--fuse-tau", "comp", "fuse_tau_s" },
	{ "--fuse-x3", "comp", "fuse_x3" },
	{ "--track-tau", "comp", "track_tau_s" },
};
#define N_EVAL_KEYS (sizeof eval_keys / sizeof eval_keys[0])
#define EVAL_MAX_SETS 64
#define SWEEP_MAX 200u

struct eval_set {
	const char *opt;
	char section[32], key[32];
	const char *value;
};

struct eval_opts {
	const char *scenario, *config, *plot;
	bool json, force, sweep, draws_given;
	double sweep_f1, sweep_f2;
	unsigned sweep_n;
	struct eval_set set[EVAL_MAX_SETS];
	unsigned n_set;
};

static int add_set(struct eval_opts *o, const char *opt, const char *section, size_t sec_len,
		   const char *key, size_t key_len, const char *value)
{
	struct eval_set *s = &o->set[o->n_set];

	if (o->n_set >= EVAL_MAX_SETS || sec_len >= sizeof s->section ||
	    key_len >= sizeof s->key) {
		fprintf(stderr, "gyroctl: evaluate: %s: too many or too long\n", opt);
		return -1;
	}
	s->opt = opt;
	memcpy(s->section, section, sec_len);
	s->section[sec_len] = '\0';
	memcpy(s->key, key, key_len);
	s->key[key_len] = '\0';
	s->value = value;
	o->n_set++;
	return 0;
}

/* --set SECTION.KEY=VALUE: the section is what precedes the last '.'
 * before the '=' (channel.1.T = section channel.1, key T). */
static int add_set_arg(struct eval_opts *o, const char *arg)
{
	const char *eq = strchr(arg, '='), *dot = NULL;

	for (const char *p = arg; eq && p < eq; p++)
		if (*p == '.')
			dot = p;
	if (!eq || !dot || dot == arg || dot + 1 == eq || !eq[1]) {
		fprintf(stderr, "gyroctl: evaluate: --set: '%s' is not SECTION.KEY=VALUE\n", arg);
		return -1;
	}
	return add_set(o, "--set", arg, (size_t)(dot - arg), dot + 1, (size_t)(eq - dot - 1),
		       eq + 1);
}

/* "A[:B[:C]]": up to n numbers separated by ':' (at least one); how many, or
 * -1 after a message. */
static int parse_list(const char *opt, const char *s, double *v, int n)
{
	char buf[128], *p = buf;
	int k = 0;

	if (!s || strlen(s) >= sizeof buf) {
		fprintf(stderr, "gyroctl: evaluate: %s needs a value\n", opt);
		return -1;
	}
	strcpy(buf, s);
	while (p) {
		char *q = strchr(p, ':');

		if (q)
			*q++ = '\0';
		if (k == n) {
			fprintf(stderr, "gyroctl: evaluate: %s: at most %d values\n", opt, n);
			return -1;
		}
		if (parse_double(opt, p, &v[k++]))
			return -1;
		p = q;
	}
	return k;
}

static int parse_eval(int argc, char **argv, struct eval_opts *o, struct gyr_eval_config *cfg)
{
	memset(o, 0, sizeof *o);
	o->scenario = "all";
	o->sweep_n = 13;
	for (int i = 0; i < argc; i++) {
		const char *a = argv[i], *v = i + 1 < argc ? argv[i + 1] : NULL;
		double x, y, n = 0.0, *plant = NULL;
		size_t k;

		for (k = 0; k < N_EVAL_KEYS && strcmp(a, eval_keys[k].opt); k++)
			;
		if (!strcmp(a, "--plant-J"))
			plant = &cfg->plant.J;
		else if (!strcmp(a, "--plant-n"))
			plant = &cfg->plant.n;
		else if (!strcmp(a, "--plant-m"))
			plant = &cfg->plant.m;
		else if (!strcmp(a, "--plant-chi"))
			plant = &cfg->plant.chi;
		if (!strcmp(a, "--json") || !strcmp(a, "--no-noise") || !strcmp(a, "--force")) {
			if (a[2] == 'j')
				o->json = true;
			else if (a[2] == 'n')
				cfg->noise = false;
			else
				o->force = true;
			continue;
		}
		if (!v) {
			fprintf(stderr, "gyroctl: evaluate: unknown or incomplete option '%s'\n", a);
			return -1;
		}
		i++;
		if (k < N_EVAL_KEYS) {
			if (add_set(o, a, eval_keys[k].section, strlen(eval_keys[k].section),
				    eval_keys[k].key, strlen(eval_keys[k].key), v))
				return -1;
		} else if (plant) {
			if (parse_double(a, v, plant))
				return -1;
		} else if (!strcmp(a, "--set")) {
			if (add_set_arg(o, v))
				return -1;
		} else if (!strcmp(a, "--config")) {
			o->config = v;
		} else if (!strcmp(a, "--scenario")) {
			o->scenario = v;
		} else if (!strcmp(a, "--plot")) {
			o->plot = v;
		} else if (!strcmp(a, "--sine")) {
			double fa[2] = { 0.0, cfg->sine_dw };

			if (parse_list(a, v, fa, 2) < 0)
				return -1;
			cfg->sine_hz = fa[0];
			cfg->sine_dw = fa[1];
			o->scenario = "sine";
		} else if (!strcmp(a, "--stall")) {
			double st[3] = { 0.0, 0.0, 0.0 };

			if (parse_list(a, v, st, 3) != 3 || !(st[0] >= 0.0 && st[0] <= 2.0) ||
			    fabs(st[0] - floor(st[0])) > 0.0 || !(st[1] >= 0.0 && st[1] <= 1e6) ||
			    !(st[2] >= 1.0 && st[2] <= 1e6) || fabs(st[2] - floor(st[2])) > 0.0) {
				fprintf(stderr, "gyroctl: evaluate: --stall CH:AT_S:TICKS with CH 0..2, "
						"AT_S >= 0, TICKS an integer >= 1\n");
				return -1;
			}
			cfg->stall_ch = (unsigned)st[0];
			cfg->stall_at_s = st[1];
			cfg->stall_ticks = (unsigned)st[2];
		} else if (!strcmp(a, "--sweep")) {
			double fs[3] = { 0.0, 0.0, (double)o->sweep_n };
			int got = parse_list(a, v, fs, 3);

			x = fs[0];
			y = fs[1];
			n = fs[2];
			if (got < 2 || !(x > 0.0 && y > x) || n < 2.0 || n > SWEEP_MAX ||
			    fabs(n - floor(n)) > 0.0) {
				fprintf(stderr, "gyroctl: evaluate: --sweep F1:F2[:N] with "
						"0 < F1 < F2, N an integer 2..%u\n", SWEEP_MAX);
				return -1;
			}
			o->sweep = true;
			o->sweep_f1 = x;
			o->sweep_f2 = y;
			o->sweep_n = (unsigned)n;
		} else if (!strcmp(a, "--seed") || !strcmp(a, "--draws") ||
			   !strcmp(a, "--duration")) {
			if (parse_double(a, v, &x) || x < 0.0 || x > 1e15 ||
			    (!strcmp(a, "--draws") && x > 10000.0)) {
				fprintf(stderr, "gyroctl: evaluate: %s out of range\n", a);
				return -1;
			}
			if (a[2] == 's')
				cfg->seed = (uint64_t)x;
			else if (a[3] == 'r') {
				cfg->mc_draws = (unsigned)x;
				o->draws_given = true;
			} else
				cfg->duration_s = x;
		} else {
			fprintf(stderr, "gyroctl: evaluate: unknown option '%s'\n", a);
			return -1;
		}
	}
	if (o->plot && !o->sweep) {
		fprintf(stderr, "gyroctl: evaluate: --plot DIR goes with --sweep\n");
		return -1;
	}
	return 0;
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
static int eval_design(const struct eval_opts *o, struct gyr_eval_config *cfg)
{
	static struct gyr_config c;
	static char text[1u << 20];
	struct gyr_config_error err;

	gyr_config_default(&c);
	if (o->config) {
		long n = read_text(o->config, text, sizeof text);

		if (n < 0)
			return -1;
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
	}
	if (gyr_config_finish(&c, NULL, &err)) {
		if (o->config && err.line)
			fprintf(stderr, "gyroctl: %s:%u: %s\n", o->config, err.line, err.reason);
		else
			fprintf(stderr, "gyroctl: evaluate: %s\n", err.reason);
		return -1;
	}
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

	if (!o->draws_given)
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

static int cmd_evaluate(int argc, char **argv)
{
	static struct gyr_eval_result res;
	static struct eval_opts o;
	struct gyr_eval_config cfg;
	char why[256];
	struct gyr_json j;

	gyr_eval_config_default(&cfg);
	if (parse_eval(argc, argv, &o, &cfg) || eval_design(&o, &cfg))
		return 2;
	if (cfg.duration_s > 0.0 && cfg.duration_s < cfg.skip_s) {
		fprintf(stderr, "gyroctl: evaluate: --duration %g s ends before the statistics "
				"start at %g s: no sample would be evaluated\n",
			cfg.duration_s, cfg.skip_s);
		return 2;
	}
	if (o.sweep)
		return eval_sweep(&o, &cfg, &res);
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
	return 0;
}

int main(int argc, char **argv)
{
	if (argc < 2 || !strcmp(argv[1], "--help") || !strcmp(argv[1], "-h")) {
		usage(argc < 2 ? stderr : stdout);
		return argc < 2 ? 2 : 0;
	}
	if (!strcmp(argv[1], "gains"))
		return cmd_gains(argc - 2, argv + 2);
	if (!strcmp(argv[1], "simulate"))
		return cmd_simulate(argc - 2, argv + 2);
	if (!strcmp(argv[1], "dbc"))
		return cmd_dbc(argc - 2, argv + 2);
	if (!strcmp(argv[1], "log2csv"))
		return cmd_log2csv(argc - 2, argv + 2);
	if (!strcmp(argv[1], "evaluate"))
		return cmd_evaluate(argc - 2, argv + 2);
	fprintf(stderr, "gyroctl: unknown command '%s'\n", argv[1]);
	usage(stderr);
	return 2;
}
