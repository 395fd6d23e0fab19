"""The text outputs: series.csv, summary.json, and a sweep directory
(sweep.json, summary.csv, bands/<group>.csv, runs/<name>/)."""

import csv
import json
import os

import numpy as np


def read_csv(path):
    """A CSV file with a header row as {column: numpy array}, in the file's
    column order. A column whose every non-empty cell is a number is float64,
    its empty cells NaN; any other column is an array of str."""
    path = os.fspath(path)
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    if not rows:
        raise ValueError(f"{path}: empty file (no header row)")
    header, body = rows[0], rows[1:]
    for line, row in enumerate(body, start=2):
        if len(row) != len(header):
            raise ValueError(f"{path}:{line}: {len(row)} cells, the header has {len(header)}")
    if len(set(header)) != len(header):
        raise ValueError(f"{path}:1: a column name appears twice")
    columns = {}
    for k, name in enumerate(header):
        cells = [row[k] for row in body]
        try:
            columns[name] = np.array([float(c) if c else np.nan for c in cells], np.float64)
        except ValueError:
            columns[name] = np.array(cells, dtype=str)
    return columns


def read_series(path):
    """series.csv as {column: float64 array}; empty cells (a value undefined
    at that row) are NaN."""
    return read_csv(path)


def read_summary(path):
    """summary.json as a dict."""
    path = os.fspath(path)
    with open(path) as f:
        try:
            return json.load(f)
        except ValueError as e:
            raise ValueError(f"{path}: not JSON: {e}") from None


class Sweep:
    """A sweep directory: `definition` is sweep.json parsed; `summary` the
    columns of summary.csv ({} before `crumble sweep collect`); `bands`
    {group: columns of bands/<group>.csv}; `runs` {realisation name: its
    run directory}."""

    def __init__(self, path):
        self.path = os.fspath(path)
        self.definition = read_summary(os.path.join(self.path, "sweep.json"))
        if not isinstance(self.definition, dict) or \
                not isinstance(self.definition.get("realisations"), list):
            raise ValueError(f"{os.path.join(self.path, 'sweep.json')}: no list of realisations")
        table = os.path.join(self.path, "summary.csv")
        self.summary = read_csv(table) if os.path.exists(table) else {}
        bands = os.path.join(self.path, "bands")
        self.bands = {}
        if os.path.isdir(bands):
            for name in sorted(os.listdir(bands)):
                if name.endswith(".csv"):
                    self.bands[name[:-len(".csv")]] = read_csv(os.path.join(bands, name))
        self.runs = {r["name"]: os.path.join(self.path, r.get("output", os.path.join(
            "runs", r["name"]))) for r in self.definition["realisations"]}

    @property
    def realisations(self):
        return self.definition["realisations"]

    def series(self, name):
        """The series.csv of realisation `name`."""
        return read_series(os.path.join(self.runs[name], "series.csv"))

    def run_summary(self, name):
        """The summary.json of realisation `name`."""
        return read_summary(os.path.join(self.runs[name], "summary.json"))

    def trajectory(self, name):
        """The trajectory of realisation `name` (crumble.Trajectory)."""
        from .trajectory import Trajectory
        return Trajectory(os.path.join(self.runs[name], "trajectory.crumble"))

    def __repr__(self):
        return f"<crumble.Sweep {self.path!r}: {len(self.runs)} realisations>"


def read_sweep(path):
    """The sweep directory `path` (crumble.Sweep)."""
    return Sweep(path)
