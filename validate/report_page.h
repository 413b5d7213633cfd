// The report page's style sheet and script (validate/report_page.css, report_page.js), real
// files embedded at build time (validate/CMakeLists.txt, exporters/embed_text.cmake) and
// inlined into index.html, so the page stays one self-contained file.
#pragma once

namespace shadeval {

extern const char* const kReportPageCss;
extern const char* const kReportPageJs;

}  // namespace shadeval
