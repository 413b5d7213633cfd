# The stress engine: generated scenes with a known answer, run through the reference.
file(GLOB SHADEVAL_STRESS_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(shadeval_stress STATIC ${SHADEVAL_STRESS_SOURCES})
target_include_directories(shadeval_stress PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(shadeval_stress PUBLIC shadeval_reference PRIVATE TBB::tbb shadeval_warnings)
