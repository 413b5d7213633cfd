#!/usr/bin/env python3
"""Write a large smooth closed mesh and a scene that renders it, for set-up measurements.

A sphere of radius 1 with a smooth ripple r = 1 + A sin(K theta) cos(K phi), as a
latitude-longitude grid: LON segments around, LAT rings from pole to pole, one shared vertex
per grid point and one at each pole, so 2 * LON * (LAT - 1) triangles. Every corner has a
`vn` (the normalised sum of the facet cross products around the vertex, the spec's own rule
for computed normals), written as `f i//i j//j k//k`, so the loader takes the vn path.

The scene beside it (NAME.json next to NAME.obj) is 640x480 at 1 spp: the mesh above a
ground plane, lit by a directional and a point light, both casting shadows.

Deterministic: the same arguments always produce the same bytes.
Usage: python3 perf/bumpy_sphere.py OUT_DIR [--triangles 1000000] [--name NAME]
"""

import argparse
import json
import math
import os


def fmt(x):
    # 9 significant digits: positions and normals survive the round trip to float exactly.
    s = "%.9g" % x
    return "0" if s in ("-0", "0") else s


def grid_size(triangles):
    # 2 * lon * (lat - 1) >= triangles with lon = 2 (lat - 1): about square cells.
    rings = max(2, math.ceil(math.sqrt(triangles / 4.0) - 1e-9))
    return 2 * rings, rings + 1


def positions(lon, lat, amp, waves):
    def point(theta, phi):
        r = 1.0 + amp * math.sin(waves * theta) * math.cos(waves * phi)
        s = math.sin(theta)
        return (r * s * math.cos(phi), r * math.cos(theta), -r * s * math.sin(phi))

    out = [(0.0, 1.0, 0.0)]  # north pole (theta = 0: the ripple vanishes there)
    for i in range(1, lat):
        theta = math.pi * i / lat
        for j in range(lon):
            out.append(point(theta, 2.0 * math.pi * j / lon))
    out.append((0.0, -1.0, 0.0))  # south pole
    return out


def triangles(lon, lat):
    # 0-based; ring i (1..lat-1) holds vertices 1 + (i-1) lon ... Counter-clockwise from
    # outside: phi grows counter-clockwise seen from +y, theta downward.
    def v(i, j):
        return 1 + (i - 1) * lon + j % lon

    south = 1 + (lat - 1) * lon
    out = []
    for j in range(lon):
        out.append((0, v(1, j), v(1, j + 1)))
    for i in range(1, lat - 1):
        for j in range(lon):
            a, b, c, d = v(i, j), v(i + 1, j), v(i + 1, j + 1), v(i, j + 1)
            out.append((a, b, c))
            out.append((a, c, d))
    for j in range(lon):
        out.append((v(lat - 1, j), south, v(lat - 1, j + 1)))
    return out


def vertex_normals(pos, tris):
    sums = [[0.0, 0.0, 0.0] for _ in pos]
    for a, b, c in tris:
        pa, pb, pc = pos[a], pos[b], pos[c]
        ux, uy, uz = pb[0] - pa[0], pb[1] - pa[1], pb[2] - pa[2]
        vx, vy, vz = pc[0] - pa[0], pc[1] - pa[1], pc[2] - pa[2]
        n = (uy * vz - uz * vy, uz * vx - ux * vz, ux * vy - uy * vx)
        for k in (a, b, c):
            s = sums[k]
            s[0] += n[0]
            s[1] += n[1]
            s[2] += n[2]
    out = []
    for s in sums:
        length = math.sqrt(s[0] * s[0] + s[1] * s[1] + s[2] * s[2])
        out.append((s[0] / length, s[1] / length, s[2] / length))
    return out


def scene(name):
    return {
        "format": "shadeval-scene/1",
        "name": name,
        "description": "Set-up measurement scene written by perf/bumpy_sphere.py: a smooth "
        "bumpy sphere (OBJ with vn) above a ground plane, two shadowed lights.",
        "image": {"width": 640, "height": 480, "samples_per_pixel": 1},
        "camera": {"type": "perspective", "position": [0, 1.2, 4.2], "look_at": [0, -0.1, 0],
                   "up": [0, 1, 0], "fov_y": 40},
        "background": [0.05, 0.05, 0.08],
        "ambient": [0.1, 0.1, 0.1],
        "lights": [
            {"type": "directional", "direction": [-0.5, -1, -0.4], "color": [1, 0.95, 0.9],
             "intensity": 0.8, "shadows": True},
            {"type": "point", "position": [-3, 3, 3], "color": [0.5, 0.6, 0.8],
             "intensity": 0.4, "falloff": "none", "shadows": True},
        ],
        "materials": {
            "mesh": {"color": [0.8, 0.5, 0.2], "ka": 1, "kd": 0.7, "ks": 0.4,
                     "shininess": 50, "specular": "phong"},
            "ground": {"color": [0.6, 0.6, 0.6], "ka": 1, "kd": 0.8, "ks": 0},
        },
        "objects": [
            {"type": "mesh", "file": name + ".obj", "smooth": True, "material": "mesh"},
            {"type": "plane", "point": [0, -1.2, 0], "normal": [0, 1, 0],
             "material": "ground"},
        ],
    }


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("out_dir")
    ap.add_argument("--triangles", type=int, default=1000000, help="about this many")
    ap.add_argument("--name", help="file names (default: sphere-<triangles>)")
    ap.add_argument("--amp", type=float, default=0.05, help="ripple amplitude")
    ap.add_argument("--waves", type=int, default=9, help="ripples per half turn")
    a = ap.parse_args()

    lon, lat = grid_size(a.triangles)
    pos = positions(lon, lat, a.amp, a.waves)
    tris = triangles(lon, lat)
    nrm = vertex_normals(pos, tris)
    name = a.name or "sphere-%d" % len(tris)
    os.makedirs(a.out_dir, exist_ok=True)
    with open(os.path.join(a.out_dir, name + ".obj"), "w", newline="\n") as f:
        f.write("# bumpy sphere from perf/bumpy_sphere.py: %d vertices, %d triangles\n"
                % (len(pos), len(tris)))
        f.writelines("v %s %s %s\n" % (fmt(p[0]), fmt(p[1]), fmt(p[2])) for p in pos)
        f.writelines("vn %s %s %s\n" % (fmt(n[0]), fmt(n[1]), fmt(n[2])) for n in nrm)
        f.writelines("f %d//%d %d//%d %d//%d\n" % (a + 1, a + 1, b + 1, b + 1, c + 1, c + 1)
                     for a, b, c in tris)
    with open(os.path.join(a.out_dir, name + ".json"), "w", newline="\n") as f:
        json.dump(scene(name), f, indent=2)
        f.write("\n")
    print("%s: %d vertices, %d triangles" % (name, len(pos), len(tris)))


if __name__ == "__main__":
    main()
