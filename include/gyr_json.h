/*
 * gyr_json.h - the one JSON writer of gyrod, gyrosim and gyroctl.
 *
 * A streaming writer onto a FILE: objects and arrays nest, the commas are
 * its business, every string is escaped (", \, control characters; other
 * bytes pass through, so UTF-8 stays UTF-8) and a number that is not
 * finite (NaN, +-inf) is written as null, so that whatever the values the
 * output parses.  Not for the real-time cycle: it calls stdio.
 *
 *   struct gyr_json j;
 *   gyr_json_begin(&j, stdout, false);
 *   gyr_json_obj(&j, NULL);             {
 *   gyr_json_str(&j, "config", path);     "config":"..."
 *   gyr_json_num(&j, "rate_hz", 1e3);     ,"rate_hz":1000
 *   gyr_json_arr(&j, "x");                ,"x":[
 *   gyr_json_num(&j, NULL, NAN);            null
 *   gyr_json_end(&j);                     ]
 *   gyr_json_end(&j);                   }
 *   gyr_json_finish(&j);                newline; 0, or -1 if unbalanced or
 *                                       the stream has an error
 * Keys are NULL inside arrays and at the top level, a string otherwise.
 */
#ifndef GYR_JSON_H
#define GYR_JSON_H

#include <stdbool.h>
#include <stdint.h>
#include <stdio.h>

#define GYR_JSON_DEPTH 16u

struct gyr_json {
	FILE *f;
	unsigned depth;                /* open containers */
	bool first[GYR_JSON_DEPTH + 1]; /* no member yet at this depth */
	char close[GYR_JSON_DEPTH + 1]; /* '}' or ']' */
	bool pretty;                   /* top-level object's members one per line */
	bool bad;                      /* nesting misuse seen */
	const char *num_fmt;           /* printf format of gyr_json_num ("%.10g") */
};

/* Start writing onto f.  pretty: the members of the outermost object each
 * on a line of their own, indented by two spaces. */
void gyr_json_begin(struct gyr_json *j, FILE *f, bool pretty);

/* Open an object / array (as member key of the enclosing object, or as an
 * element when key is NULL), and close the innermost one. */
void gyr_json_obj(struct gyr_json *j, const char *key);
void gyr_json_arr(struct gyr_json *j, const char *key);
void gyr_json_end(struct gyr_json *j);

/* Values.  s NULL is written as null. */
void gyr_json_str(struct gyr_json *j, const char *key, const char *s);
void gyr_json_bool(struct gyr_json *j, const char *key, bool v);
void gyr_json_null(struct gyr_json *j, const char *key);
void gyr_json_u64(struct gyr_json *j, const char *key, uint64_t v);
void gyr_json_i64(struct gyr_json *j, const char *key, int64_t v);
/* v with j->num_fmt; with fmt (a printf conversion of one double: "%.6f",
 * "%.17g") in gyr_json_numf; null when v is not finite. */
void gyr_json_num(struct gyr_json *j, const char *key, double v);
void gyr_json_numf(struct gyr_json *j, const char *key, const char *fmt, double v);

/* A newline after the value; 0 when every container was closed, nothing
 * was misnested and the stream has no error, else -1. */
int gyr_json_finish(struct gyr_json *j);

#endif
