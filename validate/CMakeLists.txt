# Running and judging: scoped model differences and the gate (the validate and bench
# pipelines move here with the layout work).
add_library(shadeval_validate STATIC differences.cpp gate.cpp)
target_include_directories(shadeval_validate PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(shadeval_validate
  PUBLIC shadeval_reference shadeval_exporters shadeval_compare
  PRIVATE fmt::fmt shadeval_warnings)
