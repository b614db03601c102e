#!/usr/bin/env python3
"""Independent check of can/gyrod.dbc and of the C codec, using cantools.

1. The DBC, as parsed by cantools, has the layout of docs/can-protocol.md
   (the expected layout below is written from the specification, not from
   the C table).
2. Every frame in build/tests/can_vectors.txt (written by build/tests/test_can)
   decodes with cantools to the physical values the C test encoded, within
   half an LSB, and cantools encodes those values to the same bytes.

Run from anywhere after build/tests/test_can:
    python3 tests/unit/test_can_dbc.py        (or: python3 -m pytest tests/unit/test_can_dbc.py)
Needs: pip install cantools.  Override paths with GYR_CAN_DBC / GYR_CAN_VECTORS.
"""
import os
import unittest

try:
    import cantools
except ImportError:  # pragma: no cover
    cantools = None

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
DBC = os.environ.get("GYR_CAN_DBC", os.path.join(ROOT, "can", "gyrod.dbc"))
VECTORS = os.environ.get("GYR_CAN_VECTORS",
                         os.path.join(ROOT, "build", "tests", "can_vectors.txt"))

# (name, start, length, signed, scale, unit)
def _sensor(sfx="", base=0):
    return [("tr_current" + sfx, base + 0, 32, True, 1e-9, "A"),
            ("gamma" + sfx, base + 32, 24, True, 1e-7, "rad"),
            ("counter" + sfx, base + 56, 8, False, 1, None)]


def _command(sfx="", base=0):
    return [("stator_current" + sfx, base + 0, 24, True, 1e-6, "A"),
            ("correction_current" + sfx, base + 24, 24, True, 1e-9, "A"),
            ("flags" + sfx, base + 48, 8, False, 1, None),
            ("counter" + sfx, base + 56, 8, False, 1, None)]


def _packed(prefix, width, scale, unit):
    """The three channels' signal at width bits each from bit 0."""
    return [(prefix + "_%d" % j, width * j, width, True, scale, unit) for j in range(3)]


def _vec3(prefix, scale, unit):
    return [(prefix + "xi", 0, 20, True, scale, unit),
            (prefix + "eta", 20, 20, True, scale, unit),
            (prefix + "zeta", 40, 20, True, scale, unit),
            ("counter", 60, 4, False, 1, None)]


# name: (id, length, fd, sender, receiver, signals)
SPEC = {
    "SYNC": (0x080, 1, False, "SENSORBLOCK", "GYROD",
             [("sync_counter", 0, 8, False, 1, None)]),
    "SENSOR_FD": (0x108, 24, True, "SENSORBLOCK", "GYROD",
                  _sensor("_0", 0) + _sensor("_1", 64) + _sensor("_2", 128)),
    "COMMAND_FD": (0x118, 24, True, "GYROD", "SENSORBLOCK",
                   _command("_0", 0) + _command("_1", 64) + _command("_2", 128)),
    # protocol 2: the three stator currents in one classic frame (17 bits,
    # 4e-5 A), their 3-bit flags at 51, 54, 57, one 4-bit counter at 60
    "COMMAND": (0x110, 8, False, "GYROD", "SENSORBLOCK",
                _packed("stator_current", 17, 4e-5, "A") +
                [("flags_%d" % j, 51 + 3 * j, 3, False, 1, None) for j in range(3)] +
                [("counter", 60, 4, False, 1, None)]),
    # the three correction currents (20 bits, 1e-8 A), counter at 60
    "CORRECTION": (0x111, 8, False, "GYROD", "SENSORBLOCK",
                   _packed("correction_current", 20, 1e-8, "A") +
                   [("counter", 60, 4, False, 1, None)]),
    "RATE": (0x120, 8, False, "GYROD", "VEHICLE", _vec3("w_", 2.5e-6, "rad/s")),
    "ACCEL": (0x121, 8, False, "GYROD", "VEHICLE", _vec3("dw_", 1e-3, "rad/s^2")),
    "STATUS": (0x122, 8, False, "GYROD", "VEHICLE",
               [("state", 0, 8, False, 1, None),
                ("ch0_flags", 8, 8, False, 1, None),
                ("ch1_flags", 16, 8, False, 1, None),
                ("ch2_flags", 24, 8, False, 1, None),
                ("overruns", 32, 16, False, 1, None),
                ("rx_errors", 48, 8, False, 1, None),
                ("counter", 56, 8, False, 1, None)]),
}
for _j in range(3):
    SPEC["SENSOR_%d" % _j] = (0x100 + _j, 8, False, "SENSORBLOCK", "GYROD", _sensor())


def _raw_range(length, signed):
    if signed:
        return -(1 << (length - 1)), (1 << (length - 1)) - 1
    return 0, (1 << length) - 1


@unittest.skipIf(cantools is None, "cantools not installed (pip install cantools)")
class TestGyrodDbc(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        cls.db = cantools.database.load_file(DBC, strict=True)

    def test_nodes(self):
        self.assertEqual(sorted(n.name for n in self.db.nodes),
                         ["GYROD", "SENSORBLOCK", "VEHICLE"])

    def test_layout(self):
        self.assertEqual(sorted(m.name for m in self.db.messages), sorted(SPEC))
        for name, (fid, length, fd, sender, receiver, sigs) in SPEC.items():
            m = self.db.get_message_by_name(name)
            with self.subTest(message=name):
                self.assertEqual(m.frame_id, fid)
                self.assertFalse(m.is_extended_frame)
                self.assertEqual(m.length, length)
                self.assertEqual(m.is_fd, fd)
                self.assertEqual(m.senders, [sender])
                self.assertEqual([s.name for s in m.signals], [s[0] for s in sigs])
                for (sname, start, slen, signed, scale, unit) in sigs:
                    s = m.get_signal_by_name(sname)
                    self.assertEqual(s.byte_order, "little_endian", sname)
                    self.assertEqual((s.start, s.length, s.is_signed), (start, slen, signed), sname)
                    self.assertAlmostEqual(s.scale, scale, delta=scale * 1e-12)
                    self.assertEqual(s.offset, 0)
                    self.assertEqual(s.unit, unit, sname)
                    self.assertEqual(s.receivers, [receiver], sname)
                    lo, hi = _raw_range(slen, signed)
                    if sname == "state":
                        hi = 3
                    self.assertAlmostEqual(s.minimum, lo * scale, delta=scale * 1e-6)
                    self.assertAlmostEqual(s.maximum, hi * scale, delta=scale * 1e-6)

    def test_protocol_version(self):
        self.assertEqual(self.db.version, "gyrod-can-2")
        self.assertEqual(self.db.dbc.attributes["ProtocolVersion"].value, 2)

    def test_state_choices(self):
        s = self.db.get_message_by_name("STATUS").get_signal_by_name("state")
        self.assertEqual({k: str(v) for k, v in s.choices.items()},
                         {0: "init", 1: "run", 2: "degraded", 3: "fault"})

    def test_vectors(self):
        self.assertTrue(os.path.exists(VECTORS),
                        "%s missing: run build/tests/test_can from the repo root first" % VECTORS)
        n = 0
        with open(VECTORS) as fp:
            for line in fp:
                line = line.strip()
                if not line or line.startswith("#"):
                    continue
                name, fid, length, fd, data, *pairs = line.split()
                data = bytes.fromhex(data)
                expected = {k: float(v) for k, v in (p.split("=", 1) for p in pairs)}
                m = self.db.get_message_by_frame_id(int(fid, 16))
                with self.subTest(vector=line):
                    self.assertEqual(m.name, name)
                    self.assertEqual(m.length, int(length))
                    self.assertEqual(len(data), int(length))
                    self.assertEqual(m.is_fd, fd == "1")
                    self.assertEqual(sorted(expected), sorted(s.name for s in m.signals))
                    got = m.decode(data, decode_choices=False, scaling=True)
                    for s in m.signals:
                        self.assertLessEqual(abs(got[s.name] - expected[s.name]),
                                             0.5 * s.scale * (1 + 1e-9),
                                             "%s: cantools %r, C %r" % (s.name, got[s.name],
                                                                       expected[s.name]))
                    # and the other direction: cantools encodes to the C bytes
                    enc = m.encode(expected, scaling=True, strict=True)
                    self.assertEqual(enc.hex().upper(), data.hex().upper())
                n += 1
        self.assertGreater(n, 10)


if __name__ == "__main__":
    unittest.main(verbosity=2)
