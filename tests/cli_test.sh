#!/usr/bin/env bash
# The command-line contract: a run writes its outputs; bad input exits
# non-zero with one line naming the problem; a previous run is never overwritten.
set -u
crumble=$1
src=$2
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
fail=0
check() { if ! eval "$2"; then echo "FAILED: $1"; fail=1; fi; }

"$crumble" run "$src/scenes/impact-wall.toml" -o "$work/run" > "$work/out" 2> "$work/err"
check "a good run exits 0" '[ $? -eq 0 ]'
for f in summary.json series.csv trajectory.crumble; do
  check "run writes $f" '[ -s "$work/run/$f" ]'
done
check "summary says completed" 'grep -q "\"status\": \"completed\"" "$work/run/summary.json"'
check "series has the SPEC columns" 'head -1 "$work/run/series.csv" | grep -q "^time,step,dt,particles"'
cp "$work/run/summary.json" "$work/summary.before"

"$crumble" run "$src/scenes/impact-wall.toml" -o "$work/run" --set run.duration=1e-5 2> "$work/err"
check "a second run into the same directory is refused" '[ $? -ne 0 ]'
check "the refusal says why" 'grep -q "holds a previous run" "$work/err"'
check "the previous run is untouched" 'cmp -s "$work/summary.before" "$work/run/summary.json"'

"$crumble" run "$src/scenes/impact-wall.toml" -o "$work/run" --set run.dt=1e-3 --force 2> "$work/err"
check "an unstable dt is refused even with --force" '[ $? -ne 0 ]'
check "the unstable dt message gives both numbers" 'grep -q "Rayleigh time" "$work/err"'
check "a refused run leaves the previous one" 'cmp -s "$work/summary.before" "$work/run/summary.json"'
check "the error is one line" '[ $(wc -l < "$work/err") -eq 1 ]'

printf '[run]\nduration = 1.0\n[material.sand]\nshear_modulus = 28e9\npoisson = 0.25\ndensity = 2650\n[[particle]]\nmaterial = "sand"\nradius = -1\nposition = [0,0,0]\n' > "$work/bad.toml"
"$crumble" run "$work/bad.toml" -o "$work/bad" 2> "$work/err"
check "a negative radius exits 2" '[ $? -eq 2 ]'
check "the message names line and key" 'grep -q "bad.toml:9: particle\[0\].radius: must be positive" "$work/err"'
check "nothing is written for a refused scene" '[ ! -e "$work/bad" ]'

# Each bad input of the core-engine issue: exit 2, one line naming key and reason.
bad_input() { # message-fragment, then crumble arguments
  local want=$1; shift
  "$crumble" run "$@" -o "$work/bad" 2> "$work/err"
  local rc=$?
  check "bad input ($*) exits 2" "[ $rc -eq 2 ]"
  check "bad input ($*) says '$want'" 'grep -qF -- "$want" "$work/err"'
  check "bad input ($*) is one line" '[ $(wc -l < "$work/err") -eq 1 ]'
  check "bad input ($*) writes nothing" '[ ! -e "$work/bad" ]'
}
impact="$src/scenes/impact-wall.toml"
bad_input "run.dtt: unknown key" "$impact" --set run.dtt=1
bad_input "particle[0].radius: must be positive" "$impact" --set particle.0.radius=-1
bad_input "particle[0].radius: must be positive" "$impact" --set particle.0.radius=0
bad_input "particle[0].position: must hold finite numbers" "$impact" --set "particle.0.position=[0,nan,0]"
bad_input "material 'clay' is not defined" "$impact" --set particle.0.material=clay
bad_input "expected a number, got a string" "$impact" --set 'run.duration="long"'
bad_input "overlaps wall 'floor'" "$impact" --set "particle.0.position=[0,0,0.0019]"
bad_input "is unstable: it exceeds the Rayleigh time" "$impact" --set run.dt=1e-5
printf '[run\nduration = 1\n' > "$work/malformed.toml"
bad_input "malformed.toml:1: malformed TOML" "$work/malformed.toml"

"$crumble" run "$work/missing.toml" 2> "$work/err"
check "a missing scene exits non-zero" '[ $? -ne 0 ]'

"$crumble" run "$src/scenes/impact-wall.toml" -o "$work/run" --force > /dev/null 2>&1
check "--force replaces a previous run" '[ $? -eq 0 ] && [ -s "$work/run/summary.json" ]'

"$crumble" --version | grep -q "^crumble "
check "--version names the build" '[ $? -eq 0 ]'

[ $fail -eq 0 ] && echo "cli: all checks passed"
exit $fail
