#!/usr/bin/env bash
# Installs tegel's build and run dependencies from Debian 12 packages (needs root or sudo).
set -euo pipefail
pkgs=(build-essential cmake ninja-build pkg-config git
      libtbb-dev libglm-dev libopenimageio-dev openimageio-tools libbenchmark-dev libgtest-dev
      nlohmann-json3-dev libcli11-dev libassimp-dev libhwy-dev python3 python3-matplotlib
      libopenmpi-dev openmpi-bin
      # tests: the FBX import test (assimp export), the Tachyon comparison
      assimp-utils tachyon-bin-nox
      # fuzzing (scripts/fuzz.sh): clang with libFuzzer
      clang-15 libfuzzer-15-dev)
missing=()
for p in "${pkgs[@]}"; do dpkg -s "$p" >/dev/null 2>&1 || missing+=("$p"); done
if [ ${#missing[@]} -gt 0 ]; then
  SUDO=""; [ "$(id -u)" -ne 0 ] && SUDO=sudo
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi
