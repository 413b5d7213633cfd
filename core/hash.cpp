#include "core/hash.h"

#include <fstream>
#include <vector>

#include <fmt/format.h>

namespace shadeval {

void Hash::add(const void* data, size_t n) {
    const auto* p = static_cast<const unsigned char*>(data);
    for (size_t i = 0; i < n; ++i) h = (h ^ p[i]) * 1099511628211ull;
}

void Hash::add(const std::string& s) {
    add(s.data(), s.size());
    add("\0", 1);
}

bool Hash::add_file(const std::filesystem::path& path) {
    std::ifstream in(path, std::ios::binary);
    if (!in) return false;
    std::vector<char> buf(1 << 16);
    while (in) {
        in.read(buf.data(), std::streamsize(buf.size()));
        add(buf.data(), size_t(in.gcount()));
    }
    return true;
}

std::string Hash::hex() const {
    return fmt::format("{:016x}", h);
}

}  // namespace shadeval
