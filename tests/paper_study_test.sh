#!/usr/bin/env bash
# tools/paper_study.sh and tools/reproduction.py on a small stand-in study:
# a two-seed sweep of the quick triaxial scene, placed where the study keeps
# the σ3 = 1 MPa, q0 = 20 MPa case, is archived (summary, compressed series,
# histograms, void ratio profiles), archived again without change, and
# turned into the comparison page with its charts. A sweep killed mid-way
# is parked in the archive, unpacked on a clean study folder and continued
# to the series of the sweep that was never stopped. Bad case names exit 2.
# The tools that read a study's trajectories: radius_profile.py and
# fragment_contacts.py.
set -u
crumble=$1
src=$2
. "$src/tests/lib.sh"
export CRUMBLE="$crumble" CRUMBLE_STUDY="$work/study" CRUMBLE_ARCHIVE="$work/archive"

standin=("$src/scenes/triaxial-quick.toml" --set triaxial.axial_strain_max=0.012
         --set triaxial.frame_every=10 --checkpoint-every 0.002)
"$crumble" sweep "${standin[@]}" -o "$work/study/sigma1-q20" --seeds 1..2 > "$work/sweep.log" 2>&1
check "the stand-in sweep runs" '[ $? -eq 0 ]'

bash "$src/tools/paper_study.sh" harvest > "$work/harvest.log" 2>&1
check "harvest exits 0" '[ $? -eq 0 ]'
check "harvest archives both realisations" '[ "$(grep -c "archived sigma1-q20/" "$work/harvest.log")" -eq 2 ]'
run=$work/archive/sigma1-q20/runs/run.seed=1
for f in summary.json series.csv.zst fragments-by-height-last.csv fragments-by-radius-last.csv \
  void-ratio-last.csv fragments-by-height-10.csv void-ratio-10.csv; do
  check "the archive holds $f" '[ -s "$run/$f" ]'
done
check "the archived series is the run's, compressed" \
  'cmp <(zstd -dc "$run/series.csv.zst") "$work/study/sigma1-q20/runs/run.seed=1/series.csv"'
check "no .partial is left in the archive" '[ -z "$(find "$work/archive" -name "*.partial")" ]'
bash "$src/tools/paper_study.sh" harvest > "$work/again.log" 2>&1
check "a second harvest archives nothing again" '[ $? -eq 0 ] && ! grep -q archived "$work/again.log"'

# Park and unpark: seed 1 again as the σ3 = 2 MPa case, killed once it
# has a checkpoint in shear.
"$crumble" sweep "${standin[@]}" -o "$work/study/sigma2-q20" --seeds 1 > /dev/null 2>&1 &
pid=$!
# As long as the sweep runs (a sanitizer build under load takes minutes).
while kill -0 $pid 2> /dev/null; do
  [ -e "$work/study/sigma2-q20/runs/run.seed=1/checkpoint.bin" ] && break
  sleep 0.02
done
kill -KILL $pid
wait $pid 2> /dev/null
sleep 0.5
check "the stand-in σ3 = 2 MPa sweep was killed with a checkpoint" \
  '[ -e "$work/study/sigma2-q20/runs/run.seed=1/checkpoint.bin" ] && [ ! -e "$work/study/sigma2-q20/runs/run.seed=1/summary.json" ]'
# As if parked from a checkout elsewhere: unpark names this one's scene.
python3 - "$work/study/sigma2-q20/sweep.json" <<'PY'
import json, sys
s = json.load(open(sys.argv[1]))
s["scene"] = "/elsewhere/crumble/scenes/" + s["scene"].rsplit("/scenes/", 1)[1]
json.dump(s, open(sys.argv[1], "w"), indent=2)
PY
bash "$src/tools/paper_study.sh" park > "$work/park.log" 2>&1
check "park exits 0 and names the unfinished case" '[ $? -eq 0 ] && grep -q "parked sigma2-q20 (1 unfinished" "$work/park.log"'
check "the unfinished case is parked in the archive" '[ -s "$work/archive/sigma2-q20/unfinished.tar.zst" ]'
check "a finished case is not" '[ ! -e "$work/archive/sigma1-q20/unfinished.tar.zst" ]'
check "no .partial is left after park" '[ -z "$(find "$work/archive" -name "*.partial")" ]'
mv "$work/study" "$work/old-study"
bash "$src/tools/paper_study.sh" unpark > "$work/unpark.log" 2>&1
check "unpark restores the checkpoint on a clean study folder" \
  '[ $? -eq 0 ] && cmp -s "$work/old-study/sigma2-q20/runs/run.seed=1/checkpoint.bin" "$work/study/sigma2-q20/runs/run.seed=1/checkpoint.bin"'
check "and only the parked case" '[ ! -e "$work/study/sigma1-q20" ]'
check "the parked sweep's scene is this checkout's" \
  'grep -q "\"scene\": \"$src/scenes/triaxial-quick.toml\"" "$work/study/sigma2-q20/sweep.json"'
"$crumble" sweep "${standin[@]}" -o "$work/study/sigma2-q20" --seeds 1 --resume > /dev/null 2>&1
check "the unparked sweep continues from the checkpoint" \
  '[ $? -eq 0 ] && grep -q "^crumble sweep: resuming" "$work"/study/sigma2-q20/logs/*.log'
check "to the series of the sweep never stopped" \
  'cmp -s "$work/old-study/sigma1-q20/runs/run.seed=1/series.csv" "$work/study/sigma2-q20/runs/run.seed=1/series.csv"'
bash "$src/tools/paper_study.sh" park > /dev/null 2>&1
check "park of a finished case removes its parked state" '[ ! -e "$work/archive/sigma2-q20/unfinished.tar.zst" ]'
rm -rf "$work/study/sigma2-q20" "$work/archive/sigma2-q20"
mkdir -p "$work/study" && mv "$work/old-study/sigma1-q20" "$work/study/"

python3 "$src/tools/reproduction.py" --crumble "$crumble" --archive "$work/archive" \
  --doc "$work/doc/reproduction.md" --figures "$work/doc/figures" > "$work/repro.log" 2>&1
check "reproduction.py writes the page" '[ $? -eq 0 ] && [ -s "$work/doc/reproduction.md" ]'
check "the page counts the case's realisations" 'grep -q "| sigma1-q20 | 2 of 2 |" "$work/doc/reproduction.md"'
check "the page gives the case's void ratios over both seeds" \
  'grep "| q0 = 20 MPa, σ3 = 1 MPa |" "$work/doc/reproduction.md" | grep -q "n = 2"'
check "a paper value under crumble's range is below it, over it above it, within it inside" \
  'python3 -c "import sys; sys.path.insert(0, sys.argv[1]); from reproduction import outside; sys.exit(not (outside((0, 0, 0.70, 0.75, 2), 0.66) == \"below the range\" and outside((0, 0, 17, 42, 5), 50) == \"above the range\" and outside((0, 0, 17, 42, 5), 20) == \"inside\"))" "$src/tools"'
check "the page says what is not run yet" 'grep -q "| 4 MPa | breakages | 1949 | — | not run yet |" "$work/doc/reproduction.md"'
check "the Fig. 5 chart is drawn and linked" \
  '[ -s "$work/doc/figures/fig5.png" ] && grep -q "](figures/fig5.png)" "$work/doc/reproduction.md"'

# The radius profile: the quick specimen (diameter 24.6 mm) just after
# isotropic compression is a cylinder of about its radius, slice by slice.
python3 "$src/tools/radius_profile.py" "$work/study/sigma1-q20/runs/run.seed=1/trajectory.crumble" \
  0 last --slices 4 --crumble "$crumble" > "$work/profile.csv" 2> "$work/profile.err"
check "radius_profile.py gives a row per frame and slice" '[ $? -eq 0 ] && [ "$(wc -l < "$work/profile.csv")" -eq 9 ]'
check "each slice's radius is the specimen's within 10 %, and off the axis by less than a grain" \
  'python3 -c "import csv, sys; rows = list(csv.DictReader(open(sys.argv[1]))); sys.exit(not all(abs(float(r[\"radius\"]) / 0.0123135 - 1) < 0.1 and float(r[\"axis_shift\"]) < 0.004 for r in rows))" "$work/profile.csv"'
python3 "$src/tools/radius_profile.py" "$work/nowhere.crumble" 0 --crumble "$crumble" > /dev/null 2> "$work/err"
check "a missing trajectory exits non-zero naming it" '[ $? -ne 0 ] && grep -q "nowhere.crumble" "$work/err"'

# Fragment contacts: one grain crushed between a floor and a platen splits
# into halves born overlapping by 4 - 2^(4/3) = 1.480 of their radius, which
# with relaxed sibling contacts they keep, touching nothing else.
cat > "$work/split.toml" <<'TOML'
[run]
duration = 0.004
seed = 11
[material.sand]
shear_modulus = 28e9
poisson = 0.25
density = 2650.0
friction = 0.5
damping = "viscous"
restitution = 0.5
[breakage]
[[particle]]
material = "sand"
radius = 0.002
position = [0.0, 0.0, 0.002]
strength = 3e6
[[wall]]
name = "floor"
kind = "plane"
material = "sand"
normal = [0.0, 0.0, 1.0]
[[wall]]
name = "platen"
kind = "plane"
material = "sand"
point = [0.0, 0.0, 0.004]
normal = [0.0, 0.0, -1.0]
velocity = [0.0, 0.0, -0.01]
[output]
every = 0.001
TOML
"$crumble" run "$work/split.toml" -o "$work/split" -q
check "the split scene runs" '[ $? -eq 0 ]'
python3 "$src/tools/fragment_contacts.py" "$work/split/trajectory.crumble" 0 last --margin 0 \
  --inset 0 --crumble "$crumble" > "$work/contacts.csv" 2> "$work/contacts.err"
check "fragment_contacts.py exits 0" '[ $? -eq 0 ]'
check "before the split: one grain of generation 0, touching nothing" \
  'grep -qx "0,0,1,0.00,1.000,," "$work/contacts.csv"'
check "after it: two halves, rattlers, each overlapping its sibling by 1.480 of its radius" \
  'grep -qx "last,1,2,0.00,1.000,1.000,1.480" "$work/contacts.csv"'
python3 "$src/tools/fragment_contacts.py" "$work/nowhere.crumble" 0 --crumble "$crumble" > /dev/null 2> "$work/err"
check "fragment_contacts.py: a missing trajectory exits non-zero naming it" \
  '[ $? -ne 0 ] && grep -q "nowhere.crumble" "$work/err"'

bash "$src/tools/paper_study.sh" run nosuch > /dev/null 2> "$work/err"
check "an unknown case exits 2 by name" '[ $? -eq 2 ] && grep -q "no case named '\''nosuch'\''" "$work/err"'
check "and runs nothing" '[ ! -e "$work/study/nosuch" ]'

exit $fail
