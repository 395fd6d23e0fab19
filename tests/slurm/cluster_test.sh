#!/usr/bin/env bash
# The test cluster itself (cluster.sh), before anything of crumble runs on
# it: a 4-task job array throttled to 2 at a time and a job that depends on
# it (afterany), as `crumble sweep --slurm` submits them. Each task records
# when it ran; the test checks that every task ran once, never more than 2
# at a time, and that the dependent job started after the last task ended.
# Exits 77 (skipped) when the daemons cannot run here.
set -u
here=$(cd "$(dirname "$0")" && pwd)
work=$(mktemp -d)
cluster=$work/cluster
trap '"$here/cluster.sh" stop "$cluster"; rm -rf "$work"' EXIT
fail=0
check() { if ! eval "$2"; then echo "FAILED: $1"; fail=1; fi; }

"$here/cluster.sh" start "$cluster"
rc=$?
if [ $rc -eq 77 ]; then
  echo "SKIPPED: the Slurm daemons cannot run here (see the error above)"
  exit 77
fi
[ $rc -eq 0 ] || exit 1
export SLURM_CONF=$cluster/slurm.conf

mkdir "$work/out"
cat > "$work/task.sh" << 'EOF'
#!/bin/bash
out=$1
date +%s.%N > "$out/start-$SLURM_ARRAY_TASK_ID"
sleep 1
date +%s.%N > "$out/end-$SLURM_ARRAY_TASK_ID"
EOF
started=$(date +%s.%N)
array=$(sbatch --parsable --array=0-3%2 --cpus-per-task=1 -o "$work/out/task-%a.log" \
  "$work/task.sh" "$work/out")
check "sbatch --parsable gives the array's job id" '[[ "$array" =~ ^[0-9]+$ ]]'
after=$(sbatch --parsable --dependency="afterany:$array" -o "$work/out/after.log" \
  --wrap "date +%s.%N > '$work/out/after-start'")
check "sbatch --parsable gives the dependent job's id" '[[ "$after" =~ ^[0-9]+$ ]]'

for _ in $(seq 1 600); do # 60 s
  [ -z "$(squeue -h -j "$array,$after" -o %i 2> /dev/null)" ] && break
  sleep 0.1
done
ended=$(date +%s.%N)
check "both jobs left the queue within 60 s" '[ -z "$(squeue -h -j "$array,$after" -o %i)" ]'
echo "array of 4 one-second tasks, 2 at a time, and its dependent job: $(awk "BEGIN { printf \"%.1f\", $ended - $started }") s"

states=$(squeue -h -t all -j "$array,$after" -o '%i %T' | sort)
echo "$states"
check "the four tasks and the dependent job completed" \
  '[ "$(grep -c " COMPLETED$" <<< "$states")" -eq 5 ]'
for t in 0 1 2 3; do
  check "task $t ran" '[ -s "$work/out/start-$t" ] && [ -s "$work/out/end-$t" ]'
done
check "the dependent job ran" '[ -s "$work/out/after-start" ]'
if [ $fail -eq 0 ]; then
  # The most tasks running at once, from their start and end times.
  most=$(for t in 0 1 2 3; do
    echo "$(cat "$work/out/start-$t") 1"
    echo "$(cat "$work/out/end-$t") -1"
  done | sort -n | awk '{ n += $2; if (n > most) most = n } END { print most }')
  check "the throttle holds: at most 2 tasks at once (saw $most)" '[ "$most" -le 2 ]'
  last_end=$(cat "$work/out"/end-* | sort -n | tail -1)
  check "the dependent job started after the last task ended" \
    'awk "BEGIN { exit !($(cat "$work/out/after-start") > $last_end) }"'
fi
exit $fail
