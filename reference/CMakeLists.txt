add_library(shadeval_reference STATIC
  loader.cpp
  obj.cpp
  bvh.cpp
  triangle_grid.cpp
  plan.cpp
  render.cpp
  image_io.cpp
  image_read.cpp
  cleanup.cpp
  stress.cpp stress_formulas.cpp stress_claims.cpp stress_geometry.cpp stress_scenes.cpp
  stress_page.cpp)
target_include_directories(shadeval_reference PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(shadeval_reference
  PUBLIC glm::glm nlohmann_json::nlohmann_json OpenImageIO::OpenImageIO fmt::fmt
  PRIVATE TBB::tbb tinyobjloader::tinyobjloader_double shadeval_warnings)
target_compile_definitions(shadeval_reference PUBLIC GLM_FORCE_XYZW_ONLY)
# The renderer's loops over ray lanes (render.cpp, bvh.cpp) vectorise only if std::sqrt may be
# one instruction (no errno to set for a negative argument; nothing here reads errno) and if
# the compiler may evaluate both arms of a select (no trap to raise: nothing here enables
# floating-point traps). Neither changes a value: IEEE results are the same.
target_compile_options(shadeval_reference PRIVATE -fno-math-errno -fno-trapping-math)

add_executable(shadeval main.cpp cli_render.cpp cli_export.cpp cli_compare.cpp cli_validate.cpp
               cli_stress.cpp cli_bench.cpp bench_points.cpp)
target_compile_definitions(shadeval PRIVATE SHADEVAL_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
target_link_libraries(shadeval PRIVATE shadeval_reference shadeval_exporters shadeval_compare CLI11::CLI11 TBB::tbb
                      shadeval_warnings)
