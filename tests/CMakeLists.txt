find_package(GTest CONFIG REQUIRED)
add_executable(shadeval_tests
  loader_test.cpp
  cli_test.cpp
  shading_test.cpp
  render_test.cpp
  suite_test.cpp
  process_test.cpp
  pov_test.cpp
  blender_test.cpp
  flip_test.cpp
  metrics_test.cpp
  validate_test.cpp)
target_link_libraries(shadeval_tests PRIVATE shadeval_reference shadeval_exporters shadeval_compare GTest::gtest_main TBB::tbb
                      OpenImageIO::OpenImageIO shadeval_warnings)
target_compile_definitions(shadeval_tests PRIVATE
  SHADEVAL_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  SHADEVAL_BINARY="$<TARGET_FILE:shadeval>")
add_dependencies(shadeval_tests shadeval)
include(GoogleTest)
gtest_discover_tests(shadeval_tests DISCOVERY_TIMEOUT 60)
