# compare: image metrics, masks from aux images, region statistics. It knows images, not
# scenes or renderers. Sources globbed: one file per theme.
file(GLOB SHADEVAL_COMPARE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(shadeval_compare STATIC ${SHADEVAL_COMPARE_SOURCES})
target_include_directories(shadeval_compare PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(shadeval_compare PUBLIC shadeval_image_io PRIVATE TBB::tbb shadeval_warnings)
