/*
 * gyr_opt.h - the one command-line parser of gyrod, gyrosim and gyroctl.
 *
 * A command (a program, or one of gyroctl's subcommands) is one table of
 * options; the table drives both the parser and --help, so the two cannot
 * drift.  Each row names the member of the caller's options struct it sets
 * (offsetof), or a function for what a member cannot hold.
 *
 * GNU conventions: --name VALUE and --name=VALUE, a unique prefix of a
 * name, "--" ends the options, "-" is an argument (stdout).  Every command
 * has -h/--help (its table, on stdout) and -V/--version ("PROG VERSION",
 * GYR_VERSION, which the Makefile defines once for all three programs).
 * Exit status convention: 0 success, 1 run-time failure, 2 usage error.
 *
 * Adding an option: one row, e.g.
 *
 *   #define OFF(m) offsetof(struct options, m)
 *   static const struct gyr_opt opts[] = {
 *       { "rate", "HZ", "tick rate (1000)", GYR_OPT_DOUBLE, .off = OFF(rate_hz),
 *         .lo = 1.0, .hi = 1e5 },
 *       { "fd", NULL, "CAN FD frames", GYR_OPT_FLAG, .off = OFF(fd) },
 *       { "replay-out", "FILE", "...", GYR_OPT_STRING, .off = OFF(out), .needs = "replay" },
 *       { "sync-timeout-ms", "N", NULL, GYR_OPT_CALL, .fn = old_ms, .hidden = true },
 *   };
 *   static const struct gyr_opt_cmd cmd = { "gyrosim", "[OPTIONS]", "about...",
 *       NULL, opts, GYR_OPT_N(opts) };
 *   rc = gyr_opt_parse(&cmd, argc, argv, &o, NULL);
 *   if (rc != GYR_OPT_GO)
 *       return rc == GYR_OPT_DONE ? 0 : 2;
 *
 * help: may hold '\n' (continued under the first line's column).  arg: the
 * value's name in --help; NULL for an option without a value.  needs /
 * excludes: another option's name; given without it (with it) the parse
 * fails with a usage error.  Not for the real-time cycle (stdio).
 */
#ifndef GYR_OPT_H
#define GYR_OPT_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>

/* gyr_opt_parse's results. */
#define GYR_OPT_GO    0 /* parsed: run */
#define GYR_OPT_DONE  1 /* --help or --version printed: exit 0 */
#define GYR_OPT_USAGE 2 /* a usage error printed on stderr: exit 2 */

/* The largest table (rows) and message gyr_opt_parse handles. */
#define GYR_OPT_MAX     96u
#define GYR_OPT_WHY_MAX 240u
#define GYR_OPT_ARGS_MAX 16u /* max_args at most this */

enum gyr_opt_kind {
	GYR_OPT_FLAG,     /* no value: the bool at off becomes true */
	GYR_OPT_CLEAR,    /* no value: the const char * at off becomes NULL */
	GYR_OPT_STRING,   /* the const char * at off points at the value */
	GYR_OPT_DOUBLE,   /* a finite number in [lo, hi] into the double at off */
	GYR_OPT_UNSIGNED, /* a decimal integer in [lo, hi] into the unsigned at off */
	GYR_OPT_U64,      /* a decimal integer in [lo, hi] into the uint64_t at off */
	GYR_OPT_CHOICE,   /* one of names[]: values[i] (or i) into the unsigned at off */
	GYR_OPT_CALL      /* fn(dst, row, value) (value NULL when arg is NULL) */
};

struct gyr_opt;

/* GYR_OPT_CALL: 0, or -1 with the reason in why (the parser adds
 * "--name VALUE: " in front). */
typedef int (*gyr_opt_fn)(void *dst, const struct gyr_opt *row, const char *value, char *why,
			  size_t why_len);

struct gyr_opt {
	const char *name;              /* without "--" */
	const char *arg;               /* value's name; NULL: no value */
	const char *help;
	enum gyr_opt_kind kind;
	size_t off;                    /* offsetof(options struct, member) */
	double lo, hi;                 /* DOUBLE, UNSIGNED, U64: the range */
	const char *const *names;      /* CHOICE: the accepted words */
	const unsigned *values;        /* CHOICE: their values (NULL: the index) */
	unsigned n_names;
	gyr_opt_fn fn;                 /* CALL */
	const char *data;              /* CALL: for fn (e.g. a config key) */
	const char *needs, *excludes;  /* another row's name, or NULL */
	bool hidden;                   /* an old spelling: parsed, not in --help */
};

struct gyr_opt_cmd {
	const char *prog;              /* "gyrod", "gyroctl gains" */
	const char *synopsis;          /* after prog in "usage: ": "[OPTIONS] LOG" */
	const char *about;             /* under the usage line; may be NULL */
	const char *epilog;            /* after the options; may be NULL */
	const struct gyr_opt *opts;
	unsigned n_opts;
	unsigned min_args, max_args;   /* arguments that are not options */
};

#define GYR_OPT_N(table) ((unsigned)(sizeof(table) / sizeof((table)[0])))

/* The arguments that are not options, in order. */
struct gyr_opt_args {
	unsigned n;
	char *v[GYR_OPT_ARGS_MAX];     /* pointers into argv */
};

/* Parse argv[1..argc) (argv[0] is the program or subcommand) into dst,
 * which holds the defaults.  args (may be NULL when max_args is 0)
 * receives the other arguments; their count must lie in [min_args,
 * max_args].  Returns GYR_OPT_GO, GYR_OPT_DONE (help or version printed on
 * stdout) or GYR_OPT_USAGE ("PROG: reason" and "Try 'PROG --help'." on
 * stderr). */
int gyr_opt_parse(const struct gyr_opt_cmd *cmd, int argc, char **argv, void *dst,
		  struct gyr_opt_args *args);

/* Whether the option name was given in the last gyr_opt_parse (for the
 * cross-checks a table cannot express). */
bool gyr_opt_given(const struct gyr_opt_cmd *cmd, const char *name);

/* --help's text onto f. */
void gyr_opt_help(const struct gyr_opt_cmd *cmd, FILE *f);

/* A usage error found after the parse: "PROG: MESSAGE" and the hint on
 * stderr; returns GYR_OPT_USAGE. */
int gyr_opt_usage(const struct gyr_opt_cmd *cmd, const char *fmt, ...)
	__attribute__((format(printf, 2, 3)));

/* The one number parser: all of s (no leading blank) a finite number in
 * [lo, hi] (strtod: decimal, exponent, hex float).  0, or -1 with the reason in why. */
int gyr_opt_number(const char *s, double lo, double hi, double *v, char *why, size_t why_len);

/* All of s a decimal integer in [lo, hi] (no sign).  0 or -1 with why. */
int gyr_opt_integer(const char *s, uint64_t lo, uint64_t hi, uint64_t *v, char *why,
		    size_t why_len);

#endif
