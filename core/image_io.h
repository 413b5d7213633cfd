// Writing what the renderer produced: OUT.exr (R, G, B float32, linear), OUT.aux.exr
// (id, face, shadow0..., mixed as UINT) and an optional sRGB PNG preview. Every file is
// written to a temporary name in the same folder and renamed, so an interrupted run never
// leaves a truncated file behind.
#pragma once

#include <filesystem>
#include <string>
#include <utility>
#include <vector>

#include "core/image.h"

namespace shadeval {

// "OUT.exr" -> "OUT.aux.exr".
std::filesystem::path aux_path_for(const std::filesystem::path& exr);

struct WriteRequest {
    std::filesystem::path exr;          // required
    bool aux = true;                    // OUT.aux.exr beside it
    std::filesystem::path png_preview;  // empty: none
};

// Returns an empty string on success, else a message naming the file. On failure nothing
// is left at any requested path.
std::string write_render(const RgbImage& image, const AuxImage& aux, const WriteRequest& request);

// Float RGB image I/O for tools and tests (first three channels; error message on failure).
// Image inputs must be regular files: "" or "PATH: cannot read the image: it is a FIFO;
// expected a regular file" (a FIFO, a device or a folder would block or hang the readers).
std::string check_image_file(const std::filesystem::path& path);
// Refuses, from the header and before allocating, images over kMaxPixels (width x height)
// and non-regular files (check_image_file).
std::string read_rgb(const std::filesystem::path& path, RgbImage& out);
std::string write_rgb_exr(const std::filesystem::path& path, const RgbImage& image);
std::string write_png_preview(const std::filesystem::path& path, const RgbImage& image);

// Text files (reports, cache records) by the same temporary-name-and-rename rule.
// Errors name the file and the system's reason ("... cannot write the file: File too large").
std::string write_text_atomically(const std::filesystem::path& path, const std::string& text);
// Several text files committed together (AtomicBatch in image_io.cpp): all written to
// temporary names first, then moved into place with the first one of the list moved last;
// on a failure no old file is left replaced.
std::string write_texts_atomically(
    const std::vector<std::pair<std::filesystem::path, std::string>>& files);

// A data file and the page that shows it (report.json and index.html), committed so that no
// interruption, SIGKILL included, leaves a page beside a data file of another run: all is
// written first; then the page is replaced by a placeholder that shows no data ("this report
// is being written, or its run was interrupted"), the data file is moved into place, and
// the page last. Each state in between is the old pair, the placeholder with either data
// file, or the new pair. `with`: files the page shows (e.g. its plot), moved into place
// before the data file, so that the new page never appears without them.
std::string write_report_pair(
    const std::filesystem::path& data, const std::string& data_text,
    const std::filesystem::path& page, const std::string& page_html,
    const std::vector<std::pair<std::filesystem::path, std::string>>& with = {});

}  // namespace shadeval
