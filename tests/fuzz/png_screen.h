// A known libpng 1.6 (Debian 12) behaviour the image target steps around, as exr_screen.h
// does for OpenEXR: libpng allocates an ancillary chunk (tEXt, zTXt, iCCP, ...) at the
// length its header declares, up to 2^31 - 1 bytes, before reading it (Debian's build sets
// no user chunk size limit), so a 328-byte file can make it allocate 1.8 GB: over
// -rss_limit_mb, a libFuzzer "out-of-memory" that no sanitizer suppression can silence. The
// file cannot hold such a chunk, so it is truncated in any case and the CLI gets
// OpenImageIO's error for it. Finding: findings/image-libpng-chunk-size.png.
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstring>

namespace shadeval::fuzz {

// True when `data` is a PNG file (8-byte signature) one of whose chunks declares more than
// 1 MiB and more bytes than the file has left. Small overlong chunks are let through, so a
// PNG truncated inside its pixel data (an ordinary input) is still fuzzed.
inline bool png_declares_oversized_chunk(const uint8_t* data, size_t size) {
    if (size < 8 || std::memcmp(data, "\x89PNG\r\n\x1a\n", 8) != 0) return false;
    constexpr uint32_t kSmall = uint32_t(1) << 20;
    size_t at = 8;
    while (size - at >= 8) {  // length (big-endian), type
        const uint32_t n = uint32_t(data[at]) << 24 | uint32_t(data[at + 1]) << 16 |
                           uint32_t(data[at + 2]) << 8 | uint32_t(data[at + 3]);
        at += 8;
        if (n > size - at) return n > kSmall;
        if (size - at - n < 4) return false;  // no room for the CRC: the end of the file
        at += n + 4;
    }
    return false;
}

}  // namespace shadeval::fuzz
