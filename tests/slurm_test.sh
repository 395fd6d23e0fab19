#!/usr/bin/env bash
# `crumble sweep --slurm` on a real Slurm: a one-node cluster on this machine
# (tests/slurm/cluster.sh, everything in a temporary folder) runs the job
# array of 4 realisations and the collect job that depends on it; the
# outputs must equal a local sweep's byte for byte.
# Exits 77 (skipped) only when Slurm or munge is not installed or their
# daemons cannot start here, printing the daemon's own error.
#   slurm_test.sh CRUMBLE_BINARY SOURCE_DIR
set -u
# The python3 with numpy that CMake found (tests/CMakeLists.txt).
python3() { "${CRUMBLE_PYTHON:-python3}" "$@"; }
crumble=$1
src=$2
here=$src/tests
work=$(mktemp -d)
cluster=$work/cluster
trap '"$here/slurm/cluster.sh" stop "$cluster"; rm -rf "$work"' EXIT
fail=0
check() { # what, a condition; fails (status 1) if the condition does
  eval "$2" && return 0
  echo "FAILED: $1"
  fail=1
  return 1
}
seconds() { awk "BEGIN { printf \"%.1f\", $(date +%s.%N) - $1 }"; }

t0=$(date +%s.%N)
"$here/slurm/cluster.sh" start "$cluster"
rc=$?
if [ $rc -eq 77 ]; then
  echo "SKIPPED: the Slurm daemons cannot run here (the error is above)"
  exit 77
fi
[ $rc -eq 0 ] || exit 1
export SLURM_CONF=$cluster/slurm.conf
echo "cluster up in $(seconds "$t0") s"

# A path with a space and a quote: the scripts and the printed command must
# quote it.
home="$work/sweep's home"
mkdir "$home"
slurm=$home/slurm
local=$home/local
# 60 grains rained into the cylinder for 0.1 s (2-4 s a run here), a
# checkpoint every 10 ms: each seed its own packing, and a run long enough
# to requeue while it runs.
scene=$src/scenes/settle.toml
small=(--set random_packing.0.count=60 --set run.duration=0.1 --set output.checkpoint_every=0.01)

"$crumble" sweep "$scene" -o "$slurm" --seeds 1..4 "${small[@]}" --slurm --cpus-per-task 1 \
  --throttle 2 --time 00:10:00 > "$work/printed" 2> "$work/err"
check "sweep --slurm exits 0" '[ $? -eq 0 ]' || cat "$work/err"
check "sweep --slurm writes sweep.sbatch and collect.sbatch" \
  '[ -s "$slurm/sweep.sbatch" ] && [ -s "$slurm/collect.sbatch" ]'
check "sweep.sbatch is an array of 4, 2 at a time" 'grep -qx "#SBATCH --array=0-3%2" "$slurm/sweep.sbatch"'
check "sweep.sbatch asks 1 CPU and 10 minutes a task" \
  'grep -qx "#SBATCH --cpus-per-task=1" "$slurm/sweep.sbatch" && grep -qx "#SBATCH --time=00:10:00" "$slurm/sweep.sbatch"'
check "each task runs its realisation" \
  'grep -q "sweep run-one .* --index \"\$SLURM_ARRAY_TASK_ID\"" "$slurm/sweep.sbatch"'
check "the collect job collects" 'grep -q "sweep collect " "$slurm/collect.sbatch"'
check "sweep --slurm prints one line" '[ "$(wc -l < "$work/printed")" -eq 1 ]'
# The printed command, taken apart (not run): the array's script, then the
# collect job's, each one shell word naming the file.
check "the printed command submits both, the collect job after the array" \
  'python3 - "$work/printed" "$slurm" << "PY"
import re, shlex, sys
line = open(sys.argv[1]).read().rstrip("\n")
m = re.fullmatch(r"sbatch --dependency=afterany:\$\(sbatch --parsable (.+)\) (.+)", line)
assert m, line
assert shlex.split(m.group(1)) == [sys.argv[2] + "/sweep.sbatch"], m.group(1)
assert shlex.split(m.group(2)) == [sys.argv[2] + "/collect.sbatch"], m.group(2)
PY'
if [ $fail -ne 0 ]; then
  cat "$work/printed" "$work/err"
  exit 1
fi

t1=$(date +%s.%N)
array=$(sbatch --parsable "$slurm/sweep.sbatch")
check "sbatch takes the array" '[[ "$array" =~ ^[0-9]+$ ]]'
collect=$(sbatch --parsable --dependency="afterany:$array" "$slurm/collect.sbatch")
check "sbatch takes the collect job" '[[ "$collect" =~ ^[0-9]+$ ]]'
# Requeue the first task once its run has written a checkpoint, long before
# it ends: Slurm kills it and starts it again, and it must continue from the
# checkpoint to the same bits.
first=$slurm/runs/run.seed=1
for _ in $(seq 1 1200); do # 60 s
  [ "$(squeue -h -j "${array}_0" -o %T 2> /dev/null)" = RUNNING ] && [ -e "$first/checkpoint.bin" ] && break
  sleep 0.05
done
check "the first task had written a checkpoint and not finished before its requeue" \
  '[ -e "$first/checkpoint.bin" ] && [ ! -e "$first/summary.json" ]'
check "scontrol requeues the first task" 'scontrol requeue "${array}_0"'
for _ in $(seq 1 1200); do # 120 s
  [ -z "$(squeue -h -j "$array,$collect" -o %i 2> /dev/null)" ] && break
  sleep 0.1
done
check "the array and the collect job left the queue within 120 s" \
  '[ -z "$(squeue -h -j "$array,$collect" -o %i)" ]'
echo "array of 4 realisations and the collect job on Slurm: $(seconds "$t1") s"
states=$(squeue -h -t all -j "$array,$collect" -o '%i %T' | sort)
echo "$states"
check "the 4 tasks and the collect job completed" '[ "$(grep -c " COMPLETED$" <<< "$states")" -eq 5 ]'
check "the Slurm sweep lists 4 realisations, all completed" \
  'python3 -c "import json, sys; r = json.load(open(sys.argv[1]))[\"realisations\"]; sys.exit(0 if len(r) == 4 and all(x[\"status\"] == \"completed\" for x in r) else 1)" "$slurm/sweep.json"'
check "Slurm ran the first task twice and the others once" \
  '[ "$(scontrol show job "${array}_0" | grep -o "Restarts=[0-9]*")" = Restarts=1 ] && python3 -c "import json, sys; r = json.load(open(sys.argv[1]))[\"realisations\"]; sys.exit(0 if [x[\"attempts\"] for x in r] == [2, 1, 1, 1] else 1)" "$slurm/sweep.json"'
check "the requeued task resumed its run from the checkpoint" \
  'grep -q "resuming run.seed=1" "$slurm/logs/slurm-${array}_0.out" && grep -q "\"resumed_from_step\"" "$first/summary.json"'

t2=$(date +%s.%N)
"$crumble" sweep "$scene" -o "$local" --seeds 1..4 "${small[@]}" --jobs 2 > /dev/null 2> "$work/err"
check "the local sweep exits 0" '[ $? -eq 0 ]' || cat "$work/err"
echo "the same sweep here, 2 at a time: $(seconds "$t2") s"

# Byte for byte, file by file, and the same files on both sides.
outputs() { (cd "$1" && ls -d runs/*/series.csv runs/*/trajectory.crumble summary.csv bands/*.csv 2> /dev/null); }
outputs "$local" > "$work/local-files"
outputs "$slurm" > "$work/slurm-files"
check "the local sweep wrote 4 runs, a summary and bands" \
  '[ "$(grep -c "^runs/.*/series.csv$" "$work/local-files")" -eq 4 ] && grep -qx summary.csv "$work/local-files" && grep -q "^bands/" "$work/local-files"'
check "both sweeps wrote the same files" 'cmp -s "$work/local-files" "$work/slurm-files"' ||
  diff "$work/local-files" "$work/slurm-files"
while read -r f; do
  check "$f: the Slurm sweep's equals the local one's" 'cmp "$slurm/$f" "$local/$f"'
done < "$work/local-files"
# The comparison can only catch a task that ran another's realisation if
# the realisations differ.
mapfile -t series < <(cd "$local" && ls runs/*/series.csv)
check "the 4 seeds give 4 different series" \
  '[ "$(cd "$local" && md5sum "${series[@]}" | cut -d" " -f1 | sort -u | wc -l)" -eq 4 ]'

if [ $fail -ne 0 ]; then
  echo "--- the Slurm sweep's logs"
  tail -n 20 "$slurm"/logs/* 2> /dev/null
  echo "--- slurmctld.log"
  tail -n 20 "$cluster/slurmctld.log"
fi
exit $fail
