// The render time a renderer reports in its log, read the same way for POV-Ray and Blender.
#pragma once

#include <filesystem>
#include <regex>

namespace shadeval {

// The seconds captured by `line`'s first group on the last line of the log's end
// (core/process.h log_end: never the whole of a huge log) that matches it; 0 when none does
// or the log is missing.
double seconds_from_log(const std::filesystem::path& log, const std::regex& line);

}  // namespace shadeval
