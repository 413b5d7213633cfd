# exporters: write a scene for POV-Ray or Blender, run it, read its image back. common/ is
# what both share; each renderer's sources live in its own folder (globbed, so a new file in
# pov/ or blender/ needs no edit here).
file(GLOB SHADEVAL_EXPORTER_SOURCES CONFIGURE_DEPENDS
     ${CMAKE_CURRENT_SOURCE_DIR}/common/*.cpp
     ${CMAKE_CURRENT_SOURCE_DIR}/pov/*.cpp
     ${CMAKE_CURRENT_SOURCE_DIR}/blender/*.cpp)
add_library(shadeval_exporters STATIC ${SHADEVAL_EXPORTER_SOURCES})
target_include_directories(shadeval_exporters PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(shadeval_exporters PUBLIC shadeval_scene PRIVATE shadeval_warnings)
