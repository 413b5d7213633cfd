// One Blender process for many renders: `shadeval validate` (and `stress`) start Blender once
// per run and hand it every scene as a job, instead of paying Blender's start-up (about 1.5 s
// here) per scene. Blender runs the exporter's script as a job server (shadeval_blender.py
// --serve): one JSON line per job on its stdin, one JSON answer line on its fd 3; each job
// starts from Blender's factory state, so no job's settings reach the next one.
//
// The reliability rules of a one-shot render hold per job: a timeout per job (Blender is
// killed with its process group and started again for the next job); a Blender that exits
// or crashes fails the job it was running with "blender exited N: <log tail>" (or "was
// killed by signal N"), the log tail being what it printed during that job; an image is
// read back and checked as in the one-shot path (exporters/common/readback.h). Blender dies
// with shadeval, and its temporary folder (scripts, scene files, images, the log) goes when
// the server is destroyed or shadeval is interrupted (core/cleanup.h).
#pragma once

#include <filesystem>
#include <mutex>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "core/image.h"
#include "core/process.h"
#include "exporters/common/job_dir.h"

namespace shadeval {

struct BlenderJob {
    std::string name;                // the scene's name (file names, messages)
    nlohmann::json scene;            // blender::scene_json
    std::vector<std::string> args;   // the script's arguments but --output
    int width = 0, height = 0;       // of the image expected back
    double timeout_seconds = 600.0;  // for this job (the first also covers Blender's start)
};

struct BlenderJobResult {
    int exit_code = 0;  // core/exit_codes.h
    std::string error;
    RgbImage image;
    double render_seconds = 0.0;  // Cycles' own, as the script measured it
};

class BlenderServer {
  public:
    BlenderServer() = default;
    BlenderServer(const BlenderServer&) = delete;
    BlenderServer& operator=(const BlenderServer&) = delete;
    ~BlenderServer();  // stops Blender, removes the folder

    // Renders one job with Blender `program` at `threads` (0: all cores), starting it first
    // when it is not running (or ran with another program or thread count). Thread-safe:
    // jobs from several threads run one after the other.
    BlenderJobResult render(const std::string& program, int threads, const BlenderJob& job);

    // How many Blender processes it has started so far (for the tests and the progress).
    int starts() const { return starts_; }

  private:
    std::string start(const std::string& program, int threads, int& exit_code);
    std::mutex mutex_;
    JobDir dir_;
    ServerProcess process_;
    std::string program_;
    int threads_ = -1;
    int next_id_ = 1;
    int starts_ = 0;
};

}  // namespace shadeval
