/* gyr_counters.c - the counter list's code (see gyr_counters.h). */
#include "gyr_counters.h"

#include <string.h>

#define COPY_LOOP_(name) c->name = n->name;
#define COPY_D_(name)
#define COPY_DEC_(name) c->name = n->dec.name;
#define COPY_(src, rej, name, unit, who, meaning) COPY_##src##_(name)
#define COPY_CH_LOOP_(name) memcpy(c->name, n->name, sizeof c->name);
#define COPY_CH_(src, rej, name, unit, who, meaning) COPY_CH_##src##_(name)

void gyr_counters_from_loop(struct gyr_counters *c, const struct gyr_loop_counters *n)
{
	GYR_COUNTERS(COPY_, COPY_CH_)
}

/* only LOOP rows may be rej 1: a D row would not compile here */
#define REJ_1_LOOP_(name) +n->name
#define REJ_1_DEC_(name) +n->dec.name
#define REJ_0_LOOP_(name)
#define REJ_0_DEC_(name)
#define REJ_0_D_(name)
#define REJ_(src, rej, name, unit, who, meaning) REJ_##rej##_##src##_(name)
#define REJ_CH_(src, rej, name, unit, who, meaning)

uint64_t gyr_counters_rejected(const struct gyr_loop_counters *n)
{
	return 0u GYR_COUNTERS(REJ_, REJ_CH_);
}
