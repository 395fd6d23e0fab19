#!/usr/bin/env python3
"""Void ratio against vertical stress from an [oedometer] run.

Usage: compression_curve.py RUN_DIR [--from SIGMA]

Reads RUN_DIR/series.csv (one row per stress stage: vertical_stress,
void_ratio, breakages), writes RUN_DIR/compression.csv (sigma_v, e,
breakages), prints the slope of log e against log sigma_v over each
interval between stages, and the least-squares slope over sigma_v >= SIGMA
(the normal compression line; McDowell & de Bono predict -1/(2b), b = 3/m).
"""
import argparse
import csv
import math
import os


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("run")
    ap.add_argument("--from", dest="sigma_from", type=float, default=2e6)
    a = ap.parse_args()

    with open(os.path.join(a.run, "series.csv")) as f:
        rows = list(csv.DictReader(f))
    if not rows or "vertical_stress" not in rows[0]:
        raise SystemExit(f"{a.run}/series.csv: not an [oedometer] series (no vertical_stress)")
    out = [(float(r["vertical_stress"]), float(r["void_ratio"]), int(float(r.get("breakages", 0))))
           for r in rows]
    with open(os.path.join(a.run, "compression.csv"), "w") as f:
        f.write("sigma_v,void_ratio,breakages\n")
        for s, e, b in out:
            f.write(f"{s:.6g},{e:.6g},{b}\n")

    for (s0, e0, _), (s1, e1, _) in zip(out, out[1:]):
        slope = math.log10(e1 / e0) / math.log10(s1 / s0)
        print(f"{s0 / 1e6:g} to {s1 / 1e6:g} MPa: e {e0:.3f} to {e1:.3f}, slope {slope:.3f}")
    pts = [(math.log10(s), math.log10(e)) for s, e, _ in out if s >= 0.99 * a.sigma_from and e > 0]
    if len(pts) < 3:
        print(f"fewer than 3 stages at sigma_v >= {a.sigma_from:g} Pa; no fitted slope")
        return
    n = len(pts)
    mx = sum(p[0] for p in pts) / n
    my = sum(p[1] for p in pts) / n
    slope = sum((x - mx) * (y - my) for x, y in pts) / sum((x - mx) ** 2 for x, _ in pts)
    print(f"least squares over {n} stages from {a.sigma_from / 1e6:g} MPa: slope {slope:.3f}")


if __name__ == "__main__":
    main()
