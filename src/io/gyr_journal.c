/* gyr_journal.c - "<N>" priorities on stderr (see gyr_journal.h). */
#include "gyr_journal.h"

#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

bool gyr_journal_is_stream(const char *journal_stream, unsigned long long dev,
			   unsigned long long ino)
{
	unsigned long long d, i;
	char tail;

	if (!journal_stream || sscanf(journal_stream, "%llu:%llu%c", &d, &i, &tail) != 2)
		return false;
	return d == dev && i == ino;
}

size_t gyr_journal_strip(const char *buf, size_t len, char *out, bool *at_line_start)
{
	size_t o = 0;

	for (size_t i = 0; i < len; i++) {
		if (*at_line_start && i + 2 < len && buf[i] == '<' && buf[i + 1] >= '0' &&
		    buf[i + 1] <= '7' && buf[i + 2] == '>') {
			i += 2;
			*at_line_start = false;
			continue;
		}
		out[o++] = buf[i];
		*at_line_start = buf[i] == '\n';
	}
	return o;
}

/* stdio hands the filter whole lines (line buffered); a prefix split
 * across two writes (a line longer than the buffer) is not recognised and
 * shows. */
static bool at_start = true;

static ssize_t cookie_write(void *c, const char *buf, size_t len)
{
	char out[4096];
	size_t done = 0;

	(void)c;
	while (done < len) {
		size_t chunk = len - done < sizeof out ? len - done : sizeof out;
		size_t n = gyr_journal_strip(buf + done, chunk, out, &at_start);
		size_t w = 0;

		while (w < n) {
			ssize_t r = write(STDERR_FILENO, out + w, n - w);
			if (r < 0 && errno == EINTR)
				continue;
			if (r <= 0)
				return done ? (ssize_t)done : -1;
			w += (size_t)r;
		}
		done += chunk;
	}
	return (ssize_t)len;
}

bool gyr_journal_init(void)
{
	struct stat st;
	cookie_io_functions_t io = { .read = NULL, .write = cookie_write, .seek = NULL,
				     .close = NULL };
	FILE *f;

	if (fstat(STDERR_FILENO, &st) == 0 &&
	    gyr_journal_is_stream(getenv("JOURNAL_STREAM"), (unsigned long long)st.st_dev,
				  (unsigned long long)st.st_ino))
		return true;
	f = fopencookie(NULL, "w", io);
	if (!f)
		return false; /* the prefixes then show: harmless */
	setvbuf(f, NULL, _IOLBF, 0);
	fflush(stderr);
	stderr = f;
	return false;
}
