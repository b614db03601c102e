/*
 * gyr_output.h - opening a tool's output file without destroying data:
 * the rules of gyrod --replay-out, gyroctl log2csv --out and gyroctl
 * simulate --csv/--plot (as lcm-logger's): an output that is one of the
 * inputs is refused whatever the options, an existing file is refused
 * unless the user said --force, "-" means stdout.  Start-up and offline
 * use only (stat, fopen).
 */
#ifndef GYR_OUTPUT_H
#define GYR_OUTPUT_H

#include <stdbool.h>
#include <stddef.h>
#include <stdio.h>

/* May path be written?  "-" (stdout) may.  Refused: path is the same file
 * as one of the n_inputs inputs (same device and inode, through links
 * too), is a directory, or exists while force is false.  0, or -1 with a
 * message (naming path) in why. */
int gyr_output_check(const char *path, const char *const *inputs, unsigned n_inputs, bool force,
		     char *why, size_t why_len);

/* gyr_output_check, then stdout for "-" or the file opened for writing.
 * NULL with why on refusal or when it cannot be opened. */
FILE *gyr_output_open(const char *path, const char *const *inputs, unsigned n_inputs, bool force,
		      char *why, size_t why_len);

/* Close what gyr_output_open gave (stdout is flushed, not closed).  0, or
 * -1 when the data did not all reach the file (a full disk shows here). */
int gyr_output_close(FILE *f);

#endif
