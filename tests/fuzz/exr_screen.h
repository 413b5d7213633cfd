// A known OpenEXR 3.1 (Debian 12) problem the image target steps around instead of
// reporting it on every run: Imf::Header::readFrom allocates each attribute at the size the
// header declares (up to 2 GiB) before reading it, so a 300-byte file can make it allocate
// gigabytes. Under AddressSanitizer that costs seconds per input (shadow memory for the whole
// block), which libFuzzer reports as a hang and which no sanitizer suppression can silence.
// The bytes cannot hold such an attribute, so the file is truncated in any case; the CLI
// gets OpenImageIO's error for it. Finding: findings/image-openexr-attribute-size.exr.
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstring>

namespace shadeval::fuzz {

// True when `data` is an OpenEXR file (magic 76 2f 31 01) one of whose header attributes
// declares more bytes than the file has left. Walks every header of a multi-part file.
inline bool exr_declares_oversized_attribute(const uint8_t* data, size_t size) {
    if (size < 8 || std::memcmp(data, "\x76\x2f\x31\x01", 4) != 0) return false;
    const bool multipart = (data[5] & 0x10) != 0;  // version flags, bit 12
    size_t at = 8;
    auto skip_string = [&]() {  // at -> one past the NUL; false when there is none
        const void* nul = std::memchr(data + at, 0, size - at);
        if (!nul) return false;
        at = size_t(static_cast<const uint8_t*>(nul) - data) + 1;
        return true;
    };
    while (at < size) {
        if (data[at] == 0) {  // end of one header
            ++at;
            if (!multipart || at >= size || data[at] == 0) return false;
            continue;
        }
        if (!skip_string() || !skip_string() || size - at < 4) return false;
        const uint32_t n = uint32_t(data[at]) | uint32_t(data[at + 1]) << 8 |
                           uint32_t(data[at + 2]) << 16 | uint32_t(data[at + 3]) << 24;
        at += 4;
        if (n > size - at) return true;  // also catches negative sizes (as int32)
        at += n;
    }
    return false;
}

}  // namespace shadeval::fuzz
