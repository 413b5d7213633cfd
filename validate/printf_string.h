// printf into a std::string: the bench's progress lines and summary keep the command's
// printf formats (and its padding by bytes) now that the library returns text instead of
// printing it.
#pragma once

#include <cstdarg>
#include <cstdio>
#include <string>

namespace shadeval {

__attribute__((format(printf, 2, 3))) inline void append_printf(std::string& out,
                                                                const char* format, ...) {
    va_list args;
    va_start(args, format);
    va_list again;
    va_copy(again, args);
    const int n = std::vsnprintf(nullptr, 0, format, args);
    va_end(args);
    if (n > 0) {
        const size_t at = out.size();
        out.resize(at + size_t(n) + 1);
        std::vsnprintf(out.data() + at, size_t(n) + 1, format, again);
        out.resize(at + size_t(n));
    }
    va_end(again);
}

__attribute__((format(printf, 1, 2))) inline std::string printf_string(const char* format, ...) {
    va_list args;
    va_start(args, format);
    va_list again;
    va_copy(again, args);
    const int n = std::vsnprintf(nullptr, 0, format, args);
    va_end(args);
    std::string out;
    if (n > 0) {
        out.resize(size_t(n) + 1);
        std::vsnprintf(out.data(), size_t(n) + 1, format, again);
        out.resize(size_t(n));
    }
    va_end(again);
    return out;
}

}  // namespace shadeval
