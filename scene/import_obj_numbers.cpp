#include "scene/import_obj_numbers.h"

#include <algorithm>
#include <cctype>
#include <fstream>
#include <string_view>
#include <vector>

#include <fmt/format.h>

#include "scene/obj.h"

namespace shadeval {

namespace fs = std::filesystem;

namespace {

std::string lower(std::string_view s) {
    std::string out(s);
    std::transform(out.begin(), out.end(), out.begin(),
                   [](unsigned char c) { return char(std::tolower(c)); });
    return out;
}

// Calls line(number, text) for each line of the file without its end (LF, CR LF) and without
// a trailing # comment; false when the file cannot be opened.
template <typename F>
bool for_each_line(const fs::path& path, F line) {
    std::ifstream in(path, std::ios::binary);
    if (!in) return false;
    std::string text;
    for (int64_t number = 1; std::getline(in, text); ++number) {
        if (!text.empty() && text.back() == '\r') text.pop_back();
        std::string_view s(text);
        if (const size_t hash = s.find('#'); hash != std::string_view::npos) s = s.substr(0, hash);
        if (!line(number, s)) break;
    }
    return true;
}

bool is_mtl_number_statement(const std::string& kw) {
    static const char* const kNames[] = {"ka", "kd",  "ks",    "ke",     "tf",       "ns",
                                         "ni", "d",   "tr",    "pr",     "pm",       "ps",
                                         "pc", "pcr", "aniso", "anisor", "sharpness"};
    return std::find_if(std::begin(kNames), std::end(kNames),
                        [&](const char* n) { return kw == n; }) != std::end(kNames);
}

// The first MTL value in `mtl` that is not a finite number, as "FILE:LINE: ...".
std::string check_mtl(const fs::path& mtl) {
    std::string error;
    for_each_line(mtl, [&](int64_t number, std::string_view s) {
        const auto t = obj_tokens(s);
        if (t.size() < 2) return true;
        const std::string kw = lower(t[0]);
        if (!is_mtl_number_statement(kw)) return true;
        const std::string second = lower(t[1]);
        if (second == "spectral") return true;  // a file name and a factor
        for (size_t i = 1; i < t.size(); ++i) {
            if (i == 1 && second == "xyz") continue;
            if (t[i][0] == '-' && t[i].size() > 1 &&
                std::isalpha(static_cast<unsigned char>(t[i][1])))
                continue;  // an option such as d -halo
            if (auto why = obj_number_problem(t[i]); !why.empty()) {
                error = fmt::format("{}:{}: '{}': {}", mtl.string(), number,
                                    std::string(s.substr(s.find_first_not_of(" \t"),
                                                         s.find_last_not_of(" \t") + 1 -
                                                             s.find_first_not_of(" \t"))),
                                    why);
                return false;
            }
        }
        return true;
    });
    return error;
}

}  // namespace

ObjNumbers check_obj_numbers(const fs::path& model) {
    ObjNumbers out;
    std::vector<fs::path> mtls;
    for_each_line(model, [&](int64_t number, std::string_view s) {
        const auto t = obj_tokens(s);
        if (t.empty()) return true;
        if (t[0] == "v") {
            for (size_t i = 1; i < t.size(); ++i) {
                const std::string why = obj_number_problem(t[i]);
                if (why.find("not finite") == std::string::npos &&
                    why.find("too large") == std::string::npos)
                    continue;
                if (out.nonfinite_vertices++ == 0)
                    out.first_nonfinite_vertex = fmt::format("{}:{}: {}", model.string(), number,
                                                             why.substr(0, why.find(';')));
                break;
            }
        } else if (t[0] == "mtllib" && t.size() > 1) {
            // assimp takes the rest of the line as one name; several names are tried apart.
            const size_t from = s.find("mtllib") + 6;
            std::string_view rest = s.substr(from);
            rest.remove_prefix(std::min(rest.find_first_not_of(" \t"), rest.size()));
            rest = rest.substr(0, rest.find_last_not_of(" \t") + 1);
            const fs::path whole = model.parent_path() / std::string(rest);
            if (fs::is_regular_file(whole)) {
                mtls.push_back(whole);
            } else {
                for (size_t i = 1; i < t.size(); ++i)
                    mtls.push_back(model.parent_path() / std::string(t[i]));
            }
        }
        return true;
    });
    for (const auto& m : mtls) {
        std::error_code ec;
        if (!fs::is_regular_file(m, ec)) continue;
        out.mtl_error = check_mtl(m);
        if (!out.mtl_error.empty()) break;
    }
    return out;
}

}  // namespace shadeval
