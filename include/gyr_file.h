/*
 * gyr_file.h - the whole of a small file into memory (a configuration:
 * start-up and reload only, never the cycle).
 */
#ifndef GYR_FILE_H
#define GYR_FILE_H

#include <stddef.h>

/* path's bytes in a malloc'd buffer (free it), *len their count; NULL with
 * "PATH: reason" in why when it cannot be opened or read, or holds more than
 * max bytes. */
char *gyr_file_read(const char *path, size_t max, size_t *len, char *why, size_t why_len);

#endif
