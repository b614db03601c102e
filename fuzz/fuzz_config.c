/*
 * fuzz_config.c - libFuzzer harness for the INI configuration parser:
 * any bytes over the defaults, then (when they parse) the cross-checks and
 * the designs.  Checked besides the sanitizers: an error names a line that
 * exists (1 .. lines of the input, or 0 for a derived error) and a
 * NUL-terminated, non-empty reason; an accepted configuration passes
 * gyr_loop_prepare and gyr_loop_init.
 */
#include <stddef.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "gyr_config.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

static void check_error(const struct gyr_config_error *e, size_t lines)
{
	if (e->line > lines || !memchr(e->reason, '\0', sizeof e->reason) || !e->reason[0])
		abort();
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
	static struct gyr_config c;
	static struct gyr_loop loop;
	struct gyr_config_error e;
	struct gyr_discrete d[GYR_LOOP_CHANNELS];
	size_t lines = 1;

	for (size_t i = 0; i < size; i++)
		lines += data[i] == '\n';
	gyr_config_default(&c);
	memset(&e, 0, sizeof e);
	if (gyr_config_parse(&c, (const char *)data, size, &e) != 0) {
		check_error(&e, lines);
		return 0;
	}
	if (gyr_config_finish(&c, d, &e) != 0) {
		check_error(&e, lines);
		return 0;
	}
	if (gyr_loop_prepare(&c.loop, d, NULL, 0) != GYR_OK ||
	    gyr_loop_init(&loop, &c.loop, NULL, 0) != GYR_OK)
		abort();
	return 0;
}
