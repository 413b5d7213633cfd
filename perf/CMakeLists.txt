# Google Benchmark targets (benchmark::benchmark is found by the root CMakeLists).
#   shadeval_bench: shadeval::render over every scene in scenes/*.json.
#   bvh_bench:      our Bvh<float>/Bvh<double> against Embree 3 on the same triangles and rays.
#   flip_bench:     FLIP (compare/flip.h) on 1920x1080 LDR and HDR pairs, fused against plain.
# perf/run_bench.sh builds and runs both and prints a summary.
find_package(embree 3 CONFIG REQUIRED)

add_executable(shadeval_bench render_bench.cpp)
target_link_libraries(shadeval_bench PRIVATE shadeval_reference benchmark::benchmark
                      shadeval_warnings)
target_compile_definitions(shadeval_bench PRIVATE SHADEVAL_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

add_executable(bvh_bench bvh_vs_embree.cpp)
target_link_libraries(bvh_bench PRIVATE shadeval_reference embree TBB::tbb benchmark::benchmark
                      shadeval_warnings)
target_compile_definitions(bvh_bench PRIVATE SHADEVAL_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

# trace_ratio: POV-Ray's Trace Time over the reference's render loop, per scene (issue 3's ratio).
add_executable(trace_ratio trace_ratio.cpp)
target_link_libraries(trace_ratio PRIVATE shadeval_validate fmt::fmt
                      nlohmann_json::nlohmann_json shadeval_warnings)
target_compile_definitions(trace_ratio PRIVATE SHADEVAL_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

# POV-Ray's command line and statistics as trace_ratio and scale_sweep read them.
add_library(shadeval_perf_pov STATIC pov_stats.cpp)
target_include_directories(shadeval_perf_pov PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(shadeval_perf_pov PUBLIC shadeval_core PRIVATE fmt::fmt shadeval_warnings)
target_link_libraries(trace_ratio PRIVATE shadeval_perf_pov)

# scale_sweep: POV-Ray and the reference on generated scenes of growing size (issue 16). Each
# measured process is started by measured_exec, which links nothing of ours, so that its
# ru_maxrss is its own (see measured_exec.cpp).
add_executable(measured_exec measured_exec.cpp)
target_link_libraries(measured_exec PRIVATE shadeval_warnings)
# Its reference runs are scale_reference, which links the renderer alone (no image files:
# its peak memory is the renderer's); `shadeval render` is measured beside it.
add_executable(scale_reference scale_reference.cpp)
target_link_libraries(scale_reference PRIVATE shadeval_reference nlohmann_json::nlohmann_json
                      shadeval_warnings)
add_executable(scale_sweep scale_sweep.cpp scale_scenes.cpp)
target_link_libraries(scale_sweep PRIVATE shadeval_validate shadeval_perf_pov CLI11::CLI11
                      fmt::fmt nlohmann_json::nlohmann_json shadeval_warnings)
add_dependencies(scale_sweep measured_exec scale_reference shadeval)

# Its smoke test, when the tests are built too: the two smallest points at half size, one run
# (a few seconds), and POV-Ray missing is exit 3.
if(SHADEVAL_BUILD_TESTS)
  add_test(NAME perf-scale-sweep-smoke
    COMMAND /usr/bin/python3 ${PROJECT_SOURCE_DIR}/tests/perf/scale_sweep_smoke.py
            $<TARGET_FILE:scale_sweep> ${CMAKE_BINARY_DIR}/perf-scale-sweep-smoke)
  set_tests_properties(perf-scale-sweep-smoke PROPERTIES TIMEOUT 300 LABELS perf)
endif()

# mesh_setup: a mesh scene's load and set-up (BVH, grids), time and peak RSS by phase; scenes
# from perf/bumpy_sphere.py.
add_executable(mesh_setup mesh_setup.cpp)
target_link_libraries(mesh_setup PRIVATE shadeval_reference TBB::tbb fmt::fmt shadeval_warnings)

# flip_bench: our FLIP on a 1920x1080 pair, fused against the plain form (compare/flip.h).
add_executable(flip_bench flip_bench.cpp)
target_link_libraries(flip_bench PRIVATE shadeval_compare benchmark::benchmark shadeval_warnings)
