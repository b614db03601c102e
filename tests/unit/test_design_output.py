#!/usr/bin/env python3
"""What the programs print of a design, checked against closed forms.

`gyroctl gains [--rate]` and `gyrod --check-config` print each channel's
gains and poles (one writer, src/io/gyr_design_json.c).  Here the printed
numbers are checked against formulas written from the paper, not from the C:

- the observer's error polynomial from the printed gains and the model,
  s^3 + (n/J + k1) s^2 + ((m + n k1)/J + k2) s + k3 (eq. 18), is the
  standard form asked for, and the printed observer poles are its roots;
- the modal control's loop s^2 + (n + chi p2)/J s + (m + chi p1)/J
  (eqs. 22-23) is the control form, with the printed control poles as roots;
- the sampled loop's figures hang together: rho = max |discrete pole|,
  rho_limit = exp(-0.5 h min|Re s|), wh = h max|s|, and the delay margin's
  periods, seconds and integer part agree;
- gyrod --check-config prints, per channel, what gyroctl gains prints for
  that channel's design;
- in timer mode a rate whose design tolerates less than one period of
  command delay is refused with FILE:LINE (101 Hz), the next one taken
  (102 Hz), and sync mode takes 100 Hz with a warning;
- simulate: --J sets the observer's model only, --plant-J the true motor,
  whose open-loop peak hunting rate is the closed form of J g'' + n g' + m g
  = M; evaluate: the design from --config FILE, --set and the options
  alike, the plant apart, the sweep's plot kept unless --force;
- identify: from evaluate --log of a plant off the model per channel, the
  plant's ratios to J within the printed intervals, and the fitted model's
  gains placing the control poles (eqs. 22-23).

usage: python3 tests/unit/test_design_output.py [BUILD_DIR]
GYR_TEST_RUNNER (e.g. qemu-aarch64 -L SYSROOT) runs programs built for
another CPU, as scripts/run-unit-tests.sh does.
"""
import json
import math
import os
import shlex
import subprocess
import sys
import tempfile
import unittest

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
BUILD = os.path.join(ROOT, sys.argv[1] if len(sys.argv) > 1 else "build")
RUNNER = shlex.split(os.environ.get("GYR_TEST_RUNNER", ""))

PAPER = dict(J=0.03, n=0.2, m=12.0, chi=1.0, T=0.05, w0=50.0)


def run(prog, *args):
    p = subprocess.run(RUNNER + [os.path.join(BUILD, prog)] + list(args), cwd=ROOT,
                       capture_output=True, text=True, timeout=120)
    return p.returncode, p.stdout, p.stderr


def lcm_log_drop(src, dst, channel):
    """Copy the LCM log src to dst without channel's events (the log format:
    per event the sync word 0xEDA1DA01, eventnum, timestamp, the channel's
    and the data's lengths, big-endian, then both).  The channels of src's
    events, in order."""
    import struct
    seen = []
    with open(src, "rb") as f, open(dst, "wb") as g:
        while True:
            head = f.read(28)
            if len(head) < 28:
                break
            sync, num, ts, clen, dlen = struct.unpack(">IqqII", head)
            if sync != 0xEDA1DA01:
                raise ValueError("not an LCM log event at %d" % (f.tell() - 28))
            body = f.read(clen + dlen)
            name = body[:clen].decode()
            seen.append(name)
            if name != channel:
                g.write(head + body)
    return seen


def observer_form(name, T):
    """Monic 3rd-order standard forms, coefficients [1, a2, a1, a0]."""
    if name == "paper":  # the paper's (4/T, 8/T^2, 8/T^3)
        return [1.0, 4 / T, 8 / T ** 2, 8 / T ** 3]
    if name == "binomial":  # (s + 1/T)^3
        w = 1 / T
        return [1.0, 3 * w, 3 * w ** 2, w ** 3]
    raise ValueError(name)


def control_form(name, w0):
    if name == "binomial":  # (s + w0)^2
        return [1.0, 2 * w0, w0 ** 2]
    if name == "butterworth":
        return [1.0, math.sqrt(2) * w0, w0 ** 2]
    raise ValueError(name)


def polyval(c, s):
    v = 0j
    for a in c:
        v = v * s + a
    return v


def pole(p):
    return complex(p[0], p[1])


class Design(unittest.TestCase):
    def check_form(self, got, want, poles, tol):
        """The polynomial from the printed gains is the form wanted, and the
        printed poles are its roots (|p(s)| against the size of its terms)."""
        for g, w in zip(got, want):
            self.assertAlmostEqual(g / w, 1.0, places=9)
        deg = len(want) - 1
        for p in poles:
            s = pole(p)
            scale = sum(abs(a) * abs(s) ** (deg - i) for i, a in enumerate(want))
            self.assertLess(abs(polyval(want, s)) / scale, tol)

    def check_channel(self, ch, spec, rate=None, obs="paper", ctl="binomial"):
        J, n, m, chi, T, w0 = (spec[k] for k in ("J", "n", "m", "chi", "T", "w0"))
        k1, k2, k3, p1, p2 = (ch[k] for k in ("k1", "k2", "k3", "p1", "p2"))
        self.check_form([1.0, n / J + k1, (m + n * k1) / J + k2, k3], observer_form(obs, T),
                        ch["observer_poles"], 1e-9)
        self.check_form([1.0, (n + chi * p2) / J, (m + chi * p1) / J], control_form(ctl, w0),
                        ch["control_poles"], 1e-7)  # a double root: less precise
        if rate is None:
            self.assertNotIn("rate_hz", ch)
            return
        h = 1.0 / rate
        cont = [pole(p) for p in ch["observer_poles"] + ch["control_poles"]]
        self.assertEqual(ch["rate_hz"], rate)
        self.assertAlmostEqual(ch["wh"] / (h * max(abs(s) for s in cont)), 1.0, places=9)
        self.assertEqual(ch["wh_limit"], 0.5)
        self.assertAlmostEqual(ch["discrete_rho_limit"]
                               / math.exp(-0.5 * h * min(abs(s.real) for s in cont)), 1.0, places=9)
        zs = [pole(p) for p in ch["discrete_poles"]]
        self.assertEqual(len(zs), 5)
        self.assertAlmostEqual(ch["discrete_rho"], max(abs(z) for z in zs), places=9)
        self.assertLess(ch["discrete_rho"], ch["discrete_rho_limit"])
        # complex poles come in conjugate pairs
        for z in zs:
            self.assertTrue(any(abs(z.conjugate() - y) < 1e-9 for y in zs))
        tau = ch["delay_critical_periods"]
        self.assertAlmostEqual(ch["delay_critical_s"] / (tau * h), 1.0, places=9)
        self.assertEqual(ch["delay_margin_periods"], math.ceil(tau) - 1)
        # the critical delay is where |L| = 1 at the crossover: between the
        # continuous loop's corner frequencies, well below Nyquist
        self.assertLess(ch["delay_crossover_rad_s"], math.pi * rate)

    def test_gains_default(self):
        rc, out, err = run("gyroctl", "gains")
        self.assertEqual(rc, 0, err)
        chans = json.loads(out)["channels"]
        self.assertEqual(len(chans), 3)
        for ch in chans:
            self.check_channel(ch, PAPER)

    def test_gains_rates(self):
        for rate in (200.0, 1000.0, 10000.0):
            rc, out, err = run("gyroctl", "gains", "--rate", "%g" % rate)
            self.assertEqual(rc, 0, err)
            for ch in json.loads(out)["channels"]:
                self.check_channel(ch, PAPER, rate)

    def test_gains_other_design(self):
        spec = dict(J=0.05, n=0.4, m=20.0, chi=2.0, T=0.08, w0=30.0)
        rc, out, err = run("gyroctl", "gains", "--rate", "500", "--J", "0.05", "--n", "0.4",
                           "--m", "20", "--chi", "2", "--T", "0.08", "--w0", "30",
                           "--observer-form", "binomial", "--control-form", "butterworth")
        self.assertEqual(rc, 0, err)
        self.check_channel(json.loads(out)["channels"][1], spec, 500.0, "binomial",
                           "butterworth")

    def check_config(self, text):
        with tempfile.NamedTemporaryFile("w", suffix=".ini", delete=False) as f:
            f.write(text)
        try:
            return (f.name,) + run("gyrod", "--check-config", f.name)
        finally:
            os.unlink(f.name)

    def test_check_config_matches_gains(self):
        _, rc, out, err = self.check_config(
            "[loop]\nrate_hz = 500\n[channel.1]\nJ = 0.05\nn = 0.4\nm = 20\nchi = 2\n"
            "T = 0.08\nw0 = 30\nobserver_form = binomial\ncontrol_form = butterworth\n")
        self.assertEqual(rc, 0, err)
        chans = json.loads(out)["channels"]
        rc, g0, err = run("gyroctl", "gains", "--rate", "500")
        self.assertEqual(rc, 0, err)
        rc, g1, err = run("gyroctl", "gains", "--rate", "500", "--J", "0.05", "--n", "0.4",
                          "--m", "20", "--chi", "2", "--T", "0.08", "--w0", "30",
                          "--observer-form", "binomial", "--control-form", "butterworth")
        self.assertEqual(rc, 0, err)
        for j, ref in ((0, g0), (1, g1), (2, g0)):
            want = json.loads(ref)["channels"][j]
            for k, v in want.items():
                if k.startswith("stride_rho"):
                    continue  # gyroctl gains' own table (gyr_design_stride_rho)
                self.assertEqual(chans[j][k], v, "channel %d %s" % (j, k))
        self.check_channel(chans[1], dict(J=0.05, n=0.4, m=20.0, chi=2.0, T=0.08, w0=30.0),
                           500.0, "binomial", "butterworth")

    def test_timer_mode_needs_one_period(self):
        path, rc, out, err = self.check_config("[loop]\nrate_hz = 101\n")
        self.assertEqual(rc, 1)
        self.assertIn("%s:2: channel.0: design rejected at 101 Hz in timer mode" % path, err)
        self.assertEqual(out, "")
        _, rc, out, err = self.check_config("[loop]\nrate_hz = 102\n")
        self.assertEqual(rc, 0, err)
        self.assertEqual(json.loads(out)["channels"][0]["delay_margin_periods"], 1)
        _, rc, out, err = self.check_config("[loop]\nrate_hz = 100\nmode = sync\n")
        self.assertEqual(rc, 0, err)
        self.assertEqual(err.count("one period of command delay makes the loop unstable"), 3)
        self.assertEqual(json.loads(out)["channels"][2]["delay_margin_periods"], 0)


def open_loop_peak_rate(J, n, m, M=0.12):
    """Peak of g' for J g'' + n g' + m g = M from rest (underdamped):
    g' = M/(J wd) e^(-a t) sin(wd t), a = n/(2J), peak at tan(wd t) = wd/a."""
    a = n / (2 * J)
    wd = math.sqrt(m / J - a * a)
    t = math.atan2(wd, a) / wd
    return M / (J * wd) * math.exp(-a * t) * math.sin(wd * t)


class SimulateEvaluateOptions(unittest.TestCase):
    def simulate(self, *args):
        rc, out, err = run("gyroctl", "simulate", "--scenario", "paper", *args)
        self.assertEqual(rc, 0, err)
        return json.loads(out)

    def test_simulate_model_and_plant_apart(self):
        base = self.simulate()
        model = self.simulate("--J", "0.036")
        plant = self.simulate("--plant-J", "0.036")
        for d, J in ((base, 0.03), (model, 0.03), (plant, 0.036)):
            want = open_loop_peak_rate(J, 0.2, 12.0)
            self.assertAlmostEqual(d["peak_gammadot_ol"] / want, 1.0, delta=2e-3)
        self.assertEqual(model["peak_gammadot_ol"], base["peak_gammadot_ol"])
        self.assertNotEqual(model["peak_gammadot"], base["peak_gammadot"])

    def evaluate(self, *args):
        rc, out, err = run("gyroctl", "evaluate", "--scenario", "scale", "--draws", "0",
                           "--json", *args)
        self.assertEqual(rc, 0, err)
        return json.loads(out)["scenarios"][0]

    def test_evaluate_design_sources_agree(self):
        with tempfile.NamedTemporaryFile("w", suffix=".ini", delete=False) as f:
            f.write("[comp]\naccel = x3\n[channel.0]\nT = 0.06\n")
        try:
            from_file = self.evaluate("--config", f.name)
        finally:
            os.unlink(f.name)
        from_set = self.evaluate("--set", "comp.accel=x3", "--set", "channel.0.T=0.06")
        self.assertEqual(from_file, from_set)
        from_opt = self.evaluate("--accel", "x3", "--set", "channel.0.T=0.06")
        self.assertEqual(from_file, from_opt)
        self.assertEqual(from_file["accel"], "x3")
        default = self.evaluate()
        self.assertEqual(default["accel"], "fused")
        for a in range(3):  # the paper's X3 reads the torque step, the fused does not
            self.assertLess(from_file["axes"][a]["ratio_rms"]["control_algorithmic"], 1.0)
            self.assertGreater(default["axes"][a]["ratio_rms"]["control_algorithmic"], 5.0)
        model = self.evaluate("--J", "0.036")
        plant = self.evaluate("--plant-J", "0.036")
        self.assertEqual((model["model"]["J"], model["plant"]["J"]), (0.036, 0.03))
        self.assertEqual((plant["model"]["J"], plant["plant"]["J"]), (0.03, 0.036))
        rc, _, err = run("gyroctl", "evaluate", "--set", "comp.fuse_order=3")
        self.assertEqual(rc, 2)
        self.assertIn("fuse_order", err)

    def test_identify_against_the_plant(self):
        """evaluate --log of a plant off the model per channel, identify: each
        ratio within 2 of its 95 % half-widths of the plant's (J, n, m, chi
        as given; M/J = 0.12/J from the paper scenario's step), the model at
        the configured J has those ratios, the design's gains follow the
        paper's closed forms for it, and the log is not overwritten."""
        J, n, m, chi = (0.036, 0.024, 0.03), (0.16, 0.24, 0.2), (14.4, 9.6, 12.0), (0.8, 1.2, 1.0)
        with tempfile.TemporaryDirectory() as d:
            log = os.path.join(d, "id.lcm")
            args = ["evaluate", "--scenario", "paper", "--duration", "5", "--draws", "0",
                    "--set", "loop.excite_A=0.02", "--log", log,
                    "--plant-J", ",".join(map(str, J)), "--plant-n", ",".join(map(str, n)),
                    "--plant-m", ",".join(map(str, m)), "--plant-chi", ",".join(map(str, chi))]
            rc, _, err = run("gyroctl", *args)
            self.assertEqual(rc, 0, err)
            rc, _, err = run("gyroctl", *args)
            self.assertEqual(rc, 2)
            self.assertIn("--force", err)
            rc, out, err = run("gyroctl", "identify", log, "--json")
            self.assertEqual(rc, 0, err)
        fit = json.loads(out)
        self.assertTrue(fit["excitation"])
        self.assertEqual(len(fit["channels"]), 3)
        for c in fit["channels"]:
            j = c["channel"]
            true = dict(n_J=n[j] / J[j], m_J=m[j] / J[j], chi_J=chi[j] / J[j], M_J=0.12 / J[j])
            for k, v in true.items():
                self.assertLess(abs(c[k]["value"] - v), 2 * c[k]["ci95"], (j, k))
                self.assertLess(c[k]["ci95"], 0.01 * v, (j, k))
            self.assertFalse(c["weak_excitation"])
            mod = c["model"]
            self.assertEqual(mod["J"], PAPER["J"])
            self.assertAlmostEqual(mod["n"] / mod["J"], c["n_J"]["value"], places=5)
            self.assertAlmostEqual(mod["chi"] / mod["J"], c["chi_J"]["value"], places=4)
            # eq. 22-23: (m + chi p1)/J = w0^2, (n + chi p2)/J = 2 w0 (binomial)
            g = c["gains"]
            w0 = PAPER["w0"]
            self.assertAlmostEqual((mod["m"] + mod["chi"] * g["p1"]) / mod["J"] / w0 ** 2, 1, 6)
            self.assertAlmostEqual((mod["n"] + mod["chi"] * g["p2"]) / mod["J"] / (2 * w0), 1, 6)

    def test_identify_design_from_the_log(self):
        """evaluate --log writes GYROD_CONFIG first, as gyrod's logs have it:
        identify then takes the model's J, the rate and FD from it without
        --config and says so (the fitted model at the logged J, the ratios
        the plant's); --config FILE wins over it, and a log without
        GYROD_CONFIG falls back to the built-in defaults."""
        J, n = (0.03, 0.03, 0.036), (0.2, 0.2, 0.24)
        with tempfile.TemporaryDirectory() as d:
            log = os.path.join(d, "id.lcm")
            rc, _, err = run("gyroctl", "evaluate", "--scenario", "paper", "--duration", "5",
                             "--draws", "0", "--set", "loop.excite_A=0.02",
                             "--set", "loop.rate_hz=500", "--set", "can.fd=true",
                             "--set", "channel.2.J=0.036", "--log", log,
                             "--plant-J", ",".join(map(str, J)),
                             "--plant-n", ",".join(map(str, n)))
            self.assertEqual(rc, 0, err)
            rc, out, err = run("gyroctl", "identify", log, "--json")
            self.assertEqual(rc, 0, err)
            self.assertNotIn("the configuration at", err)  # no rate mismatch
            fit = json.loads(out)
            rc, text, err = run("gyroctl", "identify", log)
            self.assertEqual(rc, 0, err)
            self.assertIn("500 Hz, FD): from the log's GYROD_CONFIG", text)
            conf = os.path.join(d, "other.ini")
            with open(conf, "w") as f:
                f.write("[channel.2]\nJ = 0.05\n")
            rc, out, err = run("gyroctl", "identify", log, "--json", "--config", conf)
            self.assertEqual(rc, 0, err)
            self.assertIn("the log ran at 500 Hz, the configuration at 1000 Hz", err)
            other = json.loads(out)
            rc, text, err = run("gyroctl", "identify", log, "--config", conf)
            self.assertIn("from --config %s, not from the log's GYROD_CONFIG" % conf, text)
            # an older log: the same events without GYROD_CONFIG
            older = os.path.join(d, "older.lcm")
            channels = lcm_log_drop(log, older, "GYROD_CONFIG")
            self.assertEqual(channels[0], "GYROD_CONFIG")  # the first event
            rc, out, err = run("gyroctl", "identify", older, "--json")
            self.assertEqual(rc, 0, err)
            self.assertIn("the log ran at 500 Hz, the configuration at 1000 Hz", err)
            bare = json.loads(out)
        des = fit["design"]
        self.assertEqual((des["from"], des["configs_in_log"], des["rate_hz"], des["fd"]),
                         ("log", 1, 500, True))
        self.assertEqual(fit["rate_hz"], 500)
        for c in fit["channels"]:
            j = c["channel"]
            mod = c["model"]
            self.assertEqual(mod["J"], 0.036 if j == 2 else 0.03)
            # the plant's ratios, and the model at the logged J carries them
            self.assertLess(abs(c["n_J"]["value"] - n[j] / J[j]), 2 * c["n_J"]["ci95"], j)
            self.assertLess(abs(c["m_J"]["value"] - 12.0 / J[j]), 2 * c["m_J"]["ci95"], j)
            self.assertAlmostEqual(mod["n"] / mod["J"], c["n_J"]["value"], places=5)
        des = other["design"]
        self.assertEqual((des["from"], des["source"], des["rate_hz"], des["fd"]),
                         ("config", conf, 1000, False))
        self.assertEqual([c["model"]["J"] for c in other["channels"]], [0.03, 0.03, 0.05])
        self.assertEqual((bare["design"]["from"], bare["design"]["configs_in_log"]),
                         ("defaults", 0))
        self.assertEqual([c["model"]["J"] for c in bare["channels"]], [0.03] * 3)

    def test_sweep_plot_not_overwritten(self):
        with tempfile.TemporaryDirectory() as d:
            rc, out, err = run("gyroctl", "evaluate", "--sweep", "2:8:2", "--plot", d)
            if rc != 0 and "gnuplot" in err:
                self.skipTest("no gnuplot")
            self.assertEqual(rc, 0, err)
            self.assertIn("minimum ratio", out)
            with open(os.path.join(d, "sweep.csv")) as f:
                rows = f.read().splitlines()
            self.assertEqual(rows[0], "f_hz,ratio_xi,ratio_eta,ratio_zeta")
            self.assertEqual([float(r.split(",")[0]) for r in rows[1:]], [2.0, 8.0])
            rc, _, err = run("gyroctl", "evaluate", "--sweep", "2:8:2", "--plot", d)
            self.assertEqual(rc, 1)
            self.assertIn("not overwritten", err)
            with open(os.path.join(d, "sweep.csv")) as f:
                self.assertEqual(f.read().splitlines(), rows)
            rc, _, err = run("gyroctl", "evaluate", "--sweep", "2:8:2", "--plot", d, "--force")
            self.assertEqual(rc, 0, err)


if __name__ == "__main__":
    unittest.main(argv=sys.argv[:1], verbosity=1)
