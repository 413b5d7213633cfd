#include "core/image_io.h"

#include <atomic>
#include <cctype>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <system_error>

#include <OpenImageIO/filesystem.h>
#include <OpenImageIO/imagebuf.h>
#include <OpenImageIO/imagebufalgo.h>
#include <OpenImageIO/imageio.h>
#include <fcntl.h>
#include <fmt/format.h>
#include <sys/stat.h>
#include <unistd.h>

#include "core/cleanup.h"
#include "core/html.h"
#include "core/image_read.h"
#include "core/limits.h"
#include "core/temp_names.h"

namespace shadeval {

namespace fs = std::filesystem;

fs::path aux_path_for(const fs::path& exr) {
    fs::path p = exr;
    p.replace_extension();
    p += ".aux.exr";
    return p;
}

namespace {

// Removes the temporaries of `target` (temp_name's ".STEM.tmpPID-N.EXT") left by writers
// that are gone: a process killed between writing and renaming (SIGKILL cannot be caught)
// leaves one, and the next write of the same file sweeps it. Live writers' are kept.
void sweep_dead_temps(const fs::path& dir, const fs::path& target) {
    const std::string stem = target.stem().string(), ext = target.extension().string();
    std::error_code ec;
    for (fs::directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec)) {
        const TempName t = parse_temp_name(it->path().filename().string());
        if (t.kind != TempName::Kind::File || t.stem != stem || t.ext != ext ||
            !cleanup::pid_is_gone(t.pid))
            continue;
        std::error_code rm;
        fs::remove(it->path(), rm);
    }
}

// Whether the file starts with the magic of a binary PNM or PFM raster (P5, P6, PF, Pf),
// whose size the header fixes.
bool binary_pnm_magic(const fs::path& path) {
    std::ifstream in(path, std::ios::binary);
    char m[2] = {0, 0};
    in.read(m, 2);
    return in && m[0] == 'P' && (m[1] == '5' || m[1] == '6' || m[1] == 'F' || m[1] == 'f');
}

// A sibling temporary name with the same extension (OpenImageIO picks the format from it).
fs::path temp_name(const fs::path& target) {
    static std::atomic<unsigned> counter{0};
    const fs::path dir = target.has_parent_path() ? target.parent_path() : fs::path(".");
    sweep_dead_temps(dir, target);
    return dir / temp_file_name(target.stem().string(), ::getpid(), counter++,
                                target.extension().string());
}

// The system's reason when a write failed for one of the reasons a user can act on (OpenEXR's
// and libpng's messages do not carry errno); "" otherwise.
std::string system_reason(int e) {
    switch (e) {
        case EFBIG:
        case ENOSPC:
        case EDQUOT:
        case EIO:
        case EACCES:
        case EPERM:
        case EROFS:
        case ENOENT:
        case ENOTDIR:
            return std::string(" (") + std::strerror(e) + ")";
        default:
            return {};
    }
}

// A write failure's reason, never empty: the writer's own message, else OpenImageIO's global
// one, else the system's errno text, else a plain statement that none was given.
std::string write_reason(std::string writer_error, int saved_errno) {
    if (writer_error.empty()) writer_error = OIIO::geterror();
    if (writer_error.empty() && saved_errno != 0) writer_error = std::strerror(saved_errno);
    if (writer_error.empty()) writer_error = "the image library gave no reason";
    return writer_error;
}

// Why no file can be created at `tmp`, beside `shown` ("" when one can), as a message naming
// `shown`, the operation and the reason: the folder missing or not a folder, or the system's
// reason (OpenImageIO's own messages say only "Could not open").
std::string create_problem(const fs::path& tmp, const fs::path& shown, const char* what) {
    const fs::path folder = shown.parent_path().empty() ? fs::path(".") : shown.parent_path();
    struct stat st {};
    if (::stat(folder.c_str(), &st) != 0)
        return fmt::format(
            "{}: cannot write the {}: the folder {} {}", shown.string(), what, folder.string(),
            errno == ENOENT ? std::string("does not exist")
                            : std::string("cannot be read: ") + std::strerror(errno));
    if (!S_ISDIR(st.st_mode))
        return fmt::format("{}: cannot write the {}: {} is not a folder", shown.string(), what,
                           folder.string());
    const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0644);
    if (fd < 0)
        return fmt::format("{}: cannot write the {}: cannot create a file in the folder {}: {}",
                           shown.string(), what, folder.string(), std::strerror(errno));
    ::close(fd);
    ::unlink(tmp.c_str());
    return {};
}

// Writes to `tmp`; errors name `shown`, the file the caller asked for.
std::string write_pixels(const fs::path& tmp, const fs::path& shown, const OIIO::ImageSpec& spec,
                         const void* data) {
    if (auto e = create_problem(tmp, shown, "image"); !e.empty()) return e;
    auto out = OIIO::ImageOutput::create(tmp.string());
    if (!out)
        return fmt::format("{}: cannot create an image writer: {}", shown.string(),
                           OIIO::geterror());
    errno = 0;
    if (!out->open(tmp.string(), spec) || !out->write_image(spec.format, data) || !out->close()) {
        const int saved = errno;
        const std::string why = write_reason(out->geterror(), saved);
        const std::string sys = system_reason(saved);
        return fmt::format("{}: cannot write the image{}: {}", shown.string(),
                           why == std::strerror(saved) ? "" : sys, why);
    }
    return {};
}

// Writes every (temp, final) pair, then moves them all into place; cleans up on any failure.
//
// The commit renames the files in the reverse order of add(): the first file added (OUT.exr,
// the one callers look for) is moved last, so once it is new, every other file of the batch
// (OUT.aux.exr, the preview) is new too. A final name that is a folder is refused before
// anything moves. A file that replaces an old one is swapped with it
// (renameat2(RENAME_EXCHANGE)), so the old file sits at the temporary name until the end:
// if a later rename fails, the earlier ones are swapped back (or, for a file that had no old
// version, moved away again) and no old file is left replaced. The renames run under
// cleanup::commit_lock(), so SIGINT/SIGTERM cannot stop the process between two of them.
// Only SIGKILL or a crash in that window (a few system calls) can leave a half commit, and
// then the one file that is new is never OUT.exr alone. Filesystems without RENAME_EXCHANGE
// fall back to a plain rename, which cannot be undone.
class AtomicBatch {
  public:
    ~AtomicBatch() {
        std::error_code ec;
        for (auto& [tmp, final] : files_) {
            fs::remove(tmp, ec);
            cleanup::remove_temp(tmp);
        }
    }
    fs::path add(const fs::path& final) {
        files_.emplace_back(temp_name(final), final);
        cleanup::add_temp(files_.back().first);
        return files_.back().first;
    }
    std::string commit() {
        auto lock = cleanup::commit_lock();
        for (auto& [tmp, final] : files_) {
            struct stat st {};
            if (::stat(final.c_str(), &st) == 0 && S_ISDIR(st.st_mode))
                return fmt::format("{}: is a folder; cannot replace it with the file",
                                   final.string());
            // A device, FIFO or socket is never replaced by a rename (as root, "--heatmap
            // /dev/full" would have put a PNG where the device was).
            if (::lstat(final.c_str(), &st) == 0 && !S_ISREG(st.st_mode) && !S_ISLNK(st.st_mode))
                return fmt::format(
                    "{}: cannot write the file: it is {}; expected a regular file or a new name",
                    final.string(),
                    S_ISFIFO(st.st_mode)   ? "a FIFO"
                    : S_ISCHR(st.st_mode)  ? "a character device"
                    : S_ISBLK(st.st_mode)  ? "a block device"
                    : S_ISSOCK(st.st_mode) ? "a socket"
                                           : "a special file");
        }
        struct Moved {
            const fs::path* tmp;
            const fs::path* final;
            bool swapped;  // the old file is now at *tmp
        };
        std::vector<Moved> moved;
        auto undo = [&] {
            for (auto it = moved.rbegin(); it != moved.rend(); ++it) {
                if (it->swapped)
                    ::renameat2(AT_FDCWD, it->tmp->c_str(), AT_FDCWD, it->final->c_str(),
                                RENAME_EXCHANGE);
                else
                    ::rename(it->final->c_str(), it->tmp->c_str());
            }
        };
        for (auto it = files_.rbegin(); it != files_.rend(); ++it) {
            const fs::path& tmp = it->first;
            const fs::path& final = it->second;
            struct stat st {};
            bool swapped = false;
            int rc = -1;
            if (::lstat(final.c_str(), &st) == 0) {
                rc = ::renameat2(AT_FDCWD, tmp.c_str(), AT_FDCWD, final.c_str(), RENAME_EXCHANGE);
                swapped = rc == 0;
                if (rc != 0 && (errno == EINVAL || errno == ENOSYS || errno == EOPNOTSUPP))
                    rc = ::rename(tmp.c_str(), final.c_str());
            } else {
                rc = ::rename(tmp.c_str(), final.c_str());
            }
            if (rc != 0) {
                const int e = errno;
                undo();
                return fmt::format("{}: cannot move the finished file into place: {}",
                                   final.string(), std::strerror(e));
            }
            moved.push_back({&tmp, &final, swapped});
        }
        // Committed: what the temporary names hold now is the old files (or nothing).
        std::error_code ec;
        for (auto& [tmp, final] : files_) {
            fs::remove(tmp, ec);
            cleanup::remove_temp(tmp);
        }
        files_.clear();
        return {};
    }

  private:
    std::vector<std::pair<fs::path, fs::path>> files_;
};

std::string write_new_file(const fs::path& tmp, const fs::path& shown, const std::string& text);

// sRGB-encoded 8-bit preview of linear RGB (clipped to [0, 1] by the encoding).
std::string write_png(const fs::path& tmp, const fs::path& shown, int width, int height,
                      const float* rgb) {
    if (auto e = create_problem(tmp, shown, "preview"); !e.empty()) return e;
    OIIO::ImageSpec spec(width, height, 3, OIIO::TypeDesc::FLOAT);
    OIIO::ImageBuf linear(spec, const_cast<float*>(rgb));
    OIIO::ImageBuf srgb = OIIO::ImageBufAlgo::colorconvert(linear, "linear", "sRGB");
    if (srgb.has_error())
        return fmt::format("{}: sRGB conversion failed: {}", shown.string(), srgb.geterror());
    srgb.set_write_format(OIIO::TypeDesc::UINT8);
    // Encoded in memory, then written by write_new_file, which checks every write(): the PNG
    // writer does not see a failed fwrite, and a preview cut short by a full disk or a file
    // size limit was left truncated with no error at all.
    std::vector<unsigned char> bytes;
    OIIO::Filesystem::IOVecOutput memory(bytes);
    srgb.set_write_ioproxy(&memory);
    errno = 0;
    if (!srgb.write(tmp.string(), OIIO::TypeUnknown, "png")) {
        const int saved = errno;
        return fmt::format("{}: cannot write the preview: {}", shown.string(),
                           write_reason(srgb.geterror(), saved));
    }
    return write_new_file(tmp, shown,
                          std::string(reinterpret_cast<const char*>(bytes.data()), bytes.size()));
}

}  // namespace

std::string write_render(const RgbImage& img, const AuxImage& aux, const WriteRequest& req) {
    AtomicBatch batch;
    {
        OIIO::ImageSpec spec(img.width, img.height, 3, OIIO::TypeDesc::FLOAT);
        spec.channelnames = {"R", "G", "B"};
        spec.attribute("compression", "zip");
        if (auto e = write_pixels(batch.add(req.exr), req.exr, spec, img.rgb.data()); !e.empty())
            return e;
    }
    if (req.aux) {
        if (aux.width != img.width || aux.height != img.height)
            return fmt::format("{}: the aux image is {}x{}, the image {}x{}",
                               aux_path_for(req.exr).string(), aux.width, aux.height, img.width,
                               img.height);
        const int nc = aux.shadow_channels;
        const bool has_mixed = !aux.mixed.empty();
        const int channels = 2 + nc + (has_mixed ? 1 : 0);
        OIIO::ImageSpec spec(img.width, img.height, channels, OIIO::TypeDesc::UINT);
        spec.channelnames = {"id", "face"};
        for (int c = 0; c < nc; ++c) spec.channelnames.push_back(fmt::format("shadow{}", c));
        if (has_mixed) spec.channelnames.push_back("mixed");
        spec.attribute("compression", "zip");
        const size_t npix = size_t(img.width) * size_t(img.height);
        std::vector<uint32_t> data(npix * size_t(channels));
        for (size_t p = 0; p < npix; ++p) {
            uint32_t* d = &data[p * size_t(channels)];
            d[0] = aux.id[p];
            d[1] = aux.face[p];
            for (int c = 0; c < nc; ++c) d[2 + c] = aux.shadow[p * size_t(nc) + size_t(c)];
            if (has_mixed) d[2 + nc] = aux.mixed[p];
        }
        if (auto e = write_pixels(batch.add(aux_path_for(req.exr)), aux_path_for(req.exr), spec,
                                  data.data());
            !e.empty())
            return e;
    }
    if (!req.png_preview.empty())
        if (auto e = write_png(batch.add(req.png_preview), req.png_preview, img.width, img.height,
                               img.rgb.data());
            !e.empty())
            return e;
    return batch.commit();
}

std::string write_png_preview(const fs::path& path, const RgbImage& image) {
    AtomicBatch batch;
    if (auto e = write_png(batch.add(path), path, image.width, image.height, image.rgb.data());
        !e.empty())
        return e;
    return batch.commit();
}

namespace {

// `text` into a new file `tmp`; errors name `shown` and the system's reason.
std::string write_new_file(const fs::path& tmp, const fs::path& shown, const std::string& text) {
    const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0644);
    if (fd < 0)
        return fmt::format("{}: cannot create the file {}: {}", shown.string(), tmp.string(),
                           std::strerror(errno));
    size_t done = 0;
    while (done < text.size()) {
        const ssize_t n = ::write(fd, text.data() + done, text.size() - done);
        if (n < 0 && errno == EINTR) continue;
        if (n <= 0) {
            const int e = n < 0 ? errno : EIO;
            ::close(fd);
            return fmt::format("{}: cannot write the file: {}", shown.string(), std::strerror(e));
        }
        done += size_t(n);
    }
    if (::close(fd) != 0)
        return fmt::format("{}: cannot write the file: {}", shown.string(), std::strerror(errno));
    return {};
}

}  // namespace

std::string write_text_atomically(const fs::path& path, const std::string& text) {
    return write_texts_atomically({{path, text}});
}

std::string write_texts_atomically(
    const std::vector<std::pair<std::filesystem::path, std::string>>& files) {
    AtomicBatch batch;
    for (const auto& [path, text] : files)
        if (auto e = write_new_file(batch.add(path), path, text); !e.empty()) return e;
    return batch.commit();
}

std::string write_report_pair(const fs::path& data, const std::string& data_text,
                              const fs::path& page, const std::string& page_html,
                              const std::vector<std::pair<fs::path, std::string>>& with) {
    const std::string placeholder = fmt::format(
        "<!doctype html><html lang=en><head><meta charset=utf-8>"
        "<meta name=shadeval-generation content=incomplete><title>shadeval: report being "
        "written</title></head><body><h1>This report is being written</h1><p>Or the run that "
        "was writing it was interrupted. {} beside this page may belong to a newer run than "
        "the page that was here; run the command again for a whole report.</p></body></html>\n",
        html_escape(data.filename().string()));
    AtomicBatch hold, pair;
    if (auto e = write_new_file(hold.add(page), page, placeholder); !e.empty()) return e;
    // The batch moves the last of its list first: `with`, the data file, then the page.
    if (auto e = write_new_file(pair.add(page), page, page_html); !e.empty()) return e;
    if (auto e = write_new_file(pair.add(data), data, data_text); !e.empty()) return e;
    for (const auto& [path, text] : with)
        if (auto e = write_new_file(pair.add(path), path, text); !e.empty()) return e;
    if (auto e = hold.commit(); !e.empty()) return e;
    return pair.commit();
}

std::string check_image_file(const fs::path& path) {
    struct stat st {};
    if (::stat(path.c_str(), &st) != 0)
        return fmt::format("{}: cannot read the image: {}", path.string(), std::strerror(errno));
    if (S_ISREG(st.st_mode)) return {};
    const char* what = S_ISDIR(st.st_mode)    ? "a folder"
                       : S_ISFIFO(st.st_mode) ? "a FIFO"
                       : S_ISCHR(st.st_mode)  ? "a character device"
                       : S_ISBLK(st.st_mode)  ? "a block device"
                       : S_ISSOCK(st.st_mode) ? "a socket"
                                              : "not a regular file";
    return fmt::format("{}: cannot read the image: it is {}; expected a regular file",
                       path.string(), what);
}

std::string read_rgb(const fs::path& path, RgbImage& out) {
    if (auto e = check_image_file(path); !e.empty()) return e;
    auto in = OIIO::ImageInput::open(path.string());
    if (!in) return fmt::format("{}: cannot read the image: {}", path.string(), OIIO::geterror());
    const OIIO::ImageSpec& spec = in->spec();
    if (spec.nchannels < 3)
        return fmt::format("{}: expected at least 3 channels (R, G, B), got {}", path.string(),
                           spec.nchannels);
    // The header's size is allocated below: a few bytes must not ask for gigabytes.
    if (spec.width < 1 || spec.height < 1 || spec.width > kMaxImageSide ||
        spec.height > kMaxImageSide)
        return fmt::format("{}: the image is {}x{}; expected 1 to {} pixels a side", path.string(),
                           spec.width, spec.height, kMaxImageSide);
    if (int64_t(spec.width) * spec.height > kMaxPixels)
        return fmt::format(
            "{}: the image is {} x {} = {} pixels, over the limit of {} (e.g. 4096 "
            "x 4096)",
            path.string(), spec.width, spec.height, int64_t(spec.width) * spec.height, kMaxPixels);
    // The first three channels are compared as R, G, B: an image of other channels (X, Y, Z;
    // depth) or of several parts would compare something else, and pass.
    for (int c = 0; c < 3; ++c) {
        const std::string name = spec.channel_name(c);
        const size_t dot = name.rfind('.');
        const std::string last = dot == std::string::npos ? name : name.substr(dot + 1);
        if (last.size() != 1 || std::toupper(static_cast<unsigned char>(last[0])) != "RGB"[c])
            return fmt::format("{}: channel {} is '{}'; expected R, G and B as the first three",
                               path.string(), c + 1, name);
    }
    if (spec.deep) return fmt::format("{}: a deep image; expected flat R, G, B", path.string());
    if (in->seek_subimage(1, 0))
        return fmt::format("{}: holds more than one image (parts or subimages); expected one",
                           path.string());
    if (!in->seek_subimage(0, 0))
        return fmt::format("{}: cannot read the image: {}", path.string(), in->geterror());
    // OpenImageIO's PNM reader (PFM too) fills what a truncated binary file lacks instead of
    // failing: its raster must be all there (P5, P6, PF, Pf: width x height x channels
    // values of the header's type).
    if (std::string(in->format_name()) == "pnm" && binary_pnm_magic(path)) {
        std::error_code ec;
        const auto bytes = fs::file_size(path, ec);
        const uint64_t need = uint64_t(spec.width) * uint64_t(spec.height) *
                              uint64_t(spec.nchannels) * uint64_t(spec.format.size());
        if (ec || bytes < need)
            return fmt::format("{}: truncated: {} bytes, the header's {}x{}x{} floats need {}",
                               path.string(), ec ? 0 : uint64_t(bytes), spec.width, spec.height,
                               spec.nchannels, need);
    }
    out.width = spec.width;
    out.height = spec.height;
    out.rgb.assign(size_t(spec.width) * size_t(spec.height) * 3, 0.0f);
    if (auto e = read_pixels_as(*in, 3, OIIO::TypeDesc::FLOAT, out.rgb.data()); !e.empty())
        return fmt::format("{}: cannot read the pixels: {}", path.string(), e);
    return {};
}

std::string write_rgb_exr(const fs::path& path, const RgbImage& image) {
    AtomicBatch batch;
    OIIO::ImageSpec spec(image.width, image.height, 3, OIIO::TypeDesc::FLOAT);
    spec.channelnames = {"R", "G", "B"};
    spec.attribute("compression", "zip");
    if (auto e = write_pixels(batch.add(path), path, spec, image.rgb.data()); !e.empty()) return e;
    return batch.commit();
}

}  // namespace shadeval
