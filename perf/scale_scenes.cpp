#include "perf/scale_scenes.h"

#include <algorithm>
#include <array>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <iterator>

#include <fmt/format.h>

#include "core/atomic_files.h"

namespace shadeval::perf {

namespace fs = std::filesystem;

uint64_t SplitMix64::next() {
    uint64_t z = (state_ += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
}

double SplitMix64::uniform() {
    return double(next() >> 11) * 0x1p-53;
}

double SplitMix64::uniform(double lo, double hi) {
    return lo + (hi - lo) * uniform();
}

uint32_t SplitMix64::below(uint32_t n) {
    // Multiply-shift of the top 32 bits: the bias is below n / 2^32, nothing for a scene.
    return uint32_t(((next() >> 32) * uint64_t(n)) >> 32);
}

const char* kind_name(ScaleKind kind) {
    return kind == ScaleKind::Crowd ? "crowd" : "mesh";
}

std::string point_name(const ScalePoint& p) {
    return fmt::format("{}-{}", kind_name(p.kind), p.n);
}

std::vector<ScalePoint> default_points() {
    std::vector<ScalePoint> v;
    for (long n : {10L, 100L, 1000L, 10000L, 100000L}) v.push_back({ScaleKind::Crowd, n});
    for (long n : {1000L, 10000L, 100000L, 1000000L}) v.push_back({ScaleKind::Mesh, n});
    return v;
}

std::string parse_points(std::string_view text, std::vector<ScalePoint>& out) {
    out.clear();
    size_t start = 0;
    while (start <= text.size()) {
        size_t end = text.find(',', start);
        if (end == std::string_view::npos) end = text.size();
        const std::string item(text.substr(start, end - start));
        start = end + 1;
        const size_t colon = item.find(':');
        if (colon == std::string::npos)
            return fmt::format("\"{}\": expected KIND:N (crowd:1000, mesh:1e5)", item);
        const std::string kind = item.substr(0, colon), number = item.substr(colon + 1);
        ScalePoint p;
        if (kind == "crowd")
            p.kind = ScaleKind::Crowd;
        else if (kind == "mesh")
            p.kind = ScaleKind::Mesh;
        else
            return fmt::format("\"{}\": the kind must be crowd or mesh", item);
        char* rest = nullptr;
        errno = 0;
        const double v = number.empty() ? NAN : std::strtod(number.c_str(), &rest);
        const long lo = p.kind == ScaleKind::Crowd ? 1 : 8;
        const long hi = p.kind == ScaleKind::Crowd ? 1000000 : 10000000;
        if (errno != 0 || rest == nullptr || *rest != '\0' || !std::isfinite(v) ||
            v != std::floor(v) || v < double(lo) || v > double(hi))
            return fmt::format("\"{}\": N must be an integer in {}..{}", item, lo, hi);
        p.n = long(v);
        out.push_back(p);
    }
    if (out.empty()) return "no points";
    return {};
}

namespace {

using Vec = std::array<double, 3>;

Vec sub(const Vec& a, const Vec& b) {
    return {a[0] - b[0], a[1] - b[1], a[2] - b[2]};
}
Vec add(const Vec& a, const Vec& b) {
    return {a[0] + b[0], a[1] + b[1], a[2] + b[2]};
}
double dot(const Vec& a, const Vec& b) {
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}
Vec cross(const Vec& a, const Vec& b) {
    return {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
}
Vec scaled(const Vec& a, double s) {
    return {a[0] * s, a[1] * s, a[2] * s};
}
Vec normalized(const Vec& a) {
    return scaled(a, 1.0 / std::sqrt(dot(a, a)));
}

// Rounded to 1e-4 (the JSON stays short and reads back to the same double everywhere).
double r4(double x) {
    const double v = std::round(x * 1e4) / 1e4;
    return v == 0.0 ? 0.0 : v;  // no "-0"
}
std::string vec(const Vec& v) {
    return fmt::format("[{}, {}, {}]", r4(v[0]), r4(v[1]), r4(v[2]));
}

int scaled_size(int size, double scale) {
    return std::max(1, int(std::lround(double(size) * scale)));
}

// The smallest distance along `dir` (unit) from `target` at which every corner of the box
// [lo, hi] projects inside `fill` of the image (perspective, fov_y degrees, aspect w / h).
double framing_distance(const Vec& target, const Vec& dir, const Vec& lo, const Vec& hi,
                        double fov_y, double aspect, double fill) {
    const double t = std::tan(fov_y * M_PI / 360.0);
    auto fits = [&](double d) {
        const Vec eye = add(target, scaled(dir, d));
        const Vec f = normalized(sub(target, eye));
        const Vec r = normalized(cross(f, {0.0, 1.0, 0.0}));
        const Vec u = cross(r, f);
        for (int c = 0; c < 8; ++c) {
            const Vec p = {c & 1 ? hi[0] : lo[0], c & 2 ? hi[1] : lo[1], c & 4 ? hi[2] : lo[2]};
            const Vec q = sub(p, eye);
            const double z = dot(q, f);
            if (z <= 0.0) return false;
            if (std::abs(dot(q, r) / (z * t * aspect)) > fill ||
                std::abs(dot(q, u) / (z * t)) > fill)
                return false;
        }
        return true;
    };
    double far = 1.0;
    while (!fits(far)) far *= 2.0;
    double near = far / 2.0;
    for (int i = 0; i < 40; ++i) {
        const double mid = 0.5 * (near + far);
        (fits(mid) ? far : near) = mid;
    }
    return far;
}

const char* kMaterials = R"(  "materials": {
    "ground": { "color": [0.75, 0.75, 0.72], "ka": 0.2, "kd": 0.8, "ks": 0 },
    "red-phong": { "color": [0.8, 0.2, 0.15], "ka": 0.15, "kd": 0.75, "ks": 0.5, "shininess": 40, "specular": "phong" },
    "blue-blinn": { "color": [0.2, 0.3, 0.85], "ka": 0.15, "kd": 0.7, "ks": 0.6, "shininess": 120, "specular": "blinn" },
    "green-matte": { "color": [0.25, 0.7, 0.3], "ka": 0.15, "kd": 0.8, "ks": 0 },
    "gold-blinn": { "color": [0.85, 0.65, 0.2], "ka": 0.15, "kd": 0.6, "ks": 0.4, "shininess": 20, "specular": "blinn" },
    "white-phong": { "color": [0.9, 0.9, 0.9], "ka": 0.15, "kd": 0.6, "ks": 0.8, "shininess": 200, "specular": "phong" }
  },
)";
const char* kObjectMaterials[] = {"red-phong", "blue-blinn", "green-matte", "gold-blinn",
                                  "white-phong"};

std::string header(const std::string& name, const std::string& description, int width, int height) {
    return fmt::format(
        "{{\n  \"format\": \"shadeval-scene/1\",\n  \"name\": \"{}\",\n"
        "  \"description\": \"{}\",\n"
        "  \"_generator\": \"perf/scale_scenes.cpp (scale_sweep --write-scenes); deterministic\",\n"
        "  \"image\": {{ \"width\": {}, \"height\": {}, \"samples_per_pixel\": 1 }},\n"
        "  \"background\": [0.05, 0.06, 0.08],\n  \"ambient\": [0.15, 0.15, 0.15],\n",
        name, description, width, height);
}

std::string camera(const Vec& eye, const Vec& look_at, double fov_y) {
    return fmt::format(
        "  \"camera\": {{ \"type\": \"perspective\", \"position\": {}, \"look_at\": {}, "
        "\"up\": [0, 1, 0], \"fov_y\": {} }},\n",
        vec(eye), vec(look_at), fov_y);
}

std::string lights(const Vec& point) {
    return fmt::format(
        "  \"lights\": [\n"
        "    {{ \"type\": \"point\", \"position\": {}, \"color\": [1, 0.95, 0.9], "
        "\"intensity\": 0.5, \"shadows\": true }},\n"
        "    {{ \"type\": \"directional\", \"direction\": [-0.45, -1, -0.3], "
        "\"color\": [0.9, 0.95, 1], \"intensity\": 0.55, \"shadows\": true }}\n  ],\n",
        vec(point));
}

std::string write_crowd(const ScalePoint& p, const fs::path& dir, double scale, ScaleScene& s) {
    SplitMix64 rng(0x5CA1E5EEDull ^ uint64_t(p.n));
    const long side = long(std::ceil(std::sqrt(double(p.n))));
    const long rows = (p.n + side - 1) / side;
    std::string objects;
    Vec lo = {INFINITY, 0.0, INFINITY}, hi = {-INFINITY, 0.0, -INFINITY};
    auto grow = [&](const Vec& a, const Vec& b) {
        for (int c = 0; c < 3; ++c) lo[size_t(c)] = std::min(lo[size_t(c)], a[size_t(c)]);
        for (int c = 0; c < 3; ++c) hi[size_t(c)] = std::max(hi[size_t(c)], b[size_t(c)]);
    };
    for (long i = 0; i < p.n; ++i) {
        // A jittered grid of unit cells; neighbours may touch or overlap a little.
        const double cx = double(i % side) - 0.5 * double(side - 1) + rng.uniform(-0.3, 0.3);
        const double cz = double(i / side) - 0.5 * double(rows - 1) + rng.uniform(-0.3, 0.3);
        const char* material = kObjectMaterials[rng.below(5)];
        if (rng.below(6) == 0) {
            const double hx = rng.uniform(0.12, 0.38), hz = rng.uniform(0.12, 0.38);
            const double top = rng.uniform(0.2, 1.4);
            const Vec bmin = {r4(cx - hx), 0.01, r4(cz - hz)},
                      bmax = {r4(cx + hx), r4(top), r4(cz + hz)};
            objects += fmt::format(
                "    {{ \"type\": \"box\", \"min\": {}, \"max\": {}, \"material\": \"{}\" }},\n",
                vec(bmin), vec(bmax), material);
            grow(bmin, bmax);
            ++s.boxes;
        } else {
            // Mostly small, now and then a large one over its neighbours.
            const double radius =
                r4(rng.below(20) == 0 ? rng.uniform(0.45, 0.75) : rng.uniform(0.12, 0.42));
            const Vec c = {r4(cx), r4(radius + rng.uniform(0.01, 0.1)), r4(cz)};
            objects += fmt::format(
                "    {{ \"type\": \"sphere\", \"center\": {}, \"radius\": {}, \"material\": \"{}\" "
                "}},\n",
                vec(c), radius, material);
            grow(sub(c, {radius, radius, radius}), add(c, {radius, radius, radius}));
            ++s.spheres;
        }
    }
    objects +=
        "    { \"type\": \"plane\", \"point\": [0, 0, 0], \"normal\": [0, 1, 0], \"material\": "
        "\"ground\" }\n";
    s.planes = 1;
    s.width = scaled_size(480, scale);
    s.height = scaled_size(360, scale);
    // From above at an angle: 50 degrees up, 30 degrees round from +z, the crowd's box
    // filling 92 % of the frame.
    const Vec target = {0.5 * (lo[0] + hi[0]), 0.0, 0.5 * (lo[2] + hi[2])};
    const double el = 50.0 * M_PI / 180.0, az = 30.0 * M_PI / 180.0;
    const Vec view = {std::sin(az) * std::cos(el), std::sin(el), std::cos(az) * std::cos(el)};
    const double fov = 40.0;
    const double d =
        framing_distance(target, view, lo, hi, fov, double(s.width) / double(s.height), 0.92);
    const double extent = std::max(hi[0] - lo[0], hi[2] - lo[2]);
    const Vec light = {target[0] + 0.3 * extent, 0.8 * extent + 4.0, target[2] + 0.2 * extent};
    std::string text = header(
        s.name,
        fmt::format("Scale sweep: {} bounded objects (spheres: {}, boxes: {}) on a ground plane "
                    "in a jittered grid, two shadowed lights.",
                    p.n, s.spheres, s.boxes),
        s.width, s.height);
    text += camera(add(target, scaled(view, d)), target, fov);
    text += lights(light);
    text += kMaterials;
    text += "  \"objects\": [\n" + objects + "  ]\n}\n";
    s.json = dir / (s.name + ".json");
    return write_text_atomically(s.json, text);
}

// The bumpy torus at (u, v), both in [0, 2 pi): tube radius modulated by two waves.
Vec torus(double u, double v) {
    const double major = 1.5, minor = 0.55;
    const double rho = minor * (1.0 + 0.22 * std::sin(6.0 * u) * std::sin(3.0 * v) +
                                0.06 * std::sin(17.0 * u) * std::cos(9.0 * v));
    return {(major + rho * std::cos(v)) * std::cos(u), rho * std::sin(v),
            (major + rho * std::cos(v)) * std::sin(u)};
}

std::string write_mesh(const ScalePoint& p, const fs::path& dir, double scale, ScaleScene& s) {
    // nu x nv vertices on the torus (nu = 2 nv around the ring), 2 nu nv triangles.
    const long nv = std::max(2L, std::lround(std::sqrt(double(p.n) / 4.0)));
    const long nu = std::max(3L, std::lround(double(p.n) / (2.0 * double(nv))));
    const size_t count = size_t(nu) * size_t(nv);
    std::vector<Vec> pos(count), normal(count, Vec{0.0, 0.0, 0.0});
    for (long j = 0; j < nv; ++j)
        for (long i = 0; i < nu; ++i)
            pos[size_t(j * nu + i)] =
                torus(2.0 * M_PI * double(i) / double(nu), 2.0 * M_PI * double(j) / double(nv));
    // Positions as written (6 decimals): the normals are the normalised sums of the written
    // facets' crosses, as the scene format computes them, and the winding is outward.
    std::vector<std::array<long, 3>> tris;
    tris.reserve(2 * count);
    for (long j = 0; j < nv; ++j)
        for (long i = 0; i < nu; ++i) {
            const long a = j * nu + i, b = j * nu + (i + 1) % nu;
            const long c = ((j + 1) % nv) * nu + (i + 1) % nu, d = ((j + 1) % nv) * nu + i;
            tris.push_back({a, d, c});
            tris.push_back({a, c, b});
        }
    fmt::memory_buffer obj;
    fmt::format_to(std::back_inserter(obj),
                   "# perf/scale_scenes.cpp: a bumpy torus, {} x {} vertices, {} triangles\n", nu,
                   nv, tris.size());
    for (Vec& v : pos) {
        for (double& c : v) c = std::round(c * 1e6) / 1e6;
        fmt::format_to(std::back_inserter(obj), "v {:.6f} {:.6f} {:.6f}\n", v[0], v[1], v[2]);
    }
    for (const auto& t : tris) {
        const Vec n = cross(sub(pos[size_t(t[1])], pos[size_t(t[0])]),
                            sub(pos[size_t(t[2])], pos[size_t(t[0])]));
        for (long k : t) normal[size_t(k)] = add(normal[size_t(k)], n);
    }
    for (const Vec& n : normal) {
        const Vec u = normalized(n);
        fmt::format_to(std::back_inserter(obj), "vn {:.6f} {:.6f} {:.6f}\n", u[0], u[1], u[2]);
    }
    for (const auto& t : tris)
        fmt::format_to(std::back_inserter(obj), "f {0}//{0} {1}//{1} {2}//{2}\n", t[0] + 1,
                       t[1] + 1, t[2] + 1);
    s.triangles = long(tris.size());
    s.vertices = long(count);
    s.planes = 1;
    s.width = scaled_size(640, scale);
    s.height = scaled_size(480, scale);
    s.obj = dir / (s.name + ".obj");
    // Tilted 50 degrees about x, then 25 about z: the ring's upper half shadows its lower
    // inside, and the ring shadows the ground. The ground is 0.25 below its lowest point
    // (|p| <= 1.5 + 0.55 * 1.28 for every vertex).
    const double ground = -(1.5 + 0.55 * 1.28) - 0.25;
    std::string text = header(s.name,
                              fmt::format("Scale sweep: a smooth bumpy torus of {} triangles "
                                          "({} shared vertices, OBJ normals) over a ground "
                                          "plane, two shadowed lights.",
                                          s.triangles, s.vertices),
                              s.width, s.height);
    text += camera({1.2, 3.2, 7.2}, {0.0, -0.5, 0.0}, 40.0);
    text += lights({3.0, 6.0, 4.0});
    text += kMaterials;
    text += fmt::format(
        "  \"objects\": [\n"
        "    {{ \"type\": \"mesh\", \"file\": \"{}\", \"smooth\": true, \"material\": "
        "\"blue-blinn\",\n"
        "      \"transform\": {{ \"rotate\": [50, 0, 25] }} }},\n"
        "    {{ \"type\": \"plane\", \"point\": [0, {}, 0], \"normal\": [0, 1, 0], \"material\": "
        "\"ground\" }}\n  ]\n}}\n",
        s.obj.filename().string(), r4(ground));
    s.json = dir / (s.name + ".json");
    // The scene last: its OBJ is in place before anything can read it.
    return write_texts_atomically({{s.json, text}, {s.obj, fmt::to_string(obj)}});
}

}  // namespace

std::string write_scene(const ScalePoint& p, const fs::path& dir, double scale, ScaleScene& out) {
    out = ScaleScene{};
    out.point = p;
    out.name = point_name(p);
    if (!(scale > 0.0) || !std::isfinite(scale)) return "the scale must be a number > 0";
    std::error_code ec;
    fs::create_directories(dir, ec);
    if (ec) return fmt::format("{}: cannot create the folder: {}", dir.string(), ec.message());
    return p.kind == ScaleKind::Crowd ? write_crowd(p, dir, scale, out)
                                      : write_mesh(p, dir, scale, out);
}

}  // namespace shadeval::perf
