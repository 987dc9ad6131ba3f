#!/usr/bin/env python3
"""Writes the import test corpus (tests/test_import.cpp, docs/scene-format.md) into a folder.

    scripts/gen_import_corpus.py OUT_DIR

Every file is made here from plain numbers (Python's json and struct only), so the corpus
needs nothing downloaded and its contents are known exactly:

  corpus.gltf + corpus.bin  glTF 2.0: two cameras (one with an aspect ratio), KHR_lights_punctual
                            directional, point and spot lights, a node hierarchy (a group node
                            with translation, rotation and scale, a nested child) placing one
                            cube mesh three times (instancing), a floor, a mirror sphere
                            (metallic 1, roughness 0) and a glass sphere
                            (KHR_materials_transmission 1, KHR_materials_ior 1.5)
  corpus.glb                the same scene as one binary glTF
  unmapped.gltf             a mesh with a morph target, a textured and emissive material and an
                            animation: what tegel cannot map (one warning per kind)
  corpus.obj + corpus.mtl   OBJ/MTL without camera or lights (automatic framing): matte (Ka),
                            shiny (Ks, Ns), mirror (illum 3), glass (illum 7, d, Ni) and
                            translucent (Tr) materials
  corpus.nff                NFF: viewpoint, background, two lights, materials, a sphere, a
                            polygon, a patch and a cone
"""
import base64
import json
import math
import os
import struct
import sys


def cube():
    """24 vertices (4 per face, flat normals), 12 counter-clockwise triangles, side 1."""
    pos, nrm, idx = [], [], []
    faces = [((1, 0, 0), (0, 1, 0), (0, 0, 1)), ((-1, 0, 0), (0, 0, 1), (0, 1, 0)),
             ((0, 1, 0), (0, 0, 1), (1, 0, 0)), ((0, -1, 0), (1, 0, 0), (0, 0, 1)),
             ((0, 0, 1), (1, 0, 0), (0, 1, 0)), ((0, 0, -1), (0, 1, 0), (1, 0, 0))]
    for n, u, v in faces:
        base = len(pos)
        for su, sv in ((-1, -1), (1, -1), (1, 1), (-1, 1)):
            pos.append(tuple(0.5 * n[k] + 0.5 * su * u[k] + 0.5 * sv * v[k] for k in range(3)))
            nrm.append(n)
        idx += [base, base + 1, base + 2, base, base + 2, base + 3]
    return pos, nrm, idx


def uv_sphere(rings=12, segments=18, r=0.5):
    pos, nrm, idx = [], [], []
    for i in range(rings + 1):
        th = math.pi * i / rings
        for j in range(segments + 1):
            ph = 2 * math.pi * j / segments
            n = (math.sin(th) * math.cos(ph), math.cos(th), math.sin(th) * math.sin(ph))
            pos.append(tuple(r * c for c in n))
            nrm.append(n)
    for i in range(rings):
        for j in range(segments):
            a = i * (segments + 1) + j
            b = a + segments + 1
            if i != 0:
                idx += [a, a + 1, b]
            if i != rings - 1:
                idx += [a + 1, b + 1, b]
    return pos, nrm, idx


def floor_quad(s=1.0):
    pos = [(-s, 0, -s), (-s, 0, s), (s, 0, s), (s, 0, -s)]
    return pos, [(0, 1, 0)] * 4, [0, 1, 2, 0, 2, 3]


def quat(axis, deg):
    a = math.radians(deg) / 2
    n = math.sqrt(sum(c * c for c in axis))
    return [axis[0] / n * math.sin(a), axis[1] / n * math.sin(a), axis[2] / n * math.sin(a), math.cos(a)]


class Buffer:
    def __init__(self):
        self.data = bytearray()
        self.views, self.accessors = [], []

    def add(self, values, comp, kind, target):
        while len(self.data) % 4:
            self.data += b"\0"
        fmt = {5126: "f", 5125: "I"}[comp]
        flat = [c for v in values for c in (v if isinstance(v, tuple) else (v,))]
        raw = struct.pack("<%d%s" % (len(flat), fmt), *flat)
        view = {"buffer": 0, "byteOffset": len(self.data), "byteLength": len(raw)}
        if target is not None:
            view["target"] = target
        self.views.append(view)
        self.data += raw
        acc = {"bufferView": len(self.views) - 1, "componentType": comp, "count": len(values), "type": kind}
        if kind == "SCALAR" and target is None:  # animation inputs carry their range
            acc["min"], acc["max"] = [min(values)], [max(values)]
        if kind == "VEC3":
            acc["min"] = [min(v[k] for v in values) for k in range(3)]
            acc["max"] = [max(v[k] for v in values) for k in range(3)]
        self.accessors.append(acc)
        return len(self.accessors) - 1

    def mesh(self, geom):
        pos, nrm, idx = geom
        return {"POSITION": self.add(pos, 5126, "VEC3", 34962), "NORMAL": self.add(nrm, 5126, "VEC3", 34962)}, \
            self.add(idx, 5125, "SCALAR", 34963)


def corpus_gltf():
    b = Buffer()
    cube_attr, cube_idx = b.mesh(cube())
    sph_attr, sph_idx = b.mesh(uv_sphere())
    flo_attr, flo_idx = b.mesh(floor_quad())
    materials = [
        {"name": "red_plastic", "pbrMetallicRoughness": {"baseColorFactor": [0.8, 0.15, 0.1, 1], "metallicFactor": 0.0,
                                                         "roughnessFactor": 0.5}},
        {"name": "mirror", "pbrMetallicRoughness": {"baseColorFactor": [0.9, 0.9, 0.9, 1], "metallicFactor": 1.0,
                                                    "roughnessFactor": 0.0}},
        {"name": "glass", "pbrMetallicRoughness": {"baseColorFactor": [1, 1, 1, 1], "metallicFactor": 0.0,
                                                   "roughnessFactor": 0.0},
         "extensions": {"KHR_materials_transmission": {"transmissionFactor": 1.0}, "KHR_materials_ior": {"ior": 1.5}}},
        {"name": "floor", "pbrMetallicRoughness": {"baseColorFactor": [0.6, 0.6, 0.55, 1], "metallicFactor": 0.0,
                                                   "roughnessFactor": 1.0}},
    ]
    meshes = [
        {"name": "cube", "primitives": [{"attributes": cube_attr, "indices": cube_idx, "material": 0}]},
        {"name": "mirror_ball", "primitives": [{"attributes": sph_attr, "indices": sph_idx, "material": 1}]},
        {"name": "glass_ball", "primitives": [{"attributes": sph_attr, "indices": sph_idx, "material": 2}]},
        {"name": "floor", "primitives": [{"attributes": flo_attr, "indices": flo_idx, "material": 3}]},
    ]
    nodes = [
        {"name": "main", "camera": 0, "translation": [0, 2.2, 7], "rotation": quat((1, 0, 0), -14)},
        {"name": "top", "camera": 1, "translation": [0, 9, 0], "rotation": quat((1, 0, 0), -90)},
        {"name": "sun", "extensions": {"KHR_lights_punctual": {"light": 0}},
         "rotation": quat((1, 0.3, 0), -60)},
        {"name": "bulb", "extensions": {"KHR_lights_punctual": {"light": 1}}, "translation": [3, 5, 4]},
        {"name": "spot", "extensions": {"KHR_lights_punctual": {"light": 2}}, "translation": [-3, 4, 2]},
        {"name": "floor", "mesh": 3, "scale": [6, 1, 6]},
        {"name": "group", "translation": [0, 0.5, -0.5], "rotation": quat((0, 1, 0), 30), "scale": [0.8, 0.8, 0.8],
         "children": [7, 8, 9]},
        {"name": "cube_a", "mesh": 0, "translation": [-1.5, 0.125, 0]},
        {"name": "cube_b", "mesh": 0, "translation": [1.5, 0.125, 0], "rotation": quat((0, 1, 0), 45)},
        {"name": "stack", "translation": [0, 1.0, 0], "children": [10]},
        {"name": "cube_c", "mesh": 0, "scale": [0.5, 0.5, 0.5], "rotation": quat((1, 1, 0), 35)},
        {"name": "ball_mirror", "mesh": 1, "translation": [-1.1, 0.5, 1.8]},
        {"name": "ball_glass", "mesh": 2, "translation": [1.0, 0.5, 2.0]},
    ]
    g = {
        "asset": {"version": "2.0", "generator": "tegel scripts/gen_import_corpus.py"},
        "extensionsUsed": ["KHR_lights_punctual", "KHR_materials_transmission", "KHR_materials_ior"],
        "extensions": {"KHR_lights_punctual": {"lights": [
            {"name": "sun", "type": "directional", "color": [1, 1, 1], "intensity": 0.7},
            {"name": "bulb", "type": "point", "color": [1, 0.9, 0.8], "intensity": 0.5},
            {"name": "spot", "type": "spot", "color": [1, 1, 1], "intensity": 0.2,
             "spot": {"innerConeAngle": 0.3, "outerConeAngle": 0.6}}]}},
        "scene": 0,
        "scenes": [{"nodes": [0, 1, 2, 3, 4, 5, 6, 11, 12]}],
        "nodes": nodes,
        "cameras": [{"name": "main", "type": "perspective",
                     "perspective": {"yfov": 0.7, "aspectRatio": 1.6, "znear": 0.1}},
                    {"name": "top", "type": "perspective", "perspective": {"yfov": 0.9, "znear": 0.1}}],
        "meshes": meshes,
        "materials": materials,
        "accessors": b.accessors,
        "bufferViews": b.views,
        "buffers": [{"byteLength": len(b.data), "uri": "corpus.bin"}],
    }
    return g, bytes(b.data)


def write_glb(path, g, data):
    g = json.loads(json.dumps(g))
    g["buffers"] = [{"byteLength": len(data)}]
    js = json.dumps(g, separators=(",", ":")).encode()
    js += b" " * (-len(js) % 4)
    bin_ = data + b"\0" * (-len(data) % 4)
    total = 12 + 8 + len(js) + 8 + len(bin_)
    with open(path, "wb") as f:
        f.write(struct.pack("<4sII", b"glTF", 2, total))
        f.write(struct.pack("<I4s", len(js), b"JSON") + js)
        f.write(struct.pack("<I4s", len(bin_), b"BIN\0") + bin_)


def unmapped_gltf():
    b = Buffer()
    attr, idx = b.mesh(cube())
    pos = cube()[0]
    morph = b.add([(0.0, 0.1 * p[1], 0.0) for p in pos], 5126, "VEC3", 34962)
    times = b.add([0.0, 1.0], 5126, "SCALAR", None)
    weights = b.add([0.0, 1.0], 5126, "SCALAR", None)
    uri = "data:application/octet-stream;base64," + base64.b64encode(bytes(b.data)).decode()
    return {
        "asset": {"version": "2.0", "generator": "tegel scripts/gen_import_corpus.py"},
        "scene": 0, "scenes": [{"nodes": [0]}],
        "nodes": [{"name": "morphing", "mesh": 0}],
        "meshes": [{"name": "morphing_cube", "weights": [0.0],
                    "primitives": [{"attributes": attr, "indices": idx, "material": 0, "targets": [{"POSITION": morph}]}]}],
        "materials": [{"name": "textured_glow", "emissiveFactor": [1, 0.5, 0],
                       "pbrMetallicRoughness": {"baseColorTexture": {"index": 0}, "metallicFactor": 0,
                                                "roughnessFactor": 0.5}}],
        "textures": [{"source": 0}],
        "images": [{"uri": "missing_texture.png"}],
        "animations": [{"channels": [{"sampler": 0, "target": {"node": 0, "path": "weights"}}],
                        "samplers": [{"input": times, "output": weights}]}],
        "accessors": b.accessors, "bufferViews": b.views,
        "buffers": [{"byteLength": len(b.data), "uri": uri}],
    }


MTL = """# tegel import corpus: one material per MTL mapping rule (docs/scene-format.md)
newmtl matte
Ka 1.0 1.0 1.0
Kd 0.7 0.7 0.65
Ks 0 0 0
illum 1

newmtl shiny
Kd 0.2 0.3 0.8
Ks 0.6 0.6 0.6
Ns 80
illum 2

newmtl mirror
Kd 0.05 0.05 0.05
Ks 0.9 0.9 0.9
Ns 200
illum 3

newmtl glass
Kd 0 0 0
Ks 0.2 0.2 0.2
Ns 120
d 0.1
Ni 1.45
illum 7

newmtl translucent
Kd 0.8 0.5 0.2
Tr 0.25
illum 2
"""


def obj_text():
    out = ["# tegel import corpus: no camera, no lights (automatic framing)", "mtllib corpus.mtl"]
    count = [0]

    def solid(name, mat, verts, faces):
        out.append("o " + name)
        out.append("usemtl " + mat)
        for v in verts:
            out.append("v %.6f %.6f %.6f" % v)
        for f in faces:
            out.append("f " + " ".join(str(count[0] + i + 1) for i in f))
        count[0] += len(verts)

    solid("floor", "matte", [(-4, 0, -4), (-4, 0, 4), (4, 0, 4), (4, 0, -4)], [(0, 1, 2, 3)])

    def box(c, h):
        return [(c[0] + sx * h, c[1] + sy * h, c[2] + sz * h) for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]
    # vertex index = 4 * (x > 0) + 2 * (y > 0) + (z > 0); quads wound outward
    box_faces = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3)]
    solid("shiny_box", "shiny", box((-1.6, 0.6, 0), 0.6), box_faces)
    solid("glass_box", "glass", box((1.6, 0.5, 0.8), 0.5), box_faces)
    octa = [(0, 1.9, 0), (0, 0.1, 0), (0.9, 1.0, 0), (-0.9, 1.0, 0), (0, 1.0, 0.9), (0, 1.0, -0.9)]
    octa = [(x, y, z - 0.8) for x, y, z in octa]
    solid("mirror_octahedron", "mirror", octa,
          [(0, 4, 2), (0, 2, 5), (0, 5, 3), (0, 3, 4), (1, 2, 4), (1, 5, 2), (1, 3, 5), (1, 4, 3)])
    solid("translucent_pyramid", "translucent", [(-0.4, 0, 1.6), (0.4, 0, 1.6), (0.4, 0, 2.4), (-0.4, 0, 2.4),
                                                 (0, 0.8, 2.0)],
          [(0, 1, 2, 3), (1, 0, 4), (2, 1, 4), (3, 2, 4), (0, 3, 4)])
    return "\n".join(out) + "\n"


NFF = """# tegel import corpus: every NFF entity once
v
from 0 -6 3
at 0 0 0.5
up 0 0 1
angle 40
hither 0.01
resolution 96 72
b 0.1 0.2 0.4
l 4 -3 6
l -4 -4 5 0.5 0.5 0.6
f 0.9 0.8 0.7 0.7 0.3 30 0 1
p 4
-3 -3 0
3 -3 0
3 3 0
-3 3 0
f 0.2 0.9 0.3 0.8 0.2 20 0 1
s -1 0 1 0.9
f 1 1 1 0.1 0.3 60 0.8 1.4
pp 3
0.5 -1.5 0.2 0 -1 0.3
2.0 -1.5 0.2 0 -1 0.3
1.2 -1.5 1.6 0 -1 0.3
f 0.9 0.3 0.2 0.8 0.2 10 0 1
c
1.5 1 0 0.6
1.5 1 1.5 0.2
"""


def main():
    if len(sys.argv) != 2:
        sys.exit(__doc__)
    out = sys.argv[1]
    os.makedirs(out, exist_ok=True)
    g, data = corpus_gltf()
    with open(os.path.join(out, "corpus.gltf"), "w") as f:
        json.dump(g, f, indent=1)
    with open(os.path.join(out, "corpus.bin"), "wb") as f:
        f.write(data)
    write_glb(os.path.join(out, "corpus.glb"), g, data)
    with open(os.path.join(out, "unmapped.gltf"), "w") as f:
        json.dump(unmapped_gltf(), f, indent=1)
    with open(os.path.join(out, "corpus.obj"), "w") as f:
        f.write(obj_text())
    with open(os.path.join(out, "corpus.mtl"), "w") as f:
        f.write(MTL)
    with open(os.path.join(out, "corpus.nff"), "w") as f:
        f.write(NFF)


if __name__ == "__main__":
    main()
