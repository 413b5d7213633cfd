# A validation suite as CTest tests: one test per (scene, renderer) job, each a
# `shadeval validate SCENE --renderers R` into its own report folder against one shared
# cache, so that CTest (or CDash, or a CI that reads JUnit) is the engine that schedules,
# selects and shards the jobs (docs/distributed.md):
#
#   cmake -S ctest-suite -B build-suite -DSHADEVAL=build/shadeval -DSHADEVAL_SCENES=scenes
#   ctest --test-dir build-suite -j2                      # every job, two at a time
#   ctest --test-dir build-suite -L povray                # the POV-Ray jobs only
#   ctest --test-dir build-suite -I 1,,4 --output-junit shard1.xml   # every 4th job from 1
#
# Labels: the renderer (reference, povray, blender; blender-physical has blender and
# physical) and the scene's file name. Blender jobs share the resource lock `blender`: one
# Cycles render uses every core, two at once only thrash.
# A separate project, not part of shadeval's own build: its tests are the suite's renders,
# not shadeval's unit tests.
cmake_minimum_required(VERSION 3.22)
project(shadeval_suite NONE)

set(SHADEVAL "" CACHE FILEPATH "The shadeval binary to run")
set(SHADEVAL_SCENES "" CACHE STRING "Scene files and/or folders of scene files (*.json), ;-separated")
set(SHADEVAL_RENDERERS "reference;povray;blender;blender-physical" CACHE STRING
    "The renderers, one job per scene and renderer")
set(SHADEVAL_OUT "${CMAKE_BINARY_DIR}/reports" CACHE PATH "Where each job's report folder goes")
set(SHADEVAL_CACHE "${CMAKE_BINARY_DIR}/cache" CACHE PATH
    "The cache every job shares (may be on a shared file system)")
set(SHADEVAL_ARGS "" CACHE STRING "Further `shadeval validate` options for every job (;-separated)")
set(SHADEVAL_TIMEOUT 1800 CACHE STRING "Seconds a job may take")

if(NOT EXISTS "${SHADEVAL}")
  message(FATAL_ERROR "SHADEVAL=${SHADEVAL}: no such file; give the built binary, e.g. "
                      "-DSHADEVAL=/path/to/build/shadeval")
endif()
set(_files "")
foreach(_item IN LISTS SHADEVAL_SCENES)
  if(IS_DIRECTORY "${_item}")
    file(GLOB _found CONFIGURE_DEPENDS "${_item}/*.json")
    list(SORT _found)
    list(APPEND _files ${_found})
  elseif(EXISTS "${_item}")
    list(APPEND _files "${_item}")
  else()
    message(FATAL_ERROR "SHADEVAL_SCENES: ${_item}: no such file or folder")
  endif()
endforeach()
if(NOT _files)
  message(FATAL_ERROR "SHADEVAL_SCENES names no scene files (*.json); give files or folders")
endif()
foreach(_r IN LISTS SHADEVAL_RENDERERS)
  if(NOT _r MATCHES "^(reference|povray|blender|blender-physical)$")
    message(FATAL_ERROR "SHADEVAL_RENDERERS: unknown renderer '${_r}' "
                        "(expected reference, povray, blender, blender-physical)")
  endif()
endforeach()

enable_testing()
foreach(_scene IN LISTS _files)
  get_filename_component(_name "${_scene}" NAME_WE)
  foreach(_r IN LISTS SHADEVAL_RENDERERS)
    set(_test "${_name}/${_r}")
    add_test(NAME "${_test}"
             COMMAND "${SHADEVAL}" validate "${_scene}" --renderers "${_r}"
                     --out "${SHADEVAL_OUT}/${_name}-${_r}" --cache "${SHADEVAL_CACHE}"
                     ${SHADEVAL_ARGS})
    set(_labels "${_name}")
    if(_r STREQUAL "blender-physical")
      list(APPEND _labels blender physical)
    else()
      list(APPEND _labels "${_r}")
    endif()
    set_tests_properties("${_test}" PROPERTIES LABELS "${_labels}" TIMEOUT ${SHADEVAL_TIMEOUT})
    if(_r MATCHES "^blender")
      set_tests_properties("${_test}" PROPERTIES RESOURCE_LOCK blender)
    endif()
    # Ordering only (not a fixture): when both run, the reference renders first and the other
    # jobs of the scene find it in the cache; `ctest -L povray` still runs only POV-Ray jobs.
    if(NOT _r STREQUAL "reference" AND "reference" IN_LIST SHADEVAL_RENDERERS)
      set_tests_properties("${_test}" PROPERTIES DEPENDS "${_name}/reference")
    endif()
  endforeach()
endforeach()
