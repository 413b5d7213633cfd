// One writer per output folder (validate's, bench's and stress's --out): an advisory lock
// (flock) on OUT/.shadeval-lock, held while the object lives and released with the process
// however it ends. A second run into the same folder would mix its results with the first
// one's files; it stops instead with "another shadeval validate is writing OUT (pid N)".
#pragma once

#include <filesystem>
#include <string>

namespace shadeval {

class OutLock {
  public:
    OutLock() = default;
    OutLock(const OutLock&) = delete;
    OutLock& operator=(const OutLock&) = delete;
    ~OutLock();
    // Takes the lock of `out` (an existing folder) for `command` ("validate", "bench",
    // "stress"). "" or why not: another run holds it, or the folder cannot be written
    // ("cannot write OUT: Permission denied").
    std::string take(const std::filesystem::path& out, const std::string& command);

  private:
    int fd_ = -1;
};

}  // namespace shadeval
