# reference: the exact renderer only (render(), the skip plan, camera rays, the per-sample
# probe); its internals are in detail/. The stress engine is a library of its own (stress/).
add_library(shadeval_reference STATIC
  render.cpp plan.cpp probe.cpp
  detail/bvh.cpp detail/triangle_grid.cpp)
target_include_directories(shadeval_reference PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(shadeval_reference PUBLIC shadeval_scene PRIVATE TBB::tbb shadeval_warnings)
# The renderer's loops over ray lanes (detail/lanes.h, detail/bvh.cpp) vectorise only if
# std::sqrt may be one instruction (no errno to set for a negative argument; nothing here
# reads errno) and if the compiler may evaluate both arms of a select (no trap to raise:
# nothing here enables floating-point traps). Neither changes a value: IEEE results are the
# same.
target_compile_options(shadeval_reference PRIVATE -fno-math-errno -fno-trapping-math)

add_subdirectory(stress)
