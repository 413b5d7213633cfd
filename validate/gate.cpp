#include "validate/gate.h"

#include <algorithm>
#include <cmath>

#include <fmt/format.h>

#include "scene/validation_settings.h"

namespace shadeval {

namespace {

const Gate kPovGate{1e-4, true, 0.0}, kBlenderGate{1e-4, false, 0.1};

// `g` with the scene's `validation` overrides for the renderer `name` applied.
Gate with_overrides(Gate g, const Scene& scene, const std::string& name) {
    ValidationSettings v;
    std::string error;
    // Checked by validate before any gate is asked for (validation_settings_error).
    if (!parse_validation_settings(scene.validation, v, error)) return g;
    auto apply = [&](const GateOverride& o) {
        if (o.tolerance) g.tolerance = *o.tolerance;
        if (o.fail_percent) g.fail_percent = *o.fail_percent;
    };
    apply(v.all);
    if (auto it = v.renderer.find(name); it != v.renderer.end()) apply(it->second);
    return g;
}

}  // namespace

Gate default_gate(RendererId renderer) {
    switch (renderer) {
        case RendererId::Povray:
            return kPovGate;
        case RendererId::Reference:
        case RendererId::Blender:
        case RendererId::BlenderPhysical:
            return kBlenderGate;
    }
    return kBlenderGate;
}

std::string validation_settings_error(const Scene& scene) {
    ValidationSettings v;
    std::string error;
    if (parse_validation_settings(scene.validation, v, error)) return {};
    return (scene.file.empty() ? std::string("<scene>") : scene.file.string()) + ": " + error;
}

Gate gate_for(const Scene& scene, RendererId renderer) {
    return with_overrides(default_gate(renderer), scene, std::string(renderer_name(renderer)));
}

std::string describe(const Gate& g) {
    return fmt::format("max |delta| <= {:.3g}{} on interior pixels, {:.3g} % allowed over",
                       g.tolerance, g.relative ? " x max(1, |ref|)" : "", g.fail_percent);
}

Verdict judge(const RgbImage& ref, const RgbImage& img, const Mask& interior, const Gate& gate,
              std::vector<ScopedDifference>& diffs) {
    Verdict v;
    const size_t n = size_t(ref.width) * size_t(ref.height);
    for (auto& d : diffs) {
        d.pixels = d.explained = 0;
        d.max_error = d.mean_error = 0.0;
    }
    std::vector<double> sums(diffs.size(), 0.0);
    for (size_t p = 0; p < n; ++p) {
        const float* a = &ref.rgb[p * 3];
        const float* b = &img.rgb[p * 3];
        const bool finite = std::isfinite(b[0]) && std::isfinite(b[1]) && std::isfinite(b[2]);
        v.nonfinite += !finite;
        if (!interior[p]) continue;
        ++v.interior;
        double err[3], tol[3], worst = 0.0;
        bool over = !finite;
        for (int c = 0; c < 3; ++c) {
            err[c] = std::abs(double(a[c]) - double(b[c]));
            tol[c] = gate.tolerance * (gate.relative ? std::max(1.0, std::abs(double(a[c]))) : 1.0);
            over = over || err[c] > tol[c];
            worst = std::max(worst, err[c]);
        }
        // Which differences hold this pixel, and how much they allow together.
        bool excused = false;
        double allowed = 0.0;
        for (size_t i = 0; i < diffs.size(); ++i) {
            auto& d = diffs[i];
            if (d.kind == ScopedDifference::Kind::Measurement) continue;
            if (d.kind == ScopedDifference::Kind::Region && !d.region[p]) continue;
            ++d.pixels;
            if (finite) {
                sums[i] += worst;
                d.max_error = std::max(d.max_error, worst);
            }
            if (d.bound[p] == kUnbounded)
                excused = true;
            else
                allowed += d.bound[p];
        }
        if (!over) continue;
        ++v.over;
        bool explained = finite && excused;
        if (finite && !excused) {
            explained = true;
            for (int c = 0; c < 3; ++c) explained = explained && err[c] <= tol[c] + allowed;
        }
        if (!explained) {
            ++v.unexplained;
            continue;
        }
        // Credit the differences that did the excusing: every unbounded one holding the
        // pixel, else the bounded one that allows the most here.
        ScopedDifference* largest = nullptr;
        for (auto& d : diffs) {
            if (d.kind == ScopedDifference::Kind::Measurement) continue;
            if (d.kind == ScopedDifference::Kind::Region && !d.region[p]) continue;
            if (excused) {
                if (d.bound[p] == kUnbounded) ++d.explained;
            } else if (!largest || d.bound[p] > largest->bound[p]) {
                largest = &d;
            }
        }
        if (largest) ++largest->explained;
    }
    for (size_t i = 0; i < diffs.size(); ++i)
        if (diffs[i].pixels) diffs[i].mean_error = sums[i] / double(diffs[i].pixels);

    const double allowed_pixels = gate.fail_percent / 100.0 * double(v.interior);
    const auto pct = [&](size_t k) {
        return v.interior ? 100.0 * double(k) / double(v.interior) : 0.0;
    };
    v.reason =
        fmt::format("{:.4g} % of interior pixels over {:.3g}{} (allowed {:.3g} %)", pct(v.over),
                    gate.tolerance, gate.relative ? " x max(1, |ref|)" : "", gate.fail_percent);
    if (v.nonfinite > 0) {
        v.status = "fail";
        v.reason = fmt::format("{} pixel{} with NaN or Inf in the render; ", v.nonfinite,
                               v.nonfinite == 1 ? "" : "s") +
                   v.reason;
    } else if (v.interior == 0) {
        // A gate over no pixel would pass anything: every pixel is an edge (a scene of a few
        // pixels, or objects smaller than one), so the render cannot be judged.
        v.status = "fail";
        v.reason =
            "no interior pixel to judge: the reference's aux mask marks every pixel an edge "
            "(make the image larger or the objects bigger)";
    } else if (double(v.over) <= allowed_pixels) {
        v.status = "pass";
    } else if (double(v.unexplained) <= allowed_pixels) {
        v.status = "difference";
        std::string names;
        for (const auto& d : diffs)
            if (d.explained > 0)
                names += fmt::format(
                    "{}{} ({} px, max {:.3g}, predicted {})", names.empty() ? "" : ", ", d.id,
                    d.explained, d.max_error,
                    d.bounded() ? fmt::format("<= {:.3g}", d.predicted) : std::string("unbounded"));
        v.reason +=
            fmt::format("; {:.4g} % unexplained: explained by {}", pct(v.unexplained), names);
    } else {
        v.status = "fail";
        v.reason +=
            fmt::format("; {:.4g} % not explained by any scoped difference", pct(v.unexplained));
    }
    return v;
}

}  // namespace shadeval
