// shadeval_bench: shadeval::render over every scene of the suite, in double and float, on 1
// and 2 threads. Benchmarks are named render/<scene>/<double|float>/threads:<n> (Google
// Benchmark appends /real_time) and report rays/s (primary + shadow, a rate over wall time),
// primary_rays and shadow_rays (per render), and bvh_build_ms: the renderer's own BVH build for
// that scene and precision, timed (fastest of 3) outside the loop (render() includes that build,
// serial).
//
// Scenes come from, in order of precedence: --scenes=DIR on the command line, the environment
// variable SHADEVAL_BENCH_SCENES, SHADEVAL_SOURCE_DIR/scenes. They load once, before any
// timing; a scene that fails to load is reported on stderr and skipped. Each benchmark runs
// for --benchmark_min_time (default here 0.2 s; pass the flag to override).
#include <algorithm>
#include <chrono>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <limits>
#include <memory>
#include <string>
#include <string_view>
#include <variant>
#include <vector>

#include <benchmark/benchmark.h>
#include <glm/geometric.hpp>

#include "perf/bench_args.h"
#include "reference/detail/bvh.h"
#include "reference/render.h"
#include "scene/loader.h"

namespace {

namespace fs = std::filesystem;

struct LoadedScene {
    std::string name;  // the file stem
    shadeval::Scene scene;
    uint64_t triangles = 0;
    double bvh_ms[2] = {-1.0, -1.0};  // [double, float], measured once on first use
};

// The renderer builds its BVH (single-threaded) inside every render() call; time that build
// alone, once, from the same triangles prepare() collects (eye-relative, zero-area dropped),
// so the reader can tell the serial part of each render (the bvh_build_ms counter).
template <typename T>
double time_bvh_build(const shadeval::Scene& scene) {
    std::vector<shadeval::BvhTriangle<double>> tris;
    const glm::dvec3 eye = scene.camera.position;
    for (uint32_t i = 0; i < scene.objects.size(); ++i)
        if (const auto* m = std::get_if<shadeval::Mesh>(&scene.objects[i].shape))
            for (uint32_t t = 0; t < m->triangles.size(); ++t) {
                const auto& tri = m->triangles[t];
                const glm::dvec3 p0 = m->positions[tri[0]], p1 = m->positions[tri[1]],
                                 p2 = m->positions[tri[2]];
                if (glm::cross(p1 - p0, p2 - p0) == glm::dvec3(0.0)) continue;
                tris.push_back({p0 - eye, p1 - eye, p2 - eye, i, t});
            }
    if (tris.empty()) return 0.0;
    double best = std::numeric_limits<double>::infinity();
    for (int run = 0; run < 3; ++run) {  // the fastest of 3: the first pays for page faults
        const auto start = std::chrono::steady_clock::now();
        const shadeval::Bvh<T> bvh(tris);
        benchmark::DoNotOptimize(bvh.nodes().data());
        best = std::min(best, std::chrono::duration<double, std::milli>(
                                  std::chrono::steady_clock::now() - start)
                                  .count());
    }
    return best;
}

fs::path scenes_dir(std::string_view from_args) {
    if (!from_args.empty()) return fs::path(from_args);
    if (const char* env = std::getenv("SHADEVAL_BENCH_SCENES"); env != nullptr && *env != '\0')
        return fs::path(env);
    return fs::path(SHADEVAL_SOURCE_DIR) / "scenes";
}

std::vector<std::unique_ptr<LoadedScene>> load_scenes(const fs::path& dir) {
    std::vector<fs::path> files;
    std::error_code ec;
    for (const auto& entry : fs::directory_iterator(dir, ec))
        if (entry.is_regular_file() && entry.path().extension() == ".json")
            files.push_back(entry.path());
    if (ec) std::cerr << "shadeval_bench: cannot list " << dir << ": " << ec.message() << "\n";
    std::sort(files.begin(), files.end());

    std::vector<std::unique_ptr<LoadedScene>> scenes;
    for (const auto& file : files) {
        shadeval::LoadResult loaded = shadeval::load_scene_file(file);
        if (!loaded) {
            std::cerr << "shadeval_bench: skipping " << file.string() << ": " << loaded.error
                      << "\n";
            continue;
        }
        auto s = std::make_unique<LoadedScene>();
        s->name = file.stem().string();
        s->scene = std::move(*loaded.scene);
        for (const auto& o : s->scene.objects)
            if (const auto* m = std::get_if<shadeval::Mesh>(&o.shape))
                s->triangles += m->triangles.size();
        scenes.push_back(std::move(s));
    }
    return scenes;
}

void bm_render(benchmark::State& state, LoadedScene* s, shadeval::Precision precision,
               int threads) {
    const int p = precision == shadeval::Precision::Double ? 0 : 1;
    if (s->bvh_ms[p] < 0.0)
        s->bvh_ms[p] = p == 0 ? time_bvh_build<double>(s->scene) : time_bvh_build<float>(s->scene);
    shadeval::RenderOptions options;
    options.precision = precision;
    options.threads = threads;
    uint64_t primary = 0, shadow = 0, rays = 0;
    for (auto _ : state) {
        shadeval::RenderResult r = shadeval::render(s->scene, options);
        benchmark::DoNotOptimize(r.rgb.data());
        primary = r.stats.primary_rays;
        shadow = r.stats.shadow_rays;
        rays += primary + shadow;
    }
    state.counters["rays/s"] = benchmark::Counter(double(rays), benchmark::Counter::kIsRate);
    state.counters["primary_rays"] = benchmark::Counter(double(primary));
    state.counters["shadow_rays"] = benchmark::Counter(double(shadow));
    state.counters["bvh_build_ms"] = benchmark::Counter(s->bvh_ms[p]);
    const auto& im = s->scene.image;
    state.SetLabel(std::to_string(im.width) + "x" + std::to_string(im.height) +
                   " spp=" + std::to_string(im.samples_per_pixel()) +
                   " objects=" + std::to_string(s->scene.objects.size()) +
                   " tris=" + std::to_string(s->triangles) +
                   " lights=" + std::to_string(s->scene.lights.size()));
}

}  // namespace

int main(int argc, char** argv) {
    std::string scenes_arg;
    if (!shadeval::init_benchmark(argc, argv, scenes_arg)) return 1;

    const fs::path dir = scenes_dir(scenes_arg);
    const auto scenes = load_scenes(dir);
    if (scenes.empty()) {
        std::cerr << "shadeval_bench: no loadable scenes in " << dir.string()
                  << " (set --scenes=DIR or SHADEVAL_BENCH_SCENES)\n";
        return 1;
    }
    std::cerr << "shadeval_bench: " << scenes.size() << " scene(s) from " << dir.string() << "\n";

    for (const auto& s : scenes)
        for (const auto precision : {shadeval::Precision::Double, shadeval::Precision::Float})
            for (const int threads : {1, 2}) {
                const std::string name =
                    "render/" + s->name + "/" +
                    (precision == shadeval::Precision::Double ? "double" : "float") +
                    "/threads:" + std::to_string(threads);
                benchmark::RegisterBenchmark(name.c_str(), bm_render, s.get(), precision, threads)
                    ->UseRealTime()
                    ->Unit(benchmark::kMillisecond);
            }

    benchmark::RunSpecifiedBenchmarks();
    benchmark::Shutdown();
    return 0;
}
