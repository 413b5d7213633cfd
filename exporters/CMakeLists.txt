# One library per exporter keeps their sources apart; process.cpp is shared.
add_library(shadeval_exporters STATIC
  process.cpp
  pov/pov_stub.cpp
  blender/blender_stub.cpp)
target_include_directories(shadeval_exporters PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(shadeval_exporters PUBLIC shadeval_reference PRIVATE shadeval_warnings)
