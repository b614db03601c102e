/* gyr_socketcan.c - SocketCAN CAN_RAW adapter (see gyr_socketcan.h). */
#include "gyr_socketcan.h"

#include <errno.h>
#include <net/if.h>
#include <poll.h>
#include <stdio.h>
#include <string.h>
#include <sys/ioctl.h>
#include <sys/socket.h>
#include <sys/uio.h>
#include <time.h>
#include <unistd.h>

#include <linux/can.h>
#include <linux/can/error.h>
#include <linux/can/raw.h>

#define MAX_FILTERS 32

static int fail(int err, char *why, size_t why_len, const char *what, const char *iface)
{
	if (why && why_len)
		snprintf(why, why_len, "%s %s: %s", what, iface, strerror(err));
	return -err;
}

/* Socket, filters, options and bind for s->iface / s->ids / s->fd_frames. */
static int open_socket(struct gyr_socketcan *s, char *why, size_t why_len)
{
	struct can_filter flt[MAX_FILTERS];
	struct sockaddr_can addr;
	can_err_mask_t err_mask = CAN_ERR_MASK;
	int one = 1, zero = 0, err;

	s->fd = socket(PF_CAN, SOCK_RAW | SOCK_CLOEXEC, CAN_RAW);
	if (s->fd < 0)
		return fail(errno, why, why_len, "socket(PF_CAN) for", s->iface);
	s->ifindex = (int)if_nametoindex(s->iface);
	if (s->ifindex == 0) {
		err = errno;
		goto out_close;
	}
	for (unsigned i = 0; i < s->n_ids; i++) {
		flt[i].can_id = s->ids[i];
		flt[i].can_mask = CAN_SFF_MASK | CAN_EFF_FLAG | CAN_RTR_FLAG;
	}
	if (setsockopt(s->fd, SOL_CAN_RAW, CAN_RAW_FILTER, flt,
		       (socklen_t)(s->n_ids * sizeof flt[0])) < 0 ||
	    setsockopt(s->fd, SOL_CAN_RAW, CAN_RAW_ERR_FILTER, &err_mask, sizeof err_mask) < 0 ||
	    setsockopt(s->fd, SOL_CAN_RAW, CAN_RAW_RECV_OWN_MSGS, &zero, sizeof zero) < 0 ||
	    setsockopt(s->fd, SOL_SOCKET, SO_TIMESTAMPNS, &one, sizeof one) < 0 ||
	    setsockopt(s->fd, SOL_SOCKET, SO_RXQ_OVFL, &one, sizeof one) < 0) {
		err = errno;
		goto out_close;
	}
	if (s->fd_frames &&
	    setsockopt(s->fd, SOL_CAN_RAW, CAN_RAW_FD_FRAMES, &one, sizeof one) < 0) {
		err = errno;
		goto out_close;
	}
	memset(&addr, 0, sizeof addr);
	addr.can_family = AF_CAN;
	addr.can_ifindex = s->ifindex;
	if (bind(s->fd, (struct sockaddr *)&addr, sizeof addr) < 0) {
		err = errno;
		goto out_close;
	}
	return 0;

out_close:
	close(s->fd);
	s->fd = -1;
	return fail(err, why, why_len, "CAN socket setup on", s->iface);
}

int gyr_socketcan_open(struct gyr_socketcan *s, const char *iface, const uint32_t *ids,
		       unsigned n_ids, bool fd, char *why, size_t why_len)
{
	memset(s, 0, sizeof *s);
	s->fd = -1;
	if (!iface || strlen(iface) >= IFNAMSIZ || n_ids > MAX_FILTERS ||
	    n_ids > sizeof s->ids / sizeof s->ids[0])
		return fail(EINVAL, why, why_len, "bad interface name or filter count for", "CAN");
	snprintf(s->iface, sizeof s->iface, "%s", iface);
	memcpy(s->ids, ids, n_ids * sizeof ids[0]);
	s->n_ids = n_ids;
	s->fd_frames = fd;
	return open_socket(s, why, why_len);
}

int gyr_socketcan_reopen(struct gyr_socketcan *s, char *why, size_t why_len)
{
	int rc;

	if (s->fd >= 0)
		close(s->fd);
	s->fd = -1;
	rc = open_socket(s, why, why_len);
	if (rc == 0)
		s->reopens++;
	return rc;
}

bool gyr_socketcan_same_iface(const struct gyr_socketcan *s)
{
	return s->fd >= 0 && s->ifindex != 0 && (int)if_nametoindex(s->iface) == s->ifindex;
}

#define BATCH 16
#define CTRL_LEN (CMSG_SPACE(sizeof(struct timespec)) + CMSG_SPACE(sizeof(uint32_t)))

/* One received datagram into *f.  1 data frame, 2 error frame, -EPROTO
 * malformed.  Updates the drop count and the timestamp from the cmsgs. */
static int take(struct gyr_socketcan *s, const struct canfd_frame *cf, ssize_t n,
		struct msghdr *msg, struct gyr_can_frame *f, int64_t *ts_ns)
{
	struct cmsghdr *c;

	for (c = CMSG_FIRSTHDR(msg); c; c = CMSG_NXTHDR(msg, c)) {
		if (c->cmsg_level != SOL_SOCKET)
			continue;
		if (c->cmsg_type == SO_TIMESTAMPNS && ts_ns) {
			struct timespec ts;
			memcpy(&ts, CMSG_DATA(c), sizeof ts);
			*ts_ns = (int64_t)ts.tv_sec * 1000000000LL + ts.tv_nsec;
		} else if (c->cmsg_type == SO_RXQ_OVFL) {
			memcpy(&s->rx_dropped, CMSG_DATA(c), sizeof s->rx_dropped);
		}
	}
	if (n != CAN_MTU && n != CANFD_MTU) {
		s->rx_malformed++;
		return -EPROTO;
	}
	if (cf->can_id & CAN_ERR_FLAG) {
		s->rx_error_frames++;
		s->last_error_class = cf->can_id & CAN_ERR_MASK;
		if (cf->can_id & CAN_ERR_BUSOFF)
			s->rx_busoff++;
		return 2;
	}
	f->id = cf->can_id & CAN_EFF_MASK;
	if (cf->can_id & (CAN_EFF_FLAG | CAN_RTR_FLAG))
		f->id |= 0x80000000u; /* never a valid 11-bit id: the codec rejects it */
	f->fd = (n == CANFD_MTU);
	f->len = cf->len;
	if (f->len > (f->fd ? CANFD_MAX_DLEN : CAN_MAX_DLEN))
		f->len = f->fd ? (uint8_t)CANFD_MAX_DLEN : (uint8_t)CAN_MAX_DLEN;
	memcpy(f->data, cf->data, f->len);
	memset(f->data + f->len, 0, sizeof f->data - f->len);
	return 1;
}

int gyr_socketcan_recv(struct gyr_socketcan *s, struct gyr_can_frame *f, int64_t *ts_ns)
{
	struct canfd_frame cf;
	char ctrl[CTRL_LEN];
	struct iovec iov = { .iov_base = &cf, .iov_len = sizeof cf };
	struct msghdr msg = {
		.msg_iov = &iov,
		.msg_iovlen = 1,
		.msg_control = ctrl,
		.msg_controllen = sizeof ctrl,
	};
	ssize_t n;

	n = recvmsg(s->fd, &msg, MSG_DONTWAIT);
	if (n < 0)
		return (errno == EAGAIN || errno == EWOULDBLOCK) ? 0 : -errno;
	return take(s, &cf, n, &msg, f, ts_ns);
}

int gyr_socketcan_recv_many(struct gyr_socketcan *s, struct gyr_can_frame *f, unsigned max)
{
	struct canfd_frame cf[BATCH];
	char ctrl[BATCH][CTRL_LEN];
	struct iovec iov[BATCH];
	struct mmsghdr mm[BATCH];
	unsigned want = max < BATCH ? max : BATCH, got = 0;
	int n;

	for (unsigned i = 0; i < want; i++) {
		iov[i].iov_base = &cf[i];
		iov[i].iov_len = sizeof cf[i];
		memset(&mm[i], 0, sizeof mm[i]);
		mm[i].msg_hdr.msg_iov = &iov[i];
		mm[i].msg_hdr.msg_iovlen = 1;
		mm[i].msg_hdr.msg_control = ctrl[i];
		mm[i].msg_hdr.msg_controllen = sizeof ctrl[i];
	}
	n = recvmmsg(s->fd, mm, want, MSG_DONTWAIT, NULL);
	if (n < 0)
		return (errno == EAGAIN || errno == EWOULDBLOCK) ? 0 : -errno;
	for (int i = 0; i < n; i++)
		if (take(s, &cf[i], (ssize_t)mm[i].msg_len, &mm[i].msg_hdr, &f[got], NULL) == 1)
			got++;
	return (int)got;
}

static int to_kernel(const struct gyr_socketcan *s, const struct gyr_can_frame *f,
		     struct canfd_frame *cf, size_t *mtu)
{
	if (f->len > (f->fd ? CANFD_MAX_DLEN : CAN_MAX_DLEN) || (f->fd && !s->fd_frames))
		return -EINVAL;
	memset(cf, 0, sizeof *cf);
	cf->can_id = f->id & CAN_SFF_MASK;
	cf->len = f->len;
	if (f->fd)
		cf->flags = CANFD_BRS;
	memcpy(cf->data, f->data, f->len);
	*mtu = f->fd ? CANFD_MTU : CAN_MTU;
	return 0;
}

int gyr_socketcan_send(struct gyr_socketcan *s, const struct gyr_can_frame *f)
{
	struct canfd_frame cf;
	size_t mtu;
	ssize_t n;
	int rc = to_kernel(s, f, &cf, &mtu);

	if (rc)
		return rc;
	n = send(s->fd, &cf, mtu, MSG_DONTWAIT);
	if (n < 0)
		return -errno;
	return n == (ssize_t)mtu ? 0 : -EIO;
}

unsigned gyr_socketcan_send_many(struct gyr_socketcan *s, const struct gyr_can_frame *f,
				 unsigned n, int *err)
{
	struct canfd_frame cf[BATCH];
	struct iovec iov[BATCH];
	struct mmsghdr mm[BATCH];
	unsigned sent = 0, done = 0;

	while (done < n) {
		unsigned k = 0, base = done;

		/* Frames the kernel would refuse anyway are refused here. */
		while (done < n && k < BATCH) {
			size_t mtu;
			int rc = to_kernel(s, &f[done], &cf[k], &mtu);
			if (rc) {
				if (err)
					err[done] = rc;
				done++;
				if (k == 0)
					base = done;
				else
					break;
				continue;
			}
			iov[k].iov_base = &cf[k];
			iov[k].iov_len = mtu;
			memset(&mm[k], 0, sizeof mm[k]);
			mm[k].msg_hdr.msg_iov = &iov[k];
			mm[k].msg_hdr.msg_iovlen = 1;
			k++;
			done++;
		}
		for (unsigned i = 0; i < k;) {
			int r = sendmmsg(s->fd, &mm[i], k - i, MSG_DONTWAIT);
			if (r < 0) {
				/* the frame at i failed: note it and go on with the next */
				if (err)
					err[base + i] = -errno;
				i++;
				continue;
			}
			for (int q = 0; q < r; q++)
				if (err)
					err[base + i + (unsigned)q] = 0;
			sent += (unsigned)r;
			i += (unsigned)r;
		}
	}
	return sent;
}

int gyr_socketcan_wait(struct gyr_socketcan *s, int64_t timeout_ns)
{
	struct pollfd p = { .fd = s->fd, .events = POLLIN };
	struct timespec ts = { .tv_sec = (time_t)(timeout_ns / 1000000000LL),
			       .tv_nsec = (long)(timeout_ns % 1000000000LL) };
	int rc = ppoll(&p, 1, &ts, NULL);

	if (rc < 0)
		return -errno;
	return rc > 0 ? 1 : 0;
}

bool gyr_socketcan_link_up(struct gyr_socketcan *s)
{
	struct ifreq ifr;
	int fd = s->fd, rc;

	/* SIOCGIFFLAGS works on any socket; a closed one is replaced by a
	 * short-lived helper (only while recovering, never in steady state). */
	if (fd < 0)
		fd = socket(AF_UNIX, SOCK_DGRAM | SOCK_CLOEXEC, 0);
	if (fd < 0)
		return false;
	memset(&ifr, 0, sizeof ifr);
	memcpy(ifr.ifr_name, s->iface, sizeof ifr.ifr_name - 1);
	rc = ioctl(fd, SIOCGIFFLAGS, &ifr);
	if (fd != s->fd)
		close(fd);
	if (rc < 0)
		return false;
	return (ifr.ifr_flags & IFF_UP) && (ifr.ifr_flags & IFF_RUNNING);
}

void gyr_socketcan_close(struct gyr_socketcan *s)
{
	if (s->fd >= 0)
		close(s->fd);
	s->fd = -1;
}

void gyr_socketcan_tx_count(struct gyr_socketcan_tx_stats *st, int err, bool link_down)
{
	if (err == 0)
		st->frames++;
	else if (err == -ENOBUFS || err == -EAGAIN)
		st->enobufs++;
	else if (err == -ENETDOWN || (err == -EBADF && link_down))
		st->netdown++;
	else
		st->other++;
}

unsigned gyr_socketcan_send_counted(struct gyr_socketcan *s, const struct gyr_can_frame *f,
				    unsigned n, struct gyr_socketcan_tx_stats *st, bool link_down)
{
	int err[BATCH];
	unsigned sent = 0;

	/* in chunks of what err[] holds (callers send a handful per cycle) */
	for (unsigned off = 0; off < n; off += BATCH) {
		unsigned m = n - off < BATCH ? n - off : BATCH;
		sent += gyr_socketcan_send_many(s, f + off, m, err);
		for (unsigned i = 0; i < m; i++)
			gyr_socketcan_tx_count(st, err[i], link_down);
	}
	return sent;
}

/* ---- the port table (gyr_port.h) ------------------------------------------ */

static int port_recv_many(void *ctx, struct gyr_can_frame *f, unsigned max)
{
	return gyr_socketcan_recv_many(ctx, f, max);
}

static unsigned port_send_many(void *ctx, const struct gyr_can_frame *f, unsigned n, int *err)
{
	return gyr_socketcan_send_many(ctx, f, n, err);
}

static int port_wait(void *ctx, int64_t timeout_ns)
{
	return gyr_socketcan_wait(ctx, timeout_ns);
}

static bool port_link_up(void *ctx)
{
	return gyr_socketcan_link_up(ctx);
}

static bool port_same_iface(void *ctx)
{
	return gyr_socketcan_same_iface(ctx);
}

static int port_reopen(void *ctx, char *why, size_t why_len)
{
	return gyr_socketcan_reopen(ctx, why, why_len);
}

static void port_counts(void *ctx, struct gyr_port_counts *c)
{
	const struct gyr_socketcan *s = ctx;

	c->rx_dropped = s->rx_dropped;
	c->rx_error_frames = s->rx_error_frames;
	c->rx_busoff = s->rx_busoff;
	c->rx_malformed = s->rx_malformed;
}

static const struct gyr_port_ops socketcan_ops = {
	.recv_many = port_recv_many,
	.send_many = port_send_many,
	.wait = port_wait,
	.link_up = port_link_up,
	.same_iface = port_same_iface,
	.reopen = port_reopen,
	.counts = port_counts,
};

struct gyr_port gyr_socketcan_port(struct gyr_socketcan *s)
{
	struct gyr_port p = { &socketcan_ops, s };

	return p;
}
