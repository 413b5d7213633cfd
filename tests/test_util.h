// Small helpers shared by the tests that run the shadeval binary through a shell.
#pragma once

#include <sys/wait.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <thread>
#include <vector>

namespace shadeval::test {

// `s` as one single-quoted shell word.
inline std::string shell_quote(const std::string& s) {
    std::string q = "'";
    for (char c : s) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
    return q + "'";
}

// The whole file ("" when it cannot be read).
inline std::string read_text(const std::filesystem::path& p) {
    std::ifstream in(p, std::ios::binary);
    return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

// Live (not zombie) processes whose command line contains `marker`. A group kill that was
// just sent may take a moment to land, so this waits up to 2 s for them to go.
inline std::vector<std::string> live_processes_with(const std::string& marker) {
    std::vector<std::string> found;
    for (int attempt = 0; attempt < 40; ++attempt) {
        found.clear();
        std::error_code ec;
        for (const auto& e : std::filesystem::directory_iterator("/proc", ec)) {
            const std::string pid = e.path().filename().string();
            if (pid.find_first_not_of("0123456789") != std::string::npos) continue;
            std::string cmd = read_text(e.path() / "cmdline");
            for (char& c : cmd)
                if (c == '\0') c = ' ';
            if (cmd.find(marker) == std::string::npos) continue;
            const std::string stat = read_text(e.path() / "stat");
            const auto close = stat.rfind(')');
            if (close != std::string::npos && close + 2 < stat.size() && stat[close + 2] == 'Z')
                continue;
            found.push_back(pid + ": " + cmd);
        }
        if (found.empty()) break;
        std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
    return found;
}

// Runs a shell command; its exit status and its combined stdout + stderr in `output`.
inline int run_shell(const std::string& command, std::string& output) {
    output.clear();
    FILE* p = ::popen((command + " 2>&1").c_str(), "r");
    if (p == nullptr) return -1;
    char buf[4096];
    size_t n;
    while ((n = std::fread(buf, 1, sizeof buf, p)) > 0) output.append(buf, n);
    const int status = ::pclose(p);
    return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

}  // namespace shadeval::test
