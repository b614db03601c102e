/*
 * test_notify.c - systemd's notification protocol (gyr_notify) against a
 * datagram socket of the test's own, as systemd would listen: the message
 * arrives as one datagram, byte for byte; WATCHDOG_USEC is taken only for
 * our pid; no NOTIFY_SOCKET is a silent no-op; a bad path is refused with
 * a reason; a listener that went away counts a failure, never blocks.
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

#include <cmocka.h>

#include "gyr_notify.h"

/* A listener on an abstract address unique to this process; its path as
 * NOTIFY_SOCKET gives it ("@..."). */
static int listen_abstract(char *path, size_t len)
{
	struct sockaddr_un a;
	int fd = socket(AF_UNIX, SOCK_DGRAM | SOCK_CLOEXEC, 0);
	size_t n;

	assert_true(fd >= 0);
	snprintf(path, len, "@gyrod-test-notify-%ld", (long)getpid());
	n = strlen(path);
	memset(&a, 0, sizeof a);
	a.sun_family = AF_UNIX;
	memcpy(a.sun_path, path, n);
	a.sun_path[0] = '\0';
	assert_int_equal(bind(fd, (struct sockaddr *)&a,
			      (socklen_t)(offsetof(struct sockaddr_un, sun_path) + n)),
			 0);
	return fd;
}

static void test_message_arrives(void **state)
{
	struct gyr_notify n;
	char path[64], buf[256], why[128];
	int fd = listen_abstract(path, sizeof path);
	ssize_t got;

	(void)state;
	assert_int_equal(gyr_notify_open(&n, path, "2000000", NULL, (long)getpid(), why,
					 sizeof why),
			 0);
	assert_true(gyr_notify_on(&n));
	assert_int_equal(n.watchdog_ns, 2000000000LL); /* 2 s in us -> ns */
	gyr_notify_send(&n, "READY=1\nSTATUS=running");
	got = recv(fd, buf, sizeof buf, MSG_DONTWAIT);
	assert_int_equal(got, (ssize_t)strlen("READY=1\nSTATUS=running"));
	assert_memory_equal(buf, "READY=1\nSTATUS=running", (size_t)got);
	assert_int_equal((int)atomic_load(&n.sent), 1);
	assert_int_equal((int)atomic_load(&n.failed), 0);
	/* the listener gone: counted, not blocked */
	close(fd);
	gyr_notify_send(&n, "WATCHDOG=1");
	assert_int_equal((int)atomic_load(&n.failed), 1);
	gyr_notify_close(&n);
	assert_false(gyr_notify_on(&n));
}

static void test_watchdog_for_another_pid(void **state)
{
	struct gyr_notify n;
	char path[64], why[128], other[32];
	int fd = listen_abstract(path, sizeof path);

	(void)state;
	snprintf(other, sizeof other, "%ld", (long)getpid() + 1);
	assert_int_equal(gyr_notify_open(&n, path, "500000", other, (long)getpid(), why,
					 sizeof why),
			 0);
	assert_int_equal(n.watchdog_ns, 0); /* WATCHDOG_PID is not ours */
	gyr_notify_close(&n);
	close(fd);
}

static void test_not_under_systemd(void **state)
{
	struct gyr_notify n;
	char why[128];

	(void)state;
	assert_int_equal(gyr_notify_open(&n, NULL, "1000", NULL, 1, why, sizeof why), 0);
	assert_false(gyr_notify_on(&n));
	gyr_notify_send(&n, "READY=1"); /* a no-op */
	assert_int_equal((int)atomic_load(&n.sent) + (int)atomic_load(&n.failed), 0);
	assert_int_equal(gyr_notify_open(&n, "", NULL, NULL, 1, why, sizeof why), 0);
	assert_false(gyr_notify_on(&n));
	/* a relative path is not a notify socket */
	assert_int_equal(gyr_notify_open(&n, "run/notify", NULL, NULL, 1, why, sizeof why), -1);
	assert_false(gyr_notify_on(&n));
	assert_non_null(strstr(why, "not supported"));
}

int main(void)
{
	const struct CMUnitTest tests[] = {
		cmocka_unit_test(test_message_arrives),
		cmocka_unit_test(test_watchdog_for_another_pid),
		cmocka_unit_test(test_not_under_systemd),
	};
	return cmocka_run_group_tests(tests, NULL, NULL);
}
