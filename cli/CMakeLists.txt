# cli: the `shadeval` binary. main.cpp and one thin file per sub-command. Built at build/shadeval.
file(GLOB SHADEVAL_CLI_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_executable(shadeval ${SHADEVAL_CLI_SOURCES})
set_target_properties(shadeval PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})
# The report's provenance: the version and the commit the binary was configured from
# (re-read whenever the checkout's HEAD moves).
set(SHADEVAL_GIT_COMMIT unknown)
find_package(Git QUIET)
if(GIT_FOUND AND EXISTS ${PROJECT_SOURCE_DIR}/.git)
  execute_process(COMMAND ${GIT_EXECUTABLE} rev-parse HEAD WORKING_DIRECTORY ${PROJECT_SOURCE_DIR}
                  OUTPUT_VARIABLE SHADEVAL_GIT_COMMIT OUTPUT_STRIP_TRAILING_WHITESPACE
                  ERROR_QUIET RESULT_VARIABLE _git_rc)
  if(NOT _git_rc EQUAL 0)
    set(SHADEVAL_GIT_COMMIT unknown)
  endif()
  foreach(_f ${PROJECT_SOURCE_DIR}/.git/HEAD ${PROJECT_SOURCE_DIR}/.git/packed-refs)
    if(EXISTS ${_f})
      set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${_f})
    endif()
  endforeach()
  file(GLOB _heads ${PROJECT_SOURCE_DIR}/.git/refs/heads/*)
  set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${_heads})
endif()
target_compile_definitions(shadeval PRIVATE SHADEVAL_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                           SHADEVAL_VERSION="${PROJECT_VERSION}"
                           SHADEVAL_GIT_COMMIT="${SHADEVAL_GIT_COMMIT}")
target_link_libraries(shadeval PRIVATE shadeval_validate shadeval_scene_import CLI11::CLI11 TBB::tbb
                      shadeval_warnings)
