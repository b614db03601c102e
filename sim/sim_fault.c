/* sim_fault.c - fault injection into gyrosim's sensor stream (sim_fault.h). */
#include "sim_fault.h"

#include <float.h>
#include <inttypes.h>
#include <math.h>
#include <stdarg.h>
#include <stdlib.h>
#include <string.h>

#include "gyr_opt.h"

static const char *const kind_names[] = { "drop", "stall", "corrupt", "stuck", "burst" };
static const char *const corrupt_names[] = { "len", "value", "fd" };
static const char *const stuck_names[] = { "value", "frame" };

const char *sim_fault_kind_name(enum sim_fault_kind k)
{
	return (unsigned)k < sizeof kind_names / sizeof kind_names[0] ? kind_names[k] : "?";
}

static int fail(char *why, size_t why_len, const char *fmt, ...)
{
	va_list ap;

	va_start(ap, fmt);
	vsnprintf(why, why_len, fmt, ap);
	va_end(ap);
	return -1;
}

static int find_name(const char *s, const char *const *names, unsigned n)
{
	for (unsigned i = 0; i < n; i++)
		if (strcmp(s, names[i]) == 0)
			return (int)i;
	return -1;
}

/* A plain decimal number of seconds (no hex, no blanks), >= 0 and finite:
 * the programs' one number parser (gyr_opt) over that alphabet. */
static int parse_seconds(const char *s, double *v)
{
	char why[GYR_OPT_WHY_MAX];

	if (!*s || strspn(s, "0123456789.eE+-") != strlen(s))
		return -1;
	return gyr_opt_number(s, 0.0, DBL_MAX, v, why, sizeof why);
}

/* A decimal integer in [lo, hi]. */
static int parse_uint(const char *s, unsigned lo, unsigned hi, unsigned *v)
{
	char why[GYR_OPT_WHY_MAX];
	uint64_t x;

	if (gyr_opt_integer(s, lo, hi, &x, why, sizeof why))
		return -1;
	*v = (unsigned)x;
	return 0;
}

static uint64_t splitmix64(uint64_t *x)
{
	uint64_t z = (*x += 0x9E3779B97F4A7C15ull);

	z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
	z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
	return z ^ (z >> 31);
}

/* Uniform in [0, 1). */
static double uniform(uint64_t *x)
{
	return (double)(splitmix64(x) >> 11) * 0x1.0p-53;
}

/* The PARAM field of one kind (NULL: not given). */
static int parse_param(struct sim_fault *f, const char *p, char *why, size_t why_len)
{
	const char *pct;
	int i;

	switch (f->kind) {
	case SIM_FAULT_DROP:
		f->drop_k = f->drop_n = 1;
		if (!p)
			return 0;
		pct = strchr(p, '%');
		if (pct) {
			char num[32];
			double v;

			if (pct[1] || (size_t)(pct - p) >= sizeof num)
				return fail(why, why_len, "drop: PARAM P%% needs a number before '%%'");
			memcpy(num, p, (size_t)(pct - p));
			num[pct - p] = '\0';
			if (parse_seconds(num, &v) || !(v > 0.0) || v > 100.0)
				return fail(why, why_len, "drop: P%% must be in (0, 100], got '%s'", p);
			f->drop_p = v / 100.0;
			return 0;
		}
		{
			const char *slash = strchr(p, '/');
			char num[16];

			if (!slash || (size_t)(slash - p) >= sizeof num)
				return fail(why, why_len, "drop: PARAM is K/N or P%%, got '%s'", p);
			memcpy(num, p, (size_t)(slash - p));
			num[slash - p] = '\0';
			if (parse_uint(slash + 1, 1, 1000000, &f->drop_n) ||
			    parse_uint(num, 1, f->drop_n, &f->drop_k))
				return fail(why, why_len,
					    "drop: K/N needs integers 1 <= K <= N <= 1000000, got '%s'",
					    p);
		}
		return 0;
	case SIM_FAULT_STALL:
		f->drop_k = f->drop_n = 1;
		if (p)
			return fail(why, why_len, "stall takes no PARAM, got '%s'", p);
		return 0;
	case SIM_FAULT_CORRUPT:
		i = p ? find_name(p, corrupt_names, 3) : (int)SIM_CORRUPT_LEN;
		if (i < 0)
			return fail(why, why_len, "corrupt: PARAM is len, value or fd, got '%s'", p);
		f->corrupt = (enum sim_fault_corrupt)i;
		return 0;
	case SIM_FAULT_STUCK:
		i = p ? find_name(p, stuck_names, 2) : (int)SIM_STUCK_VALUE;
		if (i < 0)
			return fail(why, why_len, "stuck: PARAM is value or frame, got '%s'", p);
		f->stuck = (enum sim_fault_stuck)i;
		return 0;
	case SIM_FAULT_BURST:
		if (!p) {
			if (f->ticks < 2 || f->ticks > SIM_FAULT_BURST_MAX)
				return fail(why, why_len,
					    "burst: without PARAM the whole window (%" PRIu64
					    " ticks) is one burst, which needs 2..%u ticks; give N",
					    f->ticks, SIM_FAULT_BURST_MAX);
			f->burst_n = (unsigned)f->ticks;
			return 0;
		}
		if (parse_uint(p, 2, SIM_FAULT_BURST_MAX, &f->burst_n))
			return fail(why, why_len, "burst: N must be an integer in [2, %u], got '%s'",
				    SIM_FAULT_BURST_MAX, p);
		return 0;
	}
	return fail(why, why_len, "unknown kind");
}

int sim_fault_parse(struct sim_faults *fs, const char *spec, double rate_hz, uint64_t seed,
		    char *why, size_t why_len)
{
	char buf[SIM_FAULT_SPEC_MAX], *field[6];
	struct sim_fault *f;
	unsigned n = 0;
	double start, dur;
	int i;

	if (fs->n >= SIM_FAULT_MAX)
		return fail(why, why_len, "at most %u faults", SIM_FAULT_MAX);
	if (strlen(spec) >= sizeof buf)
		return fail(why, why_len, "longer than %u characters", SIM_FAULT_SPEC_MAX - 1);
	if (strspn(spec, "abcdefghijklmnopqrstuvwxyzE0123456789.:/%+-") != strlen(spec))
		return fail(why, why_len, "unexpected character '%c'",
			    spec[strspn(spec, "abcdefghijklmnopqrstuvwxyzE0123456789.:/%+-")]);
	strcpy(buf, spec);
	for (char *p = buf, *q; n < 6; p = q + 1) {
		field[n++] = p;
		q = strchr(p, ':');
		if (!q)
			break;
		*q = '\0';
	}
	if (n < 4 || n > 5)
		return fail(why, why_len, "need KIND:CHANNEL:START:DURATION[:PARAM]");
	f = &fs->f[fs->n];
	memset(f, 0, sizeof *f);
	strcpy(f->spec, spec);
	i = find_name(field[0], kind_names, sizeof kind_names / sizeof kind_names[0]);
	if (i < 0)
		return fail(why, why_len, "KIND is drop, stall, corrupt, stuck or burst, got '%s'",
			    field[0]);
	f->kind = (enum sim_fault_kind)i;
	if (parse_uint(field[1], 0, SIM_FAULT_CHANNELS - 1, &f->channel))
		return fail(why, why_len, "CHANNEL is 0, 1 or 2, got '%s'", field[1]);
	if (parse_seconds(field[2], &start))
		return fail(why, why_len, "START is a time in s (>= 0), got '%s'", field[2]);
	if (parse_seconds(field[3], &dur) || !(dur > 0.0))
		return fail(why, why_len, "DURATION is a time in s (> 0), got '%s'", field[3]);
	if (start * rate_hz > 1e12 || dur * rate_hz > 1e12)
		return fail(why, why_len, "START or DURATION too long");
	f->start = (uint64_t)llround(start * rate_hz);
	f->ticks = (uint64_t)llround(dur * rate_hz);
	if (f->ticks < 1)
		return fail(why, why_len, "DURATION %g s is less than a tick at %g Hz", dur, rate_hz);
	if (field[n - 1][0] == '\0' && n == 5)
		return fail(why, why_len, "empty PARAM");
	if (parse_param(f, n == 5 ? field[4] : NULL, why, why_len))
		return -1;
	f->rng = seed ^ (0xD1B54A32D192ED03ull * (fs->n + 1u));
	fs->n++;
	return 0;
}

int sim_faults_check(const struct sim_faults *fs, uint64_t n_ticks, char *why, size_t why_len)
{
	for (unsigned a = 0; a < fs->n; a++) {
		const struct sim_fault *f = &fs->f[a];

		if (f->start < 1)
			return fail(why, why_len,
				    "%s: starts at tick 0, the start-up handshake; START must be "
				    ">= one tick",
				    f->spec);
		if (f->start + f->ticks > n_ticks)
			return fail(why, why_len,
				    "%s: ticks %" PRIu64 "..%" PRIu64 " end after the run (%" PRIu64
				    " ticks)",
				    f->spec, f->start, f->start + f->ticks - 1, n_ticks);
		for (unsigned b = 0; b < a; b++) {
			const struct sim_fault *g = &fs->f[b];

			if (g->channel == f->channel && f->start < g->start + g->ticks &&
			    g->start < f->start + f->ticks)
				return fail(why, why_len, "%s overlaps %s on channel %u", f->spec,
					    g->spec, f->channel);
		}
	}
	return 0;
}

bool sim_faults_need_fd(const struct sim_faults *fs)
{
	for (unsigned a = 0; a < fs->n; a++)
		if (fs->f[a].kind == SIM_FAULT_CORRUPT && fs->f[a].corrupt == SIM_CORRUPT_FD)
			return true;
	return false;
}

static struct sim_fault *active(struct sim_faults *fs, unsigned j, uint64_t k)
{
	for (unsigned a = 0; a < fs->n; a++) {
		struct sim_fault *f = &fs->f[a];

		if (f->channel == j && k >= f->start && k - f->start < f->ticks)
			return f;
	}
	return NULL;
}

/* One window tick of f; the frames to send are appended at out[*n].
 * Returns whether the tick's own frame was affected. */
static bool fault_tick(struct sim_fault *f, uint64_t i, const struct gyr_can_frame *in,
		       const struct gyr_can_frame *prev, struct gyr_can_frame *out, unsigned *n)
{
	struct gyr_can_frame c = *in;

	switch (f->kind) {
	case SIM_FAULT_DROP:
	case SIM_FAULT_STALL:
		if (f->drop_p > 0.0 ? uniform(&f->rng) < f->drop_p
				    : i % f->drop_n < (uint64_t)f->drop_k)
			return true;
		out[(*n)++] = *in;
		return false;
	case SIM_FAULT_CORRUPT:
		switch (f->corrupt) {
		case SIM_CORRUPT_LEN:
			c.len = 7; /* the counter byte cut off */
			break;
		case SIM_CORRUPT_VALUE:
			c.data[4] = 0x00; /* gamma, bits 32..55: raw -2^23 */
			c.data[5] = 0x00;
			c.data[6] = 0x80;
			break;
		case SIM_CORRUPT_FD:
			c.fd = true;
			break;
		}
		out[(*n)++] = c;
		return true;
	case SIM_FAULT_STUCK:
		if (i == 0)
			f->ref = *prev;
		c = f->ref;
		if (f->stuck == SIM_STUCK_VALUE)
			c.data[7] = in->data[7]; /* the counter goes on */
		out[(*n)++] = c;
		return true;
	case SIM_FAULT_BURST:
		f->held[f->n_held++] = *in;
		if (i % f->burst_n == f->burst_n - 1u || i == f->ticks - 1u) {
			for (unsigned h = 0; h < f->n_held; h++)
				out[(*n)++] = f->held[h];
			f->n_held = 0;
			f->bursts++;
			return false;
		}
		return true;
	}
	return false;
}

unsigned sim_faults_apply(struct sim_faults *fs, uint64_t k,
			  const struct gyr_can_frame in[SIM_FAULT_CHANNELS],
			  struct gyr_can_frame *out)
{
	unsigned n = 0;

	for (unsigned j = 0; j < SIM_FAULT_CHANNELS; j++) {
		struct sim_fault *f = active(fs, j, k);
		bool hit;

		if (!f) {
			out[n++] = in[j];
			continue;
		}
		f->window_ticks++;
		/* a window starts at tick >= 1 (sim_faults_check), so prev is set */
		hit = fault_tick(f, k - f->start, &in[j], fs->have_prev ? &fs->prev[j] : &in[j],
				 out, &n);
		if (!hit) {
			f->in_run = false;
			continue;
		}
		f->frames++;
		if (!f->in_run) {
			f->in_run = true;
			f->runs++;
			f->run_len = 0;
		}
		if (++f->run_len > f->longest_run)
			f->longest_run = f->run_len;
	}
	memcpy(fs->prev, in, sizeof fs->prev);
	fs->have_prev = true;
	return n;
}

void sim_faults_json(const struct sim_faults *fs, struct gyr_json *j)
{
	gyr_json_arr(j, "faults");
	for (unsigned a = 0; a < fs->n; a++) {
		const struct sim_fault *x = &fs->f[a];

		gyr_json_obj(j, NULL);
		gyr_json_str(j, "spec", x->spec);
		gyr_json_str(j, "kind", sim_fault_kind_name(x->kind));
		gyr_json_u64(j, "channel", x->channel);
		gyr_json_u64(j, "start_tick", x->start);
		gyr_json_u64(j, "window_ticks", x->ticks);
		gyr_json_u64(j, "ticks_run", x->window_ticks);
		gyr_json_u64(j, "frames", x->frames);
		gyr_json_u64(j, "runs", x->runs);
		gyr_json_u64(j, "longest_run", x->longest_run);
		gyr_json_u64(j, "bursts", x->bursts);
		gyr_json_end(j);
	}
	gyr_json_end(j);
}
