#!/usr/bin/env bash
# Configures and builds tegel (Release) into ./build. Extra arguments go to cmake configure,
# e.g. scripts/build.sh -DTEGEL_SANITIZE=ON -DCMAKE_BUILD_TYPE=Debug
set -euo pipefail
cd "$(dirname "$0")/.."
BUILD_DIR=${BUILD_DIR:-build}
cmake -S . -B "$BUILD_DIR" -G Ninja -DCMAKE_BUILD_TYPE=Release "$@"
cmake --build "$BUILD_DIR" -j"$(nproc)"
