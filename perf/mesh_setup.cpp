// mesh_setup: where a mesh scene's set-up time and memory go, phase by phase, in one process:
//
//   mesh_setup SCENE.json [--precision double|float] [--threads N] [--runs N] [--no-grids]
//
// Phases: the scene load (JSON + OBJ, load_scene_file), the renderer's set-up (the prepared
// scene: BVH and triangle grids, detail::Prepared, built in the same TBB arena the render
// uses) and, as a check of the whole, render() itself (its set-up and its pixel loop). Each
// line gives the wall time, the fastest and the median of --runs (default 1; the load runs
// once), and the process's peak RSS after the phase (getrusage; it only grows, so a phase that
// peaks below an earlier one shows the same number). Then the set-up's structures: triangles, BVH
// nodes, each grid's references. perf/bumpy_sphere.py writes scenes to measure.
#include <sys/resource.h>
#include <time.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <string_view>
#include <thread>
#include <vector>

#include <fmt/format.h>
#include <tbb/task_arena.h>

#include "reference/detail/prepared.h"
#include "reference/render.h"
#include "scene/loader.h"

namespace {

using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point start) {
    return std::chrono::duration<double>(Clock::now() - start).count();
}

double median(std::vector<double> v) {
    std::sort(v.begin(), v.end());
    return v[v.size() / 2];
}

// Other work on the machine only ever adds time: the fastest run is the steadiest figure.
double fastest(const std::vector<double>& v) {
    return *std::min_element(v.begin(), v.end());
}

double thread_cpu_seconds() {
    timespec t{};
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
    return double(t.tv_sec) + 1e-9 * double(t.tv_nsec);
}

// The pixel loop's CPU time from the end of its first row to the end of its last, when one
// thread runs them all (--threads 1): on a busy machine a steadier figure than wall time.
struct LoopCpu {
    std::thread::id thread;
    double first = 0.0, last = 0.0;
    bool one_thread = true;
    void row(int done, int total) {
        const double now = thread_cpu_seconds();
        if (done == 1) {
            thread = std::this_thread::get_id();
            first = now;
        } else if (std::this_thread::get_id() != thread) {
            one_thread = false;
        }
        if (done == total) last = now;
    }
};

double peak_rss_mb() {
    rusage u{};
    getrusage(RUSAGE_SELF, &u);
    return double(u.ru_maxrss) / 1024.0;  // KiB on Linux
}

void line(const char* what, const std::vector<double>& seconds) {
    std::printf("%-22s %8.3f s (median %.3f s)   peak RSS %7.1f MB\n", what, fastest(seconds),
                median(seconds), peak_rss_mb());
}

struct Args {
    std::string scene;
    bool is_float = false;
    bool grids = true;
    int threads = 0;
    int runs = 1;
};

// FNV-1a over the BVH: its nodes and its triangles in BVH order (vertices and ids), so that
// two builds can be checked to give the same tree.
struct Fnv {
    uint64_t h = 1469598103934665603ull;
    template <typename X>
    void add(const X& x) {
        const auto* b = reinterpret_cast<const unsigned char*>(&x);
        for (size_t i = 0; i < sizeof(X); ++i) h = (h ^ b[i]) * 1099511628211ull;
    }
};
template <typename T>
uint64_t bvh_hash(const shadeval::Bvh<T>& bvh) {
    Fnv f;
    for (const auto& n : bvh.nodes()) {
        f.add(n.lo);
        f.add(n.hi);
        f.add(n.offset);
        f.add(n.count);
        f.add(n.axis);
    }
    for (size_t i = 0; i < bvh.triangles().size(); ++i) {
        const shadeval::BvhTriangle<T> t = bvh.triangles()[i];
        f.add(t.p0);
        f.add(t.p1);
        f.add(t.p2);
        f.add(t.object);
        f.add(t.local);
    }
    return f.h;
}

template <typename V>
double mb(const std::vector<V>& v) {
    return double(v.capacity() * sizeof(V)) / 1e6;
}

// What the scene's meshes and the prepared scene hold, part by part, in MB (capacities).
template <typename T>
std::string breakdown(const shadeval::Scene& scene, const shadeval::detail::Prepared<T>& prep) {
    double positions = 0, triangles = 0, normals = 0, normal_indices = 0, shading = 0;
    for (const auto& o : scene.objects)
        if (const auto* m = std::get_if<shadeval::Mesh>(&o.shape)) {
            positions += mb(m->positions);
            triangles += mb(m->triangles);
            normals += mb(m->normals);
            normal_indices += mb(m->normal_indices);
        }
    for (const auto& m : prep.meshes) shading += mb(m.rounded);
    std::string out = fmt::format(
        "  MB: scene meshes: positions {:.1f}, triangles {:.1f}, normals {:.1f}, normal indices "
        "{:.1f}\n  MB: BVH: nodes {:.1f} ({:.1f} used), triangles {:.1f}; shading normals "
        "{:.1f}\n  MB: grids: camera {:.1f}",
        positions, triangles, normals, normal_indices, mb(prep.bvh.nodes()),
        double(prep.bvh.nodes().size() * sizeof(prep.bvh.nodes()[0])) / 1e6,
        double(prep.bvh.triangles().bytes()) / 1e6, shading,
        double(prep.primary_grid.bytes()) / 1e6);
    for (size_t i = 0; i < prep.light_grids.size(); ++i)
        out += fmt::format(", light {} {:.1f}", i, double(prep.light_grids[i].bytes()) / 1e6);
    return out + "\n";
}

template <typename T>
void measure(const shadeval::Scene& scene, const Args& a) {
    const shadeval::RenderPlan plan = shadeval::make_plan(scene);
    tbb::task_arena arena(a.threads > 0 ? a.threads : tbb::task_arena::automatic);
    std::vector<double> times;
    size_t triangles = 0, nodes = 0, primary = 0;
    uint64_t hash = 0;
    std::string parts;
    std::vector<size_t> lights;
    for (int run = 0; run < a.runs; ++run) {
        const auto start = Clock::now();
        arena.execute([&] {
            const shadeval::detail::Prepared<T> prep(scene, plan, a.grids);
            times.push_back(seconds_since(start));
            triangles = prep.bvh.triangles().size();
            nodes = prep.bvh.nodes().size();
            hash = bvh_hash(prep.bvh);
            parts = breakdown(scene, prep);
            primary = prep.primary_grid.entries();
            lights.clear();
            for (const auto& g : prep.light_grids) lights.push_back(g.entries());
        });
    }
    line("set-up (prepared)", times);
    std::printf("  triangles %zu, BVH nodes %zu (%zu bytes each), BVH hash %016llx\n", triangles,
                nodes, sizeof(shadeval::BvhNode<T>), (unsigned long long)hash);
    std::printf("  grid references: camera %zu", primary);
    for (size_t i = 0; i < lights.size(); ++i) std::printf(", light %zu %zu", i, lights[i]);
    std::printf("\n%s", parts.c_str());

    shadeval::RenderOptions opt;
    opt.precision = a.is_float ? shadeval::Precision::Float : shadeval::Precision::Double;
    opt.threads = a.threads;
    opt.skip.triangle_grids = a.grids;
    std::vector<double> totals, loops, cpu;
    for (int run = 0; run < a.runs; ++run) {
        LoopCpu loop_cpu;
        opt.progress = [&](int done, int total) { loop_cpu.row(done, total); };
        const auto start = Clock::now();
        const shadeval::RenderResult r = shadeval::render(scene, opt);
        totals.push_back(seconds_since(start));
        loops.push_back(r.stats.loop_seconds);
        if (a.threads == 1 && loop_cpu.one_thread) cpu.push_back(loop_cpu.last - loop_cpu.first);
    }
    line("render() in all", totals);
    line("  of which the loop", loops);
    if (!cpu.empty()) line("  loop CPU, rows 2..h", cpu);
}

}  // namespace

int main(int argc, char** argv) {
    Args a;
    for (int i = 1; i < argc; ++i) {
        const std::string_view s(argv[i]);
        auto value = [&] { return i + 1 < argc ? std::string(argv[++i]) : std::string(); };
        if (s == "--precision")
            a.is_float = value() == "float";
        else if (s == "--threads")
            a.threads = std::atoi(value().c_str());
        else if (s == "--runs")
            a.runs = std::max(1, std::atoi(value().c_str()));
        else if (s == "--no-grids")
            a.grids = false;
        else if (a.scene.empty() && !s.starts_with("--"))
            a.scene = std::string(s);
        else {
            std::fprintf(stderr,
                         "usage: mesh_setup SCENE.json [--precision double|float] [--threads N] "
                         "[--runs N] [--no-grids]\n");
            return 2;
        }
    }
    if (a.scene.empty()) {
        std::fprintf(stderr, "mesh_setup: a scene file is required\n");
        return 2;
    }
    line("start", {0.0});
    const auto start = Clock::now();
    const shadeval::LoadResult loaded = shadeval::load_scene_file(a.scene);
    if (!loaded) {
        std::fprintf(stderr, "%s\n", loaded.error.c_str());
        return 1;
    }
    line("load (JSON + OBJ)", {seconds_since(start)});
    if (a.is_float)
        measure<float>(*loaded.scene, a);
    else
        measure<double>(*loaded.scene, a);
    return 0;
}
