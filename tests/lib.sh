# What every shell test starts with, sourced after `set -u`: the python3
# with numpy that CMake found (tests/CMakeLists.txt), a scratch folder
# $work removed on exit (a test that must clean more sets its own trap,
# keeping the rm), and check WHAT CONDITION, which prints "FAILED: WHAT"
# and sets fail=1 when the condition does not hold; a test ends with
# `exit $fail`.
python3() { "${CRUMBLE_PYTHON:-python3}" "$@"; }
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
fail=0
check() { if ! eval "$2"; then echo "FAILED: $1"; fail=1; fi; }
