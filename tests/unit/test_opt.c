/*
 * test_opt.c - the one option parser (src/io/gyr_opt.c): its number
 * parsers' accepted and refused forms (strtod/strtoull's grammar, the
 * ranges inclusive), and a table's parse: --opt VALUE and --opt=VALUE, a
 * unique prefix, "--" and "-", the arguments' count, flags that take no
 * value, needs / excludes, a hidden old spelling, a choice's values, and
 * --help / --version.  The expected values are written out by hand.
 * Usage errors print on stderr (expected in this test's output).
 */
#include <float.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>

#include <cmocka.h>

#include "gyr_opt.h"

static void test_number(void **state)
{
	char why[GYR_OPT_WHY_MAX];
	double v = -1.0;

	(void)state;
	assert_int_equal(gyr_opt_number("1e3", 0.0, 1e5, &v, why, sizeof why), 0);
	assert_true(v > 999.9999 && v < 1000.0001);
	assert_int_equal(gyr_opt_number("-2.5", -3.0, 0.0, &v, why, sizeof why), 0);
	assert_true(v > -2.5001 && v < -2.4999);
	/* the range is inclusive at both ends */
	assert_int_equal(gyr_opt_number("1", 1.0, 99.0, &v, why, sizeof why), 0);
	assert_int_equal(gyr_opt_number("99", 1.0, 99.0, &v, why, sizeof why), 0);
	v = 7.0;
	for (const char *const *s = (const char *const[]){ "abc", "", "1.5x", " 1", "nan", "inf",
							  "1e999", "100", "0.5", NULL };
	     *s; s++) {
		assert_int_equal(gyr_opt_number(*s, 1.0, 99.0, &v, why, sizeof why), -1);
		assert_non_null(strstr(why, "need a number in [1, 99]"));
	}
	assert_true(v > 6.9999 && v < 7.0001); /* untouched on error */
	assert_int_equal(gyr_opt_number(NULL, 0.0, 1.0, &v, why, sizeof why), -1);
	/* without a range: only finiteness */
	assert_int_equal(gyr_opt_number("x", -DBL_MAX, DBL_MAX, &v, why, sizeof why), -1);
	assert_non_null(strstr(why, "need a finite number, got 'x'"));
}

static void test_integer(void **state)
{
	char why[GYR_OPT_WHY_MAX];
	uint64_t v = 0;

	(void)state;
	assert_int_equal(gyr_opt_integer("007", 0, 10, &v, why, sizeof why), 0);
	assert_int_equal(v, 7);
	assert_int_equal(gyr_opt_integer("18446744073709551615", 0, UINT64_MAX, &v, why, sizeof why),
			 0);
	assert_true(v == UINT64_MAX);
	v = 3;
	for (const char *const *s = (const char *const[]){ "-1", "+1", " 1", "1.0", "0x10", "",
							  "11", "18446744073709551616", NULL };
	     *s; s++)
		assert_int_equal(gyr_opt_integer(*s, 0, 10, &v, why, sizeof why), -1);
	assert_int_equal(v, 3);
	assert_int_equal(gyr_opt_integer("4", 5, 10, &v, why, sizeof why), -1);
	assert_non_null(strstr(why, "[5, 10]"));
}

struct o {
	double rate;
	bool fd, force;
	const char *out, *url;
	unsigned mode, n;
	int calls;
	const char *last;
};

static int count(void *dst, const struct gyr_opt *row, const char *v, char *why, size_t n)
{
	struct o *o = dst;

	if (v && !strcmp(v, "bad")) {
		snprintf(why, n, "refused by %s", row->data);
		return -1;
	}
	o->calls++;
	o->last = v;
	return 0;
}

static const char *const modes[] = { "sync", "timer", "lockstep", "realtime" };
static const unsigned mode_values[] = { 10, 20, 10, 20 };

#define OFF(m) offsetof(struct o, m)
static const struct gyr_opt rows[] = {
	{ "rate", "HZ", "the rate", GYR_OPT_DOUBLE, .off = OFF(rate), .lo = 1.0, .hi = 1e5 },
	{ "rt-prio", "N", "a priority", GYR_OPT_UNSIGNED, .off = OFF(n), .lo = 1, .hi = 99 },
	{ "fd", NULL, "FD", GYR_OPT_FLAG, .off = OFF(fd) },
	{ "out", "FILE", "output", GYR_OPT_STRING, .off = OFF(out) },
	{ "force", NULL, "overwrite", GYR_OPT_FLAG, .off = OFF(force), .needs = "out" },
	{ "url", "URL", "publish", GYR_OPT_STRING, .off = OFF(url), .excludes = "no-url" },
	{ "no-url", NULL, "do not", GYR_OPT_CLEAR, .off = OFF(url) },
	{ "mode", "M", "sync | timer", GYR_OPT_CHOICE, .off = OFF(mode), .names = modes,
	  .values = mode_values, .n_names = 4 },
	{ "set", "K=V", "a key", GYR_OPT_CALL, .fn = count, .data = "set" },
	{ "sync-timeout", "S", "new", GYR_OPT_CALL, .fn = count, .data = "s" },
	{ "sync-timeout-ms", "N", NULL, GYR_OPT_CALL, .fn = count, .data = "ms", .hidden = true },
};
#undef OFF

static const struct gyr_opt_cmd cmd = { "prog sub", "[OPTIONS] A [B]", "About.", NULL, rows,
					GYR_OPT_N(rows), 1, 2 };

/* Parse the NULL-terminated words (argv[0] "prog") into *o from zero. */
static int parse(struct o *o, struct gyr_opt_args *a, const char **words)
{
	char *argv[32];
	int argc = 0;

	memset(o, 0, sizeof *o);
	argv[argc++] = (char *)"prog";
	for (; *words; words++)
		argv[argc++] = (char *)*words;
	argv[argc] = NULL;
	return gyr_opt_parse(&cmd, argc, argv, o, a);
}

#define P(...) parse(&o, &a, (const char *[]){ __VA_ARGS__, NULL })

static void test_forms(void **state)
{
	struct gyr_opt_args a;
	struct o o;

	(void)state;
	assert_int_equal(P("--rate=500", "x"), GYR_OPT_GO);
	assert_true(o.rate > 499.999 && o.rate < 500.001);
	assert_int_equal(a.n, 1);
	assert_string_equal(a.v[0], "x");
	assert_int_equal(P("--rate", "250", "x", "--fd"), GYR_OPT_GO); /* options after arguments */
	assert_true(o.rate > 249.999 && o.rate < 250.001 && o.fd);
	assert_int_equal(P("--ra", "2", "x"), GYR_OPT_GO); /* a unique prefix */
	assert_true(o.rate > 1.999 && o.rate < 2.001);
	assert_int_equal(P("--sync-timeout", "1", "x"), GYR_OPT_GO); /* exact beats the longer */
	assert_string_equal(o.last, "1");
	assert_int_equal(P("--sync-timeout-ms", "5", "x"), GYR_OPT_GO); /* hidden, still parsed */
	assert_int_equal(o.calls, 1);
	assert_int_equal(P("--out=", "x"), GYR_OPT_GO); /* an empty value is a value */
	assert_string_equal(o.out, "");
	assert_int_equal(P("-", "--", "--fd"), GYR_OPT_GO); /* "-" and what follows "--" */
	assert_int_equal(a.n, 2);
	assert_string_equal(a.v[0], "-");
	assert_string_equal(a.v[1], "--fd");
	assert_false(o.fd);
	assert_int_equal(P("--mode", "lockstep", "--mode=timer", "x"), GYR_OPT_GO);
	assert_int_equal(o.mode, 20); /* the last one, by its value */
	assert_int_equal(P("--url", "u", "x"), GYR_OPT_GO);
	assert_string_equal(o.url, "u");
	assert_int_equal(P("--set", "a", "--set", "b", "x"), GYR_OPT_GO); /* repeatable */
	assert_int_equal(o.calls, 2);
	assert_true(gyr_opt_given(&cmd, "set"));
	assert_false(gyr_opt_given(&cmd, "fd"));
}

static void test_usage_errors(void **state)
{
	struct gyr_opt_args a;
	struct o o;

	(void)state;
	assert_int_equal(P("--rate", "abc", "x"), GYR_OPT_USAGE);
	assert_int_equal(P("--rate", "0", "x"), GYR_OPT_USAGE);      /* below lo */
	assert_int_equal(P("--rt-prio", "100", "x"), GYR_OPT_USAGE); /* above hi */
	assert_int_equal(P("--rate"), GYR_OPT_USAGE);                /* no value */
	assert_int_equal(P("--fd=1", "x"), GYR_OPT_USAGE);           /* a flag takes none */
	assert_int_equal(P("--bogus", "x"), GYR_OPT_USAGE);
	assert_int_equal(P("--s", "1", "x"), GYR_OPT_USAGE); /* ambiguous: set, sync-timeout... */
	assert_int_equal(P("-x", "x"), GYR_OPT_USAGE);
	assert_int_equal(P("--mode", "fast", "x"), GYR_OPT_USAGE);
	assert_int_equal(P("--set", "bad", "x"), GYR_OPT_USAGE); /* the function refused */
	assert_int_equal(P("--force", "x"), GYR_OPT_USAGE);      /* needs --out */
	assert_int_equal(P("--force", "--out", "f", "x"), GYR_OPT_GO);
	assert_int_equal(P("--url", "u", "--no-url", "x"), GYR_OPT_USAGE); /* excludes */
	assert_int_equal(P("--fd"), GYR_OPT_USAGE);                          /* 1..2 arguments */
	assert_int_equal(P("a", "b", "c"), GYR_OPT_USAGE);
}

static void test_help_version(void **state)
{
	struct gyr_opt_args a;
	struct o o;

	(void)state;
	assert_int_equal(P("-h"), GYR_OPT_DONE); /* before the argument count is checked */
	assert_int_equal(P("x", "--help"), GYR_OPT_DONE);
	assert_int_equal(P("-V"), GYR_OPT_DONE);
	assert_int_equal(P("--version"), GYR_OPT_DONE);
}

/* --help lists every row but the hidden ones, with its value's name. */
static void test_help_text(void **state)
{
	static char text[4096];
	FILE *f = tmpfile();
	size_t n;

	(void)state;
	assert_non_null(f);
	gyr_opt_help(&cmd, f);
	rewind(f);
	n = fread(text, 1, sizeof text - 1, f);
	text[n] = '\0';
	fclose(f);
	assert_non_null(strstr(text, "usage: prog sub [OPTIONS] A [B]\n"));
	assert_non_null(strstr(text, "  --rate HZ "));
	assert_non_null(strstr(text, "  --fd "));
	assert_non_null(strstr(text, "  --sync-timeout S "));
	assert_null(strstr(text, "sync-timeout-ms"));
	assert_non_null(strstr(text, "-h, --help"));
	assert_non_null(strstr(text, "-V, --version"));
}

int main(void)
{
	const struct CMUnitTest tests[] = {
		cmocka_unit_test(test_number),     cmocka_unit_test(test_integer),
		cmocka_unit_test(test_forms),      cmocka_unit_test(test_usage_errors),
		cmocka_unit_test(test_help_version), cmocka_unit_test(test_help_text),
	};

	return cmocka_run_group_tests(tests, NULL, NULL);
}
