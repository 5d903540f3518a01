#!/usr/bin/env bash
# Longer fuzzing runs than the test suite's bounded smoke run (45 s in ctest).
# usage: ./run fuzz [SECONDS]   (default 600 s per target)
# Targets: ifc (STEP reader + IFC import, tests/fuzz/ifc_fuzz.cc). Crashes are written to
# build/fuzz/<target>/artifacts/; the corpus grows in build/fuzz/<target>/corpus/.
set -euo pipefail
cd "$(dirname "$0")/.."
BUILD=${REBARCELL_BUILD_DIR:-build}
secs=${1:-600}
shared=${REBARCELL_SHARED_DIR:-$PWD/../shared}
tests/fuzz/build_and_run.sh "$PWD" "$BUILD/fuzz/ifc" "$shared/data/ifc" "$secs"
