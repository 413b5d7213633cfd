# Google Benchmark targets (benchmark::benchmark is found by the root CMakeLists).
#   shadeval_bench: shadeval::render over every scene in scenes/*.json.
#   bvh_bench:      our Bvh<float>/Bvh<double> against Embree 3 on the same triangles and rays.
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

# mesh_setup: a mesh scene's load and set-up (BVH, grids), time and peak RSS by phase; scenes
# from perf/bumpy_sphere.py.
add_executable(mesh_setup mesh_setup.cpp)
target_link_libraries(mesh_setup PRIVATE shadeval_reference TBB::tbb shadeval_warnings)
