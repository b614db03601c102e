/*
 * gyr_configmsg.h - the GYROD_CONFIG message (lcmtypes/config_t.lcm):
 * built from a loaded configuration, encoded for the publisher
 * (gyr_lcm_pub_config), and read back from a log to rebuild the design
 * exactly (gyrod --replay): the file's text as loaded, then the command
 * line's overrides, parsed again by gyr_config; the logged gains and poles
 * check the result.
 */
#ifndef GYR_CONFIGMSG_H
#define GYR_CONFIGMSG_H

#include <stddef.h>
#include <stdint.h>

#include "gyr_config.h"
#include "gyr_design.h"
#include "lcmtypes/gyrod_config_t.h"

#define GYR_CONFIGMSG_CHANNEL "GYROD_CONFIG"

/* Fill m from c and its designs d (gyr_config_finish's), seq (0 at start,
 * +1 per accepted reload), utime (us).  The strings are not copied: m
 * points at version, source, text and overrides (NULL: ""), which must
 * outlive m's use. */
void gyr_configmsg_fill(gyrod_config_t *m, const struct gyr_config *c,
			const struct gyr_discrete d[GYR_LOOP_CHANNELS], int32_t seq, int64_t utime,
			const char *version, const char *source, const char *text,
			const char *overrides);

/* Encode m into a malloc'd buffer (*len bytes), NULL on failure. */
unsigned char *gyr_configmsg_encode(const gyrod_config_t *m, size_t *len);

/* The configuration m describes, before gyr_config_finish: the defaults,
 * m->text parsed, then m->overrides applied line by line
 * ("section.key=value", split at the last '.' before '=').  0, or -1 with
 * why. */
int gyr_configmsg_load(const gyrod_config_t *m, struct gyr_config *c, char *why, size_t why_len);

/* Do c's designs d give m's logged gains and poles (each within 1e-9
 * relative)?  0, or -1 with the first that differs in why (a gyrod that
 * designs otherwise, or a configuration changed since). */
int gyr_configmsg_check(const gyrod_config_t *m, const struct gyr_config *c,
			const struct gyr_discrete d[GYR_LOOP_CHANNELS], char *why, size_t why_len);

/* The first GYROD_CONFIG message of the LCM log at path, decoded into
 * *first (free with gyrod_config_t_decode_cleanup), and how many there are
 * in *count.  1 found, 0 none (a log from before GYROD_CONFIG, or
 * lcm-logger's without it), -1 the log cannot be read. */
int gyr_configmsg_find(const char *path, gyrod_config_t *first, unsigned *count);

#endif
