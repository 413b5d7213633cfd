cmake_minimum_required(VERSION 3.22)
project(shadeval VERSION 0.1.0 LANGUAGES CXX)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

option(SHADEVAL_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(SHADEVAL_WERROR "Treat warnings as errors" ON)
option(SHADEVAL_BUILD_TESTS "Build the GoogleTest suite" ON)
option(SHADEVAL_BUILD_BENCH "Build the Google Benchmark targets" ON)
option(SHADEVAL_UNITY_TESTS "Compile each test binary's sources as one unit" ON)
option(SHADEVAL_FUZZ "Build the libFuzzer targets (tests/fuzz; clang only)" OFF)

# Warnings apply to our own targets only (third-party headers come in as SYSTEM).
add_library(shadeval_warnings INTERFACE)
# -ffp-contract=off: no FMA contraction, so results do not depend on the compiler's choice.
target_compile_options(shadeval_warnings INTERFACE -ffp-contract=off -Wall -Wextra -Wpedantic -Wshadow
                       -Wconversion -Wno-sign-conversion)
if(SHADEVAL_WERROR)
  target_compile_options(shadeval_warnings INTERFACE -Werror)
endif()
if(SHADEVAL_SANITIZE)
  # -O1 -g1 (after the build type's flags, so they win): ASan's recommended level, and line
  # tables are all a stack trace needs. Against RelWithDebInfo's -O2 -g this halves the
  # compile time (scene/loader.cpp: 84 -> 44 s of CPU), which is most of CI's sanitizer pass.
  add_compile_options(-O1 -g1 -fsanitize=address,undefined -fno-omit-frame-pointer
                      -fno-sanitize-recover=undefined)
  # GCC 12 reports false -Wmaybe-uninitialized inside libstdc++ (std::regex, std::function)
  # when the sanitizers instrument the code; it stays an error in the normal build.
  target_compile_options(shadeval_warnings INTERFACE -Wno-maybe-uninitialized)
  add_link_options(-fsanitize=address,undefined)
endif()
if(SHADEVAL_FUZZ)
  if(SHADEVAL_SANITIZE)
    message(FATAL_ERROR "SHADEVAL_FUZZ already builds with the sanitizers; turn SHADEVAL_SANITIZE off")
  endif()
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "SHADEVAL_FUZZ needs clang (libFuzzer); configure with CXX=clang++")
  endif()
  # Coverage instrumentation for every project library; only the fuzz targets link libFuzzer.
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()

# std::fma is a libm call on baseline x86-64 and one instruction with FMA (the watertight
# triangle test calls it six times), and the renderer's loops over ray lanes (reference/detail/lanes.h)
# run 4 doubles per instruction with AVX2 instead of 2 with baseline SSE2. The results are
# the same either way (IEEE operations round the same in every lane and width, fma rounds
# once by definition, and -ffp-contract=off keeps the compiler from fusing anything else),
# so use the instructions when the build machine runs them (a binary built here runs here).
option(SHADEVAL_HOST_SIMD "Use the build machine's AVX2 and FMA instructions when it has them" ON)
if(SHADEVAL_HOST_SIMD AND CMAKE_SYSTEM_PROCESSOR MATCHES "x86_64|AMD64")
  include(CheckCXXSourceRuns)
  set(CMAKE_REQUIRED_FLAGS "-mavx2 -mfma")
  check_cxx_source_runs([=[
    int main() { return __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma") ? 0 : 1; }
  ]=] SHADEVAL_HOST_HAS_AVX2_FMA)
  unset(CMAKE_REQUIRED_FLAGS)
  if(SHADEVAL_HOST_HAS_AVX2_FMA)
    add_compile_options(-mavx2 -mfma)
  endif()
endif()

find_package(OpenImageIO CONFIG REQUIRED)
# Debian's OpenImageIO config names /usr/include/opencv4 even when OpenCV is not installed;
# keep only the include folders that exist, so the build does not need OpenCV.
foreach(_target OpenImageIO::OpenImageIO OpenImageIO::OpenImageIO_Util)
  get_target_property(_dirs ${_target} INTERFACE_INCLUDE_DIRECTORIES)
  if(_dirs)
    set(_kept "")
    foreach(_d IN LISTS _dirs)
      if(EXISTS "${_d}")
        list(APPEND _kept "${_d}")
      endif()
    endforeach()
    set_target_properties(${_target} PROPERTIES INTERFACE_INCLUDE_DIRECTORIES "${_kept}")
  endif()
endforeach()
find_package(glm CONFIG REQUIRED)
find_package(nlohmann_json CONFIG REQUIRED)
find_package(CLI11 CONFIG REQUIRED)
find_package(TBB CONFIG REQUIRED)
find_package(tinyobjloader CONFIG REQUIRED)
find_package(fmt CONFIG REQUIRED)
# assimp (Debian libassimp-dev): the model importer of `shadeval import` (scene/import_assimp.cpp).
# Optional: without it everything builds and `import` says it is not built in (./dev installs it).
find_package(assimp CONFIG QUIET)
if(NOT assimp_FOUND)
  message(WARNING "assimp not found (Debian package libassimp-dev): `shadeval import` is not "
                  "built in, and its tests are left out")
endif()

# The pipeline, one library per folder; dependencies point down this list only
# (tests/layering_test.py checks the includes).
add_subdirectory(core)
add_subdirectory(scene)
add_subdirectory(reference)
add_subdirectory(exporters)
add_subdirectory(compare)
add_subdirectory(validate)
add_subdirectory(cli)

if(SHADEVAL_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(SHADEVAL_FUZZ)
  enable_testing()
  add_subdirectory(tests/fuzz)
endif()
if(SHADEVAL_BUILD_BENCH)
  find_package(benchmark CONFIG REQUIRED)
  add_subdirectory(perf)
endif()
