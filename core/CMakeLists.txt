# core: images (RgbImage, AuxImage) and their files, atomic writes, the process runner,
# cleanup of children and temporary folders, content hashes, exit codes, html escaping.
# Depends on nothing of ours.
#
# Two libraries: shadeval_core, and shadeval_image_io (the image files, through OpenImageIO)
# on top of it. The scene and the reference renderer need only the first, so that a program
# built on them alone (perf/scale_reference) does not load OpenImageIO: with Debian's build
# that is 261 shared libraries, 0.3 s and 120 MB before main() (docs/limits.md).
add_library(shadeval_core STATIC atomic_files.cpp cleanup.cpp temp_names.cpp process.cpp
            hash.cpp input_file.cpp)
target_include_directories(shadeval_core PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(shadeval_core PUBLIC fmt::fmt PRIVATE TBB::tbb shadeval_warnings)

add_library(shadeval_image_io STATIC image_io.cpp image_read.cpp)
target_link_libraries(shadeval_image_io PUBLIC shadeval_core OpenImageIO::OpenImageIO fmt::fmt
                      PRIVATE shadeval_warnings)
