# libFuzzer targets (SHADEVAL_FUZZ=ON, clang): the scene loader on JSON text, the OBJ reader,
# and the image inputs of `shadeval compare`. The root CMakeLists compiles every project
# library with -fsanitize=fuzzer-no-link,address,undefined; only these targets link libFuzzer.
# `ctest -L fuzz` runs each for SHADEVAL_FUZZ_SECONDS on a copy of its corpus in the build
# tree; any crash, leak, hang (-timeout), out-of-memory or sanitizer report fails the test.
set(SHADEVAL_FUZZ_SECONDS 60 CACHE STRING "Seconds each fuzz target runs under ctest -L fuzz")

set(_fuzz_src ${CMAKE_CURRENT_SOURCE_DIR})
set(_fuzz_bin ${CMAKE_CURRENT_BINARY_DIR})
set(_fuzz_targets scene obj image)

foreach(_t IN LISTS _fuzz_targets)
  add_executable(fuzz_${_t} fuzz_${_t}.cpp)
  target_link_libraries(fuzz_${_t} PRIVATE shadeval_scene shadeval_compare shadeval_warnings)
  target_link_options(fuzz_${_t} PRIVATE -fsanitize=fuzzer,address,undefined)
endforeach()
# OBJ "file" references in fuzzed scenes resolve against scene_root/ (small meshes only, so
# a run stays fast: the suite's 51,200-triangle torus is not there).
target_compile_definitions(fuzz_scene PRIVATE SHADEVAL_FUZZ_SCENE_DIR="${_fuzz_src}/scene_root")

# The working corpus: checked-in seeds (corpus/<target>/), the suite's scenes for the scene
# target, and the OBJs of scene_root. libFuzzer adds what it finds here, never to the sources.
file(GLOB _suite_scenes CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/scenes/*.json)
file(GLOB _root_meshes CONFIGURE_DEPENDS ${_fuzz_src}/scene_root/meshes/*.obj)
add_custom_target(fuzz_corpus
  COMMAND ${CMAKE_COMMAND} -E make_directory ${_fuzz_bin}/artifacts
  COMMAND ${CMAKE_COMMAND} -E copy_directory ${_fuzz_src}/corpus ${_fuzz_bin}/corpus
  COMMAND ${CMAKE_COMMAND} -E copy ${_suite_scenes} ${_fuzz_bin}/corpus/scene/
  COMMAND ${CMAKE_COMMAND} -E copy ${_root_meshes} ${_fuzz_bin}/corpus/obj/
  COMMENT "Seeding the fuzz corpora in ${_fuzz_bin}/corpus"
  VERBATIM)
add_custom_target(shadeval_fuzz ALL DEPENDS fuzz_scene fuzz_obj fuzz_image fuzz_corpus)

# Suppressions name third-party library frames only (see README.md and suppressions/).
set(_supp ${_fuzz_src}/suppressions)
set(_fuzz_env
  "ASAN_OPTIONS=suppressions=${_supp}/asan.supp:detect_leaks=1:abort_on_error=0"
  "LSAN_OPTIONS=suppressions=${_supp}/lsan.supp:print_suppressions=0"
  "UBSAN_OPTIONS=suppressions=${_supp}/ubsan.supp:halt_on_error=1:print_stacktrace=1")
set(_dict_scene -dict=${_fuzz_src}/scene.dict)
set(_dict_obj -dict=${_fuzz_src}/obj.dict)
set(_dict_image "")
foreach(_t IN LISTS _fuzz_targets)
  set(_regressions "")
  if(IS_DIRECTORY ${_fuzz_src}/regressions/${_t})
    set(_regressions ${_fuzz_src}/regressions/${_t})
  endif()
  # Regression inputs go second: read (so every run re-checks them) but never written to.
  add_test(NAME fuzz-${_t}
    COMMAND $<TARGET_FILE:fuzz_${_t}> ${_dict_${_t}}
            -max_total_time=${SHADEVAL_FUZZ_SECONDS} -timeout=10 -rss_limit_mb=2048
            -print_final_stats=1 -artifact_prefix=${_fuzz_bin}/artifacts/${_t}-
            ${_fuzz_bin}/corpus/${_t} ${_regressions}
    WORKING_DIRECTORY ${_fuzz_bin})
  math(EXPR _limit "${SHADEVAL_FUZZ_SECONDS} + 300")
  set_tests_properties(fuzz-${_t} PROPERTIES LABELS fuzz TIMEOUT ${_limit}
                       ENVIRONMENT "${_fuzz_env}")
endforeach()
