// The comparison cache of `shadeval validate`: what comparing one render with the reference
// produced for the report — the row's verdict and reason, its metrics, its scoped differences
// and its pictures (preview, heat map, regions, profile) — kept in OUT/cache/compare-<key>/
// beside the render cache (validate/cache.h) and by its rules: result.json, the pictures and
// meta.json (each file's size and content hash) staged and moved into place whole
// (validate/cache_store.h), every file verified on read.
//
// The key is everything the comparison reads: the content hashes of the reference image, its
// aux file (the masks) and the render, the gate's settings, the differences the exporter
// named, the scene's hash (the differences are scoped on its geometry; the pictures are named
// after it), the renderer and shadeval's own executable. A change to any of them misses.
#pragma once

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "core/image.h"
#include "exporters/common/external.h"
#include "validate/gate.h"
#include "validate/report.h"

namespace shadeval {

struct ComparisonInputs {
    std::string scene_key;                              // scene_hash of the scene file
    std::string renderer;                               // renderer_name
    std::string reference_hash, aux_hash, render_hash;  // content hashes of the three files
    Gate gate;
    std::vector<ModelDifference> named;  // as the exporter named them
};

// "" when an input hash is unknown (e.g. a render that could not be cached): then nothing
// is looked up or stored.
std::string comparison_cache_key(const ComparisonInputs& in);

// CACHE/compare-<key>
std::filesystem::path comparison_cache_dir(const std::filesystem::path& cache_root,
                                           const std::string& key);

// The content hash meta.json records for `name` in a render cache entry ("" when there is no
// such record). Trusted only once cache_valid(dir) held or write_cache_meta wrote it.
std::string recorded_file_hash(const std::filesystem::path& dir, const std::string& name);

struct ComparisonLookup {
    bool hit = false;
    std::string warning;  // why an existing entry was not used ("" when none or a hit)
};

// On a hit, sets r's comparison fields (status, reason, metrics, differences and the
// pictures' report paths) from the entry and copies its pictures to OUT at those paths. An
// entry that fails verification or does not parse is a miss with a warning; r is then as
// it was.
ComparisonLookup load_comparison(const std::filesystem::path& dir, const std::filesystem::path& out,
                                 RendererResult& r);

// Stores r's comparison fields and its pictures (read from OUT at the paths r names) as the
// entry `dir`. "" or the error (the entry is then not written or not valid).
std::string store_comparison(const std::filesystem::path& dir, const std::filesystem::path& out,
                             const RendererResult& r);

// The preview PNG an earlier run stored for the image of that content hash (verified), or none.
std::optional<std::string> cached_preview(const std::filesystem::path& cache_root,
                                          const std::string& image_hash);

// Writes the sRGB preview PNG of a reference render to `png` (write_png_preview), taking it
// from OUT/cache/preview-<key>/ when an earlier run encoded it from the same image (key: the
// image file's content hash and the executable); encodes and stores it otherwise. An entry
// that fails verification is encoded again. "" or the error of writing `png`.
std::string write_preview_cached(const std::filesystem::path& cache_root,
                                 const std::string& image_hash, const std::filesystem::path& png,
                                 const RgbImage& image);

}  // namespace shadeval
