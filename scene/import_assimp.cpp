// assimp's scene -> shadeval-scene/1 JSON and world-space OBJ meshes. The value rules are in
// import_mapping.cpp; this file reads assimp's structures, repairs or skips what the scene
// format rejects (counted), frames the camera and places the default lights.
#include "scene/import_assimp.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstring>
#include <map>
#include <set>
#include <system_error>

#include <assimp/DefaultIOSystem.h>
#include <assimp/MemoryIOWrapper.h>
#include <assimp/postprocess.h>
#include <assimp/scene.h>
#include <assimp/version.h>
#include <fmt/format.h>
#include <iconv.h>
#include <assimp/DefaultLogger.hpp>
#include <assimp/Importer.hpp>
#include <assimp/LogStream.hpp>
#include <glm/geometric.hpp>
#include <glm/mat3x3.hpp>
#include <glm/mat4x4.hpp>
#include <glm/matrix.hpp>

#include "core/cleanup.h"
#include "core/image.h"
#include "core/image_io.h"
#include "scene/import_obj_numbers.h"
#include "scene/loader.h"

namespace shadeval {

namespace fs = std::filesystem;
using dmat4 = glm::dmat4;
using dmat3 = glm::dmat3;

namespace {

// --camera auto (docs/import.md): the bounding sphere seen from this direction (right, up,
// front of the model in its own y-up frame), filling the narrower field of view with a margin.
const dvec3 kAutoViewDirection = glm::normalize(dvec3(0.5, 0.4, 1.0));
constexpr double kAutoFovY = 35.0;
constexpr double kAutoMargin = 1.15;  // the sphere's radius times this fits the view
// --lights default: a key and a fill light in the camera's frame (toward the light), plus an
// ambient term so ka shows.
const dvec3 kKeyToLight{-0.5, 0.6, 0.6};  // (right, up, back toward the camera)
constexpr double kKeyIntensity = 0.8;
const dvec3 kFillToLight{0.7, 0.15, 0.7};
constexpr double kFillIntensity = 0.3;
constexpr double kDefaultAmbient = 0.1;
constexpr int kDefaultWidth = 320, kDefaultHeight = 240;

// assimp's warnings and errors while reading, kept for the report (assimp's logger is
// process-wide; the importer runs once per process).
class CaptureStream : public Assimp::LogStream {
  public:
    explicit CaptureStream(std::vector<std::string>* out) : out_(out) {}
    void write(const char* message) override {
        std::string m = message ? message : "";
        while (!m.empty() && (m.back() == '\n' || m.back() == '\r')) m.pop_back();
        out_->push_back(m);
    }

  private:
    std::vector<std::string>* out_;
};

struct LoggerScope {
    std::vector<std::string> messages;
    LoggerScope() {
        Assimp::DefaultLogger::create("", Assimp::Logger::NORMAL, 0);
        // The logger owns the stream and deletes it in kill().
        Assimp::DefaultLogger::get()->attachStream(new CaptureStream(&messages),
                                                   Assimp::Logger::Warn | Assimp::Logger::Err);
    }
    ~LoggerScope() { Assimp::DefaultLogger::kill(); }
    LoggerScope(const LoggerScope&) = delete;
    LoggerScope& operator=(const LoggerScope&) = delete;
};

// Files assimp opens (the model, its MTL files, ...) with a byte-order mark are handed to it
// as plain UTF-8: a UTF-8 mark is dropped, UTF-16 (either byte order) converted with iconv.
// assimp's OBJ reader takes neither (a UTF-8 mark spoils the first statement, UTF-16 gives no
// meshes), its COLLADA reader no UTF-16. Each conversion is noted for a warning.
class EncodingIOSystem : public Assimp::DefaultIOSystem {
  public:
    std::vector<std::string> converted;

    Assimp::IOStream* Open(const char* file, const char* mode = "rb") override {
        Assimp::IOStream* in = DefaultIOSystem::Open(file, mode);
        if (!in || !mode || mode[0] != 'r') return in;
        unsigned char bom[3] = {0, 0, 0};
        const size_t got = in->Read(bom, 1, 3);
        const bool utf8 = got == 3 && bom[0] == 0xEF && bom[1] == 0xBB && bom[2] == 0xBF;
        const bool be = got >= 2 && bom[0] == 0xFE && bom[1] == 0xFF;
        const bool le = got >= 2 && bom[0] == 0xFF && bom[1] == 0xFE;
        in->Seek(0, aiOrigin_SET);
        if (!utf8 && !be && !le) return in;
        const size_t size = in->FileSize();
        std::string raw(size, '\0');
        if (size == 0 || in->Read(raw.data(), 1, size) != size) {
            in->Seek(0, aiOrigin_SET);
            return in;
        }
        std::string text;
        if (utf8) {
            text = raw.substr(3);
        } else if (!to_utf8(raw.substr(2), be ? "UTF-16BE" : "UTF-16LE", text)) {
            in->Seek(0, aiOrigin_SET);
            return in;  // not valid UTF-16 after all: assimp's own error follows
        }
        DefaultIOSystem::Close(in);
        // assimp opens the model twice (to find its format, then to read it): noted once.
        const std::string note = fmt::format(
            "{}: {}", file,
            utf8 ? "UTF-8 byte-order mark dropped"
                 : (be ? "UTF-16BE converted to UTF-8" : "UTF-16LE converted to UTF-8"));
        if (std::find(converted.begin(), converted.end(), note) == converted.end())
            converted.push_back(note);
        auto* buf = new uint8_t[text.size() + 1];
        std::memcpy(buf, text.data(), text.size());
        buf[text.size()] = 0;
        return new Assimp::MemoryIOStream(buf, text.size(), true);
    }

  private:
    static bool to_utf8(const std::string& in, const char* from, std::string& out) {
        iconv_t cd = ::iconv_open("UTF-8", from);
        if (cd == reinterpret_cast<iconv_t>(-1)) return false;
        out.assign(in.size() * 2 + 16, '\0');
        char* src = const_cast<char*>(in.data());
        size_t src_left = in.size(), dst_left = out.size();
        char* dst = out.data();
        const size_t rc = ::iconv(cd, &src, &src_left, &dst, &dst_left);
        ::iconv_close(cd);
        if (rc == static_cast<size_t>(-1) || src_left != 0) return false;
        out.resize(out.size() - dst_left);
        return true;
    }
};

dmat4 to_dmat4(const aiMatrix4x4& m) {
    // assimp is row-major (a1..a4 the first row); GLM is column-major.
    dmat4 r(1.0);
    const float* rows[4] = {&m.a1, &m.b1, &m.c1, &m.d1};
    for (int i = 0; i < 4; ++i)
        for (int j = 0; j < 4; ++j) r[j][i] = double(rows[i][j]);
    return r;
}

dvec3 to_dvec3(const aiVector3D& v) {
    return {double(v.x), double(v.y), double(v.z)};
}
dvec3 to_dvec3(const aiColor3D& c) {
    return {double(c.r), double(c.g), double(c.b)};
}
dvec3 point(const dmat4& m, const dvec3& p) {
    return dvec3(m * glm::dvec4(p, 1.0));
}
bool finite(const dvec3& v) {
    return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z);
}

nlohmann::ordered_json vec_json(const dvec3& v) {
    return {v.x, v.y, v.z};
}

std::string scene_name_from(const fs::path& scene_file) {
    std::string out;
    for (char ch : scene_file.stem().string()) {
        const unsigned char c = static_cast<unsigned char>(ch);
        if (std::isalnum(c) && c < 128)
            out += char(std::tolower(c));
        else if (!out.empty() && out.back() != '-')
            out += '-';
    }
    while (!out.empty() && out.back() == '-') out.pop_back();
    return out.empty() ? "imported" : out;
}

SourceFormat format_of(const fs::path& model) {
    std::string ext = model.extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(),
                   [](unsigned char c) { return char(std::tolower(c)); });
    if (ext == ".obj") return SourceFormat::Mtl;
    if (ext == ".dae" || ext == ".zae") return SourceFormat::Collada;
    return SourceFormat::Other;
}

const char* format_name(SourceFormat f) {
    return f == SourceFormat::Mtl ? "OBJ/MTL" : f == SourceFormat::Collada ? "COLLADA" : "other";
}

// Node transforms by name (cameras and lights are attached to the node of their name).
void collect_nodes(const aiNode* node, const dmat4& parent, std::map<std::string, dmat4>& named,
                   std::vector<std::pair<unsigned, dmat4>>& instances,
                   std::vector<std::string>& instance_nodes, int depth) {
    if (!node || depth > 1000) return;
    const dmat4 world = parent * to_dmat4(node->mTransformation);
    named.emplace(node->mName.C_Str(), world);
    for (unsigned i = 0; i < node->mNumMeshes; ++i) {
        instances.emplace_back(node->mMeshes[i], world);
        instance_nodes.emplace_back(node->mName.C_Str());
    }
    for (unsigned i = 0; i < node->mNumChildren; ++i)
        collect_nodes(node->mChildren[i], world, named, instances, instance_nodes, depth + 1);
}

dmat4 node_transform(const std::map<std::string, dmat4>& named, const aiString& name) {
    auto it = named.find(name.C_Str());
    return it == named.end() ? dmat4(1.0) : it->second;
}

double srgb_to_linear(double v) {
    return v <= 0.04045 ? v / 12.92 : std::pow((v + 0.055) / 1.055, 2.4);
}

// The mean linear colour of a texture file (8-bit formats are taken as sRGB-encoded, float
// formats as linear). Empty optional and `error` set when it cannot be read.
std::optional<dvec3> texture_mean(const fs::path& file, std::string& error) {
    RgbImage img;
    if (auto e = read_rgb(file, img); !e.empty()) {
        error = e;
        return std::nullopt;
    }
    std::string ext = file.extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(),
                   [](unsigned char c) { return char(std::tolower(c)); });
    const bool linear = ext == ".exr" || ext == ".hdr";
    dvec3 sum(0.0);
    const size_t n = size_t(img.width) * size_t(img.height);
    for (size_t i = 0; i < n; ++i)
        for (int c = 0; c < 3; ++c) {
            const double v = std::clamp(double(img.rgb[3 * i + c]), 0.0, 1e6);
            sum[c] += linear ? v : srgb_to_linear(std::min(v, 1.0));
        }
    return sum / double(std::max<size_t>(n, 1));
}

const char* texture_type_name(aiTextureType t) {
    switch (t) {
        case aiTextureType_DIFFUSE:
            return "diffuse";
        case aiTextureType_SPECULAR:
            return "specular";
        case aiTextureType_AMBIENT:
            return "ambient";
        case aiTextureType_EMISSIVE:
            return "emissive";
        case aiTextureType_HEIGHT:
            return "height";
        case aiTextureType_NORMALS:
            return "normals";
        case aiTextureType_SHININESS:
            return "shininess";
        case aiTextureType_OPACITY:
            return "opacity";
        case aiTextureType_DISPLACEMENT:
            return "displacement";
        case aiTextureType_LIGHTMAP:
            return "lightmap";
        case aiTextureType_REFLECTION:
            return "reflection";
        default:
            return "other";
    }
}

SourceMaterial source_material(const aiMaterial* am, SourceFormat format, const fs::path& folder) {
    SourceMaterial s;
    s.format = format;
    aiString name;
    if (am->Get(AI_MATKEY_NAME, name) == AI_SUCCESS) s.name = name.C_Str();
    aiColor3D c;
    if (am->Get(AI_MATKEY_COLOR_DIFFUSE, c) == AI_SUCCESS) s.diffuse = to_dvec3(c);
    if (am->Get(AI_MATKEY_COLOR_AMBIENT, c) == AI_SUCCESS) s.ambient = to_dvec3(c);
    if (am->Get(AI_MATKEY_COLOR_SPECULAR, c) == AI_SUCCESS) s.specular = to_dvec3(c);
    if (am->Get(AI_MATKEY_COLOR_EMISSIVE, c) == AI_SUCCESS) s.emissive = to_dvec3(c);
    if (am->Get(AI_MATKEY_COLOR_REFLECTIVE, c) == AI_SUCCESS) s.reflective = to_dvec3(c);
    float f = 0.0f;
    if (am->Get(AI_MATKEY_SHININESS, f) == AI_SUCCESS) s.shininess = f;
    if (am->Get(AI_MATKEY_SHININESS_STRENGTH, f) == AI_SUCCESS) s.shininess_strength = f;
    if (am->Get(AI_MATKEY_OPACITY, f) == AI_SUCCESS) s.opacity = f;
    if (am->Get(AI_MATKEY_REFLECTIVITY, f) == AI_SUCCESS) s.reflectivity = f;
    int i = 0;
    if (am->Get(AI_MATKEY_SHADING_MODEL, i) == AI_SUCCESS) s.shading_model = i;
    if (format == SourceFormat::Mtl && am->Get("$mat.illum", 0, 0, i) == AI_SUCCESS) s.illum = i;
    for (int t = aiTextureType_DIFFUSE; t <= aiTextureType_UNKNOWN; ++t) {
        const auto type = static_cast<aiTextureType>(t);
        for (unsigned k = 0; k < am->GetTextureCount(type); ++k) {
            aiString path;
            if (am->GetTexture(type, k, &path) != AI_SUCCESS) continue;
            std::string p = path.C_Str();
            s.textures.push_back(fmt::format("{}: {}", texture_type_name(type), p));
            if (type == aiTextureType_DIFFUSE && k == 0) {
                s.diffuse_texture = p;
                if (!p.empty() && p[0] == '*') {
                    s.diffuse_texture_error = "an embedded texture";
                } else {
                    std::replace(p.begin(), p.end(), '\\', '/');
                    s.diffuse_texture_mean = texture_mean(folder / p, s.diffuse_texture_error);
                }
            }
        }
    }
    // Sanitise what the scene format requires to be finite and >= 0.
    for (dvec3* v : {&s.diffuse, &s.ambient, &s.specular, &s.emissive, &s.reflective})
        *v = finite(*v) ? glm::max(*v, dvec3(0.0)) : dvec3(0.0);
    if (!std::isfinite(s.shininess)) s.shininess = 0.0;
    if (!std::isfinite(s.shininess_strength) || s.shininess_strength < 0.0)
        s.shininess_strength = 1.0;
    if (!std::isfinite(s.opacity)) s.opacity = 1.0;
    return s;
}

// One object to write: the triangles of one mesh instance, in world space.
struct BuiltMesh {
    std::string mesh_name, node_name;
    int material = 0;  // index into the built material list
    std::vector<dvec3> positions, normals;
    std::vector<std::array<uint32_t, 3>> triangles, normal_index;
    bool smooth = false;
};

// Names in the OBJ comment as printable ASCII: the file must stay ASCII or UTF-8 text, and a
// name from the model may be neither (or hold a newline).
std::string comment_safe(const std::string& s) {
    std::string out;
    for (char ch : s) out += (ch >= 0x20 && ch < 0x7f) ? ch : '?';
    return out;
}

std::string obj_text(const BuiltMesh& m, const std::string& model_name) {
    std::string out = fmt::format(
        "# {} of {} (node {}), imported by shadeval import: world space, triangles only\n",
        m.mesh_name.empty() ? "a mesh" : "mesh " + comment_safe(m.mesh_name),
        comment_safe(model_name), comment_safe(m.node_name));
    out.reserve(out.size() + m.positions.size() * 60 + m.triangles.size() * 40);
    for (const auto& p : m.positions) out += fmt::format("v {} {} {}\n", p.x, p.y, p.z);
    if (m.smooth)
        for (const auto& n : m.normals) out += fmt::format("vn {} {} {}\n", n.x, n.y, n.z);
    for (size_t t = 0; t < m.triangles.size(); ++t) {
        const auto& tri = m.triangles[t];
        if (m.smooth) {
            const auto& ni = m.normal_index[t];
            out += fmt::format("f {}//{} {}//{} {}//{}\n", tri[0] + 1, ni[0] + 1, tri[1] + 1,
                               ni[1] + 1, tri[2] + 1, ni[2] + 1);
        } else {
            out += fmt::format("f {} {} {}\n", tri[0] + 1, tri[1] + 1, tri[2] + 1);
        }
    }
    return out;
}

nlohmann::ordered_json light_json(const Light& l) {
    nlohmann::ordered_json j;
    if (l.type == LightType::Directional) {
        j["type"] = "directional";
        j["direction"] = vec_json(l.direction);
    } else {
        j["type"] = "point";
        j["position"] = vec_json(l.position);
        j["falloff"] = l.falloff == Falloff::InverseSquare ? "inverse_square" : "none";
    }
    j["color"] = vec_json(l.color);
    j["intensity"] = l.intensity;
    j["shadows"] = l.shadows;
    return j;
}

struct Warnings {
    std::vector<ImportWarning> list;
    void add(const std::string& id, int64_t count, const std::string& detail) {
        if (count > 0) list.push_back({id, count, detail});
    }
};

}  // namespace

std::string assimp_version() {
    return fmt::format("assimp {}.{}.{}", aiGetVersionMajor(), aiGetVersionMinor(),
                       aiGetVersionPatch());
}

ImportResult import_model(const fs::path& model, const fs::path& scene_file,
                          const ImportOptions& opt) {
    ImportResult res;
    const std::string M = model.string();
    auto fail = [&](std::string msg) {
        res.error = M + ": " + msg;
        res.files.clear();
        return res;
    };
    std::error_code ec;
    const auto status = fs::status(model, ec);
    if (ec || !fs::exists(status)) return fail("cannot import: no such file");
    if (!fs::is_regular_file(status)) return fail("cannot import: not a regular file");

    const SourceFormat format = format_of(model);
    // assimp reads "Kd nan 0 0" or "Ns 1e309" as NaN and infinity, and import would zero
    // them: an input error instead, naming the MTL file and line.
    ObjNumbers numbers;
    if (format == SourceFormat::Mtl) {
        numbers = check_obj_numbers(model);
        if (!numbers.mtl_error.empty()) {
            res.error = numbers.mtl_error + " (a material file of " + M + ")";
            return res;
        }
    }
    LoggerScope log;
    Assimp::Importer importer;
    auto* io = new EncodingIOSystem;
    importer.SetIOHandler(io);  // the importer owns it
    // Points and lines stay as 1- and 2-index faces (counted and skipped below); polygons of
    // any size, concave ones too, become triangles.
    const unsigned flags =
        aiProcess_Triangulate | aiProcess_JoinIdenticalVertices | aiProcess_ValidateDataStructure;
    const aiScene* as = importer.ReadFile(M, flags);
    if (!as) {
        // assimp's message for a UTF-16 OBJ says nothing about the encoding: name it.
        std::string hint;
        if (FILE* fp = std::fopen(M.c_str(), "rb")) {
            unsigned char bom[2] = {0, 0};
            if (std::fread(bom, 1, 2, fp) == 2 &&
                ((bom[0] == 0xFE && bom[1] == 0xFF) || (bom[0] == 0xFF && bom[1] == 0xFE)))
                hint = fmt::format(
                    " (the file is UTF-16, byte-order mark {:02X} {:02X}; convert "
                    "it to UTF-8, e.g. iconv -f UTF-16 -t UTF-8)",
                    bom[0], bom[1]);
            std::fclose(fp);
        }
        const std::string why = importer.GetErrorString();
        if (why.find("contains no faces") != std::string::npos ||
            why.find("mNumMeshes is 0") != std::string::npos)
            hint +=
                " (nothing to render: the file has no faces, e.g. only points; a scene needs "
                "triangles)";
        return fail(fmt::format("cannot import: {}{}", why, hint));
    }

    Warnings warn;
    for (const auto& c : io->converted) warn.add("encoding", 1, c);
    {
        // assimp's own warnings, e.g. a missing MTL file or material: said once each.
        std::map<std::string, int64_t> counts;
        std::vector<std::string> order;
        for (const auto& m : log.messages) {
            if (counts[m]++ == 0) order.push_back(m);
        }
        for (const auto& m : order) {
            const bool mtl = m.find("material file") != std::string::npos ||
                             m.find("Unable to locate material") != std::string::npos ||
                             m.find("failed to locate material") != std::string::npos;
            warn.add(mtl ? "missing-material" : "assimp", counts[m],
                     mtl ? m + " (assimp's default material used)" : m);
        }
    }

    std::map<std::string, dmat4> named;
    std::vector<std::pair<unsigned, dmat4>> instances;
    std::vector<std::string> instance_nodes;
    collect_nodes(as->mRootNode, dmat4(1.0), named, instances, instance_nodes, 0);

    // Materials: one per (assimp material, vertex-colour mean) used by a kept mesh.
    std::vector<SourceMaterial> sources;
    std::map<std::pair<unsigned, int>, int> material_of;  // (assimp index, mesh or -1)
    std::vector<BuiltMesh> meshes;
    int64_t points = 0, lines = 0, bad_faces = 0, nonfinite_tris = 0, zero_normals = 0;
    int64_t zero_normal_vertices = 0;  // distinct (mesh, vertex) with a zero-length normal
    int64_t total_triangles = 0;
    std::vector<std::string> empty_meshes, degenerate_meshes;
    const fs::path folder = model.parent_path();

    for (size_t inst = 0; inst < instances.size(); ++inst) {
        // Not a structured binding: clang (C++20) cannot capture those in the lambda below.
        const unsigned mesh_index = instances[inst].first;
        const dmat4& world = instances[inst].second;
        if (mesh_index >= as->mNumMeshes) continue;
        const aiMesh* am = as->mMeshes[mesh_index];
        BuiltMesh bm;
        bm.mesh_name = am->mName.C_Str();
        bm.node_name = instance_nodes[inst];
        const std::string label =
            bm.mesh_name.empty() ? fmt::format("#{}", mesh_index) : "'" + bm.mesh_name + "'";
        const dmat3 normal_matrix = glm::transpose(glm::inverse(dmat3(world)));
        const bool invertible = std::abs(glm::determinant(dmat3(world))) > 0.0;
        const bool has_normals = am->HasNormals() && invertible;
        bm.smooth = has_normals;

        std::vector<int64_t> remap(am->mNumVertices, -1);
        std::vector<int64_t> nremap(am->mNumVertices, -1);
        std::vector<char> zero_seen(am->mNumVertices, 0);
        const int64_t nonfinite_before = nonfinite_tris;
        auto world_pos = [&](unsigned v) { return point(world, to_dvec3(am->mVertices[v])); };
        for (unsigned f = 0; f < am->mNumFaces; ++f) {
            const aiFace& face = am->mFaces[f];
            if (face.mNumIndices == 1) {
                ++points;
                continue;
            }
            if (face.mNumIndices == 2) {
                ++lines;
                continue;
            }
            if (face.mNumIndices != 3) {
                ++bad_faces;
                continue;
            }
            bool ok = true;
            std::array<dvec3, 3> p;
            for (int k = 0; k < 3; ++k) {
                if (face.mIndices[k] >= am->mNumVertices) {
                    ok = false;
                    break;
                }
                p[k] = world_pos(face.mIndices[k]);
                ok = ok && finite(p[k]);
            }
            if (!ok) {
                ++nonfinite_tris;
                continue;
            }
            std::array<uint32_t, 3> tri{}, ntri{};
            for (int k = 0; k < 3; ++k) {
                const unsigned v = face.mIndices[k];
                if (remap[v] < 0) {
                    remap[v] = int64_t(bm.positions.size());
                    bm.positions.push_back(p[k]);
                }
                tri[k] = uint32_t(remap[v]);
            }
            if (has_normals) {
                const dvec3 cross = glm::cross(p[1] - p[0], p[2] - p[0]);
                const double cl = glm::length(cross);
                const dvec3 facet = cl > 0.0 && std::isfinite(cl) ? cross / cl : dvec3(0, 0, 1);
                for (int k = 0; k < 3; ++k) {
                    const unsigned v = face.mIndices[k];
                    const dvec3 n = normal_matrix * to_dvec3(am->mNormals[v]);
                    const double len = glm::length(n);
                    if (!(len > 0.0) || !std::isfinite(len)) {
                        // Zero or broken normal: this corner takes the facet normal.
                        ++zero_normals;
                        if (!zero_seen[v]) {
                            zero_seen[v] = 1;
                            ++zero_normal_vertices;
                        }
                        ntri[k] = uint32_t(bm.normals.size());
                        bm.normals.push_back(facet);
                        continue;
                    }
                    if (nremap[v] < 0) {
                        nremap[v] = int64_t(bm.normals.size());
                        bm.normals.push_back(n / len);
                    }
                    ntri[k] = uint32_t(nremap[v]);
                }
                bm.normal_index.push_back(ntri);
            }
            bm.triangles.push_back(tri);
        }
        if (bm.triangles.empty()) {
            // Say why: a mesh whose every triangle had a non-finite vertex is not "empty".
            empty_meshes.push_back(nonfinite_tris > nonfinite_before
                                       ? label + " (every triangle has a non-finite vertex)"
                                       : label);
            continue;
        }
        bool any_area = false;
        for (const auto& t : bm.triangles) {
            const dvec3 cr = glm::cross(bm.positions[t[1]] - bm.positions[t[0]],
                                        bm.positions[t[2]] - bm.positions[t[0]]);
            if (glm::dot(cr, cr) > 0.0) {
                any_area = true;
                break;
            }
        }
        if (!any_area) {
            degenerate_meshes.push_back(label);
            continue;
        }
        // The material, split by the mesh's vertex colours (their mean joins the colour).
        const bool vc = am->HasVertexColors(0);
        const auto key = std::make_pair(am->mMaterialIndex, vc ? int(mesh_index) : -1);
        auto it = material_of.find(key);
        if (it == material_of.end()) {
            SourceMaterial s =
                am->mMaterialIndex < as->mNumMaterials
                    ? source_material(as->mMaterials[am->mMaterialIndex], format, folder)
                    : SourceMaterial{};
            if (vc) {
                dvec3 sum(0.0);
                for (unsigned v = 0; v < am->mNumVertices; ++v) {
                    const aiColor4D& col = am->mColors[0][v];
                    const dvec3 cv{col.r, col.g, col.b};
                    if (finite(cv)) sum += glm::max(cv, dvec3(0.0));
                }
                s.vertex_colour_mean = sum / double(std::max(1u, am->mNumVertices));
            }
            it = material_of.emplace(key, int(sources.size())).first;
            sources.push_back(std::move(s));
        }
        bm.material = it->second;
        total_triangles += int64_t(bm.triangles.size());
        if (total_triangles > kMaxTriangles)
            return fail(fmt::format("more than {} triangles; shadeval takes at most {} per scene",
                                    kMaxTriangles, kMaxTriangles));
        meshes.push_back(std::move(bm));
    }

    warn.add("points", points, "point primitives skipped (a scene has only surfaces)");
    warn.add("lines", lines, "line primitives skipped (a scene has only surfaces)");
    warn.add("faces", bad_faces, "faces that assimp did not triangulate, skipped");
    const std::string first_nonfinite =
        numbers.first_nonfinite_vertex.empty()
            ? std::string()
            : fmt::format("{} vertex statement{} with non-finite coordinates, the first {}",
                          numbers.nonfinite_vertices, numbers.nonfinite_vertices == 1 ? "" : "s",
                          numbers.first_nonfinite_vertex);
    warn.add("non-finite", nonfinite_tris,
             "triangles with a non-finite or missing vertex, skipped" +
                 (first_nonfinite.empty() ? "" : " (" + first_nonfinite + ")"));
    warn.add("zero-normal", zero_normals,
             fmt::format("corners whose normal has zero length (or is not finite), given their "
                         "triangle's facet normal (at {} distinct vertices)",
                         zero_normal_vertices));
    auto join = [](const std::vector<std::string>& v) {
        std::string s;
        for (const auto& x : v) s += (s.empty() ? "" : ", ") + x;
        return s;
    };
    warn.add("empty-mesh", int64_t(empty_meshes.size()),
             "meshes without triangles, skipped: " + join(empty_meshes));
    warn.add("degenerate-mesh", int64_t(degenerate_meshes.size()),
             "meshes of only zero-area triangles, skipped: " + join(degenerate_meshes));
    if (meshes.empty() && nonfinite_tris > 0)
        return fail(fmt::format(
            "nothing to render: every triangle ({} of them) uses a vertex with non-finite "
            "coordinates{}",
            nonfinite_tris, first_nonfinite.empty() ? "" : ": " + first_nonfinite));
    if (meshes.empty())
        return fail(fmt::format(
            "nothing to render: no triangles ({} meshes in the file; skipped {} points, {} lines, "
            "{} empty and {} zero-area meshes)",
            as->mNumMeshes, points, lines, empty_meshes.size(), degenerate_meshes.size()));

    // The bounding sphere (the box's centre, the farthest vertex).
    dvec3 lo(std::numeric_limits<double>::infinity()), hi(-lo);
    for (const auto& m : meshes)
        for (const auto& p : m.positions) {
            lo = glm::min(lo, p);
            hi = glm::max(hi, p);
        }
    const dvec3 centre = 0.5 * (lo + hi);
    double radius = 0.0;
    for (const auto& m : meshes)
        for (const auto& p : m.positions) radius = std::max(radius, glm::length(p - centre));
    if (!(radius > 0.0) || !std::isfinite(radius))
        return fail("the model's bounding sphere is degenerate (radius 0 or not finite)");

    // Image.
    ImageSettings image;
    image.width = opt.width.value_or(kDefaultWidth);
    image.height = opt.height.value_or(kDefaultHeight);

    // Camera.
    Camera cam;
    nlohmann::ordered_json camera_record;
    if (opt.camera == ImportCamera::FromFile) {
        if (as->mNumCameras == 0) return fail("has no camera; use --camera auto");
        // assimp 5.2's COLLADA reader turns an <orthographic> camera into a perspective one
        // with xmag taken as the field of view (it only warns): never use such a camera.
        for (const auto& m : log.messages)
            if (m.find("Orthographic cameras are not supported") != std::string::npos)
                return fail(
                    "has an orthographic camera, which assimp's COLLADA reader cannot "
                    "give (it reads it as a perspective one); use --camera auto");
        const aiCamera* ac = as->mCameras[0];
        const dmat4 m = node_transform(named, ac->mName);
        const dvec3 pos = point(m, to_dvec3(ac->mPosition));
        const dvec3 look = point(m, to_dvec3(ac->mPosition) + to_dvec3(ac->mLookAt));
        const dvec3 up = dmat3(m) * to_dvec3(ac->mUp);
        const double file_aspect = ac->mAspect > 0.0f ? double(ac->mAspect) : 0.0;
        if (!opt.width && !opt.height && file_aspect > 0.0) {
            image.width = kDefaultWidth;
            image.height =
                std::clamp(int(std::lround(kDefaultWidth / file_aspect)), 1, kMaxImageSide);
        }
        cam.position = pos;
        cam.look_at = look;
        cam.up = up;
        const double aspect = file_aspect > 0.0 ? file_aspect : image.aspect();
        camera_record["from"] = ac->mName.C_Str();
        if (as->mNumCameras > 1) camera_record["cameras_in_file"] = as->mNumCameras;
        if (ac->mHorizontalFOV > 0.0f) {
            // assimp's COLLADA importer stores the full horizontal angle (xfov, or the one
            // yfov and aspect_ratio give) in radians.
            const double hfov = double(ac->mHorizontalFOV);
            cam.type = CameraType::Perspective;
            cam.fov_y = 2.0 * std::atan(std::tan(hfov / 2.0) / aspect) * 180.0 / M_PI;
            camera_record["horizontal_fov_deg"] = hfov * 180.0 / M_PI;
        } else if (ac->mOrthographicWidth > 0.0f) {
            cam.type = CameraType::Orthographic;
            cam.height = 2.0 * double(ac->mOrthographicWidth) / aspect;
            camera_record["orthographic_half_width"] = ac->mOrthographicWidth;
        } else {
            return fail(
                fmt::format("camera '{}': neither a field of view nor an orthographic "
                            "width; use --camera auto",
                            ac->mName.C_Str()));
        }
        camera_record["aspect"] = aspect;
        const dvec3 f = look - pos;
        if (!finite(pos) || !finite(look) || !finite(up) || !(glm::length(f) > 0.0) ||
            !(glm::length(up) > 0.0) ||
            glm::length(glm::cross(glm::normalize(f), glm::normalize(up))) < 1e-9)
            return fail(
                fmt::format("camera '{}': its position, direction or up vector is "
                            "degenerate; use --camera auto",
                            ac->mName.C_Str()));
        if (cam.type == CameraType::Perspective && !(cam.fov_y > 0.0 && cam.fov_y < 180.0))
            return fail(
                fmt::format("camera '{}': vertical field of view {:.6g} degrees; expected "
                            "0 < fov < 180",
                            ac->mName.C_Str(), cam.fov_y));
        if (std::abs(image.aspect() / aspect - 1.0) > 1e-3) {
            ImportDifference d;
            d.id = "camera-aspect";
            d.detail = fmt::format(
                "the camera's aspect ratio {:.6g} differs from the image's {}x{} ({:.6g}); the "
                "vertical field of view {:.6g} degrees is kept, so the horizontal one differs",
                aspect, image.width, image.height, image.aspect(), cam.fov_y);
            d.data["file_value"] = aspect;
            d.data["used"] = image.aspect();
            res.differences.push_back(std::move(d));
        }
    } else {
        cam.type = CameraType::Perspective;
        cam.fov_y = kAutoFovY;
        const double half_y = kAutoFovY / 2.0 * M_PI / 180.0;
        const double half_x = std::atan(image.aspect() * std::tan(half_y));
        const double dist = kAutoMargin * radius / std::sin(std::min(half_x, half_y));
        cam.position = centre + dist * kAutoViewDirection;
        cam.look_at = centre;
        cam.up = dvec3(0.0, 1.0, 0.0);
        camera_record["auto"] = {{"centre", vec_json(centre)},
                                 {"radius", radius},
                                 {"direction", vec_json(kAutoViewDirection)},
                                 {"distance", dist}};
    }
    if (cam.type == CameraType::Perspective && !(cam.fov_y > 0.0 && cam.fov_y < 180.0))
        return fail("internal: the camera's field of view is out of range");

    // Lights, then the ambient term the materials are fitted to.
    std::vector<Light> lights;
    std::vector<std::string> light_names;
    dvec3 ambient(0.0);
    if (opt.lights == ImportLights::FromFile) {
        for (unsigned i = 0; i < as->mNumLights; ++i) {
            const aiLight* al = as->mLights[i];
            const dmat4 m = node_transform(named, al->mName);
            SourceLight sl;
            sl.name = al->mName.C_Str();
            switch (al->mType) {
                case aiLightSource_DIRECTIONAL:
                    sl.type = SourceLightType::Directional;
                    break;
                case aiLightSource_POINT:
                    sl.type = SourceLightType::Point;
                    break;
                case aiLightSource_SPOT:
                    sl.type = SourceLightType::Spot;
                    break;
                case aiLightSource_AMBIENT:
                    sl.type = SourceLightType::Ambient;
                    break;
                case aiLightSource_AREA:
                    sl.type = SourceLightType::Area;
                    break;
                default:
                    sl.type = SourceLightType::Other;
            }
            sl.position = point(m, to_dvec3(al->mPosition));
            sl.direction = dmat3(m) * to_dvec3(al->mDirection);
            sl.colour = to_dvec3(al->mColorDiffuse);
            if (sl.type == SourceLightType::Ambient && glm::length(sl.colour) == 0.0)
                sl.colour = to_dvec3(al->mColorAmbient);
            sl.att_constant = al->mAttenuationConstant;
            sl.att_linear = al->mAttenuationLinear;
            sl.att_quadratic = al->mAttenuationQuadratic;
            sl.inner_cone_deg = double(al->mAngleInnerCone) * 180.0 / M_PI;
            sl.outer_cone_deg = double(al->mAngleOuterCone) * 180.0 / M_PI;
            if (!finite(sl.position) || !finite(sl.direction) || !finite(sl.colour)) {
                warn.add("light-skipped", 1,
                         fmt::format("light '{}': a non-finite position, direction or colour; "
                                     "skipped",
                                     sl.name));
                continue;
            }
            sl.colour = glm::max(sl.colour, dvec3(0.0));
            MappedLight ml = map_light(sl, glm::length(centre - sl.position));
            ambient += ml.ambient;
            for (auto& d : ml.differences) {
                d.lights.push_back(sl.name);
                res.differences.push_back(std::move(d));
            }
            if (ml.light) {
                lights.push_back(*ml.light);
                light_names.push_back(sl.name);
            } else if (sl.type != SourceLightType::Ambient && ml.differences.empty()) {
                warn.add(
                    "black-light", 1,
                    fmt::format("light '{}' is black (contributes nothing); skipped", sl.name));
            }
        }
        if (lights.empty())
            return fail(fmt::format(
                "has no point, directional or spot light shadeval can use ({} lights in the "
                "file); use --lights default",
                as->mNumLights));
        if (int64_t(lights.size()) > kMaxLights)
            return fail(
                fmt::format("{} lights; shadeval takes at most {}", lights.size(), kMaxLights));
    } else if (opt.lights == ImportLights::Default) {
        const dvec3 f = glm::normalize(cam.look_at - cam.position);
        const dvec3 r = glm::normalize(glm::cross(f, cam.up));
        const dvec3 u = glm::cross(r, f);
        auto to_world = [&](const dvec3& v) { return glm::normalize(v.x * r + v.y * u - v.z * f); };
        Light key, fill;
        key.type = fill.type = LightType::Directional;
        key.direction = -to_world(kKeyToLight);
        key.intensity = kKeyIntensity;
        fill.direction = -to_world(kFillToLight);
        fill.intensity = kFillIntensity;
        lights = {key, fill};
        light_names = {"key", "fill"};
        ambient = dvec3(kDefaultAmbient);
    }

    // Materials, named uniquely (a leading "_" would make a comment of it).
    std::vector<MappedMaterial> mapped;
    std::set<std::string> used_names;
    for (auto& s : sources) {
        std::string base = s.name.empty() ? "material" : s.name;
        if (base[0] == '_') base = "m" + base;
        if (s.vertex_colour_mean) base += "-vertex-colours";
        std::string name = base;
        for (int k = 2; used_names.count(name); ++k) name = fmt::format("{}-{}", base, k);
        used_names.insert(name);
        MappedMaterial mm = map_material(s, ambient);
        mm.material.name = name;
        if (s.name != name) mm.mapping["file_name"] = s.name;
        mapped.push_back(std::move(mm));
    }

    // The scene.
    const std::string name = scene_name_from(scene_file);
    const std::string model_name = model.filename().string();
    nlohmann::ordered_json j;
    j["format"] = "shadeval-scene/1";
    j["name"] = name;
    j["description"] = fmt::format(
        "Imported by shadeval import from {} ({}, {}): {} triangles in {} meshes, {} materials; "
        "camera {}, lights {}. The _import block lists the mapping and every named import "
        "difference.",
        model_name, format_name(format), assimp_version(), total_triangles, meshes.size(),
        mapped.size(), opt.camera == ImportCamera::Auto ? "auto" : "from the file",
        opt.lights == ImportLights::Default    ? "the default key/fill rig"
        : opt.lights == ImportLights::FromFile ? "from the file"
                                               : "none");
    j["image"] = {{"width", image.width},
                  {"height", image.height},
                  {"samples_per_pixel", opt.samples_per_pixel}};
    nlohmann::ordered_json cj;
    cj["type"] = cam.type == CameraType::Perspective ? "perspective" : "orthographic";
    cj["position"] = vec_json(cam.position);
    cj["look_at"] = vec_json(cam.look_at);
    cj["up"] = vec_json(cam.up);
    if (cam.type == CameraType::Perspective)
        cj["fov_y"] = cam.fov_y;
    else
        cj["height"] = cam.height;
    j["camera"] = cj;
    j["background"] = {0.0, 0.0, 0.0};
    j["ambient"] = vec_json(ambient);
    j["lights"] = nlohmann::ordered_json::array();
    for (const auto& l : lights) j["lights"].push_back(light_json(l));
    j["materials"] = nlohmann::ordered_json::object();
    for (const auto& mm : mapped) {
        const Material& m = mm.material;
        j["materials"][m.name] = {
            {"color", vec_json(m.color)},
            {"ka", m.ka},
            {"kd", m.kd},
            {"ks", m.ks},
            {"shininess", m.shininess},
            {"specular", m.specular == SpecularModel::Blinn ? "blinn" : "phong"},
            {"fresnel", "none"}};
    }
    j["objects"] = nlohmann::ordered_json::array();
    nlohmann::ordered_json object_records = nlohmann::ordered_json::array();
    std::vector<std::vector<int>> objects_of_material(mapped.size());
    res.files.emplace_back(scene_file.filename(), std::string());  // filled in below
    for (size_t k = 0; k < meshes.size(); ++k) {
        const BuiltMesh& m = meshes[k];
        const fs::path rel = fs::path("meshes") / fmt::format("{}-{}.obj", name, k);
        std::string text = obj_text(m, model_name);
        if (int64_t(text.size()) > kMaxObjFileBytes)
            return fail(fmt::format("mesh {}: its OBJ file would be {} bytes, over the limit of {}",
                                    m.mesh_name, text.size(), kMaxObjFileBytes));
        res.files.emplace_back(rel, std::move(text));
        j["objects"].push_back({{"type", "mesh"},
                                {"file", rel.generic_string()},
                                {"smooth", m.smooth},
                                {"material", mapped[size_t(m.material)].material.name}});
        object_records.push_back({{"mesh", m.mesh_name},
                                  {"node", m.node_name},
                                  {"triangles", m.triangles.size()},
                                  {"normals", m.smooth ? "from the file" : "none (flat)"}});
        objects_of_material[size_t(m.material)].push_back(int(k));
    }

    // Named differences of the materials, with the objects that use them.
    for (size_t i = 0; i < mapped.size(); ++i)
        for (auto& d : mapped[i].differences) {
            d.materials.push_back(mapped[i].material.name);
            res.differences.push_back(d);
        }
    nlohmann::ordered_json imp;
    imp["source"] = model_name;
    imp["source_format"] = format_name(format);
    imp["importer"] = assimp_version();
    imp["options"] = {{"camera", opt.camera == ImportCamera::Auto ? "auto" : "from-file"},
                      {"lights", opt.lights == ImportLights::Default    ? "default"
                                 : opt.lights == ImportLights::FromFile ? "from-file"
                                                                        : "none"}};
    imp["camera"] = camera_record;
    imp["lights"] = light_names;
    imp["materials"] = nlohmann::ordered_json::object();
    for (const auto& mm : mapped) imp["materials"][mm.material.name] = mm.mapping;
    imp["objects"] = object_records;
    imp["differences"] = nlohmann::ordered_json::array();
    for (const auto& d : res.differences) {
        nlohmann::ordered_json dj;
        dj["id"] = d.id;
        dj["detail"] = d.detail;
        if (!d.materials.empty()) {
            dj["materials"] = d.materials;
            std::vector<int> objs;
            for (const auto& mn : d.materials)
                for (size_t i = 0; i < mapped.size(); ++i)
                    if (mapped[i].material.name == mn)
                        objs.insert(objs.end(), objects_of_material[i].begin(),
                                    objects_of_material[i].end());
            dj["objects"] = objs;
        }
        if (!d.lights.empty()) dj["lights"] = d.lights;
        for (auto it = d.data.begin(); it != d.data.end(); ++it) dj[it.key()] = it.value();
        imp["differences"].push_back(dj);
    }
    imp["warnings"] = nlohmann::ordered_json::array();
    for (const auto& w : warn.list)
        imp["warnings"].push_back({{"id", w.id}, {"count", w.count}, {"detail", w.detail}});
    j["_import"] = imp;

    // Names from the file may be Latin-1 or broken UTF-8: invalid bytes become U+FFFD (the same
    // way in every place a name appears, so objects still find their materials).
    res.files[0].second =
        j.dump(2, ' ', false, nlohmann::ordered_json::error_handler_t::replace) + "\n";
    res.scene = nlohmann::ordered_json::parse(res.files[0].second);
    res.warnings = std::move(warn.list);
    res.triangles = total_triangles;
    res.materials = int(mapped.size());
    res.objects = int(meshes.size());
    res.lights = int(lights.size());
    return res;
}

}  // namespace shadeval
