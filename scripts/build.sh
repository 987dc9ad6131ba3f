#!/usr/bin/env bash
# Configures and builds tegel (Release) into ./build. Extra arguments go to cmake configure,
# e.g. scripts/build.sh -DTEGEL_SANITIZE=ON -DCMAKE_BUILD_TYPE=Debug
# BUILD_DIR: the build folder (default build). TARGETS: build only these targets (a
# space-separated list, e.g. TARGETS="tegel test_batch"; default all).
set -euo pipefail
cd "$(dirname "$0")/.."
BUILD_DIR=${BUILD_DIR:-build}
cmake -S . -B "$BUILD_DIR" -G Ninja -DCMAKE_BUILD_TYPE=Release "$@"
if [ -n "${TARGETS:-}" ]; then
  # shellcheck disable=SC2086  # a word list on purpose
  cmake --build "$BUILD_DIR" -j"$(nproc)" --target $TARGETS
else
  cmake --build "$BUILD_DIR" -j"$(nproc)"
fi
