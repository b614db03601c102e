/*
 * gyr_lcmcsv.h - CSV printers of every project LCM type, generated at build
 * time from the lcmtypes/ files (scripts/lcm-csv-gen.py), for gyroctl log2csv.
 * A message is matched to its type by the fingerprint that starts its
 * encoding, so any channel name works.
 */
#ifndef GYR_LCMCSV_H
#define GYR_LCMCSV_H

#include <stdint.h>
#include <stdio.h>

struct gyr_lcmcsv_type {
	const char *name;                          /* e.g. "observer_t" */
	int64_t (*fingerprint)(void);              /* lcm-gen's __*_get_hash */
	void (*header)(FILE *f);                   /* the CSV header line */
	int (*row)(FILE *f, const void *data, int len); /* rows printed (a batch
							    prints one per element); -1 if it does not decode */
};

/* Terminated by an entry with name == NULL. */
extern const struct gyr_lcmcsv_type gyr_lcmcsv_types[];

#endif
