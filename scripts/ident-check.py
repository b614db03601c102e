#!/usr/bin/env python3
"""Identification judged against the plant, offline (no CAN).

For each seed: every motor's J, n, m, chi off the model (the paper's) by
exactly +-LEVEL with seeded random signs; `gyroctl evaluate --scenario paper
--log` records the closed loop (noise on, the seed's noise) as gyrod logs
it, `gyroctl identify` fits it, and each ratio's error against the true
plant is printed.  Then `gyroctl evaluate --scenario scale` with that plant
runs three designs: the matched model (model = plant), the nominal model,
and the fitted one (identify's --set lines), and prints the hunting-rate
damping (open / control peak per motor) and the compensation ratios (open /
algorithmic and control / algorithmic rate-error rms per axis) of the
nominal and fitted designs relative to the matched one.

  scripts/ident-check.py [--gyroctl B/gyroctl] [--seeds 1,2,3,4,5]
                         [--level 0.2] [--excite-A 0.01] [--hold-s 0.1]
                         [--duration 10] [--out out/ident]
Exit 0; prints one line per seed and channel, and the worst figures.
"""
import argparse
import json
import os
import random
import subprocess
import sys

NOMINAL = {"J": 0.03, "n": 0.2, "m": 12.0, "chi": 1.0}
M_PAPER = 0.12  # the paper scenario's load step, cN*cm at t = 0


def run(cmd):
    p = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    if p.returncode != 0:
        sys.exit("failed (%d): %s\n%s" % (p.returncode, " ".join(cmd), p.stderr))
    return p.stdout


def plant_args(plant):
    a = []
    for k in ("J", "n", "m", "chi"):
        a += ["--plant-" + k, ",".join("%.10g" % plant[j][k] for j in range(3))]
    return a


def model_sets(model):
    a = []
    for j in range(3):
        for k in ("J", "n", "m", "chi"):
            a += ["--set", "channel.%d.%s=%.10g" % (j, k, model[j][k])]
    return a


def scale_figures(gyroctl, seed, plant, sets):
    out = run([gyroctl, "evaluate", "--scenario", "scale", "--draws", "0", "--json",
               "--seed", str(seed)] + plant_args(plant) + sets)
    sc = json.loads(out)["scenarios"][0]
    damp = [a["gammadot_peak_motor"]["open"] / a["gammadot_peak_motor"]["control"]
            for a in sc["axes"]]
    comp = [a["ratio_rms"]["open_algorithmic"] for a in sc["axes"]]
    ctl = [a["ratio_rms"]["control_algorithmic"] for a in sc["axes"]]
    return damp, comp + ctl


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--gyroctl", default=os.path.join(os.environ.get("BUILD", "build"), "gyroctl"))
    ap.add_argument("--seeds", default="1,2,3,4,5")
    ap.add_argument("--level", type=float, default=0.2)
    ap.add_argument("--excite-A", type=float, default=0.01)
    ap.add_argument("--hold-s", type=float, default=0.1)
    ap.add_argument("--duration", type=float, default=10.0)
    ap.add_argument("--out", default="out/ident")
    ap.add_argument("--no-design", action="store_true", help="identification only")
    o = ap.parse_args()
    os.makedirs(o.out, exist_ok=True)
    worst = {"n_J": 0.0, "m_J": 0.0, "chi_J": 0.0, "M_J": 0.0}
    worst_design = {"nominal": 0.0, "fitted": 0.0}
    print("excite_A %g A, hold %g s, %g s logs, plants off by +-%g %%" %
          (o.excite_A, o.hold_s, o.duration, 100 * o.level))
    for seed in [int(s) for s in o.seeds.split(",")]:
        rng = random.Random(seed)
        plant = [{k: v * (1 + o.level * rng.choice((-1, 1))) for k, v in NOMINAL.items()}
                 for _ in range(3)]
        log = os.path.join(o.out, "seed%d.log" % seed)
        run([o.gyroctl, "evaluate", "--scenario", "paper", "--duration", str(o.duration),
             "--draws", "0", "--seed", str(seed), "--log", log, "--force",
             "--set", "loop.excite_A=%g" % o.excite_A,
             "--set", "loop.excite_hold_s=%g" % o.hold_s] + plant_args(plant))
        fit = json.loads(run([o.gyroctl, "identify", log, "--json"]))
        fitted = []
        for c in fit["channels"]:
            j = c["channel"]
            p = plant[j]
            true = {"n_J": p["n"] / p["J"], "m_J": p["m"] / p["J"],
                    "chi_J": p["chi"] / p["J"], "M_J": M_PAPER / p["J"]}
            err = {k: c[k]["value"] / v - 1 for k, v in true.items()}
            for k, e in err.items():
                worst[k] = max(worst[k], abs(e))
            print("seed %d ch %d: " % (seed, j) +
                  "  ".join("%s %+.3f %% (+-%.2f %%)" % (k, 100 * e, 100 * c[k]["ci95"] / true[k])
                            for k, e in err.items()) +
                  ("  WEAK" if c["weak_excitation"] else ""))
            fitted.append(c["model"])
        if o.no_design:
            continue
        d_m, c_m = scale_figures(o.gyroctl, seed, plant, model_sets(plant))
        d_n, c_n = scale_figures(o.gyroctl, seed, plant, [])
        d_f, c_f = scale_figures(o.gyroctl, seed, plant, model_sets(fitted))
        for name, d, c in (("nominal", d_n, c_n), ("fitted", d_f, c_f)):
            rel = [x / y - 1 for x, y in zip(d + c, d_m + c_m)]
            worst_design[name] = max(worst_design[name], max(abs(r) for r in rel))
            print("  scale, %-7s model vs matched: damping %s  comp ratio open/alg %s  "
                  "control/alg %s" %
                  (name, " ".join("%+.2f%%" % (100 * r) for r in rel[:3]),
                   " ".join("%+.2f%%" % (100 * r) for r in rel[3:6]),
                   " ".join("%+.2f%%" % (100 * r) for r in rel[6:])))
        print("  matched: damping %s  comp ratio open/alg %s  control/alg %s" %
              (" ".join("%.3f" % x for x in d_m), " ".join("%.2f" % x for x in c_m[:3]),
               " ".join("%.3f" % x for x in c_m[3:])))
    print("worst |error|: " + "  ".join("%s %.3f %%" % (k, 100 * v) for k, v in worst.items()))
    if not o.no_design:
        print("worst |design - matched|: nominal %.2f %%, fitted %.2f %%" %
              (100 * worst_design["nominal"], 100 * worst_design["fitted"]))


if __name__ == "__main__":
    main()
