#!/usr/bin/env python3
"""perf-scale-sweep-smoke: scale_sweep's two smallest points at a small image size, one run.

    scale_sweep_smoke.py SCALE_SWEEP WORK_DIR

Checks that scale_sweep.json, .txt and .svg are written, that every number in the JSON is
finite and the measured times, rays, ns per ray and peak memory are positive (`shadeval
render`'s too), that the renderer alone's memory floor is well under the command's; that
`--povray /nonexistent` exits 3 with a message naming povray; and that a bad --points is a
usage error (exit 2)."""
import json
import math
import os
import shutil
import subprocess
import sys


def fail(msg):
    print("FAIL: " + msg)
    sys.exit(1)


def numbers(value, path=""):
    if isinstance(value, bool) or value is None:
        return
    if isinstance(value, (int, float)):
        yield path, value
    elif isinstance(value, dict):
        for k, v in value.items():
            yield from numbers(v, f"{path}.{k}")
    elif isinstance(value, list):
        for i, v in enumerate(value):
            yield from numbers(v, f"{path}[{i}]")


def main():
    exe, work = sys.argv[1], sys.argv[2]
    shutil.rmtree(work, ignore_errors=True)
    out = os.path.join(work, "out")
    r = subprocess.run([exe, "--points", "crowd:10,mesh:1000", "--scale", "0.5", "--runs", "1",
                        "--out", out], capture_output=True, text=True, timeout=300)
    print(r.stdout)
    print(r.stderr, file=sys.stderr)
    if r.returncode != 0:
        fail(f"scale_sweep exited {r.returncode}")
    for ext in ("json", "txt", "svg"):
        if not os.path.getsize(os.path.join(out, "scale_sweep." + ext)):
            fail(f"scale_sweep.{ext} is empty")
    with open(os.path.join(out, "scale_sweep.json")) as f:
        doc = json.load(f)
    for path, v in numbers(doc):
        if not math.isfinite(v):
            fail(f"{path} = {v} is not finite")
    points = doc["points"]
    if [p["name"] for p in points] != ["crowd-10", "mesh-1000"]:
        fail(f"points {[p['name'] for p in points]}")
    # POV-Ray prints its times to 1 ms: parse + bounding of these small scenes can read 0.000
    # (and so can the set-up ratio), so those are only checked to be >= 0.
    positive = {
        "povray": ["trace_s", "camera_rays", "rays", "ns_per_ray", "peak_rss_mb"],
        "reference": ["load_s", "setup_s", "loop_s", "primary_rays", "shadow_rays", "rays",
                      "ns_per_ray", "peak_rss_mb"],
    }
    for p in points:
        if p["width"] <= 0 or p["height"] <= 0:
            fail(f"{p['name']}: size {p['width']}x{p['height']}")
        for who, keys in positive.items():
            if "error" in p[who]:
                fail(f"{p['name']} {who}: {p[who]['error']}")
            for k in keys:
                if not p[who][k] > 0:
                    fail(f"{p['name']}.{who}.{k} = {p[who][k]}, expected > 0")
        if not p["povray"]["parse_bounding_s"] >= 0:
            fail(f"{p['name']}.povray.parse_bounding_s = {p['povray']['parse_bounding_s']}")
        for k, lo in (("trace_ratio", 0.0), ("setup_ratio", -1.0)):
            if not (isinstance(p[k], (int, float)) and p[k] > lo):
                fail(f"{p['name']}.{k} = {p[k]}, expected a number > {lo}")
        for k in ("peak_rss_mb", "wall_s"):
            if "error" in p["cli"] or not p["cli"][k] > 0:
                fail(f"{p['name']}.cli = {p['cli']}, expected {k} > 0")
    floor = doc["empty_scene_rss_mb"]
    if not all(floor[k] > 0 for k in ("povray", "reference", "cli")):
        fail(f"empty_scene_rss_mb {floor}")
    # The reference runs link the renderer alone: OpenImageIO (some 120 MB in Debian's build,
    # which `shadeval render` loads) must not be in them.
    if not floor["reference"] < 0.5 * floor["cli"]:
        fail(f"empty_scene_rss_mb {floor}: the renderer alone should take well under half of "
             "`shadeval render`'s floor (has scale_reference linked the image files?)")
    with open(os.path.join(out, "scale_sweep.svg")) as f:
        svg = f.read()
    if "<svg" not in svg or "ns per ray" not in svg or "crowd reference" not in svg:
        fail("scale_sweep.svg lacks the plot's axes or series")

    r = subprocess.run([exe, "--points", "crowd:10", "--povray", "/nonexistent", "--out",
                        os.path.join(work, "missing")], capture_output=True, text=True,
                       timeout=60)
    if r.returncode != 3 or "povray" not in r.stderr:
        fail(f"--povray /nonexistent: exit {r.returncode}, stderr {r.stderr!r}; expected exit 3 "
             "naming povray")
    r = subprocess.run([exe, "--points", "tower:5", "--out", os.path.join(work, "bad")],
                       capture_output=True, text=True, timeout=60)
    if r.returncode != 2:
        fail(f"--points tower:5: exit {r.returncode}, expected 2")
    print("OK")


main()
