# process.cpp is shared; each exporter's sources live in its own folder (globbed, so a new
# file in pov/ or blender/ needs no edit here).
file(GLOB SHADEVAL_POV_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/pov/*.cpp)
file(GLOB SHADEVAL_BLENDER_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/blender/*.cpp)
add_library(shadeval_exporters STATIC process.cpp readback.cpp ${SHADEVAL_POV_SOURCES} ${SHADEVAL_BLENDER_SOURCES})
target_include_directories(shadeval_exporters PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(shadeval_exporters PUBLIC shadeval_reference PRIVATE shadeval_warnings)
