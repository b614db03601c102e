/*
 * bench/busload.c - CAN bus load of one gyrod cycle, computed from the
 * codec's own message table (gyr_can_message*) and its frame-length
 * functions: classic CAN with worst-case bit stuffing
 * (gyr_can_frame_bits_worst) and CAN FD with bit-rate switching
 * (gyr_can_fd_frame_bits_estimate, an estimate of the worst case).
 *
 * A cycle's traffic, all on one bus:
 *   in   SENSOR_0..2 (or SENSOR_FD), and SYNC in sync mode;
 *   out  COMMAND_0..2 (or COMMAND_FD with --fd), RATE, ACCEL, STATUS.
 * RATE, ACCEL and STATUS are classic frames in both modes (gyr_loop_step
 * encodes only the commands as FD), so on an FD bus they run at the
 * nominal rate.  "fd_unpacked" sends each per-channel SENSOR_j/COMMAND_j
 * as an FD frame of its own (8-byte payload, bit-rate switching), the rest
 * as with --fd: it separates the gain of packing three channels into one
 * frame from the gain of the faster data phase.  "fd_all" is a what-if:
 * --fd with RATE, ACCEL and STATUS sent as FD frames as well.
 *
 *   busload [--nominal BPS] [--data BPS]...   JSON on stdout
 * Pure computation; the highest loop rate is the one at which the cycle's
 * frames fill the bus (100 %) and, for a margin, half of it.
 */
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "gyr_can.h"

#define MAX_DATA_RATES 8
#define MAX_FRAMES 12

struct frame_use {
	const struct gyr_can_message_desc *m;
	bool as_fd; /* sent as an FD frame (BRS) */
};

struct scenario {
	const char *name;
	const char *what;
	bool fd_bus;
	unsigned n;
	struct frame_use f[MAX_FRAMES];
};

static const struct gyr_can_message_desc *msg(enum gyr_can_kind kind, unsigned ch)
{
	const struct gyr_can_message_desc *m = gyr_can_message_find(kind, ch);

	if (!m) {
		fprintf(stderr, "bench-busload: no table entry for %s %u\n", gyr_can_kind_name(kind),
			ch);
		exit(1);
	}
	return m;
}

static void add(struct scenario *s, enum gyr_can_kind kind, unsigned ch, bool as_fd)
{
	s->f[s->n].m = msg(kind, ch);
	s->f[s->n].as_fd = as_fd;
	s->n++;
}

/* Build the cycle's frame list.
 *   pack: SENSOR_FD + COMMAND_FD (gyrod --fd), else SENSOR_j + COMMAND_j;
 *   chan_fd: the per-channel SENSOR_j/COMMAND_j as FD frames (no packing);
 *   rest_fd: SYNC, RATE, ACCEL, STATUS as FD frames too (not what gyrod
 *            sends today: a what-if);
 *   sync: a SYNC per cycle (sync mode). */
static void build(struct scenario *s, const char *name, const char *what, bool pack,
		  bool chan_fd, bool rest_fd, bool sync)
{
	memset(s, 0, sizeof *s);
	s->name = name;
	s->what = what;
	s->fd_bus = pack || chan_fd || rest_fd;
	if (sync)
		add(s, GYR_CAN_SYNC, 0, rest_fd);
	if (pack) {
		add(s, GYR_CAN_SENSOR_FD, 0, true);
		add(s, GYR_CAN_COMMAND_FD, 0, true);
	} else {
		for (unsigned j = 0; j < GYR_CAN_CHANNELS; j++)
			add(s, GYR_CAN_SENSOR, j, chan_fd);
		for (unsigned j = 0; j < GYR_CAN_CHANNELS; j++)
			add(s, GYR_CAN_COMMAND, j, chan_fd);
	}
	add(s, GYR_CAN_RATE, 0, rest_fd);
	add(s, GYR_CAN_ACCEL, 0, rest_fd);
	add(s, GYR_CAN_STATUS, 0, rest_fd);
}

/* Bits of a scenario: at the nominal rate and at the data rate. */
static void bits(const struct scenario *s, unsigned *nominal, unsigned *data)
{
	*nominal = *data = 0;
	for (unsigned i = 0; i < s->n; i++) {
		const struct gyr_can_message_desc *m = s->f[i].m;

		if (s->f[i].as_fd || m->fd) {
			struct gyr_can_fd_bits b;
			if (gyr_can_fd_frame_bits_estimate(m->len, &b) != 0) {
				fprintf(stderr, "bench-busload: FD length %u\n", m->len);
				exit(1);
			}
			*nominal += b.nominal_bits;
			*data += b.data_bits;
		} else {
			*nominal += gyr_can_frame_bits_worst(m->len);
		}
	}
}

static void print_scenario(const struct scenario *s, double nom_bps, double data_bps,
			   const char *sep)
{
	unsigned nb, db;
	double t;

	bits(s, &nb, &db);
	t = (double)nb / nom_bps + (double)db / data_bps;
	printf("%s    {\"name\":\"%s\",\"what\":\"%s\",\"fd_bus\":%s,\"nominal_bps\":%.0f,"
	       "\"data_bps\":%.0f,\"frames\":%u,\"nominal_bits\":%u,\"data_bits\":%u,"
	       "\"bits\":%u,\"time_us\":%.3f,\"load_at_1kHz\":%.4f,\"max_rate_hz\":%.1f,"
	       "\"max_rate_hz_50pct\":%.1f,\"messages\":[",
	       sep, s->name, s->what, s->fd_bus ? "true" : "false", nom_bps,
	       s->fd_bus ? data_bps : nom_bps, s->n, nb, db, nb + db, t * 1e6, t * 1000.0, 1.0 / t,
	       0.5 / t);
	for (unsigned i = 0; i < s->n; i++)
		printf("%s\"%s%s\"", i ? "," : "", s->f[i].m->name,
		       (s->f[i].as_fd && !s->f[i].m->fd) ? "(fd)" : "");
	printf("]}");
}

int main(int argc, char **argv)
{
	double nominal = 1e6, data[MAX_DATA_RATES];
	int n_data = 0;
	struct scenario s;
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
	printf("{\"program\":\"bench-busload\",\"classic_frame_bits_worst_8\":%u,"
	       "\"scenarios\":[\n",
	       gyr_can_frame_bits_worst(8));
	build(&s, "classic", "classic CAN, timer mode", false, false, false, false);
	print_scenario(&s, nominal, nominal, sep);
	sep = ",\n";
	build(&s, "classic_sync", "classic CAN, sync mode (+SYNC)", false, false, false, true);
	print_scenario(&s, nominal, nominal, sep);
	for (int d = 0; d < n_data; d++) {
		if (!(data[d] > 0.0))
			return 2;
		build(&s, "fd", "CAN FD, gyrod --fd (SENSOR_FD + COMMAND_FD packed)", true, false,
		      false, false);
		print_scenario(&s, nominal, data[d], sep);
		build(&s, "fd_sync", "CAN FD, gyrod --fd, sync mode (+SYNC)", true, false, false,
		      true);
		print_scenario(&s, nominal, data[d], sep);
		build(&s, "fd_unpacked",
		      "CAN FD, SENSOR_j/COMMAND_j as one FD frame each (no packing)", false, true,
		      false, false);
		print_scenario(&s, nominal, data[d], sep);
		build(&s, "fd_all",
		      "what-if: --fd with RATE, ACCEL, STATUS as FD frames too", true, false, true,
		      false);
		print_scenario(&s, nominal, data[d], sep);
	}
	printf("\n  ]}\n");
	return 0;
}
