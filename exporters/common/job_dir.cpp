#include "exporters/common/job_dir.h"

#include <system_error>

#include <fmt/format.h>

#include "core/cleanup.h"
#include "core/process.h"

namespace shadeval {

namespace fs = std::filesystem;

JobDir::~JobDir() {
    if (!remove_ || path_.empty()) return;
    std::error_code ec;
    fs::remove_all(path_, ec);
    cleanup::remove_temp(path_);
}

std::string JobDir::open(const fs::path& keep, const std::string& renderer) {
    std::error_code ec;
    if (!keep.empty()) {
        if (auto e = prepare_keep_dir(keep); !e.empty()) return e;
        path_ = fs::absolute(keep, ec);
        if (ec) {
            path_.clear();
            return fmt::format("--keep {}: cannot make the path absolute: {}", keep.string(),
                               ec.message());
        }
        return {};
    }
    std::string e;
    const fs::path made = cleanup::make_temp_dir("shadeval-" + renderer, e);
    if (made.empty()) return e;
    // Registered under its own name: removed by that name (also by the signal thread).
    path_ = made;
    remove_ = true;
    if (path_.is_relative()) {
        const fs::path abs = fs::absolute(made, ec);
        if (ec)
            return fmt::format("{}: cannot make the path absolute: {}", made.string(),
                               ec.message());
        // The new name first: a signal in between finds the folder under one name or both.
        cleanup::add_temp(abs);
        cleanup::remove_temp(made);
        path_ = abs;
    }
    return {};
}

std::string JobDir::remove_outputs(const std::vector<std::string>& names) const {
    for (const std::string& name : names) {
        const fs::path p = path_ / name;
        std::error_code removed, status;
        fs::remove(p, removed);  // false, without an error, when there is none
        if (fs::exists(fs::symlink_status(p, status)))
            return fmt::format("{}: cannot remove the earlier file{}", p.string(),
                               removed ? ": " + removed.message() : std::string());
    }
    return {};
}

std::string remove_earlier_export_files(const fs::path& dir,
                                        const std::vector<std::string>& names) {
    for (const std::string& name : names) {
        // Only a plain name: an edited record must not reach outside the folder.
        if (name.empty() || name == "." || name == ".." || fs::path(name).filename() != name)
            continue;
        const fs::path p = dir / name;
        std::error_code ec;
        const auto st = fs::symlink_status(p, ec);
        if (ec || !(fs::is_regular_file(st) || fs::is_symlink(st))) continue;
        if (!fs::remove(p, ec) || ec)
            return fmt::format("{}: cannot remove the earlier export's file{}", p.string(),
                               ec ? ": " + ec.message() : std::string());
    }
    return {};
}

std::string job_tmpdir(const std::filesystem::path& job, std::string& env_entry) {
    const std::filesystem::path tmp = job / "tmp";
    std::error_code ec;
    std::filesystem::create_directories(tmp, ec);
    if (ec)
        return fmt::format("{}: cannot create the renderer's temporary folder: {}", tmp.string(),
                           ec.message());
    env_entry = "TMPDIR=" + tmp.string();
    return {};
}

}  // namespace shadeval
