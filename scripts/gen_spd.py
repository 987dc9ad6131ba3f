#!/usr/bin/env python3
"""Generates Eric Haines' Standard Procedural Databases (SPD 3.14) as NFF files.

    scripts/gen_spd.py OUT_DIR [--scene NAME[=SIZE]]...

Writes balls.nff gears.nff mount.nff rings.nff teapot.nff tetra.nff tree.nff at their standard
sizes (SPD's defaults, chosen by Haines to keep each scene under 10,000 primitives):

    balls  4  sphereflake: 7,381 spheres, 1 floor square, 3 lights
    gears  4  64 gears: 128 concave 144-vertex faces, 9,216 rectangles, 5 lights
    mount  6  fractal mountain: 8,192 triangles, 4 glass spheres, 1 light
    rings  7  pyramid of dodecahedral rings: 4,200 spheres, 4,200 cylinders, 3 lights
    teapot 12 Newell teapot: 9,120 triangular patches (degenerates removed), 144 squares, 2 lights
    tetra  6  Sierpinski tetrahedron: 1,024 tetrahedra (4,096 triangles), 1 light
    tree   11 Aono & Kunii tree: 4,095 cones, 4,095 spheres, 1 square, 7 lights

The geometry follows the published definitions of the SPD programs (balls.c, gears.c, ...,
http://www.acm.org/tog/resources/SPD/, "not copyrighted and can be used freely"): the same
recursion, matrices (row vectors, as SPD's lib), hash and Gaussian random numbers (mount's old
hash, as in the November 1987 IEEE CG&A article), and the same NFF text (%g numbers, the "f"
line's Phong exponent from SPD's highlight angle). The Utah teapot's control points and patches
are Newell's data as SPD lists them. `tegel bench OUT_DIR/*.nff` runs the suite
(scenes/README.md).
"""
import math
import os
import sys

PI = 3.141592653589793
STANDARD = {"balls": 4, "gears": 4, "mount": 6, "rings": 7, "teapot": 12, "tetra": 6, "tree": 11}


class Nff:
    """SPD's lib_output_* for NFF."""

    def __init__(self):
        self.lines = []

    def g(self, *v):
        return " ".join("%g" % x for x in v)

    def background(self, c):
        self.lines.append("b " + self.g(*c))

    def view(self, frm, at, up, angle, hither, res):
        self.lines += ["v", "from " + self.g(*frm), "at " + self.g(*at), "up " + self.g(*up), "angle %g" % angle,
                       "hither %g" % hither, "resolution %d %d" % (res, res)]

    def light(self, p):
        self.lines.append("l " + self.g(*p[:3]))

    def color(self, rgb, ka, kd, ks, ks_spec, ang, kt, ior):
        # the Phong exponent whose highlight falls to half at `ang` degrees (SPD's rule)
        a = PI * ang / 180.0
        if a <= 0.0:
            pw = 100000.0
        elif a >= PI / 2.0:
            pw = 1.0
        else:
            pw = math.log(0.5) / math.log(math.cos(a))
        self.lines.append("f " + self.g(rgb[0], rgb[1], rgb[2], kd, ks, pw, kt, ior))

    def polygon(self, pts):
        self.lines.append("p %d" % len(pts))
        self.lines += [self.g(*p[:3]) for p in pts]

    def patch(self, pts, nrm):
        self.lines.append("pp %d" % len(pts))
        self.lines += [self.g(*(tuple(p[:3]) + tuple(n[:3]))) for p, n in zip(pts, nrm)]

    def sphere(self, c):
        self.lines.append("s " + self.g(c[0], c[1], c[2], c[3]))

    def cone(self, base, apex):
        self.lines += ["c", self.g(base[0], base[1], base[2], base[3]), self.g(apex[0], apex[1], apex[2], apex[3])]

    def text(self, title, size):
        return "# SPD %s, size %d: written by tegel scripts/gen_spd.py\n" % (title, size) + "\n".join(self.lines) + "\n"


# --- SPD's vector library (row vectors: p' = p M) -------------------------------------------------
def identity():
    return [[1.0 if i == j else 0.0 for j in range(4)] for i in range(4)]


def rotate(axis, angle):
    m = [[0.0] * 4 for _ in range(4)]
    c, s = math.cos(angle), math.sin(angle)
    if axis == 0:
        m[0][0] = 1.0; m[1][1] = c; m[2][2] = c; m[1][2] = s; m[2][1] = -s
    elif axis == 1:
        m[1][1] = 1.0; m[0][0] = c; m[2][2] = c; m[2][0] = s; m[0][2] = -s
    else:
        m[2][2] = 1.0; m[0][0] = c; m[1][1] = c; m[0][1] = s; m[1][0] = -s
    m[3][3] = 1.0
    return m


def axis_rotate(ax, angle):
    c, s = math.cos(angle), math.sin(angle)
    t = 1.0 - c
    x, y, z = ax[0], ax[1], ax[2]
    return [[x * x + (1 - x * x) * c, x * y * t + z * s, x * z * t - y * s, 0.0],
            [x * y * t - z * s, y * y + (1 - y * y) * c, y * z * t + x * s, 0.0],
            [x * z * t + y * s, y * z * t - x * s, z * z + (1 - z * z) * c, 0.0],
            [0.0, 0.0, 0.0, 1.0]]


def mul(a, b):
    return [[sum(a[i][k] * b[k][j] for k in range(4)) for j in range(4)] for i in range(4)]


def xform_vector(v, m):
    return [v[0] * m[0][j] + v[1] * m[1][j] + v[2] * m[2][j] for j in range(3)]


def xform_point(v, m):
    return [v[0] * m[0][j] + v[1] * m[1][j] + v[2] * m[2][j] + m[3][j] for j in range(3)]


def xform_coord(v, m):
    return [v[0] * m[0][j] + v[1] * m[1][j] + v[2] * m[2][j] + v[3] * m[3][j] for j in range(4)]


def normalize(v):
    d = math.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2])
    return [v[0] / d, v[1] / d, v[2] / d] + list(v[3:]) if d > 0 else list(v)


def cross(a, b):
    return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]


def dot3(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


SKY = (0.078, 0.361, 0.753)  # "UNC sky blue", every SPD scene's background

# The Utah teapot (Martin Newell, 1975) as SPD's teapot.c lists it: 32 bicubic Bezier patches
# (4x4 indices into VERTS each, the last four the bottom), 290 control points (x, y, z).
PATCHES = [
    0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15,
    3, 16, 17, 18, 7, 19, 20, 21, 11, 22, 23, 24, 15, 25, 26, 27,
    18, 28, 29, 30, 21, 31, 32, 33, 24, 34, 35, 36, 27, 37, 38, 39,
    30, 40, 41, 0, 33, 42, 43, 4, 36, 44, 45, 8, 39, 46, 47, 12,
    12, 13, 14, 15, 48, 49, 50, 51, 52, 53, 54, 55, 56, 57, 58, 59,
    15, 25, 26, 27, 51, 60, 61, 62, 55, 63, 64, 65, 59, 66, 67, 68,
    27, 37, 38, 39, 62, 69, 70, 71, 65, 72, 73, 74, 68, 75, 76, 77,
    39, 46, 47, 12, 71, 78, 79, 48, 74, 80, 81, 52, 77, 82, 83, 56,
    56, 57, 58, 59, 84, 85, 86, 87, 88, 89, 90, 91, 92, 93, 94, 95,
    59, 66, 67, 68, 87, 96, 97, 98, 91, 99, 100, 101, 95, 102, 103, 104,
    68, 75, 76, 77, 98, 105, 106, 107, 101, 108, 109, 110, 104, 111, 112, 113,
    77, 82, 83, 56, 107, 114, 115, 84, 110, 116, 117, 88, 113, 118, 119, 92,
    120, 121, 122, 123, 124, 125, 126, 127, 128, 129, 130, 131, 132, 133, 134, 135,
    123, 136, 137, 120, 127, 138, 139, 124, 131, 140, 141, 128, 135, 142, 143, 132,
    132, 133, 134, 135, 144, 145, 146, 147, 148, 149, 150, 151, 68, 152, 153, 154,
    135, 142, 143, 132, 147, 155, 156, 144, 151, 157, 158, 148, 154, 159, 160, 68,
    161, 162, 163, 164, 165, 166, 167, 168, 169, 170, 171, 172, 173, 174, 175, 176,
    164, 177, 178, 161, 168, 179, 180, 165, 172, 181, 182, 169, 176, 183, 184, 173,
    173, 174, 175, 176, 185, 186, 187, 188, 189, 190, 191, 192, 193, 194, 195, 196,
    176, 183, 184, 173, 188, 197, 198, 185, 192, 199, 200, 189, 196, 201, 202, 193,
    203, 203, 203, 203, 204, 205, 206, 207, 208, 208, 208, 208, 209, 210, 211, 212,
    203, 203, 203, 203, 207, 213, 214, 215, 208, 208, 208, 208, 212, 216, 217, 218,
    203, 203, 203, 203, 215, 219, 220, 221, 208, 208, 208, 208, 218, 222, 223, 224,
    203, 203, 203, 203, 221, 225, 226, 204, 208, 208, 208, 208, 224, 227, 228, 209,
    209, 210, 211, 212, 229, 230, 231, 232, 233, 234, 235, 236, 237, 238, 239, 240,
    212, 216, 217, 218, 232, 241, 242, 243, 236, 244, 245, 246, 240, 247, 248, 249,
    218, 222, 223, 224, 243, 250, 251, 252, 246, 253, 254, 255, 249, 256, 257, 258,
    224, 227, 228, 209, 252, 259, 260, 229, 255, 261, 262, 233, 258, 263, 264, 237,
    265, 265, 265, 265, 266, 267, 268, 269, 270, 271, 272, 273, 92, 119, 118, 113,
    265, 265, 265, 265, 269, 274, 275, 276, 273, 277, 278, 279, 113, 112, 111, 104,
    265, 265, 265, 265, 276, 280, 281, 282, 279, 283, 284, 285, 104, 103, 102, 95,
    265, 265, 265, 265, 282, 286, 287, 266, 285, 288, 289, 270, 95, 94, 93, 92,
]
VERTS = [
    1.4, 0, 2.4, 1.4, -0.784, 2.4, 0.784, -1.4, 2.4, 0, -1.4, 2.4,
    1.3375, 0, 2.53125, 1.3375, -0.749, 2.53125, 0.749, -1.3375, 2.53125, 0, -1.3375, 2.53125,
    1.4375, 0, 2.53125, 1.4375, -0.805, 2.53125, 0.805, -1.4375, 2.53125, 0, -1.4375, 2.53125,
    1.5, 0, 2.4, 1.5, -0.84, 2.4, 0.84, -1.5, 2.4, 0, -1.5, 2.4,
    -0.784, -1.4, 2.4, -1.4, -0.784, 2.4, -1.4, 0, 2.4, -0.749, -1.3375, 2.53125,
    -1.3375, -0.749, 2.53125, -1.3375, 0, 2.53125, -0.805, -1.4375, 2.53125, -1.4375, -0.805, 2.53125,
    -1.4375, 0, 2.53125, -0.84, -1.5, 2.4, -1.5, -0.84, 2.4, -1.5, 0, 2.4,
    -1.4, 0.784, 2.4, -0.784, 1.4, 2.4, 0, 1.4, 2.4, -1.3375, 0.749, 2.53125,
    -0.749, 1.3375, 2.53125, 0, 1.3375, 2.53125, -1.4375, 0.805, 2.53125, -0.805, 1.4375, 2.53125,
    0, 1.4375, 2.53125, -1.5, 0.84, 2.4, -0.84, 1.5, 2.4, 0, 1.5, 2.4,
    0.784, 1.4, 2.4, 1.4, 0.784, 2.4, 0.749, 1.3375, 2.53125, 1.3375, 0.749, 2.53125,
    0.805, 1.4375, 2.53125, 1.4375, 0.805, 2.53125, 0.84, 1.5, 2.4, 1.5, 0.84, 2.4,
    1.75, 0, 1.875, 1.75, -0.98, 1.875, 0.98, -1.75, 1.875, 0, -1.75, 1.875,
    2, 0, 1.35, 2, -1.12, 1.35, 1.12, -2, 1.35, 0, -2, 1.35,
    2, 0, 0.9, 2, -1.12, 0.9, 1.12, -2, 0.9, 0, -2, 0.9,
    -0.98, -1.75, 1.875, -1.75, -0.98, 1.875, -1.75, 0, 1.875, -1.12, -2, 1.35,
    -2, -1.12, 1.35, -2, 0, 1.35, -1.12, -2, 0.9, -2, -1.12, 0.9,
    -2, 0, 0.9, -1.75, 0.98, 1.875, -0.98, 1.75, 1.875, 0, 1.75, 1.875,
    -2, 1.12, 1.35, -1.12, 2, 1.35, 0, 2, 1.35, -2, 1.12, 0.9,
    -1.12, 2, 0.9, 0, 2, 0.9, 0.98, 1.75, 1.875, 1.75, 0.98, 1.875,
    1.12, 2, 1.35, 2, 1.12, 1.35, 1.12, 2, 0.9, 2, 1.12, 0.9,
    2, 0, 0.45, 2, -1.12, 0.45, 1.12, -2, 0.45, 0, -2, 0.45,
    1.5, 0, 0.225, 1.5, -0.84, 0.225, 0.84, -1.5, 0.225, 0, -1.5, 0.225,
    1.5, 0, 0.15, 1.5, -0.84, 0.15, 0.84, -1.5, 0.15, 0, -1.5, 0.15,
    -1.12, -2, 0.45, -2, -1.12, 0.45, -2, 0, 0.45, -0.84, -1.5, 0.225,
    -1.5, -0.84, 0.225, -1.5, 0, 0.225, -0.84, -1.5, 0.15, -1.5, -0.84, 0.15,
    -1.5, 0, 0.15, -2, 1.12, 0.45, -1.12, 2, 0.45, 0, 2, 0.45,
    -1.5, 0.84, 0.225, -0.84, 1.5, 0.225, 0, 1.5, 0.225, -1.5, 0.84, 0.15,
    -0.84, 1.5, 0.15, 0, 1.5, 0.15, 1.12, 2, 0.45, 2, 1.12, 0.45,
    0.84, 1.5, 0.225, 1.5, 0.84, 0.225, 0.84, 1.5, 0.15, 1.5, 0.84, 0.15,
    -1.6, 0, 2.025, -1.6, -0.3, 2.025, -1.5, -0.3, 2.25, -1.5, 0, 2.25,
    -2.3, 0, 2.025, -2.3, -0.3, 2.025, -2.5, -0.3, 2.25, -2.5, 0, 2.25,
    -2.7, 0, 2.025, -2.7, -0.3, 2.025, -3, -0.3, 2.25, -3, 0, 2.25,
    -2.7, 0, 1.8, -2.7, -0.3, 1.8, -3, -0.3, 1.8, -3, 0, 1.8,
    -1.5, 0.3, 2.25, -1.6, 0.3, 2.025, -2.5, 0.3, 2.25, -2.3, 0.3, 2.025,
    -3, 0.3, 2.25, -2.7, 0.3, 2.025, -3, 0.3, 1.8, -2.7, 0.3, 1.8,
    -2.7, 0, 1.575, -2.7, -0.3, 1.575, -3, -0.3, 1.35, -3, 0, 1.35,
    -2.5, 0, 1.125, -2.5, -0.3, 1.125, -2.65, -0.3, 0.9375, -2.65, 0, 0.9375,
    -2, -0.3, 0.9, -1.9, -0.3, 0.6, -1.9, 0, 0.6, -3, 0.3, 1.35,
    -2.7, 0.3, 1.575, -2.65, 0.3, 0.9375, -2.5, 0.3, 1.125, -1.9, 0.3, 0.6,
    -2, 0.3, 0.9, 1.7, 0, 1.425, 1.7, -0.66, 1.425, 1.7, -0.66, 0.6,
    1.7, 0, 0.6, 2.6, 0, 1.425, 2.6, -0.66, 1.425, 3.1, -0.66, 0.825,
    3.1, 0, 0.825, 2.3, 0, 2.1, 2.3, -0.25, 2.1, 2.4, -0.25, 2.025,
    2.4, 0, 2.025, 2.7, 0, 2.4, 2.7, -0.25, 2.4, 3.3, -0.25, 2.4,
    3.3, 0, 2.4, 1.7, 0.66, 0.6, 1.7, 0.66, 1.425, 3.1, 0.66, 0.825,
    2.6, 0.66, 1.425, 2.4, 0.25, 2.025, 2.3, 0.25, 2.1, 3.3, 0.25, 2.4,
    2.7, 0.25, 2.4, 2.8, 0, 2.475, 2.8, -0.25, 2.475, 3.525, -0.25, 2.49375,
    3.525, 0, 2.49375, 2.9, 0, 2.475, 2.9, -0.15, 2.475, 3.45, -0.15, 2.5125,
    3.45, 0, 2.5125, 2.8, 0, 2.4, 2.8, -0.15, 2.4, 3.2, -0.15, 2.4,
    3.2, 0, 2.4, 3.525, 0.25, 2.49375, 2.8, 0.25, 2.475, 3.45, 0.15, 2.5125,
    2.9, 0.15, 2.475, 3.2, 0.15, 2.4, 2.8, 0.15, 2.4, 0, 0, 3.15,
    0.8, 0, 3.15, 0.8, -0.45, 3.15, 0.45, -0.8, 3.15, 0, -0.8, 3.15,
    0, 0, 2.85, 0.2, 0, 2.7, 0.2, -0.112, 2.7, 0.112, -0.2, 2.7,
    0, -0.2, 2.7, -0.45, -0.8, 3.15, -0.8, -0.45, 3.15, -0.8, 0, 3.15,
    -0.112, -0.2, 2.7, -0.2, -0.112, 2.7, -0.2, 0, 2.7, -0.8, 0.45, 3.15,
    -0.45, 0.8, 3.15, 0, 0.8, 3.15, -0.2, 0.112, 2.7, -0.112, 0.2, 2.7,
    0, 0.2, 2.7, 0.45, 0.8, 3.15, 0.8, 0.45, 3.15, 0.112, 0.2, 2.7,
    0.2, 0.112, 2.7, 0.4, 0, 2.55, 0.4, -0.224, 2.55, 0.224, -0.4, 2.55,
    0, -0.4, 2.55, 1.3, 0, 2.55, 1.3, -0.728, 2.55, 0.728, -1.3, 2.55,
    0, -1.3, 2.55, 1.3, 0, 2.4, 1.3, -0.728, 2.4, 0.728, -1.3, 2.4,
    0, -1.3, 2.4, -0.224, -0.4, 2.55, -0.4, -0.224, 2.55, -0.4, 0, 2.55,
    -0.728, -1.3, 2.55, -1.3, -0.728, 2.55, -1.3, 0, 2.55, -0.728, -1.3, 2.4,
    -1.3, -0.728, 2.4, -1.3, 0, 2.4, -0.4, 0.224, 2.55, -0.224, 0.4, 2.55,
    0, 0.4, 2.55, -1.3, 0.728, 2.55, -0.728, 1.3, 2.55, 0, 1.3, 2.55,
    -1.3, 0.728, 2.4, -0.728, 1.3, 2.4, 0, 1.3, 2.4, 0.224, 0.4, 2.55,
    0.4, 0.224, 2.55, 0.728, 1.3, 2.55, 1.3, 0.728, 2.55, 0.728, 1.3, 2.4,
    1.3, 0.728, 2.4, 0, 0, 0, 1.425, 0, 0, 1.425, 0.798, 0,
    0.798, 1.425, 0, 0, 1.425, 0, 1.5, 0, 0.075, 1.5, 0.84, 0.075,
    0.84, 1.5, 0.075, 0, 1.5, 0.075, -0.798, 1.425, 0, -1.425, 0.798, 0,
    -1.425, 0, 0, -0.84, 1.5, 0.075, -1.5, 0.84, 0.075, -1.5, 0, 0.075,
    -1.425, -0.798, 0, -0.798, -1.425, 0, 0, -1.425, 0, -1.5, -0.84, 0.075,
    -0.84, -1.5, 0.075, 0, -1.5, 0.075, 0.798, -1.425, 0, 1.425, -0.798, 0,
    0.84, -1.5, 0.075, 1.5, -0.84, 0.075,
]


# --- balls: the sphereflake -------------------------------------------------------------------------
def balls(size):
    o = Nff()
    d = 1.0 / math.sqrt(2.0)
    trio = [[d, d, 0.0, 0.0], [d, 0.0, -d, 0.0], [0.0, d, -d, 0.0]]
    mx = axis_rotate(normalize([1.0, -1.0, 0.0]), math.asin(2.0 / math.sqrt(6.0)))
    trio = [xform_coord(t, mx) for t in trio]
    objset = []
    for k in range(3):
        mx = rotate(2, k * 2.0 * PI / 3.0)
        objset += [xform_coord(t, mx) for t in trio]

    def obj(depth, center, direction):
        o.sphere(center)
        if depth <= 0:
            return
        depth -= 1
        if direction[2] >= 1.0:
            mx = identity()
        elif direction[2] <= -1.0:
            mx = rotate(1, PI)
        else:
            ax = normalize(cross([0.0, 0.0, 1.0], direction))
            mx = axis_rotate(ax, math.acos(dot3([0.0, 0.0, 1.0], direction)))
        scale = center[3] * (1.0 + direction[3])
        for n in range(9):
            c = xform_coord(objset[n], mx)
            c = [c[k] * scale + center[k] for k in range(3)] + [center[3] * direction[3]]
            cd = [(c[k] - center[k]) / scale for k in range(3)] + [direction[3]]
            obj(depth, c, cd)

    o.background(SKY)
    o.view((2.1, 1.3, 1.7), (0, 0, 0), (0, 0, 1), 45.0, 0.01, 512)
    for p in ((4.0, 3.0, 2.0), (1.0, -4.0, 4.0), (-3.0, 1.0, 5.0)):
        o.light(p)
    o.color((1.0, 0.75, 0.33), 0.2, 0.8, 0.0, 0.0, 0.0, 0.0, 1.0)
    b = (12.0, 12.0, -0.5)
    o.polygon([(b[0], b[1], b[2]), (-b[0], b[1], b[2]), (-b[0], -b[1], b[2]), (b[0], -b[1], b[2])])
    o.color((1.0, 0.9, 0.7), 0.0, 0.5, 0.5, 0.5, 37.0, 0.0, 1.0)
    obj(size, [0.0, 0.0, 0.0, 0.5], [0.0, 0.0, 1.0, 1.0 / 3.0])
    return o


# --- gears ------------------------------------------------------------------------------------------
def gears(size):
    o = Nff()
    teeth, outer_ratio, edge_diff, depth_ratio = 36, 0.995, 0.1, 0.1

    def tooth(gear_angle, tooth_angle, center, outer, inner):
        pts = []
        for a, p in ((-0.19, outer), (0.19, outer), (0.3, inner), (0.7, inner)):
            v = xform_vector(p, rotate(2, gear_angle + a * tooth_angle))
            pts.append([v[k] + center[k] for k in range(3)])
        return pts

    def gear(center, offset_angle, outer_r, inner_r, thickness):
        outer, inner = [outer_r, 0.0, 0.0], [inner_r, 0.0, 0.0]
        ta = 2.0 * PI / teeth
        pts = []
        for n in range(teeth):
            pts += tooth(offset_angle + 2.0 * PI * n / teeth, ta, center, outer, inner)
        o.polygon(pts)
        for n in range(4 * teeth):
            a, b = pts[n], pts[(n + 1) % (4 * teeth)]
            o.polygon([a, [a[0], a[1], a[2] - thickness], [b[0], b[1], b[2] - thickness], b])
        outer[2] = inner[2] = -thickness
        pts = []
        for n in range(teeth):
            pts += tooth(offset_angle - 2.0 * PI * n / teeth, -ta, center, outer, inner)
        o.polygon(pts)

    o.background(SKY)
    o.view((-1.1, -2.1, 2.6), (0, 0, 0), (0, 0, 1), 45.0, 1.0, 512)
    for p in ((2.0, 4.0, 4.0), (-2.0, 4.0, 3.0), (2.0, -2.5, 2.5), (-1.0, -4.0, 2.0), (-1.111, -2.121, 2.626)):
        o.light(p)
    o.color((1.0, 0.85, 0.7), 0.0, 0.3, 0.6, 0.3, 37.0, 0.0, 0.0)
    o.polygon([(2.0, 2.0, 0.0), (-2.0, 2.0, 0.0), (-2.0, -2.0, 0.0), (2.0, -2.0, 0.0)])
    outer_r = 1.0 / (size - (size - 1) * edge_diff / 2.0)
    zero = [-1.0 + outer_r, -1.0 + outer_r, 1.0]
    off = [outer_r * (2.0 - edge_diff), outer_r * (2.0 - edge_diff), -1.0 / size]
    frac = lambda a: a - int(a)
    for iz in range(size):
        for iy in range(size):
            for ix in range(size):
                center = [zero[0] + ix * off[0], zero[1] + iy * off[1], zero[2] + iz * off[2]]
                c = [0.01 + frac((ix * 3 + iy * 2 + iz + 1) * 5.0 / 7.0),
                     0.01 + frac((iy * 3 + iz * 2 + ix + 1) * 3.0 / 7.0),
                     0.01 + frac((iz * 3 + ix * 2 + iy + 1) * 2.0 / 7.0)]
                m = max(c)
                c = [x / m for x in c]
                if (ix * 4 + iy * 2 + iz) % 5 == 0:
                    o.color(c, 0.0, 0.2, 0.0, 0.0, 0.0, 0.8, 1.1)
                else:
                    o.color(c, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0)
                angle = PI * ((ix + iy + iz) % 2) / teeth
                thickness = min(depth_ratio, 1.0 / (2.0 * size))
                gear(center, angle, outer_ratio * outer_r, (1.0 - edge_diff) * outer_r, thickness)
    return o


# --- mount: Carpenter's fractal mountain with four glass spheres ------------------------------------
def mount(size):
    o = Nff()
    x_corner, y_corner, width_all, mountain_no, fractal_dim = -1.0, -1.0, 2.0, 21, 2.2

    def hash_rand(a, b, c):  # the original (faulty, repeating) hash of the 1987 image
        return ((a << (23 - c)) + (b << (15 - c)) + (a << (7 - c))) & 0xFFFF

    def gauss_rand(seed):  # Numerical Recipes' GASDEV on SPD's portable generator
        m1, ia1, ic1 = 134456, 8121, 28411
        ix2 = seed
        while True:
            ix1 = (ic1 + ix2 * ia1) % m1
            ix2 = (ic1 + ix1 * ia1) % m1
            v1 = ix1 * 2.0 * (1.0 / m1) - 1.0
            v2 = ix2 * 2.0 * (1.0 / m1) - 1.0
            r = v1 * v1 + v2 * v2
            if r < 1.0:
                break
        return v1 * math.sqrt(-2.0 * math.log(r) / r)

    ratio = 2.0 / math.exp(math.log(2.0) / (fractal_dim - 1.0))
    rough = math.sqrt(ratio * ratio - 1.0)
    n_pts = 1 << size

    def grow(width, llx, lly, ll, lr, ur, ul):
        if width == 1:
            lx, rx = x_corner + llx * width_all / n_pts, x_corner + (llx + 1) * width_all / n_pts
            ly, uy = y_corner + lly * width_all / n_pts, y_corner + (lly + 1) * width_all / n_pts
            corner = [(lx, ly, ll), (rx, ly, lr), (rx, uy, ur), (lx, uy, ul)]
            for t in range(2):
                o.polygon([corner[(v + 2 * t) % 4] for v in range(3)])
            return
        half = width >> 1
        rise = half * width_all / n_pts * rough
        g = lambda a, b: gauss_rand(mountain_no + hash_rand(a, b, size))
        lower = (ll + lr) / 2.0 + rise * g(llx + half, lly)
        right = (lr + ur) / 2.0 + rise * g(llx + width, lly + half)
        upper = (ur + ul) / 2.0 + rise * g(llx + half, lly + width)
        left = (ul + ll) / 2.0 + rise * g(llx, lly + half)
        middle = (ll + lr + ur + ul) / 4.0 + 1.4142136 * rise * g(llx + half, lly + half)
        grow(half, llx, lly, ll, lower, middle, left)
        grow(half, llx + half, lly, lower, lr, right, middle)
        grow(half, llx + half, lly + half, middle, right, ur, upper)
        grow(half, llx, lly + half, left, middle, upper, ul)

    o.background(SKY)
    o.view((-1.6, 1.6, 1.7), (0, 0, 0), (0, 0, 1), 45.0, 0.01, 512)
    o.light((-100.0, -100.0, 100.0))
    o.color((1.0, 1.0, 1.0), 0.0, 0.1, 0.1, 0.4, 6.7, 0.9, 1.5)
    center = [-0.8, 0.8, 1.0, 0.17]
    pt = [0.0, 0.0, center[3] * math.sqrt(1.5)]
    o.sphere([center[k] + pt[k] for k in range(3)] + [center[3]])
    new_pt = xform_vector(pt, axis_rotate(normalize([1.0, 1.0, 0.0]), math.acos(-1.0 / 3.0)))
    for i in range(3):
        v = xform_vector(new_pt, rotate(2, i * 2.0 * PI / 3.0))
        o.sphere([v[k] + center[k] for k in range(3)] + [center[3]])
    o.color((0.5, 0.45, 0.35), 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    grow(n_pts, 0, 0, 0.0, 0.0, 0.0, 0.0)
    return o


# --- rings ------------------------------------------------------------------------------------------
def rings(size):
    o = Nff()
    radius, spread_out = 0.07412, 1.0
    spread = 1.0 / math.sin(PI / 8.0)
    if spread_out <= spread:
        y_diff, xz_diff = spread / spread_out, 1.0
    else:
        y_diff, xz_diff = 1.0, spread_out / spread
    o.background(SKY)
    frm = (-1.0, -spread, 0.5)
    o.view(frm, (frm[0], frm[1] + 1.0, frm[2]), (0, 0, 1), 45.0, 1.0, 512)
    for p in ((3.0, -spread, 3.0), (-4.0, -spread, 1.0), (2.0, -spread, -4.0)):
        o.light(p)
    o.color((1.0, 1.0, 1.0), 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    wy = y_diff * (size + 1)
    wx = wz = 1.01 * (wy - frm[1]) * math.tan(PI / 8.0)
    o.polygon([(wx + frm[0], wy, wz + frm[2]), (-wx + frm[0], wy, wz + frm[2]), (-wx + frm[0], wy, -wz + frm[2]),
               (wx + frm[0], wy, -wz + frm[2])])
    colours = [(1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0), (0.0, 1.0, 1.0), (1.0, 0.0, 1.0), (1.0, 1.0, 0.0)]
    # the 30 points of six pentagonal rings through a dodecahedron's edge midpoints
    scale = 1.0 / (1.0 + radius)
    dodec = [[scale * math.cos(n * 2.0 * PI / 5.0), scale * math.sin(n * 2.0 * PI / 5.0), 0.0] for n in range(5)]
    xm = rotate(0, 2.0 * math.acos(math.cos(PI / 3.0) / math.sin(PI / 5.0)))
    for pent in range(1, 6):
        zm = rotate(2, PI * (2.0 * (pent - 1) + 1.0) / 5.0)
        dodec += [xform_point(xform_point(dodec[n], xm), zm) for n in range(5)]
    for depth in range(size):
        oy = y_diff * (depth + 1)
        for iz in range(depth + 1):
            oz = xz_diff * (2 * iz - depth)
            for ix in range(depth + 1):
                ox = xz_diff * (2 * ix - depth)
                for e in range(30):
                    base = [dodec[e][0] + ox, dodec[e][1] + oy, dodec[e][2] + oz, radius]
                    if e % 5 == 0:
                        prev = e + 4
                        o.color(colours[e // 5], 0.0, 0.5, 0.2, 0.3, 37.0, 0.0, 0.0)
                    else:
                        prev = e - 1
                    apex = [dodec[prev][0] + ox, dodec[prev][1] + oy, dodec[prev][2] + oz, radius]
                    o.cone(base, apex)
                    o.sphere(base)
    return o


# --- teapot: Newell's 32 Bezier patches over a checkerboard -----------------------------------------
def teapot(size):
    o = Nff()
    verts = [VERTS[3 * i:3 * i + 3] for i in range(len(VERTS) // 3)]
    patches = [[PATCHES[16 * p + 4 * r:16 * p + 4 * r + 4] for r in range(4)] for p in range(len(PATCHES) // 16)]
    o.background(SKY)
    o.view((4.86, 7.2, 5.4), (0, 0, 0), (0, 0, 1), 45.0, 1.0, 512)
    o.light((-3.1, 9.8, 12.1))
    o.light((11.3, 5.1, 8.8))

    def square(s, t):
        return [(4.0 * (2.0 * (s + (1 if i % 3 else 0)) / size - 1.0),
                 4.0 * (2.0 * (t + (1 if i // 2 else 0)) / size - 1.0), 0.0) for i in range(4)]
    for colour, odd in (((1.0, 1.0, 1.0), 1), ((0.5, 0.5, 0.5), 0)):
        o.color(colour, 0.0, 0.5, 0.5, 0.5, 30.0, 0.0, 0.0)
        for s in range(size):
            for t in range(size):
                if (s + t) % 2 == odd:
                    o.polygon(square(s, t))

    o.color((1.0, 0.5, 0.1), 0.0, 0.75, 0.25, 0.25, 37.0, 0.0, 0.0)
    ms = [[-1.0, 3.0, -3.0, 1.0], [3.0, -6.0, 3.0, 0.0], [-3.0, 3.0, 0.0, 0.0], [1.0, 0.0, 0.0, 0.0]]
    mst = [[ms[j][i] for j in range(4)] for i in range(4)]
    for patch in patches:
        mgm = [mul(mul(ms, [[verts[patch[r][c]][i] for c in range(4)] for r in range(4)]), mst) for i in range(3)]
        for ss in range(size):
            for ts in range(size):
                for tri in range(2):
                    vert, norm = [], []
                    for v in range(3):
                        k = (v + 2 * tri) % 4
                        s = (ss + (1 if k // 2 else 0)) / size
                        t = (ts + (1 if k % 3 else 0)) / size
                        sp = [s ** 3, s ** 2, s, 1.0]
                        tp = [t ** 3, t ** 2, t, 1.0]
                        dsp = [3 * s * s, 2 * s, 1.0, 0.0]
                        dtp = [3 * t * t, 2 * t, 1.0, 0.0]
                        p, sd, td = [], [], []
                        for i in range(3):
                            a = xform_coord(sp, mgm[i])
                            p.append(sum(a[j] * tp[j] for j in range(4)))
                            td.append(sum(a[j] * dtp[j] for j in range(4)))
                            b = xform_coord(dsp, mgm[i])
                            sd.append(sum(b[j] * tp[j] for j in range(4)))
                        vert.append(p)
                        norm.append(normalize(cross(td, sd)))
                    # a vertex on the z axis is a cusp: two make the triangle degenerate (dropped)
                    cusp = [i for i in range(3) if abs(vert[i][0]) <= 0.0001 and abs(vert[i][1]) <= 0.0001]
                    if len(cusp) > 1:
                        continue
                    if cusp:
                        norm[cusp[0]] = [0.0, 0.0, 1.0] if vert[cusp[0]][2] > 1.5 else [0.0, 0.0, -1.0]
                    o.patch(vert, norm)
    return o


# --- tetra: the Sierpinski tetrahedron --------------------------------------------------------------
def tetra(size):
    o = Nff()

    def create(depth, c):
        if depth <= 1:
            pts = [(c[0] + x * c[3], c[1] + y * c[3], c[2] + z * c[3])
                   for x in (-1, 1) for y in (-1, 1) for z in (-1, 1) if x * y * z == 1]
            for f in range(4):
                order = [(f + v) % 4 for v in range(3)]
                if f % 2 == 1:
                    order[0], order[2] = order[2], order[0]
                o.polygon([pts[i] for i in order])
            return
        for x in (-1, 1):
            for y in (-1, 1):
                for z in (-1, 1):
                    if x * y * z == 1:
                        create(depth - 1, [c[0] + x * c[3] / 2.0, c[1] + y * c[3] / 2.0, c[2] + z * c[3] / 2.0,
                                           c[3] / 2.0])

    o.background(SKY)
    o.view((1.022846, -3.177154, -2.174512), (-0.004103, -0.004103, 0.216539), (-0.816497, -0.816497, 0.816497),
           45.0, 1.0, 512)
    o.light((2.0, -18.0, -5.0))
    o.color((1.0, 0.2, 0.2), 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    create(size, [0.0, 0.0, 0.0, 1.0])
    return o


# --- tree: Aono & Kunii's branching tree ------------------------------------------------------------
def tree(size):
    o = Nff()
    o.background(SKY)
    o.view((4.5, 0.4, 2.0), (0.0, 0.0, 1.5), (0, 0, 1), 45.0, 1.0, 512)
    for p in ((-5.0, 5.0, 50.0), (30.0, -30.0, 30.0), (-40.0, -30.0, 20.0), (10.0, 30.0, 40.0),
              (-30.0, 40.0, 10.0), (50.0, 25.0, 20.0), (-10.0, -60.0, 30.0)):
        o.light(p)
    o.color((0.2, 0.7, 0.2), 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    o.polygon([(50.0, 50.0, 0.0), (-50.0, 50.0, 0.0), (-50.0, -50.0, 0.0), (50.0, -50.0, 0.0)])
    o.color((0.55, 0.4, 0.2), 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    width_height, br_diameter = 0.15, 0.67
    rst = []
    for angle, divergence, contraction in ((40.0, 90.0, 0.65), (25.0, 140.0 + 90.0, 0.70)):
        r = mul(rotate(0, angle * PI / 180.0), rotate(2, divergence * PI / 180.0))
        st = identity()
        st[0][0] = st[1][1] = st[2][2] = contraction
        st[3][2] = 1.0
        rst.append(mul(r, st))

    def grow(m, scale, depth):
        base = xform_point([0.0, 0.0, 0.0], m) + [scale * width_height]
        apex = xform_point([0.0, 0.0, 1.0], m) + [scale * width_height * br_diameter]
        o.cone(base, apex)
        o.sphere(apex)
        if depth > 0:
            for i in range(2):
                grow(mul(rst[i], m), scale * br_diameter, depth - 1)

    grow(identity(), 1.0, size)
    return o


SCENES = {"balls": balls, "gears": gears, "mount": mount, "rings": rings, "teapot": teapot, "tetra": tetra,
          "tree": tree}


def main():
    args = sys.argv[1:]
    if not args or args[0].startswith("-"):
        sys.exit(__doc__)
    out, chosen = args[0], {}
    i = 1
    while i < len(args):
        if args[i] != "--scene" or i + 1 >= len(args):
            sys.exit("unknown argument %r\n%s" % (args[i], __doc__))
        name, _, size = args[i + 1].partition("=")
        if name not in SCENES:
            sys.exit("unknown scene %r (%s)" % (name, ", ".join(SCENES)))
        chosen[name] = int(size) if size else STANDARD[name]
        i += 2
    if not chosen:
        chosen = dict(STANDARD)
    os.makedirs(out, exist_ok=True)
    sys.setrecursionlimit(10000)
    for name, size in chosen.items():
        path = os.path.join(out, name + ".nff")
        with open(path + ".tmp", "w") as f:
            f.write(SCENES[name](size).text(name, size))
        os.replace(path + ".tmp", path)
        print("wrote %s (size %d)" % (path, size))


if __name__ == "__main__":
    main()
