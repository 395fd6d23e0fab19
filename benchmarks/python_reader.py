#!/usr/bin/env python3
"""Frames per second of the Python reader (python/crumble), with each zstd
backend, against `crumble replay FILE export --frames 0:last --format csv`
of the same frames, and against reading that CSV into numpy:

    python3 benchmarks/python_reader.py CRUMBLE TRAJECTORY [RUNS]

Medians of RUNS (default 5) runs, alternated, of the wall time and of the
CPU time (user + system, the child's for crumble), which a machine shared
with other jobs inflates less. docs/python.md gives the trajectory it was
measured on."""

import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "python"))

import numpy as np  # noqa: E402

import crumble  # noqa: E402
from crumble import _zstd  # noqa: E402

crumble_bin, path = sys.argv[1], sys.argv[2]
runs = int(sys.argv[3]) if len(sys.argv) > 3 else 5
t = crumble.Trajectory(path)
frames, particles = len(t), int(t.particle_counts.max())
backends = {"zstandard": _zstd.decompress if _zstd.backend == "zstandard" else None,
            "libzstd": _zstd._libzstd_decompress()}


def timed(fn):
    """(wall, CPU) seconds of fn(), the CPU time of this process and its children."""
    def cpu():
        me, kids = (resource.getrusage(w) for w in (resource.RUSAGE_SELF,
                                                    resource.RUSAGE_CHILDREN))
        return me.ru_utime + me.ru_stime + kids.ru_utime + kids.ru_stime
    wall, used = time.perf_counter(), cpu()
    fn()
    return time.perf_counter() - wall, cpu() - used


def python_read(decompress):
    _zstd.decompress = decompress
    for f in crumble.Trajectory(path):
        f["x"]


csv = os.path.join(tempfile.mkdtemp(), "frames.csv")


def cpp_export():
    subprocess.run([crumble_bin, "replay", path, "export", "--frames", "0:last", "--format",
                    "csv", "-o", csv], check=True)


def csv_to_numpy():
    with open(csv) as f:
        columns = f.readline().strip().split(",")
    # parent is empty for an original grain, which loadtxt cannot take
    np.loadtxt(csv, delimiter=",", skiprows=1,
               usecols=[k for k, c in enumerate(columns) if c != "parent"])


seconds = {name: [] for name in ["python " + b for b, d in backends.items() if d] +
           ["crumble replay export (CSV)", "np.loadtxt of that CSV"]}
for _ in range(runs):
    for b, d in backends.items():
        if d:
            seconds["python " + b].append(timed(lambda: python_read(d)))
    seconds["crumble replay export (CSV)"].append(timed(cpp_export))
    seconds["np.loadtxt of that CSV"].append(timed(csv_to_numpy))
os.remove(csv)
print(f"{path}: {frames} frames of {particles} particles, {len(t.header['particle_columns'])} "
      f"columns; medians of {runs} runs")
print(f"  {'':30s} {'wall s':>8s} {'frames/s':>9s} {'CPU s':>8s} {'frames/s':>9s}")
for name, s in seconds.items():
    wall, used = (statistics.median(x) for x in zip(*s))
    print(f"  {name:30s} {wall:8.3f} {frames / wall:9.1f} {used:8.3f} {frames / used:9.1f}")
