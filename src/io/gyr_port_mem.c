/* gyr_port_mem.c - an in-memory CAN port for tests (see gyr_port_mem.h). */
#include "gyr_port_mem.h"

#include <errno.h>
#include <stdio.h>
#include <string.h>

void gyr_port_mem_init(struct gyr_port_mem *m)
{
	memset(m, 0, sizeof *m);
	m->up = true;
}

bool gyr_port_mem_push(struct gyr_port_mem *m, const struct gyr_can_frame *f)
{
	if (m->rx_n >= GYR_PORT_MEM_FRAMES) {
		m->rx_overflow++;
		m->counts.rx_dropped++;
		return false;
	}
	m->rx[(m->rx_head + m->rx_n) % GYR_PORT_MEM_FRAMES] = *f;
	m->rx_n++;
	return true;
}

void gyr_port_mem_clear_tx(struct gyr_port_mem *m)
{
	m->tx_n = 0;
}

static int mem_recv_many(void *ctx, struct gyr_can_frame *f, unsigned max)
{
	struct gyr_port_mem *m = ctx;
	unsigned n = 0;

	if (m->closed)
		return -EBADF;
	if (!m->up)
		return -ENETDOWN;
	while (n < max && m->rx_n) {
		f[n++] = m->rx[m->rx_head];
		m->rx_head = (m->rx_head + 1u) % GYR_PORT_MEM_FRAMES;
		m->rx_n--;
	}
	return (int)n;
}

static unsigned mem_send_many(void *ctx, const struct gyr_can_frame *f, unsigned n, int *err)
{
	struct gyr_port_mem *m = ctx;
	unsigned sent = 0;

	for (unsigned i = 0; i < n; i++) {
		int e = m->closed ? -EBADF : !m->up ? -ENETDOWN : 0;

		if (err)
			err[i] = e;
		if (e)
			continue;
		sent++;
		if (m->tx_n < GYR_PORT_MEM_FRAMES)
			m->tx[m->tx_n++] = f[i];
		else
			m->tx_overflow++;
	}
	return sent;
}

static int mem_wait(void *ctx, int64_t timeout_ns)
{
	struct gyr_port_mem *m = ctx;

	(void)timeout_ns; /* nothing arrives while the test is not running */
	if (m->closed)
		return -EBADF;
	return m->rx_n ? 1 : 0;
}

static bool mem_link_up(void *ctx)
{
	const struct gyr_port_mem *m = ctx;

	return m->up;
}

static bool mem_same_iface(void *ctx)
{
	const struct gyr_port_mem *m = ctx;

	return !m->recreated;
}

static int mem_reopen(void *ctx, char *why, size_t why_len)
{
	struct gyr_port_mem *m = ctx;

	if (m->reopen_fails) {
		m->closed = true;
		if (why && why_len)
			snprintf(why, why_len, "memory port: reopen refused by the test");
		return -ENODEV;
	}
	m->closed = false;
	m->recreated = false;
	return 0;
}

static void mem_counts(void *ctx, struct gyr_port_counts *c)
{
	const struct gyr_port_mem *m = ctx;

	*c = m->counts;
}

static const struct gyr_port_ops mem_ops = {
	.recv_many = mem_recv_many,
	.send_many = mem_send_many,
	.wait = mem_wait,
	.link_up = mem_link_up,
	.same_iface = mem_same_iface,
	.reopen = mem_reopen,
	.counts = mem_counts,
};

struct gyr_port gyr_port_mem(struct gyr_port_mem *m)
{
	struct gyr_port p = { &mem_ops, m };

	return p;
}
