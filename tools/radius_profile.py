#!/usr/bin/env python3
"""The specimen's radius along its height, from a triaxial run's frames.

    python3 tools/radius_profile.py TRAJECTORY FRAME [FRAME ...] [--slices 10]
        [--sectors 16] [--crumble build/apps/crumble]

Each frame is exported by `crumble replay TRAJECTORY export --frame N`. The
grains between the lowest and highest grain surfaces are cut into equal
height slices and each slice into angular sectors about the specimen's
axis (the mean x, y of the frame); a sector's outer radius is its
outermost grain surface, max(sqrt(x^2 + y^2) + r), and a slice's radius
the mean over its sectors. Prints one CSV row per frame and slice: frame,
slice, the slice's mid height over the specimen's height, its radius (m),
that radius over the frame's mean, and how far the slice's grains' centroid
lies off the axis (m): a cone shows in the radius, a shear band's sliding
in the shift.
"""
import argparse
import csv
import sys

import numpy as np

from frame_rows import frame_rows


def frame_particles(crumble, trajectory, frame):
    rows = frame_rows("radius_profile", crumble, trajectory, frame)
    return {k: np.array([float(r[k]) for r in rows]) for k in ("x", "y", "z", "radius")}


def profile(p, slices, sectors):
    x, y, z, r = p["x"], p["y"], p["z"], p["radius"]
    x, y = x - x.mean(), y - y.mean()
    rho = np.hypot(x, y) + r
    angle = np.arctan2(y, x)
    bottom, top = (z - r).min(), (z + r).max()
    cut = np.clip(((z - bottom) / (top - bottom) * slices).astype(int), 0, slices - 1)
    sector = np.clip(((angle + np.pi) / (2 * np.pi) * sectors).astype(int), 0, sectors - 1)
    radius = np.full(slices, np.nan)
    shift = np.full(slices, np.nan)
    for s in range(slices):
        if np.any(cut == s):
            shift[s] = np.hypot(x[cut == s].mean(), y[cut == s].mean())
        outer = [rho[(cut == s) & (sector == k)].max() for k in range(sectors)
                 if np.any((cut == s) & (sector == k))]
        if outer:
            radius[s] = np.mean(outer)
    return (np.arange(slices) + 0.5) / slices, radius, shift


def main():
    a = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    a.add_argument("trajectory")
    a.add_argument("frames", nargs="+")
    a.add_argument("--slices", type=int, default=10)
    a.add_argument("--sectors", type=int, default=16)
    a.add_argument("--crumble", default="build/apps/crumble")
    o = a.parse_args()
    if o.slices < 1 or o.sectors < 1:
        sys.exit("radius_profile: --slices and --sectors must be at least 1")
    rows = []  # all frames first: a failure prints no half table
    for f in o.frames:
        height, radius, shift = profile(frame_particles(o.crumble, o.trajectory, f), o.slices,
                                        o.sectors)
        mean = np.nanmean(radius)
        rows += [[f, s, f"{height[s]:.3f}", f"{radius[s]:.6g}", f"{radius[s] / mean:.4f}",
                  f"{shift[s]:.3g}"] for s in range(o.slices)]
    w = csv.writer(sys.stdout, lineterminator="\n")
    w.writerow(["frame", "slice", "height_fraction", "radius", "radius_over_mean", "axis_shift"])
    w.writerows(rows)

if __name__ == "__main__":
    main()
