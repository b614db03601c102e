/*
 * fuzz_can_decode.c - libFuzzer harness for the CAN decoder and the loop's
 * receive path.  Input: byte 0-1 the identifier (little-endian; bits above
 * 11 kept, so out-of-range ids are tried too), byte 2 the length (bit 7:
 * the FD flag), then the payload.  Checked besides the sanitizers:
 *   - decoding is deterministic and NULL ids mean the defaults;
 *   - a decoded SENSOR re-encodes to a frame that decodes to the same
 *     counter and the same gamma and current (to one LSB);
 *   - the loop takes any frame: counters add up, the step stays finite.
 */
#include <math.h>
#include <stddef.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "gyr_can.h"
#include "gyr_loop.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

static struct gyr_loop loop;
static bool loop_ready;

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
	struct gyr_can_ids ids;
	struct gyr_can_frame f;
	struct gyr_can_msg a, b;
	struct gyr_loop_output out;
	uint64_t before;
	int ra, rb;

	if (size < 3)
		return 0;
	if (!loop_ready) {
		struct gyr_loop_config cfg;
		gyr_loop_config_default(&cfg);
		if (gyr_loop_init(&loop, &cfg, NULL, 0) != GYR_OK)
			abort();
		loop_ready = true;
	}
	memset(&f, 0, sizeof f);
	f.id = (uint32_t)data[0] | (uint32_t)data[1] << 8;
	f.fd = (data[2] & 0x80u) != 0;
	f.len = (uint8_t)(data[2] & 0x7Fu);
	if (f.len > GYR_CAN_MAX_DATA)
		f.len = GYR_CAN_MAX_DATA;
	if (size - 3 < f.len)
		f.len = (uint8_t)(size - 3);
	memcpy(f.data, data + 3, f.len);

	gyr_can_ids_default(&ids);
	memset(&a, 0, sizeof a);
	memset(&b, 0, sizeof b);
	ra = gyr_can_decode(&ids, &f, &a);
	rb = gyr_can_decode(NULL, &f, &b);
	if (ra != rb || (ra == 0 && memcmp(&a, &b, sizeof a) != 0))
		abort();
	if (ra == 0 && a.kind == GYR_CAN_SENSOR) {
		struct gyr_can_frame g;
		struct gyr_can_msg c;
		if (gyr_can_encode_sensor(&ids, a.channel, &a.u.sensor, &g) != 0)
			abort();
		if (gyr_can_decode(&ids, &g, &c) != 0 || c.kind != GYR_CAN_SENSOR ||
		    c.channel != a.channel || c.u.sensor.counter != a.u.sensor.counter ||
		    !(fabs(c.u.sensor.gamma_rad - a.u.sensor.gamma_rad) <= 1.5e-7) ||
		    !(fabs(c.u.sensor.tr_current_A - a.u.sensor.tr_current_A) <= 1.5e-9))
			abort();
	}

	/* the loop's receive path and one step after it */
	before = loop.n.dec.rx_frames;
	gyr_loop_rx(&loop, &f, loop.n.ticks * 1000000u);
	if (loop.n.dec.rx_frames != before + 1)
		abort();
	gyr_loop_step(&loop, loop.n.ticks * 1000000u + 1000000u, &out);
	for (unsigned j = 0; j < GYR_LOOP_CHANNELS; j++)
		if (!isfinite(out.current[j]) || fabs(out.current[j]) > loop.cfg.i_limit_A * 1.000001)
			abort();
	return 0;
}
