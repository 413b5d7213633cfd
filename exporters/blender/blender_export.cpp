// Scene -> the data the Blender script builds from, and the standalone script itself.
#include "exporters/blender/blender_export.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <fstream>
#include <string>
#include <system_error>

#include <glm/geometric.hpp>

#include "core/image_io.h"
#include "exporters/common/external.h"
#include "exporters/common/job_dir.h"
#include "exporters/common/translation_record.h"

namespace shadeval::blender {

namespace {

using nlohmann::json;

json vec(const dvec3& v) {
    return json::array({v.x, v.y, v.z});
}

// Flat arrays: what the script hands to Blender's foreach_set without a Python loop.
struct FlatMesh {
    std::vector<double> positions;    // x, y, z per vertex, relative to the eye
    std::vector<uint32_t> triangles;  // three vertex indices per triangle

    uint32_t add(const dvec3& p) {
        positions.insert(positions.end(), {p.x, p.y, p.z});
        return uint32_t(positions.size() / 3 - 1);
    }
    void triangle(uint32_t a, uint32_t b, uint32_t c) {
        triangles.insert(triangles.end(), {a, b, c});
    }
};

json mesh_json(const FlatMesh& m, int material) {
    return {{"type", "mesh"},
            {"smooth", false},
            {"positions", m.positions},
            {"triangles", m.triangles},
            {"material", material}};
}

// An infinite plane as concentric square rings around the point nearest the eye, each twice
// the size of the last, out to far beyond the horizon's last pixel: triangles stay small
// where they are seen close (a hit point's error grows with its triangle), and the horizon
// stays where the infinite plane has it. An axis-aligned plane uses exact axes, so its
// constant coordinate is the same float for every vertex.
FlatMesh plane_rings(const Plane& plane, const dvec3& eye) {
    const dvec3 n = plane.normal;
    const double offset = glm::dot(plane.point - eye, n);  // signed distance eye -> plane
    const dvec3 foot = offset * n;
    const int axis = std::abs(n.x) == 1.0   ? 0
                     : std::abs(n.y) == 1.0 ? 1
                     : std::abs(n.z) == 1.0 ? 2
                                            : -1;
    dvec3 a;
    if (axis >= 0) {
        a = dvec3(0.0);
        a[(axis + 1) % 3] = 1.0;
    } else {
        const dvec3 helper = std::abs(n.x) < 0.9 ? dvec3(1, 0, 0) : dvec3(0, 1, 0);
        a = glm::normalize(glm::cross(helper, n));
    }
    const dvec3 b = glm::cross(n, a);  // a x b = n: corners below run counter-clockwise
    auto corner = [&](int i, double s) {
        static constexpr std::array<std::array<double, 2>, 4> kSigns{
            {{-1, -1}, {1, -1}, {1, 1}, {-1, 1}}};
        dvec3 p = foot + s * (kSigns[size_t(i)][0] * a + kSigns[size_t(i)][1] * b);
        if (axis >= 0) p[axis] = foot[axis];
        return p;
    };
    const double h = std::max(std::abs(offset), 1e-3);
    const double reach = 1e6 * std::max(1.0, h);
    FlatMesh m;
    std::array<uint32_t, 4> inner{};
    for (int i = 0; i < 4; ++i) inner[size_t(i)] = m.add(corner(i, h));
    m.triangle(inner[0], inner[1], inner[2]);
    m.triangle(inner[0], inner[2], inner[3]);
    for (double s = h; s < reach; s *= 2.0) {
        std::array<uint32_t, 4> outer{};
        for (int i = 0; i < 4; ++i) outer[size_t(i)] = m.add(corner(i, 2.0 * s));
        for (size_t i = 0; i < 4; ++i) {
            const size_t j = (i + 1) % 4;
            m.triangle(outer[i], outer[j], inner[j]);
            m.triangle(outer[i], inner[j], inner[i]);
        }
        inner = outer;
    }
    return m;
}

// Twelve triangles, each facet normal (v1 - v0) x (v2 - v0) pointing out of the box.
FlatMesh box_mesh(const Box& box, const dvec3& eye) {
    const dvec3 lo = box.min - eye, hi = box.max - eye, centre = 0.5 * (lo + hi);
    FlatMesh m;
    for (int c = 0; c < 8; ++c)
        m.add({c & 1 ? hi.x : lo.x, c & 2 ? hi.y : lo.y, c & 4 ? hi.z : lo.z});
    auto p = [&](uint32_t i) {
        return dvec3(m.positions[3 * i], m.positions[3 * i + 1], m.positions[3 * i + 2]);
    };
    // Each face: its four corners (bit masks) in cyclic order.
    static constexpr std::array<std::array<uint32_t, 4>, 6> kFaces{
        {{0, 2, 6, 4}, {1, 3, 7, 5}, {0, 1, 5, 4}, {2, 3, 7, 6}, {0, 1, 3, 2}, {4, 5, 7, 6}}};
    for (auto f : kFaces) {
        const dvec3 normal = glm::cross(p(f[1]) - p(f[0]), p(f[2]) - p(f[0]));
        if (glm::dot(normal, p(f[0]) - centre) < 0.0) std::swap(f[1], f[3]);
        m.triangle(f[0], f[1], f[2]);
        m.triangle(f[0], f[2], f[3]);
    }
    return m;
}

json triangle_mesh_json(const Mesh& mesh, int material, const dvec3& eye) {
    FlatMesh m;
    for (const dvec3& p : mesh.positions) m.add(p - eye);
    for (const auto& t : mesh.triangles) m.triangle(t[0], t[1], t[2]);
    json j = mesh_json(m, material);
    j["smooth"] = mesh.smooth;
    if (mesh.smooth) {
        // One normal per triangle corner, in triangle order: Blender's CORNER domain.
        std::vector<double> corner;
        corner.reserve(mesh.normal_indices.size() * 9);
        for (const auto& t : mesh.normal_indices)
            for (uint32_t i : t) {
                const dvec3& n = mesh.normals[i];
                corner.insert(corner.end(), {n.x, n.y, n.z});
            }
        j["corner_normals"] = std::move(corner);
    }
    return j;
}

json object_json(const Object& object, const Scene& scene) {
    const dvec3 eye = scene.camera.position;
    return std::visit(
        [&](const auto& shape) -> json {
            using T = std::decay_t<decltype(shape)>;
            if constexpr (std::is_same_v<T, Sphere>) {
                return {{"type", "sphere"},
                        {"center", vec(shape.center - eye)},
                        {"radius", shape.radius},
                        {"camera_inside", camera_inside(shape, scene.camera)},
                        {"material", object.material}};
            } else if constexpr (std::is_same_v<T, Plane>) {
                json j = mesh_json(plane_rings(shape, eye), object.material);
                j["kind"] = "plane";
                return j;
            } else if constexpr (std::is_same_v<T, Box>) {
                json j = mesh_json(box_mesh(shape, eye), object.material);
                j["kind"] = "box";
                return j;
            } else {
                return triangle_mesh_json(shape, object.material, eye);
            }
        },
        object.shape);
}

json light_json(const Light& light, const Camera& camera) {
    const dvec3 eye = camera.position;
    json j = {{"radiance", vec(light.radiance())}, {"shadows", light.shadows}};
    if (light.type == LightType::Directional) {
        j["type"] = "directional";
        j["direction"] = vec(light.direction);
    } else {
        j["type"] = "point";
        j["position"] = vec(light.position - eye);
        j["falloff"] = light.falloff == Falloff::None ? "none" : "inverse_square";
        // Physical mode has only inverse-square point lights: it matches falloff none here.
        j["reference_distance"] = glm::length(light.position - camera.look_at);
    }
    return j;
}

json material_json(const Material& m) {
    return {{"name", m.name},
            {"color", vec(m.color)},
            {"ka", m.ka},
            {"kd", m.kd},
            {"ks", m.ks},
            {"shininess", m.shininess},
            {"specular", m.specular == SpecularModel::Phong ? "phong" : "blinn"},
            {"fresnel", fresnel_name(m.fresnel)},
            {"ior", m.ior}};
}

constexpr char kBase64[] = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";

}  // namespace

bool camera_inside(const Sphere& s, const Camera& camera) {
    const dvec3 c = s.center - camera.position;
    if (camera.type == CameraType::Perspective) return glm::length(c) < s.radius;
    return std::abs(glm::dot(c, camera.forward())) < s.radius;  // crosses the origin plane
}

json scene_json(const Scene& scene, int k) {
    const Camera& cam = scene.camera;
    json camera = {{"type", cam.type == CameraType::Perspective ? "perspective" : "orthographic"},
                   {"forward", vec(cam.forward())},
                   {"right", vec(cam.right())},
                   {"up", vec(cam.true_up())}};
    if (cam.type == CameraType::Perspective)
        camera["fov_y"] = cam.fov_y;
    else
        camera["height"] = cam.height;
    json j = {{"format", "shadeval-blender/1"},
              {"name", scene.name},
              {"description", scene.description},
              {"eye", vec(cam.position)},
              {"width", scene.image.width},
              {"height", scene.image.height},
              {"k", k},
              {"camera", camera},
              {"background", vec(scene.background)},
              {"ambient", vec(scene.ambient)}};
    j["lights"] = json::array();
    for (const Light& l : scene.lights) j["lights"].push_back(light_json(l, cam));
    j["materials"] = json::array();
    for (const Material& m : scene.materials) j["materials"].push_back(material_json(m));
    j["objects"] = json::array();
    for (const Object& o : scene.objects) j["objects"].push_back(object_json(o, scene));
    return j;
}

std::string base64_encode(const std::string& bytes) {
    std::string out;
    out.reserve((bytes.size() + 2) / 3 * 4);
    size_t i = 0;
    for (; i + 2 < bytes.size(); i += 3) {
        const uint32_t v = uint32_t(uint8_t(bytes[i])) << 16 |
                           uint32_t(uint8_t(bytes[i + 1])) << 8 | uint32_t(uint8_t(bytes[i + 2]));
        for (int s = 18; s >= 0; s -= 6) out += kBase64[(v >> s) & 63];
    }
    if (const size_t rest = bytes.size() - i; rest > 0) {
        uint32_t v = uint32_t(uint8_t(bytes[i])) << 16;
        if (rest == 2) v |= uint32_t(uint8_t(bytes[i + 1])) << 8;
        out += kBase64[(v >> 18) & 63];
        out += kBase64[(v >> 12) & 63];
        out += rest == 2 ? kBase64[(v >> 6) & 63] : '=';
        out += '=';
    }
    return out;
}

std::string base64_decode(const std::string& text) {
    std::string out;
    uint32_t v = 0;
    int bits = 0;
    for (char c : text) {
        const char* p = std::char_traits<char>::find(kBase64, 64, c);
        if (p == nullptr) continue;  // padding (and anything else) carries no bits
        v = v << 6 | uint32_t(p - kBase64);
        bits += 6;
        if (bits >= 8) {
            bits -= 8;
            out += char((v >> bits) & 0xFF);
        }
    }
    return out;
}

std::string script_text(const Scene& scene, int k) {
    std::string script = kScriptTemplate;
    const std::string marker = "@SCENE_BASE64@";
    script.replace(script.find(marker), marker.size(), base64_encode(scene_json(scene, k).dump()));
    return script;
}

std::string server_script_text() {
    std::string script = kScriptTemplate;
    const std::string marker = "@SCENE_BASE64@";
    script.replace(script.find(marker), marker.size(), base64_encode("null"));
    return script;
}

}  // namespace shadeval::blender

namespace shadeval {

// The first line of every script shadeval writes (exporters/blender/shadeval_blender.py).
constexpr const char* kGeneratedLine = "# Generated by shadeval from exporters/blender/";

std::string export_blender(const Scene& scene, const std::filesystem::path& dir) {
    std::error_code ec;
    std::filesystem::create_directories(dir, ec);
    if (ec) return dir.string() + ": cannot create the folder: " + ec.message();
    const auto path = dir / (scene.name + ".py");
    // The script run without --output saves NAME.blend beside itself: after an earlier
    // export's script (shadeval's, by its first line) that file is the old scene's.
    std::string head;
    if (std::ifstream in(path, std::ios::binary);
        in && std::getline(in, head) && head.rfind(kGeneratedLine, 0) == 0)
        if (auto e = remove_earlier_export_files(dir, {scene.name + ".blend"}); !e.empty())
            return e;
    return write_text_atomically(path, blender::script_text(scene, scene.image.k));
}

}  // namespace shadeval
