#!/usr/bin/env bash
# Two builds timed in turn (ABAB...) on the paper's own run mid-shear, the
# end-to-end figure of the hot-loop work: σ3 = 1 MPa, q0 = 20 MPa, in its
# membrane (scenes/triaxial/sigma1-q20.toml), continued from a checkpoint.
#   benchmarks/paper_run.sh BASE_CRUMBLE NEW_CRUMBLE ROUNDS SECONDS [STRAIN]
# e.g. benchmarks/paper_run.sh /tmp/base/build/apps/crumble build/apps/crumble 3 40
# BASE makes the checkpoint once, at the last one before STRAIN axial
# strain (default 0.05), in $CRUMBLE_BENCH_DIR (default
# /tmp/crumble-paper-run, kept for the next call; remove it for another
# base or strain); NEW must read BASE's checkpoints. Each round continues
# it for SECONDS with each build and counts the steps done; prints each
# build's median steps per second and the median of the per-round ratios.
# Builds that give the same bits do the same work per step; otherwise the
# ratio is of steps, not of physics done. $CRUMBLE_THREADS sets the worker
# threads of the timed runs (default: all cores; the study runs each
# realisation at 1). $CRUMBLE_BENCH_SCENE runs another of the paper's
# scenes instead (scenes/triaxial/sigma4-q20.toml, say; give it its own
# $CRUMBLE_BENCH_DIR).
set -euo pipefail
base=$1 new=$2 rounds=$3 seconds=$4 strain=${5:-0.05}
here=$(cd "$(dirname "$0")/.." && pwd)
scene=${CRUMBLE_BENCH_SCENE:-$here/scenes/triaxial/sigma1-q20.toml}
dir=${CRUMBLE_BENCH_DIR:-/tmp/crumble-paper-run}
cadence=(--set output.checkpoint_every=0.005)
threads=()
[ -n "${CRUMBLE_THREADS:-}" ] && threads=(--threads "$CRUMBLE_THREADS")

# The last step of a run folder's series (its 20th column).
last_step() { tail -n 1 "$1/series.csv.partial" | cut -d, -f20; }

# The step a checkpoint holds: the first scalar block after the magic,
# version, byte-order word, scene hash and build text is dt, the smallest
# critical step, time and the step count (io/checkpoint.cpp).
checkpoint_step() {
  python3 - "$1" <<'PY'
import struct, sys
b = open(sys.argv[1], "rb").read()
at = 8 + 4 + 4 + 8
text = struct.unpack_from("<Q", b, at)[0]
print(struct.unpack_from("<dddQ", b, at + 8 + text)[3])
PY
}

if [ ! -f "$dir/start/checkpoint.bin" ]; then
  rm -rf "$dir" && mkdir -p "$dir"
  "$base" run "$scene" -o "$dir/making" "${cadence[@]}" > "$dir/making.log" 2>&1 &
  pid=$!
  until [ -s "$dir/making/series.csv.partial" ] &&
    python3 -c 'import sys; sys.exit(float(sys.argv[1]) < float(sys.argv[2]))' \
      "$(tail -n 1 "$dir/making/series.csv.partial" | cut -d, -f1)" "$strain"; do
    kill -0 $pid 2> /dev/null || { echo "paper_run: the base run ended early: $dir/making.log" >&2; exit 1; }
    sleep 2
  done
  # The checkpoint first: a newer one replaces it by a rename, and the
  # series and trajectory only grow past what it records.
  mkdir -p "$dir/start.partial"
  cp "$dir/making/checkpoint.bin" "$dir/start.partial/"
  cp "$dir/making/series.csv.partial" "$dir/making/trajectory.crumble.partial" "$dir/start.partial/"
  kill $pid && wait $pid 2> /dev/null || true
  mv "$dir/start.partial" "$dir/start"
fi
from=$(checkpoint_step "$dir/start/checkpoint.bin")
echo "paper_run: from step $from, $seconds s a run, $rounds rounds, threads: ${CRUMBLE_THREADS:-all cores}"

rows=$(mktemp)
trap 'rm -f "$rows"' EXIT
for _ in $(seq "$rounds"); do
  for tag in base new; do
    bin=$base; [ "$tag" = new ] && bin=$new
    rm -rf "$dir/run" && cp -r "$dir/start" "$dir/run"
    timeout "$seconds" "$bin" run "$scene" -o "$dir/run" --resume "${cadence[@]}" ${threads[@]+"${threads[@]}"} > /dev/null 2>&1 || true
    echo "$tag $(($(last_step "$dir/run") - from))" >> "$rows"
  done
done
python3 - "$rows" "$seconds" <<'PY'
import statistics, sys
steps = {"base": [], "new": []}
for line in open(sys.argv[1]):
    tag, n = line.split()
    steps[tag].append(int(n) / float(sys.argv[2]))
base, new = steps["base"], steps["new"]
paired = statistics.median(n / b for n, b in zip(new, base))
print(f"paper run mid-shear: base {statistics.median(base):.4g}, new {statistics.median(new):.4g} "
      f"steps/s; median ratio of rounds {paired:.2f} ({len(base)} rounds)")
PY
