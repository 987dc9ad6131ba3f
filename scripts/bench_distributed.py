#!/usr/bin/env python3
"""Distributed rendering benchmark (docs/distributed.md): one process with T threads against
N ranks of T/N threads each, on the same cores, for a still frame in tiles mode and an
animation in frames mode. Prints a Markdown table (with the commit and the machine's load).

    scripts/bench_distributed.py [--tegel build/tegel] [--reps 3] [--ranks 2] [--threads 2]

Per configuration and repetition it runs the whole command (start-up, load, prepare, render,
write) and reads its --stats file. Columns:
  wall      median wall-clock time of the whole command (mpirun's start included)
  frame     median time per frame: the frame's render time on rank 0 (tiles: from the first
            tile dealt to the last pixel block received) or, for an animation, the render
            phase of the whole sequence divided by the frames (from the first frame dealt to
            the last one finished)
  prepare   rank 0's load + prepare (replicated: every rank builds the same BVH / bins)
  moved     bytes moved between the ranks (scene broadcast + pixel blocks, or frame requests)
  eff.      efficiency: the one-process time over the N-rank time, on the same cores
            (1.0: distribution costs nothing; for `frame` and for `wall`)
"""
import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time

CASES = [
    # name, scene, extra flags, distributed mode
    ("terrain 1920x1080 ray", "scenes/terrain.json", ["--backend", "ray", "--width", "1920", "--height", "1080"], "tiles"),
    ("terrain 1920x1080 raster", "scenes/terrain.json", ["--backend", "raster", "--width", "1920", "--height", "1080"],
     "tiles"),
    ("orbit 16 frames 320x180 ray", "scenes/orbit.json", [], "frames"),
    # an animation in tiles mode: the prepare is paid once, every frame split across the ranks
    ("orbit 16 frames 1280x720 ray", "scenes/orbit.json", ["--width", "1280", "--height", "720"], "tiles"),
]


def mpi_env():
    env = dict(os.environ)
    env.update({"OMPI_ALLOW_RUN_AS_ROOT": "1", "OMPI_ALLOW_RUN_AS_ROOT_CONFIRM": "1",
                "OMPI_MCA_btl": "self,vader", "OMPI_MCA_btl_vader_single_copy_mechanism": "none",
                "OMPI_MCA_rmaps_base_oversubscribe": "1", "OMPI_MCA_hwloc_base_binding_policy": "none"})
    return env


def run(cmd, env):
    t0 = time.monotonic()
    subprocess.run(cmd, check=True, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    return time.monotonic() - t0


def measure(tegel, scene, flags, ranks, threads, mode, reps, env):
    walls, frames, prepares, moved = [], [], [], []
    with tempfile.TemporaryDirectory() as d:
        for _ in range(reps):
            out = os.path.join(d, "out.png")
            stats = os.path.join(d, "stats.json")
            cmd = [tegel, "render", scene, "-o", out, "--threads", str(threads), "--stats", stats, "-q"] + flags
            if ranks > 1:
                cmd = ["mpirun", "-n", str(ranks)] + cmd + ["--distributed", mode]
            walls.append(run(cmd, env))
            s = json.load(open(stats))
            n = len(s["frames"]) if "frames" in s else 1
            if "frames" in s:
                # the sequence's render phase: the sum of frame render times over ranks is CPU-like;
                # the wall-clock render phase is total minus load and prepare
                frames.append((s["seconds"]["total"] - s["seconds"]["load"] - s["seconds"]["prepare"]) / n)
            else:
                frames.append(s["seconds"]["render"])
            prepares.append(s["seconds"]["load"] + s["seconds"]["prepare"])
            moved.append(s.get("distributed", {}).get("bytes_moved", 0))
            for f in os.listdir(d):
                os.remove(os.path.join(d, f))
    return {"wall": statistics.median(walls), "frame": statistics.median(frames),
            "prepare": statistics.median(prepares), "moved": statistics.median(moved)}


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--tegel", default="build/tegel")
    ap.add_argument("--reps", type=int, default=3)
    ap.add_argument("--ranks", type=int, default=2)
    ap.add_argument("--threads", type=int, default=2, help="threads of the one process (split across the ranks)")
    a = ap.parse_args()
    env = mpi_env()
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True).stdout.strip()
    load0 = os.getloadavg()[0]
    rows = []
    for name, scene, flags, mode in CASES:
        one = measure(a.tegel, scene, flags, 1, a.threads, mode, a.reps, env)
        many = measure(a.tegel, scene, flags, a.ranks, max(1, a.threads // a.ranks), mode, a.reps, env)
        rows.append((name, mode, one, many))
        print(f"{name}: {one} | {many}", file=sys.stderr)
    load1 = os.getloadavg()[0]
    print(f"Commit {commit}, {os.cpu_count()} CPUs, load average {load0:.1f} before and {load1:.1f} after, "
          f"median of {a.reps} runs; 1 x {a.threads} = one process of {a.threads} threads, "
          f"{a.ranks} x {max(1, a.threads // a.ranks)} = `mpirun -n {a.ranks}` with "
          f"{max(1, a.threads // a.ranks)} thread(s) per rank.\n")
    print("| case | mode | config | wall s | frame s | load+prepare s | bytes moved | eff. frame | eff. wall |")
    print("|---|---|---|---:|---:|---:|---:|---:|---:|")
    for name, mode, one, many in rows:
        print(f"| {name} | - | 1 x {a.threads} | {one['wall']:.2f} | {one['frame']:.3f} | {one['prepare']:.2f} | 0 | 1 | 1 |")
        print(f"| {name} | {mode} | {a.ranks} x {max(1, a.threads // a.ranks)} | {many['wall']:.2f} | "
              f"{many['frame']:.3f} | {many['prepare']:.2f} | {many['moved'] / 1e6:.1f} MB | "
              f"{one['frame'] / many['frame']:.2f} | {one['wall'] / many['wall']:.2f} |")


if __name__ == "__main__":
    main()
