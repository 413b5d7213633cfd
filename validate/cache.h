// The render cache of `shadeval validate`: CACHE/<renderer>-<key>/ (CACHE is OUT/cache, or
// --cache DIR) holds a render (image.exr, and image.aux.exr for the reference) and
// meta.json, that lists each file with its size and content hash. An entry is built in a
// staging folder and moved into place whole (validate/cache_store.h), so processes may share
// one cache; it is reused only when it verifies.
#pragma once

#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "core/renderer_id.h"

namespace shadeval {

// The hash of the running executable (/proc/self/exe), once per process: a change to the
// renderer or the exporters invalidates every render.
const std::string& self_hash();

// The identity of an external renderer, standing for its version and set-up without running
// it: the file PATH resolves `program` to (symlinks followed), its size and a hash of its
// content (computed once per path + size + mtime within the process), plus a hash of the
// environment variables that change what it renders (POVINI, POVRAY_*, BLENDER_USER_*,
// BLENDER_SYSTEM_*, OCIO). What a wrapper script runs or reads is outside it.
// "<program>:missing" or "<program>:unreadable" when it cannot be found or read.
// With `memo_dir`, the content hash is also kept there (identity-<key>.json) and taken from
// there by later runs while the file's path, size, mtime, ctime and inode are unchanged:
// hashing Blender's 89 MB costs a warm run more than everything else.
std::string executable_identity(const std::string& program,
                                const std::filesystem::path& memo_dir = {});

// The hash of a scene file's text plus every OBJ file it names.
std::string scene_hash(const std::filesystem::path& file);

// The cache keys: the scene's hash and the executable's, plus (external renderers) the
// renderer's name and its program's identity.
std::string reference_cache_key(const std::string& scene_key);
std::string external_cache_key(const std::string& scene_key, RendererId id,
                               const std::string& program);

// CACHE/<renderer>-<key>
std::filesystem::path cache_dir(const std::filesystem::path& cache_root, RendererId id,
                                const std::string& key);

// Whether the entry's meta.json exists, parses, and every file it lists still has its
// recorded size and hash.
bool cache_valid(const std::filesystem::path& dir);

// Writes dir/meta.json: `extra` plus "files" (name, size, hash of each of `names`). Written
// after the files it lists, so an entry interrupted before it is never reused. "" or the error.
std::string write_cache_meta(const std::filesystem::path& dir,
                             const std::vector<std::string>& names, const nlohmann::json& extra);

// What `probe` says of `program` (its version line, for the report's provenance), kept in
// CACHE/version-<key>.json under the program's identity (executable_identity) and `word`:
// asking Blender for its version costs seconds. A result starting "unknown" or "not found" is
// returned but not kept; an entry that does not read back is probed again.
std::string cached_version(
    const std::filesystem::path& cache_root, const std::string& program, const std::string& word,
    const std::function<std::string(const std::string&, const std::string&)>& probe);

}  // namespace shadeval
