"""One frame of a crumble trajectory as CSV rows, for the tools beside it.

`crumble replay TRAJECTORY export --frame N` writes the frame to a scratch
file; a failure exits with the tool's name and crumble's message.
"""
import csv
import os
import subprocess
import sys
import tempfile


def frame_rows(tool, crumble, trajectory, frame):
    with tempfile.TemporaryDirectory() as scratch:
        path = os.path.join(scratch, "frame.csv")
        out = subprocess.run([crumble, "replay", trajectory, "export", "--frame", str(frame),
                              "-o", path], capture_output=True, text=True)
        if out.returncode != 0:
            sys.exit(f"{tool}: crumble replay {trajectory} export --frame {frame}: "
                     f"{out.stderr.strip()}")
        with open(path) as f:
            return list(csv.DictReader(f))
