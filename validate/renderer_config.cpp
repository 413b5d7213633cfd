#include "validate/renderer_config.h"

#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <vector>

#include "core/hash.h"

namespace shadeval {

namespace {

// As POV-Ray's file_exist: the file opens for reading.
bool opens(const std::string& path) {
    return !path.empty() && ::access(path.c_str(), R_OK) == 0 &&
           !std::filesystem::is_directory(path);
}

std::string content_of(const std::string& path) {
    Hash h;
    return h.add_file(path) ? path + ":" + h.hex() : path + ":unreadable";
}

}  // namespace

std::string povray_config_identity() {
    const char* povini = std::getenv("POVINI");
    const char* home_c = std::getenv("HOME");
    const std::string home = home_c ? home_c : "";
    std::vector<std::string> inis;
    if (povini) inis.emplace_back(povini);
    // ./povray.ini would be in shadeval's own job folder: never there.
    if (!home.empty()) inis.push_back(home + "/.povray/3.7/povray.ini");
    inis.emplace_back("/etc/povray/3.7/povray.ini");
    if (!home.empty()) inis.push_back(home + "/.povrayrc");
    inis.emplace_back("/etc/povray.ini");
    std::string out = "ini none";
    for (const auto& ini : inis)
        if (opens(ini)) {
            out = "ini " + content_of(ini);
            break;
        }
    std::vector<std::string> confs;
    if (!home.empty()) confs.push_back(home + "/.povray/3.7/povray.conf");
    confs.emplace_back("/etc/povray/3.7/povray.conf");
    for (const auto& conf : confs)
        out += " conf " + (opens(conf) ? content_of(conf) : conf + ":missing");
    return out;
}

}  // namespace shadeval
