#include "exporters/common/log_timing.h"

#include <cstdlib>
#include <sstream>
#include <string>

#include "core/process.h"

namespace shadeval {

double seconds_from_log(const std::filesystem::path& log, const std::regex& line) {
    std::istringstream in(log_end(log));
    std::string text;
    std::smatch m;
    double seconds = 0.0;
    while (std::getline(in, text))
        if (std::regex_search(text, m, line) && m.size() > 1)
            seconds = std::strtod(m[1].str().c_str(), nullptr);
    return seconds;
}

}  // namespace shadeval
