#!/usr/bin/env python3
"""How fragments sit in the packing, by generation, from a breakable run's frame.

    python3 tools/fragment_contacts.py TRAJECTORY FRAME [FRAME ...]
        [--margin 0.008] [--inset 0.008] [--crumble build/apps/crumble]

Each frame is exported by `crumble replay TRAJECTORY export --frame N`
(positions, radii, parents, generations). Two spheres touch when the
distance between their centres is less than the sum of their radii (the
geometric overlap; the trajectory holds no forces). For the particles of
the interior (more than --inset from the specimen's outermost grain
surface in radius and more than --margin from its lowest and highest,
which leaves out those against the membrane and the platens, whose
contacts the frame does not hold) it prints one CSV row per frame and
generation:

- particles: how many;
- contacts: the mean number of particles each touches, its sibling (the
  other half of its own split) left out;
- rattlers: the fraction touching at most one;
- with_sibling: the fraction still overlapping their sibling;
- sibling_overlap: the median of that overlap over the particle's radius
  (a split's halves are born overlapping by 4 - 2^(4/3) = 1.48 of it).

Generation 0 are the original grains.
"""
import argparse
import csv
import sys

import numpy as np

from frame_rows import frame_rows


def frame_particles(crumble, trajectory, frame):
    rows = frame_rows("fragment_contacts", crumble, trajectory, frame)
    if not rows or "generation" not in rows[0]:
        sys.exit(f"fragment_contacts: {trajectory} frame {frame} holds no lineage "
                 "(a breakable run's trajectory has it)")
    columns = {k: np.array([float(r[k]) for r in rows]) for k in ("x", "y", "z", "radius")}
    columns["generation"] = np.array([int(r["generation"]) for r in rows])
    # Original grains have no parent: -1, which no particle's id is.
    columns["parent"] = np.array([int(r["parent"]) if r["parent"] else -1 for r in rows])
    return columns


def touching(c, chunk=512):
    """Per particle: partners touched other than its sibling, whether it
    overlaps its sibling, and by how much over its own radius."""
    p = np.c_[c["x"], c["y"], c["z"]]
    r, parent = c["radius"], c["parent"]
    n = len(r)
    others = np.zeros(n, dtype=int)
    sibling = np.full(n, np.nan)
    for lo in range(0, n, chunk):
        hi = min(n, lo + chunk)
        gap = np.linalg.norm(p[lo:hi, None, :] - p[None, :, :], axis=2)
        overlap = r[lo:hi, None] + r[None, :] - gap
        overlap[np.arange(hi - lo), np.arange(lo, hi)] = -1.0  # not itself
        same = (parent[lo:hi, None] == parent[None, :]) & (parent[lo:hi, None] >= 0)
        others[lo:hi] = ((overlap > 0.0) & ~same).sum(axis=1)
        deepest = np.where(same, overlap, -np.inf).max(axis=1)
        sibling[lo:hi] = np.where(deepest > 0.0, deepest / r[lo:hi], np.nan)
    return others, sibling


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("trajectory")
    ap.add_argument("frames", nargs="+", help="frame numbers, or last")
    ap.add_argument("--margin", type=float, default=0.008,
                    help="m left out at either end of the height (default 0.008)")
    ap.add_argument("--inset", type=float, default=0.008,
                    help="m left out inside the outermost grain surface (default 0.008)")
    ap.add_argument("--crumble", default="build/apps/crumble")
    a = ap.parse_args()
    if a.margin < 0.0 or a.inset < 0.0:
        sys.exit("fragment_contacts: --margin and --inset must not be negative")
    frames = [(frame, frame_particles(a.crumble, a.trajectory, frame)) for frame in a.frames]
    w = csv.writer(sys.stdout, lineterminator="\n")
    w.writerow(["frame", "generation", "particles", "contacts", "rattlers", "with_sibling",
                "sibling_overlap"])
    for frame, c in frames:
        others, sibling = touching(c)
        x0, y0 = c["x"].mean(), c["y"].mean()
        radial = np.hypot(c["x"] - x0, c["y"] - y0)
        outer = (radial + c["radius"]).max()
        lo, hi = (c["z"] - c["radius"]).min(), (c["z"] + c["radius"]).max()
        inside = (radial < outer - a.inset) & (c["z"] > lo + a.margin) & (c["z"] < hi - a.margin)
        for g in range(c["generation"].max() + 1):
            m = inside & (c["generation"] == g)
            if not m.any():
                continue
            with_sibling = m & ~np.isnan(sibling)
            w.writerow([frame, g, int(m.sum()), f"{others[m].mean():.2f}",
                        f"{(others[m] <= 1).mean():.3f}",
                        f"{with_sibling.sum() / m.sum():.3f}" if g > 0 else "",
                        f"{np.median(sibling[with_sibling]):.3f}" if with_sibling.any() else ""])


if __name__ == "__main__":
    main()
