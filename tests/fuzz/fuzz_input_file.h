// The fuzz input as a file, for the readers that take a path (read_obj, read_rgb): one file
// per process, rewritten each run, so the targets exercise exactly what the CLI calls.
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>

#include <unistd.h>

namespace shadeval::fuzz {

// A file named *`ext` (the readers choose the format from it) in /dev/shm when there is one
// (no disk writes at thousands of runs a second), removed when the process exits normally.
class InputFile {
  public:
    explicit InputFile(const std::string& ext) {
        namespace fs = std::filesystem;
        std::error_code ec;
        const fs::path dir =
            fs::is_directory("/dev/shm", ec) ? fs::path("/dev/shm") : fs::temp_directory_path();
        path_ = dir / ("shadeval-fuzz-" + std::to_string(::getpid()) + ext);
    }
    ~InputFile() {
        std::error_code ec;
        std::filesystem::remove(path_, ec);
    }
    InputFile(const InputFile&) = delete;
    InputFile& operator=(const InputFile&) = delete;

    // Replaces the file's bytes; aborts if it cannot (a harness failure, not a finding).
    const std::filesystem::path& write(const uint8_t* data, size_t size) {
        std::FILE* f = std::fopen(path_.c_str(), "wb");
        if (!f || (size > 0 && std::fwrite(data, 1, size, f) != size) || std::fclose(f) != 0) {
            std::perror(path_.c_str());
            std::abort();
        }
        return path_;
    }

    const std::filesystem::path& path() const { return path_; }

  private:
    std::filesystem::path path_;
};

}  // namespace shadeval::fuzz
