#!/usr/bin/env python3
"""The grading curve of a crushing run: the cumulative fraction of solid mass
finer than each diameter (log scale), at the first and the last frame of a
trajectory, as a sieve analysis would give it.

    python3 python/examples/fragment_sizes.py TRAJECTORY [-o PNG]

Mass is counted as solid volume (d^3): with density scaling on, a fragment's
density is inflated to keep the time step (docs/breakage.md), which is a
numerical device, not more sand. Prints d10, d50 and d90 of both frames."""

import argparse
import os
import sys

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))

import matplotlib  # noqa: E402

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import matplotlib.ticker  # noqa: E402
import numpy as np  # noqa: E402

import crumble  # noqa: E402


def grading(frame):
    """Diameters (m), ascending, and the fraction of the volume finer than or
    equal to each."""
    d = np.sort(2 * frame["radius"])
    passing = np.cumsum(d ** 3)
    return d, passing / passing[-1]


def size_at(d, passing, fraction):
    """The diameter that this fraction of the volume passes (d50: 0.5)."""
    return float(d[np.searchsorted(passing, fraction)])


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("trajectory", help="trajectory.crumble of a run")
    p.add_argument("-o", "--output", help="PNG to write (default: fragment-sizes.png beside "
                   "the trajectory)")
    a = p.parse_args()
    out = a.output or os.path.join(os.path.dirname(os.path.abspath(a.trajectory)),
                                   "fragment-sizes.png")
    try:
        t = crumble.Trajectory(a.trajectory)
    except (OSError, crumble.TrajectoryError) as e:
        sys.exit(f"fragment_sizes.py: {e}")
    if len(t) == 0:
        sys.exit(f"fragment_sizes.py: {a.trajectory}: the trajectory holds no frames")
    frames = [t[0]] if len(t) == 1 else [t[0], t[-1]]

    fig, ax = plt.subplots(figsize=(6.4, 4.4), dpi=120)
    for f, style in zip(frames, ("--", "-")):
        if len(f) == 0:
            continue
        d, passing = grading(f)
        sizes = {q: size_at(d, passing, q / 100) for q in (10, 50, 90)}
        print(f"frame {f.index}: t = {f.time:.6g} s, {len(f)} particles, " +
              ", ".join(f"d{q} = {v * 1e3:.4g} mm" for q, v in sizes.items()))
        # A step curve from 0 below the smallest size, as a sieve curve reads.
        ax.step(np.concatenate(([d[0]], d)) * 1e3, np.concatenate(([0.0], passing)) * 100,
                where="post", linestyle=style,
                label=f"frame {f.index}, t = {f.time:.3g} s ({len(f)} particles)")
    ax.set_xscale("log")
    # Plain millimetres at round sizes, not powers of ten over a factor of a few.
    lo = min(2e3 * f["radius"].min() for f in frames if len(f)) / 1.15
    hi = max(2e3 * f["radius"].max() for f in frames if len(f)) * 1.15
    ticks = [v * 10.0 ** e for e in range(-3, 4) for v in (1, 2, 3, 4, 5, 6, 8)]
    ticks = [v for v in ticks if lo <= v <= hi]
    ax.set_xlim(lo, hi)
    ax.set_xticks(ticks, [f"{v:g}" for v in ticks])
    ax.xaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
    ax.set_xlabel("diameter (mm)")
    ax.set_ylabel("mass finer (%)")
    ax.set_ylim(0, 100)
    ax.grid(True, which="both", alpha=0.3)
    ax.set_title(os.path.basename(os.path.dirname(os.path.abspath(a.trajectory))) or "grading")
    ax.legend(loc="upper left", fontsize="small")
    fig.tight_layout()
    partial = out + ".partial"
    try:
        fig.savefig(partial, format="png")
        os.replace(partial, out)  # never a half-written PNG under the asked name
    except OSError as e:
        if os.path.exists(partial):
            os.remove(partial)
        sys.exit(f"fragment_sizes.py: cannot write {out}: {e.strerror}")
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
