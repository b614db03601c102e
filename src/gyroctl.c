/*
 * gyroctl - design, offline simulation and protocol tool for gyrod.
 *
 *   gyroctl gains    [design options] [--rate HZ]
 *   gyroctl simulate --scenario paper [--csv FILE] [--plot DIR] [--rate HZ] [--delay N]
 *                    [design options] [--M TORQUE] [--duration S]
 *   gyroctl dbc [--config FILE]  (the DBC text of the CAN protocol, from the
 *                    codec's table; with FILE's identifiers)
 *   gyroctl log2csv LOG CHANNEL [--out FILE]   (one channel of an LCM log as CSV)
 *   gyroctl evaluate [--scenario NAME|all] [--json] [--seed N] [--draws N]
 *                    [--no-noise] [--duration S] [--track-tau S]
 *                    (rate compensation, gyr_eval.h)
 *
 * Design options set the motor for all three channels (plant and observer
 * model alike, as in the paper's run): --J --n --m --chi --T --w0
 * --observer-form paper|binomial|butterworth|itae
 * --control-form binomial|butterworth|itae.  Everything in the paper's units.
 */
#include <complex.h>
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <lcm/eventlog.h>

#include "gyr_can.h"
#include "gyr_config.h"
#include "gyr_design.h"
#include "gyr_design_json.h"
#include "gyr_eval.h"
#include "gyr_file.h"
#include "gyr_lcmcsv.h"
#include "gyr_sim.h"

#define CHANNELS 3

static void usage(FILE *f)
{
	fputs("usage: gyroctl gains    [--J X] [--n X] [--m X] [--chi X] [--T S] [--w0 RAD_S]\n"
	      "                        [--observer-form F] [--control-form F] [--rate HZ]\n"
	      "       gyroctl simulate --scenario paper [--csv FILE] [--plot DIR] [--rate HZ]\n"
	      "                        [--delay N | --skip N [--step-one]] [--M TORQUE]\n"
	      "                        [--duration S]\n"
	      "                        [design options as for gains]\n"
	      "  gains --rate: also the sampled loop's poles and its delay margin (periods of\n"
	      "  command delay it tolerates); simulate --delay N: the motor gets each command\n"
	      "  N periods late (needs --rate); simulate --skip N: each step comes a random\n"
	      "  1..N periods after the last (a loop that falls behind), the observer\n"
	      "  coasting the periods skipped; --step-one: it steps one period whatever\n"
	      "  passed (gyrod before time-true steps)\n"
	      "       gyroctl dbc [--config FILE]   (FILE's [can] identifiers)\n"
	      "       gyroctl log2csv LOG CHANNEL [--out FILE]\n"
	      "       gyroctl evaluate [--scenario NAME|all] [--json] [--seed N] [--draws N]\n"
	      "                        [--no-noise] [--duration S] [--track-tau S]\n"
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

struct opts {
	struct gyr_sim_config sim;
	const char *scenario, *csv, *plot;
	double delay; /* simulate --delay, periods */
	double skip;  /* simulate --skip, periods */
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
		else if (simulate && !strcmp(a, "--skip"))
			dst = &o->skip;
		if (simulate && !strcmp(a, "--step-one")) {
			o->sim.time_true = false;
			continue;
		}
		if (dst) {
			if (parse_double(a, v, dst))
				return -1;
			i++;
			continue;
		}
		if (!strcmp(a, "--observer-form") || !strcmp(a, "--control-form")) {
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
	o->sim.plant = *mp;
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
	printf("{\"channels\":[");
	for (unsigned ch = 0; ch < CHANNELS; ch++) {
		printf("%s{", ch ? "," : "");
		gyr_design_json(stdout, &g, o.sim.rate_hz, o.sim.rate_hz > 0.0 ? &d : NULL,
				o.sim.rate_hz > 0.0 ? &dm : NULL);
		printf("}");
	}
	printf("]}\n");
	return 0;
}

static void csv_row(void *ctx, const struct gyr_sim_row *r)
{
	fprintf((FILE *)ctx, "%.6f,%.10g,%.10g,%.10g,%.10g,%.10g,%.10g,%.10g,%.10g\n", r->t,
		r->gamma_ol, r->gammadot_ol, r->gamma, r->gammadot, r->gamma_est, r->gammadot_est,
		r->x3_est, r->current);
}

/* Fig. 2 and Fig. 3 of the paper from the CSV, with gnuplot. */
static int plot(const char *csv, const char *dir)
{
	char cmd[64];
	FILE *gp;
	int rc;

	snprintf(cmd, sizeof cmd, "gnuplot");
	gp = popen(cmd, "w");
	if (!gp) {
		fprintf(stderr, "gyroctl: cannot run gnuplot: %s\n", strerror(errno));
		return -1;
	}
	fprintf(gp,
		"set terminal pngcairo size 900,540 noenhanced\n"
		"set datafile separator ','\n"
		"set grid\nset key top right\nset xlabel 't, s'\n"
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
	rc = pclose(gp);
	if (rc != 0) {
		fprintf(stderr, "gyroctl: gnuplot failed (status %d); is gnuplot installed?\n", rc);
		return -1;
	}
	return 0;
}

static int cmd_simulate(int argc, char **argv)
{
	struct opts o;
	struct gyr_sim_summary s;
	char why[256], csvbuf[4096];
	const char *csv;
	FILE *f = NULL;
	int rc;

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
	if (csv) {
		f = fopen(csv, "w");
		if (!f) {
			fprintf(stderr, "gyroctl: %s: %s\n", csv, strerror(errno));
			return 1;
		}
		fprintf(f, "t,gamma_ol,gammadot_ol,gamma,gammadot,gamma_est,gammadot_est,x3_est,"
			   "current\n");
	}
	rc = gyr_sim_paper(&o.sim, f ? csv_row : NULL, f, &s, why, sizeof why);
	if (f && fclose(f) != 0) {
		fprintf(stderr, "gyroctl: %s: write failed\n", csv);
		return 1;
	}
	if (rc != GYR_OK) {
		fprintf(stderr, "gyroctl: simulation rejected: %s\n", why);
		return 1;
	}
	printf("{\"scenario\":\"paper\",\"mode\":\"%s\",\"rate_hz\":%.10g,"
	       "\"peak_gamma_ol\":%.10g,\"peak_gamma\":%.10g,\"ratio_gamma\":%.10g,"
	       "\"peak_gammadot_ol\":%.10g,\"peak_gammadot\":%.10g,\"ratio_gammadot\":%.10g,"
	       "\"x3_final\":%.10g,\"settling_ol\":%.10g,\"settling\":%.10g",
	       o.sim.rate_hz > 0.0 ? "sampled" : "continuous", o.sim.rate_hz, s.peak_gamma_ol,
	       s.peak_gamma, s.ratio_gamma, s.peak_gammadot_ol, s.peak_gammadot, s.ratio_gammadot,
	       s.x3_final, s.settling_ol, s.settling);
	if (o.sim.rate_hz > 0.0)
		printf(",\"sampling_error\":%.10g,\"delay_ticks\":%u,\"skip_max\":%u,"
		       "\"time_true\":%s,\"periods_per_cycle\":%.10g",
		       s.sampling_error, o.sim.delay_ticks, o.sim.skip_max,
		       o.sim.time_true ? "true" : "false", s.periods_per_cycle);
	printf(",\"rows\":%zu}\n", s.rows);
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

static int cmd_log2csv(int argc, char **argv)
{
	const struct gyr_lcmcsv_type *type = NULL;
	const char *out_path = NULL;
	lcm_eventlog_t *log;
	lcm_eventlog_event_t *ev;
	unsigned long rows = 0, bad = 0;
	FILE *out = stdout;

	if (argc == 4 && !strcmp(argv[2], "--out"))
		out_path = argv[3];
	else if (argc != 2) {
		fprintf(stderr, "gyroctl: usage: gyroctl log2csv LOG CHANNEL [--out FILE]\n");
		return 2;
	}
	log = lcm_eventlog_create(argv[0], "r");
	if (!log) {
		fprintf(stderr, "gyroctl: cannot read the LCM log %s\n", argv[0]);
		return 1;
	}
	if (out_path && !(out = fopen(out_path, "w"))) {
		fprintf(stderr, "gyroctl: %s: %s\n", out_path, strerror(errno));
		lcm_eventlog_destroy(log);
		return 1;
	}
	while ((ev = lcm_eventlog_read_next_event(log)) != NULL) {
		if (!strcmp(ev->channel, argv[1])) {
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
	if (out_path && fclose(out) != 0) {
		fprintf(stderr, "gyroctl: %s: write failed\n", out_path);
		return 1;
	}
	fprintf(stderr, "gyroctl: %s: %lu rows of %s%s", argv[1], rows, type ? type->name : "?",
		bad ? "" : "\n");
	if (bad)
		fprintf(stderr, ", %lu messages of another or unknown type skipped\n", bad);
	if (!type) {
		fprintf(stderr, "gyroctl: no message of a known type on channel %s\n", argv[1]);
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

static void json_num(double v)
{
	if (isfinite(v))
		printf("%.6g", v);
	else
		printf("null");
}

static void json_stat(const char *key, const struct gyr_eval_stat *s)
{
	printf("\"%s\":{\"rms\":", key);
	json_num(s->rms);
	printf(",\"peak\":");
	json_num(s->peak);
	printf("}");
}

static void json_spread(const char *key, const struct gyr_eval_spread *s)
{
	printf("\"%s\":{\"mean\":", key);
	json_num(s->mean);
	printf(",\"min\":");
	json_num(s->min);
	printf(",\"max\":");
	json_num(s->max);
	printf("}");
}

static void print_json(const struct gyr_eval_result *r, const struct gyr_eval_config *c)
{
	printf("{\"scenario\":\"%s\",\"what\":\"%s\",\"rate_hz\":%g,\"noise\":%s,\"seed\":%llu,"
	       "\"skip_s\":%g,\"track_tau_s\":%g,\"friction\":\"%s\",\"samples\":%u,\"axes\":[",
	       r->sc->name, r->sc->what, c->rate_hz, c->noise ? "true" : "false",
	       (unsigned long long)c->seed, c->skip_s, c->track_tau_s,
	       r->sc->friction_startup ? "startup" : "config", r->samples);
	for (unsigned a = 0; a < 3; a++) {
		printf("%s{\"axis\":\"%s\",", a ? "," : "", axis_names[a]);
		json_stat("rate_true", &r->rate_true[a]);
		for (unsigned k = 0; k < GYR_EVAL_NRUNS; k++) {
			char key[32];

			snprintf(key, sizeof key, "rate_err_%s", run_names[k]);
			printf(",");
			json_stat(key, &r->rate_err[k][a]);
		}
		printf(",\"ratio_rms\":{\"open_control\":");
		json_num(ratio_of(r->rate_err[0][a].rms, r->rate_err[1][a].rms));
		printf(",\"open_algorithmic\":");
		json_num(ratio_of(r->rate_err[0][a].rms, r->rate_err[2][a].rms));
		printf(",\"control_algorithmic\":");
		json_num(ratio_of(r->rate_err[1][a].rms, r->rate_err[2][a].rms));
		printf(",\"open_circuit\":");
		json_num(ratio_of(r->rate_err[0][a].rms, r->rate_err[3][a].rms));
		printf("},\"ratio_peak\":{\"open_control\":");
		json_num(ratio_of(r->rate_err[0][a].peak, r->rate_err[1][a].peak));
		printf(",\"open_algorithmic\":");
		json_num(ratio_of(r->rate_err[0][a].peak, r->rate_err[2][a].peak));
		printf(",\"open_circuit\":");
		json_num(ratio_of(r->rate_err[0][a].peak, r->rate_err[3][a].peak));
		printf("},\"terms\":{");
		for (unsigned q = 0; q < GYR_EVAL_NTERMS; q++) {
			printf("%s\"%s\":{", q ? "," : "", term_names[q]);
			for (unsigned k = 0; k < GYR_EVAL_NRUNS; k++) {
				printf("%s", k ? "," : "");
				json_stat(run_names[k], &r->term[k][q][a]);
			}
			printf("}");
		}
		printf("},");
		json_stat("accel_true", &r->accel_true[a]);
		printf(",");
		json_stat("accel_err", &r->accel_err[a]);
		printf(",\"gammadot_peak_motor\":{\"open\":");
		json_num(r->gammadot_peak[0][a]);
		printf(",\"control\":");
		json_num(r->gammadot_peak[1][a]);
		printf("},\"friction_x3_motor\":{\"estimate\":");
		json_num(r->friction_est[a]);
		printf(",\"true\":");
		json_num(r->friction_true[a]);
		printf("},\"robustness\":[");
		for (unsigned l = 0; l < r->n_levels; l++) {
			printf("%s{\"level\":%g,\"draws\":%u,\"failed\":%u,", l ? "," : "",
			       r->level[l], r->draws, r->draws_failed[l]);
			json_spread("open_algorithmic", &r->robust_open_algo[l][a]);
			printf(",");
			json_spread("control_algorithmic", &r->robust_ctl_algo[l][a]);
			printf(",");
			json_spread("accel_err_rms", &r->robust_accel_rms[l][a]);
			printf("}");
		}
		printf("]}");
	}
	printf("],\"icorr_clamped\":%llu}", (unsigned long long)r->icorr_clamped);
}

static void print_table(const struct gyr_eval_result *r, const struct gyr_eval_config *c)
{
	printf("== %s: %s (%u samples from t = %g s, %s, friction %s%s)\n", r->sc->name,
	       r->sc->what, r->samples, c->skip_s, c->noise ? "noise" : "no noise",
	       r->sc->friction_startup ? "start-up window" : "config",
	       c->track_tau_s > 0.0 ? " + tracking" : "");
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
	printf("\naccel estimate (X3 - friction) vs true w', rad/s^2: true rms / err rms / err "
	       "peak\n");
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
}

static int cmd_evaluate(int argc, char **argv)
{
	static struct gyr_eval_result res;
	struct gyr_eval_config cfg;
	const char *scenario = "all";
	bool json = false;
	char why[256];
	int first = 1;

	gyr_eval_config_default(&cfg);
	for (int i = 0; i < argc; i++) {
		const char *a = argv[i], *v = i + 1 < argc ? argv[i + 1] : NULL;
		double x;

		if (!strcmp(a, "--json")) {
			json = true;
		} else if (!strcmp(a, "--no-noise")) {
			cfg.noise = false;
		} else if (!strcmp(a, "--scenario") && v) {
			scenario = v;
			i++;
		} else if ((!strcmp(a, "--seed") || !strcmp(a, "--draws") ||
			    !strcmp(a, "--duration") || !strcmp(a, "--track-tau")) && v) {
			if (parse_double(a, v, &x) || x < 0.0 || x > 1e15 ||
			    (!strcmp(a, "--draws") && x > 10000.0)) {
				fprintf(stderr, "gyroctl: evaluate: %s out of range\n", a);
				return 2;
			}
			if (!strcmp(a, "--seed"))
				cfg.seed = (uint64_t)x;
			else if (!strcmp(a, "--draws"))
				cfg.mc_draws = (unsigned)x;
			else if (!strcmp(a, "--track-tau"))
				cfg.track_tau_s = x;
			else
				cfg.duration_s = x;
			i++;
		} else {
			fprintf(stderr, "gyroctl: evaluate: unknown or incomplete option '%s'\n", a);
			return 2;
		}
	}
	if (strcmp(scenario, "all") != 0 && !gyr_eval_scenario_find(scenario)) {
		fprintf(stderr, "gyroctl: evaluate: unknown scenario '%s'; one of:", scenario);
		for (unsigned i = 0; i < gyr_eval_scenario_count(); i++)
			fprintf(stderr, " %s", gyr_eval_scenario_at(i)->name);
		fprintf(stderr, " all\n");
		return 2;
	}
	if (json)
		printf("{\"scenarios\":[");
	for (unsigned i = 0; i < gyr_eval_scenario_count(); i++) {
		const char *name = gyr_eval_scenario_at(i)->name;

		if (strcmp(scenario, "all") != 0 && strcmp(scenario, name) != 0)
			continue;
		if (gyr_eval_run(&cfg, name, &res, why, sizeof why) != GYR_EVAL_OK) {
			fprintf(stderr, "gyroctl: evaluate %s: %s\n", name, why);
			return 1;
		}
		if (json) {
			printf("%s", first ? "" : ",");
			print_json(&res, &cfg);
		} else {
			print_table(&res, &cfg);
		}
		fflush(stdout);
		first = 0;
	}
	if (json)
		printf("]}\n");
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
