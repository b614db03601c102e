#!/usr/bin/env python3
"""A babbling CAN node for tests/vcan/guest_babble.sh: random frames (random
11-bit id, length 0..8 and payload) every GAP_MS on IFACE for at most
DURATION_S (the caller stops it with SIGTERM when its window ends), from a
seeded generator (a run repeats), skipping the ids given with --skip (the
sensor block's command ids: a node writing the motors' commands is outside
what gyrod can defend).  Prints, when it stops, how many frames it sent and
at what rate.

usage: babble.py IFACE GAP_MS DURATION_S [--seed N] [--skip ID ...]"""
import argparse
import random
import signal
import socket
import struct
import sys
import time


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("iface")
    ap.add_argument("gap_ms", type=float)
    ap.add_argument("duration_s", type=float)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--skip", type=lambda v: int(v, 0), nargs="*", default=[])
    a = ap.parse_args()
    rng = random.Random(a.seed)
    skip = set(a.skip)
    s = socket.socket(socket.PF_CAN, socket.SOCK_RAW, socket.CAN_RAW)
    s.bind((a.iface,))
    gap = a.gap_ms * 1e-3
    stop = []
    signal.signal(signal.SIGTERM, lambda *_: stop.append(1))
    t0 = time.monotonic()
    nxt, sent, dropped = t0, 0, 0
    while not stop:
        now = time.monotonic()
        if now - t0 >= a.duration_s:
            break
        if now < nxt:
            time.sleep(nxt - now)  # a SIGTERM ends the sleep, then the loop
        nxt += gap
        cid = rng.randrange(0x800)
        while cid in skip:
            cid = rng.randrange(0x800)
        n = rng.randrange(9)
        data = bytes(rng.randrange(256) for _ in range(n))
        try:
            s.send(struct.pack("=IB3x8s", cid, n, data.ljust(8, b"\0")))
            sent += 1
        except OSError:
            dropped += 1  # the TX queue was full: counted, not retried
    dt = time.monotonic() - t0
    print("babble: %d frames in %.2f s (%.0f/s), %d refused by the queue" %
          (sent, dt, sent / dt if dt > 0 else 0.0, dropped))
    return 0


if __name__ == "__main__":
    sys.exit(main())
