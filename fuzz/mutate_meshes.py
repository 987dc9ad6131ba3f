#!/usr/bin/env python3
"""Mutates a tetrahedron OBJ and PLY (bytes, tokens, truncation, repetition) into caseNNN.obj/.ply
and a scene per case (caseNNN_obj.json ...) in the current folder: python3 fuzz/mutate_meshes.py SEED COUNT,
then render each with `timeout -s KILL 10 tegel render caseNNN_ply.json -o out.png`. The sweep of
issue 22 (seed 1, 40 cases) that found the PLY hangs, crashes and aborts of tests/data/hostile_meshes."""
import random, os, sys
random.seed(int(sys.argv[1]) if len(sys.argv) > 1 else 1)
OBJ = "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n"
PLY = ("ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\nproperty float z\n"
       "element face 4\nproperty list uchar int vertex_indices\nend_header\n"
       "0 0 0\n1 0 0\n0 1 0\n0 0 1\n3 0 2 1\n3 0 1 3\n3 0 3 2\n3 1 2 3\n")
def mutate(s):
    b = bytearray(s.encode("latin1"))
    if len(b) < 2: return bytes(b) + b"v 0 0 0\n"
    k = random.choice(["byte", "token", "trunc", "repeat", "multi"])
    if k == "byte":
        for _ in range(random.randint(1, 4)):
            b[random.randrange(len(b))] = random.randrange(256)
    elif k == "token":
        toks = s.split(" ")
        i = random.randrange(len(toks))
        toks[i] = random.choice(["-1", "0", "4294967295", "99999999999", "nan", "1e999", "", "f", "v", "end_heade", "list", "-2147483648", "3 3 3 3 3"])
        b = bytearray(" ".join(toks).encode("latin1"))
    elif k == "trunc":
        b = b[:random.randrange(len(b))]
    elif k == "repeat":
        i = random.randrange(len(b)); j = min(len(b), i + random.randint(1, 20))
        b = b[:j] + b[i:j] * random.randint(2, 50) + b[j:]
    else:
        for _ in range(3): b = bytearray(mutate(b.decode("latin1")))
    return bytes(b)
n = int(sys.argv[2]) if len(sys.argv) > 2 else 40
for i in range(n):
    for ext, base in (("obj", OBJ), ("ply", PLY)):
        with open(f"case{i:03d}.{ext}", "wb") as f: f.write(mutate(base))
        with open(f"case{i:03d}_{ext}.json", "w") as f:
            f.write('{"version":1,"camera":{"eye":[2,2,3],"target":[0,0,0],"up":[0,1,0],"fov_y":40},'
                    '"image":{"width":32,"height":32},"lights":[{"type":"point","position":[3,3,3],"intensity":1}],'
                    '"materials":{"m":{"diffuse":[0.8,0.8,0.8]}},'
                    f'"objects":[{{"type":"mesh","file":"case{i:03d}.{ext}","material":"m"}}]}}')
