/* gyr_notify.c - systemd's notification protocol (see gyr_notify.h). */
#include "gyr_notify.h"

#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

void gyr_notify_init(struct gyr_notify *n)
{
	memset(&n->addr, 0, sizeof n->addr);
	n->fd = -1;
	n->len = 0;
	n->watchdog_ns = 0;
	atomic_init(&n->sent, 0);
	atomic_init(&n->failed, 0);
}

int gyr_notify_open(struct gyr_notify *n, const char *path, const char *watchdog_usec,
		    const char *watchdog_pid, long pid, char *why, size_t why_len)
{
	size_t len;

	gyr_notify_init(n);
	if (!path || !*path)
		return 0;
	len = strlen(path);
	if ((path[0] != '/' && path[0] != '@') || len >= sizeof n->addr.sun_path) {
		snprintf(why, why_len, "NOTIFY_SOCKET '%s' not supported; not notifying", path);
		return -1;
	}
	n->addr.sun_family = AF_UNIX;
	memcpy(n->addr.sun_path, path, len);
	if (path[0] == '@')
		n->addr.sun_path[0] = '\0'; /* abstract namespace */
	n->len = (socklen_t)(offsetof(struct sockaddr_un, sun_path) + len);
	n->fd = socket(AF_UNIX, SOCK_DGRAM | SOCK_CLOEXEC | SOCK_NONBLOCK, 0);
	if (n->fd < 0) {
		snprintf(why, why_len, "notify socket: %s; not notifying", strerror(errno));
		return -1;
	}
	if (watchdog_usec && (!watchdog_pid || strtol(watchdog_pid, NULL, 10) == pid)) {
		long long us = strtoll(watchdog_usec, NULL, 10);
		if (us > 0)
			n->watchdog_ns = us * 1000LL;
	}
	return 0;
}

void gyr_notify_send(struct gyr_notify *n, const char *msg)
{
	if (n->fd < 0)
		return;
	if (sendto(n->fd, msg, strlen(msg), MSG_DONTWAIT | MSG_NOSIGNAL,
		   (const struct sockaddr *)&n->addr, n->len) < 0)
		atomic_fetch_add_explicit(&n->failed, 1, memory_order_relaxed);
	else
		atomic_fetch_add_explicit(&n->sent, 1, memory_order_relaxed);
}

bool gyr_notify_on(const struct gyr_notify *n)
{
	return n->fd >= 0;
}

void gyr_notify_close(struct gyr_notify *n)
{
	if (n->fd >= 0)
		close(n->fd);
	n->fd = -1;
}
