#include "reference/obj.h"

#include <system_error>

#include <fmt/format.h>
#include <tiny_obj_loader.h>

#include "reference/scene.h"

namespace shadeval {

ObjResult read_obj(const std::filesystem::path& path) {
    std::error_code ec;
    if (!std::filesystem::is_regular_file(path, ec)) return {std::nullopt, "file not found"};
    const auto size = std::filesystem::file_size(path, ec);
    if (ec) return {std::nullopt, "cannot read the file: " + ec.message()};
    if (size > uint64_t(kMaxObjFileBytes))
        return {std::nullopt, fmt::format("file is {} bytes, over the limit of {} for OBJ files",
                                          size, kMaxObjFileBytes)};

    tinyobj::ObjReaderConfig config;
    config.triangulate = false;  // the spec fixes the fan (c0, ci, ci+1); do it ourselves
    config.vertex_color = false;
    config.mtl_search_path = "/nonexistent-shadeval";  // materials are ignored; never read them
    tinyobj::ObjReader reader;
    if (!reader.ParseFromFile(path.string(), config)) {
        std::string err = reader.Error();
        while (!err.empty() && (err.back() == '\n' || err.back() == '\r')) err.pop_back();
        return {std::nullopt, err.empty() ? "not a readable OBJ file" : err};
    }

    const auto& attrib = reader.GetAttrib();
    ObjMesh mesh;
    mesh.positions.reserve(attrib.vertices.size() / 3);
    for (size_t i = 0; i + 2 < attrib.vertices.size(); i += 3)
        mesh.positions.emplace_back(attrib.vertices[i], attrib.vertices[i + 1],
                                    attrib.vertices[i + 2]);
    for (size_t i = 0; i + 2 < attrib.normals.size(); i += 3)
        mesh.normals.emplace_back(attrib.normals[i], attrib.normals[i + 1], attrib.normals[i + 2]);

    const auto npos = int64_t(mesh.positions.size());
    const auto nnrm = int64_t(mesh.normals.size());
    for (const auto& shape : reader.GetShapes()) {
        // tinyobjloader counts a face's corners in an unsigned char: a face of 256 or more
        // wraps, and every later face would be read from the wrong indices. Reject it.
        size_t corners_total = 0;
        for (const unsigned char n : shape.mesh.num_face_vertices) corners_total += n;
        if (corners_total != shape.mesh.indices.size())
            return {std::nullopt,
                    "a face has more than 255 corners; expected polygons of at most 255 corners"};
        size_t offset = 0;
        for (size_t f = 0; f < shape.mesh.num_face_vertices.size(); ++f) {
            const size_t corners = shape.mesh.num_face_vertices[f];
            const auto* idx = &shape.mesh.indices[offset];
            offset += corners;
            for (size_t c = 0; c < corners; ++c) {
                if (idx[c].vertex_index < 0 || idx[c].vertex_index >= npos)
                    return {std::nullopt,
                            fmt::format("face {}: vertex index out of range (the file has {} "
                                        "vertices)",
                                        f + 1, npos)};
                // tinyobj resolves a relative index past the start to a negative value
                // other than its "none" (-1), e.g. "f 1//-5" with one vn gives -4.
                if (idx[c].normal_index < -1 || idx[c].normal_index >= nnrm)
                    return {std::nullopt,
                            fmt::format("face {}: normal index out of range (the file has {} "
                                        "normals)",
                                        f + 1, nnrm)};
            }
            for (size_t i = 1; i + 1 < corners; ++i) {
                const tinyobj::index_t* c[3] = {&idx[0], &idx[i], &idx[i + 1]};
                mesh.triangles.push_back({uint32_t(c[0]->vertex_index),
                                          uint32_t(c[1]->vertex_index),
                                          uint32_t(c[2]->vertex_index)});
                mesh.normal_index.push_back(
                    {c[0]->normal_index, c[1]->normal_index, c[2]->normal_index});
                if (int64_t(mesh.triangles.size()) > kMaxTriangles)
                    return {std::nullopt, fmt::format("more than {} triangles", kMaxTriangles)};
            }
        }
    }
    return {std::move(mesh), {}};
}

}  // namespace shadeval
