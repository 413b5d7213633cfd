// flip_bench: our FLIP (compare/flip.h) on 1920x1080 pairs, the fused implementation against
// the plain one it replaced (flip_*_plain, kept as the tests' oracle), LDR and HDR.
// Benchmarks are named flip/<ldr|hdr>/<fused|plain> (Google Benchmark appends /real_time).
//
// The pair: SHADEVAL_FLIP_BENCH_REF and SHADEVAL_FLIP_BENCH_TEST (two image files of one size,
// e.g. a suite scene rendered at 1920x1080 by the reference and by POV-Ray), or, without
// them, a generated one: a lit sphere over a gradient, against the same 2 % brighter with a
// wider highlight. LDR runs on the pair clamped to [0, 1]. Each benchmark runs for
// --benchmark_min_time (default 0.2 s, so at least one evaluation; pass the flag, or
// --benchmark_repetitions, for more).
#include <cmath>
#include <cstdlib>
#include <iostream>
#include <string>
#include <vector>

#include <benchmark/benchmark.h>

#include "compare/flip.h"
#include "core/image_io.h"
#include "perf/bench_args.h"

namespace {

using shadeval::FlipResult;
using shadeval::RgbImage;

// A sphere lit from the upper left (Lambert + Phong lobe of exponent n, peak `peak`) over a
// horizontal gradient: HDR where the highlight is.
RgbImage generated(int w, int h, float gain, float n, float peak) {
    RgbImage im{w, h, std::vector<float>(3 * size_t(w) * size_t(h))};
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            const float u = (2.0f * float(x) - float(w)) / float(h),
                        v = 1.0f - 2.0f * float(y) / float(h);
            const float r2 = u * u + v * v;
            float rgb[3] = {0.2f + 0.3f * float(x) / float(w), 0.25f, 0.3f};
            if (r2 < 0.64f) {
                const float nz = std::sqrt(0.64f - r2) / 0.8f, nx = u / 0.8f, ny = v / 0.8f;
                const float lx = -0.5f, ly = 0.5f, lz = 0.7071f;
                const float d = std::max(0.0f, nx * lx + ny * ly + nz * lz);
                const float rz = 2.0f * d * nz - lz;  // reflection towards the viewer (z)
                const float s = peak * std::pow(std::max(0.0f, rz), n);
                rgb[0] = 0.8f * d + s, rgb[1] = 0.5f * d + s, rgb[2] = 0.3f * d + s;
            }
            for (int c = 0; c < 3; ++c)
                im.rgb[3 * (size_t(y) * size_t(w) + size_t(x)) + c] = gain * rgb[c];
        }
    return im;
}

struct Pair {
    RgbImage ref, test;
};

const Pair& hdr_pair() {
    static const Pair p = [] {
        Pair q;
        const char* a = std::getenv("SHADEVAL_FLIP_BENCH_REF");
        const char* b = std::getenv("SHADEVAL_FLIP_BENCH_TEST");
        if (a && b) {
            for (auto [path, img] : {std::pair{a, &q.ref}, std::pair{b, &q.test}})
                if (auto e = shadeval::read_rgb(path, *img); !e.empty()) {
                    std::cerr << "flip_bench: " << e << "\n";
                    std::exit(2);
                }
        } else {
            q.ref = generated(1920, 1080, 1.0f, 40.0f, 8.0f);
            q.test = generated(1920, 1080, 1.02f, 30.0f, 8.0f);
        }
        return q;
    }();
    return p;
}

const Pair& ldr_pair() {
    static const Pair p = [] {
        Pair q = hdr_pair();
        for (RgbImage* im : {&q.ref, &q.test})
            for (float& v : im->rgb) v = std::min(1.0f, std::max(0.0f, v));
        return q;
    }();
    return p;
}

template <FlipResult (*Flip)(const RgbImage&, const RgbImage&, const shadeval::FlipParameters&)>
void run(benchmark::State& state, const Pair& pair) {
    double mean = 0.0;
    for (auto _ : state) {
        const FlipResult r = Flip(pair.ref, pair.test, {});
        mean = r.mean;  // used by the label: the call is not optimised away
    }
    state.SetLabel("FLIP mean " + std::to_string(mean));
    state.counters["Mpixels/s"] =
        benchmark::Counter(double(pair.ref.width) * pair.ref.height * 1e-6,
                           benchmark::Counter::kIsIterationInvariantRate);
}

}  // namespace

int main(int argc, char** argv) {
    std::string unused_scenes;
    if (!shadeval::init_benchmark(argc, argv, unused_scenes)) return 2;
    benchmark::RegisterBenchmark(
        "flip/ldr/fused", [](benchmark::State& s) { run<shadeval::flip_ldr>(s, ldr_pair()); })
        ->UseRealTime()
        ->Unit(benchmark::kMillisecond);
    benchmark::RegisterBenchmark(
        "flip/ldr/plain", [](benchmark::State& s) { run<shadeval::flip_ldr_plain>(s, ldr_pair()); })
        ->UseRealTime()
        ->Unit(benchmark::kMillisecond);
    benchmark::RegisterBenchmark(
        "flip/hdr/fused", [](benchmark::State& s) { run<shadeval::flip_hdr>(s, hdr_pair()); })
        ->UseRealTime()
        ->Unit(benchmark::kMillisecond);
    benchmark::RegisterBenchmark(
        "flip/hdr/plain", [](benchmark::State& s) { run<shadeval::flip_hdr_plain>(s, hdr_pair()); })
        ->UseRealTime()
        ->Unit(benchmark::kMillisecond);
    benchmark::RunSpecifiedBenchmarks();
    benchmark::Shutdown();
    return 0;
}
