/*
 * gyrod_report.c - what gyrod prints: the run's summary (JSON, at exit and
 * to --summary FILE), the --check-config report (the effective settings,
 * gains, poles and bus load) and the bus-load line at start.
 */
#include <stdatomic.h>
#include <stdio.h>

#include "gyr_design_json.h"
#include "gyr_json.h"
#include "gyrod.h"

/* The worst-case bus load of the configuration, as JSON members of "can". */
static void print_bus_json(struct gyr_json *j, const struct gyr_config *c)
{
	struct gyr_loop_bus b;

	if (gyr_config_bus_load(c, &b) != GYR_OK) {
		gyr_json_null(j, "bus");
		return;
	}
	gyr_json_obj(j, "bus");
	gyr_json_num(j, "bitrate", c->can_bitrate);
	gyr_json_num(j, "data_bitrate", c->can_data_bitrate);
	gyr_json_numf(j, "load", "%.6f", b.load);
	gyr_json_numf(j, "bits_per_cycle", "%.2f", b.bits_per_cycle);
	gyr_json_numf(j, "warn_above", "%.2f", GYR_LOOP_BUS_WARN);
	gyr_json_numf(j, "refuse_above", "%.2f", GYR_LOOP_BUS_MAX);
	gyr_json_arr(j, "frames");
	for (unsigned i = 0; i < b.n; i++) {
		gyr_json_obj(j, NULL);
		gyr_json_str(j, "name", b.row[i].name);
		gyr_json_num(j, "per_s", b.row[i].frames_per_s);
		gyr_json_numf(j, "frame_us", "%.4f", b.row[i].frame_s * 1e6);
		gyr_json_numf(j, "load", "%.6f", b.row[i].load);
		gyr_json_end(j);
	}
	gyr_json_end(j);
	gyr_json_end(j);
}

/* One line on stderr: the bus load at start (and with --check-config), a
 * warning above GYR_LOOP_BUS_WARN (gyr_config_finish refused above
 * GYR_LOOP_BUS_MAX). */
void gyrod_print_bus_line(const struct gyr_config *c)
{
	struct gyr_loop_bus b;

	if (gyr_config_bus_load(c, &b) != GYR_OK)
		return;
	fprintf(stderr, "gyrod: %sworst-case bus load %.1f%% of %g bit/s%s (%.0f bits per %g Hz "
			"cycle)%s\n",
		b.load > GYR_LOOP_BUS_WARN ? "warning: " : "", 100.0 * b.load, c->can_bitrate,
		c->loop.fd ? " (CAN FD)" : "", b.bits_per_cycle, c->loop.rate_hz,
		b.load > GYR_LOOP_BUS_WARN ? ": above 60%, frames will be late or lost under "
					     "other traffic"
					   : "");
}

/* --check-config: the effective settings, the gains and poles per channel
 * (as `gyroctl gains --rate`), and the sampled loop's check at the rate.
 * 0, or -1 if writing failed. */
int gyrod_print_check(FILE *f, const char *path, const struct gyr_config *c,
		      const struct gyr_discrete d[GYR_LOOP_CHANNELS],
		      const struct gyr_config_warnings *warn)
{
	const struct gyr_loop_config *l = &c->loop;
	const struct gyr_can_ids *id = &l->ids;
	struct gyr_json j;

	gyr_json_begin(&j, f, false);
	gyr_json_obj(&j, NULL);
	gyr_json_str(&j, "config", path);
	gyr_json_bool(&j, "valid", true);
	gyr_json_arr(&j, "warnings");
	for (unsigned i = 0; i < warn->n; i++) {
		gyr_json_obj(&j, NULL);
		gyr_json_u64(&j, "line", warn->w[i].line);
		gyr_json_str(&j, "reason", warn->w[i].reason);
		gyr_json_end(&j);
	}
	gyr_json_end(&j);
	gyr_json_obj(&j, "loop");
	gyr_json_num(&j, "rate_hz", l->rate_hz);
	gyr_json_str(&j, "mode", c->mode == GYR_CONFIG_MODE_SYNC ? "sync" : "timer");
	gyr_json_num(&j, "i_limit_A", l->i_limit_A);
	gyr_json_num(&j, "gamma_max_rad", l->gamma_max_rad);
	gyr_json_num(&j, "stale_after_periods", l->stale_after_s * l->rate_hz);
	gyr_json_num(&j, "stale_after_s", l->stale_after_s);
	gyr_json_num(&j, "hold_max_s", l->hold_max_s);
	gyr_json_num(&j, "innovation_max_rad", l->innovation_max_rad);
	gyr_json_num(&j, "stuck_after_s", l->stuck_after_s);
	gyr_json_bool(&j, "supervise", l->supervise);
	gyr_json_bool(&j, "stride_gain", l->stride_gain);
	gyr_json_num(&j, "restart_x3_tau_s", l->restart_x3_tau_s);
	gyr_json_num(&j, "gamma_rate_max_rad_s", l->gamma_rate_max_rad_s);
	gyr_json_num(&j, "excite_A", l->excite_A);
	gyr_json_num(&j, "excite_hold_s", l->excite_hold_s);
	gyr_json_num(&j, "sync_timeout_s", c->sync_timeout_s);
	gyr_json_end(&j);
	gyr_json_obj(&j, "can");
	gyr_json_str(&j, "interface", c->iface);
	gyr_json_bool(&j, "fd", l->fd);
	gyr_json_obj(&j, "ids");
	gyr_json_u64(&j, "sync", id->sync);
	gyr_json_arr(&j, "sensor");
	for (unsigned k = 0; k < GYR_LOOP_CHANNELS; k++)
		gyr_json_u64(&j, NULL, id->sensor[k]);
	gyr_json_end(&j);
	gyr_json_u64(&j, "sensor_fd", id->sensor_fd);
	gyr_json_u64(&j, "command", id->command);
	gyr_json_u64(&j, "correction", id->correction);
	gyr_json_u64(&j, "command_fd", id->command_fd);
	gyr_json_u64(&j, "rate", id->rate);
	gyr_json_u64(&j, "accel", id->accel);
	gyr_json_u64(&j, "status", id->status);
	gyr_json_end(&j);
	print_bus_json(&j, c);
	gyr_json_end(&j);
	gyr_json_obj(&j, "lcm");
	gyr_json_str(&j, "url", c->lcm_url[0] ? c->lcm_url : "none");
	gyr_json_u64(&j, "decimate", c->lcm_decimate);
	gyr_json_u64(&j, "split", c->lcm_split);
	gyr_json_u64(&j, "slots", c->lcm_slots);
	gyr_json_u64(&j, "batch", c->lcm_batch);
	gyr_json_end(&j);
	gyr_json_obj(&j, "log");
	gyr_json_str(&j, "dir", c->log_dir);
	gyr_json_num(&j, "max_size_mb", c->log_max_size_mb);
	gyr_json_num(&j, "max_age_s", c->log_max_age_s);
	gyr_json_u64(&j, "keep", c->log_keep);
	gyr_json_end(&j);
	{
		const struct gyr_comp_config *cc = &l->comp;

		gyr_json_obj(&j, "comp");
		gyr_json_str(&j, "mode", cc->mode == GYR_COMP_CIRCUIT       ? "circuit"
					 : cc->mode == GYR_COMP_ALGORITHMIC ? "algorithmic"
									    : "none");
		gyr_json_str(&j, "accel", cc->accel_mode == GYR_COMP_ACCEL_X3 ? "x3" : "fused");
		gyr_json_u64(&j, "fuse_order", cc->fuse_order);
		gyr_json_num(&j, "fuse_tau_s", cc->fuse_tau_s);
		gyr_json_num(&j, "fuse_x3", cc->fuse_x3);
		gyr_json_num(&j, "fuse_lead", cc->fuse_lead);
		gyr_json_num(&j, "gate_noise_rad_s", cc->gate_noise_rad_s);
		gyr_json_num(&j, "gate_factor", cc->gate_factor);
		gyr_json_num(&j, "gate_tau_s", cc->gate_tau_s);
		gyr_json_num(&j, "gate_band_hz", cc->gate_band_hz);
		gyr_json_num(&j, "track_tau_s", cc->track_tau_s);
		gyr_json_end(&j);
	}
	gyr_json_obj(&j, "rt");
	gyr_json_i64(&j, "priority", c->rt_priority);
	if (c->rt_cpu == GYR_CONFIG_CPU_AUTO)
		gyr_json_str(&j, "cpu", "auto");
	else
		gyr_json_i64(&j, "cpu", c->rt_cpu);
	gyr_json_bool(&j, "mlock", c->rt_mlock);
	gyr_json_end(&j);
	gyr_json_arr(&j, "channels");
	for (unsigned k = 0; k < GYR_LOOP_CHANNELS; k++) {
		const struct gyr_design_spec *s = &l->spec[k];
		struct gyr_gains g;
		struct gyr_delay_margin dm;
		bool have_dm;

		gyr_design_gains(s, &g, NULL, 0); /* validated by gyr_config_finish */
		gyr_json_obj(&j, NULL);
		gyr_json_num(&j, "J", s->model.J);
		gyr_json_num(&j, "n", s->model.n);
		gyr_json_num(&j, "m", s->model.m);
		gyr_json_num(&j, "chi", s->model.chi);
		gyr_json_str(&j, "observer_form", gyr_form_name(s->observer_form));
		gyr_json_num(&j, "T", s->T);
		gyr_json_str(&j, "control_form", gyr_form_name(s->control_form));
		gyr_json_num(&j, "w0", s->w0);
		gyr_json_num(&j, "H_nom", l->H_nom[k]);
		gyr_json_num(&j, "k_d", l->k_d[k]);
		have_dm = gyr_design_delay_margin(s, &d[k], &dm) == GYR_OK;
		gyr_design_json(&j, &g, l->rate_hz, &d[k], have_dm ? &dm : NULL);
		if (have_dm && dm.periods < 1) /* sync mode only: timer mode refuses it */
			fprintf(stderr,
				"gyrod: warning: channel.%u at %g Hz: one period of command "
				"delay makes the loop unstable (it tolerates %.3g periods, "
				"%.3g ms)\n",
				k, l->rate_hz, dm.tau_periods, dm.tau_s * 1e3);
		gyr_json_end(&j);
	}
	gyr_json_end(&j);
	gyr_json_end(&j);
	return gyr_json_finish(&j);
}

static void json_quantiles_us(struct gyr_json *j, const char *key, const struct gyr_hist *h,
			      bool tail)
{
	gyr_json_obj(j, key);
	gyr_json_numf(j, "p50", "%.3f", (double)gyr_hist_quantile_ns(h, 0.5) * 1e-3);
	if (tail)
		gyr_json_numf(j, "p90", "%.3f", (double)gyr_hist_quantile_ns(h, 0.9) * 1e-3);
	gyr_json_numf(j, "p99", "%.3f", (double)gyr_hist_quantile_ns(h, 0.99) * 1e-3);
	if (tail)
		gyr_json_numf(j, "p999", "%.3f", (double)gyr_hist_quantile_ns(h, 0.999) * 1e-3);
	gyr_json_numf(j, "max", "%.3f", (double)gyr_hist_quantile_ns(h, 1.0) * 1e-3);
	if (tail)
		gyr_json_u64(j, "count", h->count);
	gyr_json_end(j);
}

#define JSON_(src, rej, name, unit, who, meaning) gyr_json_u64(&j, #name, cn.name);
#define JSON_CH_(src, rej, name, unit, who, meaning) \
	gyr_json_arr(&j, #name); \
	for (unsigned k = 0; k < GYR_LOOP_CHANNELS; k++) \
		gyr_json_u64(&j, NULL, cn.name[k]); \
	gyr_json_end(&j);

int gyrod_write_summary(FILE *f, const struct gyrod *d, const char *version)
{
	const struct gyr_loop_counters *n = &d->loop.n;
	struct gyr_port_counts pc;
	struct gyr_counters cn;
	double elapsed = (double)(d->t_end_ns - d->t_start_ns) * 1e-9;
	struct gyr_json j;

	d->port.ops->counts(d->port.ctx, &pc);
	gyr_json_begin(&j, f, false);
	gyr_json_obj(&j, NULL);
	gyr_json_str(&j, "program", "gyrod");
	gyr_json_str(&j, "version", version);
	gyr_json_str(&j, "config", d->config_path ? d->config_path : "");
	gyr_json_str(&j, "mode", d->cfg.mode == GYR_CONFIG_MODE_TIMER ? "timer" : "sync");
	gyr_json_str(&j, "iface", d->cfg.iface);
	gyr_json_numf(&j, "rate_hz_set", "%.6g", d->cfg.loop.rate_hz);
	gyr_json_numf(&j, "rate_hz", "%.6f", elapsed > 0 ? (double)d->sched.cycles / elapsed : 0.0);
	gyr_json_u64(&j, "cycles", d->sched.cycles);
	gyr_json_numf(&j, "elapsed_s", "%.6f", elapsed);
	gyr_json_u64(&j, "overruns", d->sched.overruns);
	gyr_json_u64(&j, "skipped", d->sched.skipped);
	json_quantiles_us(&j, "lateness_us", &d->lateness, true);
	json_quantiles_us(&j, "exec_us", &d->exec, false);
	gyr_json_obj(&j, "rx");
	gyr_json_u64(&j, "frames", n->dec.rx_frames);
	gyr_json_u64(&j, "samples", n->rx_samples);
	gyr_json_u64(&j, "sync", n->rx_sync);
	gyr_json_u64(&j, "unknown_id", n->dec.rx_unknown_id);
	gyr_json_u64(&j, "bad_len", n->dec.rx_bad_len);
	gyr_json_u64(&j, "bad_format", n->dec.rx_bad_format);
	gyr_json_u64(&j, "bad_value", n->dec.rx_bad_value);
	gyr_json_u64(&j, "seq_repeat", n->rx_seq_repeat);
	gyr_json_u64(&j, "seq_jump", n->rx_seq_jump);
	gyr_json_u64(&j, "ignored", n->rx_ignored);
	gyr_json_u64(&j, "error_frames", pc.rx_error_frames);
	gyr_json_u64(&j, "queue_dropped", pc.rx_dropped);
	gyr_json_u64(&j, "netdown", d->rx_netdown);
	gyr_json_u64(&j, "other_errors", d->rx_other_err);
	gyr_json_u64(&j, "busoff", pc.rx_busoff);
	gyr_json_u64(&j, "malformed", pc.rx_malformed);
	gyr_json_u64(&j, "superseded", n->rx_superseded);
	gyr_json_u64(&j, "stuck", n->rx_stuck);
	gyr_json_end(&j);
	gyr_json_obj(&j, "link");
	gyr_json_bool(&j, "down", d->link.down);
	gyr_json_u64(&j, "down_events", d->link.down_events);
	gyr_json_u64(&j, "recoveries", d->link.recoveries);
	gyr_json_u64(&j, "reopens", d->link.reopens);
	gyr_json_u64(&j, "reopen_failures", d->link.reopen_failures);
	gyr_json_u64(&j, "down_checks", d->link.checks_down);
	gyr_json_numf(&j, "down_s", "%.3f", (double)gyr_link_down_ns(&d->link, d->t_end_ns) * 1e-9);
	gyr_json_end(&j);
	gyr_json_obj(&j, "reload");
	gyr_json_u64(&j, "applied", d->reloads_applied);
	gyr_json_u64(&j, "refused", atomic_load(&d->reloads_refused));
	gyr_json_end(&j);
	gyr_json_obj(&j, "notify");
	gyr_json_u64(&j, "sent", atomic_load(&d->notify.sent));
	gyr_json_u64(&j, "failed", atomic_load(&d->notify.failed));
	gyr_json_i64(&j, "watchdog_ms", d->notify.watchdog_ns / 1000000);
	gyr_json_end(&j);
	gyr_json_obj(&j, "tx");
	gyr_json_u64(&j, "frames", d->tx.frames);
	gyr_json_u64(&j, "enobufs", d->tx.enobufs);
	gyr_json_u64(&j, "netdown", d->tx.netdown);
	gyr_json_u64(&j, "other", d->tx.other);
	gyr_json_u64(&j, "saturated_signals", n->tx_saturated_signals);
	gyr_json_end(&j);
	if (d->lcm_on) {
		struct gyr_lcm_stats cs;
		struct gyr_flightlog_stats ls;

		gyr_lcm_pub_stats(&d->pub, GYR_LCM_CYCLE, &cs);
		gyr_json_obj(&j, "lcm");
		gyr_json_u64(&j, "decimate", d->cfg.lcm_decimate);
		gyr_json_u64(&j, "split", d->cfg.lcm_split);
		gyr_json_u64(&j, "batch", d->cfg.lcm_batch);
		gyr_json_u64(&j, "cycle_batches", cs.batches);
		for (unsigned c = 0; gyr_lcm_channel_name(c); c++) {
			struct gyr_lcm_stats st;

			gyr_lcm_pub_stats(&d->pub, c, &st);
			gyr_json_obj(&j, gyr_lcm_channel_name(c));
			gyr_json_u64(&j, "pushed", st.pushed);
			gyr_json_u64(&j, "published", st.published);
			gyr_json_u64(&j, "dropped", st.dropped);
			gyr_json_u64(&j, "rejected", st.rejected);
			gyr_json_u64(&j, "errors", st.publish_errors);
			gyr_json_end(&j);
		}
		gyr_json_end(&j);
		/* gyrod's own log ([log], gyr_flightlog.h) */
		gyr_lcm_pub_log_stats(&d->pub, &ls);
		gyr_json_obj(&j, "flight_log");
		gyr_json_str(&j, "dir", d->pub.flog.cfg.dir);
		gyr_json_str(&j, "state", gyr_flightlog_state_name(ls.state));
		gyr_json_u64(&j, "events", ls.events);
		gyr_json_u64(&j, "bytes", ls.bytes);
		gyr_json_u64(&j, "files", ls.files);
		gyr_json_u64(&j, "deleted", ls.deleted);
		gyr_json_u64(&j, "dropped", ls.dropped);
		gyr_json_u64(&j, "write_errors", ls.write_errors);
		gyr_json_u64(&j, "open_failures", ls.open_failures);
		gyr_json_i64(&j, "last_errno", ls.last_errno);
		gyr_json_end(&j);
	}
	gyr_json_obj(&j, "supervisor");
	gyr_json_bool(&j, "on", d->cfg.loop.supervise);
	gyr_json_u64(&j, "stride_max", d->loop.strides.max);
	gyr_json_num(&j, "window_periods", d->loop.strides.window);
	gyr_json_num(&j, "late_share", d->loop.late_share);
	gyr_json_bool(&j, "stride_gain", d->cfg.loop.stride_gain);
	gyr_json_u64(&j, "periods_skipped", n->periods_skipped);
	gyr_json_u64(&j, "trips", n->supervisor_trips);
	gyr_json_u64(&j, "safe_ticks", n->safe_ticks);
	gyr_json_bool(&j, "safe_now", d->loop.safe);
	gyr_json_u64(&j, "rx_gated", n->rx_gated);
	gyr_json_u64(&j, "rx_distrusted", n->rx_distrusted);
	gyr_json_arr(&j, "untrusted_ticks");
	for (unsigned k = 0; k < GYR_LOOP_CHANNELS; k++)
		gyr_json_u64(&j, NULL, n->untrusted_ticks[k]);
	gyr_json_end(&j);
	gyr_json_end(&j);
	gyr_json_u64(&j, "log_dropped", gyr_ring_drops(&d->rt_log, 0));
	gyr_json_u64(&j, "sync_timeouts", d->sync_timeouts);
	gyr_json_u64(&j, "last_tick", d->out.tick);
	/* every counter of the list, by its HEALTH name (gyr_counters.h) */
	gyrod_counters(d, d->t_end_ns, &cn);
	gyr_json_obj(&j, "counters");
	GYR_COUNTERS(JSON_, JSON_CH_)
	gyr_json_end(&j);
	gyr_json_arr(&j, "channels");
	for (unsigned k = 0; k < GYR_LOOP_CHANNELS; k++) {
		gyr_json_obj(&j, NULL);
		gyr_json_numf(&j, "peak_gamma", "%.9g", d->peak_gamma[k]);
		gyr_json_numf(&j, "peak_current", "%.9g", d->peak_current[k]);
		gyr_json_u64(&j, "stale_ticks", n->stale_ticks[k]);
		gyr_json_u64(&j, "dead_ticks", n->dead_ticks[k]);
		gyr_json_u64(&j, "saturated_ticks", n->saturated_ticks[k]);
		gyr_json_u64(&j, "observer_restarts", n->observer_restarts[k]);
		gyr_json_u64(&j, "observer_divergences", n->observer_divergences[k]);
		gyr_json_numf(&j, "x3_est", "%.17g", d->out.obs[k].x[2]);
		gyr_json_end(&j);
	}
	gyr_json_end(&j);
	gyr_json_end(&j);
	return gyr_json_finish(&j);
}

