# scene: the shadeval-scene/1 model, its limits, the JSON and OBJ loaders and the typed
# `validation` settings, finding the scene files of a run (discovery). shadeval_scene_import:
# importing models with assimp (import_assimp, import_mapping), textures read through
# core's image files, apart so that loading a scene needs neither assimp nor OpenImageIO.
add_library(shadeval_scene STATIC scene.cpp loader.cpp obj.cpp validation_settings.cpp
            discovery.cpp)
target_include_directories(shadeval_scene PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(shadeval_scene
  PUBLIC shadeval_core glm::glm nlohmann_json::nlohmann_json
  PRIVATE tinyobjloader::tinyobjloader_double fmt::fmt shadeval_warnings)
target_compile_definitions(shadeval_scene PUBLIC GLM_FORCE_XYZW_ONLY)

add_library(shadeval_scene_import STATIC import_mapping.cpp import_write.cpp)
if(assimp_FOUND)
  target_sources(shadeval_scene_import PRIVATE import_assimp.cpp import_obj_numbers.cpp)
  target_link_libraries(shadeval_scene_import PRIVATE assimp::assimp)
else()
  target_sources(shadeval_scene_import PRIVATE import_unavailable.cpp)
endif()
target_link_libraries(shadeval_scene_import PUBLIC shadeval_scene shadeval_image_io
                      PRIVATE fmt::fmt shadeval_warnings)
