// bvh_bench: our BVH (shadeval::Bvh<float>, Bvh<double>) against Embree 3 on the same
// triangles and the same rays, single rays, closest hit (Bvh::closest / rtcIntersect1) and any
// hit (Bvh::any / rtcOccluded1), plus the build times.
//
// Workloads: the suite's largest mesh scene (by triangle count, if any scene has a mesh; from
// --scenes=DIR, SHADEVAL_BENCH_SCENES or SHADEVAL_SOURCE_DIR/scenes), and generated noisy tori
// of 100k and 1M triangles. Every workload is eye-relative, as the renderer works, and its
// vertices are rounded to float once, so all three traversals see bit-identical triangles (the
// double BVH gets those floats widened exactly). Ray sets: "primary", one camera ray per pixel
// (t_max = inf), and "random", origins in the mesh's box (1.2x), directions uniform on the
// sphere, t_max uniform in [0.05, 0.5] x the box diagonal. Rays are rounded to float too.
//
// Names: build/<workload>/<ours_float|ours_double|embree|embree_1thread> and
// trace/<workload>/<primary|random>/<closest|any>/<ours_float|ours_double|embree>. Builds are
// timed in wall time (Embree builds on all threads; Google Benchmark appends /real_time) and
// report tris and nodes; traces run on one thread and are timed in that thread's CPU time, so
// that other load on the machine does not count, with counters rays/s (rays per CPU second)
// and hit_rate.
//
// Before timing, every workload is checked: ours (both precisions) against Embree must agree
// on hit/miss for >= 99.99 % of rays and on t within 1e-4 relative where both hit (<= 0.01 %
// of those rays may differ, for edge and silhouette rays). Counts go to stderr; the exit code
// is 2 when a check fails (the benchmarks still run).
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <iostream>
#include <limits>
#include <memory>
#include <random>
#include <string>
#include <string_view>
#include <variant>
#include <vector>

#include <benchmark/benchmark.h>
#include <embree3/rtcore.h>
#include <tbb/task_arena.h>
#include <glm/geometric.hpp>

#include "perf/bench_args.h"
#include "reference/detail/bvh.h"
#include "reference/detail/geometry.h"
#include "reference/render.h"
#include "scene/loader.h"

namespace {

namespace fs = std::filesystem;
using shadeval::Bvh;
using shadeval::BvhTriangle;
using shadeval::Ray;
using shadeval::vec3t;

constexpr float kInf = std::numeric_limits<float>::infinity();

struct RaySet {
    std::string name;
    std::vector<Ray<float>> rf;
    std::vector<Ray<double>> rd;  // rf widened exactly
    std::vector<float> tmax;      // per ray (inf for primary)
};

struct Workload {
    std::string name;
    // Indexed float geometry (eye-relative) for Embree, and the same triangles for ours.
    std::vector<glm::vec3> vertices;
    std::vector<std::array<uint32_t, 3>> indices;
    std::vector<BvhTriangle<double>> triangles;  // local = index into `indices`
    RaySet primary, random;
    Bvh<float> bvh_f;
    Bvh<double> bvh_d;
    RTCScene embree = nullptr;
};

RTCDevice g_device = nullptr;
bool g_check_failed = false;
bool g_verbose = false;

fs::path scenes_dir(std::string_view from_args) {
    if (!from_args.empty()) return fs::path(from_args);
    if (const char* env = std::getenv("SHADEVAL_BENCH_SCENES"); env != nullptr && *env != '\0')
        return fs::path(env);
    return fs::path(SHADEVAL_SOURCE_DIR) / "scenes";
}

// Vertices are rounded to float here, once; zero-area triangles are dropped (as the renderer
// drops them in double; one that only degenerates in float stays: both sides must miss it).
void finish_geometry(Workload& w) {
    w.triangles.clear();
    std::vector<std::array<uint32_t, 3>> kept;
    for (const auto& t : w.indices) {
        const glm::dvec3 a(w.vertices[t[0]]), b(w.vertices[t[1]]), c(w.vertices[t[2]]);
        if (glm::cross(b - a, c - a) == glm::dvec3(0.0)) continue;
        kept.push_back(t);
    }
    w.indices = std::move(kept);
    w.triangles.reserve(w.indices.size());
    for (uint32_t i = 0; i < w.indices.size(); ++i) {
        const auto& t = w.indices[i];
        w.triangles.push_back({glm::dvec3(w.vertices[t[0]]), glm::dvec3(w.vertices[t[1]]),
                               glm::dvec3(w.vertices[t[2]]), 0u, i});
    }
}

void add_ray(RaySet& set, const glm::dvec3& origin, const glm::dvec3& dir, float tmax) {
    const Ray<float> r{glm::vec3(origin), glm::vec3(dir)};
    set.rf.push_back(r);
    set.rd.push_back({glm::dvec3(r.origin), glm::dvec3(r.dir)});
    set.tmax.push_back(tmax);
}

// One ray per pixel centre of `camera_scene`'s camera and image, eye-relative.
void make_primary(Workload& w, const shadeval::Scene& camera_scene) {
    w.primary.name = "primary";
    const shadeval::CameraRays camera(camera_scene);
    for (int j = 0; j < camera_scene.image.height; ++j)
        for (int i = 0; i < camera_scene.image.width; ++i) {
            const shadeval::CameraRay r = camera.eye_relative(i + 0.5, j + 0.5);
            add_ray(w.primary, r.origin, r.dir, kInf);
        }
}

void make_random(Workload& w, size_t count, uint64_t seed) {
    w.random.name = "random";
    glm::dvec3 lo(std::numeric_limits<double>::infinity()), hi(-lo);
    for (const auto& v : w.vertices) {
        lo = glm::min(lo, glm::dvec3(v));
        hi = glm::max(hi, glm::dvec3(v));
    }
    const glm::dvec3 centre = 0.5 * (lo + hi), half = 0.6 * (hi - lo);
    const double diagonal = glm::length(hi - lo);
    std::mt19937_64 rng(seed);
    std::uniform_real_distribution<double> u01(0.0, 1.0);
    for (size_t n = 0; n < count; ++n) {
        const glm::dvec3 o =
            centre + half * glm::dvec3(2 * u01(rng) - 1, 2 * u01(rng) - 1, 2 * u01(rng) - 1);
        const double z = 2 * u01(rng) - 1, phi = 2 * 3.14159265358979323846 * u01(rng);
        const double s = std::sqrt(std::max(0.0, 1 - z * z));
        const glm::dvec3 d(s * std::cos(phi), s * std::sin(phi), z);
        add_ray(w.random, o, d, float((0.05 + 0.45 * u01(rng)) * diagonal));
    }
}

// A torus in the xz plane (R = 1, r = 0.35) with a smooth wave and per-vertex jitter on the
// tube radius: nu x nv quads, 2 nu nv triangles.
std::unique_ptr<Workload> make_torus(const std::string& name, int nu, int nv) {
    auto w = std::make_unique<Workload>();
    w->name = name;
    shadeval::Scene cam;
    cam.camera.position = {0.0, 1.6, 2.6};
    cam.camera.look_at = {0.0, 0.0, 0.0};
    cam.camera.fov_y = 45.0;
    cam.image.width = 256;
    cam.image.height = 256;
    const glm::dvec3 eye = cam.camera.position;

    std::mt19937_64 rng(uint64_t(nu) * 7919u + uint64_t(nv));
    std::uniform_real_distribution<double> jitter(-1.0, 1.0);
    const double two_pi = 2 * 3.14159265358979323846;
    for (int i = 0; i < nu; ++i)
        for (int j = 0; j < nv; ++j) {
            const double u = two_pi * i / nu, v = two_pi * j / nv;
            const double r =
                0.35 * (1 + 0.15 * std::sin(9 * u) * std::sin(7 * v) + 0.02 * jitter(rng));
            const glm::dvec3 p((1 + r * std::cos(v)) * std::cos(u), r * std::sin(v),
                               (1 + r * std::cos(v)) * std::sin(u));
            w->vertices.emplace_back(p - eye);
        }
    auto at = [&](int i, int j) { return uint32_t((i % nu) * nv + (j % nv)); };
    for (int i = 0; i < nu; ++i)
        for (int j = 0; j < nv; ++j) {
            w->indices.push_back({at(i, j), at(i + 1, j), at(i + 1, j + 1)});
            w->indices.push_back({at(i, j), at(i + 1, j + 1), at(i, j + 1)});
        }
    finish_geometry(*w);
    make_primary(*w, cam);
    make_random(*w, 65536, 12345u + uint64_t(nu));
    return w;
}

// The suite scene with the most mesh triangles, all its meshes merged, eye-relative.
std::unique_ptr<Workload> make_suite(const fs::path& dir) {
    std::error_code ec;
    std::vector<fs::path> files;
    for (const auto& e : fs::directory_iterator(dir, ec))
        if (e.is_regular_file() && e.path().extension() == ".json") files.push_back(e.path());
    std::sort(files.begin(), files.end());
    std::unique_ptr<shadeval::Scene> best;
    size_t best_count = 0;
    fs::path best_file;
    for (const auto& f : files) {
        auto loaded = shadeval::load_scene_file(f);
        if (!loaded) {
            std::cerr << "bvh_bench: skipping " << f.string() << ": " << loaded.error << "\n";
            continue;
        }
        size_t count = 0;
        for (const auto& o : loaded.scene->objects)
            if (const auto* m = std::get_if<shadeval::Mesh>(&o.shape)) count += m->triangles.size();
        if (count > best_count) {
            best_count = count;
            best = std::make_unique<shadeval::Scene>(std::move(*loaded.scene));
            best_file = f;
        }
    }
    if (!best) {
        std::cerr << "bvh_bench: no mesh scene in " << dir.string() << "; suite workload skipped\n";
        return nullptr;
    }
    auto w = std::make_unique<Workload>();
    w->name = "scene-" + best_file.stem().string();
    const glm::dvec3 eye = best->camera.position;
    for (const auto& o : best->objects) {
        const auto* m = std::get_if<shadeval::Mesh>(&o.shape);
        if (m == nullptr) continue;
        const auto base = uint32_t(w->vertices.size());
        for (const auto& p : m->positions) w->vertices.emplace_back(p - eye);
        for (const auto& t : m->triangles)
            w->indices.push_back({base + t[0], base + t[1], base + t[2]});
    }
    finish_geometry(*w);
    make_primary(*w, *best);
    make_random(*w, 65536, 777u);
    std::cerr << "bvh_bench: suite workload " << w->name << ": " << w->indices.size()
              << " triangles, " << w->primary.rf.size() << " primary rays\n";
    return w;
}

RTCScene build_embree(const Workload& w) {
    RTCScene scene = rtcNewScene(g_device);
    rtcSetSceneFlags(scene, RTC_SCENE_FLAG_NONE);
    rtcSetSceneBuildQuality(scene, RTC_BUILD_QUALITY_HIGH);
    RTCGeometry geom = rtcNewGeometry(g_device, RTC_GEOMETRY_TYPE_TRIANGLE);
    rtcSetGeometryBuildQuality(geom, RTC_BUILD_QUALITY_HIGH);
    auto* v = static_cast<float*>(rtcSetNewGeometryBuffer(
        geom, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3, 3 * sizeof(float), w.vertices.size()));
    std::memcpy(v, w.vertices.data(), w.vertices.size() * 3 * sizeof(float));
    auto* idx = static_cast<uint32_t*>(rtcSetNewGeometryBuffer(
        geom, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3, 3 * sizeof(uint32_t), w.indices.size()));
    std::memcpy(idx, w.indices.data(), w.indices.size() * 3 * sizeof(uint32_t));
    rtcCommitGeometry(geom);
    rtcAttachGeometry(scene, geom);
    rtcReleaseGeometry(geom);
    rtcCommitScene(scene);
    return scene;
}

struct EmbreeHit {
    bool hit;
    float t;
    uint32_t prim;
};

EmbreeHit embree_closest(RTCScene scene, const Ray<float>& r, float tmax) {
    RTCIntersectContext ctx;
    rtcInitIntersectContext(&ctx);
    RTCRayHit rh;
    rh.ray.org_x = r.origin.x;
    rh.ray.org_y = r.origin.y;
    rh.ray.org_z = r.origin.z;
    rh.ray.tnear = 0.0f;
    rh.ray.dir_x = r.dir.x;
    rh.ray.dir_y = r.dir.y;
    rh.ray.dir_z = r.dir.z;
    rh.ray.time = 0.0f;
    rh.ray.tfar = tmax;
    rh.ray.mask = 0xFFFFFFFFu;
    rh.ray.id = 0;
    rh.ray.flags = 0;
    rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
    rh.hit.primID = RTC_INVALID_GEOMETRY_ID;
    rh.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
    rtcIntersect1(scene, &ctx, &rh);
    return {rh.hit.geomID != RTC_INVALID_GEOMETRY_ID, rh.ray.tfar, rh.hit.primID};
}

bool embree_any(RTCScene scene, const Ray<float>& r, float tmax) {
    RTCIntersectContext ctx;
    rtcInitIntersectContext(&ctx);
    RTCRay ray;
    ray.org_x = r.origin.x;
    ray.org_y = r.origin.y;
    ray.org_z = r.origin.z;
    ray.tnear = 0.0f;
    ray.dir_x = r.dir.x;
    ray.dir_y = r.dir.y;
    ray.dir_z = r.dir.z;
    ray.time = 0.0f;
    ray.tfar = tmax;
    ray.mask = 0xFFFFFFFFu;
    ray.id = 0;
    ray.flags = 0;
    rtcOccluded1(scene, &ctx, &ray);
    return ray.tfar == -kInf;
}

template <typename T>
struct OurHit {
    bool hit;
    T t;
    uint32_t prim;  // original triangle index
};

template <typename T>
OurHit<T> our_closest(const Bvh<T>& bvh, const Ray<T>& r, float tmax) {
    T t = T(tmax), b1 = 0, b2 = 0;
    uint32_t index = 0;
    const bool hit = bvh.closest(r, t, index, b1, b2);
    return {hit, t, hit ? bvh.triangles()[index].local : UINT32_MAX};
}

// SHADEVAL_BENCH_VERBOSE=1: each mismatch in detail, with both triangles tested alone.
template <typename T>
void explain(const Workload& w, const Bvh<T>& bvh, const Ray<T>& ray, float tmax,
             const EmbreeHit& e, const OurHit<T>& o) {
    auto alone = [&](uint32_t prim) {
        const auto& idx = w.indices[prim];
        T t = 0, b1 = 0, b2 = 0;
        const bool hit = shadeval::intersect_triangle(
            ray, vec3t<T>(w.vertices[idx[0]]), vec3t<T>(w.vertices[idx[1]]),
            vec3t<T>(w.vertices[idx[2]]), T(tmax), t, b1, b2);
        char buf[160];
        std::snprintf(buf, sizeof buf, "tri %u alone: %s t=%.9g b=(%.3g, %.3g)", prim,
                      hit ? "hit" : "miss", double(t), double(b1), double(b2));
        return std::string(buf);
    };
    std::fprintf(stderr,
                 "  mismatch: o=(%.9g %.9g %.9g) d=(%.9g %.9g %.9g) tmax=%g\n"
                 "    embree: %s t=%.9g prim=%u%s%s\n    ours:   %s t=%.9g prim=%u%s%s\n",
                 double(ray.origin.x), double(ray.origin.y), double(ray.origin.z),
                 double(ray.dir.x), double(ray.dir.y), double(ray.dir.z), double(tmax),
                 e.hit ? "hit" : "miss", double(e.t), e.prim, e.hit ? "; ours' " : "",
                 e.hit ? alone(e.prim).c_str() : "", o.hit ? "hit" : "miss", double(o.t), o.prim,
                 o.hit ? "; ours' " : "", o.hit ? alone(o.prim).c_str() : "");
    (void)bvh;
}

// Ours (precision T) against Embree on one ray set; prints one line per query kind.
template <typename T>
void check(const Workload& w, const Bvh<T>& bvh, const std::vector<Ray<T>>& rays, const RaySet& set,
           const char* precision) {
    const size_t n = rays.size();
    size_t hit_miss = 0, t_diff = 0, both = 0, prim_diff = 0, hits = 0, any_diff = 0, any_hits = 0;
    double worst_rel = 0.0;
    for (size_t i = 0; i < n; ++i) {
        const EmbreeHit e = embree_closest(w.embree, set.rf[i], set.tmax[i]);
        const OurHit<T> o = our_closest(bvh, rays[i], set.tmax[i]);
        hits += o.hit ? 1 : 0;
        bool report = false;
        if (e.hit != o.hit) {
            ++hit_miss;
            report = true;
        } else if (e.hit) {
            ++both;
            const double rel =
                std::abs(double(o.t) - double(e.t)) / std::max(std::abs(double(e.t)), 1e-30);
            worst_rel = std::max(worst_rel, rel);
            if (rel > 1e-4) {
                ++t_diff;
                report = true;
            }
            if (o.prim != e.prim) ++prim_diff;
        }
        if (report && g_verbose) explain(w, bvh, rays[i], set.tmax[i], e, o);
        const bool ea = embree_any(w.embree, set.rf[i], set.tmax[i]);
        const bool oa = bvh.any(rays[i], T(set.tmax[i]), UINT32_MAX);
        any_hits += oa ? 1 : 0;
        if (ea != oa) ++any_diff;
    }
    const double limit = 1e-4;  // 99.99 % agreement
    const bool ok = double(hit_miss) <= limit * double(n) &&
                    double(t_diff) <= limit * double(both) && double(any_diff) <= limit * double(n);
    if (!ok) g_check_failed = true;
    std::fprintf(stderr,
                 "check %-22s %-7s %-6s rays=%zu closest: hits=%zu hit/miss mismatches=%zu "
                 "t>1e-4 mismatches=%zu (of %zu both-hit, worst rel %.2e) other-triangle=%zu | "
                 "any: hits=%zu mismatches=%zu | %s\n",
                 w.name.c_str(), set.name.c_str(), precision, n, hits, hit_miss, t_diff, both,
                 worst_rel, prim_diff, any_hits, any_diff, ok ? "OK" : "FAIL");
}

// ---- benchmarks ----

template <typename T>
void bm_build_ours(benchmark::State& state, const Workload* w) {
    size_t nodes = 0;
    for (auto _ : state) {
        Bvh<T> bvh(w->triangles);
        nodes = bvh.nodes().size();
        benchmark::DoNotOptimize(bvh.nodes().data());
    }
    state.counters["tris"] = double(w->triangles.size());
    state.counters["nodes"] = double(nodes);
}

void bm_build_embree(benchmark::State& state, const Workload* w, int threads) {
    for (auto _ : state) {
        RTCScene scene = nullptr;
        if (threads > 0) {
            tbb::task_arena arena(threads);  // Embree's TBB tasks run in the caller's arena
            arena.execute([&] { scene = build_embree(*w); });
        } else {
            scene = build_embree(*w);
        }
        benchmark::DoNotOptimize(scene);
        rtcReleaseScene(scene);
    }
    state.counters["tris"] = double(w->triangles.size());
}

template <typename T>
const std::vector<Ray<T>>& rays_of(const RaySet& s) {
    if constexpr (sizeof(T) == sizeof(float))
        return s.rf;
    else
        return s.rd;
}

template <typename T>
void bm_ours(benchmark::State& state, const Bvh<T>* bvh, const RaySet* set, bool any) {
    const auto& rays = rays_of<T>(*set);
    size_t hits = 0, traced = 0;
    for (auto _ : state) {
        size_t h = 0;
        if (any) {
            for (size_t i = 0; i < rays.size(); ++i)
                h += bvh->any(rays[i], T(set->tmax[i]), UINT32_MAX) ? 1 : 0;
        } else {
            for (size_t i = 0; i < rays.size(); ++i) {
                T t = T(set->tmax[i]), b1, b2;
                uint32_t index;
                h += bvh->closest(rays[i], t, index, b1, b2) ? 1 : 0;
                benchmark::DoNotOptimize(t);
            }
        }
        benchmark::DoNotOptimize(h);
        hits = h;
        traced += rays.size();
    }
    state.counters["rays/s"] = benchmark::Counter(double(traced), benchmark::Counter::kIsRate);
    state.counters["hit_rate"] = double(hits) / double(rays.size());
}

void bm_embree(benchmark::State& state, const Workload* w, const RaySet* set, bool any) {
    size_t hits = 0, traced = 0;
    for (auto _ : state) {
        size_t h = 0;
        if (any) {
            for (size_t i = 0; i < set->rf.size(); ++i)
                h += embree_any(w->embree, set->rf[i], set->tmax[i]) ? 1 : 0;
        } else {
            for (size_t i = 0; i < set->rf.size(); ++i) {
                const EmbreeHit e = embree_closest(w->embree, set->rf[i], set->tmax[i]);
                h += e.hit ? 1 : 0;
                benchmark::DoNotOptimize(e.t);
            }
        }
        benchmark::DoNotOptimize(h);
        hits = h;
        traced += set->rf.size();
    }
    state.counters["rays/s"] = benchmark::Counter(double(traced), benchmark::Counter::kIsRate);
    state.counters["hit_rate"] = double(hits) / double(set->rf.size());
}

void register_workload(const Workload* w) {
    const std::string b = "build/" + w->name + "/";
    benchmark::RegisterBenchmark((b + "ours_float").c_str(), bm_build_ours<float>, w)
        ->UseRealTime()
        ->Unit(benchmark::kMillisecond);
    benchmark::RegisterBenchmark((b + "ours_double").c_str(), bm_build_ours<double>, w)
        ->UseRealTime()
        ->Unit(benchmark::kMillisecond);
    benchmark::RegisterBenchmark((b + "embree").c_str(), bm_build_embree, w, 0)
        ->UseRealTime()
        ->Unit(benchmark::kMillisecond);
    benchmark::RegisterBenchmark((b + "embree_1thread").c_str(), bm_build_embree, w, 1)
        ->UseRealTime()
        ->Unit(benchmark::kMillisecond);
    for (const RaySet* set : {&w->primary, &w->random})
        for (const bool any : {false, true}) {
            const std::string p =
                "trace/" + w->name + "/" + set->name + "/" + (any ? "any" : "closest") + "/";
            benchmark::RegisterBenchmark((p + "ours_float").c_str(), bm_ours<float>, &w->bvh_f, set,
                                         any)
                ->Unit(benchmark::kMillisecond);
            benchmark::RegisterBenchmark((p + "ours_double").c_str(), bm_ours<double>, &w->bvh_d,
                                         set, any)
                ->Unit(benchmark::kMillisecond);
            benchmark::RegisterBenchmark((p + "embree").c_str(), bm_embree, w, set, any)
                ->Unit(benchmark::kMillisecond);
        }
}

}  // namespace

int main(int argc, char** argv) {
    std::string scenes_arg;
    if (!shadeval::init_benchmark(argc, argv, scenes_arg)) return 1;

    if (const char* v = std::getenv("SHADEVAL_BENCH_VERBOSE"); v != nullptr && *v != '\0')
        g_verbose = std::string_view(v) != "0";
    g_device = rtcNewDevice(nullptr);
    if (g_device == nullptr) {
        std::cerr << "bvh_bench: rtcNewDevice failed\n";
        return 1;
    }
    rtcSetDeviceErrorFunction(
        g_device,
        [](void*, RTCError code, const char* msg) {
            std::cerr << "embree error " << int(code) << ": " << (msg ? msg : "") << "\n";
        },
        nullptr);

    std::vector<std::unique_ptr<Workload>> workloads;
    if (auto w = make_suite(scenes_dir(scenes_arg))) workloads.push_back(std::move(w));
    workloads.push_back(make_torus("torus100k", 250, 200));
    workloads.push_back(make_torus("torus1M", 1000, 500));

    for (auto& w : workloads) {
        w->bvh_f = Bvh<float>(w->triangles);
        w->bvh_d = Bvh<double>(w->triangles);
        w->embree = build_embree(*w);
        for (const RaySet* set : {&w->primary, &w->random}) {
            check(*w, w->bvh_f, set->rf, *set, "float");
            check(*w, w->bvh_d, set->rd, *set, "double");
        }
        register_workload(w.get());
    }
    if (g_check_failed) std::cerr << "bvh_bench: CORRECTNESS CHECK FAILED (see above)\n";

    benchmark::RunSpecifiedBenchmarks();
    benchmark::Shutdown();
    for (auto& w : workloads) rtcReleaseScene(w->embree);
    rtcReleaseDevice(g_device);
    return g_check_failed ? 2 : 0;
}
