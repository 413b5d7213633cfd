#!/usr/bin/env bash
# Build (Release) and run both benchmarks, keep their JSON, print a summary.
#
#   perf/run_bench.sh [OUT_DIR]        OUT_DIR defaults to out/bench under the repo
#
# Environment:
#   BUILD_DIR   build folder (default: build/ under the repo)
#   BENCH_ARGS  extra flags for both binaries, e.g. "--benchmark_min_time=0.5" or
#               "--scenes=/some/dir" (default scenes: scenes/ under the repo; see also
#               SHADEVAL_BENCH_SCENES)
#   SKIP_BUILD=1  run what is already built
#
# Also runs trace_ratio (POV-Ray's Trace Time over the reference's render loop, per suite scene,
# median of TRACE_RUNS (default 5) runs each, 1 spp, TRACE_THREADS threads (default 1)) into
# OUT_DIR/trace_ratio.json and .txt; POV-Ray missing or failing makes the run fail.
#
# Then scale_sweep (issue 16: POV-Ray and the reference on generated crowd-N and mesh-N scenes,
# 1 thread, 1 spp, median of SWEEP_RUNS (default 3) runs) into OUT_DIR/scale_sweep.json, .txt
# and .svg; it takes tens of minutes while the reference tests spheres and boxes linearly.
#   SKIP_SWEEP=1  leave it out
#   SWEEP_ARGS    extra flags, e.g. "--points crowd:1000,mesh:1e5 --timeout 600"
#
# Writes OUT_DIR/render_bench.json, OUT_DIR/bvh_bench.json (Google Benchmark JSON), the console
# output and stderr of each run (*.txt, *.stderr.txt; bvh_bench's correctness check lines are in
# bvh_bench.stderr.txt), and OUT_DIR/summary.txt. Exits non-zero if a run or the BVH/Embree
# correctness check fails (after writing everything it can).
set -euo pipefail

repo="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
out="${1:-$repo/out/bench}"
build="${BUILD_DIR:-$repo/build}"
read -r -a extra <<<"${BENCH_ARGS:-}"
read -r -a sweep_extra <<<"${SWEEP_ARGS:-}"

mkdir -p "$out"
out="$(cd "$out" && pwd)"

if [[ "${SKIP_BUILD:-0}" != 1 ]]; then
  generator=()
  if [[ ! -f "$build/CMakeCache.txt" ]] && command -v ninja >/dev/null; then
    generator=(-G Ninja)
  fi
  cmake -S "$repo" -B "$build" "${generator[@]}" -DCMAKE_BUILD_TYPE=Release \
    -DSHADEVAL_BUILD_BENCH=ON >/dev/null
  cmake --build "$build" --target shadeval_bench bvh_bench trace_ratio scale_sweep -j "$(nproc)"
fi

status=0
run() {  # run NAME BINARY: console to the terminal and NAME.txt, JSON to NAME.json
  local name="$1" bin="$2" rc
  echo "== $name"
  set +e
  "$bin" --benchmark_format=console --benchmark_out="$out/$name.json" \
    --benchmark_out_format=json "${extra[@]}" 2>"$out/$name.stderr.txt" | tee "$out/$name.txt"
  rc=${PIPESTATUS[0]}
  set -e
  cat "$out/$name.stderr.txt" >&2
  if [[ $rc -ne 0 ]]; then
    echo "run_bench: $name exited with $rc" >&2
    status=1
  fi
}
run render_bench "$build/perf/shadeval_bench"
run bvh_bench "$build/perf/bvh_bench"

echo "== trace_ratio"
set +e
"$build/perf/trace_ratio" --runs="${TRACE_RUNS:-5}" --threads="${TRACE_THREADS:-1}" \
  --json="$out/trace_ratio.json" | tee "$out/trace_ratio.txt"
rc=${PIPESTATUS[0]}
set -e
if [[ $rc -ne 0 ]]; then
  echo "run_bench: trace_ratio exited with $rc" >&2
  status=1
fi

if [[ "${SKIP_SWEEP:-0}" != 1 ]]; then
  echo "== scale_sweep"
  set +e
  "$build/perf/scale_sweep" --out "$out" --runs "${SWEEP_RUNS:-3}" "${sweep_extra[@]}"
  rc=$?
  set -e
  if [[ $rc -ne 0 ]]; then
    echo "run_bench: scale_sweep exited with $rc" >&2
    status=1
  fi
fi

python3 - "$out" <<'EOF' | tee "$out/summary.txt"
import json, os, re, sys
out = sys.argv[1]

def load(name):
    path = os.path.join(out, name)
    if not os.path.exists(path):
        return []
    with open(path) as f:
        data = json.load(f)
    # Drop aggregates (mean/median/stddev from --benchmark_repetitions) and errored runs.
    return [b for b in data.get("benchmarks", [])
            if b.get("run_type", "iteration") == "iteration" and not b.get("error_occurred")]

def base(name):
    return re.sub(r"(/real_time|/min_time:[^/]*|/repeats:[^/]*)+$", "", name)

def si(x):
    if x is None:
        return "-"
    for unit, div in (("G", 1e9), ("M", 1e6), ("k", 1e3)):
        if abs(x) >= div:
            return f"{x / div:.2f}{unit}"
    return f"{x:.1f}"

# render/<scene>/<precision>/threads:<n>
render = {}
for b in load("render_bench.json"):
    m = re.fullmatch(r"render/(.+)/(double|float)/threads:(\d+)", base(b["name"]))
    if m:
        render[(m[1], m[2], int(m[3]))] = b.get("rays/s")
print("Renderer (shadeval::render, primary + shadow rays per wall second)")
print(f"{'scene':<34} {'prec':<7} {'1 thread':>10} {'2 threads':>10} {'speedup':>8}")
for scene, prec in sorted({(s, p) for s, p, _ in render}):
    r1, r2 = render.get((scene, prec, 1)), render.get((scene, prec, 2))
    sp = f"{r2 / r1:.2f}x" if r1 and r2 else "-"
    print(f"{scene:<34} {prec:<7} {si(r1):>10} {si(r2):>10} {sp:>8}")

# trace/<workload>/<rays>/<closest|any>/<impl>, build/<workload>/<impl>
trace, build = {}, {}
for b in load("bvh_bench.json"):
    n = base(b["name"])
    m = re.fullmatch(r"trace/(.+)/(primary|random)/(closest|any)/(\w+)", n)
    if m:
        trace.setdefault((m[1], m[2], m[3]), {})[m[4]] = b.get("rays/s")
        continue
    m = re.fullmatch(r"build/(.+)/(\w+)", n)
    if m:
        ms = b["real_time"] * {"ns": 1e-6, "us": 1e-3, "ms": 1.0, "s": 1e3}[b["time_unit"]]
        build.setdefault(m[1], {})[m[2]] = ms
print()
print("BVH vs Embree 3, single rays, one thread (rays per CPU second); ratio = Embree / ours")
print(f"{'workload':<26} {'rays':<8} {'query':<8} {'ours f32':>9} {'ours f64':>9} {'embree':>9}"
      f" {'E/f32':>6} {'E/f64':>6}")
for key in sorted(trace):
    t = trace[key]
    f, d, e = t.get("ours_float"), t.get("ours_double"), t.get("embree")
    rf = f"{e / f:.2f}" if e and f else "-"
    rd = f"{e / d:.2f}" if e and d else "-"
    print(f"{key[0]:<26} {key[1]:<8} {key[2]:<8} {si(f):>9} {si(d):>9} {si(e):>9} {rf:>6} {rd:>6}")
print()
print("BVH build, wall ms (ours: one thread; embree: all threads / one thread)")
print(f"{'workload':<26} {'ours f32':>9} {'ours f64':>9} {'embree':>9} {'embree 1t':>9}")
for w in sorted(build):
    b = build[w]
    cells = [f"{b[k]:.1f}" if k in b else "-" for k in ("ours_float", "ours_double", "embree", "embree_1thread")]
    print(f"{w:<26} " + " ".join(f"{c:>9}" for c in cells))

checks = os.path.join(out, "bvh_bench.stderr.txt")
if os.path.exists(checks):
    lines = [l.rstrip() for l in open(checks) if l.startswith("check ")]
    bad = [l for l in lines if not l.endswith("OK")]
    print()
    print(f"Correctness (ours vs Embree): {len(lines) - len(bad)}/{len(lines)} checks OK"
          + ("" if not bad else "; FAILED:"))
    for l in bad:
        print("  " + l)
EOF

exit $status
