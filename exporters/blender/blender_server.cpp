#include "exporters/blender/blender_server.h"

#include <fmt/format.h>

#include "core/exit_codes.h"
#include "core/image_io.h"
#include "exporters/blender/blender_export.h"
#include "exporters/common/readback.h"

namespace shadeval {

namespace fs = std::filesystem;
using json = nlohmann::json;

namespace {

BlenderJobResult failed(int code, std::string error) {
    BlenderJobResult r;
    r.exit_code = code;
    r.error = std::move(error);
    return r;
}

}  // namespace

BlenderServer::~BlenderServer() {
    // Ends its input: the script's loop ends and Blender quits; killed if it does not.
    process_.stop(5.0);
}

std::string BlenderServer::start(const std::string& program, int threads, int& exit_code) {
    exit_code = kExitRendererFailed;
    if (dir_.path().empty()) {
        if (auto err = dir_.open({}, "blender"); !err.empty()) {
            exit_code = kJobDirExit;
            return err;
        }
        if (auto err =
                write_text_atomically(dir_.path() / "server.py", blender::server_script_text());
            !err.empty()) {
            exit_code = kJobDirExit;
            return err;
        }
    }
    // As the one-shot render (blender_run.cpp): -t and --python-exit-code before -P.
    const std::vector<std::string> argv = {program,
                                           "-b",
                                           "--factory-startup",
                                           "-noaudio",
                                           "-t",
                                           std::to_string(threads),
                                           "--python-exit-code",
                                           "1",
                                           "-P",
                                           (dir_.path() / "server.py").string(),
                                           "--",
                                           "--serve",
                                           "3"};
    std::string tmp_env;
    if (auto err = job_tmpdir(dir_.path(), tmp_env); !err.empty()) {
        exit_code = kJobDirExit;
        return err;
    }
    const ProcessResult p =
        process_.start(argv, dir_.path(), dir_.path() / "blender.log", {tmp_env});
    if (p.not_found) return fmt::format("--blender {}: not found", program);
    if (!p.start_error.empty()) return fmt::format("--blender {}: {}", program, p.start_error);
    program_ = program;
    threads_ = threads;
    ++starts_;
    return {};
}

BlenderJobResult BlenderServer::render(const std::string& program, int threads,
                                       const BlenderJob& job) {
    std::lock_guard<std::mutex> lock(mutex_);
    if (process_.running() && (program != program_ || threads != threads_)) process_.stop(5.0);
    if (!process_.running()) {
        int code = 0;
        if (auto err = start(program, threads, code); !err.empty()) return failed(code, err);
    }
    const int id = next_id_++;
    const std::string stem = fmt::format("job{}-{}", id, job.name);
    const fs::path scene_file = dir_.path() / (stem + ".json");
    const fs::path exr = dir_.path() / (stem + ".exr");
    if (auto err = write_text_atomically(scene_file, job.scene.dump()); !err.empty())
        return failed(kJobDirExit, err);
    if (auto err = dir_.remove_outputs({exr.filename().string()}); !err.empty())
        return failed(kJobDirExit, err);
    std::vector<std::string> args = {"--output", exr.string()};
    args.insert(args.end(), job.args.begin(), job.args.end());
    const json request = {{"id", id}, {"scene", scene_file.string()}, {"args", args}};

    const fs::path log = dir_.path() / "blender.log";
    std::string line;
    ProcessResult why;
    BlenderJobResult r;
    auto remove_job_files = [&] {
        std::error_code ec;
        fs::remove(scene_file, ec);
        fs::remove(exr, ec);
    };
    if (!process_.request(request.dump(), job.timeout_seconds, line, why)) {
        remove_job_files();
        return failed(kExitRendererFailed, why.describe("blender"));
    }
    const json answer = json::parse(line, nullptr, false);
    const std::string tail = log_tail_since(log, process_.request_log_from());
    const std::string with_log = tail.empty() ? std::string() : ":\n" + tail;
    if (!answer.is_object() || answer.value("id", json()) != json(id)) {
        // Not the protocol: nothing it says can be trusted, so it is ended.
        process_.stop(0.0);
        remove_job_files();
        return failed(kExitRendererFailed,
                      fmt::format("blender answered the job with '{}', expected its answer "
                                  "{{\"id\": {}, ...}}{}",
                                  line.substr(0, 200), id, with_log));
    }
    if (answer.value("ok", false) != true) {
        remove_job_files();
        const json& e = answer.contains("error") ? answer["error"] : json("no reason given");
        return failed(kExitRendererFailed,
                      fmt::format("blender could not render {}: {}{}", job.name,
                                  e.is_string() ? e.get<std::string>() : e.dump(), with_log));
    }
    // An answer proves nothing: the image must be there, whole, of the size and finite.
    if (auto err = read_render_back(exr, job.width, job.height, r.image); !err.empty()) {
        remove_job_files();
        return failed(kExitRendererFailed, "blender answered but " + err + with_log);
    }
    remove_job_files();
    if (answer.contains("render_seconds") && answer["render_seconds"].is_number())
        r.render_seconds = answer["render_seconds"].get<double>();
    return r;
}

}  // namespace shadeval
