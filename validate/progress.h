// Progress of a long run (validate, bench), as lines for the user: the library reports, the
// CLI prints (on stderr). One line has no trailing newline; a run that works on several
// threads calls it under a lock, never twice at once.
#pragma once

#include <functional>
#include <string>

namespace shadeval {

using ProgressFn = std::function<void(const std::string& line)>;

}  // namespace shadeval
