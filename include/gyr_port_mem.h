/*
 * gyr_port_mem.h - an in-memory CAN port (struct gyr_port) for tests: the
 * test queues the frames the program is to receive, reads the frames it
 * sent, and takes the link down, re-creates the interface or makes the
 * reopen fail at will.  No I/O, no allocation, no kernel: the daemon's real
 * cycle runs on it in a unit test.
 */
#ifndef GYR_PORT_MEM_H
#define GYR_PORT_MEM_H

#include <stdbool.h>
#include <stdint.h>

#include "gyr_port.h"

#define GYR_PORT_MEM_FRAMES 256u

struct gyr_port_mem {
	struct gyr_can_frame rx[GYR_PORT_MEM_FRAMES]; /* waiting for the program (FIFO) */
	unsigned rx_head, rx_n;
	struct gyr_can_frame tx[GYR_PORT_MEM_FRAMES]; /* sent by the program, oldest first */
	unsigned tx_n;
	/* the interface as the test sets it */
	bool up;             /* false: receive and send fail with -ENETDOWN */
	bool recreated;      /* same_iface is false until a reopen */
	bool reopen_fails;   /* reopen fails with -ENODEV */
	bool closed;         /* a reopen failed: -EBADF until one succeeds */
	struct gyr_port_counts counts; /* the test may set rx_dropped, rx_error_frames... */
	uint64_t rx_overflow; /* frames the test pushed into a full rx queue (dropped) */
	uint64_t tx_overflow; /* frames sent beyond tx[] (sent, but not kept) */
};

/* Up, both queues empty, nothing counted. */
void gyr_port_mem_init(struct gyr_port_mem *m);

/* Queue one frame for the program; false (and counted in rx_overflow and
 * counts.rx_dropped) when the queue is full. */
bool gyr_port_mem_push(struct gyr_port_mem *m, const struct gyr_can_frame *f);

/* Forget the frames sent so far. */
void gyr_port_mem_clear_tx(struct gyr_port_mem *m);

struct gyr_port gyr_port_mem(struct gyr_port_mem *m);

#endif
