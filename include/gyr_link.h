/*
 * gyr_link.h - the CAN link's state machine, pure: the daemon checks the
 * link now and then (gyrod: every 100 ms, off the cycle's timed part) and
 * hands in what the adapter says; the machine says what to do and what
 * happened, and keeps the link's counters.  No I/O, no clock: time comes
 * in as an argument, so every transition is exact in a test.
 *
 * States: up, down.  A check with the interface down (or gone) while up:
 * WENT_DOWN.  A check with it up but re-created (a new index): REOPEN, the
 * caller reopens the socket and reports with gyr_link_reopened(): on
 * success REOPENED (and RECOVERED if the link was down), on failure
 * REOPEN_FAILED (and WENT_DOWN if it was up).  A check with the same
 * interface up again while down: RECOVERED.
 */
#ifndef GYR_LINK_H
#define GYR_LINK_H

#include <stdbool.h>
#include <stdint.h>

/* What a check found, a set of bits (0: nothing changed, link up). */
enum gyr_link_event {
	GYR_LINK_WENT_DOWN = 1u << 0,     /* up -> down (one down event counted) */
	GYR_LINK_REOPEN = 1u << 1,        /* action: reopen the socket, then gyr_link_reopened() */
	GYR_LINK_REOPENED = 1u << 2,      /* the socket was reopened (a re-created interface) */
	GYR_LINK_REOPEN_FAILED = 1u << 3, /* the reopen failed (counted); down until one succeeds */
	GYR_LINK_RECOVERED = 1u << 4,     /* down -> up (one recovery counted) */
};

struct gyr_link {
	bool down;
	int64_t down_since_ns;   /* when the current outage began (valid while down) */
	int64_t down_total_ns;   /* the outages that ended */
	int64_t last_outage_ns;  /* the length of the last outage that ended */
	uint64_t down_events;    /* up -> down transitions */
	uint64_t recoveries;     /* down -> up transitions */
	uint64_t reopens;        /* successful reopens */
	uint64_t reopen_failures;
	uint64_t checks_down;    /* checks that found the interface down */
};

/* Up, nothing counted. */
void gyr_link_init(struct gyr_link *l);

/* One check at now_ns: up = the interface is administratively up and
 * running, same_iface = it still has the index the socket is bound to.
 * Returns GYR_LINK_* bits: WENT_DOWN, REOPEN (the caller must reopen and
 * call gyr_link_reopened), RECOVERED, or 0. */
unsigned gyr_link_check(struct gyr_link *l, int64_t now_ns, bool up, bool same_iface);

/* The outcome of the reopen that a check's REOPEN asked for.  Returns
 * REOPENED (| RECOVERED if the link was down), or REOPEN_FAILED
 * (| WENT_DOWN if it was up). */
unsigned gyr_link_reopened(struct gyr_link *l, int64_t now_ns, bool ok);

/* Total time down at now_ns, the current outage included. */
int64_t gyr_link_down_ns(const struct gyr_link *l, int64_t now_ns);

#endif
