#!/usr/bin/env python3
"""Void ratio against vertical stress from a one-dimensional compression run.

Usage: compression_curve.py RUN_DIR [--radius R] [--platen NAME] [--from SIGMA]

Reads RUN_DIR/series.csv (the platen's force and height, wall_<NAME>_fz and
wall_<NAME>_z) and RUN_DIR/summary.json, writes RUN_DIR/compression.csv
(sigma_v, e, breakages) and prints the least-squares slope of log e against
log sigma_v over sigma_v >= SIGMA (the normal compression line; McDowell &
de Bono predict -1/(2b), b = 3/m).
"""
import argparse
import csv
import math
import os


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("run")
    ap.add_argument("--radius", type=float, default=0.0125, help="cylinder radius, m")
    ap.add_argument("--platen", default="platen")
    ap.add_argument("--solid-volume", type=float, default=300 * 4.0 / 3.0 * math.pi * 0.002**3,
                    help="total grain volume, m^3 (conserved by breakage)")
    ap.add_argument("--from", dest="sigma_from", type=float, default=2e6)
    a = ap.parse_args()

    area = math.pi * a.radius**2
    rows = list(csv.DictReader(open(os.path.join(a.run, "series.csv"))))
    out = []
    for r in rows:
        sigma = float(r[f"wall_{a.platen}_fz"]) / area  # the platen is pushed up
        h = float(r[f"wall_{a.platen}_z"])
        e = area * h / a.solid_volume - 1.0
        out.append((sigma, e, int(float(r.get("breakages", 0)))))
    with open(os.path.join(a.run, "compression.csv"), "w") as f:
        f.write("sigma_v,void_ratio,breakages\n")
        for s, e, b in out:
            f.write(f"{s:.6g},{e:.6g},{b}\n")

    pts = [(math.log10(s), math.log10(e)) for s, e, _ in out if s >= a.sigma_from and e > 0]
    if len(pts) < 3:
        print(f"fewer than 3 points above sigma_v = {a.sigma_from:g} Pa; no slope")
        return
    n = len(pts)
    mx = sum(p[0] for p in pts) / n
    my = sum(p[1] for p in pts) / n
    slope = sum((x - mx) * (y - my) for x, y in pts) / sum((x - mx) ** 2 for x, _ in pts)
    print(f"{n} points, sigma_v {10**pts[0][0]:.3g} to {10**pts[-1][0]:.3g} Pa, "
          f"e {10**pts[0][1]:.3f} to {10**pts[-1][1]:.3f}, breakages {out[-1][2]}")
    print(f"slope of log e against log sigma_v: {slope:.3f}")


if __name__ == "__main__":
    main()
