#!/usr/bin/env python3
"""scripts/candump-busload.py on a made-up candump -L log whose load is known.

4 s of traffic: id 0x100 (8 bytes) 1000 frames/s, id 0x080 (1 byte) 1000/s,
id 0x108 (24 bytes, CAN FD with BRS) 100/s.  By hand from the CAN frame
format: an 8-byte classic frame is 34 + 64 = 98 stuffed bits + 24 stuff bits
+ 13 = 135 bits, a 1-byte one 42 + 10 + 13 = 65; the FD frame 34 bits at
the nominal rate and 5 + 192 + 49 + 4 + 21 + 7 = 278 at the data rate.
At 1 / 2 Mbit/s: 1000 x 135 us + 1000 x 65 us + 100 x (34 + 139) us
= 0.135 + 0.065 + 0.0173 = 0.2173 of the bus.
"""
import importlib.util
import json
import os
import subprocess
import sys
import tempfile
import unittest

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
SCRIPT = os.path.join(ROOT, "scripts", "candump-busload.py")


def load_module():
    spec = importlib.util.spec_from_file_location("candump_busload", SCRIPT)
    m = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(m)
    return m


class TestCandumpBusload(unittest.TestCase):
    def test_frame_bits(self):
        m = load_module()
        self.assertEqual(m.classic_bits(8), 135)
        self.assertEqual(m.classic_bits(1), 65)
        self.assertEqual(m.classic_bits(0), 47 + 8)   # 34 stuffed, 8 stuff bits, 13
        self.assertEqual(m.fd_bits(24), (34, 278))
        self.assertEqual(m.fd_bits(8), (34, 5 + 64 + 17 + 4 + 17 + 6))

    def test_known_log(self):
        with tempfile.TemporaryDirectory() as d:
            log = os.path.join(d, "candump.log")
            with open(log, "w") as f:
                for k in range(4000):  # 1 ms apart, 4 s
                    t = 1000.0 + k * 1e-3
                    f.write("(%.6f) vcan0 100#0102030405060708\n" % t)
                    f.write("(%.6f) vcan0 080#2A\n" % (t + 1e-4))
                    if k % 10 == 0:
                        f.write("(%.6f) vcan0 108##1%s\n" % (t + 2e-4, "00" * 24))
            out = os.path.join(d, "out.json")
            subprocess.run([sys.executable, SCRIPT, log, "--skip", "1", "--json", out],
                           check=True, stdout=subprocess.DEVNULL)
            r = json.load(open(out))
            self.assertAlmostEqual(r["load"], 0.135 + 0.065 + 100 * (34e-6 + 139e-6), delta=2e-3)
            by_id = {e["id"]: e for e in r["ids"]}
            self.assertAlmostEqual(by_id["0x100"]["frames_per_s"], 1000.0, delta=2.0)
            self.assertEqual(by_id["0x108"]["bits"], 34 + 278)
            self.assertTrue(by_id["0x108"]["fd"])

    def test_budget_ratio_only_at_the_configured_rate(self):
        """A run at half the configured rate: the ratio is INVALID, the per-cycle
        comparison stays (2 x 135 us per cycle against a budget of 270 us)."""
        budget = {"loop": {"rate_hz": 1000.0},
                  "can": {"fd": False, "ids": {"command": 0x110, "command_fd": 0x118},
                          "bus": {"load": 0.27}}}
        for period, want in ((1e-3, 1.0), (2e-3, "INVALID")):
            with tempfile.TemporaryDirectory() as d:
                log, bj, out = (os.path.join(d, n) for n in ("c.log", "b.json", "o.json"))
                json.dump(budget, open(bj, "w"))
                with open(log, "w") as f:
                    for k in range(int(4.0 / period)):
                        t = 1000.0 + k * period
                        f.write("(%.6f) vcan0 100#0102030405060708\n" % t)
                        f.write("(%.6f) vcan0 110#0102030405060708\n" % (t + 1e-4))
                subprocess.run([sys.executable, SCRIPT, log, "--budget", bj, "--json", out],
                               check=True, stdout=subprocess.DEVNULL)
                r = json.load(open(out))
                if want == "INVALID":
                    self.assertEqual(r["ratio"], "INVALID")
                else:
                    self.assertAlmostEqual(r["ratio"], want, delta=0.01)
                self.assertAlmostEqual(r["us_per_cycle"], 270.0, delta=1.0)


if __name__ == "__main__":
    unittest.main(verbosity=1)
