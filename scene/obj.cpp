#include "scene/obj.h"

#include <charconv>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <string_view>
#include <system_error>

#include <fmt/format.h>
#include <tiny_obj_loader.h>

#include "scene/scene.h"

namespace shadeval {

namespace {

// Length of the valid UTF-8 sequence at s[i] (1..4), or 0 when it is not one (overlong
// forms, surrogates and code points above U+10FFFF included).
size_t utf8_length(std::string_view s, size_t i) {
    const auto b = [&](size_t k) { return i + k < s.size() ? uint8_t(s[i + k]) : uint8_t(0); };
    const auto cont = [&](size_t k) { return (b(k) & 0xC0) == 0x80; };
    const uint8_t c = b(0);
    if (c < 0x80) return 1;
    if (c >= 0xC2 && c <= 0xDF) return cont(1) ? 2 : 0;
    if (c >= 0xE0 && c <= 0xEF) {
        if (!cont(1) || !cont(2)) return 0;
        if (c == 0xE0 && b(1) < 0xA0) return 0;   // overlong
        if (c == 0xED && b(1) >= 0xA0) return 0;  // UTF-16 surrogates
        return 3;
    }
    if (c >= 0xF0 && c <= 0xF4) {
        if (!cont(1) || !cont(2) || !cont(3)) return 0;
        if (c == 0xF0 && b(1) < 0x90) return 0;   // overlong
        if (c == 0xF4 && b(1) >= 0x90) return 0;  // above U+10FFFF
        return 4;
    }
    return 0;
}

// The whitespace-separated tokens of a statement's arguments (spaces and tabs, as
// tinyobjloader splits them).
std::vector<std::string_view> tokens(std::string_view s) {
    std::vector<std::string_view> out;
    size_t i = 0;
    while (i < s.size()) {
        while (i < s.size() && (s[i] == ' ' || s[i] == '\t')) ++i;
        size_t j = i;
        while (j < s.size() && s[j] != ' ' && s[j] != '\t') ++j;
        if (j > i) out.push_back(s.substr(i, j - i));
        i = j;
    }
    return out;
}

// An error message for a token that is not a finite number, or empty when it is one.
// Underflow (1e-400) reads as 0 or a denormal, as any parser gives it; overflow is an error.
std::string check_number(std::string_view t) {
    std::string_view u = t;
    if (!u.empty() && u[0] == '+') u.remove_prefix(1);
    double v = 0.0;
    const auto [end, ec] = std::from_chars(u.data(), u.data() + u.size(), v);
    if (u.empty() || end != u.data() + u.size() ||
        (ec != std::errc() && ec != std::errc::result_out_of_range))
        return fmt::format("\"{}\" is not a number; expected a finite decimal number", t);
    if (ec == std::errc::result_out_of_range) {
        const std::string copy(u);
        if (std::isinf(std::strtod(copy.c_str(), nullptr)))
            return fmt::format("{} is too large for a double; expected a finite number", t);
        return {};
    }
    if (!std::isfinite(v)) return fmt::format("{} is not finite; expected a finite number", t);
    return {};
}

// A face corner: i, i/j, i//k or i/j/k, each a non-zero integer (negative counts back).
bool is_corner(std::string_view t) {
    int parts = 0;
    size_t i = 0;
    for (;;) {
        const size_t start = i;
        if (i < t.size() && (t[i] == '-' || t[i] == '+')) ++i;
        size_t digits = 0, nonzero = 0;
        for (; i < t.size() && t[i] >= '0' && t[i] <= '9'; ++i) {
            ++digits;
            if (t[i] != '0') ++nonzero;
        }
        const bool empty = i == start;
        // Only the texture index (the second part) may be empty, as in i//k.
        if (empty ? parts != 1 : (digits == 0 || nonzero == 0)) return false;
        ++parts;
        if (i == t.size()) return !(empty && parts == 2);
        if (t[i] != '/' || parts == 3) return false;
        ++i;
    }
}

// What tinyobjloader would read past or misread, found line by line (its line ends: LF, CR
// LF or a lone CR): text that is not UTF-8, numbers in v and vn that are not finite, faces
// with fewer than 3 corners or malformed corners. Empty when the file is acceptable.
std::string check_text(const std::filesystem::path& path) {
    std::ifstream in(path, std::ios::binary);
    if (!in) return "cannot open the file";
    std::string line;
    size_t number = 0;
    bool more = true;
    while (more) {
        line.clear();
        more = false;
        for (int c; (c = in.get()) != EOF;) {
            if (c == '\n') {
                more = true;
                break;
            }
            if (c == '\r') {
                if (in.peek() == '\n') in.get();
                more = true;
                break;
            }
            line += char(c);
        }
        ++number;
        if (!more && line.empty()) break;
        if (number == 1 && line.size() >= 2 &&
            ((uint8_t(line[0]) == 0xFF && uint8_t(line[1]) == 0xFE) ||
             (uint8_t(line[0]) == 0xFE && uint8_t(line[1]) == 0xFF)))
            return "the file is UTF-16 (it starts with a UTF-16 byte-order mark); expected "
                   "ASCII or UTF-8 text";
        if (number == 1 && line.size() >= 3 && uint8_t(line[0]) == 0xEF &&
            uint8_t(line[1]) == 0xBB && uint8_t(line[2]) == 0xBF)
            return "line 1: the file starts with a UTF-8 byte-order mark, which would hide its "
                   "first statement; expected plain ASCII or UTF-8 text without one";
        for (size_t i = 0; i < line.size();) {
            if (line[i] == '\0')
                return fmt::format(
                    "line {}: a NUL byte; expected ASCII or UTF-8 text (is the "
                    "file UTF-16?)",
                    number);
            const size_t n = utf8_length(line, i);
            if (n == 0)
                return fmt::format(
                    "line {}: byte 0x{:02X} is not UTF-8 text; expected ASCII or "
                    "UTF-8 text",
                    number, uint8_t(line[i]));
            i += n;
        }
        std::string_view s(line);
        while (!s.empty() && (s[0] == ' ' || s[0] == '\t')) s.remove_prefix(1);
        const auto statement = [&](std::string_view kw) {
            return s.size() > kw.size() && s.substr(0, kw.size()) == kw &&
                   (s[kw.size()] == ' ' || s[kw.size()] == '\t');
        };
        if (statement("v") || statement("vn")) {
            const bool vn = statement("vn");
            auto args = tokens(s.substr(vn ? 3 : 2));
            for (size_t i = 0; i < args.size(); ++i)
                if (args[i][0] == '#') {
                    args.resize(i);
                    break;
                }
            if (vn ? args.size() != 3 : (args.size() < 3 || args.size() > 7))
                return fmt::format("line {}: {} with {} numbers; expected {}", number,
                                   vn ? "vn" : "v", args.size(),
                                   vn ? "vn x y z" : "v x y z (optionally w, or r g b)");
            for (const auto& a : args)
                if (auto err = check_number(a); !err.empty())
                    return fmt::format("line {}: {}", number, err);
        } else if (statement("f")) {
            const auto corners = tokens(s.substr(2));
            if (corners.size() < 3)
                return fmt::format("line {}: a face with {} corner{}; expected at least 3", number,
                                   corners.size(), corners.size() == 1 ? "" : "s");
            for (const auto& c : corners)
                if (!is_corner(c))
                    return fmt::format(
                        "line {}: face corner \"{}\" is not i, i/j, i//k or "
                        "i/j/k with non-zero integer indices",
                        number, c);
        }
    }
    return {};
}

}  // namespace

ObjResult read_obj(const std::filesystem::path& path) {
    std::error_code ec;
    if (!std::filesystem::is_regular_file(path, ec)) return {std::nullopt, "file not found"};
    const auto size = std::filesystem::file_size(path, ec);
    if (ec) return {std::nullopt, "cannot read the file: " + ec.message()};
    if (size > uint64_t(kMaxObjFileBytes))
        return {std::nullopt, fmt::format("file is {} bytes, over the limit of {} for OBJ files",
                                          size, kMaxObjFileBytes)};

    if (auto err = check_text(path); !err.empty()) return {std::nullopt, err};

    tinyobj::ObjReaderConfig config;
    config.triangulate = false;  // the spec fixes the fan (c0, ci, ci+1); do it ourselves
    config.vertex_color = false;
    config.mtl_search_path = "/nonexistent-shadeval";  // materials are ignored; never read them
    tinyobj::ObjReader reader;
    if (!reader.ParseFromFile(path.string(), config)) {
        std::string err = reader.Error();
        while (!err.empty() && (err.back() == '\n' || err.back() == '\r')) err.pop_back();
        return {std::nullopt, err.empty() ? "not a readable OBJ file" : err};
    }

    const auto& attrib = reader.GetAttrib();
    ObjMesh mesh;
    mesh.positions.reserve(attrib.vertices.size() / 3);
    for (size_t i = 0; i + 2 < attrib.vertices.size(); i += 3)
        mesh.positions.emplace_back(attrib.vertices[i], attrib.vertices[i + 1],
                                    attrib.vertices[i + 2]);
    for (size_t i = 0; i + 2 < attrib.normals.size(); i += 3)
        mesh.normals.emplace_back(attrib.normals[i], attrib.normals[i + 1], attrib.normals[i + 2]);

    const auto npos = int64_t(mesh.positions.size());
    const auto nnrm = int64_t(mesh.normals.size());
    for (const auto& shape : reader.GetShapes()) {
        // tinyobjloader counts a face's corners in an unsigned char: a face of 256 or more
        // wraps, and every later face would be read from the wrong indices. Reject it.
        size_t corners_total = 0;
        for (const unsigned char n : shape.mesh.num_face_vertices) corners_total += n;
        if (corners_total != shape.mesh.indices.size())
            return {std::nullopt,
                    "a face has more than 255 corners; expected polygons of at most 255 corners"};
        size_t offset = 0;
        for (size_t f = 0; f < shape.mesh.num_face_vertices.size(); ++f) {
            const size_t corners = shape.mesh.num_face_vertices[f];
            const auto* idx = &shape.mesh.indices[offset];
            offset += corners;
            for (size_t c = 0; c < corners; ++c) {
                if (idx[c].vertex_index < 0 || idx[c].vertex_index >= npos)
                    return {std::nullopt,
                            fmt::format("face {}: vertex index out of range (the file has {} "
                                        "vertices)",
                                        f + 1, npos)};
                // tinyobj resolves a relative index past the start to a negative value
                // other than its "none" (-1), e.g. "f 1//-5" with one vn gives -4.
                if (idx[c].normal_index < -1 || idx[c].normal_index >= nnrm)
                    return {std::nullopt,
                            fmt::format("face {}: normal index out of range (the file has {} "
                                        "normals)",
                                        f + 1, nnrm)};
            }
            for (size_t i = 1; i + 1 < corners; ++i) {
                const tinyobj::index_t* c[3] = {&idx[0], &idx[i], &idx[i + 1]};
                mesh.triangles.push_back({uint32_t(c[0]->vertex_index),
                                          uint32_t(c[1]->vertex_index),
                                          uint32_t(c[2]->vertex_index)});
                mesh.normal_index.push_back(
                    {c[0]->normal_index, c[1]->normal_index, c[2]->normal_index});
                if (int64_t(mesh.triangles.size()) > kMaxTriangles)
                    return {std::nullopt, fmt::format("more than {} triangles", kMaxTriangles)};
            }
        }
    }
    if (mesh.triangles.empty())
        return {std::nullopt, "the file has no faces; expected at least one triangle (f line)"};
    return {std::move(mesh), {}};
}

}  // namespace shadeval
