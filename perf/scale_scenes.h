// The scale sweep's scenes (perf/scale_sweep.cpp): ordinary shadeval-scene/1 files (and OBJ
// meshes beside them) that grow in one dimension, generated deterministically (our own
// fixed-seed integer generator, no <random> distribution, whose output differs between
// standard libraries), so that every machine writes the same bytes.
//
//   crowd N  N bounded objects, about 5 spheres per box, of varied sizes and six materials
//            (Phong and Blinn, four of them specular), on a ground plane in a jittered grid;
//            a perspective camera frames the whole crowd from above at an angle; a point and
//            a directional light, both casting shadows (one POV-Ray pass); 480 x 360, 1 spp.
//   mesh N   a smooth closed mesh of about N triangles with shared vertices and per-vertex
//            normals in the OBJ: a bumpy torus, tilted, so that it shadows itself and the
//            ground plane below it; the same two lights; 640 x 480, 1 spp. The surface is the
//            same at every N, only tessellated finer.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

namespace shadeval::perf {

// SplitMix64 (Steele, Lea and Flood 2014): a fixed sequence of 64-bit integers per seed, and
// doubles made from their top 53 bits, so the scenes are the same with every compiler.
class SplitMix64 {
  public:
    explicit SplitMix64(uint64_t seed) : state_(seed) {}
    uint64_t next();
    double uniform();                      // [0, 1)
    double uniform(double lo, double hi);  // [lo, hi)
    uint32_t below(uint32_t n);            // [0, n), n > 0

  private:
    uint64_t state_;
};

enum class ScaleKind { Crowd, Mesh };

struct ScalePoint {
    ScaleKind kind = ScaleKind::Crowd;
    long n = 0;  // objects (crowd) or triangles asked for (mesh)
};

const char* kind_name(ScaleKind kind);
// "crowd-1000", "mesh-100000": the scene's name and its files' stem.
std::string point_name(const ScalePoint& p);

// crowd 10, 100, 1000, 10000, 100000; mesh 1e3, 1e4, 1e5, 1e6.
std::vector<ScalePoint> default_points();

// "crowd:1000,mesh:1e5" (N a positive integer, also written 1e5; crowd 1..10^6 objects, mesh
// 8..10^7 triangles) into `out`; "" or what is wrong.
std::string parse_points(std::string_view text, std::vector<ScalePoint>& out);

// What write_scene wrote.
struct ScaleScene {
    ScalePoint point;
    std::string name;
    std::filesystem::path json;  // DIR/NAME.json
    std::filesystem::path obj;   // DIR/NAME.obj (mesh only)
    int width = 0, height = 0;
    long spheres = 0, boxes = 0, planes = 0;
    long triangles = 0, vertices = 0;  // mesh only
};

// Writes DIR/NAME.json (and DIR/NAME.obj for a mesh) for `p`, the image size multiplied by
// `scale` (rounded, at least 1 pixel), creating DIR; "" or the error.
std::string write_scene(const ScalePoint& p, const std::filesystem::path& dir, double scale,
                        ScaleScene& out);

}  // namespace shadeval::perf
