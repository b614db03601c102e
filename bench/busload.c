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
#include "gyr_loop.h"

#define MAX_DATA_RATES 8

static void scenario(const char *name, const char *what, bool fd, bool circuit, bool sync,
		     bool every_cycle, double nom_bps, double data_bps, const char **sep)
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
	printf("%s    {\"name\":\"%s\",\"what\":\"%s\",\"fd_bus\":%s,\"rate_hz\":%.0f,"
	       "\"nominal_bps\":%.0f,\"data_bps\":%.0f,\"load\":%.6f,\"bits_per_cycle\":%.2f,"
	       "\"time_us_per_cycle\":%.3f,\"verdict\":\"%s\",\"frames\":[",
	       *sep, name, what, fd ? "true" : "false", cfg.rate_hz, nom_bps,
	       fd ? data_bps : nom_bps, b.load, b.bits_per_cycle, b.load / cfg.rate_hz * 1e6,
	       b.load > GYR_LOOP_BUS_MAX ? "refused" : b.load > GYR_LOOP_BUS_WARN ? "warn" : "ok");
	for (unsigned i = 0; i < b.n; i++)
		printf("%s{\"name\":\"%s\",\"per_s\":%.10g,\"frame_us\":%.4f}", i ? "," : "",
		       b.row[i].name, b.row[i].frames_per_s, b.row[i].frame_s * 1e6);
	printf("]}");
	*sep = ",\n";
}

int main(int argc, char **argv)
{
	double nominal = 1e6, data[MAX_DATA_RATES];
	int n_data = 0;
	const char *sep = "";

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
	printf("{\"program\":\"bench-busload\",\"protocol_version\":%u,"
	       "\"classic_frame_bits_worst_8\":%u,\"warn_above\":%.2f,\"refuse_above\":%.2f,"
	       "\"scenarios\":[\n",
	       GYR_CAN_PROTOCOL_VERSION, gyr_can_frame_bits_worst(8), GYR_LOOP_BUS_WARN,
	       GYR_LOOP_BUS_MAX);
	scenario("classic", "classic CAN, default configuration (timer mode)", false, false,
		 false, false, nominal, nominal, &sep);
	scenario("classic_circuit", "classic CAN, circuit compensation", false,
		 true, false, false, nominal, nominal, &sep);
	scenario("classic_sync", "classic CAN, sync mode (+SYNC)", false, false, true, false,
		 nominal, nominal, &sep);
	scenario("classic_every_cycle", "what-if: classic, every output every period", false,
		 true, false, true, nominal, nominal, &sep);
	for (int d = 0; d < n_data; d++) {
		scenario("fd", "CAN FD, gyrod --fd (SENSOR_FD + COMMAND_FD)", true, false, false,
			 false, nominal, data[d], &sep);
		scenario("fd_circuit", "CAN FD, circuit compensation", true, true, false, false,
			 nominal, data[d], &sep);
		scenario("fd_sync", "CAN FD, sync mode (+SYNC)", true, false, true, false, nominal,
			 data[d], &sep);
	}
	printf("\n  ]}\n");
	return 0;
}
