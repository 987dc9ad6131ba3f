#!/usr/bin/env bash
# Measures the results table of docs/benchmarking.md: `tegel bench` on the bundled scenes
# with every backend, then each peer comparison that is built (bench_embree,
# bench_llvmpipe_compare, bench_povray_compare, bench_tachyon_compare; each optional, skipped with a note when its
# package was not installed at configure time). Writes one Markdown file stamped with the
# commit (git rev-parse --short HEAD, "-dirty" with uncommitted changes to tracked files),
# the machine (lscpu model name, nproc) and the load average before and after. The peers'
# own tables are copied verbatim, so a change of their output format needs no change here.
#
# Usage: scripts/bench_report.sh [--quick] [--priority] [--build DIR] [--out FILE] [--update DOC]
#   --quick       fewer repetitions and smaller peer runs (minutes instead of tens of minutes
#                 on 2 cores); the file says which settings it used
#   --priority    run in a scheduler group of its own at nice -15 (Linux autogroup; needs
#                 root), so other work on a shared machine disturbs the timings less
#   --build DIR   the build folder (default: build)
#   --out FILE    the report (default: DIR/bench_report.md)
#   --update DOC  also replace the lines between "<!-- bench_report:begin -->" and
#                 "<!-- bench_report:end -->" in DOC (e.g. docs/benchmarking.md) with the report
# Exit status: 0 when every run that was attempted succeeded, 1 otherwise (the report
# still lists what ran), 2 for a usage error.
set -euo pipefail
cd "$(dirname "$0")/.."

orig_args=("$@")
quick=0
priority=0
build=build
out=""
update=""
usage() { sed -n '10,18p' "$0" | sed 's/^# \{0,1\}//'; }
while [ $# -gt 0 ]; do
  case "$1" in
    --quick) quick=1 ;;
    --priority) priority=1 ;;
    --build) [ $# -ge 2 ] || { echo "bench_report.sh: --build needs a folder" >&2; exit 2; }; build=$2; shift ;;
    --out) [ $# -ge 2 ] || { echo "bench_report.sh: --out needs a file" >&2; exit 2; }; out=$2; shift ;;
    --update) [ $# -ge 2 ] || { echo "bench_report.sh: --update needs a file" >&2; exit 2; }; update=$2; shift ;;
    -h|--help) usage; exit 0 ;;
    *) echo "bench_report.sh: unknown argument '$1'" >&2; usage >&2; exit 2 ;;
  esac
  shift
done
[ -n "$out" ] || out=$build/bench_report.md
tegel=$build/tegel
if [ ! -x "$tegel" ]; then
  echo "bench_report.sh: $tegel not found (build first: BUILD_DIR=$build bash scripts/build.sh)" >&2
  exit 2
fi
if [ -n "$update" ] && ! grep -q '^<!-- bench_report:begin -->$' "$update"; then
  echo "bench_report.sh: $update has no '<!-- bench_report:begin -->' line" >&2
  exit 2
fi

if [ "$quick" = 1 ]; then
  reps=3; warmup=1
  embree_args=(bunny --reps 2)
  llvmpipe_args=(5)
  povray_args=(--reps 1 --width 640 --height 360 scenes/whitted.json scenes/cornell.json scenes/bunny.json)
  tachyon_args=(--reps 1 --size 512)
else
  reps=5; warmup=1
  embree_args=(bunny terrain --reps 5)
  llvmpipe_args=(20)
  povray_args=(--reps 5 scenes/whitted.json scenes/cornell.json scenes/bunny.json scenes/shading.json)
  tachyon_args=(--reps 3)
fi

if [ "$priority" = 1 ] && [ -z "${TEGEL_BENCH_REPORT_PRIORITY:-}" ]; then
  # a new session gets its own autogroup; -15 ranks it above the other sessions' groups
  export TEGEL_BENCH_REPORT_PRIORITY=1
  exec setsid bash -c 'echo -15 > /proc/self/autogroup || exit 2; exec "$0" "$@"' "$0" "${orig_args[@]}"
fi

commit=$(git rev-parse --short HEAD)
git diff --quiet HEAD -- 2>/dev/null || commit="$commit-dirty"
cpu=$(lscpu | sed -n 's/^Model name: *//p' | head -n 1)
mhz=$(lscpu | sed -n 's/^CPU max MHz: *//p' | head -n 1)
cores=$(nproc)
load() { cut -d' ' -f1-3 /proc/loadavg; }
load_before=$(load)
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
status=0

# --- tegel bench on the bundled scenes -------------------------------------------------
# (orbit.json is the bunny scene animated; terrain's 1M triangles take the reference
# backend minutes per frame, so it runs the fast backends only)
for s in quick cornell whitted shading bunny terrain; do
  backends=all
  [ "$s" = terrain ] && backends=raster,ray
  echo "bench_report.sh: tegel bench scenes/$s.json --backend $backends --reps $reps" >&2
  if ! "$tegel" bench "scenes/$s.json" --backend "$backends" --reps "$reps" --warmup "$warmup" --json \
      >"$tmp/bench_$s.json" 2>"$tmp/bench_$s.err"; then
    echo "bench_report.sh: tegel bench scenes/$s.json failed:" >&2
    cat "$tmp/bench_$s.err" >&2
    status=1
  fi
done

# --- peers: each one's stdout verbatim ---------------------------------------------------
run_peer() {  # name, binary, args...
  local name=$1 bin=$2
  shift 2
  {
    echo
    echo "#### $name"
    echo
    if [ ! -x "$bin" ]; then
      echo "Not built in \`$build\` (its package was not found when CMake configured; see the guide)."
      return 0
    fi
    echo "\`${bin#"$build"/} $*\`:"
    echo
    echo '```'
  } >>"$tmp/peers.md"
  echo "bench_report.sh: $bin $*" >&2
  if "$bin" "$@" >"$tmp/peer.out" 2>"$tmp/peer.err"; then
    cat "$tmp/peer.out" >>"$tmp/peers.md"
  else
    local rc=$?
    cat "$tmp/peer.out" >>"$tmp/peers.md"
    echo "(exit status $rc; stderr:)" >>"$tmp/peers.md"
    tail -n 20 "$tmp/peer.err" >>"$tmp/peers.md"
    status=1
  fi
  echo '```' >>"$tmp/peers.md"
}
: >"$tmp/peers.md"
run_peer "Embree 3 (bench_embree)" "$build/bench/embree/bench_embree" "${embree_args[@]}"
run_peer "Mesa llvmpipe (bench_llvmpipe_compare)" "$build/bench/peers/bench_llvmpipe_compare" "${llvmpipe_args[@]}"
run_peer "POV-Ray 3.7 (bench_povray_compare)" "$build/bench/peers/bench_povray_compare" "${povray_args[@]}"
# Tachyon's own scenes ship in Debian's tachyon-doc package (or TACHYON_SCENES=DIR)
tachyon_scenes=${TACHYON_SCENES:-/usr/share/doc/tachyon/examples/scenes}
if [ -f "$tachyon_scenes/balls.dat" ]; then
  run_peer "Tachyon 0.99 (bench_tachyon_compare)" "$build/bench/peers/bench_tachyon_compare" "${tachyon_args[@]}" \
    "$tachyon_scenes/balls.dat" "$tachyon_scenes/820spheres.dat" "$tachyon_scenes/tetra.dat" "$tachyon_scenes/teapot.dat"
else
  printf '\n#### Tachyon 0.99 (bench_tachyon_compare)\n\nNot run: no Tachyon scenes in %s (install tachyon-doc or set TACHYON_SCENES).\n' \
    "$tachyon_scenes" >>"$tmp/peers.md"
fi
load_after=$(load)

# --- the report --------------------------------------------------------------------------
invocation="scripts/bench_report.sh"
[ "$quick" = 1 ] && invocation="$invocation --quick"
[ "$priority" = 1 ] && invocation="$invocation --priority"
{
  echo "Measured by \`$invocation\` at commit \`$commit\` on $cpu${mhz:+ (max ${mhz%.*} MHz)},"
  echo "$cores hardware threads (nproc), Release build; load average $load_before before and"
  echo "$load_after after the runs; \`tegel bench\`: medians of $reps timed runs after $warmup warm-up."
  echo
  echo "### \`tegel bench\`, bundled scenes, all hardware threads"
  echo
  python3 - "$tmp" quick cornell whitted shading bunny terrain <<'EOF'
import json, os, sys
tmp, scenes = sys.argv[1], sys.argv[2:]
print("| scene | backend | size | triangles | prepare [ms] | render [ms] median (min-max) | render CPU [ms] | Mrays/s | Mpixels/s |")
print("|---|---|---|---|---|---|---|---|---|")
def ms(v):
    v *= 1e3
    return f"{v:.3g}" if v < 100 else f"{v:.0f}"
for s in scenes:
    p = os.path.join(tmp, f"bench_{s}.json")
    try:
        doc = json.load(open(p))
    except (OSError, ValueError):
        print(f"| {s} | (failed: see the script's stderr) | | | | | | | |")
        continue
    for r in doc.get("results", []):
        sec, cpu, thr = r["seconds"], r.get("cpu_seconds", {}).get("render", {}), r.get("throughput", {})
        tris = r.get("triangles_in") or r.get("triangles", 0)
        rend = sec["render"]
        print(f"| {s} | {r['backend']} | {r['width']}x{r['height']} | {tris} | {ms(sec['prepare']['median'])} | "
              f"{ms(rend['median'])} ({ms(rend['min'])}-{ms(rend['max'])}) | "
              f"{ms(cpu['median']) if cpu else ''} | {thr.get('mrays_per_s', 0):.3g} | {thr.get('mpixels_per_s', 0):.3g} |")
    for k in doc.get("skipped", []):
        print(f"| {s} | {k.get('backend', '?')} | skipped: {k.get('reason', '')} | | | | | | |")
EOF
  echo
  echo "Triangles: the rasterizer's input triangles (spheres tessellated) for \`raster\`, the scene's"
  echo "for the ray tracers (spheres stay analytic). Render CPU: the CPU time of all threads during"
  echo "the frame. Mrays/s counts every ray (primary, shadow, reflection, refraction)."
  echo
  echo "### Peer comparisons (each tool's own output)"
  cat "$tmp/peers.md"
} >"$tmp/report.md"
mkdir -p "$(dirname "$out")"
cp "$tmp/report.md" "$out"
echo "bench_report.sh: wrote $out" >&2

if [ -n "$update" ]; then
  python3 - "$update" "$out" <<'EOF'
import sys
doc, rep = sys.argv[1], sys.argv[2]
lines = open(doc).read().split("\n")
b = lines.index("<!-- bench_report:begin -->")
e = lines.index("<!-- bench_report:end -->", b)
body = open(rep).read().rstrip("\n").split("\n")
open(doc, "w").write("\n".join(lines[:b + 1] + body + lines[e:]))
EOF
  echo "bench_report.sh: updated $update" >&2
fi
exit $status
