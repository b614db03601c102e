/* bench/baseline.c - the RK4 baseline of the cycle benchmark (baseline.h). */
#include "baseline.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

#include "gyr_design.h"

static int base_channel_init(struct base_channel *c, const struct gyr_design_spec *spec,
			     double i_limit, char *why, size_t why_len)
{
	struct gyr_gains g;
	struct gyr_mat a, b, cm;

	if (gyr_design_gains(spec, &g, why, why_len) != GYR_OK)
		return -1;
	gyr_design_model(&spec->model, &a, &b, &cm);
	for (unsigned r = 0; r < 3; r++) {
		for (unsigned q = 0; q < 3; q++)
			c->a[r][q] = a.a[r][q];
		c->b[r] = b.a[r][0];
		c->x[r] = 0.0;
	}
	c->l[0] = g.k1;
	c->l[1] = g.k2;
	c->l[2] = g.k3;
	c->p1 = g.p1;
	c->p2 = g.p2;
	c->i_limit = i_limit;
	return 0;
}

int base_loop_init(struct base_loop *b, const struct gyr_loop_config *cfg, char *why,
		   size_t why_len)
{
	memset(b, 0, sizeof *b);
	if (gyr_loop_init(&b->lp, cfg, why, why_len) != GYR_OK)
		return -1;
	for (unsigned j = 0; j < GYR_LOOP_CHANNELS; j++)
		if (base_channel_init(&b->bc[j], &cfg->spec[j], cfg->i_limit_A, why, why_len) != 0)
			return -1;
	return 0;
}

static void deriv(const struct base_channel *c, const double x[3], double y, double i,
		  const double l[3], double dx[3])
{
	double e = y - x[0];

	for (unsigned r = 0; r < 3; r++)
		dx[r] = c->a[r][0] * x[0] + c->a[r][1] * x[1] + c->a[r][2] * x[2] + c->b[r] * i +
			l[r] * e;
}

/* Advance over h with the measurement y (or, has_y false, the model alone)
 * and the current i held. */
static void advance(struct base_channel *c, double y, bool has_y, double i, double h)
{
	static const double no_l[3] = { 0.0, 0.0, 0.0 };
	const double *l = has_y ? c->l : no_l;
	double dt = h / (double)BASE_SUBSTEPS;
	double k1[3], k2[3], k3[3], k4[3], t[3];

	for (unsigned s = 0; s < BASE_SUBSTEPS; s++) {
		deriv(c, c->x, y, i, l, k1);
		for (unsigned r = 0; r < 3; r++)
			t[r] = c->x[r] + 0.5 * dt * k1[r];
		deriv(c, t, y, i, l, k2);
		for (unsigned r = 0; r < 3; r++)
			t[r] = c->x[r] + 0.5 * dt * k2[r];
		deriv(c, t, y, i, l, k3);
		for (unsigned r = 0; r < 3; r++)
			t[r] = c->x[r] + dt * k3[r];
		deriv(c, t, y, i, l, k4);
		for (unsigned r = 0; r < 3; r++)
			c->x[r] += dt / 6.0 * (k1[r] + 2.0 * k2[r] + 2.0 * k3[r] + k4[r]);
	}
}

static double command(const struct base_channel *c, bool *saturated)
{
	double i = c->p1 * c->x[0] + c->p2 * c->x[1];

	*saturated = !(fabs(i) <= c->i_limit);
	if (*saturated)
		i = isnan(i) ? 0.0 : copysign(c->i_limit, i);
	return i;
}

void base_observer_step(struct base_channel *c, double y, double h, bool *saturated)
{
	advance(c, y, true, command(c, saturated), h);
}

void base_loop_cycle(struct base_loop *b, const struct gyr_can_frame *f, unsigned n,
		     uint64_t now_ns)
{
	const struct gyr_loop_config *cfg = &b->lp.cfg;
	double h = 1.0 / cfg->rate_hz;
	struct gyr_can_command cmd[GYR_LOOP_CHANNELS];
	struct gyr_can_vec3 rate, accel;
	struct gyr_can_status st;
	uint8_t ctr = (uint8_t)(b->tick & 0xFFu);
	unsigned k = 0;

	for (unsigned i = 0; i < n; i++)
		gyr_loop_rx(&b->lp, &f[i], now_ns);
	for (unsigned j = 0; j < GYR_LOOP_CHANNELS; j++) {
		struct gyr_loop_channel *ch = &b->lp.ch[j];
		struct base_channel *c = &b->bc[j];
		/* the sample waiting for the step (gyr_loop_rx keeps the newest) */
		bool fresh = ch->have_sample, sat;
		double i = command(c, &sat);

		accel.v[(j + 2) % 3] = c->x[2];
		advance(c, ch->rx_gamma_rad, fresh, i, h);
		ch->have_sample = false;
		cmd[j].stator_current_A = i;
		cmd[j].correction_current_A = 0.0;
		cmd[j].flags = (uint8_t)(GYR_CAN_CMD_VALID | (sat ? GYR_CAN_CMD_SATURATED : 0) |
					 (fresh ? 0 : GYR_CAN_CMD_DEGRADED));
		cmd[j].counter = ctr;
		rate.v[j] = cfg->k_d[j] * ch->rx_current_A / cfg->H_nom[j];
		st.ch_flags[j] = (uint8_t)(fresh ? 0u : GYR_CAN_CH_STALE);
	}
	/* the frames gyrod sends this tick, at their rates */
	rate.counter = (uint8_t)((b->tick / b->lp.tx_every[GYR_LOOP_TX_RATE]) & 0x0Fu);
	accel.counter = (uint8_t)((b->tick / b->lp.tx_every[GYR_LOOP_TX_ACCEL]) & 0x0Fu);
	st.state = GYR_CAN_STATE_RUN;
	st.overruns = 0;
	st.rx_errors = 0;
	st.counter = (uint8_t)((b->tick / b->lp.tx_every[GYR_LOOP_TX_STATUS]) & 0xFFu);
	if (gyr_loop_tx_due(b->lp.tx_every[GYR_LOOP_TX_CORRECTION], b->tick)) {
		struct gyr_can_vec3 ic = { { 0.0, 0.0, 0.0 },
					   (uint8_t)((b->tick / b->lp.tx_every[GYR_LOOP_TX_CORRECTION]) &
						     0x0Fu) };

		if (gyr_can_encode_correction(&cfg->ids, &ic, &b->frames[k]) >= 0)
			k++;
	}
	if (gyr_can_encode_command(&cfg->ids, cmd, &b->frames[k]) >= 0)
		k++;
	if (gyr_loop_tx_due(b->lp.tx_every[GYR_LOOP_TX_RATE], b->tick) &&
	    gyr_can_encode_rate(&cfg->ids, &rate, &b->frames[k]) >= 0)
		k++;
	if (gyr_loop_tx_due(b->lp.tx_every[GYR_LOOP_TX_ACCEL], b->tick) &&
	    gyr_can_encode_accel(&cfg->ids, &accel, &b->frames[k]) >= 0)
		k++;
	if (gyr_loop_tx_due(b->lp.tx_every[GYR_LOOP_TX_STATUS], b->tick) &&
	    gyr_can_encode_status(&cfg->ids, &st, &b->frames[k]) >= 0)
		k++;
	b->n_frames = k;
	b->tick++;
}
