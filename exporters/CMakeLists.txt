# exporters: write a scene for POV-Ray or Blender, run it, read its image back. common/ is
# what both share; each renderer's sources live in its own folder (globbed, so a new file in
# pov/ or blender/ needs no edit here).
file(GLOB SHADEVAL_EXPORTER_SOURCES CONFIGURE_DEPENDS
     ${CMAKE_CURRENT_SOURCE_DIR}/common/*.cpp
     ${CMAKE_CURRENT_SOURCE_DIR}/pov/*.cpp
     ${CMAKE_CURRENT_SOURCE_DIR}/blender/*.cpp)
add_library(shadeval_exporters STATIC ${SHADEVAL_EXPORTER_SOURCES})
target_include_directories(shadeval_exporters PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(shadeval_exporters PUBLIC shadeval_scene shadeval_image_io PRIVATE shadeval_warnings)

# The Blender script is a real Python file (exporters/blender/shadeval_blender.py, parsed and
# linted by tests without Blender), embedded at build time as kScriptTemplate
# (blender_export.h): regenerated whenever the .py (or the embedding script) changes.
set(_blender_py ${CMAKE_CURRENT_SOURCE_DIR}/blender/shadeval_blender.py)
set(_blender_py_cpp ${CMAKE_CURRENT_BINARY_DIR}/shadeval_blender_py.cpp)
add_custom_command(
  OUTPUT ${_blender_py_cpp}
  COMMAND ${CMAKE_COMMAND} -DINPUT=${_blender_py} -DOUTPUT=${_blender_py_cpp}
          -DNAMESPACE=shadeval::blender -DSYMBOL=kScriptTemplate
          -DHEADER=exporters/blender/blender_export.h
          -P ${CMAKE_CURRENT_SOURCE_DIR}/embed_text.cmake
  DEPENDS ${_blender_py} ${CMAKE_CURRENT_SOURCE_DIR}/embed_text.cmake
  COMMENT "Embedding exporters/blender/shadeval_blender.py"
  VERBATIM)
target_sources(shadeval_exporters PRIVATE ${_blender_py_cpp})
