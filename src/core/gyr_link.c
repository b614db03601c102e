/* gyr_link.c - the CAN link's state machine (see gyr_link.h). */
#include "gyr_link.h"

#include <string.h>

void gyr_link_init(struct gyr_link *l)
{
	memset(l, 0, sizeof *l);
}

static unsigned go_down(struct gyr_link *l, int64_t now_ns)
{
	if (l->down)
		return 0;
	l->down = true;
	l->down_events++;
	l->down_since_ns = now_ns;
	return GYR_LINK_WENT_DOWN;
}

static unsigned come_back(struct gyr_link *l, int64_t now_ns)
{
	if (!l->down)
		return 0;
	l->down = false;
	l->recoveries++;
	l->last_outage_ns = now_ns - l->down_since_ns;
	l->down_total_ns += l->last_outage_ns;
	return GYR_LINK_RECOVERED;
}

unsigned gyr_link_check(struct gyr_link *l, int64_t now_ns, bool up, bool same_iface)
{
	if (!up) {
		l->checks_down++;
		return go_down(l, now_ns);
	}
	if (!same_iface)
		return GYR_LINK_REOPEN;
	return come_back(l, now_ns);
}

unsigned gyr_link_reopened(struct gyr_link *l, int64_t now_ns, bool ok)
{
	if (!ok) {
		l->reopen_failures++;
		return GYR_LINK_REOPEN_FAILED | go_down(l, now_ns);
	}
	l->reopens++;
	return GYR_LINK_REOPENED | come_back(l, now_ns);
}

int64_t gyr_link_down_ns(const struct gyr_link *l, int64_t now_ns)
{
	return l->down_total_ns + (l->down ? now_ns - l->down_since_ns : 0);
}
