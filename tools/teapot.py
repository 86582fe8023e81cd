#!/usr/bin/env python3
"""Tessellate the Utah teapot (Martin Newell, 1975) into a Wavefront OBJ.

Usage:
    python3 tools/teapot.py scenes/assets/teapot.obj [--segments N]

The data below is the classic public-domain Newell teapot: 32 bicubic Bezier
patches over 306 control points (rim, body, handle, spout, lid; plus the
4-patch bottom that is usually added to the original set). Each patch is
evaluated on an (N+1) x (N+1) grid (N = --segments, default 8) with the
Bernstein basis; normals are the normalised cross product of the u and v
partial derivatives (at a degenerate point -- the lid's top and the bottom
pole -- a point nudged towards the patch centre is used instead). The data is
z-up; the output is y-up via (x, y, z) -> (x, z, -y). Vertices on patch seams
are welded (positions quantised to 1e-5; only where the normals agree) and
their normals averaged, zero-area triangles are dropped, and every triangle
is wound counter-clockwise as seen from the side its vertex normals point
to. The OBJ has `v`, `vn` (one per `v`, same index) and `f a//a b//b c//c`
lines. Standard library only.
"""

import argparse
import math
import sys

# Patch control-point indices (0-based), 4 rows of 4, row-major.
PATCHES = [
    # rim
    (0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15),
    (3, 16, 17, 18, 7, 19, 20, 21, 11, 22, 23, 24, 15, 25, 26, 27),
    (18, 28, 29, 30, 21, 31, 32, 33, 24, 34, 35, 36, 27, 37, 38, 39),
    (30, 40, 41, 0, 33, 42, 43, 4, 36, 44, 45, 8, 39, 46, 47, 12),
    # body, upper
    (12, 13, 14, 15, 48, 49, 50, 51, 52, 53, 54, 55, 56, 57, 58, 59),
    (15, 25, 26, 27, 51, 60, 61, 62, 55, 63, 64, 65, 59, 66, 67, 68),
    (27, 37, 38, 39, 62, 69, 70, 71, 65, 72, 73, 74, 68, 75, 76, 77),
    (39, 46, 47, 12, 71, 78, 79, 48, 74, 80, 81, 52, 77, 82, 83, 56),
    # body, lower
    (56, 57, 58, 59, 84, 85, 86, 87, 88, 89, 90, 91, 92, 93, 94, 95),
    (59, 66, 67, 68, 87, 96, 97, 98, 91, 99, 100, 101, 95, 102, 103, 104),
    (68, 75, 76, 77, 98, 105, 106, 107, 101, 108, 109, 110, 104, 111, 112, 113),
    (77, 82, 83, 56, 107, 114, 115, 84, 110, 116, 117, 88, 113, 118, 119, 92),
    # handle
    (120, 121, 122, 123, 124, 125, 126, 127, 128, 129, 130, 131, 132, 133, 134, 135),
    (123, 136, 137, 120, 127, 138, 139, 124, 131, 140, 141, 128, 135, 142, 143, 132),
    (132, 133, 134, 135, 144, 145, 146, 147, 148, 149, 150, 151, 68, 152, 153, 154),
    (135, 142, 143, 132, 147, 155, 156, 144, 151, 157, 158, 148, 154, 159, 160, 68),
    # spout
    (161, 162, 163, 164, 165, 166, 167, 168, 169, 170, 171, 172, 173, 174, 175, 176),
    (164, 177, 178, 161, 168, 179, 180, 165, 172, 181, 182, 169, 176, 183, 184, 173),
    (173, 174, 175, 176, 185, 186, 187, 188, 189, 190, 191, 192, 193, 194, 195, 196),
    (176, 183, 184, 173, 188, 197, 198, 185, 192, 199, 200, 189, 196, 201, 202, 193),
    # lid, top (knob)
    (203, 203, 203, 203, 206, 207, 208, 209, 210, 210, 210, 210, 211, 212, 213, 214),
    (203, 203, 203, 203, 209, 216, 217, 218, 210, 210, 210, 210, 214, 219, 220, 221),
    (203, 203, 203, 203, 218, 223, 224, 225, 210, 210, 210, 210, 221, 226, 227, 228),
    (203, 203, 203, 203, 225, 229, 230, 206, 210, 210, 210, 210, 228, 231, 232, 211),
    # lid, lower
    (211, 212, 213, 214, 233, 234, 235, 236, 237, 238, 239, 240, 241, 242, 243, 244),
    (214, 219, 220, 221, 236, 245, 246, 247, 240, 248, 249, 250, 244, 251, 252, 253),
    (221, 226, 227, 228, 247, 254, 255, 256, 250, 257, 258, 259, 253, 260, 261, 262),
    (228, 231, 232, 211, 256, 263, 264, 233, 259, 265, 266, 237, 262, 267, 268, 241),
    # bottom
    (269, 269, 269, 269, 278, 279, 280, 281, 274, 275, 276, 277, 270, 271, 272, 273),
    (269, 269, 269, 269, 281, 288, 289, 290, 277, 285, 286, 287, 273, 282, 283, 284),
    (269, 269, 269, 269, 290, 297, 298, 299, 287, 294, 295, 296, 284, 291, 292, 293),
    (269, 269, 269, 269, 299, 304, 305, 278, 296, 302, 303, 274, 293, 300, 301, 270),
]

# The 306 control points (x, y, z), z up; index = position in this list.
_VERTEX_TEXT = """
1.4 0 2.4  1.4 -0.784 2.4  0.784 -1.4 2.4  0 -1.4 2.4
1.3375 0 2.53125  1.3375 -0.749 2.53125  0.749 -1.3375 2.53125  0 -1.3375 2.53125
1.4375 0 2.53125  1.4375 -0.805 2.53125  0.805 -1.4375 2.53125  0 -1.4375 2.53125
1.5 0 2.4  1.5 -0.84 2.4  0.84 -1.5 2.4  0 -1.5 2.4
-0.784 -1.4 2.4  -1.4 -0.784 2.4  -1.4 0 2.4
-0.749 -1.3375 2.53125  -1.3375 -0.749 2.53125  -1.3375 0 2.53125
-0.805 -1.4375 2.53125  -1.4375 -0.805 2.53125  -1.4375 0 2.53125
-0.84 -1.5 2.4  -1.5 -0.84 2.4  -1.5 0 2.4
-1.4 0.784 2.4  -0.784 1.4 2.4  0 1.4 2.4
-1.3375 0.749 2.53125  -0.749 1.3375 2.53125  0 1.3375 2.53125
-1.4375 0.805 2.53125  -0.805 1.4375 2.53125  0 1.4375 2.53125
-1.5 0.84 2.4  -0.84 1.5 2.4  0 1.5 2.4
0.784 1.4 2.4  1.4 0.784 2.4
0.749 1.3375 2.53125  1.3375 0.749 2.53125
0.805 1.4375 2.53125  1.4375 0.805 2.53125
0.84 1.5 2.4  1.5 0.84 2.4
1.75 0 1.875  1.75 -0.98 1.875  0.98 -1.75 1.875  0 -1.75 1.875
2 0 1.35  2 -1.12 1.35  1.12 -2 1.35  0 -2 1.35
2 0 0.9  2 -1.12 0.9  1.12 -2 0.9  0 -2 0.9
-0.98 -1.75 1.875  -1.75 -0.98 1.875  -1.75 0 1.875
-1.12 -2 1.35  -2 -1.12 1.35  -2 0 1.35
-1.12 -2 0.9  -2 -1.12 0.9  -2 0 0.9
-1.75 0.98 1.875  -0.98 1.75 1.875  0 1.75 1.875
-2 1.12 1.35  -1.12 2 1.35  0 2 1.35
-2 1.12 0.9  -1.12 2 0.9  0 2 0.9
0.98 1.75 1.875  1.75 0.98 1.875
1.12 2 1.35  2 1.12 1.35
1.12 2 0.9  2 1.12 0.9
2 0 0.45  2 -1.12 0.45  1.12 -2 0.45  0 -2 0.45
1.5 0 0.225  1.5 -0.84 0.225  0.84 -1.5 0.225  0 -1.5 0.225
1.5 0 0.15  1.5 -0.84 0.15  0.84 -1.5 0.15  0 -1.5 0.15
-1.12 -2 0.45  -2 -1.12 0.45  -2 0 0.45
-0.84 -1.5 0.225  -1.5 -0.84 0.225  -1.5 0 0.225
-0.84 -1.5 0.15  -1.5 -0.84 0.15  -1.5 0 0.15
-2 1.12 0.45  -1.12 2 0.45  0 2 0.45
-1.5 0.84 0.225  -0.84 1.5 0.225  0 1.5 0.225
-1.5 0.84 0.15  -0.84 1.5 0.15  0 1.5 0.15
1.12 2 0.45  2 1.12 0.45
0.84 1.5 0.225  1.5 0.84 0.225
0.84 1.5 0.15  1.5 0.84 0.15
-1.6 0 2.025  -1.6 -0.3 2.025  -1.5 -0.3 2.25  -1.5 0 2.25
-2.3 0 2.025  -2.3 -0.3 2.025  -2.5 -0.3 2.25  -2.5 0 2.25
-2.7 0 2.025  -2.7 -0.3 2.025  -3 -0.3 2.25  -3 0 2.25
-2.7 0 1.8  -2.7 -0.3 1.8  -3 -0.3 1.8  -3 0 1.8
-1.5 0.3 2.25  -1.6 0.3 2.025
-2.5 0.3 2.25  -2.3 0.3 2.025
-3 0.3 2.25  -2.7 0.3 2.025
-3 0.3 1.8  -2.7 0.3 1.8
-2.7 0 1.575  -2.7 -0.3 1.575  -3 -0.3 1.35  -3 0 1.35
-2.5 0 1.125  -2.5 -0.3 1.125  -2.65 -0.3 0.9375  -2.65 0 0.9375
-2 -0.3 0.9  -1.9 -0.3 0.6  -1.9 0 0.6
-3 0.3 1.35  -2.7 0.3 1.575
-2.65 0.3 0.9375  -2.5 0.3 1.125
-1.9 0.3 0.6  -2 0.3 0.9
1.7 0 1.425  1.7 -0.66 1.425  1.7 -0.66 0.6  1.7 0 0.6
2.6 0 1.425  2.6 -0.66 1.425  3.1 -0.66 0.825  3.1 0 0.825
2.3 0 2.1  2.3 -0.25 2.1  2.4 -0.25 2.025  2.4 0 2.025
2.7 0 2.4  2.7 -0.25 2.4  3.3 -0.25 2.4  3.3 0 2.4
1.7 0.66 0.6  1.7 0.66 1.425
3.1 0.66 0.825  2.6 0.66 1.425
2.4 0.25 2.025  2.3 0.25 2.1
3.3 0.25 2.4  2.7 0.25 2.4
2.8 0 2.475  2.8 -0.25 2.475  3.525 -0.25 2.49375  3.525 0 2.49375
2.9 0 2.475  2.9 -0.15 2.475  3.45 -0.15 2.5125  3.45 0 2.5125
2.8 0 2.4  2.8 -0.15 2.4  3.2 -0.15 2.4  3.2 0 2.4
3.525 0.25 2.49375  2.8 0.25 2.475
3.45 0.15 2.5125  2.9 0.15 2.475
3.2 0.15 2.4  2.8 0.15 2.4
0 0 3.15  0 -0.002 3.15  0.002 0 3.15
0.8 0 3.15  0.8 -0.45 3.15  0.45 -0.8 3.15  0 -0.8 3.15
0 0 2.85
0.2 0 2.7  0.2 -0.112 2.7  0.112 -0.2 2.7  0 -0.2 2.7
-0.002 0 3.15
-0.45 -0.8 3.15  -0.8 -0.45 3.15  -0.8 0 3.15
-0.112 -0.2 2.7  -0.2 -0.112 2.7  -0.2 0 2.7
0 0.002 3.15
-0.8 0.45 3.15  -0.45 0.8 3.15  0 0.8 3.15
-0.2 0.112 2.7  -0.112 0.2 2.7  0 0.2 2.7
0.45 0.8 3.15  0.8 0.45 3.15
0.112 0.2 2.7  0.2 0.112 2.7
0.4 0 2.55  0.4 -0.224 2.55  0.224 -0.4 2.55  0 -0.4 2.55
1.3 0 2.55  1.3 -0.728 2.55  0.728 -1.3 2.55  0 -1.3 2.55
1.3 0 2.4  1.3 -0.728 2.4  0.728 -1.3 2.4  0 -1.3 2.4
-0.224 -0.4 2.55  -0.4 -0.224 2.55  -0.4 0 2.55
-0.728 -1.3 2.55  -1.3 -0.728 2.55  -1.3 0 2.55
-0.728 -1.3 2.4  -1.3 -0.728 2.4  -1.3 0 2.4
-0.4 0.224 2.55  -0.224 0.4 2.55  0 0.4 2.55
-1.3 0.728 2.55  -0.728 1.3 2.55  0 1.3 2.55
-1.3 0.728 2.4  -0.728 1.3 2.4  0 1.3 2.4
0.224 0.4 2.55  0.4 0.224 2.55
0.728 1.3 2.55  1.3 0.728 2.55
0.728 1.3 2.4  1.3 0.728 2.4
0 0 0
1.5 0 0.15  1.5 0.84 0.15  0.84 1.5 0.15  0 1.5 0.15
1.5 0 0.075  1.5 0.84 0.075  0.84 1.5 0.075  0 1.5 0.075
1.425 0 0  1.425 0.798 0  0.798 1.425 0  0 1.425 0
-0.84 1.5 0.15  -1.5 0.84 0.15  -1.5 0 0.15
-0.84 1.5 0.075  -1.5 0.84 0.075  -1.5 0 0.075
-0.798 1.425 0  -1.425 0.798 0  -1.425 0 0
-1.5 -0.84 0.15  -0.84 -1.5 0.15  0 -1.5 0.15
-1.5 -0.84 0.075  -0.84 -1.5 0.075  0 -1.5 0.075
-1.425 -0.798 0  -0.798 -1.425 0  0 -1.425 0
0.84 -1.5 0.15  1.5 -0.84 0.15
0.84 -1.5 0.075  1.5 -0.84 0.075
0.798 -1.425 0  1.425 -0.798 0
"""


def _parse_vertices(text):
    nums = [float(t) for t in text.split()]
    if len(nums) % 3:
        raise ValueError("control point data is not a multiple of 3 numbers")
    return [tuple(nums[i:i + 3]) for i in range(0, len(nums), 3)]


VERTICES = _parse_vertices(_VERTEX_TEXT)
assert len(VERTICES) == 306, len(VERTICES)
assert len(PATCHES) == 32 and all(len(p) == 16 for p in PATCHES)
assert all(0 <= i < 306 for p in PATCHES for i in p)

WELD_EPS = 1e-5  # quantisation step for welding seam vertices
WELD_MIN_COS = 0.5  # samples weld only if their normals are this close


# --- small vector helpers -------------------------------------------------

def sub(a, b):
    return (a[0] - b[0], a[1] - b[1], a[2] - b[2])


def add(a, b):
    return (a[0] + b[0], a[1] + b[1], a[2] + b[2])


def dot(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def cross(a, b):
    return (a[1] * b[2] - a[2] * b[1],
            a[2] * b[0] - a[0] * b[2],
            a[0] * b[1] - a[1] * b[0])


def length(a):
    return math.sqrt(dot(a, a))


def normalize(a):
    n = length(a)
    return (a[0] / n, a[1] / n, a[2] / n)


def to_y_up(p):
    """z-up (x, y, z) -> y-up (x, z, -y); a proper rotation, so it also maps normals."""
    return (p[0], p[2], -p[1])


# --- Bezier evaluation ----------------------------------------------------

def bernstein(t):
    s = 1.0 - t
    return (s * s * s, 3.0 * t * s * s, 3.0 * t * t * s, t * t * t)


def bernstein_deriv(t):
    s = 1.0 - t
    return (-3.0 * s * s, 3.0 * s * s - 6.0 * t * s, 6.0 * t * s - 3.0 * t * t, 3.0 * t * t)


def eval_patch(cp, u, v):
    """Point and partial derivatives of a bicubic patch.

    cp[r][c] is the control point in row r, column c; u runs along a row
    (over columns), v across rows.
    """
    bu, bv = bernstein(u), bernstein(v)
    du, dv = bernstein_deriv(u), bernstein_deriv(v)
    p = [0.0, 0.0, 0.0]
    pu = [0.0, 0.0, 0.0]
    pv = [0.0, 0.0, 0.0]
    for r in range(4):
        for c in range(4):
            q = cp[r][c]
            w, wu, wv = bv[r] * bu[c], bv[r] * du[c], dv[r] * bu[c]
            for k in range(3):
                p[k] += w * q[k]
                pu[k] += wu * q[k]
                pv[k] += wv * q[k]
    return tuple(p), tuple(pu), tuple(pv)


def patch_normal(cp, u, v, scale):
    """Unit normal pu x pv; where that degenerates, step towards the patch centre."""
    for step in (0.0, 1e-4, 1e-3, 1e-2, 5e-2):
        uu = u + (0.5 - u) * step * 2.0
        vv = v + (0.5 - v) * step * 2.0
        _, pu, pv = eval_patch(cp, uu, vv)
        n = cross(pu, pv)
        if length(n) > 1e-9 * scale * scale:
            return normalize(n)
    raise ValueError("could not find a normal at u=%g v=%g" % (u, v))


# --- tessellation ---------------------------------------------------------

def tessellate(segments):
    """Return (positions, normals, triangles), all y-up, welded and oriented."""
    positions = []     # welded vertex positions
    normal_sums = []   # summed unit normals of all samples welded together
    index_of = {}      # quantised position -> welded indices at that position

    def weld(p, n):
        # Samples at the same (quantised) position share a vertex when their
        # normals agree. Smooth seams and the poles always do; the one place
        # two surfaces merely touch (the handle's lower end meets a body
        # control point) keeps two vertices, so no normal is averaged across
        # a crease.
        key = tuple(int(round(c / WELD_EPS)) for c in p)
        candidates = index_of.setdefault(key, [])
        for i in candidates:
            if dot(normalize(normal_sums[i]), n) > WELD_MIN_COS:
                normal_sums[i] = add(normal_sums[i], n)
                return i
        i = len(positions)
        candidates.append(i)
        positions.append(p)
        normal_sums.append(n)
        return i

    quads = []  # (a, b, c, d) welded indices of each grid cell, in grid order
    for patch in PATCHES:
        cp = [[VERTICES[patch[4 * r + c]] for c in range(4)] for r in range(4)]
        scale = max(max(abs(x) for x in q) for row in cp for q in row) or 1.0
        grid = []
        for j in range(segments + 1):
            v = j / segments
            row = []
            for i in range(segments + 1):
                u = i / segments
                p, _, _ = eval_patch(cp, u, v)
                n = patch_normal(cp, u, v, scale)
                row.append(weld(to_y_up(p), to_y_up(n)))
            grid.append(row)
        for j in range(segments):
            for i in range(segments):
                quads.append((grid[j][i], grid[j][i + 1], grid[j + 1][i + 1], grid[j + 1][i]))

    normals = []
    for s in normal_sums:
        if length(s) < 1e-9:
            raise ValueError("welded normals cancel out")
        normals.append(normalize(s))

    triangles = []
    dropped = 0
    flipped = 0
    for a, b, c, d in quads:
        for tri in ((a, b, c), (a, c, d)):
            x, y, z = tri
            if x == y or y == z or x == z:
                dropped += 1
                continue
            g = cross(sub(positions[y], positions[x]), sub(positions[z], positions[x]))
            if length(g) < 1e-12:
                dropped += 1
                continue
            vn = add(add(normals[x], normals[y]), normals[z])
            if dot(g, vn) < 0.0:
                tri = (x, z, y)
                flipped += 1
            triangles.append(tri)
    return positions, normals, triangles, dropped, flipped


def fmt(x):
    """At most 6 significant digits, no exponent, no negative zero."""
    if abs(x) < 5e-7:
        return "0"
    s = "%.6g" % x
    if "e" in s:
        s = ("%.6f" % x).rstrip("0").rstrip(".")
    return s


def write_obj(path, segments, positions, normals, triangles):
    with open(path, "w", encoding="ascii", newline="\n") as f:
        f.write("# Utah teapot: Martin Newell's 1975 Bezier patch data (public domain),\n")
        f.write("# 32 bicubic patches / 306 control points, tessellated %dx%d per patch\n"
                % (segments, segments))
        f.write("# by tools/teapot.py; y is up. %d vertices, %d triangles.\n"
                % (len(positions), len(triangles)))
        for p in positions:
            f.write("v %s %s %s\n" % (fmt(p[0]), fmt(p[1]), fmt(p[2])))
        for n in normals:
            f.write("vn %s %s %s\n" % (fmt(n[0]), fmt(n[1]), fmt(n[2])))
        for t in triangles:
            a, b, c = (i + 1 for i in t)
            f.write("f %d//%d %d//%d %d//%d\n" % (a, a, b, b, c, c))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("output", help="path of the OBJ file to write")
    ap.add_argument("--segments", type=int, default=8,
                    help="grid cells per patch side (default 8)")
    args = ap.parse_args(argv)
    if args.segments < 1:
        ap.error("--segments must be at least 1")
    positions, normals, triangles, dropped, flipped = tessellate(args.segments)
    write_obj(args.output, args.segments, positions, normals, triangles)
    lo = [min(p[k] for p in positions) for k in range(3)]
    hi = [max(p[k] for p in positions) for k in range(3)]
    print("wrote %s: %d vertices, %d triangles (%d degenerate dropped, %d rewound)"
          % (args.output, len(positions), len(triangles), dropped, flipped))
    print("bbox min (%.4f, %.4f, %.4f) max (%.4f, %.4f, %.4f)" % (*lo, *hi))
    return 0


if __name__ == "__main__":
    sys.exit(main())
