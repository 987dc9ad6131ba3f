#!/usr/bin/env bash
# Runs a libFuzzer campaign: scripts/fuzz.sh TARGET SECONDS [extra libFuzzer flags]
# TARGET: scene | mesh | cli | image | pipeline (fuzz/fuzz_TARGET.cpp). Builds the fuzz build
# (clang-15, ASan + UBSan, folder $FUZZ_BUILD_DIR, default build-fuzz) if needed, then fuzzes
# at low priority (nice) with the seed corpus fuzz/corpus/TARGET read-only and new inputs
# in $FUZZ_BUILD_DIR/fuzz/campaign_TARGET. A crash, leak, UBSan report or hang is written to
# $FUZZ_BUILD_DIR/fuzz/artifacts_TARGET/; copy it into fuzz/corpus/TARGET once fixed (the
# ctest run of the fuzz build replays the corpus). Prints executions and coverage at the end;
# the whole log is in $FUZZ_BUILD_DIR/fuzz/campaign_TARGET.log.
set -euo pipefail
cd "$(dirname "$0")/.."
if [ $# -lt 2 ]; then
  echo "usage: $0 TARGET SECONDS [libFuzzer flags]   (TARGET: scene mesh cli image pipeline)" >&2
  exit 2
fi
target=$1 seconds=$2
shift 2
case "$target" in scene|mesh|cli|image|pipeline) ;; *) echo "$0: unknown target '$target'" >&2; exit 2;; esac
B=${FUZZ_BUILD_DIR:-build-fuzz}
if [ ! -f "$B/build.ninja" ]; then
  cmake -S . -B "$B" -G Ninja -DCMAKE_CXX_COMPILER=clang++-15 -DCMAKE_BUILD_TYPE=RelWithDebInfo \
    -DTEGEL_FUZZ=ON -DTEGEL_BUILD_TESTS=OFF -DTEGEL_BUILD_BENCH=OFF
fi
cmake --build "$B" --target "fuzz_$target"
work="$B/fuzz/campaign_$target" art="$B/fuzz/artifacts_$target"
mkdir -p "$work" "$art"
seeds=(fuzz/corpus/"$target")
[ "$target" = pipeline ] && seeds+=(fuzz/corpus/scene)
dict=()
[ -f "fuzz/$target.dict" ] && dict=(-dict="fuzz/$target.dict")
log="$B/fuzz/campaign_$target.log"
start=$(date +%s)
set +e
ASAN_OPTIONS=detect_leaks=1 UBSAN_OPTIONS=print_stacktrace=1 LSAN_OPTIONS=suppressions=$PWD/fuzz/lsan.supp \
  nice -n 10 "$B/fuzz/fuzz_$target" -max_total_time="$seconds" -timeout=10 -rss_limit_mb=2048 -max_len=16384 \
  -print_final_stats=1 -artifact_prefix="$art/" "${dict[@]}" "$@" "$work" "${seeds[@]}" >"$log" 2>&1
rc=$?
set -e
end=$(date +%s)
echo "fuzz_$target: exit $rc after $((end - start)) s (log $log)"
grep -E "^#[0-9]+.*(DONE|INITED)" "$log" | tail -2 || true
grep -E "stat::number_of_executed_units|stat::peak_rss_mb|stat::new_units_added" "$log" || true
ls "$art" 2>/dev/null | sed 's/^/finding: /'
exit $rc
