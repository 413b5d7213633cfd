#!/usr/bin/env python3
"""The layering rule: each folder of the pipeline includes only from the folders below it.

    core <- scene <- reference (detail, stress), exporters;  core <- compare;
    validate uses all of those; cli uses validate (and below); nothing includes cli/;
    reference/detail/ is included only from reference/, tests/ and perf/.

Usage: layering_test.py ROOT [FILE...]. With FILE arguments only those files are checked
(the self-test feeds it a deliberately bad include). Exit 1 and one line per bad include.
"""
import pathlib
import re
import sys

# Which top-level project folders each folder may include from (besides itself).
ALLOWED = {
    "core": set(),
    "scene": {"core"},
    "reference": {"core", "scene"},
    "exporters": {"core", "scene"},
    "compare": {"core"},
    "validate": {"core", "scene", "reference", "exporters", "compare"},
    "cli": {"core", "scene", "reference", "exporters", "compare", "validate"},
    "perf": {"core", "scene", "reference", "exporters", "compare", "validate"},
    "tests": {"core", "scene", "reference", "exporters", "compare", "validate", "tests"},
}
# Inside reference/: stress/ may use the renderer; the renderer never uses stress/.
SUBFOLDER_RULES = [("reference/detail/", "reference/stress/"), ("reference/", "reference/stress/")]
# The renderer's internals are its own (and its tests' and benchmarks'): others use its
# public headers (render.h, plan.h, probe.h).
DETAIL = "reference/detail/"
DETAIL_USERS = ("reference/", "tests/", "perf/")
INCLUDE = re.compile(r'^\s*#\s*include\s+"([^"]+)"', re.M)


def folder_of(rel):
    return rel.split("/", 1)[0]


def check(root, files):
    bad = []
    for path in files:
        rel = path.relative_to(root).as_posix()
        src = folder_of(rel)
        if src not in ALLOWED:
            continue
        for inc in INCLUDE.findall(path.read_text(encoding="utf-8", errors="replace")):
            dst = folder_of(inc)
            if dst not in ALLOWED or "/" not in inc:
                continue  # a third-party or same-folder relative include
            if dst != src and dst not in ALLOWED[src]:
                bad.append(f"{rel}: includes \"{inc}\": {src}/ may include only from "
                           f"{', '.join(sorted(ALLOWED[src])) or 'nothing of ours'}")
            if inc.startswith(DETAIL) and not rel.startswith(DETAIL_USERS):
                bad.append(f"{rel}: includes \"{inc}\": only reference/ (and its tests and "
                           f"benchmarks) may include {DETAIL}")
            for low, high in SUBFOLDER_RULES:
                if rel.startswith(low) and not rel.startswith(high) and inc.startswith(high):
                    bad.append(f"{rel}: includes \"{inc}\": {low} may not include {high}")
                    break
    return bad


def self_test():
    """The rule must be able to fail: a compare/ file that includes the renderer, a core/
    file that includes scene/, and a validate/ file that includes cli/ are each caught."""
    import tempfile
    with tempfile.TemporaryDirectory() as tmp:
        root = pathlib.Path(tmp)
        cases = {"compare/bad.cpp": '#include "reference/render.h"\n',
                 "core/bad.h": '#include "scene/scene.h"\n',
                 "validate/bad.cpp": '#include "cli/cli.h"\n',
                 "reference/render.cpp": '#include "reference/stress/stress.h"\n',
                 "validate/bad_detail.cpp": '#include "reference/detail/bvh.h"\n',
                 "scene/good.cpp": '#include "core/image.h"\n#include <vector>\n'}
        for rel, text in cases.items():
            (root / rel).parent.mkdir(parents=True, exist_ok=True)
            (root / rel).write_text(text)
        bad = check(root, [root / rel for rel in cases])
        caught = sorted({line.split(":", 1)[0] for line in bad})
        expected = sorted(rel for rel in cases if "bad" in rel or rel == "reference/render.cpp")
        if caught != expected:
            print(f"layering self-test: caught {caught}, expected {expected}")
            return False
    return True


def main():
    if not self_test():
        return 1
    root = pathlib.Path(sys.argv[1]).resolve()
    if len(sys.argv) > 2:
        files = [pathlib.Path(f).resolve() for f in sys.argv[2:]]
    else:
        # Only the project's folders are walked: a walk of the whole root also entered a build
        # folder inside it, where the tests running beside this one create and remove folders,
        # and one removed during the walk raised FileNotFoundError (once in a ctest -j2; 2 of
        # 30 runs while a loop made and removed folders in build/, this walk 0 of 30).
        files = [p for top in sorted(ALLOWED) if (root / top).is_dir()
                 for p in (root / top).rglob("*") if p.suffix in (".h", ".cpp")
                 and not p.relative_to(root).as_posix().startswith("tests/fuzz/corpus")]
    bad = check(root, files)
    for line in bad:
        print(line)
    print(f"layering: {len(files)} files, {len(bad)} bad includes")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
