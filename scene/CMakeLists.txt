# scene: the shadeval-scene/1 model, its limits, the JSON and OBJ loaders and the typed
# `validation` settings, finding the scene files of a run (discovery), and importing models
# with assimp (import_assimp, import_mapping).
add_library(shadeval_scene STATIC loader.cpp obj.cpp validation_settings.cpp discovery.cpp
            import_mapping.cpp import_write.cpp)
if(assimp_FOUND)
  target_sources(shadeval_scene PRIVATE import_assimp.cpp import_obj_numbers.cpp)
  target_link_libraries(shadeval_scene PRIVATE assimp::assimp)
else()
  target_sources(shadeval_scene PRIVATE import_unavailable.cpp)
endif()
target_include_directories(shadeval_scene PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(shadeval_scene
  PUBLIC shadeval_core glm::glm nlohmann_json::nlohmann_json
  PRIVATE tinyobjloader::tinyobjloader_double fmt::fmt shadeval_warnings)
target_compile_definitions(shadeval_scene PUBLIC GLM_FORCE_XYZW_ONLY)
