/*
 * gyr_notify.h - systemd's notification protocol (sd_notify(3)): one
 * datagram per message to $NOTIFY_SOCKET, on a socket opened once at
 * start-up and sent with MSG_DONTWAIT, so that the cycle never creates a
 * socket nor waits for systemd.  Not under systemd (no NOTIFY_SOCKET):
 * every call is a no-op.  Safe from two threads (the counters are atomic,
 * the socket is only written after gyr_notify_open).
 */
#ifndef GYR_NOTIFY_H
#define GYR_NOTIFY_H

#include <stdatomic.h>
#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>
#include <sys/socket.h>
#include <sys/un.h>

struct gyr_notify {
	int fd;                     /* -1: not notifying */
	struct sockaddr_un addr;
	socklen_t len;
	int64_t watchdog_ns;        /* WatchdogSec, 0: none */
	atomic_ullong sent, failed; /* datagrams sent, sends that failed */
};

/* Off: fd -1, nothing counted. */
void gyr_notify_init(struct gyr_notify *n);

/* Open the socket for path ($NOTIFY_SOCKET: "/..." or "@abstract"; NULL or
 * empty: not under systemd, stays off, 0), and take the watchdog period
 * from watchdog_usec ($WATCHDOG_USEC) when watchdog_pid ($WATCHDOG_PID) is
 * NULL or names pid.  0, or -1 with a reason in why (then off). */
int gyr_notify_open(struct gyr_notify *n, const char *path, const char *watchdog_usec,
		    const char *watchdog_pid, long pid, char *why, size_t why_len);

/* One message ("READY=1", "STATUS=...", "WATCHDOG=1" ...): never blocks;
 * counted in sent or failed. */
void gyr_notify_send(struct gyr_notify *n, const char *msg);

bool gyr_notify_on(const struct gyr_notify *n);

void gyr_notify_close(struct gyr_notify *n);

#endif
