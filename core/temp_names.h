// The names of shadeval's temporaries, made and read in one place, so that a sweep never
// misreads what a writer made: an atomic write's temporary file ".STEM.tmpPID-N.EXT"
// (core/image_io) and the cache's staging and discarded folders ".stage-HOST-PID-N-ENTRY",
// ".trash-HOST-PID-N-ENTRY" (validate/cache_store). Whether the writer PID is gone is
// cleanup::pid_is_gone (core/cleanup.h).
#pragma once

#include <string>
#include <string_view>

namespace shadeval {

// ".STEM.tmpPID-N.EXT" for a target with that stem and extension (EXT with its dot, or "").
std::string temp_file_name(const std::string& stem, long pid, unsigned long n,
                           const std::string& ext);
// ".KIND-HOST-PID-N-ENTRY", KIND "stage" or "trash"; HOST must hold no '-'.
std::string staged_folder_name(const std::string& kind, const std::string& host, long pid,
                               unsigned long n, const std::string& entry);

struct TempName {
    enum class Kind { None, File, Stage, Trash };
    Kind kind = Kind::None;
    long pid = 0;  // the writer's (0 for Kind::None)
    unsigned long n = 0;
    std::string stem, ext;    // File: the target's stem and extension (with its dot, or "")
    std::string host, entry;  // Stage, Trash
};

// What `name` (a file name, no folder) is. PID is 1 to 9 digits, N at least one digit;
// File: STEM may hold dots (and ".tmp"), EXT is "" or a dot and no further dot; HOST is
// non-empty without '-'. Anything else is Kind::None.
TempName parse_temp_name(std::string_view name);

}  // namespace shadeval
