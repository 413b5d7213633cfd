// A known OpenEXR 3.1 (Debian 12) problem the image target steps around instead of
// reporting it on every run: Imf::Header::readFrom allocates each attribute at the size the
// header declares (up to 2 GiB) before reading it, so a 300-byte file can make it allocate
// gigabytes. Under AddressSanitizer that costs seconds per input (shadow memory for the whole
// block), which libFuzzer reports as a hang and which no sanitizer suppression can silence.
// The bytes cannot hold such an attribute, so the file is truncated in any case; the CLI
// gets OpenImageIO's error for it. Finding: findings/image-openexr-attribute-size.exr.
#pragma once

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <cstring>

namespace shadeval::fuzz {

// How many bytes Imf::Header::readFrom (OpenEXR 3.1) consumes for an attribute value of
// `type` whose header says `declared`, with `left` bytes left in the file: it reads the
// declared size only for strings, vectors and unknown types; typed values are read at their
// own size, and a channel list up to its empty name, whatever the size says (so a walk by
// the declared sizes alone goes out of step with OpenEXR's on a mutated header). Returns
// kExrOversized when OpenEXR would allocate more than the file holds (a string, an opaque
// value or a preview image), kExrStop when it would fail on the bytes first.
inline constexpr size_t kExrOversized = ~size_t(0), kExrStop = ~size_t(0) - 1;
inline size_t exr_value_bytes(const char* type, const uint8_t* v, uint32_t declared, size_t left) {
    struct Fixed {
        const char* type;
        size_t bytes;
    };
    static constexpr Fixed kFixed[] = {{"box2i", 16},
                                       {"box2f", 16},
                                       {"chromaticities", 32},
                                       {"compression", 1},
                                       {"deepImageState", 1},
                                       {"envmap", 1},
                                       {"float", 4},
                                       {"double", 8},
                                       {"int", 4},
                                       {"keycode", 28},
                                       {"lineOrder", 1},
                                       {"m33f", 36},
                                       {"m33d", 72},
                                       {"m44f", 64},
                                       {"m44d", 128},
                                       {"rational", 8},
                                       {"tiledesc", 9},
                                       {"timecode", 8},
                                       {"v2i", 8},
                                       {"v2f", 8},
                                       {"v2d", 16},
                                       {"v3i", 12},
                                       {"v3f", 12},
                                       {"v3d", 24}};
    for (const Fixed& f : kFixed)
        if (std::strcmp(type, f.type) == 0) return f.bytes <= left ? f.bytes : kExrStop;
    if (std::strcmp(type, "chlist") == 0) {  // {name NUL, 16 bytes}..., then an empty name
        size_t at = 0;
        while (true) {
            const void* nul = std::memchr(v + at, 0, std::min<size_t>(left - at, 256));
            if (!nul) return kExrStop;
            const size_t name = size_t(static_cast<const uint8_t*>(nul) - (v + at));
            at += name + 1;
            if (name == 0) return at;
            if (left - at < 16) return kExrStop;
            at += 16;
        }
    }
    if (std::strcmp(type, "preview") == 0) {  // width, height, then width x height RGBA8
        if (left < 8) return kExrStop;
        auto u32 = [&](size_t i) {
            return uint64_t(v[i]) | uint64_t(v[i + 1]) << 8 | uint64_t(v[i + 2]) << 16 |
                   uint64_t(v[i + 3]) << 24;
        };
        const uint64_t pixels = u32(0) * u32(4);
        return pixels * 4 > left - 8 ? kExrOversized : size_t(8 + pixels * 4);
    }
    return declared > left ? kExrOversized : declared;  // also negative sizes (as int32)
}

// Calls f(name, type, value, value_size) for each header attribute of an OpenEXR file
// (magic 76 2f 31 01), every header of a multi-part file, stepping as OpenEXR reads, while
// f returns false; returns true when f did, or when OpenEXR would allocate more for a value
// than the file has left (then f is not called for it).
template <typename F>
bool exr_find_attribute(const uint8_t* data, size_t size, F f) {
    if (size < 8 || std::memcmp(data, "\x76\x2f\x31\x01", 4) != 0) return false;
    const bool multipart = (data[5] & 0x10) != 0;  // version flags, bit 12
    size_t at = 8;
    auto skip_name = [&]() {  // at -> one past the NUL; false when OpenEXR finds none
        const void* nul = std::memchr(data + at, 0, std::min<size_t>(size - at, 256));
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
        const char* name = reinterpret_cast<const char*>(data + at);
        if (!skip_name()) return false;
        const char* type = reinterpret_cast<const char*>(data + at);
        if (!skip_name() || size - at < 4) return false;
        const uint32_t n = uint32_t(data[at]) | uint32_t(data[at + 1]) << 8 |
                           uint32_t(data[at + 2]) << 16 | uint32_t(data[at + 3]) << 24;
        at += 4;
        if (n > 0x7fffffffu) return false;  // OpenEXR: "Invalid size field"
        const size_t step = exr_value_bytes(type, data + at, n, size - at);
        if (step == kExrOversized) return true;
        if (step == kExrStop) return false;
        if (f(name, type, data + at, n)) return true;
        at += step;
    }
    return false;
}

// True when `data` is an OpenEXR file one of whose header attributes declares more bytes
// than the file has left.
inline bool exr_declares_oversized_attribute(const uint8_t* data, size_t size) {
    return exr_find_attribute(
        data, size, [](const char*, const char*, const uint8_t*, uint32_t) { return false; });
}

// True when an OpenEXR header's dataWindow covers more than `max_pixels`. OpenEXR 3.1 sizes
// its line buffers and offset table from the data window while opening the file, before
// OpenImageIO reports the size (an 481-byte file declaring a window of 2^30 pixels took
// over 10 s under AddressSanitizer, findings/image-openexr-data-window.exr), so the
// target's size limit must be applied to the bytes, not to the opened image.
inline bool exr_declares_large_data_window(const uint8_t* data, size_t size, int64_t max_pixels) {
    return exr_find_attribute(
        data, size, [&](const char* name, const char* type, const uint8_t* v, uint32_t) {
            if (std::strcmp(name, "dataWindow") != 0 || std::strcmp(type, "box2i") != 0)
                return false;
            int32_t box[4];  // xmin, ymin, xmax, ymax, little-endian
            for (int i = 0; i < 4; ++i)
                box[i] = int32_t(uint32_t(v[4 * i]) | uint32_t(v[4 * i + 1]) << 8 |
                                 uint32_t(v[4 * i + 2]) << 16 | uint32_t(v[4 * i + 3]) << 24);
            const int64_t w = int64_t(box[2]) - box[0] + 1, h = int64_t(box[3]) - box[1] + 1;
            // Each side can reach 2^32, so w * h could overflow int64_t: divide instead.
            return w > 0 && h > 0 && w > max_pixels / h;
        });
}

}  // namespace shadeval::fuzz
