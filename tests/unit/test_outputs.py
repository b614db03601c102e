#!/usr/bin/env python3
"""No program destroys or silently misreports data (issue 14), end to end.

- Outputs: an output that is the input is refused and the input left
  intact (gyrod --replay-out, gyroctl log2csv --out); an existing file is
  refused without --force and overwritten with it (the same two, and
  gyroctl simulate --csv); '-' is stdout; simulate --plot DIR makes DIR
  and never writes a plot to stdout, and fails before writing anything
  when DIR cannot be made.
- JSON: every JSON output parses with Python's json module, also with a
  config path holding '"' and '\\'; what is not finite is null.
- Config: interface = "can0" and url = bogus://x are refused with FILE:LINE
  by --check-config; the shipped file at rate_hz = 200 stays fresh.
- Replay: the log test_replay wrote (GYR_REPLAY_LOG, a 300-tick log at
  1 kHz) replays exactly; at --rate 500 it is refused; a corrupted copy is
  refused with exit 1.
- gyroctl: evaluate with a window that holds no sample, gains with
  gyrod's out-of-range values: refused, non-zero.

usage: python3 tests/unit/test_outputs.py [BUILD_DIR]
(make unit runs it after the C tests, with GYR_REPLAY_LOG set.)
"""
import hashlib
import json
import os
import shlex
import shutil
import subprocess
import sys
import tempfile
import unittest

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
BUILD = os.path.join(ROOT, sys.argv[1] if len(sys.argv) > 1 else "build")
RUNNER = shlex.split(os.environ.get("GYR_TEST_RUNNER", ""))
LOG = os.environ.get("GYR_REPLAY_LOG", os.path.join(BUILD, "tests", "replay_fixture.lcm"))


def run(prog, *args, cwd=ROOT):
    p = subprocess.run(RUNNER + [os.path.join(BUILD, prog)] + list(args), cwd=cwd,
                       capture_output=True, timeout=300)
    return p.returncode, p.stdout.decode(errors="replace"), p.stderr.decode(errors="replace")


def digest(path):
    with open(path, "rb") as f:
        return hashlib.sha256(f.read()).hexdigest()


def strict_json(text):
    """json.loads that refuses NaN/Infinity (not JSON) as well."""
    def bad(c):
        raise ValueError("not JSON: %s" % c)
    return json.loads(text, parse_constant=bad)


class Temp(unittest.TestCase):
    def setUp(self):
        self.dir = tempfile.mkdtemp(prefix="gyr_outputs_")

    def tearDown(self):
        shutil.rmtree(self.dir)

    def path(self, *names):
        return os.path.join(self.dir, *names)

    def log_copy(self):
        if not os.path.exists(LOG):
            self.fail("%s missing: run build/tests/test_replay with GYR_REPLAY_LOG first" % LOG)
        dst = self.path("log.lcm")
        shutil.copy(LOG, dst)
        return dst


class Outputs(Temp):
    def test_replay_out_is_the_input(self):
        log = self.log_copy()
        before = digest(log)
        rc, out, err = run("gyrod", "--replay", log, "--replay-out", log)
        self.assertEqual(rc, 1)
        self.assertIn("is the input", err)
        self.assertEqual(out, "")
        rc, _, err = run("gyrod", "--replay", log, "--replay-out", log, "--force")
        self.assertEqual(rc, 1, "--force never overwrites the input")
        # through another name: a symbolic link to the log
        os.symlink(log, self.path("link.lcm"))
        rc, _, err = run("gyrod", "--replay", log, "--replay-out", self.path("link.lcm"))
        self.assertEqual(rc, 1)
        self.assertIn("is the input", err)
        self.assertEqual(digest(log), before)

    def test_replay_out_exists(self):
        log = self.log_copy()
        out_log = self.path("re.lcm")
        rc, out, err = run("gyrod", "--replay", log, "--replay-out", out_log)
        self.assertEqual(rc, 0, err)
        size = os.path.getsize(out_log)
        self.assertGreater(size, 0)
        with open(out_log, "ab") as f:
            f.write(b"x")
        rc, out, err = run("gyrod", "--replay", log, "--replay-out", out_log)
        self.assertEqual(rc, 1)
        self.assertIn("exists", err)
        self.assertIn("--force", err)
        self.assertEqual(os.path.getsize(out_log), size + 1)
        rc, out, err = run("gyrod", "--replay", log, "--replay-out", out_log, "--force")
        self.assertEqual(rc, 0, err)
        self.assertEqual(os.path.getsize(out_log), size)
        rc, out, err = run("gyrod", "--replay", log, "--replay-out", "-")
        self.assertEqual(rc, 1)
        rc, out, err = run("gyrod", "--replay-out", out_log)
        self.assertEqual(rc, 2)
        self.assertIn("needs --replay", err)

    def test_log2csv_outputs(self):
        log = self.log_copy()
        before = digest(log)
        rc, out, err = run("gyroctl", "log2csv", log, "GYROD_CYCLE", "--out", log)
        self.assertEqual(rc, 1)
        self.assertIn("is the input", err)
        self.assertEqual(digest(log), before)
        csv = self.path("cycle.csv")
        rc, out, err = run("gyroctl", "log2csv", log, "GYROD_CYCLE", "--out", csv)
        self.assertEqual(rc, 0, err)
        with open(csv) as f:
            rows = f.read().splitlines()
        self.assertEqual(len(rows), 301)  # a header and 300 ticks
        rc, out, err = run("gyroctl", "log2csv", log, "GYROD_CYCLE", "--out", csv)
        self.assertEqual(rc, 1)
        self.assertIn("exists", err)
        rc, out, err = run("gyroctl", "log2csv", log, "GYROD_CYCLE", "--force", "--out", csv)
        self.assertEqual(rc, 0, err)
        rc, out, err = run("gyroctl", "log2csv", log, "GYROD_CYCLE", "--out", "-")
        self.assertEqual(rc, 0, err)
        self.assertEqual(out.splitlines(), rows)
        rc, out, err = run("gyroctl", "log2csv", log, "GYROD_CYCLE", "--out")
        self.assertEqual(rc, 2)

    def test_log2csv_channels_and_all(self):
        log = self.log_copy()
        # the fixture (test_replay.c): 300 ticks in batches of 10, one
        # 16-byte GYROD_HEALTH of no known type
        rc, out, err = run("gyroctl", "log2csv", log)
        self.assertEqual(rc, 0, err)
        self.assertEqual(out.splitlines(), ["channel,messages,type",
                                            "GYROD_CYCLE,30,cycle_batch_t",
                                            "GYROD_HEALTH,1,unknown"])
        d = self.path("all")
        rc, out, err = run("gyroctl", "log2csv", log, "--all", d)
        self.assertEqual(rc, 0, err)
        self.assertEqual(sorted(os.listdir(d)), ["GYROD_CYCLE.csv"])
        rc, one, err = run("gyroctl", "log2csv", log, "GYROD_CYCLE", "--out", "-")
        with open(os.path.join(d, "GYROD_CYCLE.csv")) as f:
            exported = f.read()
        self.assertEqual(exported, one)
        self.assertEqual(len(exported.splitlines()), 301)
        with open(os.path.join(d, "GYROD_CYCLE.csv"), "w") as f:
            f.write("keep me\n")
        rc, out, err = run("gyroctl", "log2csv", log, "--all", d)
        self.assertEqual(rc, 1)
        self.assertIn("exists", err)
        with open(os.path.join(d, "GYROD_CYCLE.csv")) as f:
            self.assertEqual(f.read(), "keep me\n")
        rc, out, err = run("gyroctl", "log2csv", log, "--all", d, "--force")
        self.assertEqual(rc, 0, err)
        with open(os.path.join(d, "GYROD_CYCLE.csv")) as f:
            self.assertEqual(f.read(), one)
        rc, out, err = run("gyroctl", "log2csv", log, "--all", d, "--out", "x")
        self.assertEqual(rc, 2)
        # not an LCM log: said, not an empty listing
        rc, out, err = run("gyroctl", "log2csv", os.path.join(d, "GYROD_CYCLE.csv"))
        self.assertEqual(rc, 1)
        self.assertIn("no LCM events", err)

    def test_simulate_csv_exists(self):
        csv = self.path("paper.csv")
        with open(csv, "w") as f:
            f.write("keep me\n")
        rc, out, err = run("gyroctl", "simulate", "--scenario", "paper", "--csv", csv)
        self.assertEqual(rc, 1)
        self.assertIn("exists", err)
        self.assertEqual(out, "")
        with open(csv) as f:
            self.assertEqual(f.read(), "keep me\n")
        rc, out, err = run("gyroctl", "simulate", "--scenario", "paper", "--csv", csv, "--force")
        self.assertEqual(rc, 0, err)
        rows = strict_json(out)["rows"]
        with open(csv) as f:
            self.assertEqual(len(f.read().splitlines()), rows + 1)
        # '-': the CSV on stdout, the summary on stderr
        rc, out, err = run("gyroctl", "simulate", "--scenario", "paper", "--csv", "-")
        self.assertEqual(rc, 0, err)
        self.assertTrue(out.startswith("t,gamma_ol,"))
        self.assertEqual(len(out.splitlines()), rows + 1)
        self.assertEqual(strict_json(err.strip().splitlines()[-1])["rows"], rows)

    @unittest.skipUnless(shutil.which("gnuplot"), "gnuplot not installed")
    def test_simulate_plot_dir(self):
        d = self.path("plots")
        rc, out, err = run("gyroctl", "simulate", "--scenario", "paper", "--plot", d)
        self.assertEqual(rc, 0, err)
        strict_json(out)  # only the summary on stdout, no PNG
        self.assertLess(len(out), 2000)
        for f in ("paper.csv", "fig2_gamma.png", "fig3_gammadot.png", "x3_estimate.png"):
            self.assertGreater(os.path.getsize(os.path.join(d, f)), 0, f)
        rc, out, err = run("gyroctl", "simulate", "--scenario", "paper", "--plot", d)
        self.assertEqual(rc, 1)
        self.assertIn("exists", err)
        rc, out, err = run("gyroctl", "simulate", "--scenario", "paper", "--plot", d, "--force")
        self.assertEqual(rc, 0, err)

    def test_simulate_plot_dir_impossible(self):
        d = self.path("missing", "plots")
        rc, out, err = run("gyroctl", "simulate", "--scenario", "paper", "--plot", d)
        self.assertEqual(rc, 1)
        self.assertEqual(out, "")
        self.assertIn("No such file or directory", err)
        self.assertFalse(os.path.exists(self.path("missing")))
        rc, out, err = run("gyroctl", "simulate", "--scenario", "paper", "--plot",
                           self.path("it's"))
        self.assertEqual(rc, 1)
        self.assertIn("gnuplot", err)
        self.assertEqual(out, "")


class Json(Temp):
    def test_check_config_odd_path(self):
        d = self.path('we"ird\\dir')
        os.mkdir(d)
        conf = os.path.join(d, "gyrod.ini")
        shutil.copy(os.path.join(ROOT, "etc", "gyrod.ini"), conf)
        rc, out, err = run("gyrod", "--check-config", conf)
        self.assertEqual(rc, 0, err)
        doc = strict_json(out)
        self.assertEqual(doc["config"], conf)
        self.assertEqual(doc["can"]["interface"], "vcan0")
        self.assertEqual(doc["warnings"], [])
        # a warning, with its line
        with open(os.path.join(ROOT, "etc", "gyrod.ini")) as f:
            text = f.read()
        text = text.replace("rate_hz = 1000\n", "rate_hz = 200\n", 1)
        text = text.replace("stale_after_s = auto\n", "stale_after_s = 0.0015\n", 1)
        with open(conf, "w") as f:
            f.write(text)
        line = text[:text.index("stale_after_s = 0.0015")].count("\n") + 1
        rc, out, err = run("gyrod", "--check-config", conf)
        self.assertEqual(rc, 0, err)
        self.assertIn("%s:%d: warning: stale_after 0.0015 s is 0.3 periods at 200 Hz" %
                      (conf, line), err)
        self.assertEqual(strict_json(out)["warnings"][0]["line"], line)

    def test_programs_print_json(self):
        for args in (["gyroctl", "gains"], ["gyroctl", "gains", "--rate", "1000"],
                     ["gyroctl", "simulate", "--scenario", "paper"],
                     ["gyroctl", "simulate", "--scenario", "paper", "--rate", "500",
                      "--delay", "1"],
                     ["gyroctl", "evaluate", "--scenario", "all", "--json", "--draws", "2"],
                     ["gyrod", "--check-config", "etc/gyrod.ini"],
                     ["gyrod", "--replay", LOG]):
            rc, out, err = run(*args)
            self.assertEqual(rc, 0, "%s: %s" % (args, err))
            try:
                strict_json(out)
            except ValueError as e:
                self.fail("%s: %s\n%s" % (args, e, out[:400]))

    def test_nan_is_null(self):
        # the paper scenario's friction estimate in config mode, and any ratio
        # over a zero: whatever is not finite must come out as null
        rc, out, err = run("gyroctl", "evaluate", "--scenario", "all", "--json", "--draws",
                           "2", "--no-noise")
        self.assertEqual(rc, 0, err)
        strict_json(out)  # refuses NaN and Infinity, which are not JSON


class Config(Temp):
    def check(self, text):
        conf = self.path("c.ini")
        with open(conf, "w") as f:
            f.write(text)
        rc, out, err = run("gyrod", "--check-config", conf)
        return conf, rc, out, err

    def test_quoted_interface(self):
        conf, rc, out, err = self.check('[can]\ninterface = "can0"\n')
        self.assertEqual(rc, 1)
        self.assertEqual(out, "")
        self.assertIn("%s:2: interface:" % conf, err)
        # on the command line the same refusal is a usage error (issue 16)
        rc, out, err = run("gyrod", "--check-config", "etc/gyrod.ini", "--iface", "a/b")
        self.assertEqual(rc, 2)

    def test_bogus_url(self):
        conf, rc, out, err = self.check("[lcm]\nurl = bogus://x\n")
        self.assertEqual(rc, 1)
        self.assertIn("%s:2: url: 'bogus://x' has no LCM provider" % conf, err)
        rc, out, err = run("gyrod", "--check-config", "etc/gyrod.ini", "--lcm-url",
                           "udpm://10.1.2.3:7667")
        self.assertEqual(rc, 2)
        self.assertIn("multicast", err)


class Replay(Temp):
    def test_rate_and_corruption(self):
        log = self.log_copy()
        rc, out, err = run("gyrod", "--replay", log)
        self.assertEqual(rc, 0, err)
        rep = strict_json(out)["replay"]
        self.assertEqual(rep["compared"], 300)
        self.assertEqual(rep["max_diff_x3"], 0)
        self.assertEqual(rep["source"], "GYROD_CYCLE")
        self.assertEqual(rep["log_rate_hz"], 1000)
        rc, out, err = run("gyrod", "--replay", log, "--rate", "500")
        self.assertEqual(rc, 1)
        self.assertIn("recorded at 1000 Hz", err)
        self.assertEqual(out, "")
        with open(log, "r+b") as f:
            f.seek(os.path.getsize(log) // 2 + 100)
            f.write(b"\x7e" * 600)
        rc, out, err = run("gyrod", "--replay", log)
        self.assertEqual(rc, 1)
        self.assertIn("corrupted", err)
        self.assertEqual(out, "")


class Gyroctl(unittest.TestCase):
    def test_evaluate_empty_window(self):
        rc, out, err = run("gyroctl", "evaluate", "--duration", "0.4")
        self.assertEqual(rc, 2)
        self.assertIn("no sample", err)
        self.assertEqual(out, "")

    def test_limits_are_gyrods(self):
        for opt, value in (("--T", "1e308"), ("--rate", "1e9"), ("--rate", "0.5"),
                           ("--J", "0"), ("--w0", "2e6"), ("--chi", "0")):
            rc, out, err = run("gyroctl", "gains", opt, value)
            self.assertEqual(rc, 2, "%s %s" % (opt, value))
            self.assertIn("gyrod's", err)
            self.assertEqual(out, "")
        # the same value through gyrod's own check (a usage error there too)
        rc, out, err = run("gyrod", "--check-config", "etc/gyrod.ini", "--set",
                           "channel.T=1e308")
        self.assertEqual(rc, 2)
        self.assertIn("out of range (0, 1000] s", err)
        rc, out, err = run("gyroctl", "gains", "--T", "1000")
        self.assertEqual(rc, 0, err)


if __name__ == "__main__":
    unittest.main(argv=sys.argv[:1], verbosity=1)
