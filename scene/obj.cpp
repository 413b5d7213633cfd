#include "scene/obj.h"

#include "core/input_file.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <limits>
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

// Whether u is [-]digits[.digits] (either digit run may be empty, not both) with at most 300
// digits before the point: what from_chars reads whole, as a finite double, without the
// call (most of the numbers of an OBJ file; anything else takes the full check).
bool plain_decimal(std::string_view u) {
    size_t i = u.size() > 0 && u[0] == '-' ? 1 : 0;
    const size_t int_start = i;
    while (i < u.size() && u[i] >= '0' && u[i] <= '9') ++i;
    const size_t int_digits = i - int_start;
    size_t frac_digits = 0;
    if (i < u.size() && u[i] == '.') {
        const size_t frac_start = ++i;
        while (i < u.size() && u[i] >= '0' && u[i] <= '9') ++i;
        frac_digits = i - frac_start;
    }
    return i == u.size() && int_digits + frac_digits > 0 && int_digits <= 300;
}

// obj_tokens one at a time, without the list (check_lines reads them so).
class Tokens {
  public:
    explicit Tokens(std::string_view s) : s_(s) {}
    bool next(std::string_view& token) {
        while (i_ < s_.size() && (s_[i_] == ' ' || s_[i_] == '\t')) ++i_;
        const size_t start = i_;
        while (i_ < s_.size() && s_[i_] != ' ' && s_[i_] != '\t') ++i_;
        token = s_.substr(start, i_ - start);
        return i_ > start;
    }

  private:
    std::string_view s_;
    size_t i_ = 0;
};

}  // namespace

std::vector<std::string_view> obj_tokens(std::string_view s) {
    std::vector<std::string_view> out;
    Tokens tokens(s);
    for (std::string_view t; tokens.next(t);) out.push_back(t);
    return out;
}

// An error message for a token that is not a finite number, or empty when it is one.
// Underflow (1e-400) reads as 0 or a denormal, as any parser gives it; overflow is an error.
std::string obj_number_problem(std::string_view t) {
    std::string_view u = t;
    if (!u.empty() && u[0] == '+') u.remove_prefix(1);
    if (plain_decimal(u)) return {};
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

namespace {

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
        // tinyobjloader reads an index into an int, wrapping past 2^31 (4294967299 became 3):
        // an index must fit, whatever the file's vertex count (checked later).
        if (!empty && digits > 9) {  // nine digits or fewer always fit
            const std::string_view number = t.substr(start, i - start);
            long long v = 0;
            const char* b = number.data() + (number[0] == '+' ? 1 : 0);
            const auto [end, ec] = std::from_chars(b, number.data() + number.size(), v);
            if (ec != std::errc() || end != number.data() + number.size() ||
                v > std::numeric_limits<int>::max() || v < -std::numeric_limits<int>::max())
                return false;
        }
        ++parts;
        if (i == t.size()) return !(empty && parts == 2);
        if (t[i] != '/' || parts == 3) return false;
        ++i;
    }
}

// check_file for whole lines of text (line ends: LF, CR LF or a lone CR), the first of them
// line `number` + 1; `number` ends at the last line's.
std::string check_lines(std::string_view text, size_t& number) {
    for (size_t pos = 0; pos < text.size();) {
        size_t end = pos;
        bool plain = true;  // only ASCII bytes other than NUL: no UTF-8 check needed
        for (; end < text.size(); ++end) {
            const auto c = uint8_t(text[end]);
            if (c == '\n' || c == '\r') break;
            plain = plain && c != 0 && c < 0x80;
        }
        const std::string_view line = text.substr(pos, end - pos);
        pos = end;
        if (pos < text.size())
            pos += text[pos] == '\r' && pos + 1 < text.size() && text[pos + 1] == '\n' ? 2 : 1;
        ++number;
        if (number == 1 && line.size() >= 2 &&
            ((uint8_t(line[0]) == 0xFF && uint8_t(line[1]) == 0xFE) ||
             (uint8_t(line[0]) == 0xFE && uint8_t(line[1]) == 0xFF)))
            return "the file is UTF-16 (it starts with a UTF-16 byte-order mark); expected "
                   "ASCII or UTF-8 text";
        if (number == 1 && line.size() >= 3 && uint8_t(line[0]) == 0xEF &&
            uint8_t(line[1]) == 0xBB && uint8_t(line[2]) == 0xBF)
            return "line 1: the file starts with a UTF-8 byte-order mark, which would hide its "
                   "first statement; expected plain ASCII or UTF-8 text without one";
        for (size_t i = 0; !plain && i < line.size();) {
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
        std::string_view s = line;
        while (!s.empty() && (s[0] == ' ' || s[0] == '\t')) s.remove_prefix(1);
        const auto statement = [&](std::string_view kw) {
            return s.size() > kw.size() && s.substr(0, kw.size()) == kw &&
                   (s[kw.size()] == ' ' || s[kw.size()] == '\t');
        };
        if (statement("v") || statement("vn")) {
            const bool vn = statement("vn");
            // The numbers up to a comment, read as they come (no list per line).
            Tokens args(s.substr(vn ? 3 : 2));
            size_t count = 0;
            std::string err;
            for (std::string_view a; args.next(a) && a[0] != '#'; ++count)
                if (err.empty()) err = obj_number_problem(a);
            if (vn ? count != 3 : (count < 3 || count > 7))
                return fmt::format("line {}: {} with {} numbers; expected {}", number,
                                   vn ? "vn" : "v", count,
                                   vn ? "vn x y z" : "v x y z (optionally w, or r g b)");
            if (!err.empty()) return fmt::format("line {}: {}", number, err);
        } else if (s == "f" || (s.size() > 1 && s[0] == 'f' && s[1] == '#')) {
            return fmt::format("line {}: a face with no corners; expected at least 3", number);
        } else if (statement("f")) {
            Tokens corners(s.substr(2));
            size_t count = 0;
            std::string_view bad;  // the first bad corner (tokens are never empty)
            for (std::string_view c; corners.next(c); ++count)
                if (bad.empty() && !is_corner(c)) bad = c;
            if (count < 3)
                return fmt::format("line {}: a face with {} corner{}; expected at least 3", number,
                                   count, count == 1 ? "" : "s");
            if (!bad.empty())
                return fmt::format(
                    "line {}: face corner \"{}\" is not i, i/j, i//k or "
                    "i/j/k with non-zero integer indices (each within +-2147483647)",
                    number, bad);
        }
    }
    return {};
}

// What tinyobjloader would read past or misread, found line by line (its line ends: LF, CR
// LF or a lone CR): text that is not UTF-8, numbers in v and vn that are not finite, faces
// with fewer than 3 corners or malformed corners. Empty when the file is acceptable. Read
// in blocks of whole lines (cut after a block's last line end, never inside a CR LF): a
// stream read a character at a time took 0.32 s of a 77 MB OBJ's load, and the whole text
// in memory would have raised the load's peak by the file's size (235 -> 283 MB).
std::string check_file(const std::filesystem::path& path, uint64_t size) {
    std::ifstream in(path, std::ios::binary);
    if (!in) return "cannot open the file";
    // A small file in one read (a block is zeroed, then read into).
    const size_t kBlock = size_t(std::min<uint64_t>(uint64_t(1) << 20, size + 1));
    std::string text;  // the lines not yet checked, then the next block
    size_t number = 0;
    for (;;) {
        const size_t kept = text.size();
        text.resize(kept + kBlock);
        in.read(text.data() + kept, std::streamsize(kBlock));
        const auto got = size_t(in.gcount());
        text.resize(kept + got);
        const bool last = got < kBlock;
        // After the last line end known whole: an LF, or a CR with a byte after it (a CR at
        // the very end may be half of a CR LF). The lines kept from before hold none, but for
        // a CR at their end, so only the new block is searched (a file of lone CRs is
        // checked block by block too, not searched again from its start each time).
        size_t whole = last ? text.size() : 0;
        for (size_t p = text.size(); !last && p-- > (kept > 0 ? kept - 1 : 0);)
            if (text[p] == '\n' || (text[p] == '\r' && p + 1 < text.size())) {
                whole = p + 1;
                break;
            }
        if (auto e = check_lines(std::string_view(text).substr(0, whole), number); !e.empty())
            return e;
        if (last) return {};
        text.erase(0, whole);
    }
}

}  // namespace

ObjResult read_obj(const std::filesystem::path& path) {
    std::error_code ec;
    // What the path is, when it is not a file to read: "file not found" only when missing.
    if (const std::string kind = file_kind_problem(path); !kind.empty())
        return {std::nullopt, kind.rfind("missing: ", 0) == 0 ? std::string("file not found")
                              : kind.rfind("a ", 0) == 0
                                  ? "is " + kind + "; expected a regular file"
                                  : "cannot read the file: " + kind};
    const auto size = std::filesystem::file_size(path, ec);
    if (ec) return {std::nullopt, "cannot read the file: " + ec.message()};
    if (size > uint64_t(kMaxObjFileBytes))
        return {std::nullopt, fmt::format("file is {} bytes, over the limit of {} for OBJ files",
                                          size, kMaxObjFileBytes)};

    if (auto err = check_file(path, size); !err.empty()) return {std::nullopt, err};

    // tinyobjloader's callback reader: the statements stream straight into the mesh, without
    // its attrib_t, shape_t and per-face arrays (for a 10^6-triangle file those held about
    // 150 MB beside the mesh, all of it in the peak). Its line splitting and number parsing are
    // those of its ObjReader; the face indices come raw (1-based, or negative relative to the
    // statements read so far), resolved here as ObjReader resolves them. Materials (mtllib,
    // usemtl) are ignored: no material reader is given, so none is ever opened.
    struct Reader {
        ObjMesh mesh;
        std::string error;
        size_t faces = 0;
    } r;
    tinyobj::callback_t cb;
    cb.vertex_cb = [](void* u, tinyobj::real_t x, tinyobj::real_t y, tinyobj::real_t z,
                      tinyobj::real_t) {
        static_cast<Reader*>(u)->mesh.positions.emplace_back(x, y, z);
    };
    cb.normal_cb = [](void* u, tinyobj::real_t x, tinyobj::real_t y, tinyobj::real_t z) {
        static_cast<Reader*>(u)->mesh.normals.emplace_back(x, y, z);
    };
    cb.index_cb = [](void* u, tinyobj::index_t* idx, int corners) {
        auto& rd = *static_cast<Reader*>(u);
        if (!rd.error.empty()) return;
        ObjMesh& mesh = rd.mesh;
        const size_t f = ++rd.faces;
        const auto npos = int64_t(mesh.positions.size());
        const auto nnrm = int64_t(mesh.normals.size());
        // OBJ indices: i > 0 the i-th so far, i < 0 counted back from the last; 0 is none (a
        // missing vn) here, as check_text has refused a written 0.
        auto resolve = [](int i, int64_t count) -> int64_t {
            return i > 0 ? int64_t(i) - 1 : (i < 0 ? count + i : -1);
        };
        for (int c = 0; c < corners; ++c) {
            const int64_t v = resolve(idx[c].vertex_index, npos);
            const int64_t n = resolve(idx[c].normal_index, nnrm);
            if (v < 0 || v >= npos) {
                rd.error = fmt::format(
                    "face {}: vertex index out of range (the file has {} vertices)", f, npos);
                return;
            }
            if (n < -1 || n >= nnrm || (idx[c].normal_index < 0 && n < 0)) {
                rd.error = fmt::format(
                    "face {}: normal index out of range (the file has {} normals)", f, nnrm);
                return;
            }
            idx[c].vertex_index = int(v);
            idx[c].normal_index = int(n);
        }
        for (int i = 1; i + 1 < corners; ++i) {
            const tinyobj::index_t* c[3] = {&idx[0], &idx[i], &idx[i + 1]};
            mesh.triangles.push_back({uint32_t(c[0]->vertex_index), uint32_t(c[1]->vertex_index),
                                      uint32_t(c[2]->vertex_index)});
            mesh.normal_index.push_back(
                {c[0]->normal_index, c[1]->normal_index, c[2]->normal_index});
            if (int64_t(mesh.triangles.size()) > kMaxTriangles) {
                rd.error = fmt::format("more than {} triangles", kMaxTriangles);
                return;
            }
        }
    };
    std::ifstream in(path, std::ios::binary);
    if (!in) return {std::nullopt, "cannot open the file"};
    std::string warn, err;
    if (!tinyobj::LoadObjWithCallback(in, cb, &r, nullptr, &warn, &err)) {
        while (!err.empty() && (err.back() == '\n' || err.back() == '\r')) err.pop_back();
        return {std::nullopt, err.empty() ? "not a readable OBJ file" : err};
    }
    if (!r.error.empty()) return {std::nullopt, r.error};
    ObjMesh& mesh = r.mesh;
    if (mesh.triangles.empty())
        return {std::nullopt, "the file has no faces; expected at least one triangle (f line)"};
    return {std::move(mesh), {}};
}

}  // namespace shadeval
