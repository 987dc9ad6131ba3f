#!/usr/bin/env bash
# Distributed rendering checks (ctest label mpi, tests/mpi/CMakeLists.txt):
#   mpi_check.sh TEGEL SOURCE_DIR CASE
# CASE: identical-<backend> | frames | auto | commands | kill | throw | badinput
# Images are written as EXR (linear float) and compared pixel for pixel with one process's
# (idiff -fail 0: any difference fails; the files differ anyway in their capDate).
set -uo pipefail
TEGEL=$1
SRC=$2
CASE=$3
cd "$SRC" || exit 1
WORK=$(mktemp -d "${TMPDIR:-/tmp}/tegel-mpi.XXXXXX")
trap 'rm -rf "$WORK"' EXIT

# Open MPI in a container, as root, on 2 cores: more ranks than cores, no core binding,
# shared memory between the ranks (no network interfaces probed); single copy needs ptrace
# rights a container may not give.
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
export OMPI_MCA_btl=self,vader OMPI_MCA_btl_vader_single_copy_mechanism=none
export OMPI_MCA_rmaps_base_oversubscribe=1 OMPI_MCA_hwloc_base_binding_policy=none
export TEGEL_MPI_TIMEOUT=${TEGEL_MPI_TIMEOUT:-60}
MPIRUN=(mpirun --oversubscribe -n)

fail() { echo "FAIL: $*"; exit 1; }
same() { idiff -fail 0 -warn 0 -q "$1" "$2" >/dev/null; }

# one process against N ranks, tiles mode: the image and the cost heatmap (ray tracers)
identical() {  # backend ranks spp tile [extra flags...]
  local b=$1 n=$2 spp=$3 tile=$4; shift 4
  local heat=()
  [ "$b" != raster ] && heat=(--heatmap "$WORK/h.png" --heatmap-mode cost)
  local w=72 h=52  # 20 tiles of 16; of 64, 12 tiles at 200x130
  [ "$tile" -ge 64 ] && w=200 h=130
  local common=(--backend "$b" --spp "$spp" --tile "$tile" --width $w --height $h -q "$@")
  "$TEGEL" render scenes/quick.json -o "$WORK/one.exr" "${common[@]}" --threads 2 \
    ${heat[@]+"${heat[@]/h.png/h1.png}"} || fail "one process: exit $?"
  "${MPIRUN[@]}" "$n" "$TEGEL" render scenes/quick.json -o "$WORK/dist.exr" "${common[@]}" --threads 1 \
    --distributed tiles ${heat[@]+"${heat[@]/h.png/hn.png}"} || fail "$n ranks: exit $?"
  same "$WORK/one.exr" "$WORK/dist.exr" || fail "$b spp $spp tile $tile $*: $n ranks differ from one process"
  if [ ${#heat[@]} -gt 0 ]; then
    same "$WORK/h1.png" "$WORK/hn.png" || fail "$b: the cost heatmap of $n ranks differs"
  fi
  echo "ok: $b, $n ranks, spp $spp, tile $tile $*"
}

case $CASE in
  identical-*)
    b=${CASE#identical-}
    identical "$b" 2 1 16
    identical "$b" 3 4 64
    identical "$b" 3 1 64 --crop 10,7,40,30 --tile-order morton
    ;;
  frames)
    # orbit.json reads an OBJ (assimp): the other ranks replay it from rank 0's bytes
    mkdir -p "$WORK/a" "$WORK/b"
    "$TEGEL" render scenes/orbit.json -o "$WORK/a/f.exr" --frames 2-8 --width 64 --height 36 -q ||
      fail "one process: exit $?"
    "${MPIRUN[@]}" 3 "$TEGEL" render scenes/orbit.json -o "$WORK/b/f.exr" --frames 2-8 --width 64 --height 36 -q \
      --distributed frames --stats "$WORK/b/stats.json" --trace "$WORK/b/trace.json" || fail "3 ranks: exit $?"
    for f in "$WORK"/a/f_*.exr; do same "$f" "$WORK/b/$(basename "$f")" || fail "frame $(basename "$f") differs"; done
    [ "$(ls "$WORK"/b/f_*.exr | wc -l)" = 7 ] || fail "not 7 frames: $(ls "$WORK/b")"
    [ -z "$(ls -A "$WORK/b" | grep '\.tmp')" ] || fail "temporaries left: $(ls -A "$WORK/b")"
    python3 - "$WORK/b/stats.json" "$WORK/b/trace.json" <<'PY' || fail "stats or trace"
import json, sys
s = json.load(open(sys.argv[1]))
d = s["distributed"]
assert d["mode"] == "frames" and d["ranks"] == 3, d
assert sum(r["frames"] for r in d["per_rank"]) == 7, d["per_rank"]
assert sorted(f["frame"] for f in s["frames"]) == list(range(2, 9)), s["frames"]
t = json.load(open(sys.argv[2]))
pids = {e["pid"] for e in t["traceEvents"]}
assert pids == {1, 2, 3}, pids
PY
    # the same animation in tiles mode: ranks join the frames as they are ready
    mkdir -p "$WORK/c"
    "${MPIRUN[@]}" 2 "$TEGEL" render scenes/orbit.json -o "$WORK/c/f.exr" --frames 2-8 --width 64 --height 36 -q \
      --tile 16 --distributed tiles || fail "2 ranks, tiles: exit $?"
    for f in "$WORK"/a/f_*.exr; do same "$f" "$WORK/c/$(basename "$f")" || fail "tiles: frame $(basename "$f") differs"; done
    echo "ok: frames mode, 3 ranks, and tiles mode, 2 ranks: 7 frames identical"
    ;;
  auto)
    # a still: tiles; 6 frames on 2 ranks: frames
    "${MPIRUN[@]}" 2 "$TEGEL" render scenes/quick.json -o "$WORK/s.png" --width 40 --height 30 -q \
      --stats "$WORK/s.json" || fail "still: exit $?"
    mkdir -p "$WORK/o"
    "${MPIRUN[@]}" 2 "$TEGEL" render scenes/orbit.json -o "$WORK/o/f.png" --frames 0-5 --width 40 --height 30 -q \
      --stats "$WORK/o/s.json" || fail "animation: exit $?"
    python3 -c "
import json, sys
a = json.load(open('$WORK/s.json'))['distributed']['mode']
b = json.load(open('$WORK/o/s.json'))['distributed']['mode']
assert (a, b) == ('tiles', 'frames'), (a, b)" || fail "auto picked the wrong mode"
    echo "ok: auto"
    ;;
  commands)
    # bench: the configurations dealt across 2 ranks, reported in order by rank 0
    "${MPIRUN[@]}" 2 "$TEGEL" bench scenes/quick.json --backend all --reps 1 --warmup 0 --json --width 32 \
      --height 24 >"$WORK/bench.json" || fail "bench: exit $?"
    python3 -c "
import json
b = json.load(open('$WORK/bench.json'))
assert b['ranks'] == 2, b.get('ranks')
assert [r['backend'] for r in b['results']] == ['raster', 'ray', 'reference'], [r['backend'] for r in b['results']]" ||
      fail "bench results"
    # sweep: the points dealt across 2 ranks score as in one process (the same images)
    common=(scenes/quick.json --axis spp=1,2 --reps 1 --truth-spp 8 --width 48 --height 32 --no-plot --no-maps -q)
    "$TEGEL" sweep "${common[@]}" --out "$WORK/s1" || fail "sweep, one process: exit $?"
    "${MPIRUN[@]}" 2 "$TEGEL" sweep "${common[@]}" --out "$WORK/s2" || fail "sweep, 2 ranks: exit $?"
    python3 -c "
import json
a, b = (json.load(open('$WORK/' + d + '/results.json'))['points'] for d in ('s1', 's2'))
fa = [(p['label'], p['flip_mean']) for p in a]
fb = [(p['label'], p['flip_mean']) for p in b]
assert fa == fb and len(fa) == 2, (fa, fb)  # spp=1 is the base point, spp=2" || fail "sweep scores differ"
    echo "ok: bench and sweep under mpirun"
    ;;
  kill | throw)
    # rank 1 fails at the start of its first frame (kill: SIGKILL, no handler runs on it)
    mode=$CASE
    for dm in tiles frames; do
      out="$WORK/$dm"
      mkdir -p "$out"
      start=$(date +%s)
      "${MPIRUN[@]}" 3 -x TEGEL_TEST_FAIL_RANK=1 -x TEGEL_TEST_FAIL_MODE=$mode "$TEGEL" render scenes/orbit.json \
        -o "$out/f.png" --frames 0-3 --width 160 --height 90 --distributed $dm --stats "$out/s.json" \
        >"$WORK/log" 2>&1
      rc=$?
      took=$(($(date +%s) - start))
      cat "$WORK/log"
      [ $rc -ne 0 ] || fail "$mode/$dm: exit 0"
      [ $took -le 40 ] || fail "$mode/$dm: took $took s"
      [ -z "$(ls -A "$out")" ] || fail "$mode/$dm: files left: $(ls -A "$out")"
      if [ "$mode" = throw ]; then
        [ $rc -eq 1 ] || fail "throw/$dm: exit $rc, not 1"
        [ "$(grep -c 'rank 1 (pid [0-9]*) failed: internal error: TEGEL_TEST_FAIL_RANK' "$WORK/log")" = 1 ] ||
          fail "throw/$dm: rank 0's message (once) is missing"
      else
        grep -q "process rank 1 .*signal 9" "$WORK/log" || fail "kill/$dm: mpirun does not name rank 1 and the signal"
      fi
      echo "ok: $mode/$dm: exit $rc in $took s, no files"
    done
    ;;
  badinput)
    mkdir -p "$WORK/o"
    "${MPIRUN[@]}" 3 "$TEGEL" render scenes/missing.json -o "$WORK/o/a.png" >"$WORK/log" 2>&1
    rc=$?
    cat "$WORK/log"
    [ $rc -eq 2 ] || fail "missing scene: exit $rc, not 2"
    [ "$(grep -c 'tegel render: error: scenes/missing.json: scene file not found' "$WORK/log")" = 1 ] ||
      fail "the message is not there exactly once"
    [ "$(grep -c 'tegel' "$WORK/log")" = 1 ] || fail "more than one tegel message"
    sed 's|meshes/bunny.obj|meshes/nope.ply|' scenes/bunny.json >"$WORK/bad.json"
    "${MPIRUN[@]}" 2 "$TEGEL" render "$WORK/bad.json" -o "$WORK/o/a.png" --distributed frames >"$WORK/log" 2>&1
    rc=$?
    cat "$WORK/log"
    [ $rc -eq 2 ] || fail "bad scene: exit $rc, not 2"
    [ "$(grep -c 'tegel render: error:' "$WORK/log")" = 1 ] || fail "bad scene: not one message"
    [ -z "$(ls -A "$WORK/o")" ] || fail "files left: $(ls -A "$WORK/o")"
    echo "ok: bad input"
    ;;
  *)
    fail "unknown case $CASE"
    ;;
esac
