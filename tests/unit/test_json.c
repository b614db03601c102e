/*
 * test_json.c - the JSON writer (src/io/gyr_json.c): strings escaped, what
 * is not a finite number written as null, commas and nesting, misuse and
 * write errors reported.  The expected texts are written out by hand from
 * RFC 8259's grammar; tests/unit/test_outputs.py parses every program's
 * output with Python's json module.
 */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>

#include <cmocka.h>

#include "gyr_json.h"

static char text[4096];

/* What j wrote into f since it was opened, NUL-terminated. */
static const char *contents(FILE *f)
{
	size_t n;

	rewind(f);
	n = fread(text, 1, sizeof text - 1, f);
	text[n] = '\0';
	fclose(f);
	return text;
}

static void test_strings_escaped(void **state)
{
	struct gyr_json j;
	FILE *f = tmpfile();

	(void)state;
	assert_non_null(f);
	gyr_json_begin(&j, f, false);
	gyr_json_obj(&j, NULL);
	gyr_json_str(&j, "interface", "\"can0\"");
	gyr_json_str(&j, "path", "C:\\x\\y.ini");
	gyr_json_str(&j, "ctl", "a\nb\tc\r\x01\x7f");
	gyr_json_str(&j, "utf8", "\xc2\xb5s");
	gyr_json_str(&j, "none", NULL);
	gyr_json_str(&j, "k\"ey", "");
	gyr_json_end(&j);
	assert_int_equal(gyr_json_finish(&j), 0);
	assert_string_equal(contents(f),
			    "{\"interface\":\"\\\"can0\\\"\",\"path\":\"C:\\\\x\\\\y.ini\","
			    "\"ctl\":\"a\\nb\\tc\\r\\u0001\\u007f\",\"utf8\":\"\xc2\xb5s\","
			    "\"none\":null,\"k\\\"ey\":\"\"}\n");
}

static void test_numbers(void **state)
{
	struct gyr_json j;
	FILE *f = tmpfile();

	(void)state;
	assert_non_null(f);
	gyr_json_begin(&j, f, false);
	gyr_json_arr(&j, NULL);
	gyr_json_num(&j, NULL, 0.1);
	gyr_json_num(&j, NULL, NAN);
	gyr_json_num(&j, NULL, INFINITY);
	gyr_json_num(&j, NULL, -INFINITY);
	gyr_json_num(&j, NULL, -2.5e-300);
	gyr_json_numf(&j, NULL, "%.3f", 1.0 / 3.0);
	gyr_json_numf(&j, NULL, "%.3f", NAN);
	gyr_json_u64(&j, NULL, UINT64_MAX);
	gyr_json_i64(&j, NULL, INT64_MIN);
	gyr_json_bool(&j, NULL, true);
	gyr_json_bool(&j, NULL, false);
	gyr_json_null(&j, NULL);
	gyr_json_end(&j);
	assert_int_equal(gyr_json_finish(&j), 0);
	assert_string_equal(contents(f), "[0.1,null,null,null,-2.5e-300,0.333,null,"
					 "18446744073709551615,-9223372036854775808,true,false,"
					 "null]\n");
}

static void test_nesting_and_pretty(void **state)
{
	struct gyr_json j;
	FILE *f = tmpfile();

	(void)state;
	assert_non_null(f);
	gyr_json_begin(&j, f, true);
	gyr_json_obj(&j, NULL);
	gyr_json_u64(&j, "a", 1);
	gyr_json_arr(&j, "b");
	gyr_json_obj(&j, NULL);
	gyr_json_end(&j);
	gyr_json_arr(&j, NULL);
	gyr_json_end(&j);
	gyr_json_end(&j);
	gyr_json_obj(&j, "c");
	gyr_json_num(&j, "d", 2.0);
	gyr_json_end(&j);
	gyr_json_end(&j);
	assert_int_equal(gyr_json_finish(&j), 0);
	assert_string_equal(contents(f), "{\n  \"a\": 1,\n  \"b\": [{},[]],\n  \"c\": {\"d\":2}\n}\n");
}

/* Misuse makes finish fail: a member without a key in an object, a key in an
 * array, a second top-level value, an end too many, a container left open,
 * nesting deeper than GYR_JSON_DEPTH. */
static void test_misuse_reported(void **state)
{
	struct gyr_json j;
	FILE *f;

	(void)state;
	f = tmpfile();
	gyr_json_begin(&j, f, false);
	gyr_json_obj(&j, NULL);
	gyr_json_u64(&j, NULL, 1);
	gyr_json_end(&j);
	assert_int_equal(gyr_json_finish(&j), -1);
	fclose(f);

	f = tmpfile();
	gyr_json_begin(&j, f, false);
	gyr_json_arr(&j, NULL);
	gyr_json_u64(&j, "k", 1);
	gyr_json_end(&j);
	assert_int_equal(gyr_json_finish(&j), -1);
	fclose(f);

	f = tmpfile();
	gyr_json_begin(&j, f, false);
	gyr_json_u64(&j, NULL, 1);
	gyr_json_u64(&j, NULL, 2);
	assert_int_equal(gyr_json_finish(&j), -1);
	fclose(f);

	f = tmpfile();
	gyr_json_begin(&j, f, false);
	gyr_json_end(&j);
	assert_int_equal(gyr_json_finish(&j), -1);
	fclose(f);

	f = tmpfile();
	gyr_json_begin(&j, f, false);
	gyr_json_obj(&j, NULL);
	assert_int_equal(gyr_json_finish(&j), -1);
	fclose(f);

	f = tmpfile();
	gyr_json_begin(&j, f, false);
	for (unsigned i = 0; i <= GYR_JSON_DEPTH; i++)
		gyr_json_arr(&j, NULL);
	for (unsigned i = 0; i < GYR_JSON_DEPTH; i++)
		gyr_json_end(&j);
	assert_int_equal(gyr_json_finish(&j), -1);
	fclose(f);
}

/* A stream that cannot be written (opened read-only): finish says so. */
static void test_write_error_reported(void **state)
{
	struct gyr_json j;
	FILE *f = fopen("/dev/null", "r");

	(void)state;
	assert_non_null(f);
	gyr_json_begin(&j, f, false);
	gyr_json_obj(&j, NULL);
	gyr_json_str(&j, "a", "b");
	gyr_json_end(&j);
	assert_int_equal(gyr_json_finish(&j), -1);
	fclose(f);
}

int main(void)
{
	const struct CMUnitTest tests[] = {
		cmocka_unit_test(test_strings_escaped),
		cmocka_unit_test(test_numbers),
		cmocka_unit_test(test_nesting_and_pretty),
		cmocka_unit_test(test_misuse_reported),
		cmocka_unit_test(test_write_error_reported),
	};
	return cmocka_run_group_tests(tests, NULL, NULL);
}
