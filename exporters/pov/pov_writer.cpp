// The .pov text. Every mapping below is checked against the Debian binary in tests/pov_test.cpp;
// the POV-Ray facts it relies on, and the mapping, are in docs/povray.md.
#include "exporters/pov/pov_writer.h"

#include <algorithm>
#include <cmath>
#include <iterator>
#include <limits>

#include <fmt/format.h>
#include <glm/geometric.hpp>

namespace shadeval::pov {

namespace {

using Buffer = fmt::memory_buffer;

// Round-trip exact (the issue asks for %.17g; POV-Ray reads numbers as double).
std::string num(double v) {
    return fmt::format("{:.17g}", v == 0.0 ? 0.0 : v);
}
std::string vec(const dvec3& v) {
    return fmt::format("<{}, {}, {}>", num(v.x), num(v.y), num(v.z));
}

// POV-Ray is single-precision in places (mesh vertices, colours): the model is
// translation-invariant, so everything is written relative to the eye, subtracted in double.
dvec3 rel(const Scene& s, const dvec3& p) {
    return p - s.camera.position;
}

// The comment block with the scene's own words: sanitised, wrapped at 90 columns.
void write_comment(Buffer& b, std::string_view label, std::string_view text) {
    const std::string safe = comment_safe(text);
    std::string line = fmt::format("// {}:", label);
    size_t i = 0;
    while (i < safe.size()) {
        while (i < safe.size() && safe[i] == ' ') ++i;
        size_t j = i;
        while (j < safe.size() && safe[j] != ' ') ++j;
        if (j == i) break;
        if (line.size() + 1 + (j - i) > 90 && line.size() > 3) {
            fmt::format_to(std::back_inserter(b), "{}\n", line);
            line = "//  ";
        }
        line += ' ';
        line.append(safe, i, j - i);
        i = j;
    }
    fmt::format_to(std::back_inserter(b), "{}\n", line);
}

// POV-Ray condition for "this pass is being rendered": pass 0 (by hand) renders every light.
std::string in_pass(int pass) {
    return fmt::format("(Shadeval_Pass = 0 | Shadeval_Pass = {})", pass);
}

void write_header(Buffer& b, const Scene& s, const std::vector<Pass>& ps) {
    auto out = std::back_inserter(b);
    fmt::format_to(out,
                   "// Exported by shadeval from the shadeval-scene/1 file below; see\n"
                   "// docs/povray.md for the mapping. Render with: povray {}.ini\n",
                   file_stem(s));
    write_comment(b, "scene", s.name);
    if (!s.description.empty()) write_comment(b, "description", s.description);
    for (const auto& d : model_differences(s))
        write_comment(b, fmt::format("model difference [{}]", d.id), d.detail);
    fmt::format_to(out,
                   "// Coordinates are relative to the camera position {} (subtracted in\n"
                   "// double): POV-Ray keeps some values in single precision.\n",
                   vec(s.camera.position));
    fmt::format_to(
        out,
        "\n#version 3.7;\n"
        "// assumed_gamma 1: linear colours (else legacy gamma mode); ambient_light 1:\n"
        "// each finish's ambient is ka * Ia itself.\n"
        "global_settings {{ assumed_gamma 1.0 ambient_light rgb 1 }}\n\n"
        "// Every radiance is multiplied by Shadeval_Scale (the runner renders with 1/k\n"
        "// to stay inside the 16-bit PNG's [0, 1] and rescales).\n"
        "#ifndef (Shadeval_Scale) #declare Shadeval_Scale = 1; #end\n");
    if (ps.size() > 1)
        fmt::format_to(out,
                       "// Lights differ in `shadows`: pass 1 and pass 2 summed are the scene\n"
                       "// (Declare=Shadeval_Pass=1, =2). Pass 0 (default) is a preview only:\n"
                       "// every light at once, all casting shadows.\n");
    else
        fmt::format_to(out, "// One pass: Shadeval_Pass 0 and 1 are the same image.\n");
    fmt::format_to(out,
                   "#ifndef (Shadeval_Pass) #declare Shadeval_Pass = 0; #end\n"
                   "// The ambient term and the background belong to pass 1 only.\n"
                   "#declare Shadeval_Ambient = (Shadeval_Pass <= 1);\n");
    std::string no_shadow = "false";
    for (size_t p = 0; p < ps.size(); ++p)
        if (!ps[p].shadows) no_shadow = ps.size() == 1 ? in_pass(1) : "(Shadeval_Pass = 2)";
    fmt::format_to(out,
                   "// In a pass of lights with `shadows: false` no object casts shadows.\n"
                   "#declare Shadeval_No_Shadow = {};\n\n",
                   no_shadow);
}

void write_camera(Buffer& b, const Scene& s) {
    const Camera& c = s.camera;
    const dvec3 f = c.forward(), r = c.right(), u = c.true_up();
    const double aspect = s.image.aspect();
    auto out = std::back_inserter(b);
    if (c.type == CameraType::Perspective) {
        // POV-Ray's ray through pixel centre (x, y) is D + (x/W - 1/2) R + (1/2 - y/H) U;
        // times 2 tan(fov/2) that is the spec's f + x' aspect tan r + y' tan u.
        const double t = std::tan(c.fov_y * (3.14159265358979323846 / 360.0));
        fmt::format_to(out,
                       "// Perspective, fov_y {} degrees: direction f / (2 tan(fov_y/2)), right\n"
                       "// r * aspect, up u give the spec's pixel-centre rays exactly.\n"
                       "camera {{\n  perspective\n  location <0, 0, 0>\n  direction {}\n"
                       "  right {}\n  up {}\n}}\n\n",
                       num(c.fov_y), vec(f / (2.0 * t)), vec(r * aspect), vec(u));
    } else {
        // Orthographic: origin = location + (x/W - 1/2) R + (1/2 - y/H) U, direction D.
        fmt::format_to(out,
                       "// Orthographic, height {}: right r * aspect * height, up u * height.\n"
                       "camera {{\n  orthographic\n  location <0, 0, 0>\n  direction {}\n"
                       "  right {}\n  up {}\n}}\n\n",
                       num(c.height), vec(f), vec(r * (aspect * c.height)), vec(u * c.height));
    }
}

void write_lights(Buffer& b, const Scene& s, const std::vector<Pass>& ps) {
    auto out = std::back_inserter(b);
    const double far = parallel_light_distance(s);
    for (size_t p = 0; p < ps.size(); ++p)
        for (int i : ps[p].lights) {
            const Light& l = s.lights[size_t(i)];
            fmt::format_to(out, "// Light {} ({}, shadows {}), pass {}.\n#if {}\n", i,
                           l.type == LightType::Point ? "point" : "directional",
                           l.shadows ? "true" : "false", p + 1, in_pass(int(p) + 1));
            if (l.type == LightType::Directional) {
                // parallel: constant L = -direction; placed beyond every finite object.
                fmt::format_to(out,
                               "light_source {{\n  {}\n  color rgb {} * Shadeval_Scale\n"
                               "  parallel\n  point_at <0, 0, 0>\n}}\n",
                               vec(-far * l.direction), vec(l.radiance()));
            } else if (l.falloff == Falloff::None) {
                fmt::format_to(out, "light_source {{\n  {}\n  color rgb {} * Shadeval_Scale\n}}\n",
                               vec(rel(s, l.position)), vec(l.radiance()));
            } else {
                const double fd = kInverseSquareFadeDistance;
                fmt::format_to(out,
                               "// inverse_square: 2 fd^2 / (fd^2 + d^2) times 1 / (2 fd^2) is\n"
                               "// I / (d^2 + fd^2), relative error fd^2 / d^2.\n"
                               "light_source {{\n  {}\n  color rgb {} * ({} * Shadeval_Scale)\n"
                               "  fade_distance {}\n  fade_power 2\n}}\n",
                               vec(rel(s, l.position)), vec(l.radiance()), num(1.0 / (2 * fd * fd)),
                               num(fd));
            }
            fmt::format_to(out, "#end\n");
        }
    fmt::format_to(out, "\n");
}

void write_materials(Buffer& b, const Scene& s) {
    auto out = std::back_inserter(b);
    fmt::format_to(out,
                   "// Materials: every finish value explicit (POV-Ray's defaults differ).\n"
                   "// ambient ka * Ia (POV multiplies it by the pigment C), diffuse kd\n"
                   "// (brilliance 1: Lambert), phong ks / phong_size n for Phong (R.V)^n,\n"
                   "// specular ks / roughness 1/n for Blinn (N.H)^n; no C on highlights.\n");
    for (size_t i = 0; i < s.materials.size(); ++i) {
        const Material& m = s.materials[i];
        const bool phong = m.specular == SpecularModel::Phong;
        // roughness = 1/n; n = 0 (S = 1) becomes an exponent of 1e-300, which pow rounds to 1.
        const double roughness = m.shininess > 1e-300 ? 1.0 / m.shininess : 1e300;
        write_comment(b, fmt::format("material {}", i), m.name);
        fmt::format_to(out,
                       "#declare Shadeval_Material_{} = texture {{\n"
                       "  pigment {{ rgb {} }}\n"
                       "  finish {{\n"
                       "    ambient rgb {} * (Shadeval_Scale * Shadeval_Ambient)\n"
                       "    emission 0\n    diffuse {}\n    brilliance 1\n    crand 0\n"
                       "    phong {}\n    phong_size {}\n"
                       "    specular {}\n    roughness {}\n"
                       "    metallic 0\n    reflection {{ 0 }}\n  }}\n}}\n",
                       i, vec(m.color), vec(m.ka * s.ambient), num(m.kd), num(phong ? m.ks : 0.0),
                       num(phong ? m.shininess : 40.0), num(phong ? 0.0 : m.ks),
                       num(phong ? 0.05 : roughness));
    }
    fmt::format_to(out, "\n");
}

void write_mesh(Buffer& b, const Scene& s, const Mesh& m) {
    auto out = std::back_inserter(b);
    fmt::format_to(out, "mesh2 {{\n  vertex_vectors {{\n    {}", m.positions.size());
    for (const auto& p : m.positions) fmt::format_to(out, ",\n    {}", vec(rel(s, p)));
    fmt::format_to(out, "\n  }}\n");
    if (m.smooth) {
        // Corner normals as the loader keeps them: unit vectors (given ones normalised,
        // computed ones the normalised facet sums), which POV-Ray normalises again on parse.
        fmt::format_to(out, "  normal_vectors {{\n    {}", m.normals.size());
        for (const auto& n : m.normals) fmt::format_to(out, ",\n    {}", vec(n));
        fmt::format_to(out, "\n  }}\n");
    }
    fmt::format_to(out, "  face_indices {{\n    {}", m.triangles.size());
    for (const auto& t : m.triangles) fmt::format_to(out, ",\n    <{}, {}, {}>", t[0], t[1], t[2]);
    fmt::format_to(out, "\n  }}\n");
    if (m.smooth) {
        fmt::format_to(out, "  normal_indices {{\n    {}", m.normal_indices.size());
        for (const auto& t : m.normal_indices)
            fmt::format_to(out, ",\n    <{}, {}, {}>", t[0], t[1], t[2]);
        fmt::format_to(out, "\n  }}\n");
    }
}

void write_objects(Buffer& b, const Scene& s) {
    auto out = std::back_inserter(b);
    for (size_t i = 0; i < s.objects.size(); ++i) {
        const Object& o = s.objects[i];
        fmt::format_to(out, "// Object {}.\n", i);
        std::visit(
            [&](const auto& shape) {
                using T = std::decay_t<decltype(shape)>;
                if constexpr (std::is_same_v<T, Sphere>) {
                    fmt::format_to(out, "sphere {{\n  {}, {}\n", vec(rel(s, shape.center)),
                                   num(shape.radius));
                } else if constexpr (std::is_same_v<T, Plane>) {
                    // POV-Ray's plane is N.x = d.
                    fmt::format_to(out, "plane {{\n  {}, {}\n", vec(shape.normal),
                                   num(glm::dot(shape.normal, rel(s, shape.point))));
                } else if constexpr (std::is_same_v<T, Box>) {
                    fmt::format_to(out, "box {{\n  {}, {}\n", vec(rel(s, shape.min)),
                                   vec(rel(s, shape.max)));
                } else {
                    write_mesh(b, s, shape);
                }
            },
            o.shape);
        fmt::format_to(out,
                       "  texture {{ Shadeval_Material_{} }}\n"
                       "  #if (Shadeval_No_Shadow) no_shadow #end\n}}\n",
                       o.material);
    }
}

}  // namespace

std::vector<Pass> passes(const Scene& scene) {
    Pass with, without;
    with.shadows = true;
    without.shadows = false;
    for (size_t i = 0; i < scene.lights.size(); ++i)
        (scene.lights[i].shadows ? with : without).lights.push_back(int(i));
    std::vector<Pass> out;
    if (!with.lights.empty() || without.lights.empty()) out.push_back(with);
    if (!without.lights.empty()) out.push_back(without);
    out.front().ambient = true;
    return out;
}

double parallel_light_distance(const Scene& scene) {
    double extent = 0.0;
    auto grow = [&](const dvec3& p, double r) {
        extent = std::max(extent, glm::length(rel(scene, p)) + r);
    };
    for (const auto& o : scene.objects)
        std::visit(
            [&](const auto& shape) {
                using T = std::decay_t<decltype(shape)>;
                if constexpr (std::is_same_v<T, Sphere>) {
                    grow(shape.center, shape.radius);
                } else if constexpr (std::is_same_v<T, Box>) {
                    grow(shape.min, glm::length(shape.max - shape.min));
                } else if constexpr (std::is_same_v<T, Mesh>) {
                    for (const auto& p : shape.positions) grow(p, 0.0);
                }
            },
            o.shape);
    return std::max(1e6, 4.0 * extent);
}

std::string file_stem(const Scene& scene) {
    const bool ok = !scene.name.empty() && scene.name.size() <= 200 &&
                    std::all_of(scene.name.begin(), scene.name.end(), [](char c) {
                        return (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '-';
                    });
    return ok ? scene.name : "scene";
}

std::string comment_safe(std::string_view text) {
    std::string s;
    for (char ch : text) {
        const auto c = static_cast<unsigned char>(ch);
        if (c < 32 || c == 127)
            s += ' ';
        else if (c >= 128)
            s += '?';
        else
            s += ch;
    }
    // No "/*" or "*/" (block comments nest in POV-Ray) and no "//" games: break them up.
    for (size_t i = 0; i + 1 < s.size(); ++i)
        if ((s[i] == '/' && s[i + 1] == '*') || (s[i] == '*' && s[i + 1] == '/')) s[i + 1] = ' ';
    return s;
}

void write(const Scene& scene, std::ostream& out) {
    const std::vector<Pass> ps = passes(scene);
    Buffer b;
    write_header(b, scene, ps);
    write_camera(b, scene);
    fmt::format_to(std::back_inserter(b),
                   "// Background (pass 1 only), with a scale of its own so that the runner can\n"
                   "// render a bright background apart from the (dimmer) surfaces.\n"
                   "#ifndef (Shadeval_Background_Scale)\n"
                   "  #declare Shadeval_Background_Scale = Shadeval_Scale;\n#end\n"
                   "background {{ rgb {} * (Shadeval_Background_Scale * Shadeval_Ambient) }}\n\n",
                   vec(scene.background));
    write_lights(b, scene, ps);
    write_materials(b, scene);
    write_objects(b, scene);
    out.write(b.data(), std::streamsize(b.size()));
}

void write_ini(const Scene& scene, const std::string& pov_file, std::ostream& out) {
    const int k = scene.image.k;
    const std::string stem = std::filesystem::path(pov_file).stem().string();
    out << "; POV-Ray options for " << comment_safe(scene.name) << " (exported by shadeval).\n"
        << "; 16-bit linear PNG; samples_per_pixel " << k * k << " is rendered at " << k
        << "x the size with one ray per pixel centre: box-average " << k << " x " << k
        << " blocks to get the scene's image.\n"
        << "Input_File_Name=" << pov_file << "\n"
        << "Width=" << scene.image.width * k << "\nHeight=" << scene.image.height * k << "\n"
        << "Antialias=Off\nOutput_File_Type=N\nBits_Per_Color=16\nFile_Gamma=1.0\n"
        << "Display=Off\nVerbose=Off\nOutput_File_Name=" << stem << ".png\n";
    const size_t n = passes(scene).size();
    if (n > 1) {
        out << "; Lights differ in `shadows`: render each section (povray " << stem
            << ".ini[pass1] and [pass2]) and add the images.\n";
        for (size_t p = 1; p <= n; ++p)
            out << "[pass" << p << "]\nDeclare=Shadeval_Pass=" << p << "\nOutput_File_Name=" << stem
                << "_pass" << p << ".png\n";
    }
}

}  // namespace shadeval::pov
