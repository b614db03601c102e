/* gyr_json.c - the JSON writer (see gyr_json.h). */
#include "gyr_json.h"

#include <inttypes.h>
#include <math.h>
#include <string.h>

void gyr_json_begin(struct gyr_json *j, FILE *f, bool pretty)
{
	memset(j, 0, sizeof *j);
	j->f = f;
	j->first[0] = true;
	j->pretty = pretty;
	j->num_fmt = "%.10g";
}

static void put_escaped(FILE *f, const char *s)
{
	fputc('"', f);
	for (const unsigned char *c = (const unsigned char *)s; *c; c++) {
		switch (*c) {
		case '"':
			fputs("\\\"", f);
			break;
		case '\\':
			fputs("\\\\", f);
			break;
		case '\n':
			fputs("\\n", f);
			break;
		case '\t':
			fputs("\\t", f);
			break;
		case '\r':
			fputs("\\r", f);
			break;
		default:
			if (*c < 0x20 || *c == 0x7f)
				fprintf(f, "\\u%04x", *c);
			else
				fputc(*c, f);
		}
	}
	fputc('"', f);
}

/* The separator and the key before a value at the current depth. */
static void member(struct gyr_json *j, const char *key)
{
	bool in_obj = j->depth > 0 && j->close[j->depth] == '}';

	if (in_obj != (key != NULL) || (j->depth == 0 && !j->first[0]))
		j->bad = true;
	if (!j->first[j->depth])
		fputc(',', j->f);
	if (j->pretty && j->depth == 1)
		fputs("\n  ", j->f);
	j->first[j->depth] = false;
	if (key) {
		put_escaped(j->f, key);
		fputs(j->pretty && j->depth == 1 ? ": " : ":", j->f);
	}
}

static void open_container(struct gyr_json *j, const char *key, char o, char c)
{
	member(j, key);
	fputc(o, j->f);
	if (j->depth >= GYR_JSON_DEPTH) {
		j->bad = true;
		return;
	}
	j->depth++;
	j->first[j->depth] = true;
	j->close[j->depth] = c;
}

void gyr_json_obj(struct gyr_json *j, const char *key)
{
	open_container(j, key, '{', '}');
}

void gyr_json_arr(struct gyr_json *j, const char *key)
{
	open_container(j, key, '[', ']');
}

void gyr_json_end(struct gyr_json *j)
{
	if (j->depth == 0) {
		j->bad = true;
		return;
	}
	if (j->pretty && j->depth == 1)
		fputc('\n', j->f);
	fputc(j->close[j->depth], j->f);
	j->depth--;
}

void gyr_json_str(struct gyr_json *j, const char *key, const char *s)
{
	member(j, key);
	if (s)
		put_escaped(j->f, s);
	else
		fputs("null", j->f);
}

void gyr_json_bool(struct gyr_json *j, const char *key, bool v)
{
	member(j, key);
	fputs(v ? "true" : "false", j->f);
}

void gyr_json_null(struct gyr_json *j, const char *key)
{
	member(j, key);
	fputs("null", j->f);
}

void gyr_json_u64(struct gyr_json *j, const char *key, uint64_t v)
{
	member(j, key);
	fprintf(j->f, "%" PRIu64, v);
}

void gyr_json_i64(struct gyr_json *j, const char *key, int64_t v)
{
	member(j, key);
	fprintf(j->f, "%" PRId64, v);
}

void gyr_json_numf(struct gyr_json *j, const char *key, const char *fmt, double v)
{
	member(j, key);
	if (isfinite(v))
		fprintf(j->f, fmt, v);
	else
		fputs("null", j->f);
}

void gyr_json_num(struct gyr_json *j, const char *key, double v)
{
	gyr_json_numf(j, key, j->num_fmt, v);
}

int gyr_json_finish(struct gyr_json *j)
{
	fputc('\n', j->f);
	return j->bad || j->depth != 0 || ferror(j->f) ? -1 : 0;
}
