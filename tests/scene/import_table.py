#!/usr/bin/env python3
"""Imports every OBJ and COLLADA file of assimp-testmodels and prints the outcome table
(file, outcome, triangles, materials, named import differences, warnings) as Markdown.

Usage: import_table.py SHADEVAL [MODELS_DIR] [OUT_DIR]
Exit 1 when any import crashed (a signal, or an exit code other than 0 and 2) or printed no
message on failure; the table is printed either way.
"""
import collections
import json
import os
import pathlib
import shutil
import subprocess
import sys
import tempfile

shadeval = sys.argv[1]
models = pathlib.Path(sys.argv[2] if len(sys.argv) > 2 else "/usr/share/assimp/models")
own_out = len(sys.argv) <= 3
out = pathlib.Path(sys.argv[3]) if not own_out else pathlib.Path(tempfile.mkdtemp())
if not (models / "OBJ").is_dir():
    # ./dev installs the package: in CI (CI set) a missing one fails instead of skipping.
    if os.environ.get("CI"):
        print(f"assimp-testmodels is not installed under CI ({models} is missing)")
        sys.exit(1)
    print(f"assimp-testmodels is not installed ({models} is missing): skipped")
    sys.exit(77)
files = sorted(p for d in ("OBJ", "Collada", "invalid") for p in (models / d).glob("*")
               if p.suffix.lower() in (".obj", ".dae"))
bad = 0
print("| file | outcome | triangles | materials | named import differences | warnings |")
print("|---|---|---|---|---|---|")
for f in files:
    rel = f.relative_to(models)
    scene = out / (f.stem.replace(" ", "_") + "-" + f.parent.name + ".json")
    r = subprocess.run([shadeval, "import", str(f), "-o", str(scene)], capture_output=True,
                       text=True, errors="replace", timeout=600)
    if r.returncode == 0:
        j = json.loads(scene.read_text())
        imp = j["_import"]
        tris = sum(o["triangles"] for o in imp["objects"])
        diffs = collections.Counter(d["id"] for d in imp["differences"])
        wc = collections.Counter()
        for w in imp["warnings"]:
            wc[w["id"]] += w["count"]
        warns = ", ".join(f"{k} x{v}" for k, v in wc.items())
        dtext = ", ".join(f"{k} x{v}" if v > 1 else k for k, v in sorted(diffs.items()))
        print(f"| {rel} | scene | {tris} | {len(j['materials'])} | {dtext or '-'} | "
              f"{warns or '-'} |")
    else:
        msg = (r.stderr.strip().splitlines() or ["(no message)"])[-1]
        msg = msg.replace("|", "/").replace(str(models) + "/", "")
        if r.returncode != 2 or msg == "(no message)":
            bad += 1
            msg = f"CRASH rc={r.returncode}: {msg}"
        print(f"| {rel} | error (exit {r.returncode}) | - | - | - | {msg[:160]} |")
if own_out:
    shutil.rmtree(out, ignore_errors=True)
print(f"{len(files)} files, {bad} crashed")
sys.exit(1 if bad else 0)
