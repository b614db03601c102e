/*
 * gyr_socketcan.h - thin SocketCAN (CAN_RAW) adapter: open with kernel
 * filters, non-blocking receive with kernel timestamps and drop counts,
 * non-blocking send.  Converts between struct gyr_can_frame (the codec's
 * neutral frame) and the kernel's can_frame / canfd_frame.
 *
 * Everything is acquired in gyr_socketcan_open(); receive and send never
 * allocate and never block (MSG_DONTWAIT), so they may run in the cycle.
 */
#ifndef GYR_SOCKETCAN_H
#define GYR_SOCKETCAN_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "gyr_can.h"
#include "gyr_port.h"

struct gyr_socketcan {
	int fd;
	int ifindex;
	bool fd_frames;        /* CAN FD enabled on the socket */
	char iface[32];
	uint32_t rx_dropped;   /* kernel queue overflow count (SO_RXQ_OVFL), cumulative */
	uint64_t rx_error_frames;
	uint64_t rx_malformed;     /* reads of neither CAN_MTU nor CANFD_MTU bytes */
	uint32_t last_error_class; /* CAN_ERR_* class bits of the last error frame */
	uint64_t rx_busoff;        /* error frames reporting bus-off (CAN_ERR_BUSOFF) */
	uint64_t reopens;          /* successful gyr_socketcan_reopen() calls */
	/* what gyr_socketcan_open() was given, for gyr_socketcan_reopen() */
	uint32_t ids[32];
	unsigned n_ids;
};

/* Open a CAN_RAW socket on iface, receiving only the ids given (exact
 * 11-bit match) plus error frames (CAN_RAW_ERR_FILTER: bus-off, controller,
 * restarted...), with CAN FD frames enabled when fd is true, kernel
 * timestamps (SO_TIMESTAMPNS) and queue-overflow counts (SO_RXQ_OVFL); own
 * frames are not looped back to this socket.  Returns 0 or -errno, with a
 * reason in why. */
int gyr_socketcan_open(struct gyr_socketcan *s, const char *iface, const uint32_t *ids,
		       unsigned n_ids, bool fd, char *why, size_t why_len);

/* Receive one frame without blocking.  Returns 1 with *f (and *ts_ns, the
 * kernel's CLOCK_REALTIME receive time, if ts_ns is not NULL), 0 when the
 * queue is empty, 2 when an error frame was consumed (counted in
 * s->rx_error_frames; *f untouched), or -errno (ENETDOWN when the interface
 * went down). */
int gyr_socketcan_recv(struct gyr_socketcan *s, struct gyr_can_frame *f, int64_t *ts_ns);

/* Send one frame without blocking.  0, or -errno: -ENOBUFS / -EAGAIN when
 * the transmit queue is full, -ENETDOWN when the interface is down. */
int gyr_socketcan_send(struct gyr_socketcan *s, const struct gyr_can_frame *f);

/* Send n frames in as few system calls as the kernel takes (sendmmsg),
 * without blocking.  Returns the number sent; a frame the kernel refuses is
 * skipped and its -errno stored in err[i] (err may be NULL), the others are
 * still sent.  err[i] = 0 for the frames sent. */
unsigned gyr_socketcan_send_many(struct gyr_socketcan *s, const struct gyr_can_frame *f,
				 unsigned n, int *err);

/* What became of the frames a program tried to send, counted one way for
 * every program (gyrod, gyrosim). */
struct gyr_socketcan_tx_stats {
	uint64_t frames;  /* sent */
	uint64_t enobufs; /* refused: transmit queue full (ENOBUFS, EAGAIN) */
	uint64_t netdown; /* refused: interface down (ENETDOWN; EBADF while the
			     caller knows the link is down and the socket closed) */
	uint64_t other;   /* any other failure */
};

/* Count one send outcome: err 0 (sent) or the -errno of a refused frame. */
void gyr_socketcan_tx_count(struct gyr_socketcan_tx_stats *st, int err, bool link_down);

/* gyr_socketcan_send_many, every outcome counted into st; returns the
 * number sent. */
unsigned gyr_socketcan_send_counted(struct gyr_socketcan *s, const struct gyr_can_frame *f,
				    unsigned n, struct gyr_socketcan_tx_stats *st, bool link_down);

/* Receive up to max frames in one system call (recvmmsg), without blocking.
 * Error frames are consumed and counted (s->rx_error_frames) and not
 * returned; malformed ones are counted in s->rx_malformed.  Returns the
 * number of data frames stored in f[] (0 when the queue is empty), or
 * -errno (ENETDOWN when the interface went down). */
int gyr_socketcan_recv_many(struct gyr_socketcan *s, struct gyr_can_frame *f, unsigned max);

/* Wait up to timeout_ns for the socket to become readable.  1 readable,
 * 0 timed out, -errno (EINTR when a signal arrived). */
int gyr_socketcan_wait(struct gyr_socketcan *s, int64_t timeout_ns);

/* Is the interface administratively up and running (IFF_UP | IFF_RUNNING)?
 * false also when it does not exist (any more).  Works with the socket
 * closed (a helper socket asks). */
bool gyr_socketcan_link_up(struct gyr_socketcan *s);

/* Does the interface still carry the index the socket is bound to?  false
 * when it is gone or was deleted and created again (the socket must then be
 * reopened); true while it merely is down. */
bool gyr_socketcan_same_iface(const struct gyr_socketcan *s);

/* Close and open again on the same interface with the same ids and FD
 * setting (after the interface was re-created).  The counters survive.
 * 0, or -errno with a reason in why (the socket is then closed: fd = -1,
 * and every other call fails with -EBADF until a reopen succeeds). */
int gyr_socketcan_reopen(struct gyr_socketcan *s, char *why, size_t why_len);

void gyr_socketcan_close(struct gyr_socketcan *s);

/* The socket as a CAN port (gyr_port.h): the functions above. */
struct gyr_port gyr_socketcan_port(struct gyr_socketcan *s);

#endif
