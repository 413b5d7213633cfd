#include "validate/differences.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <map>
#include <optional>

#include <glm/geometric.hpp>

#include "core/renderer_id.h"
#include "exporters/pov/pov_writer.h"
#include "reference/probe.h"
#include "reference/render.h"

namespace shadeval {

namespace {

// POV-Ray 3.7's ray tolerances (source/backend/configbackend.h, lighting/point.cpp): shadow
// rays count hits at 1e-3 < t < d - 1e-3; camera rays ignore hits nearer than 1e-4 or beyond
// 1e7; a light is dropped where N.L < 1e-10.
constexpr double kPovShadowBand = 1e-3;
constexpr double kPovMinHit = 1e-4;
constexpr double kPovMaxHit = 1e7;
constexpr double kPovCutoff = 1e-10;
// Regions are widened beyond POV-Ray's exact thresholds, since its N, L and t are rounded
// differently from ours: a region may hold a pixel the difference spares, never miss one.
constexpr double kWiden = 1e-6;
// POV-Ray's colours are floats: 4 ulps of a value cover its few operations on them.
constexpr double kFloatColourRelative = 4.0 * 1.1920928955078125e-7;
// Cycles in float32 (matched mode): measured ~1e-5 relative on interior pixels.
constexpr double kFloat32Relative = 1e-5;

// What the probe found per pixel (over the pixel's samples), and per light and pixel.
enum PixelFlag : uint8_t {
    kNearHit = 1,       // a camera sample hits nearer than POV-Ray's 1e-4
    kFarHit = 2,        // ... beyond 1e7
    kSpecularLit = 4,   // on a material with ks > 0, some light has N.L > 0
    kPhongLit = 8,      // ... and the material is Phong
    kFresnelLit = 16,   // ... and the material has Fresnel
    kAnyLightLit = 64,  // some light has N.L > 0
};
enum LightFlag : uint8_t {
    kContact = 1,     // shadowed light, N.L > 0, an occluder within the band of either end
    kCutoff = 2,      // 0 < N.L < POV-Ray's cut-off (widened)
    kShininess0 = 4,  // Phong n = 0, ks > 0, N.L > 0, R.V <= 0
    kLit = 8,         // N.L > 0
};

struct Probed {
    int width = 0, height = 0;
    std::vector<uint8_t> pixel;  // PixelFlag, per pixel
    std::vector<uint8_t> light;  // LightFlag, per light * pixels + pixel
    // Point lights only (slot = point_slot[light] * pixels + pixel), so that a scene of many
    // directional lights costs a byte per light and pixel, not nine:
    std::vector<size_t> point_slot;     // by light; SIZE_MAX for directional lights
    std::vector<float> distance_ratio;  // max |d0^2/d^2 - 1| (physical)
    std::vector<float> fade_relative;   // max fd^2 / (d^2 + fd^2)
    size_t pixels() const { return size_t(width) * size_t(height); }
};

Probed probe(const Scene& scene, int threads) {
    Probed pr;
    pr.width = scene.image.width;
    pr.height = scene.image.height;
    const size_t n = pr.pixels(), nl = scene.lights.size();
    pr.pixel.assign(n, 0);
    pr.light.assign(n * nl, 0);
    pr.point_slot.assign(nl, SIZE_MAX);
    size_t points = 0;
    for (size_t i = 0; i < nl; ++i)
        if (scene.lights[i].type == LightType::Point) pr.point_slot[i] = points++;
    pr.distance_ratio.assign(n * points, 0.0f);
    pr.fade_relative.assign(n * points, 0.0f);
    std::vector<double> d0(nl, 0.0);
    for (size_t i = 0; i < nl; ++i)
        d0[i] = glm::length(scene.lights[i].position - scene.camera.look_at);
    const double fd = pov::kInverseSquareFadeDistance;
    ProbeOptions opt;
    opt.shadow_band = kPovShadowBand * (1.0 + kWiden);
    opt.threads = threads;
    probe_samples(scene, opt, [&](int x, int y, const SampleFacts& f) {
        const size_t p = size_t(y) * size_t(pr.width) + size_t(x);
        if (f.object == kNoObject) return;
        uint8_t& pf = pr.pixel[p];
        if (f.t < kPovMinHit * (1.0 + kWiden)) pf |= kNearHit;
        if (f.t > kPovMaxHit * (1.0 - kWiden)) pf |= kFarHit;
        const Object& o = scene.objects[f.object];
        const Material& mat = scene.materials[size_t(o.material)];
        for (size_t i = 0; i < nl; ++i) {
            const LightFacts& lf = f.lights[i];
            const Light& light = scene.lights[i];
            uint8_t& flags = pr.light[i * n + p];
            if (lf.n_dot_l > 0.0) {
                flags |= kLit;
                pf |= kAnyLightLit;
                if (mat.ks > 0.0) {
                    pf |= kSpecularLit;
                    if (mat.specular == SpecularModel::Phong) pf |= kPhongLit;
                    if (mat.fresnel != FresnelModel::None) pf |= kFresnelLit;
                }
                if (light.shadows && (lf.near_occluder || lf.far_occluder)) flags |= kContact;
                if (mat.ks > 0.0 && mat.shininess == 0.0 && mat.specular == SpecularModel::Phong &&
                    lf.r_dot_v <= kWiden)
                    flags |= kShininess0;
            }
            if (lf.n_dot_l > 0.0 && lf.n_dot_l < kPovCutoff * 10.0) flags |= kCutoff;
            if (light.type == LightType::Point && lf.n_dot_l > 0.0) {
                const double d2 = lf.distance * lf.distance;
                const size_t slot = pr.point_slot[i] * n + p;
                float& ratio = pr.distance_ratio[slot];
                if (d2 > 0.0)
                    ratio =
                        std::max(ratio, float(std::abs(d0[i] * d0[i] / d2 - 1.0) * (1.0 + kWiden)));
                else
                    ratio = kUnbounded;
                float& fade = pr.fade_relative[slot];
                fade = std::max(fade, float(fd * fd / (d2 + fd * fd) * (1.0 + kWiden)));
            }
        }
    });
    return pr;
}

// Per pixel, the largest value (over channels) of an image.
std::vector<float> max_channel(const RenderResult& r) {
    std::vector<float> out(size_t(r.width) * size_t(r.height));
    for (size_t p = 0; p < out.size(); ++p)
        out[p] = std::max({r.rgb[p * 3], r.rgb[p * 3 + 1], r.rgb[p * 3 + 2]});
    return out;
}

class Scoper {
  public:
    explicit Scoper(const ScopeInputs& in) : in_(in), scene_(*in.scene) {}

    const Probed& probed() {
        if (!probed_) probed_ = probe(scene_, in_.threads);
        return *probed_;
    }

    // Light i's whole contribution, unshadowed, per pixel (max over channels): the most that
    // any change to its visibility, cut-off or highlight can move a pixel. The model is
    // linear in the lights, so this is the scene rendered with that light alone.
    const std::vector<float>& unshadowed(size_t i) {
        auto it = unshadowed_.find(i);
        if (it != unshadowed_.end()) return it->second;
        Scene s = scene_;
        s.lights = {scene_.lights[i]};
        s.lights[0].shadows = false;
        s.ambient = dvec3(0.0);
        s.background = dvec3(0.0);
        return unshadowed_[i] = max_channel(render(s, options()));
    }

    RenderOptions options() const {
        RenderOptions opt;
        opt.threads = in_.threads;
        return opt;
    }

    size_t pixels() const { return size_t(scene_.image.width) * size_t(scene_.image.height); }

    ScopedDifference region(const ModelDifference& d) const {
        ScopedDifference s;
        s.id = d.id;
        s.detail = d.detail;
        s.region.assign(pixels(), 0);
        s.bound.assign(pixels(), 0.0f);
        return s;
    }

    // Pixels with a pixel flag: unbounded.
    ScopedDifference unbounded_where(const ModelDifference& d, uint8_t flag) {
        ScopedDifference s = region(d);
        const Probed& pr = probed();
        for (size_t p = 0; p < pixels(); ++p)
            if (pr.pixel[p] & flag) {
                s.region[p] = 1;
                s.bound[p] = kUnbounded;
            }
        return s;
    }

    // Pixels where light i has a light flag, for every light `use` selects: bounded by the
    // light's unshadowed contribution there.
    template <typename Use>
    ScopedDifference by_light_contribution(const ModelDifference& d, uint8_t flag, Use use) {
        ScopedDifference s = region(d);
        const Probed& pr = probed();
        const size_t n = pixels();
        for (size_t i = 0; i < scene_.lights.size(); ++i) {
            if (!use(scene_.lights[i])) continue;
            bool any = false;
            for (size_t p = 0; p < n && !any; ++p) any = pr.light[i * n + p] & flag;
            if (!any) continue;
            const std::vector<float>& u = unshadowed(i);
            for (size_t p = 0; p < n; ++p)
                if (pr.light[i * n + p] & flag) {
                    s.region[p] = 1;
                    s.bound[p] += u[p];
                }
        }
        return s;
    }

    // Light i's contribution scaled by a per-pixel relative error (point lights only).
    template <typename Use>
    ScopedDifference by_relative_error(const ModelDifference& d, const std::vector<float>& rel,
                                       Use use) {
        ScopedDifference s = region(d);
        const size_t n = pixels();
        const Probed& pr = probed();
        for (size_t i = 0; i < scene_.lights.size(); ++i) {
            if (!use(scene_.lights[i]) || pr.point_slot[i] == SIZE_MAX) continue;
            const std::vector<float>& u = unshadowed(i);
            for (size_t p = 0; p < n; ++p) {
                const float r = rel[pr.point_slot[i] * n + p];
                if (r > 0.0f && u[p] > 0.0f) {
                    s.region[p] = 1;
                    s.bound[p] += r == kUnbounded ? kUnbounded : r * u[p];
                }
            }
        }
        return s;
    }

    // The renderer's own model is the spec's with Fresnel off (W = 1): the reference renders
    // exactly what it should give, and the gap is the size, pixel by pixel.
    ScopedDifference fresnel_off(const ModelDifference& d) {
        ScopedDifference s = region(d);
        Scene nf = scene_;
        for (Material& m : nf.materials) m.fresnel = FresnelModel::None;
        const RenderResult r = render(nf, options());
        const RgbImage& ref = *in_.reference;
        for (size_t p = 0; p < pixels(); ++p) {
            float gap = 0.0f;
            for (size_t c = 0; c < 3; ++c)
                gap = std::max(gap, std::abs(r.rgb[p * 3 + c] - ref.rgb[p * 3 + c]));
            if (gap > 0.0f) {
                s.region[p] = 1;
                s.bound[p] = gap * float(1.0 + kWiden);
            }
        }
        return s;
    }

    ScopedDifference everywhere(const ModelDifference& d, bool bounded_relative) {
        ScopedDifference s = region(d);
        s.kind = ScopedDifference::Kind::Global;
        std::fill(s.region.begin(), s.region.end(), uint8_t(0));
        const RgbImage& ref = *in_.reference;
        for (size_t p = 0; p < pixels(); ++p) {
            if (bounded_relative) {
                const double m = std::max({1.0, double(std::abs(ref.rgb[p * 3])),
                                           double(std::abs(ref.rgb[p * 3 + 1])),
                                           double(std::abs(ref.rgb[p * 3 + 2]))});
                s.bound[p] = float(kFloat32Relative * m);
            } else {
                // The exporter's bound (16-bit rounding), plus POV-Ray's single-precision
                // colour arithmetic: a few float ulps of the value.
                const double m = std::max({double(std::abs(ref.rgb[p * 3])),
                                           double(std::abs(ref.rgb[p * 3 + 1])),
                                           double(std::abs(ref.rgb[p * 3 + 2]))});
                s.bound[p] = float(d.global_bound.value_or(0.0) + kFloatColourRelative * m);
            }
        }
        return s;
    }

    ScopedDifference measurement(const ModelDifference& d) const {
        ScopedDifference s;
        s.id = d.id;
        s.detail = d.detail;
        s.kind = ScopedDifference::Kind::Measurement;
        return s;
    }

  private:
    const ScopeInputs& in_;
    const Scene& scene_;
    std::optional<Probed> probed_;
    std::map<size_t, std::vector<float>> unshadowed_;
};

bool any_light(const Light&) {
    return true;
}
bool shadowed_light(const Light& l) {
    return l.shadows;
}
bool inverse_square_light(const Light& l) {
    return l.type == LightType::Point && l.falloff == Falloff::InverseSquare;
}
bool constant_point_light(const Light& l) {
    return l.type == LightType::Point && l.falloff == Falloff::None;
}

// The ids found from geometry for POV-Ray whatever the exporter named, in this order.
const char* const kPovGeometric[] = {"contact-shadows", "light-cutoff", "near-geometry",
                                     "far-geometry"};

}  // namespace

const std::vector<std::string>& scoped_difference_ids() {
    static const std::vector<std::string> ids = {
        // POV-Ray
        "fresnel-highlights", "inverse-square-falloff", "shininess-zero", "light-cutoff",
        "contact-shadows", "far-geometry", "near-geometry", "png16-quantisation",
        // Blender matched
        "blender-float32",
        // Blender physical
        "glossy-ggx-lobe", "phong-as-blinn-4n", "fresnel-view-angle", "point-light-inverse-square",
        "inside-sphere-facets", "sampled-lights", "highlight-measured"};
    return ids;
}

std::vector<ScopedDifference> scope_differences(const ScopeInputs& in,
                                                const std::vector<ModelDifference>& named) {
    Scoper sc(in);
    std::vector<ModelDifference> todo;
    const bool pov = in.renderer == RendererId::Povray;
    for (const auto& d : named) {
        const bool geometric = pov && std::find_if(std::begin(kPovGeometric),
                                                   std::end(kPovGeometric), [&](const char* id) {
                                                       return d.id == id;
                                                   }) != std::end(kPovGeometric);
        if (!geometric) todo.push_back(d);
    }
    if (pov) {
        // Found from geometry (the probe), not from the exporter's scene-level guesses.
        auto detail_of = [&](const std::string& id, std::string fallback) {
            for (const auto& d : named)
                if (d.id == id) return d.detail;
            return fallback;
        };
        todo.push_back({"contact-shadows",
                        detail_of("contact-shadows",
                                  "POV-Ray's shadow rays ignore hits within 1e-3 of either end, "
                                  "so shadows closer than that to the occluder are lost")});
        todo.push_back(
            {"light-cutoff", detail_of("light-cutoff",
                                       "POV-Ray drops a light where N.L < 1e-10 (the spec where "
                                       "N.L <= 0)")});
        todo.push_back(
            {"near-geometry",
             detail_of("near-geometry", "POV-Ray's camera rays ignore hits nearer than 1e-4")});
        todo.push_back(
            {"far-geometry", detail_of("far-geometry", "POV-Ray ignores hits beyond 1e7 units")});
    }

    std::vector<ScopedDifference> out;
    for (const auto& d : todo) {
        ScopedDifference s;
        if (d.id == "fresnel-highlights") {
            s = sc.fresnel_off(d);
        } else if (d.id == "inverse-square-falloff") {
            s = sc.by_relative_error(d, sc.probed().fade_relative, inverse_square_light);
        } else if (d.id == "shininess-zero") {
            s = sc.by_light_contribution(d, kShininess0, any_light);
        } else if (d.id == "light-cutoff") {
            s = sc.by_light_contribution(d, kCutoff, any_light);
        } else if (d.id == "contact-shadows") {
            s = sc.by_light_contribution(d, kContact, shadowed_light);
        } else if (d.id == "near-geometry") {
            s = sc.unbounded_where(d, kNearHit);
        } else if (d.id == "far-geometry") {
            s = sc.unbounded_where(d, kFarHit);
        } else if (d.id == "png16-quantisation") {
            s = sc.everywhere(d, false);
        } else if (d.id == "blender-float32") {
            s = sc.everywhere(d, true);
        } else if (d.id == "glossy-ggx-lobe") {
            s = sc.unbounded_where(d, kSpecularLit);
        } else if (d.id == "phong-as-blinn-4n") {
            s = sc.unbounded_where(d, kPhongLit);
        } else if (d.id == "fresnel-view-angle") {
            s = sc.unbounded_where(d, kFresnelLit);
        } else if (d.id == "point-light-inverse-square") {
            s = sc.by_relative_error(d, sc.probed().distance_ratio, constant_point_light);
        } else if (d.id == "inside-sphere-facets") {
            // Every point inside the sphere sees it and is shadowed by it: all pixels.
            s = sc.region(d);
            std::fill(s.region.begin(), s.region.end(), uint8_t(1));
            std::fill(s.bound.begin(), s.bound.end(), kUnbounded);
        } else if (d.id == "sampled-lights") {
            s = sc.unbounded_where(d, kAnyLightLit);
        } else {
            s = sc.measurement(d);  // highlight-measured, and any id not known here
        }
        if (s.kind == ScopedDifference::Kind::Region &&
            std::none_of(s.region.begin(), s.region.end(), [](uint8_t r) { return r != 0; }))
            continue;  // it acts on no pixel of this scene
        for (size_t p = 0; p < s.bound.size(); ++p)
            if (s.kind == ScopedDifference::Kind::Global || s.region[p])
                s.predicted = std::max(s.predicted, s.bound[p]);
        out.push_back(std::move(s));
    }
    return out;
}

}  // namespace shadeval
