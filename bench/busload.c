/*
 * bench/busload.c - the worst-case CAN bus load of gyrod's configured
 * traffic, from the codec's own message table: gyr_loop_bus_load, the
 * function gyrod --check-config and gyrod's start print (classic frames
 * with worst-case bit stuffing, gyr_can_frame_bits_worst; CAN FD with
 * bit-rate switching, gyr_can_fd_frame_bits_estimate, an estimate).
 *
 * Every frame on the bus: the sensor block's SENSOR_0..2 (or SENSOR_FD)
 * each period, SYNC in sync mode, gyrod's COMMAND (or COMMAND_FD) each
 * period, CORRECTION (classic; zeros outside circuit compensation), RATE, ACCEL and
 * STATUS at their configured rates.  Scenarios: the default configuration
 * at 1 kHz, with the circuit path, in sync mode, and the what-if of every
 * output every period (protocol 1's schedule), on classic CAN and on CAN
 * FD at each data rate.
 *
 *   busload [--nominal BPS] [--data BPS]...   JSON on stdout
 * Pure computation.
 */
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "gyr_can.h"
#include "gyr_json.h"
#include "gyr_loop.h"

#define MAX_DATA_RATES 8

static void scenario(const char *name, const char *what, bool fd, bool circuit, bool sync,
		     bool every_cycle, double nom_bps, double data_bps, struct gyr_json *j)
{
	struct gyr_loop_config cfg;
	struct gyr_loop_bus b;

	gyr_loop_config_default(&cfg);
	cfg.fd = fd;
	if (circuit)
		cfg.comp.mode = GYR_COMP_CIRCUIT;
	if (every_cycle)
		for (unsigned m = 0; m < GYR_LOOP_TX_N; m++)
			cfg.tx_hz[m] = cfg.rate_hz;
	if (gyr_loop_bus_load(&cfg, sync, nom_bps, data_bps, &b) != 0) {
		fprintf(stderr, "bench-busload: %s: bad rates\n", name);
		exit(1);
	}
	gyr_json_obj(j, NULL);
	gyr_json_str(j, "name", name);
	gyr_json_str(j, "what", what);
	gyr_json_bool(j, "fd_bus", fd);
	gyr_json_numf(j, "rate_hz", "%.0f", cfg.rate_hz);
	gyr_json_numf(j, "nominal_bps", "%.0f", nom_bps);
	gyr_json_numf(j, "data_bps", "%.0f", fd ? data_bps : nom_bps);
	gyr_json_numf(j, "load", "%.6f", b.load);
	gyr_json_numf(j, "bits_per_cycle", "%.2f", b.bits_per_cycle);
	gyr_json_numf(j, "time_us_per_cycle", "%.3f", b.load / cfg.rate_hz * 1e6);
	gyr_json_str(j, "verdict",
		     b.load > GYR_LOOP_BUS_MAX ? "refused" : b.load > GYR_LOOP_BUS_WARN ? "warn" : "ok");
	gyr_json_arr(j, "frames");
	for (unsigned i = 0; i < b.n; i++) {
		gyr_json_obj(j, NULL);
		gyr_json_str(j, "name", b.row[i].name);
		gyr_json_numf(j, "per_s", "%.10g", b.row[i].frames_per_s);
		gyr_json_numf(j, "frame_us", "%.4f", b.row[i].frame_s * 1e6);
		gyr_json_end(j);
	}
	gyr_json_end(j);
	gyr_json_end(j);
}

int main(int argc, char **argv)
{
	double nominal = 1e6, data[MAX_DATA_RATES];
	int n_data = 0;
	struct gyr_json j;

	for (int i = 1; i < argc; i++) {
		if (!strcmp(argv[i], "--nominal") && i + 1 < argc) {
			nominal = atof(argv[++i]);
		} else if (!strcmp(argv[i], "--data") && i + 1 < argc && n_data < MAX_DATA_RATES) {
			data[n_data++] = atof(argv[++i]);
		} else {
			fprintf(stderr, "usage: busload [--nominal BPS] [--data BPS]...\n");
			return 2;
		}
	}
	if (n_data == 0) {
		data[n_data++] = 2e6;
		data[n_data++] = 5e6;
		data[n_data++] = 8e6;
	}
	if (!(nominal > 0.0))
		return 2;
	for (int d = 0; d < n_data; d++)
		if (!(data[d] > 0.0))
			return 2;
	gyr_json_begin(&j, stdout, true);
	gyr_json_obj(&j, NULL);
	gyr_json_str(&j, "program", "bench-busload");
	gyr_json_u64(&j, "protocol_version", GYR_CAN_PROTOCOL_VERSION);
	gyr_json_u64(&j, "classic_frame_bits_worst_8", gyr_can_frame_bits_worst(8));
	gyr_json_numf(&j, "warn_above", "%.2f", GYR_LOOP_BUS_WARN);
	gyr_json_numf(&j, "refuse_above", "%.2f", GYR_LOOP_BUS_MAX);
	gyr_json_arr(&j, "scenarios");
	scenario("classic", "classic CAN, default configuration (timer mode)", false, false,
		 false, false, nominal, nominal, &j);
	scenario("classic_circuit", "classic CAN, circuit compensation", false,
		 true, false, false, nominal, nominal, &j);
	scenario("classic_sync", "classic CAN, sync mode (+SYNC)", false, false, true, false,
		 nominal, nominal, &j);
	scenario("classic_every_cycle", "what-if: classic, every output every period", false,
		 true, false, true, nominal, nominal, &j);
	for (int d = 0; d < n_data; d++) {
		scenario("fd", "CAN FD, gyrod --fd (SENSOR_FD + COMMAND_FD)", true, false, false,
			 false, nominal, data[d], &j);
		scenario("fd_circuit", "CAN FD, circuit compensation", true, true, false, false,
			 nominal, data[d], &j);
		scenario("fd_sync", "CAN FD, sync mode (+SYNC)", true, false, true, false, nominal,
			 data[d], &j);
	}
	gyr_json_end(&j);
	gyr_json_end(&j);
	return gyr_json_finish(&j) == 0 ? 0 : 1;
}
