/*
 * bench/canreply.c - the minimal receive-and-reply program that
 * bench/canlat.c measures beside gyrod: it waits on a CAN_RAW socket with
 * the same adapter calls gyrod uses (poll, recvmmsg, sendmmsg) and answers
 * every trigger frame at once with one COMMAND frame (zero current, the
 * trigger's counter).  No observer, no schedule: the floor that a process
 * reacting to a frame reaches on that kernel.
 *
 *   canreply [--iface IF] [--trigger sync|sensor] [--rt-prio N] [--duration S]
 * trigger sync: answer each SYNC (as gyrod --mode sync does);
 * trigger sensor: answer each SENSOR_2, the last frame of a set.
 * Stops after --duration s (0: at SIGTERM/SIGINT); prints a JSON count.
 */
#include <errno.h>
#include <signal.h>
#include <sched.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "gyr_can.h"
#include "gyr_clock.h"
#include "gyr_json.h"
#include "gyr_socketcan.h"

static volatile sig_atomic_t stop;

static void on_signal(int sig)
{
	(void)sig;
	stop = 1;
}

int main(int argc, char **argv)
{
	const char *iface = "vcan0", *trigger = "sync";
	double duration = 0.0;
	int prio = 0;
	struct gyr_socketcan s;
	struct sigaction sa;
	uint32_t id;
	unsigned long long replies = 0, other = 0;
	int64_t end = 0;
	char why[256];
	struct gyr_json j;
	int rc;

	for (int i = 1; i < argc; i++) {
		const char *a = argv[i], *v = i + 1 < argc ? argv[i + 1] : NULL;
		if (!v)
			goto usage;
		if (!strcmp(a, "--iface"))
			iface = v;
		else if (!strcmp(a, "--trigger"))
			trigger = v;
		else if (!strcmp(a, "--rt-prio"))
			prio = atoi(v);
		else if (!strcmp(a, "--duration"))
			duration = atof(v);
		else
			goto usage;
		i++;
	}
	if (!strcmp(trigger, "sync"))
		id = GYR_CAN_ID_SYNC;
	else if (!strcmp(trigger, "sensor"))
		id = GYR_CAN_ID_SENSOR0 + 2u;
	else
		goto usage;
	if (gyr_socketcan_open(&s, iface, &id, 1, false, why, sizeof why) != 0) {
		fprintf(stderr, "canreply: %s\n", why);
		return 1;
	}
	memset(&sa, 0, sizeof sa);
	sa.sa_handler = on_signal;
	sigemptyset(&sa.sa_mask);
	sigaction(SIGINT, &sa, NULL);
	sigaction(SIGTERM, &sa, NULL);
	if (prio > 0) {
		struct sched_param sp = { .sched_priority = prio };
		if (sched_setscheduler(0, SCHED_FIFO, &sp) != 0)
			fprintf(stderr, "canreply: SCHED_FIFO %d: %s (normal scheduling)\n", prio,
				strerror(errno));
	}
	if (duration > 0.0)
		end = gyr_clock_mono_ns() + (int64_t)(duration * 1e9);
	while (!stop && (!end || gyr_clock_mono_ns() < end)) {
		struct gyr_can_frame in[16], out[16];
		unsigned n_out = 0;
		int n;

		if (gyr_socketcan_wait(&s, 100000000) <= 0)
			continue;
		n = gyr_socketcan_recv_many(&s, in, 16);
		for (int i = 0; i < n; i++) {
			struct gyr_can_msg m;
			struct gyr_can_command c[GYR_CAN_CHANNELS] = { { 0 } };

			if (gyr_can_decode(NULL, &in[i], &m) != 0) {
				other++;
				continue;
			}
			c[0].counter = m.kind == GYR_CAN_SYNC ? m.u.sync_counter : m.u.sensor.counter;
			c[0].flags = GYR_CAN_CMD_VALID;
			if (gyr_can_encode_command(NULL, c, &out[n_out]) >= 0)
				n_out++;
		}
		if (n_out)
			replies += gyr_socketcan_send_many(&s, out, n_out, NULL);
	}
	gyr_json_begin(&j, stdout, false);
	gyr_json_obj(&j, NULL);
	gyr_json_str(&j, "program", "bench-canreply");
	gyr_json_str(&j, "trigger", trigger);
	gyr_json_u64(&j, "replies", replies);
	gyr_json_u64(&j, "undecoded", other);
	gyr_json_end(&j);
	rc = gyr_json_finish(&j);
	gyr_socketcan_close(&s);
	return rc == 0 ? 0 : 1;

usage:
	fprintf(stderr, "usage: canreply [--iface IF] [--trigger sync|sensor] [--rt-prio N] "
			"[--duration S]\n");
	return 2;
}
