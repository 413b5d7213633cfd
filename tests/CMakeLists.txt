find_package(GTest CONFIG REQUIRED)
# One test binary per folder of the pipeline (tests/<folder>/ mirrors <folder>/), each
# linking only the library it tests (and what that library links), so a test of compare/
# cannot lean on the renderer. Tests that run the `shadeval` binary use tests/test_util.h.
set(_test_folders core scene reference exporters compare validate scenes cli)
set(_lib_core shadeval_core shadeval_compare)  # + compare: aux files read back as masks
set(_lib_scene shadeval_scene_import)  # the loaders and the importers
set(_lib_reference shadeval_reference shadeval_stress)
set(_lib_exporters shadeval_validate)  # the runners with the reference's hints (validate/renderers.h)
set(_lib_compare shadeval_compare shadeval_reference)  # + reference: renders to measure
set(_lib_validate shadeval_validate)
set(_lib_scenes shadeval_reference)
set(_lib_cli shadeval_validate shadeval_scene_import)
foreach(_folder IN LISTS _test_folders)
  file(GLOB _sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${_folder}/*.cpp)
  if(NOT assimp_FOUND)  # `shadeval import` is not built in: its tests neither
    list(FILTER _sources EXCLUDE REGEX "/import[a-z_]*_test\\.cpp$")
  endif()
  set(_target shadeval_${_folder}_tests)
  add_executable(${_target} ${_sources})
  # The tests' own code at -O1 (after the build type's -O3, so it wins): it checks, the
  # libraries it links do the work. Compiling fault_test.cpp takes 61 s of CPU at -O3 and
  # 35 s at -O1, loader_test.cpp 43 and 30 s; test code is about half of a cold build.
  target_compile_options(${_target} PRIVATE -O1)
  set_target_properties(${_target} PROPERTIES UNITY_BUILD ${SHADEVAL_UNITY_TESTS}
                                              UNITY_BUILD_BATCH_SIZE 0)
  target_link_libraries(${_target} PRIVATE ${_lib_${_folder}} GTest::gtest_main TBB::tbb
                        OpenImageIO::OpenImageIO fmt::fmt shadeval_warnings)
  target_include_directories(${_target} PRIVATE ${PROJECT_SOURCE_DIR})
  target_compile_definitions(${_target} PRIVATE
    SHADEVAL_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    SHADEVAL_BINARY="$<TARGET_FILE:shadeval>")
  add_dependencies(${_target} shadeval)
endforeach()

# ctest entries follow the folders (every process start costs ~0.5 s of dynamic linking for
# OpenImageIO, so one process per test would dominate the run); the slow groups are split so
# that ctest -j runs them side by side. POV-Ray and Blender tests run in CI: never skipped.
function(shadeval_test name folder)
  add_test(NAME ${name} COMMAND $<TARGET_FILE:shadeval_${folder}_tests> ${ARGN})
  set_tests_properties(${name} PROPERTIES TIMEOUT 1800 LABELS ${folder})
endfunction()
shadeval_test(core core)
shadeval_test(scene scene)
shadeval_test(reference reference)
shadeval_test(exporters-povray exporters --gtest_filter=Pov*)
shadeval_test(exporters-blender exporters --gtest_filter=Blender*)
# exporters/common/: the job folder and log timing shared by both runners.
shadeval_test(exporters-common exporters --gtest_filter=Common*)
# The Blender script without Blender: the embedded source file parses and holds its one
# placeholder; the scripts `shadeval export --to blender` writes parse and carry the scene.
add_test(NAME exporters-blender-script
  COMMAND /usr/bin/python3 -c "import ast,sys; ast.parse(open(sys.argv[1]).read(), sys.argv[1])"
          ${PROJECT_SOURCE_DIR}/exporters/blender/shadeval_blender.py)
add_test(NAME exporters-blender-script-template
  COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/exporters/blender_script_check.py
          --template ${PROJECT_SOURCE_DIR}/exporters/blender/shadeval_blender.py)
add_test(NAME exporters-blender-script-written
  COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/exporters/blender_script_check.py
          --written $<TARGET_FILE:shadeval> ${CMAKE_BINARY_DIR}/blender-script-written
          ${PROJECT_SOURCE_DIR}/scenes/far-offset.json
          ${PROJECT_SOURCE_DIR}/scenes/camera-inside-sphere.json
          ${PROJECT_SOURCE_DIR}/scenes/smooth-mesh-obj.json
          ${PROJECT_SOURCE_DIR}/scenes/multi-light-colours.json)
set_tests_properties(exporters-blender-script exporters-blender-script-template
                     exporters-blender-script-written PROPERTIES LABELS exporters)
# pyflakes (Debian's python3-pyflakes) on the script, where it is installed.
execute_process(COMMAND /usr/bin/python3 -m pyflakes --version RESULT_VARIABLE _pyflakes
                OUTPUT_QUIET ERROR_QUIET)
if(_pyflakes EQUAL 0)
  add_test(NAME exporters-blender-script-pyflakes
    COMMAND /usr/bin/python3 -m pyflakes ${PROJECT_SOURCE_DIR}/exporters/blender/shadeval_blender.py
            ${CMAKE_CURRENT_SOURCE_DIR}/exporters/blender_script_check.py)
  set_tests_properties(exporters-blender-script-pyflakes PROPERTIES LABELS exporters)
else()
  message(STATUS "pyflakes not found (apt-get install python3-pyflakes): "
                 "exporters-blender-script-pyflakes is not run")
endif()
shadeval_test(compare compare)
shadeval_test(validate validate)
shadeval_test(scenes scenes)
shadeval_test(cli cli --gtest_filter=-Bench*:Fault*:PovVerdict*:BlenderVerdict*:ImportCli*)
shadeval_test(cli-bench cli --gtest_filter=Bench*)
# Stand-in renderers that fail, hostile scenes, limits, interrupted writes (cli/fault_test.cpp).
shadeval_test(cli-faults cli --gtest_filter=Fault*)
shadeval_test(cli-povray cli --gtest_filter=PovVerdict*)
shadeval_test(cli-blender cli --gtest_filter=BlenderVerdict*)
# shadeval import on assimp-testmodels: two imported scenes validated against POV-Ray and
# Blender (about 20 s), and every OBJ and COLLADA file of the package imported (a scene or a
# clear error, never a crash: tests/scene/import_table.py).
if(assimp_FOUND)
  shadeval_test(cli-import cli --gtest_filter=ImportCli*)
  add_test(NAME import-testmodels COMMAND /usr/bin/python3
           ${CMAKE_CURRENT_SOURCE_DIR}/scene/import_table.py $<TARGET_FILE:shadeval>)
  set_tests_properties(import-testmodels PROPERTIES LABELS cli SKIP_RETURN_CODE 77)
endif()

# The layering rule: an include against the pipeline's direction fails (layering_test.py).
add_test(NAME layering COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/layering_test.py
         ${PROJECT_SOURCE_DIR})
set_tests_properties(layering PROPERTIES LABELS layout)

# The report page in headless Chromium (report_page_test.py makes its own small report: two
# scenes, the reference, POV-Ray and a failing baseline): the matrix and its filters, the
# viewer's flicker, wipe, exposure, gamma and zoom read back from the canvas, the inspector
# and the region statistic against the EXR files (OpenImageIO's Python bindings), no console
# errors, no broken images; the screenshot is its artefact (build/report-page.png).
add_test(NAME report-page
  COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/report_page_test.py
          --shadeval $<TARGET_FILE:shadeval> --source ${PROJECT_SOURCE_DIR}
          --work ${CMAKE_BINARY_DIR}/report-page ${CMAKE_BINARY_DIR}/report-page.png)

# Regression: one test per suite scene, the reference against scenes/baselines/ (update them
# with `shadeval validate --renderers reference --baseline scenes/baselines --update-baseline`).
file(GLOB _suite_scenes CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/scenes/*.json)
foreach(_scene IN LISTS _suite_scenes)
  get_filename_component(_name ${_scene} NAME_WE)
  add_test(NAME regression-${_name}
    COMMAND $<TARGET_FILE:shadeval> validate ${_scene} --renderers reference
            --baseline ${PROJECT_SOURCE_DIR}/scenes/baselines --out ${CMAKE_BINARY_DIR}/regression/${_name})
  set_tests_properties(regression-${_name} PROPERTIES LABELS regression)
endforeach()

# Distributed validation (docs/distributed.md), each on a few tiny scenes with the reference
# and POV-Ray (seconds): 3 concurrent `validate --shard K/3` on one shared cache merged and
# compared with the unsharded report, and merge's refusals (missing shard, another scene set
# or shard count, no part); 4 concurrent writers on one cache (valid entries only, no stale
# rows), a corrupted entry rendered again, dead writers' leftovers swept; ctest-suite/
# configured for two scenes: -L povray, -I striding and one JUnit case per job.
add_test(NAME cli-distributed-merge
  COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/cli/distributed_test.py merge
          $<TARGET_FILE:shadeval> ${CMAKE_BINARY_DIR}/distributed-merge)
add_test(NAME cli-distributed-cache
  COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/cli/distributed_test.py cache
          $<TARGET_FILE:shadeval> ${CMAKE_BINARY_DIR}/distributed-cache)
add_test(NAME cli-ctest-suite
  COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/cli/ctest_suite_test.py
          $<TARGET_FILE:shadeval> ${PROJECT_SOURCE_DIR} ${CMAKE_BINARY_DIR}/ctest-suite-test)
set_tests_properties(cli-distributed-merge cli-distributed-cache cli-ctest-suite
                     PROPERTIES LABELS cli TIMEOUT 600)
