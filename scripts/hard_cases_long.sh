#!/usr/bin/env bash
# The --long variant of the hard-case suite (docs/hard-cases.md): the full counts of
# the catalogue (docs/hard-cases.md "Long variant": 10^6 rays per configuration, 100 camera views, 1,000
# triangulations). Usage: scripts/hard_cases_long.sh [BUILD_DIR] [--known-bugs]
# With --known-bugs the tests skipped for known bugs run too (HC_RUN_KNOWN_BUGS=1).
# Prints every "[measured]" line; the full log goes to BUILD_DIR/hard_cases_long.log.
set -uo pipefail
cd "$(dirname "$0")/.."
build=${1:-build}
[[ "${2:-}" == "--known-bugs" ]] && export HC_RUN_KNOWN_BUGS=1
export TEGEL_HARD_CASES_LONG=1
log="$build/hard_cases_long.log"
: > "$log"
status=0
for t in "$build"/tests/test_watertight "$build"/tests/test_bvh_traversal "$build"/tests/test_shadow_rays \
         "$build"/tests/test_grazing_fresnel "$build"/tests/test_raster_cases "$build"/tests/test_inputs; do
  start=$(date +%s)
  "$t" >> "$log" 2>&1 || status=1
  echo "$(basename "$t"): $(( $(date +%s) - start )) s" | tee -a "$log"
done
grep -E "^\[measured\]|FAILED|SKIPPED" "$log" | sort -u
exit $status
