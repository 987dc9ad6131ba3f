#!/usr/bin/env bash
# The sanitizer stages of CI (docs/reliability.md): the whole suite under AddressSanitizer +
# UndefinedBehaviorSanitizer (build-asan), and the threaded tests (scheduler, determinism,
# batch, trace, resume) under ThreadSanitizer (build-tsan). Each sanitizer build makes only
# the targets its tests need (no benchmarks); ccache (found by CMakeLists.txt) keeps
# rebuilds short. Not yet part of .ci/run: its duration on the 2-core CI machine has not
# been measured against the 45-minute budget.
set -euo pipefail
cd "$(dirname "$0")/.."
t0=$(date +%s)
stage() { echo "== ci_sanitizers: $1 at $(( $(date +%s) - t0 )) s"; }
stage "asan+ubsan build"
# a UBSan report fails its test (halt_on_error); leaks are reported at exit (detect_leaks)
export ASAN_OPTIONS=detect_leaks=1:abort_on_error=1:detect_stack_use_after_return=0
export UBSAN_OPTIONS=halt_on_error=1:print_stacktrace=1
BUILD_DIR=build-asan bash scripts/build.sh -DTEGEL_SANITIZE=ON -DTEGEL_BUILD_BENCH=OFF
stage "asan+ubsan tests"
ctest --test-dir build-asan --output-on-failure -j2 -LE asan_slow

stage "tsan build"
# oneTBB's fork and join are annotated in core/scheduler.cpp (core/tsan.h); .ci/tsan.supp
# names the remaining TBB-internal hand-offs TSan cannot see (Debian's libtbb is not
# instrumented), each with its reason
BUILD_DIR=build-tsan TARGETS="tegel test_determinism test_batch test_trace test_resume" \
  bash scripts/build.sh -DTEGEL_TSAN=ON -DTEGEL_BUILD_BENCH=OFF
stage "tsan tests"
TSAN_OPTIONS="halt_on_error=1 second_deadlock_stack=1 suppressions=$PWD/.ci/tsan.supp" \
  ctest --test-dir build-tsan --output-on-failure -j2 -R "^(Backends/Determinism|BatchRender|BatchNames|StagedOutputs|Trace|Resume)\."
stage "done"
