/* gyr_opt.c - the one command-line parser (see gyr_opt.h). */
#include "gyr_opt.h"

#include <ctype.h>
#include <errno.h>
#include <float.h>
#include <math.h>
#include <stdarg.h>
#include <stdlib.h>
#include <string.h>

#ifndef GYR_VERSION
#error "GYR_VERSION is defined by the Makefile (one version for the three programs)"
#endif

/* What the last parse saw, for gyr_opt_given. */
static const struct gyr_opt_cmd *last_cmd;
static bool seen[GYR_OPT_MAX];

int gyr_opt_number(const char *s, double lo, double hi, double *v, char *why, size_t why_len)
{
	char *end;
	double x;

	errno = 0;
	x = s ? strtod(s, &end) : 0.0;
	/* all of s: strtod would skip leading blanks */
	if (!s || isspace((unsigned char)*s) || errno || end == s || *end || !isfinite(x) ||
	    x < lo || x > hi) {
		if (lo <= -DBL_MAX && hi >= DBL_MAX)
			snprintf(why, why_len, "need a finite number, got '%s'", s ? s : "");
		else
			snprintf(why, why_len, "need a number in [%g, %g], got '%s'", lo, hi,
				 s ? s : "");
		return -1;
	}
	*v = x;
	return 0;
}

int gyr_opt_integer(const char *s, uint64_t lo, uint64_t hi, uint64_t *v, char *why,
		    size_t why_len)
{
	char *end = NULL;
	unsigned long long x = 0;
	bool ok = s && *s >= '0' && *s <= '9';

	if (ok) {
		errno = 0;
		x = strtoull(s, &end, 10);
		ok = !errno && !*end && (uint64_t)x >= lo && (uint64_t)x <= hi;
	}
	if (!ok) {
		snprintf(why, why_len, "need an integer in [%llu, %llu], got '%s'",
			 (unsigned long long)lo, (unsigned long long)hi, s ? s : "");
		return -1;
	}
	*v = (uint64_t)x;
	return 0;
}

static void vusage(const struct gyr_opt_cmd *cmd, const char *fmt, va_list ap)
{
	fprintf(stderr, "%s: ", cmd->prog);
	vfprintf(stderr, fmt, ap);
	fprintf(stderr, "\nTry '%s --help'.\n", cmd->prog);
}

int gyr_opt_usage(const struct gyr_opt_cmd *cmd, const char *fmt, ...)
{
	va_list ap;

	va_start(ap, fmt);
	vusage(cmd, fmt, ap);
	va_end(ap);
	return GYR_OPT_USAGE;
}

/* One row of --help: "  --name ARG" in a column, the help beside it. */
static void help_row(FILE *f, const char *left, const char *help)
{
	if (strlen(left) > 24)
		fprintf(f, "  %s\n  %-24s ", left, "");
	else
		fprintf(f, "  %-24s ", left);
	for (const char *c = help ? help : ""; *c; c++) {
		fputc(*c, f);
		if (*c == '\n')
			fprintf(f, "  %-24s ", "");
	}
	fputc('\n', f);
}

void gyr_opt_help(const struct gyr_opt_cmd *cmd, FILE *f)
{
	fprintf(f, "usage: %s %s\n", cmd->prog, cmd->synopsis ? cmd->synopsis : "[OPTIONS]");
	if (cmd->about)
		fprintf(f, "%s\n", cmd->about);
	fputc('\n', f);
	for (unsigned i = 0; i < cmd->n_opts; i++) {
		const struct gyr_opt *o = &cmd->opts[i];
		char left[64];

		if (o->hidden)
			continue;
		snprintf(left, sizeof left, "--%s%s%s", o->name, o->arg ? " " : "",
			 o->arg ? o->arg : "");
		help_row(f, left, o->help);
	}
	help_row(f, "-h, --help", "this text");
	help_row(f, "-V, --version", "the version");
	if (cmd->epilog)
		fprintf(f, "\n%s\n", cmd->epilog);
	fputs("Exit status: 0 success, 1 failure, 2 usage error.\n", f);
}

/* The row --name (or a unique prefix of it) names; NULL after a message. */
static const struct gyr_opt *find(const struct gyr_opt_cmd *cmd, const char *name, size_t n)
{
	const struct gyr_opt *hit = NULL;
	unsigned hits = 0;

	for (unsigned i = 0; i < cmd->n_opts; i++) {
		const char *r = cmd->opts[i].name;

		if (strncmp(r, name, n) != 0)
			continue;
		if (r[n] == '\0')
			return &cmd->opts[i]; /* exact */
		hit = &cmd->opts[i];
		hits++;
	}
	if (hits == 1)
		return hit;
	gyr_opt_usage(cmd, "%s option '--%.*s'", hits ? "ambiguous" : "unrecognised", (int)n,
		      name);
	return NULL;
}

/* A row's range as integers (hi at 2^64 or above: UINT64_MAX). */
static uint64_t as_u64(double x)
{
	if (!(x > 0.0))
		return 0;
	return x >= 18446744073709551615.0 ? UINT64_MAX : (uint64_t)x;
}

static int set(const struct gyr_opt_cmd *cmd, const struct gyr_opt *o, const char *val, void *dst)
{
	char *p = (char *)dst + o->off;
	char why[GYR_OPT_WHY_MAX] = "";
	uint64_t u = 0;
	double d = 0.0;
	int rc = 0;

	switch (o->kind) {
	case GYR_OPT_FLAG:
		*(bool *)(void *)p = true;
		break;
	case GYR_OPT_CLEAR:
		*(const char **)(void *)p = NULL;
		break;
	case GYR_OPT_STRING:
		*(const char **)(void *)p = val;
		break;
	case GYR_OPT_DOUBLE:
		rc = gyr_opt_number(val, o->lo, o->hi, &d, why, sizeof why);
		if (rc == 0)
			*(double *)(void *)p = d;
		break;
	case GYR_OPT_UNSIGNED:
	case GYR_OPT_U64:
		rc = gyr_opt_integer(val, as_u64(o->lo), as_u64(o->hi), &u, why, sizeof why);
		if (rc == 0 && o->kind == GYR_OPT_U64)
			*(uint64_t *)(void *)p = u;
		else if (rc == 0)
			*(unsigned *)(void *)p = (unsigned)u;
		break;
	case GYR_OPT_CHOICE:
		rc = -1;
		for (unsigned i = 0; i < o->n_names && rc; i++)
			if (!strcmp(val, o->names[i])) {
				*(unsigned *)(void *)p = o->values ? o->values[i] : i;
				rc = 0;
			}
		if (rc) {
			size_t n = (size_t)snprintf(why, sizeof why, "one of");
			for (unsigned i = 0; i < o->n_names && n < sizeof why; i++)
				n += (size_t)snprintf(why + n, sizeof why - n, "%s %s",
						      i ? "," : "", o->names[i]);
			if (n < sizeof why)
				snprintf(why + n, sizeof why - n, "; got '%s'", val);
		}
		break;
	case GYR_OPT_CALL:
		rc = o->fn ? o->fn(dst, o, val, why, sizeof why) : -1;
		break;
	}
	if (rc == 0)
		return 0;
	if (val)
		return gyr_opt_usage(cmd, "--%s %s: %s", o->name, val, why);
	return gyr_opt_usage(cmd, "--%s: %s", o->name, why);
}

static bool given(const struct gyr_opt_cmd *cmd, const char *name)
{
	for (unsigned i = 0; i < cmd->n_opts && i < GYR_OPT_MAX; i++)
		if (seen[i] && !strcmp(cmd->opts[i].name, name))
			return true;
	return false;
}

bool gyr_opt_given(const struct gyr_opt_cmd *cmd, const char *name)
{
	return cmd == last_cmd && given(cmd, name);
}

int gyr_opt_parse(const struct gyr_opt_cmd *cmd, int argc, char **argv, void *dst,
		  struct gyr_opt_args *args)
{
	bool only_args = false;
	unsigned n_args = 0;

	last_cmd = cmd;
	memset(seen, 0, sizeof seen);
	if (cmd->n_opts > GYR_OPT_MAX || cmd->max_args > GYR_OPT_ARGS_MAX)
		return gyr_opt_usage(cmd, "internal: option table too large");
	if (args)
		args->n = 0;
	for (int i = 1; i < argc; i++) {
		const char *a = argv[i], *val = NULL, *eq;
		const struct gyr_opt *o;
		size_t n;

		if (only_args || a[0] != '-' || a[1] == '\0') { /* an argument ("-": stdout) */
			if (n_args >= cmd->max_args || !args)
				return gyr_opt_usage(cmd, "unexpected argument '%s'", a);
			args->v[n_args++] = argv[i];
			args->n = n_args;
			continue;
		}
		if (!strcmp(a, "--")) {
			only_args = true;
			continue;
		}
		if (!strcmp(a, "-h") || !strcmp(a, "--help")) {
			gyr_opt_help(cmd, stdout);
			return GYR_OPT_DONE;
		}
		if (!strcmp(a, "-V") || !strcmp(a, "--version")) {
			printf("%s %s\n", cmd->prog, GYR_VERSION);
			return GYR_OPT_DONE;
		}
		if (a[1] != '-')
			return gyr_opt_usage(cmd, "unrecognised option '%s'", a);
		eq = strchr(a + 2, '=');
		n = eq ? (size_t)(eq - (a + 2)) : strlen(a + 2);
		o = find(cmd, a + 2, n);
		if (!o)
			return GYR_OPT_USAGE;
		if (o->arg) {
			if (eq)
				val = eq + 1;
			else if (i + 1 < argc)
				val = argv[++i];
			else
				return gyr_opt_usage(cmd, "--%s needs a value (%s)", o->name, o->arg);
		} else if (eq) {
			return gyr_opt_usage(cmd, "--%s takes no value", o->name);
		}
		seen[o - cmd->opts] = true;
		if (set(cmd, o, val, dst) != 0)
			return GYR_OPT_USAGE;
	}
	for (unsigned i = 0; i < cmd->n_opts; i++) {
		const struct gyr_opt *o = &cmd->opts[i];

		if (!seen[i])
			continue;
		if (o->needs && !given(cmd, o->needs))
			return gyr_opt_usage(cmd, "--%s needs --%s", o->name, o->needs);
		if (o->excludes && given(cmd, o->excludes))
			return gyr_opt_usage(cmd, "--%s and --%s exclude each other", o->name,
					     o->excludes);
	}
	if (n_args < cmd->min_args)
		return gyr_opt_usage(cmd, "%u argument%s missing (%s)", cmd->min_args - n_args,
				     cmd->min_args - n_args > 1 ? "s" : "",
				     cmd->synopsis ? cmd->synopsis : "");
	return GYR_OPT_GO;
}
