#!/usr/bin/env python3
"""Distributed validation end to end with the real binary (docs/distributed.md), on a few
tiny scenes with the reference and POV-Ray, so each part takes seconds.

  distributed_test.py merge  SHADEVAL WORK   3 concurrent shards on one shared cache, merged,
                                             equal the unsharded report; a missing shard, a
                                             part of another scene set / shard count, a folder
                                             that is no part, bad --shard values: exit 2.
  distributed_test.py cache  SHADEVAL WORK   4 concurrent writers on overlapping jobs leave
                                             only valid entries and fresh results (also after
                                             a scene changes); a corrupted entry is rendered
                                             again with a warning; temporaries of dead
                                             writers are swept, a live writer's are kept.
Exit 0 when every check holds; the failed checks are printed otherwise.
"""
import json
import os
import re
import shutil
import signal
import socket
import subprocess
import sys
import time

FAILED = []


def check(cond, what):
    print(("ok   " if cond else "FAIL ") + what, flush=True)
    if not cond:
        FAILED.append(what)


def scene(name, width, height, ks, lights):
    ls = [{"type": "point", "position": [2 + i, 3, 2 - i]} for i in range(lights)]
    return json.dumps({
        "format": "shadeval-scene/1", "name": name, "description": "distributed test",
        "image": {"width": width, "height": height},
        "camera": {"type": "perspective", "position": [0, 1, 4], "look_at": [0, 0, 0],
                   "fov_y": 45},
        "lights": ls,
        "materials": {"m": {"kd": 0.6, "ks": ks, "shininess": 30}},
        "objects": [{"type": "sphere", "center": [0, 0, 0], "radius": 1, "material": "m"},
                    {"type": "plane", "point": [0, -1, 0], "normal": [0, 1, 0],
                     "material": "m"}]})


def make_suite(work, names=("alpha", "beta", "gamma", "delta")):
    suite = os.path.join(work, "suite")
    os.makedirs(suite, exist_ok=True)
    sizes = [(64, 48, 2), (48, 36, 1), (40, 30, 3), (56, 42, 1)]
    for i, n in enumerate(names):
        w, h, l = sizes[i % len(sizes)]
        with open(os.path.join(suite, n + ".json"), "w") as f:
            f.write(scene(n, w, h, 0.3 + 0.1 * i, l))
    return suite


def run(args, cwd, **kw):
    return subprocess.run(args, cwd=cwd, capture_output=True, text=True, timeout=300, **kw)


def start(args, cwd):
    return subprocess.Popen(args, cwd=cwd, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)


def normalised(path):
    """report.json without what may differ between an unsharded and a merged run: the
    provenance, the timings, the cached flags, and where the cache folder is (the entry's name,
    a content key, and the file name are kept)."""
    with open(path) as f:
        r = json.load(f)
    r.pop("provenance", None)
    for s in r["scenes"]:
        for x in s["results"]:
            x.pop("time_s")
            x.pop("cached")
            if x["exr"]:
                x["exr"] = "/".join(x["exr"].split("/")[-2:])
    return r


def fnv(path):
    h = 1469598103934665603
    with open(path, "rb") as f:
        for b in f.read():
            h = ((h ^ b) * 1099511628211) & 0xFFFFFFFFFFFFFFFF
    return "%016x" % h


def entry_problems(cache):
    """Entries whose meta.json is missing or does not verify, and leftover private folders."""
    bad = []
    for name in sorted(os.listdir(cache)):
        p = os.path.join(cache, name)
        if name.startswith("."):
            bad.append(name + ": left behind")
            continue
        if not os.path.isdir(p):
            continue
        try:
            with open(os.path.join(p, "meta.json")) as f:
                meta = json.load(f)
            for fl in meta["files"]:
                fp = os.path.join(p, fl["name"])
                if os.path.getsize(fp) != fl["size"] or fnv(fp) != fl["hash"]:
                    bad.append(name + "/" + fl["name"] + ": does not verify")
        except (OSError, ValueError, KeyError) as e:
            bad.append(name + ": " + str(e))
    return bad


def validate_args(binary, out, *extra, inputs=("suite",)):
    return [binary, "validate", *inputs, "--renderers", "reference,povray", "--out", out, *extra]


# --- merge -----------------------------------------------------------------------------------

def test_merge(binary, work):
    make_suite(work)
    t0 = time.time()
    full = run(validate_args(binary, "full"), work)
    t_full = time.time() - t0
    check(full.returncode == 0, "unsharded run exits 0 (%s)" % full.stderr[-300:])
    t0 = time.time()
    procs = [start(validate_args(binary, "part%d" % k, "--cache", "shared", "--shard",
                                 "%d/3" % k), work) for k in range(3)]
    outs = [p.communicate(timeout=300) for p in procs]
    t_shards = time.time() - t0
    for k, p in enumerate(procs):
        check(p.returncode == 0, "shard %d/3 exits 0 (%s)" % (k, outs[k][1][-300:]))
    print("unsharded %.1f s, 3 concurrent shards %.1f s" % (t_full, t_shards))
    jobs = []
    for k in range(3):
        with open(os.path.join(work, "part%d" % k, "report.json")) as f:
            sh = json.load(f)["shard"]
        check(sh["k"] == k and sh["n"] == 3, "part%d records shard %d/3" % (k, k))
        jobs += [(j["scene"], j["renderer"]) for j in sh["jobs"]]
        print("shard %d/3: %d jobs, predicted loads %s" % (
            k, len(sh["jobs"]), ["%.3f" % x for x in sh["predicted_load_s"]]))
    expected = sorted((os.path.join("suite", n + ".json"), r)
                      for n in ("alpha", "beta", "delta", "gamma")
                      for r in ("reference", "povray"))
    check(sorted(jobs) == expected,
          "the shards' jobs are every (scene, renderer) job exactly once: %s" % sorted(jobs))
    m = run([binary, "merge", "part0", "part1", "part2", "--out", "merged"], work)
    check(m.returncode == 0, "merge of the 3 parts exits 0 (%s)" % m.stderr[-300:])
    a = normalised(os.path.join(work, "full", "report.json"))
    b = normalised(os.path.join(work, "merged", "report.json"))
    check(a == b, "merged report.json equals the unsharded one (minus timings, cached flags, "
                  "provenance, cache location)")
    check(len(b["scenes"]) == 4 and sum(len(s["results"]) for s in b["scenes"]) == 8,
          "merged report has 4 scenes and 8 rows")
    # Every picture the merged report names is there and is the unsharded run's picture.
    pictures = []
    for s in b["scenes"]:
        pictures.append(s["reference_image"])
        pictures.append(s["viewer_data"])
        for x in s["results"]:
            pictures += [x[k] for k in ("image", "heatmap", "profile", "regions") if x[k]]
    same = all(open(os.path.join(work, "merged", p), "rb").read() ==
               open(os.path.join(work, "full", p), "rb").read()
               for p in pictures if not p.endswith("-data.js"))
    check(same and len(pictures) > 8, "the merged folder holds the unsharded run's %d pictures"
          % len(pictures))
    with open(os.path.join(work, "merged", "report.json")) as f:
        gen = json.load(f)["provenance"]["generation"]
    data_ok = all(gen in open(os.path.join(work, "merged", s["viewer_data"])).read()
                  for s in b["scenes"])
    check(data_ok, "the viewer's data is rebuilt with the merged report's generation")
    html = open(os.path.join(work, "merged", "index.html")).read()
    check(gen in html and html.count('data-renderer="povray"') >= 4,
          "index.html is the merged report's (its generation, a povray cell per scene)")

    # A missing shard: exit 2, naming which and the parts given.
    m = run([binary, "merge", "part0", "part2", "--out", "m-missing"], work)
    check(m.returncode == 2 and "missing shard 1/3" in m.stderr and "part0" in m.stderr
          and "part2" in m.stderr, "missing shard 1/3 refused with exit 2: " + m.stderr.strip())
    check(not os.path.exists(os.path.join(work, "m-missing", "report.json")),
          "a refused merge writes no report")
    # The same shard twice.
    m = run([binary, "merge", "part0", "part0", "part1", "part2", "--out", "m-dup"], work)
    check(m.returncode == 2 and "both shard 0/3" in m.stderr, "a shard given twice refused: "
          + m.stderr.strip())
    # A part of a run with another shard count.
    run(validate_args(binary, "four1", "--cache", "shared", "--shard", "1/4"), work)
    m = run([binary, "merge", "part0", "four1", "part2", "--out", "m-four"], work)
    check(m.returncode == 2 and "four1" in m.stderr and "shard count" in m.stderr,
          "a part of a 4-shard run refused: " + m.stderr.strip())
    # A part of another scene set: one scene edited (same file names) before its shard ran.
    with open(os.path.join(work, "suite", "beta.json"), "w") as f:
        f.write(scene("beta", 48, 36, 0.9, 1))
    other = run(validate_args(binary, "other1", "--cache", "shared", "--shard", "1/3"), work)
    check(other.returncode == 0, "shard of the edited set runs")
    m = run([binary, "merge", "part0", "other1", "part2", "--out", "m-other"], work)
    check(m.returncode == 2 and "other1" in m.stderr and "scene set" in m.stderr,
          "a part of another scene set refused, naming it: " + m.stderr.strip())
    # A folder that is no part (the unsharded report).
    m = run([binary, "merge", "full", "--out", "m-full"], work)
    check(m.returncode == 2 and "full" in m.stderr and "shard" in m.stderr,
          "an unsharded report folder refused as a part: " + m.stderr.strip())
    m = run([binary, "merge", "nowhere", "--out", "m-none"], work)
    check(m.returncode == 2 and "nowhere" in m.stderr, "a missing folder refused: "
          + m.stderr.strip())
    for bad, words in (("3/3", "0 <= K < N, got 3/3"), ("1", "K/N"), ("-1/2", "K/N"),
                       ("0/0", "got 0/0")):
        v = run(validate_args(binary, "bad", "--shard", bad), work)
        check(v.returncode == 2 and words in v.stderr, "--shard %s: exit 2 '%s' (%s)"
              % (bad, words, v.stderr.strip()))


# --- cache -----------------------------------------------------------------------------------

def host_name():
    return re.sub(r"[^A-Za-z0-9.]", "_", socket.gethostname()) or "host"


def dead_pid():
    p = subprocess.Popen(["true"])
    p.wait()
    return p.pid


def test_cache(binary, work):
    make_suite(work)
    # What each scene's rows should be: a run on its own cache.
    solo = run(validate_args(binary, "solo"), work)
    check(solo.returncode == 0, "single run exits 0")
    want = normalised(os.path.join(work, "solo", "report.json"))

    def concurrent_round(tag, writers=4):
        # Fully overlapping jobs: every writer needs every entry at the same moment.
        procs = []
        for i in range(writers):
            extra = ["--cache", "shared"]
            procs.append(start(validate_args(binary, "%s%d" % (tag, i), *extra), work))
        outs = [p.communicate(timeout=300) for p in procs]
        codes = [p.returncode for p in procs]
        check(codes == [0] * writers, "%s: %d concurrent writers exit 0 (%s)"
              % (tag, writers, [o[1][-200:] for o, c in zip(outs, codes) if c]))
        reports = [normalised(os.path.join(work, "%s%d" % (tag, i), "report.json"))
                   for i in range(writers)]
        return reports, outs

    reports, outs = concurrent_round("w")
    check(not any("failed verification" in o[1] for o in outs),
          "no writer reports another's fresh entry as failing verification")
    check(all(r == want for r in reports), "each of 4 concurrent writers reports what a lone "
                                           "run does")
    problems = entry_problems(os.path.join(work, "shared"))
    check(problems == [], "the shared cache holds only valid entries: %s" % problems)
    entries = sorted(os.listdir(os.path.join(work, "shared")))
    kinds = {}
    for e in entries:
        kinds[e.split("-")[0]] = kinds.get(e.split("-")[0], 0) + 1
    check(kinds.get("reference") == 4 and kinds.get("povray") == 4 and
          kinds.get("compare") == 4, "one entry per key (4 reference, 4 povray, 4 compare): %s"
          % kinds)

    # Not stale: a scene changes, 4 writers again; rows follow the new content.
    with open(os.path.join(work, "suite", "gamma.json"), "w") as f:
        f.write(scene("gamma", 40, 30, 0.85, 2))
    solo2 = run(validate_args(binary, "solo2"), work)
    want2 = normalised(os.path.join(work, "solo2", "report.json"))
    check(want2 != want, "the edited scene changes the lone run's report")
    reports, _ = concurrent_round("x")
    check(all(r == want2 for r in reports), "after the edit, 4 concurrent writers report the "
                                            "new rows, none a stale one")
    check(entry_problems(os.path.join(work, "shared")) == [], "still only valid entries")

    # A corrupted entry is rendered again with a warning, never served.
    shared = os.path.join(work, "shared")
    # An entry the current suite uses (the cache also holds the edited scene's old entries).
    with open(os.path.join(work, "x0", "report.json")) as f:
        row = next(x for x in json.load(f)["scenes"][0]["results"] if x["renderer"] == "povray")
    ref_entry = os.path.dirname(os.path.normpath(os.path.join(work, "x0", row["exr"])))
    check(os.path.dirname(ref_entry) == shared, "the row's render is in the shared cache")
    img = os.path.join(ref_entry, "image.exr")
    data = bytearray(open(img, "rb").read())
    data[len(data) // 2] ^= 0xFF
    open(img, "wb").write(bytes(data))
    c = run(validate_args(binary, "corrupt", "--cache", "shared"), work)
    warned = [l for l in c.stderr.splitlines() if "failed verification" in l]
    check(c.returncode == 0 and len(warned) == 1 and os.path.basename(ref_entry) in warned[0],
          "the corrupted entry, and only it, is reported: %s" % warned)
    rows = [x for s in json.load(open(os.path.join(work, "corrupt", "report.json")))["scenes"]
            for x in s["results"] if x["renderer"] == "povray"]
    check(sum(1 for x in rows if not x["cached"]) == 1,
          "exactly the corrupted render is rendered again (%d of %d povray rows not cached)"
          % (sum(1 for x in rows if not x["cached"]), len(rows)))
    check(normalised(os.path.join(work, "corrupt", "report.json")) == want2,
          "the run with the corrupted entry reports the right rows")
    check(entry_problems(shared) == [], "the corrupted entry was replaced by a valid one")

    # Leftovers of writers that died: swept; a live writer's: kept.
    dead, live, host = dead_pid(), os.getpid(), host_name()
    planted = {
        ".stage-%s-%d-0-reference-0000000000000000" % (host, dead): False,
        ".trash-%s-%d-3-povray-0000000000000000" % (host, dead): False,
        ".stage-%s-%d-0-reference-1111111111111111" % (host, live): True,
        ".stage-otherhost-%d-0-reference-2222222222222222" % dead: True,
        ".version-abc.tmp%d-7.json" % dead: False,
        ".version-abc.tmp%d-8.json" % live: True,
    }
    for name in planted:
        p = os.path.join(shared, name)
        if name.startswith(".stage") or name.startswith(".trash"):
            os.makedirs(p)
            open(os.path.join(p, "image.exr"), "w").write("partial")
        else:
            open(p, "w").write("partial")
    inner = {".viewer-0123.tmp%d-1.b64" % dead: False, ".viewer-0123.tmp%d-2.b64" % live: True}
    for name in inner:
        open(os.path.join(ref_entry, name), "w").write("partial")
    s = run(validate_args(binary, "sweep", "--cache", "shared"), work)
    check(s.returncode == 0 and "removed 4 leftover" in s.stderr,
          "the run reports 4 dead writers' leftovers removed (%s)" % s.stderr.strip()[:200])
    for name, keep in planted.items():
        check(os.path.exists(os.path.join(shared, name)) == keep,
              "%s: %s" % (name, "kept" if keep else "swept"))
    for name, keep in inner.items():
        check(os.path.exists(os.path.join(ref_entry, name)) == keep,
              "entry/%s: %s" % (name, "kept" if keep else "swept"))
    for name in list(planted) + list(inner):
        for base in (shared, ref_entry):
            p = os.path.join(base, name)
            if os.path.isdir(p):
                shutil.rmtree(p)
            elif os.path.exists(p):
                os.remove(p)

    # A writer killed (SIGKILL) mid-run leaves no visible entry that does not verify, and its
    # staging folder goes with the next run.
    with open(os.path.join(work, "suite", "big.json"), "w") as f:
        f.write(scene("big", 1200, 900, 0.5, 3))
    p = start(validate_args(binary, "killed", "--cache", "shared", inputs=("suite/big.json",)),
              work)
    staged = False
    for _ in range(400):
        time.sleep(0.02)
        if any(n.startswith(".stage-") for n in os.listdir(shared)):
            staged = True
            break
    p.send_signal(signal.SIGKILL)
    p.communicate()
    check(staged, "the killed writer had a staging folder when it was killed")
    check(not any(e.startswith("reference-") and not os.path.exists(
        os.path.join(shared, e, "meta.json")) for e in os.listdir(shared)),
        "no half-written entry is visible after the kill")
    left = [n for n in os.listdir(shared) if n.startswith(".")]
    r = run(validate_args(binary, "after", "--cache", "shared", inputs=("suite/alpha.json",)),
            work)
    check(left != [] and r.returncode == 0 and
          not any(n.startswith(".") for n in os.listdir(shared)),
          "the killed writer's leftovers %s are swept by the next run" % left)


def main():
    if len(sys.argv) != 4 or sys.argv[1] not in ("merge", "cache"):
        print(__doc__)
        return 2
    binary, work = os.path.abspath(sys.argv[2]), os.path.abspath(sys.argv[3])
    shutil.rmtree(work, ignore_errors=True)
    os.makedirs(work)
    {"merge": test_merge, "cache": test_cache}[sys.argv[1]](binary, work)
    if FAILED:
        print("%d check(s) failed" % len(FAILED))
        return 1
    print("all checks passed")
    return 0


if __name__ == "__main__":
    sys.exit(main())
