# validate: running and judging. The scoped model differences, the gate, the report, the
# bench (run, points, report, in-process timings) and plots (sources globbed).
file(GLOB SHADEVAL_VALIDATE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(shadeval_validate STATIC ${SHADEVAL_VALIDATE_SOURCES})
target_include_directories(shadeval_validate PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(shadeval_validate
  PUBLIC shadeval_reference shadeval_stress shadeval_exporters shadeval_compare
  PRIVATE TBB::tbb fmt::fmt shadeval_warnings)

# The report page's CSS and JS are real files (driven in headless Chromium by
# tests/report_page_test.py), embedded at build time as kReportPageCss / kReportPageJs
# (validate/report_page.h) and inlined into index.html.
foreach(_page css js)
  string(TOUPPER ${_page} _upper)
  set(_src ${CMAKE_CURRENT_SOURCE_DIR}/report_page.${_page})
  set(_cpp ${CMAKE_CURRENT_BINARY_DIR}/report_page_${_page}.cpp)
  string(SUBSTRING ${_upper} 0 1 _first)
  string(SUBSTRING ${_page} 1 -1 _rest)
  add_custom_command(
    OUTPUT ${_cpp}
    COMMAND ${CMAKE_COMMAND} -DINPUT=${_src} -DOUTPUT=${_cpp} -DNAMESPACE=shadeval
            -DSYMBOL=kReportPage${_first}${_rest} -DHEADER=validate/report_page.h
            -P ${PROJECT_SOURCE_DIR}/exporters/embed_text.cmake
    DEPENDS ${_src} ${PROJECT_SOURCE_DIR}/exporters/embed_text.cmake
    COMMENT "Embedding validate/report_page.${_page}"
    VERBATIM)
  target_sources(shadeval_validate PRIVATE ${_cpp})
endforeach()
