/* gyr_configmsg.c - the GYROD_CONFIG message (see gyr_configmsg.h). */
#include "gyr_configmsg.h"

#include <complex.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <lcm/eventlog.h>

#include "gyr_can.h"

static char *str_or_empty(const char *s)
{
	return (char *)(uintptr_t)(s ? s : "");
}

void gyr_configmsg_fill(gyrod_config_t *m, const struct gyr_config *c,
			const struct gyr_discrete d[GYR_LOOP_CHANNELS], int32_t seq, int64_t utime,
			const char *version, const char *source, const char *text,
			const char *overrides)
{
	memset(m, 0, sizeof *m);
	m->utime = utime;
	m->seq = seq;
	m->version = str_or_empty(version);
	m->protocol_version = (int32_t)GYR_CAN_PROTOCOL_VERSION;
	m->rate_hz = c->loop.rate_hz;
	m->mode = c->mode == GYR_CONFIG_MODE_SYNC ? 1 : 0;
	m->fd = c->loop.fd;
	m->iface = str_or_empty(c->iface);
	m->source = str_or_empty(source);
	m->text = str_or_empty(text);
	m->overrides = str_or_empty(overrides);
	for (unsigned j = 0; j < GYR_LOOP_CHANNELS; j++) {
		struct gyr_gains g;

		if (gyr_design_gains(&c->loop.spec[j], &g, NULL, 0) != GYR_OK)
			memset(&g, 0, sizeof g); /* finish validated it: cannot happen */
		m->k1[j] = g.k1;
		m->k2[j] = g.k2;
		m->k3[j] = g.k3;
		m->p1[j] = g.p1;
		m->p2[j] = g.p2;
		for (unsigned i = 0; i < 3; i++) {
			m->obs_poles_re[3 * j + i] = creal(g.observer_poles[i]);
			m->obs_poles_im[3 * j + i] = cimag(g.observer_poles[i]);
		}
		for (unsigned i = 0; i < 2; i++) {
			m->ctl_poles_re[2 * j + i] = creal(g.control_poles[i]);
			m->ctl_poles_im[2 * j + i] = cimag(g.control_poles[i]);
		}
		if (d) {
			for (unsigned i = 0; i < 5; i++) {
				m->cl_poles_re[5 * j + i] = creal(d[j].cl_poles[i]);
				m->cl_poles_im[5 * j + i] = cimag(d[j].cl_poles[i]);
			}
			m->rho[j] = d[j].rho;
		}
	}
}

unsigned char *gyr_configmsg_encode(const gyrod_config_t *m, size_t *len)
{
	int n = gyrod_config_t_encoded_size(m);
	unsigned char *buf;

	if (n <= 0 || !len)
		return NULL;
	buf = malloc((size_t)n);
	if (!buf)
		return NULL;
	if (gyrod_config_t_encode(buf, 0, n, m) != n) {
		free(buf);
		return NULL;
	}
	*len = (size_t)n;
	return buf;
}

int gyr_configmsg_load(const gyrod_config_t *m, struct gyr_config *c, char *why, size_t why_len)
{
	struct gyr_config_error err;
	const char *p;
	unsigned line = 0;

	gyr_config_default(c);
	if (m->text && m->text[0] && gyr_config_parse(c, m->text, strlen(m->text), &err)) {
		snprintf(why, why_len, "GYROD_CONFIG's text:%u: %s", err.line, err.reason);
		return -1;
	}
	for (p = m->overrides ? m->overrides : ""; *p;) {
		const char *end = strchr(p, '\n');
		size_t n = end ? (size_t)(end - p) : strlen(p);
		char buf[GYR_CONFIG_LINE_MAX];
		char *eq, *dot;

		line++;
		if (n == 0 || n >= sizeof buf) {
			snprintf(why, why_len, "GYROD_CONFIG's override %u: empty or too long", line);
			return -1;
		}
		memcpy(buf, p, n);
		buf[n] = '\0';
		eq = strchr(buf, '=');
		if (eq)
			*eq = '\0';
		dot = eq ? strrchr(buf, '.') : NULL;
		if (!dot || dot == buf) {
			snprintf(why, why_len, "GYROD_CONFIG's override %u '%.200s': not SECTION.KEY=VALUE",
				 line, buf);
			return -1;
		}
		*dot = '\0';
		if (gyr_config_set(c, buf, dot + 1, eq + 1, 0, &err)) {
			snprintf(why, why_len, "GYROD_CONFIG's override %s.%s=%s: %s", buf, dot + 1,
				 eq + 1, err.reason);
			return -1;
		}
		p += n;
		if (*p == '\n')
			p++;
	}
	return 0;
}

static int differs(double logged, double now)
{
	double scale = fabs(logged) > 1.0 ? fabs(logged) : 1.0;
	return !(fabs(logged - now) <= 1e-9 * scale);
}

int gyr_configmsg_check(const gyrod_config_t *m, const struct gyr_config *c,
			const struct gyr_discrete d[GYR_LOOP_CHANNELS], char *why, size_t why_len)
{
	gyrod_config_t now;

	gyr_configmsg_fill(&now, c, d, 0, 0, NULL, NULL, NULL, NULL);
#define CHECK(field, n)                                                                      \
	for (unsigned i = 0; i < (n); i++)                                                   \
		if (differs(m->field[i], now.field[i])) {                                     \
			snprintf(why, why_len, "%s[%u]: logged %.17g, designed now %.17g", #field, \
				 i, m->field[i], now.field[i]);                                \
			return -1;                                                            \
		}
	if (differs(m->rate_hz, now.rate_hz)) {
		snprintf(why, why_len, "rate_hz: logged %.17g, now %.17g", m->rate_hz, now.rate_hz);
		return -1;
	}
	CHECK(k1, 3)
	CHECK(k2, 3)
	CHECK(k3, 3)
	CHECK(p1, 3)
	CHECK(p2, 3)
	CHECK(obs_poles_re, 9)
	CHECK(obs_poles_im, 9)
	CHECK(ctl_poles_re, 6)
	CHECK(ctl_poles_im, 6)
	CHECK(cl_poles_re, 15)
	CHECK(cl_poles_im, 15)
	CHECK(rho, 3)
#undef CHECK
	return 0;
}

int gyr_configmsg_find(const char *path, gyrod_config_t *first, unsigned *count)
{
	lcm_eventlog_t *log = lcm_eventlog_create(path, "r");
	lcm_eventlog_event_t *ev;
	unsigned n = 0;
	int found = 0;

	if (count)
		*count = 0;
	if (!log)
		return -1;
	while ((ev = lcm_eventlog_read_next_event(log)) != NULL) {
		if (!strcmp(ev->channel, GYR_CONFIGMSG_CHANNEL)) {
			gyrod_config_t m;
			if (gyrod_config_t_decode(ev->data, 0, ev->datalen, &m) >= 0) {
				n++;
				if (!found) {
					*first = m;
					found = 1;
				} else {
					gyrod_config_t_decode_cleanup(&m);
				}
			}
		}
		lcm_eventlog_free_event(ev);
	}
	lcm_eventlog_destroy(log);
	if (count)
		*count = n;
	return found;
}
