#!/usr/bin/env python3
"""ctest-suite/ (one CTest test per (scene, renderer) job) configured for two tiny scenes with
the reference and POV-Ray, against the built shadeval:

  ctest_suite_test.py SHADEVAL SOURCE_DIR WORK

- `ctest -N -L povray` lists exactly the two POV-Ray jobs, `-L reference` the two reference
  jobs, `-L alpha` alpha's two; `-I 1,,2` every second job;
- `ctest -L povray -j2 --output-junit` runs exactly those two, each a JUnit test case that
  passed, and their reports are POV-Ray rows;
- the whole suite's JUnit has one case per (scene, renderer);
- a job that fails (a scene that does not load) is a failed case in JUnit and fails ctest;
- Blender's jobs carry the labels blender (and physical) and the resource lock blender.
Exit 0 when every check holds.
"""
import json
import os
import shutil
import subprocess
import sys
import xml.etree.ElementTree as ET

FAILED = []


def check(cond, what):
    print(("ok   " if cond else "FAIL ") + what, flush=True)
    if not cond:
        FAILED.append(what)


def scene(name, width, height):
    return json.dumps({
        "format": "shadeval-scene/1", "name": name, "description": "ctest suite test",
        "image": {"width": width, "height": height},
        "camera": {"type": "perspective", "position": [0, 1, 4], "look_at": [0, 0, 0],
                   "fov_y": 45},
        "lights": [{"type": "point", "position": [2, 3, 2]}],
        "materials": {"m": {"kd": 0.6, "ks": 0.4, "shininess": 30}},
        "objects": [{"type": "sphere", "center": [0, 0, 0], "radius": 1, "material": "m"}]})


def run(args, **kw):
    return subprocess.run(args, capture_output=True, text=True, timeout=600, **kw)


def listed(build, *sel):
    r = run(["ctest", "--test-dir", build, "-N", *sel])
    return [line.split(":", 1)[1].strip() for line in r.stdout.splitlines()
            if line.strip().startswith("Test") and "#" in line]


def junit_cases(path):
    root = ET.parse(path).getroot()
    cases = {}
    for c in root.iter("testcase"):
        failed = c.find("failure") is not None or c.get("status") == "fail"
        cases[c.get("name")] = "fail" if failed else c.get("status", "run")
    return cases


def configure(source, build, binary, scenes, renderers):
    return run(["cmake", "-S", os.path.join(source, "ctest-suite"), "-B", build,
                "-DSHADEVAL=" + binary, "-DSHADEVAL_SCENES=" + ";".join(scenes),
                "-DSHADEVAL_RENDERERS=" + ";".join(renderers)])


def main():
    if len(sys.argv) != 4:
        print(__doc__)
        return 2
    binary, source, work = (os.path.abspath(a) for a in sys.argv[1:])
    shutil.rmtree(work, ignore_errors=True)
    os.makedirs(os.path.join(work, "scenes"))
    files = []
    for name, w, h in (("alpha", 40, 30), ("beta", 32, 24)):
        files.append(os.path.join(work, "scenes", name + ".json"))
        with open(files[-1], "w") as f:
            f.write(scene(name, w, h))
    build = os.path.join(work, "build")
    c = configure(source, build, binary, [os.path.join(work, "scenes")], ["reference", "povray"])
    check(c.returncode == 0, "ctest-suite configures (%s)" % c.stderr[-300:])

    everything = listed(build)
    check(sorted(everything) == ["alpha/povray", "alpha/reference", "beta/povray",
                                 "beta/reference"], "one test per (scene, renderer): %s"
          % everything)
    check(sorted(listed(build, "-L", "povray")) == ["alpha/povray", "beta/povray"],
          "-L povray lists exactly the POV-Ray jobs")
    check(sorted(listed(build, "-L", "reference")) == ["alpha/reference", "beta/reference"],
          "-L reference lists exactly the reference jobs")
    check(sorted(listed(build, "-L", "alpha")) == ["alpha/povray", "alpha/reference"],
          "-L alpha lists exactly alpha's jobs")
    stride = listed(build, "-I", "1,,2")
    check(len(stride) == 2 and stride == everything[0::2], "-I 1,,2 takes every second job: %s"
          % stride)

    junit = os.path.join(work, "povray.xml")
    r = run(["ctest", "--test-dir", build, "-L", "povray", "-j2", "--output-junit", junit])
    check(r.returncode == 0, "ctest -L povray -j2 passes (%s)" % r.stdout[-400:])
    cases = junit_cases(junit)
    check(cases == {"alpha/povray": "run", "beta/povray": "run"},
          "JUnit of -L povray: one passed case per POV-Ray job: %s" % cases)
    for name in ("alpha", "beta"):
        rep = os.path.join(build, "reports", name + "-povray", "report.json")
        ok = os.path.exists(rep)
        rows = json.load(open(rep))["scenes"][0]["results"] if ok else []
        check([x["renderer"] for x in rows] == ["reference", "povray"],
              "%s/povray wrote a report with its POV-Ray row" % name)
        check(not os.path.exists(os.path.join(build, "reports", name + "-reference")),
              "%s/reference did not run under -L povray" % name)

    junit = os.path.join(work, "all.xml")
    r = run(["ctest", "--test-dir", build, "-j2", "--output-junit", junit])
    cases = junit_cases(junit)
    check(r.returncode == 0 and sorted(cases) == sorted(everything) and
          set(cases.values()) == {"run"}, "the whole suite: one passed JUnit case per job: %s"
          % cases)

    # A failing job is a failed case: a scene that does not load.
    bad = os.path.join(work, "bad-scenes")
    os.makedirs(bad)
    shutil.copy(files[0], bad)
    with open(os.path.join(bad, "broken.json"), "w") as f:
        f.write('{"format": "shadeval-scene/1", "name": "broken"')
    build2 = os.path.join(work, "build-bad")
    configure(source, build2, binary, [bad], ["reference"])
    junit = os.path.join(work, "bad.xml")
    r = run(["ctest", "--test-dir", build2, "--output-junit", junit])
    cases = junit_cases(junit)
    check(r.returncode != 0 and cases == {"alpha/reference": "run", "broken/reference": "fail"},
          "a job that fails is a failed JUnit case and fails ctest: %s" % cases)

    # Blender's jobs (listed, not run): labels and the resource lock, from ctest's own JSON.
    build3 = os.path.join(work, "build-blender")
    configure(source, build3, binary, [os.path.join(work, "scenes")],
              ["reference", "blender", "blender-physical"])
    shown = json.loads(run(["ctest", "--test-dir", build3, "--show-only=json-v1"]).stdout)
    props = {}
    for t in shown["tests"]:
        p = {x["name"]: x["value"] for x in t.get("properties", [])}
        props[t["name"]] = (sorted(p.get("LABELS", [])), p.get("RESOURCE_LOCK", []))
    check(props.get("alpha/blender") == (["alpha", "blender"], ["blender"]) and
          props.get("alpha/blender-physical") == (["alpha", "blender", "physical"], ["blender"])
          and props.get("alpha/reference") == (["alpha", "reference"], []),
          "Blender jobs: labels blender (+ physical) and the resource lock blender: %s" % props)
    check(sorted(listed(build3, "-L", "physical")) == ["alpha/blender-physical",
                                                      "beta/blender-physical"],
          "-L physical lists exactly the physical-mode jobs")

    c = configure(source, os.path.join(work, "build-x"), binary, [bad], ["reference", "pov"])
    check(c.returncode != 0 and "unknown renderer 'pov'" in c.stderr,
          "an unknown renderer stops the configuration")
    if FAILED:
        print("%d check(s) failed" % len(FAILED))
        return 1
    print("all checks passed")
    return 0


if __name__ == "__main__":
    sys.exit(main())
