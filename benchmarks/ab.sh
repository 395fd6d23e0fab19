#!/usr/bin/env bash
# Two builds of crumble timed in turn (ABAB...), for speed-ups on a noisy
# machine: prints, per scene and thread count, each build's median and the
# median of the per-round ratios.
#   benchmarks/ab.sh BASE_CRUMBLE NEW_CRUMBLE ROUNDS STEPS "SCENES" "THREADS"
# e.g. benchmarks/ab.sh /tmp/base/build/apps/crumble build/apps/crumble 7 1500 "bed-27000" "1 2"
set -euo pipefail
base=$1 new=$2 rounds=$3 steps=$4 scenes=$5 threads=$6
rows=$(mktemp)
trap 'rm -f "$rows"' EXIT
args=()
for s in $scenes; do args+=(--scene "$s"); done
for _ in $(seq "$rounds"); do
  for tag in base new; do
    bin=$base; [ "$tag" = new ] && bin=$new
    # shellcheck disable=SC2086
    "$bin" bench "${args[@]}" --threads $threads --steps "$steps" --warmup 100 --repeats 1 |
      awk -v t="$tag" '$2 ~ /^[0-9]+$/ && $3 ~ /^[0-9]+$/ {print t, $1, $3, $5}' >> "$rows"
  done
done
python3 - "$rows" <<'PY'
import collections, statistics, sys
runs = collections.defaultdict(list)
for line in open(sys.argv[1]):
    tag, scene, threads, rate = line.split()
    runs[(scene, threads, tag)].append(float(rate))
for scene, threads in sorted({(s, t) for s, t, _ in runs}):
    base, new = runs[(scene, threads, "base")], runs[(scene, threads, "new")]
    paired = statistics.median(n / b for n, b in zip(new, base))
    print(f"{scene} {threads} thread(s): base {statistics.median(base):.3g}, "
          f"new {statistics.median(new):.3g} particle-steps/s; "
          f"median ratio of rounds {paired:.2f} ({len(base)} rounds)")
PY
