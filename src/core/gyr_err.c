/* gyr_err.c - names of the one error-code family (see gyr_err.h). */
#include "gyr_err.h"

#include <string.h>

#include "gyr_can.h"
#include "gyr_comp.h"
#include "gyr_eval.h"
#include "gyr_plant.h"
#include "gyr_poly.h"

static const struct {
	int code;
	const char *text;
} names[] = {
	{ GYR_EINVAL, "argument non-physical, NaN or out of range" },
	{ GYR_ENOCONV, "iteration did not converge" },
	{ GYR_ESINGULAR, "matrix singular" },
	{ GYR_EUNSTABLE, "design unstable or without margin at the period" },
	{ GYR_EPERIOD, "loop period too long for the poles" },
	{ GYR_PLANT_EINVAL, "plant: bad argument" },
	{ GYR_PLANT_EPARAM, "plant: parameter out of range or not finite" },
	{ GYR_PLANT_EUNSTABLE, "plant: rebalance loop unstable" },
	{ GYR_PLANT_ENOSPACE, "plant: profile full" },
	{ GYR_PLANT_EDIVERGED, "plant: integration diverged" },
	{ GYR_CAN_EINVAL, "CAN: bad argument" },
	{ GYR_CAN_EUNKNOWN_ID, "CAN: unknown identifier" },
	{ GYR_CAN_EBAD_LEN, "CAN: wrong payload length" },
	{ GYR_CAN_EBAD_FORMAT, "CAN: FD flag does not match the message" },
	{ GYR_CAN_EBAD_VALUE, "CAN: raw value outside the signal's range" },
	{ GYR_CAN_EID_RANGE, "CAN: identifier above 0x7FF" },
	{ GYR_CAN_EID_DUP, "CAN: two messages share an identifier" },
	{ GYR_COMP_EINVAL, "compensation: bad argument" },
	{ GYR_EVAL_EINVAL, "evaluation: bad configuration or unknown scenario" },
	{ GYR_EVAL_EDESIGN, "evaluation: the loop refused its configuration" },
	{ GYR_EVAL_EPLANT, "evaluation: the plant refused or diverged" },
};

const char *gyr_strerror(int code)
{
	if (code == GYR_OK)
		return "ok";
	if (code < 0 && code >= -GYR_ERRNO_MAX)
		return strerror(-code);
	for (unsigned i = 0; i < sizeof names / sizeof names[0]; i++)
		if (names[i].code == code)
			return names[i].text;
	return "unknown error code";
}
