#!/usr/bin/env bash
# cmake --install of this build into a fresh prefix: crumble runs from
# PREFIX/bin and finds its benchmark scenes (and their beds) in
# PREFIX/share/crumble, and a project outside the tree builds against the
# package with find_package(crumble) and crumble::io.
#   install_test.sh BUILD_DIR CONSUMER_SOURCE_DIR CXX_COMPILER SOURCE_DIR BUILD_TYPE
set -u
build=$1 consumer=$2 cxx=$3 src=$4 type=$5
. "$src/tests/lib.sh"

cmake --install "$build" --prefix "$work/prefix" > "$work/install.log" 2>&1
check "cmake --install succeeds" '[ $? -eq 0 ]'
check "crumble is installed in PREFIX/bin" '[ -x "$work/prefix/bin/crumble" ]'
check "the package config is installed" '[ -n "$(find "$work/prefix" -name crumbleConfig.cmake)" ]'
# Debug information and assertions name source files; a Release binary must not.
if [ "$type" = Release ]; then
  check "the source path is not compiled into crumble" '! grep -qF "$src" "$work/prefix/bin/crumble"'
fi
check "the headers are installed" '[ -f "$work/prefix/include/crumble/io/scene.hpp" ] && [ -f "$work/prefix/include/crumble/engine/simulation/simulation.hpp" ]'

# From a folder with no scenes/ in it, so the installed copies are the ones found.
mkdir "$work/elsewhere"
(cd "$work/elsewhere" && "$work/prefix/bin/crumble" bench --scene dense-15 --scene bed-27000 \
  --threads 1 --steps 1 --warmup 0 --repeats 1 > "$work/bench.out" 2> "$work/bench.err")
check "installed crumble bench finds its scenes and beds" '[ $? -eq 0 ] && grep -q "^bed-27000 *27000 " "$work/bench.out"'

cmake -S "$consumer" -B "$work/consumer" -DCMAKE_BUILD_TYPE=Release -DCMAKE_CXX_COMPILER="$cxx" \
  -DCMAKE_PREFIX_PATH="$work/prefix" > "$work/consumer.log" 2>&1 &&
  cmake --build "$work/consumer" >> "$work/consumer.log" 2>&1
rc=$?
check "a project outside the tree builds with find_package(crumble) and crumble::io" '[ $rc -eq 0 ]'
[ $rc -eq 0 ] || tail -20 "$work/consumer.log"
"$work/consumer/consumer" > "$work/consumer.out"
check "the consumer runs a scene: v_z = -g t after 1 ms of free fall" 'python3 -c "import sys; w = open(sys.argv[1]).read().split(); sys.exit(0 if w[1] == \"1\" and abs(float(w[5]) + 9.81e-3) < 1e-12 else 1)" "$work/consumer.out"'

site=$(find "$work/prefix/lib" -path "*/dist-packages/crumble/__init__.py" | head -1)
check "the Python package is installed under lib/python3.X/dist-packages" '[ -n "$site" ]'
check "and imports from there" 'PYTHONPATH="$(dirname "$(dirname "$site")")" python3 -c "import crumble, sys; sys.exit(0 if crumble.__file__.startswith(sys.argv[1]) and crumble.read_series else 1)" "$work/prefix"'

[ $fail -eq 0 ] && echo "install: all checks passed"
exit $fail
