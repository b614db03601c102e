#!/usr/bin/env python3
"""The three programs talk one way (issue 16, part 3), end to end.

- GNU conventions everywhere: -h/--help (exit 0, usage on stdout) and
  -V/--version ("PROG VERSION", the Makefile's GYR_VERSION, the same for
  gyrod, gyrosim and gyroctl and each gyroctl command); --opt=val is the
  same as --opt val; exit 2 for a usage error.
- gyrod: --rate abc and --rt-prio x are usage errors (2), as is a value
  its configuration key refuses; conflicting options are refused (2).
- --set: an error a cross-check finds in an override names the override,
  not a line of the file; blanks around key and value are ignored.
- gyrosim takes gyrod's names (--mode sync|timer, --sync-timeout S) and
  the old ones (lockstep/realtime, --sync-timeout-ms N, --start-timeout-s).

None of this needs CAN: gyrosim's accepted command lines are told from
refused ones by a later check that names the parsed values (a --duration
that gives no tick at the --rate given).

usage: python3 tests/unit/test_cli.py [BUILD_DIR]   (make unit runs it)
"""
import json
import os
import re
import shlex
import subprocess
import sys
import unittest

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
BUILD = os.path.join(ROOT, sys.argv[1] if len(sys.argv) > 1 else "build")
RUNNER = shlex.split(os.environ.get("GYR_TEST_RUNNER", ""))
INI = os.path.join(ROOT, "etc", "gyrod.ini")


def run(prog, *args):
    p = subprocess.run(RUNNER + [os.path.join(BUILD, prog)] + list(args), cwd=ROOT,
                       capture_output=True, timeout=120)
    return p.returncode, p.stdout.decode(errors="replace"), p.stderr.decode(errors="replace")


def makefile_version():
    with open(os.path.join(ROOT, "Makefile")) as f:
        m = re.search(r"^GYR_VERSION\s*:=\s*(\S+)\s*$", f.read(), re.M)
    assert m, "GYR_VERSION not in the Makefile"
    return m.group(1)


COMMANDS = ["gains", "simulate", "dbc", "log2csv", "evaluate"]


class Conventions(unittest.TestCase):
    def test_version_one_place(self):
        v = makefile_version()
        for prog, pre in (("gyrod", []), ("gyrosim", []), ("gyroctl", [])):
            for flag in ("-V", "--version"):
                rc, out, err = run(prog, *(pre + [flag]))
                self.assertEqual(rc, 0, (prog, flag, err))
                self.assertEqual(out.strip(), "%s %s" % (prog, v))
        for c in COMMANDS:
            rc, out, _ = run("gyroctl", c, "--version")
            self.assertEqual((rc, out.strip()), (0, "gyroctl %s %s" % (c, v)))

    def test_help_everywhere(self):
        for prog, pre in [("gyrod", []), ("gyrosim", []), ("gyroctl", [])] + \
                [("gyroctl", [c]) for c in COMMANDS]:
            for flag in ("-h", "--help"):
                rc, out, err = run(prog, *(pre + [flag]))
                self.assertEqual(rc, 0, (prog, pre, flag, err))
                self.assertTrue(out.startswith("usage: " + " ".join([prog] + pre)), out[:80])
                self.assertEqual(err, "")

    def test_subcommand_help_lists_its_options(self):
        # each command's own table: an option of one is not in another's help
        _, log2csv, _ = run("gyroctl", "log2csv", "--help")
        _, gains, _ = run("gyroctl", "gains", "--help")
        self.assertIn("--out FILE", log2csv)
        self.assertNotIn("--out", gains)
        self.assertIn("--observer-form", gains)
        # and every option the help lists is accepted (not "unrecognised")
        for opt in re.findall(r"^  (--[a-z0-9-]+)", gains, re.M):
            rc, _, err = run("gyroctl", "gains", opt + "=bogus")
            self.assertNotIn("unrecognised", err, opt)

    def test_usage_errors_exit_2(self):
        for prog, args in (("gyrod", ["--bogus"]), ("gyrosim", ["--bogus"]),
                           ("gyroctl", ["--bogus"]), ("gyroctl", ["gains", "--bogus"]),
                           ("gyroctl", []), ("gyroctl", ["log2csv"]), ("gyroctl", ["log2csv", "a", "b", "c"]),
                           ("gyroctl", ["log2csv", "LOG", "--all", "D", "CH"]),
                           ("gyrod", ["--fd=yes"]), ("gyrod", ["--rate"])):
            rc, out, err = run(prog, *args)
            self.assertEqual(rc, 2, (prog, args, err))
            self.assertIn("--help", err)


class Gyrod(unittest.TestCase):
    def check(self, *args):
        rc, out, err = run("gyrod", "--check-config", INI, *args)
        self.assertEqual(rc, 0, err)
        return json.loads(out)

    def test_bad_numbers_are_usage_errors(self):
        for args in (["--rate", "abc"], ["--rt-prio", "x"], ["--rt-prio", "100"],
                     ["--rate", "0"], ["--lcm-slots", "1000"], ["--cpu", "-3"],
                     ["--set", "loop.rate_hz=fast"], ["--set", "nodot=1"]):
            rc, _, err = run("gyrod", *args)
            self.assertEqual(rc, 2, (args, err))
            self.assertTrue(err.startswith("gyrod: --"), err)

    def test_equals_form(self):
        # the rate is taken either way, and it is what --check-config reports
        self.assertEqual(self.check("--rate=500")["loop"]["rate_hz"], 500)
        self.assertEqual(self.check("--rate", "500")["loop"]["rate_hz"], 500)
        self.assertEqual(self.check("--mode=sync")["loop"]["mode"], "sync")

    def test_conflicts(self):
        for args in (["--replay-out", "x.lcm"], ["--force"],
                     ["--replay", "x.lcm", "--duration", "1"],
                     ["--check-config", INI, "--replay", "x.lcm"],
                     ["--check-config", INI, "--config", INI]):
            rc, _, err = run("gyrod", *args)
            self.assertEqual(rc, 2, (args, err))
            self.assertRegex(err, r"needs|exclude")

    def test_set_error_names_the_override(self):
        # [can] id_sensor1 is 0x101 in the file: the override makes two ids equal
        rc, _, err = run("gyrod", "--check-config", INI, "--set", "can.id_sensor0=0x101")
        self.assertEqual(rc, 1)
        self.assertTrue(err.startswith("--set can.id_sensor0=0x101: "), err)
        self.assertIn("0x101", err)
        self.assertNotIn("gyrod.ini:", err)
        # the same conflict written in the file is the file's line
        rc, _, err = run("gyrod", "--check-config", INI, "--set", "can.id_sensor1=0x100")
        self.assertEqual(rc, 1)
        self.assertTrue(err.startswith("--set can.id_sensor1=0x100: "), err)

    def test_set_trims_blanks(self):
        spaced = self.check("--set", "channel.0.T = 0.04")
        tight = self.check("--set", "channel.0.T=0.04")
        self.assertEqual(spaced["channels"][0]["T"], 0.04)
        self.assertEqual(spaced, tight)
        self.assertNotEqual(spaced["channels"][1]["T"], 0.04)  # channel 0 only


class Gyrosim(unittest.TestCase):
    def no_tick(self, *args):
        """Parse args; the zero-tick duration then fails, naming the parsed rate."""
        rc, _, err = run("gyrosim", "--duration", "1e-6", *args)
        return rc, err

    def test_equals_form(self):
        rc, err = self.no_tick("--rate=500")
        self.assertEqual(rc, 2)
        self.assertIn("at --rate 500 gives no tick", err)

    def test_mode_names_paired_with_gyrod(self):
        for mode in ("sync", "timer", "lockstep", "realtime"):
            rc, err = self.no_tick("--mode", mode)
            self.assertIn("gives no tick", err, mode)
        # timer (= realtime) has no SYNC to time out: its timeouts are refused
        for mode in ("timer", "realtime"):
            for opt in (["--sync-timeout", "1"], ["--sync-timeout-ms", "100"],
                        ["--start-timeout", "5"], ["--start-timeout-s", "5"]):
                rc, err = self.no_tick("--mode", mode, *opt)
                self.assertEqual(rc, 2)
                self.assertIn("for --mode sync", err, (mode, opt))
        for opt in (["--sync-timeout", "0.5"], ["--sync-timeout-ms", "500"],
                    ["--start-timeout", "5"], ["--start-timeout-s", "5"]):
            rc, err = self.no_tick("--mode", "sync", *opt)
            self.assertIn("gives no tick", err, opt)

    def test_conflicts(self):
        for args in (["--lcm-decimate", "2"], ["--fd", "--fault", "drop:0:0:1"]):
            rc, err = self.no_tick(*args)
            self.assertEqual(rc, 2)
            self.assertRegex(err, r"needs|exclude")


class Gyroctl(unittest.TestCase):
    def test_equals_form(self):
        rc1, a, _ = run("gyroctl", "gains", "--rate=500", "--T=0.2")
        rc2, b, _ = run("gyroctl", "gains", "--rate", "500", "--T", "0.2")
        self.assertEqual((rc1, rc2), (0, 0))
        self.assertEqual(a, b)
        self.assertEqual(json.loads(a)["channels"][0]["rate_hz"], 500)

    def test_conflicts(self):
        for args in (["log2csv", "a.lcm", "CH", "--force"], ["evaluate", "--plot", "d"],
                     ["evaluate", "--force"], ["simulate", "--skip", "2", "--delay", "1"]):
            rc, _, err = run("gyroctl", *args)
            self.assertEqual(rc, 2, (args, err))


if __name__ == "__main__":
    unittest.main(argv=sys.argv[:1], verbosity=1)
