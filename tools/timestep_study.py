#!/usr/bin/env python3
"""Does a way out of the shrinking time step change the triaxial answer by
less than the scatter between realisations? (docs/stability.md)

Usage: timestep_study.py DIR BASE VARIANT [VARIANT...]

DIR holds triaxial runs named NAME-sSEED (series.csv, summary.json), one per
variant and seed, the seed being the realisation (packing and strengths).
For each variant it prints, at windows of axial strain, the mean over seeds
of the variant's difference from BASE on the same seed, beside the standard
deviation of BASE between seeds: q (MPa, window mean), volumetric strain (%)
and breakages (at the window's end). Then the steps and the final time step.
"""
import csv
import json
import math
import os
import sys

# A window past the strain the runs reached is cut there or left out.
WINDOWS = [(0.04, 0.06), (0.09, 0.11), (0.14, 0.16), (0.18, 0.20)]


def read_run(path):
    with open(os.path.join(path, "series.csv")) as f:
        # An empty cell is an undefined value (the dilatancy of the first rows).
        rows = [{k: float(v) if v else math.nan for k, v in r.items()} for r in csv.DictReader(f)]
    with open(os.path.join(path, "summary.json")) as f:
        summary = json.load(f)
    return rows, summary


def window_values(rows, lo, hi):
    inside = [r for r in rows if lo <= r["axial_strain"] <= hi + 1e-9]
    q = sum(r["deviatoric_stress"] for r in inside) / len(inside) / 1e6
    ev = sum(r["volumetric_strain"] for r in inside) / len(inside) * 100
    return q, ev, inside[-1]["breakages"]


def mean(v):
    return sum(v) / len(v)


def std(v):
    m = mean(v)
    return math.sqrt(sum((x - m) ** 2 for x in v) / (len(v) - 1)) if len(v) > 1 else float("nan")


def main():
    d, base, variants = sys.argv[1], sys.argv[2], sys.argv[3:]
    runs = {}
    for name in os.listdir(d):
        full = os.path.join(d, name)
        if "-s" in name and os.path.exists(os.path.join(full, "summary.json")):
            variant, seed = name.rsplit("-s", 1)
            runs.setdefault(variant, {})[int(seed)] = read_run(full)
    seeds = sorted(runs[base])
    print(f"realisations (seeds): {seeds}")
    print("\n| εa window | quantity | " + base + " mean | scatter between seeds (sd) | "
          + " | ".join(f"{v} − {base} (mean over seeds, paired)" for v in variants) + " |")
    print("|---|---|---|---|" + "---|" * len(variants))
    reached = min(runs[base][s][0][-1]["axial_strain"] for s in seeds)
    for lo, hi in [(lo, min(hi, reached)) for lo, hi in WINDOWS if lo < reached]:
        b = [window_values(runs[base][s][0], lo, hi) for s in seeds]
        for k, label in enumerate(["q (MPa)", "εv (%)", "breakages"]):
            cells = []
            for v in variants:
                paired = [window_values(runs[v][s][0], lo, hi)[k] - b[i][k]
                          for i, s in enumerate(seeds) if s in runs[v]]
                cells.append(f"{mean(paired):+.3g} (range {min(paired):+.3g} to {max(paired):+.3g})")
            print(f"| {lo*100:.0f}–{hi*100:.0f} % | {label} | {mean([x[k] for x in b]):.3g} | "
                  f"{std([x[k] for x in b]):.3g} | " + " | ".join(cells) + " |")
    print("\n| variant | steps (mean) | dt_final (mean, s) | size ratio final (max) | "
          "mass added (mean) | wall s (mean) |")
    print("|---|---|---|---|---|---|")
    for v in [base] + variants:
        s = [runs[v][k][1] for k in sorted(runs[v])]
        print(f"| {v} | {mean([x['steps'] for x in s]):.4g} | "
              f"{mean([x['dt_final'] for x in s]):.3g} | "
              f"{max(x['size_ratio_final'] for x in s):.3g} | "
              f"{mean([x['density_scaling']['mass_added_fraction'] for x in s]):.3g} | "
              f"{mean([x['wall_seconds'] for x in s]):.3g} |")


if __name__ == "__main__":
    main()
