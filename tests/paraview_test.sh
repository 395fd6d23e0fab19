#!/usr/bin/env bash
# ParaView's own readers (pvpython, Debian python3-paraview) on a frame's
# .vtp and a range's .pvd: point and line counts, array names, the stress
# tensor's components, values against the CSV export. Exit 77 (skipped)
# when pvpython is absent.
set -u
# The python3 with numpy that CMake found (tests/CMakeLists.txt).
python3() { "${CRUMBLE_PYTHON:-python3}" "$@"; }
crumble=$1
src=$2
command -v pvpython > /dev/null || { echo "pvpython not found: skipped"; exit 77; }
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
"$crumble" run "$src/tests/export_scene.toml" -o "$work/run" > /dev/null || exit 1
traj="$work/run/trajectory.crumble"
frames=$("$crumble" replay "$traj" info | python3 -c 'import json, sys; print(json.load(sys.stdin)["frames"])')
"$crumble" replay "$traj" export --frame last -o "$work/last.csv" || exit 1
"$crumble" replay "$traj" export --frame last --contacts -o "$work/contacts.csv" || exit 1
"$crumble" replay "$traj" export --frame last --format vtk -o "$work/last.vtp" || exit 1
"$crumble" replay "$traj" export --frames 0:last --format vtk -o "$work/series.pvd" || exit 1
"$crumble" replay "$traj" export --frame last --format vtk --ascii -o "$work/ascii.vtp" || exit 1
contacts=$(($(wc -l < "$work/contacts.csv") - 1))
# Offscreen: nothing is drawn, and no display is needed.
pvpython --force-offscreen-rendering "$src/tests/paraview_check.py" "$work/last.vtp" \
  "$work/last.csv" "$work/series.pvd" "$frames" "$contacts" "$work/ascii.vtp"
