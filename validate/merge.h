// `shadeval merge PART_DIR... --out DIR`: the parts that `shadeval validate --shard K/N`
// wrote, joined into the report.json and index.html the unsharded run writes (through the
// same report writer; the rows, pictures and the viewer's data rebuilt from the parts and
// their cache entries). Only the timings, the `cached` flags and the provenance differ.
//
// Refused, with exit code 2 and a message naming the part folder and what differs: a folder
// that is no part, parts of different runs (another scene set, shadeval version or build,
// renderers, gates, shard count or plan), a shard given twice, and a missing shard.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "core/exit_codes.h"
#include "validate/progress.h"

namespace shadeval {

struct MergeOptions {
    std::vector<std::string> parts;  // the shards' --out folders
    std::string out;                 // the merged report's folder
    // For the provenance: the merging binary's build and command line.
    std::string version = "unknown", commit = "unknown", command;
};

struct MergeResult {
    int exit_code = kExitOk;  // the worst of the parts' exit codes, or 2 with `error`
    std::string error;
    nlohmann::json report;
    std::filesystem::path index_html;
};

MergeResult merge_parts(const MergeOptions& options, const ProgressFn& progress);

}  // namespace shadeval
