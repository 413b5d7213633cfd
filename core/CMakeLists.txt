# core: images (RgbImage, AuxImage) and their files, atomic writes, the process runner,
# cleanup of children and temporary folders, content hashes, exit codes, html escaping.
# Depends on nothing of ours.
add_library(shadeval_core STATIC image_io.cpp image_read.cpp cleanup.cpp temp_names.cpp
            process.cpp hash.cpp input_file.cpp)
target_include_directories(shadeval_core PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(shadeval_core PUBLIC OpenImageIO::OpenImageIO fmt::fmt
                      PRIVATE TBB::tbb shadeval_warnings)
