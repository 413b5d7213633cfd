// `shadeval validate --shard K/N`: the (scene x renderer) jobs of a run split into N parts
// that separate processes (CI matrix jobs, Slurm array tasks, machines) run on their own and
// `shadeval merge` joins into the one report the whole run would have written.
//
// The split is a pure function of the inputs (the scene files, as given and by content, and
// the renderers), so every shard computes the same plan without talking to the others. It is
// balanced by a predicted cost (predicted_cost), not by times measured in the cache: shards
// start at different moments while others fill the cache, and a plan that read it would
// differ between them, losing or doubling jobs. The plan's hash goes into each part, so that
// merge can tell parts of different plans apart.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "core/renderer_id.h"
#include "scene/scene.h"

namespace shadeval {

// "K/N" with 0 <= K < N (K 0-based, as Slurm's SLURM_ARRAY_TASK_ID and a matrix index are):
// "" or the message ("--shard must be K/N with 0 <= K < N, got 3/3").
std::string parse_shard(const std::string& text, int& k, int& n);

// Predicted seconds of one job on this kind of machine: the renderer's start-up plus its
// work, pixels x samples per pixel x (1 + lights) at a per-renderer rate. An external job
// also counts the reference it compares against (it renders it when no shard has yet).
// `scene` null (it does not load): a nominal small cost (the job only reports the error).
double predicted_cost(const Scene* scene, RendererId id);

struct ShardJob {
    size_t scene = 0;  // index into the run's scene files
    RendererId renderer = RendererId::Reference;
    double cost = 0.0;  // predicted_cost
    int shard = 0;
};

struct ShardPlan {
    int n = 1;
    std::vector<ShardJob> jobs;  // scene-major, renderers in run order (the reference first)
    std::vector<double> load;    // predicted seconds per shard
    std::string hash;            // of the files, renderers and the assignment
};

// Longest-processing-time first: jobs by falling cost (ties by position) each to the shard
// with the least predicted load so far (ties: the lowest K). `scenes[i]` may be null.
ShardPlan plan_shards(const std::vector<std::filesystem::path>& files,
                      const std::vector<const Scene*>& scenes,
                      const std::vector<RendererId>& renderers, int n);

}  // namespace shadeval
