#!/usr/bin/env bash
# crumble against LIGGGHTS 3.8 on bed-27000, in one session, as ratios:
# each code at 1 and 2 ranks/threads, alternating, from the same data file.
#   benchmarks/peers/compare.sh [TIMED_STEPS] [CRUMBLE]
# Needs Debian's liggghts (and its mpirun). Run from the repository root.
set -euo pipefail
steps=${1:-20000}
crumble=${2:-./build/apps/crumble}
data=scenes/bench/beds/monobed-27000.lmp
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
echo "load before: $(cut -d' ' -f1-3 /proc/loadavg)"
for n in 1 2; do
  # Ranks yield while they wait: on a shared machine a spinning rank takes
  # the core its partner needs.
  (cd "$work" && mpirun --allow-run-as-root --mca mpi_yield_when_idle 1 -np "$n" liggghts \
     -in "$OLDPWD/benchmarks/peers/bed-27000.liggghts" -var data "$OLDPWD/$data" \
     -var steps "$steps" > "liggghts-$n.log")
  loop=$(grep "Loop time" "$work/liggghts-$n.log" | tail -1 | awk '{print $4}')
  lig=$(python3 -c "print(27000 * $steps / $loop)")
  "$crumble" bench --scene bed-27000 --threads "$n" --steps "$steps" --warmup 2000 --repeats 1 \
    --json "$work/crumble-$n.json" > /dev/null
  cru=$(python3 -c "import json; print(json.load(open('$work/crumble-$n.json'))[0]['particle_steps_per_second'])")
  python3 -c "print('bed-27000 %d rank(s)/thread(s): LIGGGHTS %.3g, crumble %.3g particle-steps/s, ratio %.2f' % ($n, $lig, $cru, $cru / $lig))"
  echo "  load: $(cut -d' ' -f1-3 /proc/loadavg)"
done
