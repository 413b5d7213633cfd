#include "scene/loader.h"

#include <algorithm>
#include <array>
#include <cctype>
#include <cmath>
#include <fstream>
#include <initializer_list>
#include <map>
#include <span>
#include <sstream>
#include <string_view>
#include <type_traits>
#include <unordered_set>

#include <fmt/format.h>
#include <fmt/ranges.h>
#include <glm/geometric.hpp>
#include <glm/mat3x3.hpp>
#include <glm/matrix.hpp>

#include "core/input_file.h"
#include "scene/obj.h"

namespace shadeval {

namespace fs = std::filesystem;
using json = nlohmann::json;

glm::dmat3 linear_part(const MeshTransform& t) {
    auto rad = [](double deg) { return deg * (3.14159265358979323846 / 180.0); };
    const double cx = std::cos(rad(t.rotate_deg.x)), sx = std::sin(rad(t.rotate_deg.x));
    const double cy = std::cos(rad(t.rotate_deg.y)), sy = std::sin(rad(t.rotate_deg.y));
    const double cz = std::cos(rad(t.rotate_deg.z)), sz = std::sin(rad(t.rotate_deg.z));
    // glm::dmat3 is column-major: dmat3(col0, col1, col2). Written here row by row, transposed.
    const glm::dmat3 rx = glm::transpose(glm::dmat3(1, 0, 0, 0, cx, -sx, 0, sx, cx));
    const glm::dmat3 ry = glm::transpose(glm::dmat3(cy, 0, sy, 0, 1, 0, -sy, 0, cy));
    const glm::dmat3 rz = glm::transpose(glm::dmat3(cz, -sz, 0, sz, cz, 0, 0, 0, 1));
    const glm::dmat3 s(t.scale.x, 0, 0, 0, t.scale.y, 0, 0, 0, t.scale.z);
    return rz * ry * rx * s;
}

namespace {

// The keys each kind of thing accepts (accepted_keys() hands them to the docs test).
constexpr std::array<std::string_view, 11> kRootKeys = {
    "format",  "name",   "description", "image",   "camera",    "background",
    "ambient", "lights", "materials",   "objects", "validation"};
constexpr std::array<std::string_view, 3> kImageKeys = {"width", "height", "samples_per_pixel"};
constexpr std::array<std::string_view, 5> kPerspectiveKeys = {"type", "position", "look_at", "up",
                                                              "fov_y"};
constexpr std::array<std::string_view, 5> kOrthographicKeys = {"type", "position", "look_at", "up",
                                                               "height"};
constexpr std::array<std::string_view, 5> kDirectionalKeys = {"type", "direction", "color",
                                                              "intensity", "shadows"};
constexpr std::array<std::string_view, 6> kPointKeys = {"type",      "position", "color",
                                                        "intensity", "falloff",  "shadows"};
constexpr std::array<std::string_view, 8> kMaterialKeys = {
    "color", "ka", "kd", "ks", "shininess", "specular", "fresnel", "ior"};
constexpr std::array<std::string_view, 4> kSphereKeys = {"type", "material", "center", "radius"};
constexpr std::array<std::string_view, 4> kPlaneKeys = {"type", "material", "point", "normal"};
constexpr std::array<std::string_view, 4> kBoxKeys = {"type", "material", "min", "max"};
constexpr std::array<std::string_view, 8> kMeshKeys = {
    "type", "material", "file", "vertices", "triangles", "normals", "smooth", "transform"};
constexpr std::array<std::string_view, 3> kTransformKeys = {"scale", "rotate", "translate"};

enum class Kind { Sphere, Plane, Box, Mesh };
// The values of each choice.
constexpr std::array<std::pair<std::string_view, CameraType>, 2> kCameraTypes = {
    {{"perspective", CameraType::Perspective}, {"orthographic", CameraType::Orthographic}}};
constexpr std::array<std::pair<std::string_view, LightType>, 2> kLightTypes = {
    {{"directional", LightType::Directional}, {"point", LightType::Point}}};
constexpr std::array<std::pair<std::string_view, Falloff>, 2> kFalloffs = {
    {{"none", Falloff::None}, {"inverse_square", Falloff::InverseSquare}}};
constexpr std::array<std::pair<std::string_view, SpecularModel>, 2> kSpeculars = {
    {{"phong", SpecularModel::Phong}, {"blinn", SpecularModel::Blinn}}};
constexpr std::array<std::pair<std::string_view, FresnelModel>, 3> kFresnels = {
    {{"none", FresnelModel::None},
     {"schlick", FresnelModel::Schlick},
     {"exact", FresnelModel::Exact}}};
constexpr std::array<std::pair<std::string_view, Kind>, 4> kObjectTypes = {
    {{"sphere", Kind::Sphere}, {"plane", Kind::Plane}, {"box", Kind::Box}, {"mesh", Kind::Mesh}}};

// Thrown inside the loader only; load_scene_* turn it into LoadResult::error.
struct LoadFailure {
    std::string message;
};

std::string describe(const json& j) {
    std::string s = j.dump(-1, ' ', false, json::error_handler_t::replace);
    if (s.size() > 60) s = s.substr(0, 57) + "...";
    return s;
}

// A key as a path step: plain when it is a name ("materials.glossy"), else quoted as a JSON
// string in brackets (materials["a\nb"]), so that a message never breaks on a newline or
// a quote of the scene's own, and an empty key stays visible.
std::string path_step(const std::string& parent, std::string_view key) {
    const bool plain = !key.empty() && std::all_of(key.begin(), key.end(), [](char c) {
        return std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-';
    });
    if (plain) return parent.empty() ? std::string(key) : parent + "." + std::string(key);
    return parent + "[" +
           json(std::string(key)).dump(-1, ' ', true, json::error_handler_t::replace) + "]";
}

// A JSON path ("objects[3].center[1]"), spelled out only when a message needs it: each step
// refers to its parent step, which lives in a caller's frame (or the same full expression)
// for as long as the step is used, so loading a scene builds no path strings at all unless
// it fails (a crowd of 10^4 objects built some 10^5 of them; its load went 0.054 -> 0.046 s).
class JsonPath {
  public:
    JsonPath() = default;                                      // the root
    JsonPath(const char* key) : key_(key), is_root_(false) {}  // a key of the root
    JsonPath child(std::string_view key) const {
        JsonPath p;
        p.parent_ = this;
        p.key_ = key;
        p.is_root_ = false;
        return p;
    }
    JsonPath item(size_t i) const {
        JsonPath p;
        p.parent_ = this;
        p.index_ = i;
        p.is_item_ = true;
        p.is_root_ = false;
        return p;
    }
    bool is_root() const { return is_root_; }
    std::string str() const {
        if (is_root_) return "";
        const std::string parent = parent_ ? parent_->str() : std::string();
        return is_item_ ? fmt::format("{}[{}]", parent, index_) : path_step(parent, key_);
    }

  private:
    const JsonPath* parent_ = nullptr;
    std::string_view key_;
    size_t index_ = 0;
    bool is_item_ = false, is_root_ = true;
};

JsonPath child(const JsonPath& parent, std::string_view key) {
    return parent.child(key);
}
JsonPath item(const JsonPath& parent, size_t i) {
    return parent.item(i);
}

class Loader {
  public:
    Loader(std::string display_name, fs::path scene_dir)
        : file_(std::move(display_name)), dir_(std::move(scene_dir)) {}

    Scene load(const json& root);

  private:
    std::string file_;
    fs::path dir_;

    [[noreturn]] void fail(const JsonPath& path, const std::string& what) const {
        throw LoadFailure{
            fmt::format("{}: {}: {}", file_, path.is_root() ? "(root)" : path.str(), what)};
    }

    // --- keys -------------------------------------------------------------------------
    void expect_object(const json& j, const JsonPath& path) const {
        if (!j.is_object()) fail(path, "expected an object, got " + describe(j));
    }
    // Every key must be known for this kind of thing; "_"-keys are comments.
    void check_keys(const json& j, const JsonPath& path, std::span<const std::string_view> allowed,
                    std::string_view kind = {}) const {
        expect_object(j, path);
        for (const auto& [key, value] : j.items()) {
            if (!key.empty() && key[0] == '_') continue;
            bool known = false;
            for (auto a : allowed) known = known || a == key;
            if (known) continue;
            std::string list;
            for (auto a : allowed) list += (list.empty() ? "" : ", ") + std::string(a);
            fail(child(path, key),
                 kind.empty()
                     ? fmt::format("unknown key (expected one of: {})", list)
                     : fmt::format("key does not apply to {} (expected one of: {})", kind, list));
        }
    }
    static const json* find(const json& j, std::string_view key) {
        auto it = j.find(key);
        return it == j.end() ? nullptr : &*it;
    }
    const json& require(const json& j, const JsonPath& path, std::string_view key,
                        std::string_view what) const {
        const json* v = find(j, key);
        if (!v) fail(child(path, key), fmt::format("missing; expected {}", what));
        return *v;
    }

    // --- values -----------------------------------------------------------------------
    double number(const json& j, const JsonPath& path) const {
        if (!j.is_number()) fail(path, "expected a number, got " + describe(j));
        const double v = j.get<double>();
        if (!std::isfinite(v)) fail(path, "expected a finite number, got " + describe(j));
        return v;
    }
    double number_at_least_zero(const json& j, const JsonPath& path) const {
        const double v = number(j, path);
        if (!(v >= 0.0)) fail(path, "expected a number >= 0, got " + describe(j));
        return v;
    }
    double positive(const json& j, const JsonPath& path) const {
        const double v = number(j, path);
        if (!(v > 0.0)) fail(path, "expected a number > 0, got " + describe(j));
        return v;
    }
    int64_t integer(const json& j, const JsonPath& path, int64_t lo, int64_t hi) const {
        auto wrong = [&] {
            fail(path, fmt::format("expected an integer in {}..{}, got {}", lo, hi, describe(j)));
        };
        if (!j.is_number()) wrong();
        const double v = j.get<double>();
        if (!std::isfinite(v) || std::floor(v) != v || v < double(lo) || v > double(hi)) wrong();
        return j.is_number_float() ? int64_t(v) : j.get<int64_t>();
    }
    bool boolean(const json& j, const JsonPath& path) const {
        if (!j.is_boolean()) fail(path, "expected true or false, got " + describe(j));
        return j.get<bool>();
    }
    std::string string(const json& j, const JsonPath& path) const {
        if (!j.is_string()) fail(path, "expected a string, got " + describe(j));
        return j.get<std::string>();
    }
    template <typename Enum>
    Enum choice(const json& j, const JsonPath& path,
                std::span<const std::pair<std::string_view, Enum>> options) const {
        if (j.is_string())
            for (const auto& [name, value] : options)
                if (j.get_ref<const std::string&>() == name) return value;
        std::string list;
        for (const auto& [name, value] : options)
            list += (list.empty() ? "" : ", ") + std::string(name);
        fail(path, fmt::format("expected one of {}, got {}", list, describe(j)));
    }
    dvec3 vec3(const json& j, const JsonPath& path) const {
        if (!j.is_array() || j.size() != 3)
            fail(path, "expected an array of 3 numbers, got " + describe(j));
        return {number(j[0], item(path, 0)), number(j[1], item(path, 1)),
                number(j[2], item(path, 2))};
    }
    dvec3 nonzero_vec3(const json& j, const JsonPath& path) const {
        const dvec3 v = vec3(j, path);
        if (v == dvec3(0.0)) fail(path, "expected a non-zero vector, got " + describe(j));
        return v;
    }
    // Normalise without overflow or underflow: scale by the largest component first.
    static dvec3 unit(const dvec3& v) {
        const double m = std::max(std::abs(v.x), std::max(std::abs(v.y), std::abs(v.z)));
        return glm::normalize(v / m);
    }
    // unit(v), or zero for a zero (or non-finite) v.
    static dvec3 unit_or_zero(const dvec3& v) {
        if (v == dvec3(0.0)) return v;
        const dvec3 u = unit(v);
        return std::isfinite(u.x) && std::isfinite(u.y) && std::isfinite(u.z) ? u : dvec3(0.0);
    }
    dvec3 colour(const json& j, const JsonPath& path) const {
        const dvec3 c = vec3(j, path);
        for (int i = 0; i < 3; ++i)
            if (c[i] < 0.0)
                fail(item(path, size_t(i)),
                     "expected a number >= 0, got " + describe(j[size_t(i)]));
        return c;
    }

    // --- sections ---------------------------------------------------------------------
    ImageSettings image(const json& j, const JsonPath& path) const;
    Camera camera(const json& j, const JsonPath& path) const;
    Light light(const json& j, const JsonPath& path) const;
    Material material(const json& j, const JsonPath& path, const std::string& name) const;
    Object object(const json& j, const JsonPath& path,
                  const std::map<std::string, int>& material_index) const;
    Mesh mesh(const json& j, const JsonPath& path) const;
    MeshTransform transform(const json& j, const JsonPath& path) const;
    void check_radiance_bound(const Scene& scene) const;
};

Scene Loader::load(const json& root) {
    const JsonPath top;  // the root's path, "(root)" in messages
    check_keys(root, top, kRootKeys);
    Scene scene;
    const json& format = require(root, top, "format", "\"shadeval-scene/1\"");
    if (!format.is_string() || format.get<std::string>() != "shadeval-scene/1")
        fail("format", "expected \"shadeval-scene/1\", got " + describe(format));

    scene.name = string(require(root, top, "name", "a name matching [a-z0-9-]+"), "name");
    bool name_ok = !scene.name.empty();
    for (char c : scene.name)
        name_ok = name_ok && ((c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '-');
    if (!name_ok)
        fail("name", "expected a name matching [a-z0-9-]+, got " + describe(root["name"]));
    if (auto* d = find(root, "description")) scene.description = string(*d, "description");

    if (auto* j = find(root, "image")) scene.image = image(*j, "image");
    scene.camera = camera(require(root, top, "camera", "a camera object"), "camera");
    if (auto* j = find(root, "background")) scene.background = colour(*j, "background");
    if (auto* j = find(root, "ambient")) scene.ambient = colour(*j, "ambient");

    if (auto* j = find(root, "lights")) {
        if (!j->is_array()) fail("lights", "expected an array of lights, got " + describe(*j));
        if (int64_t(j->size()) > kMaxLights)
            fail("lights", fmt::format("{} lights, over the limit of {}", j->size(), kMaxLights));
        for (size_t i = 0; i < j->size(); ++i)
            scene.lights.push_back(light((*j)[i], item("lights", i)));
    }

    std::map<std::string, int> material_index;
    if (auto* j = find(root, "materials")) {
        expect_object(*j, "materials");
        for (const auto& [name, value] : j->items()) {
            if (!name.empty() && name[0] == '_') continue;
            material_index[name] = int(scene.materials.size());
            scene.materials.push_back(material(value, child("materials", name), name));
        }
    }

    if (auto* j = find(root, "objects")) {
        if (!j->is_array()) fail("objects", "expected an array of objects, got " + describe(*j));
        int64_t triangles = 0;
        for (size_t i = 0; i < j->size(); ++i) {
            scene.objects.push_back(object((*j)[i], item("objects", i), material_index));
            if (auto* m = std::get_if<Mesh>(&scene.objects.back().shape)) {
                triangles += int64_t(m->triangles.size());
                if (triangles > kMaxTriangles)
                    fail(item("objects", i),
                         fmt::format("the scene has more than {} triangles", kMaxTriangles));
            }
        }
    }

    if (auto* j = find(root, "validation")) {
        // The format says renderers ignore it: its content is validate's to check
        // (validation_settings_error), so render and export take any object.
        expect_object(*j, "validation");
        scene.validation = *j;
    }
    check_radiance_bound(scene);
    return scene;
}

// No pixel may exceed kMaxRadiance: per object and channel, the bound with every cosine,
// Fresnel weight and highlight at 1 and 1/d^2 <= 1 (inverse_square lights at d >= 1).
void Loader::check_radiance_bound(const Scene& scene) const {
    for (int c = 0; c < 3; ++c)
        if (!(scene.background[c] <= kMaxRadiance))
            fail(item("background", size_t(c)),
                 fmt::format("{:.3g} is over the limit of {:.3g} (FLT_MAX/16) for float32 "
                             "output; expected a smaller value",
                             scene.background[c], kMaxRadiance));
    for (size_t o = 0; o < scene.objects.size(); ++o) {
        const Material& m = scene.materials[size_t(scene.objects[o].material)];
        for (int c = 0; c < 3; ++c) {
            const double ambient = m.ka * m.color[c] * scene.ambient[c];
            double total = ambient, largest = ambient;
            size_t culprit = scene.lights.size();  // the light, or (none) the ambient term
            for (size_t i = 0; i < scene.lights.size(); ++i) {
                const double term = scene.lights[i].radiance()[c] * (m.kd * m.color[c] + m.ks);
                total += term;
                if (!(term <= largest)) {
                    largest = term;
                    culprit = i;
                }
            }
            if (!(total <= kMaxRadiance))
                fail(culprit < scene.lights.size() ? item("lights", culprit) : JsonPath("ambient"),
                     fmt::format("on objects[{}] (material \"{}\") the radiance can reach {:.3g} "
                                 "in channel {}, over the limit of {:.3g} (FLT_MAX/16) for "
                                 "float32 output; expected a smaller intensity, color or "
                                 "coefficient",
                                 o, m.name, total, "RGB"[c], kMaxRadiance));
        }
    }
}

ImageSettings Loader::image(const json& j, const JsonPath& path) const {
    check_keys(j, path, kImageKeys);
    ImageSettings s;
    if (auto* v = find(j, "width"))
        s.width = int(integer(*v, child(path, "width"), 1, kMaxImageSide));
    if (auto* v = find(j, "height"))
        s.height = int(integer(*v, child(path, "height"), 1, kMaxImageSide));
    if (int64_t(s.width) * s.height > kMaxPixels)
        fail(path, fmt::format("width x height = {} x {} = {} pixels, over the limit of {} "
                               "(e.g. 4096 x 4096)",
                               s.width, s.height, int64_t(s.width) * s.height, kMaxPixels));
    if (auto* v = find(j, "samples_per_pixel")) {
        const JsonPath p = child(path, "samples_per_pixel");
        const auto spp = integer(*v, p, 1, int64_t(kMaxGridK) * kMaxGridK);
        const auto k = int64_t(std::llround(std::sqrt(double(spp))));
        if (k * k != spp)
            fail(p, fmt::format("expected a square number k*k (1, 4, 9, 16, ...), got {}", spp));
        s.k = int(k);
    }
    return s;
}

Camera Loader::camera(const json& j, const JsonPath& path) const {
    expect_object(j, path);
    Camera c;
    c.type = choice<CameraType>(require(j, path, "type", "\"perspective\" or \"orthographic\""),
                                child(path, "type"), kCameraTypes);
    if (c.type == CameraType::Perspective) {
        check_keys(j, path, kPerspectiveKeys, "a perspective camera");
        c.fov_y = number(require(j, path, "fov_y", "a number in (0, 180)"), child(path, "fov_y"));
        if (!(c.fov_y > 0.0 && c.fov_y < 180.0))
            fail(child(path, "fov_y"),
                 "expected a number in (0, 180), got " + describe(j["fov_y"]));
    } else {
        check_keys(j, path, kOrthographicKeys, "an orthographic camera");
        c.height = positive(require(j, path, "height", "a number > 0"), child(path, "height"));
    }
    c.position = vec3(require(j, path, "position", "[x, y, z]"), child(path, "position"));
    c.look_at = vec3(require(j, path, "look_at", "[x, y, z]"), child(path, "look_at"));
    if (auto* v = find(j, "up")) c.up = nonzero_vec3(*v, child(path, "up"));
    const dvec3 f = c.look_at - c.position;
    if (f == dvec3(0.0))
        fail(child(path, "look_at"), "expected a point different from camera.position");
    if (!std::isfinite(f.x) || !std::isfinite(f.y) || !std::isfinite(f.z))
        fail(child(path, "look_at"), "look_at - position overflows; expected finite");
    if (glm::length(glm::cross(unit(f), unit(c.up))) < 1e-9)
        fail(child(path, "up"),
             "degenerate camera basis: up is parallel to the view direction (|f x up| < 1e-9)");
    return c;
}

Light Loader::light(const json& j, const JsonPath& path) const {
    expect_object(j, path);
    Light l;
    l.type = choice<LightType>(require(j, path, "type", "\"directional\" or \"point\""),
                               child(path, "type"), kLightTypes);
    if (l.type == LightType::Directional) {
        check_keys(j, path, kDirectionalKeys, "a directional light");
        l.direction = unit(nonzero_vec3(require(j, path, "direction", "a non-zero [x, y, z]"),
                                        child(path, "direction")));
    } else {
        check_keys(j, path, kPointKeys, "a point light");
        l.position = vec3(require(j, path, "position", "[x, y, z]"), child(path, "position"));
        if (auto* v = find(j, "falloff"))
            l.falloff = choice<Falloff>(*v, child(path, "falloff"), kFalloffs);
    }
    if (auto* v = find(j, "color")) l.color = colour(*v, child(path, "color"));
    if (auto* v = find(j, "intensity"))
        l.intensity = number_at_least_zero(*v, child(path, "intensity"));
    if (auto* v = find(j, "shadows")) l.shadows = boolean(*v, child(path, "shadows"));
    return l;
}

Material Loader::material(const json& j, const JsonPath& path, const std::string& name) const {
    check_keys(j, path, kMaterialKeys);
    Material m;
    m.name = name;
    if (auto* v = find(j, "color")) m.color = colour(*v, child(path, "color"));
    if (auto* v = find(j, "ka")) m.ka = number_at_least_zero(*v, child(path, "ka"));
    if (auto* v = find(j, "kd")) m.kd = number_at_least_zero(*v, child(path, "kd"));
    if (auto* v = find(j, "ks")) m.ks = number_at_least_zero(*v, child(path, "ks"));
    if (auto* v = find(j, "shininess"))
        m.shininess = number_at_least_zero(*v, child(path, "shininess"));
    if (auto* v = find(j, "specular"))
        m.specular = choice<SpecularModel>(*v, child(path, "specular"), kSpeculars);
    if (auto* v = find(j, "fresnel"))
        m.fresnel = choice<FresnelModel>(*v, child(path, "fresnel"), kFresnels);
    if (auto* v = find(j, "ior")) {
        m.ior = number(*v, child(path, "ior"));
        if (!(m.ior > 1.0)) fail(child(path, "ior"), "expected a number > 1, got " + describe(*v));
    }
    return m;
}

Object Loader::object(const json& j, const JsonPath& path,
                      const std::map<std::string, int>& material_index) const {
    expect_object(j, path);
    Object o;
    const json& type = require(j, path, "type", "\"sphere\", \"plane\", \"box\" or \"mesh\"");
    const JsonPath tp = child(path, "type");
    const Kind kind = choice<Kind>(type, tp, kObjectTypes);

    switch (kind) {
        case Kind::Sphere: {
            check_keys(j, path, kSphereKeys, "a sphere");
            Sphere s;
            s.center = vec3(require(j, path, "center", "[x, y, z]"), child(path, "center"));
            s.radius = positive(require(j, path, "radius", "a number > 0"), child(path, "radius"));
            o.shape = s;
            break;
        }
        case Kind::Plane: {
            check_keys(j, path, kPlaneKeys, "a plane");
            Plane p;
            p.point = vec3(require(j, path, "point", "[x, y, z]"), child(path, "point"));
            p.normal = unit(nonzero_vec3(require(j, path, "normal", "a non-zero [x, y, z]"),
                                         child(path, "normal")));
            o.shape = p;
            break;
        }
        case Kind::Box: {
            check_keys(j, path, kBoxKeys, "a box");
            Box b;
            b.min = vec3(require(j, path, "min", "[x, y, z]"), child(path, "min"));
            b.max = vec3(require(j, path, "max", "[x, y, z]"), child(path, "max"));
            for (int a = 0; a < 3; ++a)
                if (!(b.min[a] < b.max[a]))
                    fail(child(path, "max"),
                         fmt::format("expected min < max on every axis; axis {} has min {} >= "
                                     "max {}",
                                     "xyz"[a], b.min[a], b.max[a]));
            o.shape = b;
            break;
        }
        case Kind::Mesh:
            check_keys(j, path, kMeshKeys, "a mesh");
            o.shape = mesh(j, path);
            break;
    }

    const std::string mat =
        string(require(j, path, "material", "a key of \"materials\""), child(path, "material"));
    auto it = material_index.find(mat);
    if (it == material_index.end())
        fail(child(path, "material"),
             fmt::format("unknown material {} (not a key of \"materials\")", describe(json(mat))));
    o.material = it->second;
    return o;
}

MeshTransform Loader::transform(const json& j, const JsonPath& path) const {
    check_keys(j, path, kTransformKeys);
    MeshTransform t;
    if (auto* v = find(j, "scale")) {
        const JsonPath p = child(path, "scale");
        if (v->is_array()) {
            t.scale = vec3(*v, p);
        } else if (v->is_number()) {
            t.scale = dvec3(number(*v, p));
        } else {
            fail(p, "expected a number or [sx, sy, sz], got " + describe(*v));
        }
        for (int a = 0; a < 3; ++a)
            if (t.scale[a] == 0.0)
                fail(p, "expected every scale factor to be non-zero, got " + describe(*v));
    }
    if (auto* v = find(j, "rotate")) t.rotate_deg = vec3(*v, child(path, "rotate"));
    if (auto* v = find(j, "translate")) t.translate = vec3(*v, child(path, "translate"));
    return t;
}

Mesh Loader::mesh(const json& j, const JsonPath& path) const {
    Mesh m;
    if (auto* v = find(j, "smooth")) m.smooth = boolean(*v, child(path, "smooth"));
    MeshTransform xf;
    if (auto* v = find(j, "transform")) xf = transform(*v, child(path, "transform"));

    const json* file = find(j, "file");
    const json* vertices = find(j, "vertices");
    const json* triangles = find(j, "triangles");
    if (file && vertices)
        fail(child(path, "vertices"), "a mesh has either \"file\" or \"vertices\", not both");
    if (file && triangles)
        fail(child(path, "triangles"), "does not apply to a mesh read from \"file\"");
    if (!file && !vertices)
        fail(path, "a mesh needs \"file\" (an OBJ path) or \"vertices\" and \"triangles\"");

    std::string obj_file;                          // the OBJ's path, for messages
    std::vector<dvec3> obj_normals;                // OBJ vn (object space)
    std::vector<std::array<int64_t, 3>> obj_nidx;  // per corner, -1 when absent

    if (file) {
        const JsonPath fp = child(path, "file");
        const std::string rel = string(*file, fp);
        const fs::path relp(rel);
        if (rel.empty() || relp.is_absolute())
            fail(fp, "expected a path relative to the scene file's folder, got " + describe(*file));
        // The system would read the path only up to the NUL (another file than the one named),
        // and a message printed with it would end there: refused, shown escaped (\u0000).
        if (rel.find('\0') != std::string::npos)
            fail(fp, "the path contains a NUL byte; expected a file name without one, got " +
                         describe(*file));
        const fs::path norm = relp.lexically_normal();
        if (norm.empty() || *norm.begin() == "..")
            fail(fp, "the OBJ path leaves the scene file's folder: " + describe(*file));
        const fs::path full = dir_ / norm;
        {  // the same check on resolved paths, so a symlink cannot lead outside either
            std::error_code ec1, ec2;
            const fs::path real_dir = fs::weakly_canonical(dir_, ec1);
            const fs::path real_file = fs::weakly_canonical(full, ec2);
            const fs::path inside = real_file.lexically_relative(real_dir);
            if (!ec1 && !ec2 && (inside.empty() || *inside.begin() == ".."))
                fail(fp, "the OBJ path leaves the scene file's folder (through a symlink): " +
                             describe(*file));
        }
        ObjResult r = read_obj(full);
        if (!r.mesh) fail(fp, fmt::format("cannot load OBJ file {}: {}", full.string(), r.error));
        obj_file = full.string();
        m.positions = std::move(r.mesh->positions);
        m.triangles = std::move(r.mesh->triangles);
        obj_normals = std::move(r.mesh->normals);
        obj_nidx = std::move(r.mesh->normal_index);
    } else {
        const JsonPath vp = child(path, "vertices");
        if (!vertices->is_array())
            fail(vp, "expected an array of [x, y, z], got " + describe(*vertices));
        m.positions.reserve(vertices->size());
        for (size_t i = 0; i < vertices->size(); ++i)
            m.positions.push_back(vec3((*vertices)[i], item(vp, i)));
        const JsonPath tp = child(path, "triangles");
        if (!triangles) fail(tp, "missing; expected an array of [i, j, k] vertex indices");
        if (!triangles->is_array())
            fail(tp, "expected an array of [i, j, k], got " + describe(*triangles));
        if (int64_t(triangles->size()) > kMaxTriangles)
            fail(tp, fmt::format("more than {} triangles", kMaxTriangles));
        if (triangles->empty()) fail(tp, "expected at least one triangle [i, j, k], got []");
        const auto n = int64_t(m.positions.size());
        for (size_t i = 0; i < triangles->size(); ++i) {
            const json& t = (*triangles)[i];
            const JsonPath ip = item(tp, i);
            if (!t.is_array() || t.size() != 3) fail(ip, "expected [i, j, k], got " + describe(t));
            std::array<uint32_t, 3> tri{};
            for (size_t c = 0; c < 3; ++c) {
                if (n == 0) fail(item(ip, c), "index out of range: the mesh has no vertices");
                tri[c] = uint32_t(integer(t[c], item(ip, c), 0, n - 1));
            }
            m.triangles.push_back(tri);
        }
    }

    // Inline per-vertex normals (one per position), allowed for file meshes as well.
    std::vector<dvec3> inline_normals;
    if (auto* v = find(j, "normals")) {
        const JsonPath np = child(path, "normals");
        if (!v->is_array()) fail(np, "expected an array of [x, y, z], got " + describe(*v));
        if (v->size() != m.positions.size())
            fail(np, fmt::format("expected one normal per vertex ({}), got {}", m.positions.size(),
                                 v->size()));
        for (size_t i = 0; i < v->size(); ++i) inline_normals.push_back(vec3((*v)[i], item(np, i)));
    }

    // Object -> world.
    const glm::dmat3 lin = linear_part(xf);
    for (auto& p : m.positions) p = lin * p + xf.translate;
    // Zero-area triangles are never hit: a mesh of nothing else would render nothing.
    bool any_area = false;
    for (const auto& t : m.triangles) {
        const dvec3 c = glm::cross(m.positions[t[1]] - m.positions[t[0]],
                                   m.positions[t[2]] - m.positions[t[0]]);
        if (c != dvec3(0.0)) {
            any_area = true;
            break;
        }
    }
    if (!any_area)
        fail(file ? child(path, "file") : child(path, "triangles"),
             fmt::format("all {} triangle{} of the mesh{} have zero area (in world space); "
                         "expected at least one triangle with non-zero area",
                         m.triangles.size(), m.triangles.size() == 1 ? "" : "s",
                         file ? " in OBJ file " + obj_file : std::string()));
    if (!m.smooth) return m;

    const glm::dmat3 normal_matrix = glm::transpose(glm::inverse(lin));
    // `what` names the normal, for the message only.
    auto world_normal = [&](const dvec3& n, const JsonPath& where, auto&& what) {
        const dvec3 w = normal_matrix * n;
        const double len = glm::length(w);
        if (!(len > 0.0) || !std::isfinite(len))
            fail(where, fmt::format("{} has zero length; expected a non-zero normal", what()));
        return w / len;
    };

    bool all_corners_have_vn = file && !m.triangles.empty();
    for (const auto& c : obj_nidx)
        all_corners_have_vn = all_corners_have_vn && c[0] >= 0 && c[1] >= 0 && c[2] >= 0;

    if (all_corners_have_vn) {
        // Only the vn that corners use are checked and kept.
        std::vector<int64_t> remap(obj_normals.size(), -1);
        m.normal_indices.resize(m.triangles.size());
        for (size_t t = 0; t < m.triangles.size(); ++t)
            for (size_t c = 0; c < 3; ++c) {
                const auto src = size_t(obj_nidx[t][c]);
                if (remap[src] < 0) {
                    remap[src] = int64_t(m.normals.size());
                    m.normals.push_back(world_normal(obj_normals[src], child(path, "file"), [&] {
                        return fmt::format("OBJ normal vn #{}", src + 1);
                    }));
                }
                m.normal_indices[t][c] = uint32_t(remap[src]);
            }
    } else if (!inline_normals.empty()) {
        m.normals.reserve(inline_normals.size());
        for (size_t i = 0; i < inline_normals.size(); ++i)
            m.normals.push_back(world_normal(inline_normals[i], item(child(path, "normals"), i),
                                             [] { return std::string("the normal"); }));
        m.normal_indices = m.triangles;
    } else {
        // Per vertex, the normalised sum of the world-space facet cross products (larger
        // triangles weigh more). A vertex whose sum is zero takes, at each corner, the unit
        // facet normal of that triangle (spec, "Meshes"), so every corner normal is unit.
        std::vector<dvec3> sums(m.positions.size(), dvec3(0.0));
        std::vector<dvec3> facets(m.triangles.size());
        for (size_t t = 0; t < m.triangles.size(); ++t) {
            const auto& tri = m.triangles[t];
            facets[t] = glm::cross(m.positions[tri[1]] - m.positions[tri[0]],
                                   m.positions[tri[2]] - m.positions[tri[0]]);
            for (auto v : tri) sums[v] += facets[t];
        }
        m.normals.resize(sums.size());
        for (size_t v = 0; v < sums.size(); ++v) m.normals[v] = unit_or_zero(sums[v]);
        m.normal_indices = m.triangles;
        for (size_t t = 0; t < m.triangles.size(); ++t)
            for (size_t c = 0; c < 3; ++c)
                if (sums[m.triangles[t][c]] == dvec3(0.0)) {
                    m.normal_indices[t][c] = uint32_t(m.normals.size());
                    m.normals.push_back(unit_or_zero(facets[t]));
                }
    }
    return m;
}

// Builds the DOM like json::parse, and knows the JSON path of where it is, so that a
// number too large for a double ("1e999") is reported with its path, like other errors.
class PathTrackingSax {
  public:
    explicit PathTrackingSax(json& root) : dom_(root, true) {}

    bool null() { return value(dom_.null()); }
    bool boolean(bool v) { return value(dom_.boolean(v)); }
    bool number_integer(json::number_integer_t v) { return value(dom_.number_integer(v)); }
    bool number_unsigned(json::number_unsigned_t v) { return value(dom_.number_unsigned(v)); }
    bool number_float(json::number_float_t v, const std::string& s) {
        return value(dom_.number_float(v, s));
    }
    bool string(std::string& v) { return value(dom_.string(v)); }
    bool binary(json::binary_t& v) { return value(dom_.binary(v)); }
    bool start_object(std::size_t n) {
        if (too_deep()) return false;
        frames_.push_back({false, 0, {}, {}});
        return dom_.start_object(n);
    }
    bool key(std::string& k) {
        frames_.back().key = k;
        // JSON leaves a repeated key to the reader; nlohmann keeps the last, which would
        // silently replace an earlier material or object list. A scene says each key once.
        if (!frames_.back().keys.insert(k).second) {
            failed = duplicate = true;
            path = current_path(frames_.size());
            return false;
        }
        return dom_.key(k);
    }
    bool end_object() {
        frames_.pop_back();
        return value(dom_.end_object());
    }
    bool start_array(std::size_t n) {
        if (too_deep()) return false;
        frames_.push_back({true, 0, {}, {}});
        return dom_.start_array(n);
    }
    bool end_array() {
        frames_.pop_back();
        return value(dom_.end_array());
    }
    bool parse_error(std::size_t position, const std::string&,
                     const nlohmann::detail::exception& e) {
        failed = true;
        byte = position;
        message = e.what();
        overflow = e.id == 406;
        path = current_path(frames_.size());
        return false;
    }

    bool failed = false, overflow = false, deep = false, duplicate = false;
    std::size_t byte = 0;
    std::string message, path;

  private:
    struct Frame {
        bool array;
        std::size_t index;
        std::string key;
        std::unordered_set<std::string> keys;  // an object's keys so far
    };
    bool value(bool ok) {
        if (!frames_.empty() && frames_.back().array) ++frames_.back().index;
        return ok;
    }
    // The JSON path of the innermost `depth` frames' position ("a.b[2]").
    std::string current_path(size_t depth) const {
        std::string p;
        for (size_t i = 0; i < depth && i < frames_.size(); ++i) {
            const Frame& f = frames_[i];
            p = f.array ? p + fmt::format("[{}]", f.index) : path_step(p, f.key);
        }
        return p;
    }
    // Checked before a container opens, so nothing (the DOM, a message's dump()) ever
    // recurses deeper than kMaxJsonDepth.
    bool too_deep() {
        if (frames_.size() < size_t(kMaxJsonDepth)) return false;
        failed = deep = true;
        path = current_path(4);
        if (frames_.size() > 4) path += "...";
        return true;
    }
    nlohmann::detail::json_sax_dom_parser<json> dom_;
    std::vector<Frame> frames_;
};

// 1-based line and column of a byte offset, for malformed-JSON messages.
std::pair<size_t, size_t> line_column(std::string_view text, size_t byte) {
    size_t line = 1, col = 1;
    for (size_t i = 0; i < byte && i < text.size(); ++i) {
        if (text[i] == '\n') {
            ++line;
            col = 1;
        } else {
            ++col;
        }
    }
    return {line, col};
}

}  // namespace

std::vector<KeyList> accepted_keys() {
    std::vector<KeyList> out;
    auto add = [&](std::string where, const auto& list) {
        KeyList k{std::move(where), {}};
        for (const auto& e : list) {
            if constexpr (std::is_same_v<std::decay_t<decltype(e)>, std::string_view>) {
                k.keys.emplace_back(e);
            } else {
                k.keys.emplace_back(e.first);
            }
        }
        out.push_back(std::move(k));
    };
    add("scene keys", kRootKeys);
    add("image keys", kImageKeys);
    add("perspective camera keys", kPerspectiveKeys);
    add("orthographic camera keys", kOrthographicKeys);
    add("directional light keys", kDirectionalKeys);
    add("point light keys", kPointKeys);
    add("material keys", kMaterialKeys);
    add("sphere keys", kSphereKeys);
    add("plane keys", kPlaneKeys);
    add("box keys", kBoxKeys);
    add("mesh keys", kMeshKeys);
    add("mesh transform keys", kTransformKeys);
    add("camera.type values", kCameraTypes);
    add("light type values", kLightTypes);
    add("falloff values", kFalloffs);
    add("specular values", kSpeculars);
    add("fresnel values", kFresnels);
    add("object type values", kObjectTypes);
    return out;
}

LoadResult load_scene_text(std::string_view text, const fs::path& path) {
    const std::string name = path.empty() ? std::string("<scene>") : path.string();
    json root;
    PathTrackingSax sax(root);
    if (!json::sax_parse(text.begin(), text.end(), &sax) || sax.failed) {
        if (sax.deep)
            return {std::nullopt,
                    fmt::format("{}: {}: arrays and objects nested more than {} deep; expected at "
                                "most {} levels",
                                name, sax.path.empty() ? "(root)" : sax.path, kMaxJsonDepth,
                                kMaxJsonDepth)};
        if (sax.duplicate)
            return {std::nullopt,
                    fmt::format("{}: {}: the key appears twice in its object; expected each key "
                                "once (JSON keeps only one of them)",
                                name, sax.path)};
        // nlohmann reports the byte just past the problem.
        const auto [line, col] = line_column(text, sax.byte > 0 ? sax.byte - 1 : 0);
        std::string what = sax.message;
        if (auto p = what.find("column"); p != std::string::npos) {
            if (auto q = what.find(": ", p); q != std::string::npos) what = what.substr(q + 2);
        } else if (auto r = what.find("] "); r != std::string::npos) {
            what = what.substr(r + 2);
        }
        if (sax.overflow) what += "; expected a finite number";
        if (sax.overflow && !sax.path.empty())  // the usual "FILE: PATH: ..." form
            return {std::nullopt, fmt::format("{}: {}: {} (line {}, column {})", name, sax.path,
                                              what, line, col)};
        return {std::nullopt, fmt::format("{}:{}:{}: malformed JSON: {}", name, line, col, what)};
    }
    try {
        Loader loader(name, path.has_parent_path() ? path.parent_path() : fs::path("."));
        Scene s = loader.load(root);
        s.file = path;
        return {std::move(s), {}};
    } catch (const LoadFailure& f) {
        return {std::nullopt, f.message};
    }
}

LoadResult load_scene_file(const fs::path& path) {
    std::error_code ec;
    if (!fs::is_regular_file(path, ec)) {
        const std::string kind = file_kind_problem(path);
        return {std::nullopt,
                kind.rfind("a ", 0) == 0
                    ? fmt::format("{}: cannot open the scene file: is {}; expected a regular file",
                                  path.string(), kind)
                    : fmt::format("{}: cannot open the scene file (not found or not a regular "
                                  "file): {}",
                                  path.string(), kind)};
    }
    const auto size = fs::file_size(path, ec);
    if (!ec && size > uint64_t(kMaxSceneFileBytes))
        return {std::nullopt, fmt::format("{}: file is {} bytes, over the limit of {} for "
                                          "scene files",
                                          path.string(), size, kMaxSceneFileBytes)};
    std::ifstream in(path, std::ios::binary);
    if (!in) return {std::nullopt, fmt::format("{}: cannot open the scene file", path.string())};
    // One read of the size the file has (a stringstream copies it while growing: 11 ms for
    // a 1.1 MB crowd, against 1 ms), then whatever a growing file added since.
    std::string text(ec ? 0 : size_t(size), '\0');
    in.read(text.data(), std::streamsize(text.size()));
    text.resize(size_t(in.gcount()));
    if (in) {
        std::ostringstream rest;
        rest << in.rdbuf();
        text += rest.str();
    }
    if (in.bad())
        return {std::nullopt, fmt::format("{}: cannot read the scene file", path.string())};
    return load_scene_text(text, path);
}

std::vector<fs::path> scene_files(const std::vector<std::string>& inputs, std::string& error) {
    std::vector<fs::path> files;
    for (const auto& r : inputs) {
        std::error_code ec;
        if (fs::is_directory(r, ec)) {
            std::vector<fs::path> found;
            for (const auto& e : fs::directory_iterator(r, ec))
                if (e.is_regular_file() && e.path().extension() == ".json")
                    found.push_back(e.path());
            std::sort(found.begin(), found.end());
            files.insert(files.end(), found.begin(), found.end());
        } else if (fs::is_regular_file(r, ec)) {
            files.emplace_back(r);
        } else {
            const std::string kind = file_kind_problem(r);
            error = kind.rfind("missing: ", 0) == 0 ? r + ": no such scene file or folder"
                    : kind.rfind("a ", 0) == 0
                        ? r + ": is " + kind + "; expected a scene file (.json) or a folder"
                        : r + ": cannot read: " + kind;
            return {};
        }
    }
    if (files.empty())
        error = inputs.empty()
                    ? "no scene files (*.json) found"
                    : fmt::format("no scene files (*.json) found in {}", fmt::join(inputs, ", "));
    return files;
}

}  // namespace shadeval
