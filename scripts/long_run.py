#!/usr/bin/env python3
"""Long-run check (docs/reliability.md): renders an N-frame animation at a small size and
samples the process's resident memory (VmRSS) and open file descriptors at frame 100 and at
the last frame. Usage: scripts/long_run.py [--frames N] [--resume] [--tegel build/tegel]
Frames are counted from the manifest (--resume) or from the staged temporaries."""
import argparse, json, os, subprocess, sys, tempfile, time

ap = argparse.ArgumentParser()
ap.add_argument("--frames", type=int, default=10000)
ap.add_argument("--resume", action="store_true")
ap.add_argument("--tegel", default=os.path.join(os.path.dirname(__file__), "..", "build", "tegel"))
ap.add_argument("--size", type=int, default=32)
args = ap.parse_args()

d = tempfile.mkdtemp(prefix="tegel_long_run_")
n = args.frames
scene = {"version": 1, "camera": {"eye": [0, 0.5, 3], "target": [0, 0, 0], "up": [0, 1, 0], "fov_y": 40},
         "image": {"width": args.size, "height": args.size}, "render": {"backend": "ray"},
         "lights": [{"type": "point", "position": [2, 2, 2], "intensity": 1, "shadows": True}],
         "materials": {"m": {"diffuse": [1, 0.5, 0.2]}},
         "objects": [{"type": "sphere", "center": [0, 0, 0], "radius": 1, "material": "m"},
                     {"type": "quad", "material": "m", "corners": [[-5, -1, -5], [-5, -1, 5], [5, -1, 5], [5, -1, -5]]}],
         "animation": {"frames": n, "keys": [{"frame": 0, "eye": [0, 0.5, 3], "target": [0, 0, 0]},
                                             {"frame": n - 1, "eye": [3, 0.5, 0], "target": [0, 0, 0]}]}}
sp = os.path.join(d, "anim.json")
json.dump(scene, open(sp, "w"))
out = os.path.join(d, "f_%05d.png")
cmd = [args.tegel, "render", "-q", sp, "-o", out, "--threads", "2"] + (["--resume"] if args.resume else [])
manifest = os.path.join(d, ".f_#.png.tegel-resume")
t0 = time.time()
p = subprocess.Popen(cmd)

def frames_done():
    if args.resume:
        try:
            with open(manifest, "rb") as f:
                return max(0, sum(1 for _ in f) - 1)
        except OSError:
            return 0
    return sum(1 for e in os.scandir(d) if ".tmp" in e.name)

def sample():
    st = open(f"/proc/{p.pid}/status").read()
    rss = next(int(l.split()[1]) for l in st.splitlines() if l.startswith("VmRSS:"))
    fds = len(os.listdir(f"/proc/{p.pid}/fd"))
    return rss, fds

samples = {}
marks = [100, n - 1]
while p.poll() is None:
    try:
        k = frames_done()
        for m in marks:
            if m not in samples and k >= m:
                samples[m] = (k,) + sample()
        if k > 0:
            samples["last"] = (k,) + sample()  # the latest before the exit, if the mark is missed
    except (OSError, StopIteration) as e:  # the process ended between the poll and the sample
        print("long_run: sample failed:", e, file=sys.stderr)
    time.sleep(0.02)
rc = p.wait()
print(json.dumps({"frames": n, "resume": args.resume, "exit": rc, "seconds": round(time.time() - t0, 1),
                  "samples": {str(m): {"frames_done": v[0], "rss_kb": v[1], "fds": v[2]} for m, v in samples.items()}}))
subprocess.run(["rm", "-rf", d])
sys.exit(rc)
