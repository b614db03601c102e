/* gyr_loop.c - one gyrod cycle (see gyr_loop.h). */
#include "gyr_loop.h"
#include "gyr_counters.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

#include "gyr_plant.h"

void gyr_loop_config_default(struct gyr_loop_config *cfg)
{
	for (unsigned j = 0; j < GYR_LOOP_CHANNELS; j++) {
		gyr_design_spec_default(&cfg->spec[j]);
		cfg->H_nom[j] = GYR_PLANT_DEFAULT_H;
		cfg->k_d[j] = GYR_PLANT_DEFAULT_K_D;
	}
	cfg->rate_hz = 1000.0;
	cfg->i_limit_A = 1.0;
	cfg->gamma_max_rad = 0.5;
	cfg->stale_after_s = 1.5e-3;
	cfg->hold_max_s = 20e-3;
	cfg->innovation_max_rad = 0.05;
	cfg->stuck_after_s = 0.0;
	cfg->supervise = true;
	cfg->stride_gain = true;
	cfg->restart_x3_tau_s = 1.0;
	cfg->gamma_rate_max_rad_s = 2.0;
	cfg->excite_A = 0.0;
	cfg->excite_hold_s = 0.1;
	gyr_can_ids_default(&cfg->ids);
	cfg->fd = false;
	cfg->tx_hz[GYR_LOOP_TX_CORRECTION] = GYR_LOOP_TX_CORRECTION_HZ;
	cfg->tx_hz[GYR_LOOP_TX_RATE] = GYR_LOOP_TX_RATE_HZ;
	cfg->tx_hz[GYR_LOOP_TX_ACCEL] = GYR_LOOP_TX_ACCEL_HZ;
	cfg->tx_hz[GYR_LOOP_TX_STATUS] = GYR_LOOP_TX_STATUS_HZ;
	gyr_comp_config_default(&cfg->comp);
}

unsigned gyr_loop_tx_every(double rate_hz, double tx_hz)
{
	double q = rate_hz / tx_hz;

	if (!(rate_hz > 0.0) || !(tx_hz > 0.0) || !isfinite(q) || q < 1.0)
		return 1u;
	/* the 1e-9 keeps an exact ratio (1000 / 100) from flooring below */
	q = floor(q * (1.0 + 1e-9));
	return q >= (double)UINT32_MAX ? UINT32_MAX : (unsigned)q;
}

bool gyr_loop_tx_due(unsigned every, uint64_t tick)
{
	return every <= 1u || tick % every == 0u;
}

/* Message m's counter at tick: one count a frame sent, within mask. */
static uint8_t tx_counter(const struct gyr_loop *lp, unsigned m, uint64_t tick, unsigned mask)
{
	return (uint8_t)((tick / lp->tx_every[m]) & mask);
}

/* What follows from lp->cfg and the cycle only reads: the outputs'
 * schedule, the stale and hold limits in whole us (as ages are judged),
 * the counter jumps losses explain, the observers' settling. */
static void derive(struct gyr_loop *lp)
{
	for (unsigned m = 0; m < GYR_LOOP_TX_N; m++)
		lp->tx_every[m] = gyr_loop_tx_every(lp->cfg.rate_hz, lp->cfg.tx_hz[m]);
	lp->stale_us = llround(lp->cfg.stale_after_s * 1e6);
	lp->hold_us = llround(lp->cfg.hold_max_s * 1e6);
	/* the largest forward counter jump that frames lost on the way
	 * explain: a hold's worth of periods (at least 2), within the 8-bit
	 * counter */
	{
		double n = floor(lp->cfg.hold_max_s * lp->cfg.rate_hz + 1e-9) + 1.0;

		lp->loss_max = n < 2.0 ? 2u : (n > 127.0 ? 127u : (unsigned)n);
	}
	/* an observer has settled after 5 T of samples */
	for (unsigned j = 0; j < GYR_LOOP_CHANNELS; j++)
		lp->settle_ticks[j] = 5.0 * lp->cfg.spec[j].T * lp->cfg.rate_hz;
	{
		long long n = llround(lp->cfg.excite_hold_s * lp->cfg.rate_hz);

		lp->excite_hold = n < 1 ? 1u : (uint64_t)n;
	}
}

/* The identification excitation of channel j at tick: +-excite_A, a new
 * pseudo-random bit every excite_hold ticks.  The bit is a hash (the
 * splitmix64 finaliser) of the bit's index and the channel, not a shift
 * register's state: the same at every tick of the block, uncorrelated
 * between channels, and a function of the tick alone, so that a replay of
 * the log reproduces it from any tick, and a coast over missed periods
 * costs nothing (no register to step through them). */
static double excite_value(const struct gyr_loop *lp, unsigned j, uint64_t tick)
{
	uint64_t z;

	if (!(lp->cfg.excite_A > 0.0))
		return 0.0;
	z = (tick / lp->excite_hold) * 3u + j + UINT64_C(0x9E3779B97F4A7C15);
	z = (z ^ (z >> 30)) * UINT64_C(0xBF58476D1CE4E5B9);
	z = (z ^ (z >> 27)) * UINT64_C(0x94D049BB133111EB);
	z ^= z >> 31;
	return (z >> 63) ? lp->cfg.excite_A : -lp->cfg.excite_A;
}

/* The compensation's calibration with the loop's own H_nom and k_d. */
static void comp_config(const struct gyr_loop_config *cfg, struct gyr_comp_config *cc)
{
	*cc = cfg->comp;
	cc->dt_s = 1.0 / cfg->rate_hz;
	for (unsigned j = 0; j < GYR_LOOP_CHANNELS; j++) {
		cc->gyro[j].H_nom = cfg->H_nom[j];
		cc->gyro[j].k_d = cfg->k_d[j];
	}
}

/* Bit-equal doubles (no -Wfloat-equal, and NaN equals itself). */
static bool same_bits(double a, double b)
{
	return memcmp(&a, &b, sizeof a) == 0;
}

/* Two channels with the same design (model, forms, T, w0) at the same
 * period: their discrete designs, a function of those, are the same.  Field
 * by field: the structs' padding is not part of the design. */
static bool same_design(const struct gyr_design_spec *a, const struct gyr_discrete *da,
			const struct gyr_design_spec *b, const struct gyr_discrete *db)
{
	return same_bits(a->model.J, b->model.J) && same_bits(a->model.n, b->model.n) &&
	       same_bits(a->model.m, b->model.m) && same_bits(a->model.chi, b->model.chi) &&
	       a->observer_form == b->observer_form && a->control_form == b->control_form &&
	       same_bits(a->T, b->T) && same_bits(a->w0, b->w0) && same_bits(da->h, db->h);
}

int gyr_loop_strides(const struct gyr_loop_config *cfg, const struct gyr_discrete d[GYR_LOOP_CHANNELS],
		     struct gyr_loop_strides *st)
{
	double ex[GYR_LOOP_CHANNELS][GYR_DESIGN_MAX_STRIDE + 1];

	for (unsigned j = 0; j < GYR_LOOP_CHANNELS; j++) {
		unsigned same = j;

		for (unsigned i = 0; i < j; i++)
			if (same_design(&cfg->spec[i], &d[i], &cfg->spec[j], &d[j]))
				same = i;
		if (same != j) {
			memcpy(ex[j], ex[same], sizeof ex[j]);
			continue;
		}
		for (unsigned m = 1; m <= GYR_DESIGN_MAX_STRIDE; m++) {
			double rho;
			int rc = gyr_design_stride_rho(&cfg->spec[j], &d[j], m, &rho);

			if (rc != GYR_OK)
				return rc;
			ex[j][m] = log(rho) - log(d[j].rho_limit);
		}
	}
	st->max = 0;
	st->excess[0] = 0.0;
	st->window = 0.0;
	for (unsigned j = 0; j < GYR_LOOP_CHANNELS; j++)
		st->window = fmax(st->window, -1.0 / log(d[j].rho_limit));
	for (unsigned m = 1; m <= GYR_DESIGN_MAX_STRIDE; m++) {
		st->excess[m] = ex[0][m];
		for (unsigned j = 1; j < GYR_LOOP_CHANNELS; j++)
			st->excess[m] = fmax(st->excess[m], ex[j][m]);
		if (st->max == m - 1 && st->excess[m] <= 0.0)
			st->max = m;
	}
	return GYR_OK;
}

int gyr_loop_prepare(const struct gyr_loop_config *cfg, struct gyr_discrete d[GYR_LOOP_CHANNELS],
		     char *why, size_t why_len)
{
	char sub[200];

	if (!(cfg->rate_hz > 0.0) || !isfinite(cfg->rate_hz) || !(cfg->i_limit_A > 0.0) ||
	    !(cfg->gamma_max_rad > 0.0) || !(cfg->stale_after_s > 0.0) ||
	    !(cfg->hold_max_s >= cfg->stale_after_s) || !isfinite(cfg->hold_max_s) ||
	    !(cfg->innovation_max_rad > 0.0) || !isfinite(cfg->innovation_max_rad) ||
	    !(cfg->stuck_after_s >= 0.0) || !isfinite(cfg->stuck_after_s) ||
	    !(cfg->restart_x3_tau_s >= 0.0) || !isfinite(cfg->restart_x3_tau_s) ||
	    !(cfg->gamma_rate_max_rad_s > 0.0) || !isfinite(cfg->gamma_rate_max_rad_s) ||
	    !(cfg->excite_A >= 0.0) || !(cfg->excite_A <= cfg->i_limit_A) ||
	    !(cfg->excite_hold_s > 0.0) || !isfinite(cfg->excite_hold_s)) {
		if (why)
			snprintf(why, why_len, "loop settings out of range (rate, limits, timeouts)");
		return GYR_EINVAL;
	}
	if (gyr_can_ids_validate(&cfg->ids) != 0) {
		if (why)
			snprintf(why, why_len, "CAN identifiers duplicate or above 0x7FF");
		return GYR_EINVAL;
	}
	for (unsigned m = 0; m < GYR_LOOP_TX_N; m++)
		if (!(cfg->tx_hz[m] > 0.0) || !isfinite(cfg->tx_hz[m])) {
			if (why)
				snprintf(why, why_len, "CAN output rates must be > 0 Hz");
			return GYR_EINVAL;
		}
	if (!cfg->fd) {
		/* the classic COMMAND's stator field saturates there */
		double imax = gyr_can_message_find(GYR_CAN_COMMAND, 0)->signals[0].max;

		if (cfg->i_limit_A > imax) {
			if (why)
				snprintf(why, why_len,
					 "i_limit_A %g A is above the classic COMMAND's stator "
					 "range, %g A (COMMAND_FD carries up to 8.388607 A)",
					 cfg->i_limit_A, imax);
			return GYR_EINVAL;
		}
	}
	{
		struct gyr_comp_config cc;

		comp_config(cfg, &cc);
		if (gyr_comp_config_validate(&cc) != GYR_COMP_OK) {
			if (why)
				snprintf(why, why_len, "compensation settings out of range");
			return GYR_EINVAL;
		}
	}
	for (unsigned j = 0; j < GYR_LOOP_CHANNELS; j++) {
		struct gyr_gains g;
		int rc;

		if (!(cfg->H_nom[j] > 0.0) || !(cfg->k_d[j] > 0.0) || !isfinite(cfg->H_nom[j]) ||
		    !isfinite(cfg->k_d[j])) {
			if (why)
				snprintf(why, why_len, "channel %u: H and k_d must be > 0", j);
			return GYR_EINVAL;
		}
		rc = gyr_design_gains(&cfg->spec[j], &g, sub, sizeof sub);
		if (rc == GYR_OK)
			rc = gyr_design_discretize(&cfg->spec[j], &g, 1.0 / cfg->rate_hz, &d[j], sub,
						   sizeof sub);
		if (rc != GYR_OK) {
			if (why)
				snprintf(why, why_len, "channel %u: %s", j, sub);
			return rc;
		}
		/* without the stride gain every stride coasts, in the cycle and in
		 * the supervisor's table alike */
		if (!cfg->stride_gain)
			gyr_design_coast_strides(&d[j]);
	}
	return GYR_OK;
}

int gyr_loop_init(struct gyr_loop *lp, const struct gyr_loop_config *cfg, char *why,
		  size_t why_len)
{
	struct gyr_discrete d[GYR_LOOP_CHANNELS];
	struct gyr_loop zero = { 0 };
	struct gyr_comp_config cc;
	int rc = gyr_loop_prepare(cfg, d, why, why_len);

	if (rc != GYR_OK)
		return rc;
	*lp = zero;
	lp->cfg = *cfg;
	derive(lp);
	rc = gyr_loop_strides(cfg, d, &lp->strides);
	if (rc != GYR_OK) {
		if (why)
			snprintf(why, why_len, "the supervisor's stride table failed: %s",
				 gyr_strerror(rc));
		return rc;
	}
	comp_config(cfg, &cc);
	gyr_comp_init(&lp->comp, &cc);
	for (unsigned j = 0; j < GYR_LOOP_CHANNELS; j++)
		gyr_observer_init(&lp->ch[j].obs, &d[j], cfg->i_limit_A);
	return GYR_OK;
}

void gyr_loop_swap_design(struct gyr_loop *lp, const struct gyr_loop_config *cfg,
			  const struct gyr_discrete d[GYR_LOOP_CHANNELS],
			  const struct gyr_loop_strides *strides)
{
	lp->cfg = *cfg;
	derive(lp);
	lp->strides = *strides;
	/* New calibration and mode; the friction estimate is kept. */
	comp_config(cfg, &lp->comp.cfg);
	for (unsigned j = 0; j < GYR_LOOP_CHANNELS; j++) {
		gyr_observer_set_design(&lp->ch[j].obs, &d[j]);
		lp->ch[j].obs.i_limit = cfg->i_limit_A;
		/* the frozen-sender rule may have changed: judge afresh */
		lp->ch[j].same_n = 0;
		lp->ch[j].stuck = false;
	}
}

/* One sensor frame's outcome into the channel's 64-frame trust window. */
static void trust_note(struct gyr_loop_channel *c, bool jump, bool bad)
{
	c->jump_bits = (c->jump_bits << 1) | (jump ? 1u : 0u);
	c->bad_bits = (c->bad_bits << 1) | (bad ? 1u : 0u);
}

/* A frame of the channel rejected: flagged, and a mark in its window. */
static void flag_rejected(struct gyr_loop_channel *c)
{
	c->rejected = true;
	trust_note(c, false, true);
}

static void reject(struct gyr_loop_channel *c, uint64_t *counter)
{
	(*counter)++;
	flag_rejected(c);
}

/* The observer has settled: 5 T of samples since its start or restart
 * (before that a large innovation is its own transient). */
static bool settled(const struct gyr_loop *lp, unsigned j)
{
	const struct gyr_loop_channel *c = &lp->ch[j];

	return c->ever && !c->dead && (double)c->run_ticks >= lp->settle_ticks[j];
}

/* A counter advance d (mod 256) a sender explains: 1 up to the periods
 * since `since_ns` plus a hold's worth of frames lost or late.  Random
 * counters land anywhere in the 256; a second sender sits a fixed offset
 * away, on every frame. */
static bool advance_plausible(const struct gyr_loop *lp, unsigned d, uint64_t since_ns,
			      uint64_t now_ns)
{
	double elapsed = now_ns > since_ns ? (double)(now_ns - since_ns) * lp->cfg.rate_hz * 1e-9
					   : 0.0;

	return d >= 1u && (double)d <= elapsed + (double)lp->loss_max;
}

/* The furthest the rotor can turn in `periods` periods at the largest
 * plausible hunting rate, rad. */
static double step_max(const struct gyr_loop *lp, unsigned periods)
{
	return lp->cfg.gamma_rate_max_rad_s * (double)periods / lp->cfg.rate_hz;
}

/* A sample beyond the gates (its innovation |gamma - x1| beyond
 * innovation_max_rad, or further from the last accepted sample than the
 * rotor can turn since it): rejected, unless it completes a run of
 * GYR_LOOP_GATE_RESTART that count by one and move as a rotor can (real
 * data the observer lost): then it is taken and the observer restarts from
 * it.  A replay takes the samples the live loop used: they passed. */
static bool gate_passes(struct gyr_loop *lp, unsigned j, const struct gyr_can_sensor *s,
			uint64_t now_ns)
{
	struct gyr_loop_channel *c = &lp->ch[j];
	double gate = lp->cfg.innovation_max_rad;
	unsigned d = (uint8_t)(s->counter - c->counter);
	/* the innovation gate once the observer has settled; the step gate
	 * whenever the last accepted sample is recent (within a hold): it
	 * needs no observer, so a restart does not open the door */
	bool innov_on = settled(lp, j);
	bool step_on = c->ever && !c->dead &&
		       (double)(now_ns - c->rx_ns) <= lp->cfg.hold_max_s * 1e9;
	/* data returning to an untrusted channel after an outage: only a run
	 * of real samples restarts it, never the first frame that comes */
	bool need_run = c->dead && c->untrusted;
	bool far, cont;

	if (c->force_restart) {
		c->force_restart = false;
		c->restart_pending = true;
		return true;
	}
	if (lp->trust_from_log || !(innov_on || step_on || need_run)) {
		c->gate_run = 0;
		return true;
	}
	/* the periods since the last accepted sample, by its counter; a
	 * repeat or a foreign jump tells nothing: one */
	if (!advance_plausible(lp, d, c->rx_ns, now_ns))
		d = 1;
	far = need_run || (innov_on && !(fabs(s->gamma_rad - c->obs.x[0]) <= gate)) ||
	      (step_on && !(fabs(s->gamma_rad - c->rx_gamma_rad) <= step_max(lp, d)));
	if (!far) {
		c->gate_run = 0;
		return true;
	}
	/* A run: samples whose counters advance as a sender's do (by 1, or
	 * by up to a hold's worth of lost frames) and which move as a rotor
	 * can in the periods between.  A frame that does not continue it is
	 * left out while the run is fresh (its last frame within 3 periods):
	 * garbage between the real frames cannot break a real run, nor start
	 * one that lasts. */
	{
		unsigned dr = (uint8_t)(s->counter - c->gate_counter);

		cont = c->gate_run > 0 && advance_plausible(lp, dr, c->gate_ns, now_ns) &&
		       fabs(s->gamma_rad - c->gate_gamma) <= step_max(lp, dr);
	}
	if (cont) {
		c->gate_run++;
	} else if (c->gate_run == 0 ||
		   (double)(now_ns - c->gate_ns) > 3e9 / lp->cfg.rate_hz) {
		c->gate_run = 1;
	} else {
		reject(c, &lp->n.rx_gated);
		return false;
	}
	c->gate_gamma = s->gamma_rad;
	c->gate_counter = s->counter;
	c->gate_ns = now_ns;
	if (c->gate_run >= GYR_LOOP_GATE_RESTART) {
		c->gate_run = 0;
		c->restart_pending = true;
		return true;
	}
	reject(c, &lp->n.rx_gated);
	return false;
}

static void accept_sample(struct gyr_loop *lp, unsigned j, const struct gyr_can_sensor *s,
			  uint64_t now_ns)
{
	struct gyr_loop_channel *c = &lp->ch[j];
	bool jump = false;

	if (!(fabs(s->gamma_rad) <= lp->cfg.gamma_max_rad) || !isfinite(s->tr_current_A)) {
		reject(c, &lp->n.dec.rx_bad_value);
		return;
	}
	if (!gate_passes(lp, j, s, now_ns))
		return;
	if (c->restart_pending)
		gyr_can_seq_reset(&c->seq); /* a restart takes the sender's count */
	switch (gyr_can_seq_check(&c->seq, s->counter, GYR_CAN_SEQ_MOD_U8)) {
	case GYR_CAN_SEQ_REPEAT:
		reject(c, &lp->n.rx_seq_repeat);
		return;
	case GYR_CAN_SEQ_JUMP:
		lp->n.rx_seq_jump++;
		/* Frames lost on the way, or a sender that stalled, make the
		 * counter jump forward by about the time since its last frame;
		 * a jump backwards or further is a foreign frame's. */
		jump = !advance_plausible(lp, (uint8_t)(s->counter - c->counter), c->rx_ns, now_ns);
		break;
	case GYR_CAN_SEQ_FIRST:
	case GYR_CAN_SEQ_OK:
		break;
	}
	trust_note(c, jump, false);
	if (jump && c->untrusted) {
		/* from a node the window distrusts: not a measurement */
		lp->n.rx_distrusted++;
		c->rejected = true;
		return;
	}
	if (c->have_sample)
		lp->n.rx_superseded++;
	/* waiting for the step; a newer one supersedes it */
	c->rx_gamma_rad = s->gamma_rad;
	c->rx_current_A = s->tr_current_A;
	c->rx_ns = now_ns;
	c->have_sample = true;
	c->counter = s->counter;
	lp->n.rx_samples++;
}

/* The tick's newest sample becomes the channel's sample.  Whether it is
 * bit-identical to the sample of the last tick that had one (a frozen sensor
 * repeats its bytes; the decoded doubles are then equal too) is judged here,
 * per tick, on what the loop uses and the log keeps, not per frame: a
 * superseded frame in between is not seen by a replay. */
static void take_sample(struct gyr_loop_channel *c)
{
	c->same = c->ever && memcmp(&c->rx_gamma_rad, &c->gamma_rad, sizeof(double)) == 0 &&
		  memcmp(&c->rx_current_A, &c->tr_current_A, sizeof(double)) == 0;
	if (!c->same) {
		c->same_n = 0;
		c->stuck = false;
	}
	c->gamma_rad = c->rx_gamma_rad;
	c->tr_current_A = c->rx_current_A;
	c->ever = true;
	/* a frozen sender's repeats are not news (stuck is only ever set while
	 * the rule is on: a reload clears it) */
	if (!(c->stuck && c->same))
		c->last_rx_ns = c->rx_ns;
}

int gyr_loop_rx(struct gyr_loop *lp, const struct gyr_can_frame *f, uint64_t now_ns)
{
	struct gyr_can_msg m;
	int rc = gyr_can_decode_counted(&lp->cfg.ids, f, &m, &lp->n.dec);

	if (rc == GYR_CAN_EUNKNOWN_ID)
		return rc;
	if (rc != 0) {
		if (m.kind == GYR_CAN_SENSOR && m.channel < GYR_LOOP_CHANNELS)
			flag_rejected(&lp->ch[m.channel]);
		if (m.kind == GYR_CAN_SENSOR_FD)
			for (unsigned j = 0; j < GYR_LOOP_CHANNELS; j++)
				flag_rejected(&lp->ch[j]);
		return rc;
	}
	switch (m.kind) {
	case GYR_CAN_SENSOR:
		accept_sample(lp, m.channel, &m.u.sensor, now_ns);
		break;
	case GYR_CAN_SENSOR_FD:
		for (unsigned j = 0; j < GYR_LOOP_CHANNELS; j++)
			accept_sample(lp, j, &m.u.sensor_fd[j], now_ns);
		break;
	case GYR_CAN_SYNC:
		lp->n.rx_sync++;
		lp->sync_counter = m.u.sync_counter;
		lp->sync_seen = true;
		break;
	case GYR_CAN_UNKNOWN:
	case GYR_CAN_COMMAND:
	case GYR_CAN_COMMAND_FD:
	case GYR_CAN_CORRECTION:
	case GYR_CAN_RATE:
	case GYR_CAN_ACCEL:
	case GYR_CAN_STATUS:
		lp->n.rx_ignored++;
		break;
	}
	return 0;
}

bool gyr_loop_rx_feed(struct gyr_loop *lp, struct gyr_loop_carry *carry,
		      const struct gyr_can_frame *f, unsigned n, uint64_t now_ns, bool stop_at_sync)
{
	for (unsigned i = 0; i < n; i++) {
		unsigned rest = n - i - 1u, keep;

		(void)gyr_loop_rx(lp, &f[i], now_ns);
		if (!stop_at_sync || !lp->sync_seen)
			continue;
		keep = rest < GYR_LOOP_CARRY_MAX ? rest : GYR_LOOP_CARRY_MAX;
		for (unsigned k = keep; k < rest; k++) /* beyond the carry: early, not lost */
			(void)gyr_loop_rx(lp, &f[i + 1u + k], now_ns);
		memcpy(carry->f, &f[i + 1u], keep * sizeof f[0]);
		carry->n = keep;
		return true;
	}
	carry->n = 0;
	return false;
}

bool gyr_loop_rx_carried(struct gyr_loop *lp, struct gyr_loop_carry *carry, uint64_t now_ns,
			 bool stop_at_sync)
{
	struct gyr_can_frame f[GYR_LOOP_CARRY_MAX];
	unsigned n = carry->n;

	if (n > GYR_LOOP_CARRY_MAX)
		n = GYR_LOOP_CARRY_MAX;
	memcpy(f, carry->f, n * sizeof f[0]);
	carry->n = 0;
	return gyr_loop_rx_feed(lp, carry, f, n, now_ns, stop_at_sync);
}

void gyr_loop_set_adapter_counts(struct gyr_loop *lp, uint64_t overruns, uint64_t rx_error_frames)
{
	lp->overruns = overruns;
	lp->rx_error_frames = rx_error_frames;
}

uint64_t gyr_loop_rx_rejected(const struct gyr_loop_counters *n)
{
	return gyr_counters_rejected(n);
}

static unsigned popcount64(uint64_t x)
{
	unsigned n = 0;

	for (; x; x &= x - 1u)
		n++;
	return n;
}

/* The channel's trust for this tick, from its 64-frame window (or, in a
 * replay, from the log). */
static void judge_trust(struct gyr_loop *lp, struct gyr_loop_channel *c)
{
	unsigned bad = popcount64(c->bad_bits), jumps = popcount64(c->jump_bits);

	if (lp->trust_from_log)
		c->untrusted = c->untrusted_log;
	else if (!c->untrusted)
		c->untrusted = bad > 8u || jumps > 32u;
	else
		c->untrusted = !(bad <= 2u && jumps <= 8u);
}

static void run_channel(struct gyr_loop *lp, unsigned j, uint64_t now_ns, uint32_t periods,
			struct gyr_loop_output *out)
{
	struct gyr_loop_channel *c = &lp->ch[j];

	/* Time-true: the periods the loop missed passed for the motor too,
	 * under the command it held. */
	if (periods > 1u && c->ever)
		gyr_observer_catch_up(&c->obs, periods - 1u, c->i_applied);
	judge_trust(lp, c);
	if (c->have_sample)
		take_sample(c);
	/* Ages and their limits are whole microseconds, the resolution the log
	 * keeps (GYROD_RAW age_us): a replay of the log reaches the same
	 * decisions, however the live clock's nanoseconds fell. */
	int64_t age_us = c->ever ? (int64_t)((now_ns - c->last_rx_ns) / 1000u) : -1;
	bool within_stale = c->ever && age_us <= lp->stale_us;
	bool within_hold = c->ever && age_us <= lp->hold_us;
	uint8_t flags = c->rejected ? GYR_CAN_CH_REJECTED : 0;

	out->gamma_meas[j] = NAN;
	out->tr_current[j] = c->tr_current_A;
	out->fresh[j] = false;
	out->counter[j] = c->ever ? (int)c->counter : -1;
	out->age_us[j] = age_us;
	if (c->have_sample && c->same && lp->cfg.stuck_after_s > 0.0) {
		/* The same value again: for how many periods. */
		if (c->same_n < UINT32_MAX)
			c->same_n++;
		if ((double)c->same_n >= lp->cfg.stuck_after_s * lp->cfg.rate_hz - 1e-9)
			c->stuck = true;
		if (c->stuck) {
			lp->n.rx_stuck++;
			flags |= GYR_CAN_CH_REJECTED;
			c->have_sample = false; /* not used: predict, then no data */
			c->restart_pending = false;
		}
	}
	/* The supervisor's safe output: 0 A applied, and fed to the observer. */
	c->obs.inhibit = lp->cfg.supervise && (lp->safe || c->untrusted);
	c->obs.excite = excite_value(lp, j, lp->n.ticks);
	if (c->have_sample && within_stale) {
		if (c->dead) {
			/* Data is back after an outage.  The observer predicted
			 * through it on the 0 A the motor got: where the sample
			 * agrees with that (within the gate), it resumes;
			 * otherwise it restarts from the measurement with the
			 * load torque kept, as old as the outage is long (in
			 * periods: what a replay knows too).  restart_x3_tau_s = 0:
			 * from zero. */
			double outage_s = (double)(c->quiet_periods + periods) / lp->cfg.rate_hz;
			double x3 = c->obs.x[2];
			double tau = lp->cfg.restart_x3_tau_s;
			bool agrees = fabs(c->gamma_rad - c->obs.x[0]) <= lp->cfg.innovation_max_rad &&
				      isfinite(c->obs.x[1]) && isfinite(x3);

			if (!(tau > 0.0 && agrees)) {
				gyr_observer_reset(&c->obs);
				if (tau > 0.0 && isfinite(x3)) {
					c->obs.x[0] = c->gamma_rad;
					c->obs.x[2] = x3 * exp(-outage_s / tau);
				}
			}
			lp->n.observer_restarts[j]++;
			flags |= GYR_CAN_CH_OBS_RESET;
			c->dead = false;
			c->run_ticks = 0;
		} else if (c->restart_pending ||
			   (settled(lp, j) &&
			    (!isfinite(c->obs.x[0]) || !isfinite(c->obs.x[1]) ||
			     !isfinite(c->obs.x[2])))) {
			/* Diverged (or corrupted): start again from the measurement. */
			gyr_observer_reset(&c->obs);
			c->obs.x[0] = c->gamma_rad;
			lp->n.observer_divergences[j]++;
			flags |= GYR_CAN_CH_OBS_RESET;
			c->run_ticks = 0;
		}
		out->gamma_meas[j] = c->gamma_rad;
		out->fresh[j] = true;
		out->current[j] = gyr_observer_step(&c->obs, c->gamma_rad, &out->obs[j]);
		{
			/* The next step's predictor takes this sample as taken at this
			 * step: so it is only if its counter advanced (nearly) as many
			 * periods as passed since the last sample a step used.  A
			 * sample that waited in a stalled sender (or the kernel) is
			 * older; the next step then coasts (gyr_observer_catch_up). */
			uint64_t expect = c->quiet_periods + periods;
			unsigned adv = (uint8_t)(c->counter - c->step_counter);

			if (!c->step_known || expect > 255u || adv + 1u < expect)
				c->obs.last_ok = false;
			c->step_counter = c->counter;
			c->step_known = true;
		}
		if (c->run_ticks < UINT32_MAX)
			c->run_ticks++;
	} else if (!c->dead && within_hold) {
		flags |= GYR_CAN_CH_STALE;
		lp->n.stale_ticks[j]++;
		out->current[j] = gyr_observer_predict(&c->obs, &out->obs[j]);
	} else {
		struct gyr_observer_out o = { 0 }, pred;
		flags |= GYR_CAN_CH_STALE | GYR_CAN_CH_NO_DATA;
		lp->n.dead_ticks[j]++;
		c->dead = true;
		/* the motor gets 0 A: the model predicts what it does (the
		 * estimates published for a dead channel stay 0) */
		if (c->ever) {
			c->obs.inhibit = true;
			gyr_observer_predict(&c->obs, &pred);
		}
		out->obs[j] = o;
		out->current[j] = 0.0;
	}
	if (out->obs[j].saturated) {
		flags |= GYR_CAN_CH_SATURATED;
		lp->n.saturated_ticks[j]++;
	}
	if (c->untrusted) {
		flags |= GYR_CAN_CH_UNTRUSTED;
		lp->n.untrusted_ticks[j]++;
	}
	if (lp->cfg.supervise && lp->safe)
		flags |= GYR_CAN_CH_SAFE;
	if (fabs(c->obs.excite) > 0.0 && !c->obs.inhibit && !c->dead)
		flags |= GYR_CAN_CH_EXCITE;
	c->i_applied = out->current[j];
	c->quiet_periods = out->fresh[j] ? 0u : c->quiet_periods + periods;
	c->have_sample = false;
	c->restart_pending = false;
	c->rejected = false;
	out->ch_flags[j] = flags;
}

/* The timing supervisor: the mean excess of log rho(stride) over the
 * design's margin, over the last steps (gyr_loop.h). */
static void supervise_timing(struct gyr_loop *lp, uint32_t periods)
{
	unsigned slot = (unsigned)(lp->n.ticks % GYR_LOOP_SUPER_WINDOW);
	unsigned m = periods > GYR_DESIGN_MAX_STRIDE ? GYR_DESIGN_MAX_STRIDE : periods;
	double old = lp->stride_n == GYR_LOOP_SUPER_WINDOW ? lp->stride_win[slot] : 0.0;
	double mean;
	bool data = false;

	/* nothing to guard before the first sample (every channel at 0 A):
	 * a loop starved while it waits for its sensors starts untainted */
	for (unsigned j = 0; j < GYR_LOOP_CHANNELS; j++)
		data = data || lp->ch[j].ever;
	if (!data)
		return;

	if (lp->stride_n < GYR_LOOP_SUPER_WINDOW)
		lp->stride_n++;
	/* each step counts at most the nominal margin's size: a single long
	 * stall is harm done, not a loop that stays unstable; the mean passes
	 * 0 when most of the window's steps are past the stable strides */
	lp->stride_win[slot] = fmin(lp->strides.excess[m], -lp->strides.excess[1]);
	if (slot == GYR_LOOP_SUPER_WINDOW - 1u) {
		/* from scratch once a window: no drift */
		lp->stride_sum = 0.0;
		for (unsigned i = 0; i < lp->stride_n; i++)
			lp->stride_sum += lp->stride_win[(slot + GYR_LOOP_SUPER_WINDOW - i) %
							 GYR_LOOP_SUPER_WINDOW];
	} else {
		lp->stride_sum += lp->stride_win[slot] - old;
	}
	mean = lp->stride_sum / (double)lp->stride_n;
	/* the time in steps past the stable strides, weighted by periods up
	 * to two of the longest stable strides: one stall counts as harm
	 * done, a run of them as a loop that cannot keep up */
	{
		uint32_t cap = 2u * (lp->strides.max > 0 ? lp->strides.max : 1u);
		double keep = exp(-(double)(periods < cap ? periods : cap) / lp->strides.window);

		lp->late_share = lp->late_share * keep +
				 (periods > lp->strides.max ? 1.0 - keep : 0.0);
	}
	/* the mean speaks for 64 steps only once it has them */
	if (!lp->safe && ((lp->stride_n == GYR_LOOP_SUPER_WINDOW && mean > 0.0) ||
			  lp->late_share > 0.5)) {
		lp->safe = true;
		lp->n.supervisor_trips++;
	} else if (lp->safe && mean <= 0.5 * lp->strides.excess[1] && lp->late_share <= 0.25) {
		lp->safe = false;
	}
	if (lp->safe && lp->cfg.supervise)
		lp->n.safe_ticks++;
}

static void push(struct gyr_loop *lp, struct gyr_loop_output *out, int rc)
{
	if (rc >= 0) {
		lp->n.tx_saturated_signals += (uint64_t)rc;
		out->n_frames++;
	}
}

void gyr_loop_step(struct gyr_loop *lp, uint64_t now_ns, struct gyr_loop_output *out)
{
	gyr_loop_step_n(lp, now_ns, 1u, out);
}

void gyr_loop_step_n(struct gyr_loop *lp, uint64_t now_ns, uint32_t periods,
		     struct gyr_loop_output *out)
{
	const struct gyr_can_ids *ids = &lp->cfg.ids;
	struct gyr_can_command cmd[GYR_LOOP_CHANNELS];
	struct gyr_can_vec3 rate, accel, icorr;
	struct gyr_can_status st;
	uint64_t rx_errors;
	struct gyr_comp_in cin;
	uint64_t clamped, tick = lp->n.ticks;
	uint8_t ctr = (uint8_t)(tick & 0xFFu);
	bool degraded = false, init = false;
	bool due[GYR_LOOP_TX_N];
	double stale_A[GYR_LOOP_CHANNELS];

	for (unsigned m = 0; m < GYR_LOOP_TX_N; m++)
		due[m] = gyr_loop_tx_due(lp->tx_every[m], tick);
	/* In FD mode COMMAND_FD carries the correction every tick.  On a
	 * classic bus CORRECTION goes at its rate in every mode (zeros outside
	 * circuit compensation): what the sensor block holds is re-asserted,
	 * after a mode change, a restart or a stray frame on its id. */
	if (lp->cfg.fd)
		due[GYR_LOOP_TX_CORRECTION] = true;

	if (periods < 1u)
		periods = 1u;
	out->n_frames = 0;
	out->tick = lp->n.ticks;
	out->periods = periods;
	lp->n.periods_skipped += periods - 1u;
	supervise_timing(lp, periods);
	for (unsigned j = 0; j < GYR_LOOP_CHANNELS; j++) {
		run_channel(lp, j, now_ns, periods, out);
		if (out->ch_flags[j] & (GYR_CAN_CH_NO_DATA | GYR_CAN_CH_UNTRUSTED))
			degraded = true;
		if (!lp->ch[j].ever)
			init = true;
		cin.i_A[j] = out->tr_current[j];
		cin.icorr_A[j] = lp->icorr_last[j];
		cin.gammadot[j] = out->obs[j].x[1];
		cin.x3[j] = out->obs[j].x[2];
		cin.valid[j] = !(out->ch_flags[j] & (GYR_CAN_CH_NO_DATA | GYR_CAN_CH_UNTRUSTED));
	}
	cin.dt_s = (double)periods / lp->cfg.rate_hz; /* the time that really passed */
	/* Gyro j senses input axis j; motor j spins about axis (j+2) mod 3, so
	 * its X3 (less the bearing friction) is that axis' angular acceleration:
	 * the compensation combines the three channels (gyr_comp.h). */
	/* What the held correction left uncancelled over the last period: the
	 * current the compensation wanted then less the one the winding
	 * carried (0 when CORRECTION goes every period, and in FD mode). */
	for (unsigned j = 0; j < GYR_LOOP_CHANNELS; j++)
		stale_A[j] = lp->icorr_want[j] - lp->icorr_last[j];
	clamped = lp->comp.icorr_clamped;
	gyr_comp_step(&lp->comp, &cin, &out->comp);
	lp->n.icorr_clamped += lp->comp.icorr_clamped - clamped;
	for (unsigned j = 0; j < GYR_LOOP_CHANNELS; j++) {
		/* The sensor block holds the correction it was last sent: it is
		 * what the winding carries (and what the compensation is told). */
		lp->icorr_want[j] = cin.valid[j] ? out->comp.icorr_A[j] : 0.0;
		if (due[GYR_LOOP_TX_CORRECTION])
			lp->icorr_last[j] = lp->icorr_want[j];
		out->correction[j] = lp->icorr_last[j];
		icorr.v[j] = lp->icorr_last[j];
		cmd[j].stator_current_A = out->current[j];
		cmd[j].correction_current_A = out->correction[j];
		cmd[j].flags = (uint8_t)(((out->ch_flags[j] & GYR_CAN_CH_NO_DATA) ? 0
									   : GYR_CAN_CMD_VALID) |
					 (out->obs[j].saturated ? GYR_CAN_CMD_SATURATED : 0) |
					 ((out->ch_flags[j] & (GYR_CAN_CH_STALE |
								       GYR_CAN_CH_UNTRUSTED |
								       GYR_CAN_CH_SAFE))
						  ? GYR_CAN_CMD_DEGRADED
						  : 0));
		cmd[j].counter = ctr;
		out->cmd_flags[j] = cmd[j].flags;
	}
	for (unsigned a = 0; a < 3; a++) {
		/* gyro a's rate, less the error torque the held correction left
		 * (k_d (want - held) / H_nom; exactly 0 when nothing is held) */
		rate.v[a] = out->comp.rate[a];
		if (stale_A[a] < 0.0 || stale_A[a] > 0.0)
			rate.v[a] -= lp->cfg.k_d[a] * stale_A[a] / lp->cfg.H_nom[a];
		accel.v[a] = out->comp.accel[a];
		out->rate[a] = rate.v[a];
		out->rate_uncorrected[a] = out->comp.rate_raw[a];
		out->accel[a] = accel.v[a];
	}
	rate.counter = tx_counter(lp, GYR_LOOP_TX_RATE, tick, 0x0Fu);
	accel.counter = tx_counter(lp, GYR_LOOP_TX_ACCEL, tick, 0x0Fu);
	icorr.counter = tx_counter(lp, GYR_LOOP_TX_CORRECTION, tick, 0x0Fu);
	out->state = (lp->safe && lp->cfg.supervise)
			     ? GYR_CAN_STATE_FAULT
			     : init ? GYR_CAN_STATE_INIT
				    : (degraded ? GYR_CAN_STATE_DEGRADED : GYR_CAN_STATE_RUN);
	st.state = out->state;
	for (unsigned j = 0; j < GYR_LOOP_CHANNELS; j++)
		st.ch_flags[j] = out->ch_flags[j];
	st.overruns = lp->overruns > UINT32_MAX ? UINT32_MAX : (uint32_t)lp->overruns;
	rx_errors = lp->rx_error_frames + gyr_loop_rx_rejected(&lp->n);
	st.rx_errors = rx_errors > UINT32_MAX ? UINT32_MAX : (uint32_t)rx_errors;
	st.counter = tx_counter(lp, GYR_LOOP_TX_STATUS, tick, 0xFFu);

	/* CORRECTION before COMMAND: a lockstep sensor block, which steps on
	 * the COMMAND, has the correction of the same tick by then. */
	if (lp->cfg.fd) {
		push(lp, out, gyr_can_encode_command_fd(ids, cmd, &out->frames[out->n_frames]));
	} else {
		if (due[GYR_LOOP_TX_CORRECTION])
			push(lp, out,
			     gyr_can_encode_correction(ids, &icorr, &out->frames[out->n_frames]));
		push(lp, out, gyr_can_encode_command(ids, cmd, &out->frames[out->n_frames]));
	}
	if (due[GYR_LOOP_TX_RATE])
		push(lp, out, gyr_can_encode_rate(ids, &rate, &out->frames[out->n_frames]));
	if (due[GYR_LOOP_TX_ACCEL])
		push(lp, out, gyr_can_encode_accel(ids, &accel, &out->frames[out->n_frames]));
	if (due[GYR_LOOP_TX_STATUS])
		push(lp, out, gyr_can_encode_status(ids, &st, &out->frames[out->n_frames]));
	lp->sync_seen = false;
	lp->n.ticks++;
}

unsigned gyr_loop_zero_commands(const struct gyr_loop *lp, struct gyr_can_frame *frames)
{
	struct gyr_can_command cmd[GYR_LOOP_CHANNELS];
	unsigned n = 0;

	for (unsigned j = 0; j < GYR_LOOP_CHANNELS; j++) {
		cmd[j].stator_current_A = 0.0;
		cmd[j].correction_current_A = 0.0;
		cmd[j].flags = 0;
		cmd[j].counter = (uint8_t)(lp->n.ticks & 0xFFu);
	}
	if (lp->cfg.fd) {
		if (gyr_can_encode_command_fd(&lp->cfg.ids, cmd, &frames[0]) >= 0)
			n = 1;
	} else {
		struct gyr_can_vec3 icorr = { { 0.0, 0.0, 0.0 },
					      tx_counter(lp, GYR_LOOP_TX_CORRECTION, lp->n.ticks,
							 0x0Fu) };

		if (gyr_can_encode_correction(&lp->cfg.ids, &icorr, &frames[n]) >= 0)
			n++;
		if (gyr_can_encode_command(&lp->cfg.ids, cmd, &frames[n]) >= 0)
			n++;
	}
	return n;
}

/* One source of frames on the bus. */
struct bus_src {
	enum gyr_can_kind kind;
	unsigned ch;
	double per_s;
};

int gyr_loop_bus_load(const struct gyr_loop_config *cfg, bool sync, double nominal_bps,
		      double data_bps, struct gyr_loop_bus *b)
{
	struct bus_src r[GYR_LOOP_BUS_ROWS];
	unsigned n = 0;
	double hz;

	if (cfg == NULL || b == NULL || !(nominal_bps > 0.0) || !isfinite(nominal_bps) ||
	    !(cfg->rate_hz > 0.0) || (cfg->fd && !(data_bps > 0.0 && isfinite(data_bps))))
		return GYR_EINVAL;
	hz = cfg->rate_hz;
	if (sync)
		r[n++] = (struct bus_src){ GYR_CAN_SYNC, 0, hz };
	if (cfg->fd) {
		r[n++] = (struct bus_src){ GYR_CAN_SENSOR_FD, 0, hz };
		r[n++] = (struct bus_src){ GYR_CAN_COMMAND_FD, 0, hz };
	} else {
		for (unsigned j = 0; j < GYR_LOOP_CHANNELS; j++)
			r[n++] = (struct bus_src){ GYR_CAN_SENSOR, j, hz };
		r[n++] = (struct bus_src){ GYR_CAN_COMMAND, 0, hz };
		r[n++] = (struct bus_src){
			GYR_CAN_CORRECTION, 0,
			hz / gyr_loop_tx_every(hz, cfg->tx_hz[GYR_LOOP_TX_CORRECTION]) };
	}
	r[n++] = (struct bus_src){ GYR_CAN_RATE, 0,
				     hz / gyr_loop_tx_every(hz, cfg->tx_hz[GYR_LOOP_TX_RATE]) };
	r[n++] = (struct bus_src){ GYR_CAN_ACCEL, 0,
				     hz / gyr_loop_tx_every(hz, cfg->tx_hz[GYR_LOOP_TX_ACCEL]) };
	r[n++] = (struct bus_src){ GYR_CAN_STATUS, 0,
				     hz / gyr_loop_tx_every(hz, cfg->tx_hz[GYR_LOOP_TX_STATUS]) };
	b->n = n;
	b->load = 0.0;
	for (unsigned i = 0; i < n; i++) {
		const struct gyr_can_message_desc *m = gyr_can_message_find(r[i].kind, r[i].ch);
		struct gyr_loop_bus_row *row = &b->row[i];

		row->name = m->name;
		row->frames_per_s = r[i].per_s;
		row->frame_s = gyr_can_message_time_s(m, nominal_bps, data_bps);
		row->load = row->frames_per_s * row->frame_s;
		b->load += row->load;
	}
	b->bits_per_cycle = b->load * nominal_bps / hz;
	return 0;
}
