#!/usr/bin/env bash
# The long differential run (issue 18, tests/test_differential.cpp): seeded random scenes
# rendered by the reference and compared with the ray backend (every effect) and the
# rasterizer (local lighting). Every disagreeing scene is saved as
# tests/data/differential/seed_N.json, where ctest's regression test runs it from then on.
#   scripts/differential_long.sh [COUNT [FIRST]]      (default 10000 scenes from seed 1)
# Needs a build (scripts/build.sh); BUILD_DIR picks another one.
set -euo pipefail
cd "$(dirname "$0")/.."
BUILD_DIR=${BUILD_DIR:-build}
count=${1:-10000}
first=${2:-1}
bin="$BUILD_DIR/tests/test_differential"
[ -x "$bin" ] || { echo "differential_long.sh: $bin not built (run scripts/build.sh)" >&2; exit 2; }
TEGEL_DIFF_COUNT=$count TEGEL_DIFF_FIRST=$first TEGEL_DIFF_SAVE=tests/data/differential \
  "$bin" --gtest_filter=Differential.RandomScenesAgreeWithTheReference | grep -E "^differential:|^seed|FAILED|OK \]"
