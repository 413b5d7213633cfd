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
  stress_page.cpp
  probe.cpp
  ${PROJECT_SOURCE_DIR}/scene/validation_settings.cpp)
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

add_executable(shadeval main.cpp cli_render.cpp cli_export.cpp cli_readback.cpp cli_compare.cpp cli_validate.cpp
               cli_stress.cpp cli_bench.cpp bench_points.cpp)
# The report's provenance: the version and the commit the binary was configured from
# (re-read whenever the checkout's HEAD moves).
set(SHADEVAL_GIT_COMMIT unknown)
find_package(Git QUIET)
if(GIT_FOUND AND EXISTS ${PROJECT_SOURCE_DIR}/.git)
  execute_process(COMMAND ${GIT_EXECUTABLE} rev-parse HEAD WORKING_DIRECTORY ${PROJECT_SOURCE_DIR}
                  OUTPUT_VARIABLE SHADEVAL_GIT_COMMIT OUTPUT_STRIP_TRAILING_WHITESPACE
                  ERROR_QUIET RESULT_VARIABLE _git_rc)
  if(NOT _git_rc EQUAL 0)
    set(SHADEVAL_GIT_COMMIT unknown)
  endif()
  foreach(_f ${PROJECT_SOURCE_DIR}/.git/HEAD ${PROJECT_SOURCE_DIR}/.git/packed-refs)
    if(EXISTS ${_f})
      set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${_f})
    endif()
  endforeach()
  file(GLOB _heads ${PROJECT_SOURCE_DIR}/.git/refs/heads/*)
  set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${_heads})
endif()
target_compile_definitions(shadeval PRIVATE SHADEVAL_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                           SHADEVAL_VERSION="${PROJECT_VERSION}"
                           SHADEVAL_GIT_COMMIT="${SHADEVAL_GIT_COMMIT}")
target_link_libraries(shadeval PRIVATE shadeval_validate shadeval_reference shadeval_exporters shadeval_compare CLI11::CLI11 TBB::tbb
                      shadeval_warnings)
