# validate: running and judging. The scoped model differences, the gate, the report, the
# bench (run, points, report, in-process timings) and plots (sources globbed).
file(GLOB SHADEVAL_VALIDATE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(shadeval_validate STATIC ${SHADEVAL_VALIDATE_SOURCES})
target_include_directories(shadeval_validate PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(shadeval_validate
  PUBLIC shadeval_reference shadeval_stress shadeval_exporters shadeval_compare
  PRIVATE TBB::tbb fmt::fmt shadeval_warnings)
