/*
 * test_journal.c - the "<N>" priority prefixes of gyrod's stderr lines:
 * stripped at the start of each line only, across calls; and whether
 * JOURNAL_STREAM names stderr.
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#include <cmocka.h>

#include "gyr_journal.h"

static void strip_all(const char *in, bool *st, char *out)
{
	size_t n = gyr_journal_strip(in, strlen(in), out, st);
	out[n] = '\0';
}

static void test_strip(void **state)
{
	char out[256];
	bool st = true;
	(void)state;

	strip_all(GYR_LOG_WARN "gyrod: a\n" GYR_LOG_INFO "b\nc<4>d\n<9>e\n<4x\n", &st, out);
	assert_string_equal(out, "gyrod: a\nb\nc<4>d\n<9>e\n<4x\n");
	assert_true(st);
	/* a line written in two pieces: the second piece is not a line start */
	strip_all("part ", &st, out);
	assert_string_equal(out, "part ");
	assert_false(st);
	strip_all("<4>rest\n<3>next\n", &st, out);
	assert_string_equal(out, "<4>rest\nnext\n");
	/* every priority 0..7 */
	st = true;
	strip_all("<0>a\n<7>b\n<8>c\n", &st, out);
	assert_string_equal(out, "a\nb\n<8>c\n");
}

static void test_is_stream(void **state)
{
	(void)state;
	assert_true(gyr_journal_is_stream("12:34", 12, 34));
	assert_false(gyr_journal_is_stream("12:34", 12, 35));
	assert_false(gyr_journal_is_stream("12:34", 13, 34));
	assert_false(gyr_journal_is_stream(NULL, 12, 34));
	assert_false(gyr_journal_is_stream("", 0, 0));
	assert_false(gyr_journal_is_stream("12:34x", 12, 34));
	assert_false(gyr_journal_is_stream("12", 12, 0));
}

int main(void)
{
	const struct CMUnitTest tests[] = {
		cmocka_unit_test(test_strip),
		cmocka_unit_test(test_is_stream),
	};
	return cmocka_run_group_tests(tests, NULL, NULL);
}
