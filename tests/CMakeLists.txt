find_package(GTest CONFIG REQUIRED)
add_executable(shadeval_tests
  loader_test.cpp
  cli_test.cpp
  shading_test.cpp
  render_test.cpp
  triangle_grid_test.cpp
  suite_test.cpp
  process_test.cpp
  pov_test.cpp
  blender_test.cpp
  flip_test.cpp
  metrics_test.cpp
  validate_test.cpp
  stress_test.cpp
  fault_test.cpp
  fuzz_regression_test.cpp
  image_read_test.cpp
  fuzz_screen_test.cpp
  bench_test.cpp
  gate_test.cpp
  verdict_cli_test.cpp)
target_link_libraries(shadeval_tests PRIVATE shadeval_validate shadeval_reference shadeval_exporters shadeval_compare GTest::gtest_main TBB::tbb
                      OpenImageIO::OpenImageIO shadeval_warnings)
target_compile_definitions(shadeval_tests PRIVATE
  SHADEVAL_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  SHADEVAL_BINARY="$<TARGET_FILE:shadeval>")
add_dependencies(shadeval_tests shadeval)
# A few ctest entries over one test binary (every process start costs ~0.5 s of dynamic
# linking for OpenImageIO, so one process per test would dominate the run), split so that
# ctest -j runs the slow groups side by side. POV-Ray and Blender tests run in CI: never skipped.
set(_tests $<TARGET_FILE:shadeval_tests>)
add_test(NAME unit COMMAND ${_tests} --gtest_filter=-Pov*:Blender*:Cli*:Suite*:Process*:Validate*:Fault*:Bench*)
add_test(NAME suite COMMAND ${_tests} --gtest_filter=Suite*)
add_test(NAME cli COMMAND ${_tests} --gtest_filter=Cli*:Process*:Validate*)
add_test(NAME bench-cli COMMAND ${_tests} --gtest_filter=Bench*)
add_test(NAME povray COMMAND ${_tests} --gtest_filter=Pov*)
add_test(NAME blender COMMAND ${_tests} --gtest_filter=Blender*)
# Stand-in renderers that fail, hostile scenes, limits, interrupted writes (tests/fault_test.cpp).
add_test(NAME faults COMMAND ${_tests} --gtest_filter=Fault*)
set_tests_properties(unit suite cli bench-cli povray blender faults PROPERTIES TIMEOUT 1800)

# The report page in headless Chromium: a small validate run, then every image must load
# with no console errors; the screenshot is the test's artefact (build/report-page.png).
add_test(NAME report-page
  COMMAND sh -c "'$<TARGET_FILE:shadeval>' validate '${PROJECT_SOURCE_DIR}/scenes/phong-lobe.json' '${PROJECT_SOURCE_DIR}/scenes/plane-shadows.json' --renderers reference,povray --out '${CMAKE_BINARY_DIR}/report-page'; test $? -le 3 && /usr/bin/python3 '${CMAKE_CURRENT_SOURCE_DIR}/report_page_test.py' '${CMAKE_BINARY_DIR}/report-page' '${CMAKE_BINARY_DIR}/report-page.png'")

# Regression: one test per suite scene, the reference against scenes/baselines/ (update them
# with `shadeval validate --renderers reference --baseline scenes/baselines --update-baseline`).
file(GLOB _suite_scenes CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/scenes/*.json)
foreach(_scene IN LISTS _suite_scenes)
  get_filename_component(_name ${_scene} NAME_WE)
  add_test(NAME regression-${_name}
    COMMAND $<TARGET_FILE:shadeval> validate ${_scene} --renderers reference
            --baseline ${PROJECT_SOURCE_DIR}/scenes/baselines --out ${CMAKE_BINARY_DIR}/regression/${_name})
endforeach()
