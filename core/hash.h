// A content hash (FNV-1a, 64 bits) for cache keys: the render cache's entries are named by it
// and verified with it. Not cryptographic: it tells changed files from unchanged ones.
#pragma once

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <string>

namespace shadeval {

struct Hash {
    uint64_t h = 1469598103934665603ull;  // FNV-1a 64 offset basis

    void add(const void* data, size_t n);
    // The string and a terminating NUL, so that ("ab", "c") and ("a", "bc") differ.
    void add(const std::string& s);
    // The file's bytes; false (nothing added) when it cannot be opened.
    bool add_file(const std::filesystem::path& path);
    // 16 lower-case hex digits.
    std::string hex() const;
};

}  // namespace shadeval
