// Command line shared by the benchmark programs.
#pragma once

#include <string>
#include <string_view>
#include <vector>

#include <benchmark/benchmark.h>

namespace shadeval {

// Our --scenes=DIR is taken out before Google Benchmark sees the flags; a default
// --benchmark_min_time goes first so that one given on the command line wins.
// Returns false (after Google Benchmark's own message) on an unrecognised argument.
inline bool init_benchmark(int argc, char** argv, std::string& scenes_arg) {
    static std::string min_time = "--benchmark_min_time=0.2";
    std::vector<char*> args{argv[0], min_time.data()};
    for (int i = 1; i < argc; ++i) {
        const std::string_view a(argv[i]);
        if (a.rfind("--scenes=", 0) == 0)
            scenes_arg = std::string(a.substr(9));
        else
            args.push_back(argv[i]);
    }
    int n = int(args.size());
    benchmark::Initialize(&n, args.data());
    return !benchmark::ReportUnrecognizedArguments(n, args.data());
}

}  // namespace shadeval
