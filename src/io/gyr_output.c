/* gyr_output.c - safe output files (see gyr_output.h). */
#include "gyr_output.h"

#include <errno.h>
#include <string.h>
#include <sys/stat.h>

int gyr_output_check(const char *path, const char *const *inputs, unsigned n_inputs, bool force,
		     char *why, size_t why_len)
{
	struct stat out, in;

	if (!strcmp(path, "-"))
		return 0;
	if (stat(path, &out) != 0) {
		if (errno == ENOENT)
			return 0; /* a new file cannot be an input */
		snprintf(why, why_len, "%s: %s", path, strerror(errno));
		return -1;
	}
	for (unsigned i = 0; i < n_inputs; i++)
		if (inputs[i] && strcmp(inputs[i], "-") && stat(inputs[i], &in) == 0 &&
		    in.st_dev == out.st_dev && in.st_ino == out.st_ino) {
			snprintf(why, why_len, "%s: is the input %s: refusing to overwrite it",
				 path, inputs[i]);
			return -1;
		}
	if (S_ISDIR(out.st_mode)) {
		snprintf(why, why_len, "%s: is a directory", path);
		return -1;
	}
	if (!force) {
		snprintf(why, why_len, "%s: exists: refusing to overwrite it (--force to do so)",
			 path);
		return -1;
	}
	return 0;
}

FILE *gyr_output_open(const char *path, const char *const *inputs, unsigned n_inputs, bool force,
		      char *why, size_t why_len)
{
	FILE *f;

	if (gyr_output_check(path, inputs, n_inputs, force, why, why_len) != 0)
		return NULL;
	if (!strcmp(path, "-"))
		return stdout;
	f = fopen(path, "w");
	if (!f)
		snprintf(why, why_len, "%s: %s", path, strerror(errno));
	return f;
}

int gyr_output_close(FILE *f)
{
	int bad = ferror(f);

	if (f == stdout)
		return fflush(f) != 0 || bad ? -1 : 0;
	return (fclose(f) != 0) | (bad != 0) ? -1 : 0;
}
