#include "validate/cache_store.h"

#include <atomic>
#include <cctype>
#include <cerrno>
#include <cstring>

#include <fmt/format.h>
#include <sys/stat.h>
#include <unistd.h>

#include "core/cleanup.h"
#include "core/temp_names.h"
#include "validate/cache.h"

namespace shadeval {

namespace fs = std::filesystem;

namespace {

const std::string& host_name() {
    static const std::string host = [] {
        char buf[256] = {0};
        if (::gethostname(buf, sizeof buf - 1) != 0 || buf[0] == '\0') return std::string("host");
        std::string h = buf;
        // The name goes into file names and is split at '-' by temp_owner: keep it plain.
        for (char& c : h)
            if (!std::isalnum(static_cast<unsigned char>(c)) && c != '.') c = '_';
        return h;
    }();
    return host;
}

// A private name beside `final_dir`: .<kind>-<host>-<pid>-<n>-<entry name>.
fs::path private_name(const fs::path& final_dir, const char* kind) {
    static std::atomic<unsigned> counter{0};
    return final_dir.parent_path() / staged_folder_name(kind, host_name(), ::getpid(), counter++,
                                                        final_dir.filename().string());
}

bool alive(long pid) {
    return !cleanup::pid_is_gone(pid);
}

// Removes an entry folder that does not verify, by first moving it to a private name: a
// reader never sees it half removed, and two processes doing this at once both succeed
// (the second finds it gone).
void discard_invalid(const fs::path& final_dir) {
    const fs::path aside = private_name(final_dir, "trash");
    std::error_code ec;
    if (::rename(final_dir.c_str(), aside.c_str()) != 0) return;
    fs::remove_all(aside, ec);
}

}  // namespace

TempOwner temp_owner(const std::string& name) {
    const TempName t = parse_temp_name(name);  // core/temp_names.h, as core/image_io reads it
    return {t.pid, t.host};
}

fs::path begin_entry(const fs::path& final_dir, std::string& error) {
    error.clear();
    std::error_code ec;
    fs::create_directories(final_dir.parent_path(), ec);
    if (ec) {
        error = fmt::format("cannot create the cache folder {}: {}",
                            final_dir.parent_path().string(), ec.message());
        return {};
    }
    const fs::path stage = private_name(final_dir, "stage");
    if (::mkdir(stage.c_str(), 0755) != 0) {
        error = fmt::format("cannot create {}: {}", stage.string(), std::strerror(errno));
        return {};
    }
    cleanup::add_temp(stage);
    return stage;
}

void abandon_entry(const fs::path& stage) {
    std::error_code ec;
    fs::remove_all(stage, ec);
    cleanup::remove_temp(stage);
}

std::string publish_entry(const fs::path& stage, const fs::path& final_dir, bool* won) {
    if (won) *won = false;
    auto drop = [&] { abandon_entry(stage); };
    // Held like image_io's commits: SIGINT waits for the rename instead of cutting it.
    auto lock = cleanup::commit_lock();
    for (int attempt = 0; attempt < 3; ++attempt) {
        if (::rename(stage.c_str(), final_dir.c_str()) == 0) {
            cleanup::remove_temp(stage);
            if (won) *won = true;
            return {};
        }
        const int e = errno;
        if (e != ENOTEMPTY && e != EEXIST) {
            drop();
            return fmt::format("cannot move {} to {}: {}", stage.string(), final_dir.string(),
                               std::strerror(e));
        }
        if (cache_valid(final_dir)) {  // another writer's entry: it stands
            drop();
            return {};
        }
        discard_invalid(final_dir);
    }
    drop();
    return fmt::format("{}: kept being replaced by an entry that does not verify",
                       final_dir.string());
}

size_t sweep_dead_writers(const fs::path& cache_root) {
    size_t removed = 0;
    auto sweep_folder = [&](const fs::path& dir, bool entries_too) {
        std::error_code ec;
        for (auto it = fs::directory_iterator(dir, ec); !ec && it != fs::directory_iterator();
             it.increment(ec)) {
            const std::string name = it->path().filename().string();
            const TempOwner owner = temp_owner(name);
            struct stat st {};
            if (::lstat(it->path().c_str(), &st) != 0) continue;
            if (owner.pid == 0) {
                if (entries_too && S_ISDIR(st.st_mode) && name[0] != '.') {
                    // An entry: the temporaries of writes into it (the viewer's data).
                    std::error_code ec2;
                    for (auto f = fs::directory_iterator(it->path(), ec2);
                         !ec2 && f != fs::directory_iterator(); f.increment(ec2)) {
                        const TempOwner o = temp_owner(f->path().filename().string());
                        if (o.pid != 0 && o.host.empty() && !alive(o.pid)) {
                            std::error_code rm;
                            if (fs::remove(f->path(), rm)) ++removed;
                        }
                    }
                }
                continue;
            }
            if (!owner.host.empty() && owner.host != host_name()) continue;  // another machine's
            if (alive(owner.pid)) continue;
            std::error_code rm;
            if (fs::remove_all(it->path(), rm) > 0) ++removed;
        }
    };
    sweep_folder(cache_root, true);
    return removed;
}

}  // namespace shadeval
