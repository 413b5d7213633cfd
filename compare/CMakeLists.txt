# Image metrics, masks, reports. Sources globbed: one file per theme (pointwise, ssim, flip,
# masks, report_json, report_html, ...).
file(GLOB SHADEVAL_COMPARE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(shadeval_compare STATIC ${SHADEVAL_COMPARE_SOURCES})
target_include_directories(shadeval_compare PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(shadeval_compare PUBLIC shadeval_reference OpenImageIO::OpenImageIO
                      PRIVATE TBB::tbb shadeval_warnings)
