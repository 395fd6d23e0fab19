#!/usr/bin/env bash
# The paper study (docs/reproduction.md): every case of de Bono & McDowell
# (2014) as an ensemble of realisations, run with `crumble sweep`, its
# finished realisations archived under results/paper/ so that the study grows
# across sessions and can be aggregated again.
#
#   tools/paper_study.sh run [CASE...]  run or continue the cases' sweeps (all
#                                       but `policies` and `relax-*` by default, cheapest
#                                       first) in the
#                                       study folder, archiving each case
#                                       when its sweep stops
#   tools/paper_study.sh harvest        archive every finished realisation
#   tools/paper_study.sh park           archive every unfinished sweep's
#                                       state, for the next machine
#   tools/paper_study.sh unpark         unpack the parked sweeps into the
#                                       study folder (`run` does it too)
#   tools/paper_study.sh list           the cases and their sweeps
#
# The study folder is $CRUMBLE_STUDY (default: ./study, beside results/),
# the archive $CRUMBLE_ARCHIVE (default: ./results/paper), the binary
# $CRUMBLE (default: build/apps/crumble); it needs python3 and zstd. A sweep killed with the
# session continues from its checkpoints on the next `run` (--resume).
# The archive keeps, per realisation: summary.json, series.csv.zst (zstd -19),
# and from its trajectory the fragment histograms by height and by radius and
# the void ratio profile, at 10 % axial strain and at the end.
#
# A study folder does not outlive its machine. `park` keeps, per case whose
# sweep has realisations still to finish, its sweep.json and those
# realisations' folders (checkpoint, trajectory, series) as
# unfinished.tar.zst in the archive; `run` unpacks it into a study folder
# that has no such sweep, so that the realisations continue from their
# checkpoints on another machine, from a checkout anywhere (the sweep's
# scene is taken from this checkout's scenes/). Commit the archive after
# `park`.
set -euo pipefail

here=$(cd "$(dirname "$0")/.." && pwd)
crumble=${CRUMBLE:-$here/build/apps/crumble}
study=${CRUMBLE_STUDY:-$here/study}
archive=${CRUMBLE_ARCHIVE:-$here/results/paper}
jobs=${CRUMBLE_JOBS:-2}

# name | scene | sweep options (seeds, then any --vary)
cases=(
  'policies|scenes/triaxial/sigma4-q20.toml|--vary breakage.sibling_contact="relaxed","full","energy" --set triaxial.axial_strain_max=0.13 --set output.checkpoint_every=0.02'
  "preparation|scenes/triaxial/sigma1-q20.toml|--vary triaxial.compression_friction=0,0.05,0.1,0.25,0.5"
  "unbreakable|scenes/triaxial/sigma1-unbreakable.toml|--seeds 1..5 --vary triaxial.confining_pressure=1e6,2e6,3e6,4e6"
  "sigma1-q20|scenes/triaxial/sigma1-q20.toml|--seeds 1..5"
  "sigma1-q10|scenes/triaxial/sigma1-q10.toml|--seeds 1..5"
  "sigma2-q20|scenes/triaxial/sigma2-q20.toml|--seeds 1..5"
  "sigma3-q20|scenes/triaxial/sigma3-q20.toml|--seeds 1..3"
  "sigma4-q20|scenes/triaxial/sigma4-q20.toml|--seeds 1..3"
  'relax-sigma4|scenes/triaxial/sigma4-q20.toml|--seeds 1..3 --vary breakage.relax_end="steps","quiet"'
  'relax-sigma4-strict|scenes/triaxial/sigma4-q20.toml|--seeds 1..3 --set breakage.relax_end="quiet" --set breakage.relax_quiet=0.01 --set breakage.relax_min_steps=500'
  'relax-sigma1|scenes/triaxial/sigma1-q20.toml|--seeds 1..5 --set breakage.relax_end="quiet"'
)

case_field() { # case_field NAME FIELD(1-3)
  local c
  for c in "${cases[@]}"; do
    if [ "${c%%|*}" = "$1" ]; then
      echo "$c" | cut -d'|' -f"$2"
      return 0
    fi
  done
  echo "paper_study: no case named '$1' (tools/paper_study.sh list)" >&2
  return 2
}

# A sweep's realisations as "name<TAB>output": `completed` those that
# finished, `unfinished` those still to run (neither completed nor unstable).
realisations() { # realisations DIR completed|unfinished
  python3 - "$1/sweep.json" "$2" <<'PY'
import json, sys
wanted = {
    "completed": lambda status: status == "completed",
    "unfinished": lambda status: status not in ("completed", "unstable"),
}[sys.argv[2]]
for r in json.load(open(sys.argv[1]))["realisations"]:
    if wanted(r["status"]):
        print(r["name"] + "\t" + r["output"])
PY
}

harvest_case() {
  local name=$1 from=$study/$1 to=$archive/$1
  [ -f "$from/sweep.json" ] || return 0
  mkdir -p "$to/runs"
  cp "$from/sweep.json" "$to/sweep.json.partial" && mv "$to/sweep.json.partial" "$to/sweep.json"
  local run output dir traj frames
  while IFS=$'\t' read -r run output; do
    dir=$to/$output
    [ -f "$dir/summary.json" ] && continue # archived by an earlier harvest
    mkdir -p "$dir.partial"
    cp "$from/$output/summary.json" "$dir.partial/"
    zstd -q -19 -f "$from/$output/series.csv" -o "$dir.partial/series.csv.zst"
    traj=$from/$output/trajectory.crumble
    if [ -f "$traj" ]; then
      frames=$("$crumble" replay "$traj" info | python3 -c 'import json, sys; print(json.load(sys.stdin)["frames"])')
      # Frames come every triaxial.frame_every increments (1 % of strain in
      # the paper's scenes) from the start of shear: frame 10 is 10 %.
      for at in 10 last; do
        [ "$at" = last ] || [ "$at" -lt "$frames" ] || continue
        for by in height radius; do
          "$crumble" replay "$traj" stats --histogram "$at" --by "$by" --bins 10 \
            -o "$dir.partial/fragments-by-$by-$at.csv"
        done
        "$crumble" replay "$traj" stats --void-ratio "$at" --bins 10 --margin 0.008 \
          -o "$dir.partial/void-ratio-$at.csv"
      done
    fi
    rm -rf "$dir"
    mv "$dir.partial" "$dir"
    echo "paper_study: archived $name/$run"
  done < <(realisations "$from" completed)
  return 0
}

park_case() {
  local name=$1 from=$study/$1 to=$archive/$1
  [ -f "$from/sweep.json" ] || return 0
  local outputs=() output
  while IFS=$'\t' read -r _ output; do
    [ -d "$from/$output" ] && outputs+=("$output")
  done < <(realisations "$from" unfinished)
  if [ ${#outputs[@]} -eq 0 ]; then
    rm -f "$to/unfinished.tar.zst"
    return 0
  fi
  # The realisations may be running: each checkpoint is copied first (a new
  # one replaces it by a rename, so an open copy reads this one whole), then
  # the series and trajectory, which only grow past what it records.
  local stage
  stage=$(mktemp -d)
  cp "$from/sweep.json" "$stage/"
  for output in "${outputs[@]}"; do
    mkdir -p "$stage/$output"
    if [ -f "$from/$output/checkpoint.bin" ]; then
      cp "$from/$output/checkpoint.bin" "$stage/$output/"
    fi
    find "$from/$output" -maxdepth 1 -type f ! -name checkpoint.bin -exec cp {} "$stage/$output/" \;
  done
  mkdir -p "$to"
  tar -C "$stage" -cf - . | zstd -q -19 -o "$to/unfinished.tar.zst.partial"
  rm -rf "$stage"
  mv "$to/unfinished.tar.zst.partial" "$to/unfinished.tar.zst"
  echo "paper_study: parked $name (${#outputs[@]} unfinished realisations)"
}

unpark_case() {
  local name=$1 from=$archive/$1/unfinished.tar.zst to=$study/$1
  [ -f "$from" ] && [ ! -f "$to/sweep.json" ] || return 0
  mkdir -p "$to"
  zstd -q -d -c "$from" | tar -C "$to" -xf -
  # The sweep names its scene by absolute path: one under another
  # checkout's scenes/ is this checkout's (the scene hash still checks it).
  python3 - "$to/sweep.json" "$here" <<'PY'
import json, os, sys
path, here = sys.argv[1], sys.argv[2]
sweep = json.load(open(path))
scene = sweep["scene"]
if "/scenes/" in scene:
    mine = os.path.join(here, "scenes", scene.rsplit("/scenes/", 1)[1])
    if os.path.isfile(mine) and mine != scene:
        sweep["scene"] = mine
        with open(path + ".partial", "w") as f:
            json.dump(sweep, f, indent=2)
        os.replace(path + ".partial", path)
PY
  echo "paper_study: unparked $name"
}

run_case() {
  local name=$1 scene options
  scene=$(case_field "$name" 2)
  options=$(case_field "$name" 3)
  unpark_case "$name"
  local resume=()
  [ -f "$study/$name/sweep.json" ] && resume=(--resume)
  mkdir -p "$study"
  # The options are this file's own words, split on spaces; nothing comes
  # from the command line but case names, checked against the list above.
  # shellcheck disable=SC2086
  # A checkpoint every 5 ms of simulated time (about 0.3 % of axial strain
  # at the paper's rate, 1-2 minutes of a core) lets a sweep killed with the
  # session continue each run where it was.
  "$crumble" sweep "$here/$scene" -o "$study/$name" $options --jobs "$jobs" \
    --threads-per-job 1 --checkpoint-every 0.005 "${resume[@]}" || true
  harvest_case "$name"
  park_case "$name"
}

command=${1:-}
shift || true
case "$command" in
  run)
    names=("$@")
    if [ ${#names[@]} -eq 0 ]; then
      # The sibling-contact comparison (docs/reproduction-notes.md) chose
      # the default, and the relax-* cases measure the relaxations that end
      # when quiet (docs/breakage.md, "Check and relax"): they run only when
      # named.
      for c in "${cases[@]}"; do
        case "${c%%|*}" in policies | relax-*) ;; *) names+=("${c%%|*}") ;; esac
      done
    fi
    for n in "${names[@]}"; do case_field "$n" 1 > /dev/null; done
    for n in "${names[@]}"; do run_case "$n"; done
    ;;
  harvest)
    for c in "${cases[@]}"; do harvest_case "${c%%|*}"; done
    ;;
  park)
    for c in "${cases[@]}"; do park_case "${c%%|*}"; done
    ;;
  unpark)
    for c in "${cases[@]}"; do unpark_case "${c%%|*}"; done
    ;;
  list)
    for c in "${cases[@]}"; do
      echo "${c%%|*}: crumble sweep $(echo "$c" | cut -d'|' -f2) $(echo "$c" | cut -d'|' -f3)"
    done
    ;;
  *)
    sed -n '2,34p' "$0" | sed 's/^# \{0,1\}//'
    [ "$command" = help ] || [ "$command" = -h ] || exit 2
    ;;
esac
