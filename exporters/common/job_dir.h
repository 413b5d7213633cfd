// The folder an external render works in, the same for POV-Ray and Blender: `--keep DIR`
// (kept afterwards) or a fresh temporary folder (removed afterwards, also when shadeval is
// interrupted: core/cleanup.h). One rule for both renderers:
//
// - --keep DIR is created if missing and must then be an empty folder: a folder that holds
//   anything could hold an earlier run's images, taken for this run's when the renderer
//   writes nothing (core/process.h prepare_keep_dir). Nothing in a refused folder is touched.
// - Without --keep: TMPDIR/shadeval-<renderer>-<pid>-XXXXXX (core/cleanup.h make_temp_dir).
// - Either way the path is absolute, since the renderer runs inside it and is handed paths
//   in it (a relative TMPDIR or --keep would otherwise name the wrong place from there).
// - Every failure of the folder itself, making it or writing the exported files into it, is
//   exit 2 (kJobDirExit, an input error: the user's --keep or TMPDIR), named with the path
//   and the reason; what the renderer does in it afterwards is exit 3.
// - Before each renderer run the files it is to write are removed (remove_outputs), so a
//   retry in the same folder never reads the previous attempt's image or log.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "core/exit_codes.h"

namespace shadeval {

// The exit code of every JobDir error (and of a failure to write the exported files).
inline constexpr int kJobDirExit = kExitUsageOrInput;

class JobDir {
  public:
    JobDir() = default;
    JobDir(const JobDir&) = delete;
    JobDir& operator=(const JobDir&) = delete;
    ~JobDir();

    // `keep`: the --keep folder, or empty for a temporary folder named after `renderer`
    // ("povray", "blender"). Returns "" or the error (exit kJobDirExit): "--keep DIR: not a
    // folder", "--keep DIR: the folder is not empty (it holds X); ...", "cannot create a
    // temporary folder: TMPDIR=...: REASON", ...
    std::string open(const std::filesystem::path& keep, const std::string& renderer);

    const std::filesystem::path& path() const { return path_; }
    bool kept() const { return !path_.empty() && !remove_; }

    // Removes `names` (files in the folder) if present; "" or the error naming the first one
    // that is still there.
    std::string remove_outputs(const std::vector<std::string>& names) const;

  private:
    std::filesystem::path path_;
    bool remove_ = false;
};

// A renderer's own temporary folder inside its job folder, `JOB/tmp` (created), as the
// environment entry "TMPDIR=JOB/tmp" to start it with: what it leaves there when it is
// killed (Blender's blender_XXXXXX session folder) goes with the job folder. "" or the error
// naming the folder (exit kJobDirExit).
// `shadeval export` into a folder that holds an earlier export of the same scene: the files
// that export made shadeval or the renderer write there and the new one will not replace
// (POV-Ray's pass images, named in the earlier NAME.shadeval.json; Blender's NAME.blend beside
// a NAME.py that shadeval wrote) would look current, so they are removed first. `names` are
// plain file names in `dir`; anything else (a path, a folder) is left alone. "" or the error
// naming the first file that could not be removed.
std::string remove_earlier_export_files(const std::filesystem::path& dir,
                                        const std::vector<std::string>& names);

std::string job_tmpdir(const std::filesystem::path& job, std::string& env_entry);

}  // namespace shadeval
