// The .pov text. Every mapping below is checked against the Debian binary in
// tests/exporters/pov_test.cpp; the POV-Ray facts it relies on, and the mapping, are in
// docs/povray.md.
#include "exporters/pov/pov_writer.h"

#include <algorithm>
#include <cmath>
#include <iterator>
#include <limits>

#include <fmt/format.h>
#include <fmt/ranges.h>
#include <glm/geometric.hpp>
#include <nlohmann/json.hpp>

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

void write_header(Buffer& b, const Scene& s, const std::vector<Pass>& ps, double hand_scale) {
    auto out = std::back_inserter(b);
    fmt::format_to(out,
                   "// Exported by shadeval from the shadeval-scene/1 file below; see\n"
                   "// docs/povray.md for the mapping. Render with: povray {}.ini\n",
                   file_stem(s));
    if (hand_scale > 0.0)
        fmt::format_to(out,
                       "// The .ini renders with Shadeval_Scale = 1/K, K = {} (no value reaches\n"
                       "// the 16-bit PNG's 1), into {}; `shadeval readback` multiplies by K,\n"
                       "// sums and box-averages (K and the passes: {}{}).\n",
                       num(hand_scale), fmt::join(pass_images(s), ", "), file_stem(s),
                       kSidecarSuffix);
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
    if (ps.size() > 1)
        fmt::format_to(out,
                       "// Undeclared in an animation (the .ini's frames 1..{}), the pass is the\n"
                       "// frame number.\n"
                       "#ifndef (Shadeval_Pass)\n"
                       "  #if (clock_on) #declare Shadeval_Pass = frame_number;\n"
                       "  #else #declare Shadeval_Pass = 0; #end\n#end\n",
                       ps.size());
    else
        fmt::format_to(out, "#ifndef (Shadeval_Pass) #declare Shadeval_Pass = 0; #end\n");
    fmt::format_to(out,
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
        const Finish f = finish_for(m);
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
                       i, vec(m.color), vec(m.ka * s.ambient), num(m.kd), num(f.phong),
                       num(f.phong_size), num(f.specular), num(f.roughness));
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

void write(const Scene& scene, std::ostream& out, double hand_scale) {
    const std::vector<Pass> ps = passes(scene);
    Buffer b;
    write_header(b, scene, ps, hand_scale);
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

bool needs_sample_maximum(const Scene& scene) {
    return std::any_of(scene.lights.begin(), scene.lights.end(), [](const Light& l) {
        return l.type == LightType::Point && l.falloff == Falloff::InverseSquare;
    });
}

double analytic_bound(const Scene& scene) {
    double b = std::max({scene.background.x, scene.background.y, scene.background.z});
    for (const auto& m : scene.materials)
        for (int c = 0; c < 3; ++c) {
            double v = m.ka * m.color[c] * scene.ambient[c];
            for (const auto& l : scene.lights) v += l.radiance()[c] * (m.kd * m.color[c] + m.ks);
            b = std::max(b, v);
        }
    return std::max(1e-3, 1.05 * b);
}

std::string ini_path_problem(const std::filesystem::path& path) {
    for (const char ch : path.string()) {
        const auto c = static_cast<unsigned char>(ch);
        if (c < 32 || c == 127 || ch == '"' || ch == ';')
            return fmt::format(
                "{}: a POV-Ray .ini cannot hold this path (it contains a '\"', ';' or control "
                "character); expected a folder whose absolute path has none",
                path.string());
    }
    return {};
}

std::vector<std::string> pass_images(const Scene& scene) {
    const std::string stem = file_stem(scene);
    const size_t n = passes(scene).size();
    if (n == 1) return {stem + ".png"};
    std::vector<std::string> out;
    // POV-Ray appends the frame number, padded to the digits of Final_Frame.
    const int digits = int(std::to_string(n).size());
    for (size_t p = 1; p <= n; ++p) out.push_back(fmt::format("{}{:0{}}.png", stem, p, digits));
    return out;
}

void write_ini(const Scene& scene, const HandRender& hand, std::ostream& out) {
    const int k = scene.image.k;
    const std::string stem = file_stem(scene);
    const std::vector<std::string> images = pass_images(scene);
    const size_t n = images.size();
    out << "; POV-Ray options for " << comment_safe(scene.name) << " (exported by shadeval).\n"
        << "; Render from any folder: povray " << (hand.dir / (stem + ".ini")).string() << "\n"
        << "; Paths are absolute: POV-Ray resolves relative ones against the current folder,\n"
        << "; not this file's. After moving the folder, export again (or edit them).\n"
        << "; 16-bit linear PNG, clipped to [0, 1]: every radiance is multiplied by\n"
        << "; Shadeval_Scale = 1/K, K = " << fmt::format("{:.17g}", hand.scale)
        << " (the analytic bound "
        << "ka C Ia + sum I_L (kd C + ks), background; with inverse_square lights at least\n"
        << "; 1.25 x the reference's largest sample), so nothing clips; radiance = value x K.\n"
        << "; samples_per_pixel " << k * k << " is rendered at " << k
        << "x the size with one ray per pixel centre: box-average " << k << " x " << k
        << " blocks to get the scene's image.\n";
    if (n > 1)
        out << "; Lights differ in `shadows`: the " << n
            << " passes are the frames of an animation (Shadeval_Pass = frame_number), one image "
               "each ("
            << fmt::format("{}", fmt::join(images, ", ")) << "), to be added.\n";
    out << "; `shadeval readback " << hand.dir.string()
        << " -o OUT.exr` does all of that (it reads " << stem << kSidecarSuffix << ").\n"
        << "Input_File_Name=\"" << (hand.dir / (stem + ".pov")).string() << "\"\n"
        << "Output_File_Name=\"" << (hand.dir / (stem + ".png")).string() << "\"\n"
        << "Width=" << scene.image.width * k << "\nHeight=" << scene.image.height * k << "\n"
        << "Antialias=Off\nOutput_File_Type=N\nBits_Per_Color=16\nFile_Gamma=1.0\n"
        << "Display=Off\nVerbose=Off\n"
        << fmt::format("Declare=Shadeval_Scale={:.17g}\n", 1.0 / hand.scale);
    if (n > 1) out << "Initial_Frame=1\nFinal_Frame=" << n << "\n";
}

std::string sidecar_json(const Scene& scene, double scale) {
    const std::vector<Pass> ps = passes(scene);
    const std::vector<std::string> images = pass_images(scene);
    nlohmann::json j;
    j["format"] = kSidecarFormat;
    j["scene"] = scene.name;
    j["width"] = scene.image.width;
    j["height"] = scene.image.height;
    j["k"] = scene.image.k;
    j["scale"] = scale;
    j["ini"] = file_stem(scene) + ".ini";
    j["pov"] = file_stem(scene) + ".pov";
    j["passes"] = nlohmann::json::array();
    for (size_t p = 0; p < ps.size(); ++p)
        j["passes"].push_back({{"image", images[p]},
                               {"lights", ps[p].lights},
                               {"shadows", ps[p].shadows},
                               {"ambient", ps[p].ambient}});
    return j.dump(2) + "\n";
}

}  // namespace shadeval::pov
