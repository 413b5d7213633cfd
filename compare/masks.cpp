#include "compare/masks.h"

#include <OpenImageIO/imageio.h>
#include <fmt/format.h>

#include "core/image_read.h"
#include "core/limits.h"

namespace shadeval {

namespace {

// A largest-size render with four aux channels (id, face, shadow0, mixed): 4 GiB of words.
constexpr int64_t kMaxAuxValues = int64_t(kMaxImageSide) * kMaxImageSide * 4;

// Per pixel: id, face, mixed and `nc` shadow words, in that order.
EdgeMasks masks_from(int w, int h, int nc, const std::vector<uint32_t>& id,
                     const std::vector<uint32_t>& face, const std::vector<uint32_t>& shadow,
                     const std::vector<uint32_t>& mixed) {
    EdgeMasks m;
    m.width = w;
    m.height = h;
    const size_t npix = size_t(w) * size_t(h);
    m.interior.assign(npix, 0);
    m.edge.assign(npix, 1);
    auto same = [&](size_t p, size_t q) {
        if (id[p] != id[q] || face[p] != face[q]) return false;
        for (int c = 0; c < nc; ++c)
            if (shadow[p * size_t(nc) + size_t(c)] != shadow[q * size_t(nc) + size_t(c)])
                return false;
        return true;
    };
    for (int y = 1; y + 1 < h; ++y)
        for (int x = 1; x + 1 < w; ++x) {
            const size_t p = size_t(y) * size_t(w) + size_t(x);
            bool interior = mixed.empty() || mixed[p] == 0;
            for (int dy = -1; dy <= 1 && interior; ++dy)
                for (int dx = -1; dx <= 1 && interior; ++dx)
                    interior = same(p, size_t(y + dy) * size_t(w) + size_t(x + dx));
            m.interior[p] = interior ? 1 : 0;
            m.edge[p] = interior ? 0 : 1;
        }
    return m;
}

}  // namespace

EdgeMasks edge_masks(const AuxImage& a) {
    return masks_from(a.width, a.height, a.shadow_channels, a.id, a.face, a.shadow, a.mixed);
}

std::string read_edge_masks(const std::filesystem::path& aux, EdgeMasks& out) {
    auto in = OIIO::ImageInput::open(aux.string());
    if (!in)
        return fmt::format("{}: cannot read the aux image: {}", aux.string(), OIIO::geterror());
    const OIIO::ImageSpec spec = in->spec();
    const int w = spec.width, h = spec.height, n = spec.nchannels;
    // Every channel of the header's size is allocated below: a few bytes must not ask for
    // gigabytes. An aux image is id, face, mixed and a shadow word per 32 lights.
    if (w < 1 || h < 1 || w > kMaxImageSide || h > kMaxImageSide)
        return fmt::format("{}: the aux image is {}x{}; expected 1 to {} pixels a side",
                           aux.string(), w, h, kMaxImageSide);
    if (int64_t(w) * h * n > kMaxAuxValues)
        return fmt::format(
            "{}: the aux image is {}x{} with {} channels, over the limit of {} "
            "values",
            aux.string(), w, h, n, kMaxAuxValues);
    std::vector<uint32_t> data(size_t(w) * size_t(h) * size_t(n));
    if (auto e = read_pixels_as(*in, n, OIIO::TypeDesc::UINT, data.data()); !e.empty())
        return fmt::format("{}: cannot read the pixels: {}", aux.string(), e);
    int id = -1, face = -1, mixed = -1;
    std::vector<int> shadow;
    for (int c = 0; c < n; ++c) {
        const std::string& name = spec.channelnames[size_t(c)];
        if (name == "id") id = c;
        if (name == "face") face = c;
        if (name == "mixed") mixed = c;
    }
    for (int s = 0;; ++s) {
        const int c = spec.channelindex(fmt::format("shadow{}", s));
        if (c < 0) break;
        shadow.push_back(c);
    }
    if (id < 0 || face < 0 || shadow.empty())
        return fmt::format("{}: not an aux image (expected channels id, face, shadow0...)",
                           aux.string());
    const size_t npix = size_t(w) * size_t(h);
    const int nc = int(shadow.size());
    std::vector<uint32_t> ids(npix), faces(npix), shadows(npix * size_t(nc)), mix;
    if (mixed >= 0) mix.resize(npix);
    for (size_t p = 0; p < npix; ++p) {
        const uint32_t* px = &data[p * size_t(n)];
        ids[p] = px[id];
        faces[p] = px[face];
        for (int s = 0; s < nc; ++s) shadows[p * size_t(nc) + size_t(s)] = px[shadow[size_t(s)]];
        if (mixed >= 0) mix[p] = px[mixed];
    }
    out = masks_from(w, h, nc, ids, faces, shadows, mix);
    return {};
}

}  // namespace shadeval
