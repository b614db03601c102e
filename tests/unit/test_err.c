/*
 * test_err.c - the one error-code family (gyr_err.h): every module's code
 * is distinct from every other and from any -errno (-1..-4095), lies in its
 * module's block of 100, and has a name of its own; -errno is named as
 * strerror names it.
 */
#include <errno.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#include <cmocka.h>

#include "gyr_can.h"
#include "gyr_comp.h"
#include "gyr_err.h"
#include "gyr_eval.h"
#include "gyr_plant.h"
#include "gyr_poly.h"

static const struct {
	int code, base;
} codes[] = {
	{ GYR_EINVAL, GYR_E_CORE_BASE },          { GYR_ENOCONV, GYR_E_CORE_BASE },
	{ GYR_ESINGULAR, GYR_E_CORE_BASE },       { GYR_EUNSTABLE, GYR_E_CORE_BASE },
	{ GYR_EPERIOD, GYR_E_CORE_BASE },         { GYR_PLANT_EINVAL, GYR_E_PLANT_BASE },
	{ GYR_PLANT_EPARAM, GYR_E_PLANT_BASE },   { GYR_PLANT_EUNSTABLE, GYR_E_PLANT_BASE },
	{ GYR_PLANT_ENOSPACE, GYR_E_PLANT_BASE }, { GYR_PLANT_EDIVERGED, GYR_E_PLANT_BASE },
	{ GYR_CAN_EINVAL, GYR_E_CAN_BASE },       { GYR_CAN_EUNKNOWN_ID, GYR_E_CAN_BASE },
	{ GYR_CAN_EBAD_LEN, GYR_E_CAN_BASE },     { GYR_CAN_EBAD_FORMAT, GYR_E_CAN_BASE },
	{ GYR_CAN_EBAD_VALUE, GYR_E_CAN_BASE },   { GYR_CAN_EID_RANGE, GYR_E_CAN_BASE },
	{ GYR_CAN_EID_DUP, GYR_E_CAN_BASE },      { GYR_COMP_EINVAL, GYR_E_COMP_BASE },
	{ GYR_EVAL_EINVAL, GYR_E_EVAL_BASE },     { GYR_EVAL_EDESIGN, GYR_E_EVAL_BASE },
	{ GYR_EVAL_EPLANT, GYR_E_EVAL_BASE },
};
#define N_CODES (sizeof codes / sizeof codes[0])

static void test_distinct_and_in_blocks(void **state)
{
	(void)state;
	for (size_t i = 0; i < N_CODES; i++) {
		assert_true(codes[i].code < -GYR_ERRNO_MAX); /* never an -errno */
		assert_true(codes[i].code < codes[i].base && codes[i].code > codes[i].base - 100);
		for (size_t k = i + 1; k < N_CODES; k++)
			assert_int_not_equal(codes[i].code, codes[k].code);
	}
	/* the blocks themselves do not overlap */
	assert_true(GYR_E_CORE_BASE - 100 >= GYR_E_PLANT_BASE);
	assert_true(GYR_E_PLANT_BASE - 100 >= GYR_E_CAN_BASE);
	assert_true(GYR_E_CAN_BASE - 100 >= GYR_E_COMP_BASE);
	assert_true(GYR_E_COMP_BASE - 100 >= GYR_E_EVAL_BASE);
	assert_true(GYR_E_EVAL_BASE - 100 >= GYR_E_LAST_BASE);
}

static void test_names(void **state)
{
	(void)state;
	for (size_t i = 0; i < N_CODES; i++) {
		const char *t = gyr_strerror(codes[i].code);

		assert_non_null(t);
		assert_string_not_equal(t, "unknown error code");
		for (size_t k = i + 1; k < N_CODES; k++)
			assert_string_not_equal(t, gyr_strerror(codes[k].code));
	}
	assert_string_equal(gyr_strerror(0), "ok");
	assert_string_equal(gyr_strerror(-EINVAL), strerror(EINVAL));
	assert_string_equal(gyr_strerror(-ENOBUFS), strerror(ENOBUFS));
	assert_string_equal(gyr_strerror(GYR_E_CORE_BASE), "unknown error code");
	assert_string_equal(gyr_strerror(-100000), "unknown error code");
	assert_string_equal(gyr_strerror(5), "unknown error code");
}

int main(void)
{
	const struct CMUnitTest tests[] = {
		cmocka_unit_test(test_distinct_and_in_blocks),
		cmocka_unit_test(test_names),
	};

	return cmocka_run_group_tests(tests, NULL, NULL);
}
