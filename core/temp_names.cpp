#include "core/temp_names.h"

#include <fmt/format.h>

namespace shadeval {

namespace {

bool all_digits(std::string_view s) {
    return !s.empty() && s.find_first_not_of("0123456789") == std::string_view::npos;
}

// "PID-N" with PID 1..9 digits and N >= 1 digit; false otherwise.
bool pid_and_n(std::string_view s, long& pid, unsigned long& n) {
    const size_t dash = s.find('-');
    if (dash == std::string_view::npos) return false;
    const std::string_view p = s.substr(0, dash), c = s.substr(dash + 1);
    if (!all_digits(p) || p.size() > 9 || !all_digits(c) || c.size() > 19) return false;
    pid = std::stol(std::string(p));
    n = std::stoul(std::string(c));
    return true;
}

TempName parse_staged(std::string_view name) {
    TempName t;
    const bool stage = name.rfind(".stage-", 0) == 0, trash = name.rfind(".trash-", 0) == 0;
    if (!stage && !trash) return t;
    std::string_view rest = name.substr(7);
    const size_t h = rest.find('-');
    if (h == 0 || h == std::string_view::npos) return t;
    const std::string_view host = rest.substr(0, h);
    rest = rest.substr(h + 1);
    const size_t p = rest.find('-');
    if (p == std::string_view::npos) return t;
    const size_t c = rest.find('-', p + 1);
    if (c == std::string_view::npos) return t;
    long pid = 0;
    unsigned long n = 0;
    if (!pid_and_n(rest.substr(0, c), pid, n)) return t;
    t.kind = stage ? TempName::Kind::Stage : TempName::Kind::Trash;
    t.pid = pid;
    t.n = n;
    t.host = host;
    t.entry = rest.substr(c + 1);
    return t;
}

// `body` (the name without its extension) as ".STEM.tmpPID-N": its last dot begins ".tmp".
bool parse_body(std::string_view body, TempName& t) {
    const size_t d = body.rfind('.');
    if (d == std::string_view::npos || d == 0 || body[0] != '.' || body.substr(d, 4) != ".tmp" ||
        !pid_and_n(body.substr(d + 4), t.pid, t.n))
        return false;
    t.stem = body.substr(1, d - 1);
    return true;
}

TempName parse_file(std::string_view name) {
    TempName t;
    // With an extension first (every file shadeval writes has one): ".x.tmp1-2.tmp3-4" is
    // the temporary of "x.tmp3-4" (stem "x", extension ".tmp3-4"), writer 1.
    if (const size_t dot = name.rfind('.');
        dot != std::string_view::npos && dot > 0 && parse_body(name.substr(0, dot), t)) {
        t.kind = TempName::Kind::File;
        t.ext = name.substr(dot);
        return t;
    }
    t = TempName{};
    if (parse_body(name, t)) {
        t.kind = TempName::Kind::File;
        return t;
    }
    return TempName{};
}

}  // namespace

std::string temp_file_name(const std::string& stem, long pid, unsigned long n,
                           const std::string& ext) {
    return fmt::format(".{}.tmp{}-{}{}", stem, pid, n, ext);
}

std::string staged_folder_name(const std::string& kind, const std::string& host, long pid,
                               unsigned long n, const std::string& entry) {
    return fmt::format(".{}-{}-{}-{}-{}", kind, host, pid, n, entry);
}

TempName parse_temp_name(std::string_view name) {
    if (TempName s = parse_staged(name); s.kind != TempName::Kind::None) return s;
    return parse_file(name);
}

}  // namespace shadeval
