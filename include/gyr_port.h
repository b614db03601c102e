/*
 * gyr_port.h - a CAN port as a small table of transport functions, so that
 * the daemon's cycle runs the same over SocketCAN (gyr_socketcan_port) and
 * over an in-memory queue in a unit test (gyr_port_mem.h), in the manner of
 * LCM's provider table (lcm_internal.h) and its memq provider.
 *
 * Every function is called from the real-time cycle: an implementation
 * neither allocates nor blocks (wait blocks at most timeout_ns).  Opening
 * is the implementation's own business, before the first cycle.
 */
#ifndef GYR_PORT_H
#define GYR_PORT_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "gyr_can.h"

/* What the transport counts below the frames it hands over; cumulative. */
struct gyr_port_counts {
	uint64_t rx_dropped;      /* frames lost before the program read them (queue overflow) */
	uint64_t rx_error_frames; /* CAN error frames consumed */
	uint64_t rx_busoff;       /* of which reported bus-off */
	uint64_t rx_malformed;    /* reads that were no CAN or CAN FD frame */
};

struct gyr_port_ops {
	/* Up to max data frames without blocking: the number stored, 0 when
	 * none waits, or -errno (-ENETDOWN: the link is down; -EBADF: no
	 * socket, after a failed reopen). */
	int (*recv_many)(void *ctx, struct gyr_can_frame *f, unsigned max);
	/* Send n frames without blocking; the number sent, err[i] = 0 or the
	 * -errno of frame i (-ENOBUFS/-EAGAIN queue full, -ENETDOWN). */
	unsigned (*send_many)(void *ctx, const struct gyr_can_frame *f, unsigned n, int *err);
	/* Wait up to timeout_ns for a frame: 1 readable, 0 timed out, -errno. */
	int (*wait)(void *ctx, int64_t timeout_ns);
	/* The interface is up and running (false also when it is gone). */
	bool (*link_up)(void *ctx);
	/* The interface is still the one the port is bound to (false after it
	 * was deleted and created again: reopen). */
	bool (*same_iface)(void *ctx);
	/* Bind again to the re-created interface: 0, or -errno with why. */
	int (*reopen)(void *ctx, char *why, size_t why_len);
	void (*counts)(void *ctx, struct gyr_port_counts *c);
};

struct gyr_port {
	const struct gyr_port_ops *ops;
	void *ctx;
};

#endif
