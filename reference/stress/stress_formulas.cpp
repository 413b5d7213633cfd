// The shading formulas of shading.h in float and double against long double, on seeded
// adversarial inputs: grazing light and view, the mirror direction, L near -V, exponents
// from 0 to 1e6, ior near 1, Fresnel at 0 and 90 degrees, non-unit and zero normals.
#include <cmath>
#include <cstdio>

#include "reference/detail/shading.h"
#include "reference/stress/stress_internal.h"

namespace shadeval {

bool ErrorStat::add(long double ref, long double got, long double floor, long double ulp) {
    ++cases;
    const long double err = std::abs(got - ref);
    const long double scale = std::max(std::abs(ref), floor);
    max_abs = std::max(max_abs, double(err));
    max_rel = std::max(max_rel, double(err / scale));
    const double u = double(err / ulp);
    if (u > max_ulps || cases == 1) {
        max_ulps = std::max(max_ulps, u);
        return true;
    }
    return false;
}

void ErrorStat::merge(const ErrorStat& o) {
    cases += o.cases;
    max_abs = std::max(max_abs, o.max_abs);
    max_rel = std::max(max_rel, o.max_rel);
    if (o.max_ulps > max_ulps || (worst.empty() && !o.worst.empty())) worst = o.worst;
    max_ulps = std::max(max_ulps, o.max_ulps);
}

namespace stress {
namespace {

// Lobe values below this are 30 orders of magnitude under anything visible; relative error
// is measured against max(|ref|, floor) so underflow to denormals is not called an error.
constexpr ld kLobeFloor = 0x1.0p-100L;

struct Case {
    dvec n, l, v;
    double exponent, ior, kd, ks;
    SpecularModel specular;
    FresnelModel fresnel;
    dvec raw_normal;  // a non-unit (or zero) normal as a mesh's computed sums give it
};

// Eight geometric kinds (index % 8), eight exponent kinds (index / 8 % 8): every kind of
// case appears at any scale.
Case make_case(std::mt19937_64& rng, uint64_t index) {
    Case c{};
    c.n = random_unit(rng);
    const dvec e1 = any_perpendicular(c.n, rng), e2 = glm::cross(c.n, e1);
    auto from_cos = [&](double cosine, double azimuth) {
        const double s = std::sqrt(std::max(0.0, 1.0 - cosine * cosine));
        return glm::normalize(cosine * c.n + s * (std::cos(azimuth) * e1 + std::sin(azimuth) * e2));
    };
    const double az_l = uniform(rng, 0, 2 * M_PI), az_v = uniform(rng, 0, 2 * M_PI);
    switch (index % 8) {
        case 0:  // anywhere in the hemisphere
            c.l = from_cos(uniform(rng, 1e-6, 1), az_l);
            c.v = from_cos(uniform(rng, 1e-6, 1), az_v);
            break;
        case 1:  // grazing light
            c.l = from_cos(log_uniform(rng, -12, -1), az_l);
            c.v = from_cos(uniform(rng, 1e-6, 1), az_v);
            break;
        case 2:  // grazing view
            c.l = from_cos(uniform(rng, 1e-6, 1), az_l);
            c.v = from_cos(log_uniform(rng, -12, -1), az_v);
            break;
        case 3:  // both grazing
            c.l = from_cos(log_uniform(rng, -12, -1), az_l);
            c.v = from_cos(log_uniform(rng, -12, -1), az_v);
            break;
        case 4: {  // V within 1e-9..1e-1 rad of the mirror direction R
            c.l = from_cos(uniform(rng, 0.05, 1), az_l);
            const dvec r = 2.0 * glm::dot(c.n, c.l) * c.n - c.l;
            const dvec p = any_perpendicular(r, rng);
            const double a = log_uniform(rng, -9, -1);
            c.v = glm::normalize(std::cos(a) * r + std::sin(a) * p);
            if (glm::dot(c.v, c.n) <= 0) c.v = r;
            break;
        }
        case 5: {  // L near -V: both grazing, opposite azimuths, a tiny sideways offset
            c.l = from_cos(log_uniform(rng, -10, -2), az_l);
            c.v = from_cos(log_uniform(rng, -10, -2), az_l + M_PI + log_uniform(rng, -10, -2));
            break;
        }
        case 6:  // L = V: the retro-reflection direction, H = L
            c.l = from_cos(uniform(rng, 1e-6, 1), az_l);
            c.v = c.l;
            break;
        default:  // light along the normal
            c.l = c.n;
            c.v = from_cos(uniform(rng, 1e-6, 1), az_v);
            break;
    }
    switch ((index / 8) % 8) {
        case 0:
            c.exponent = 0;
            break;  // 0^0 = 1
        case 1:
            c.exponent = 1;
            break;
        case 2:
            c.exponent = double(2 + rng() % 63);
            break;  // float's integer_power range
        case 3:
            c.exponent = double(65 + rng() % 4032);
            break;  // double's
        case 4:
            c.exponent = log_uniform(rng, -3, 6);
            break;  // non-integer, std::pow
        case 5:
            c.exponent = 1e6;
            break;
        case 6:
            c.exponent = double(4097 + rng() % 200000);
            break;
        default:
            c.exponent = std::round(log_uniform(rng, 0, 3));
            break;
    }
    c.ior = (rng() & 1) ? 1.0 + log_uniform(rng, -7, -1) : uniform(rng, 1.01, 4.0);
    c.kd = uniform(rng, 0, 1);
    c.ks = uniform(rng, 0, 1);
    c.specular = (rng() & 1) ? SpecularModel::Phong : SpecularModel::Blinn;
    c.fresnel = FresnelModel(rng() % 3);
    // Computed mesh normals are sums of facet cross products: lengths (triangle size)^2
    // for sizes 1e-9..1e9, and exactly zero where they cancel.
    c.raw_normal = (index % 16 == 15) ? dvec(0.0) : random_unit(rng) * log_uniform(rng, -18, 18);
    return c;
}

struct PrecisionStats {
    ErrorStat phong, blinn, lobe_pow, lobe_int, f0, schlick, exact, exact_abs, angle, normal, shade;
    uint64_t shade_branch_flips = 0;  // N.L <= 0 in T but > 0 in long double (or back)
    uint64_t degenerate_half_cases = 0, degenerate_half_wrong = 0;
    void merge(const PrecisionStats& o) {
        for (auto [a, b] : {std::pair{&phong, &o.phong},
                            {&blinn, &o.blinn},
                            {&lobe_pow, &o.lobe_pow},
                            {&lobe_int, &o.lobe_int},
                            {&f0, &o.f0},
                            {&schlick, &o.schlick},
                            {&exact, &o.exact},
                            {&exact_abs, &o.exact_abs},
                            {&angle, &o.angle},
                            {&normal, &o.normal},
                            {&shade, &o.shade}})
            a->merge(*b);
        shade_branch_flips += o.shade_branch_flips;
        degenerate_half_cases += o.degenerate_half_cases;
        degenerate_half_wrong += o.degenerate_half_wrong;
    }
};

struct FormulaAcc {
    PrecisionStats f, d;
    FiniteCount finite;
    void merge(const FormulaAcc& o) {
        f.merge(o.f);
        d.merge(o.d);
        finite.merge(o.finite);
    }
};

template <typename T>
ld lobe_ref(ld cosine, ld exponent) {
    return std::pow(std::max(ld(0), cosine), exponent);
}

template <typename T>
void eval(const Case& c, PrecisionStats& st, FiniteCount& fin) {
    using V = vec3t<T>;
    const ld eps = ld(std::numeric_limits<T>::epsilon());
    // Inputs rounded to T, as the renderer holds them; the reference uses these same values.
    const V n(c.n), l(c.l), v(c.v);
    const lvec nl = to_l(n), ll = to_l(l), vl = to_l(v);
    const T ex = T(c.exponent), ior = T(c.ior);
    const std::vector<double> in = {c.n.x, c.n.y, c.n.z, c.l.x,      c.l.y, c.l.z,
                                    c.v.x, c.v.y, c.v.z, c.exponent, c.ior};
    auto record = [&](ErrorStat& s, ld ref, ld got, ld floor) {
        fin.check(double(got));
        if (s.add(ref, got, floor, ulp_of<T>(std::max(std::abs(ref), floor)))) s.worst = in;
    };

    const T ndl = glm::dot(n, l);
    const ld ndl_l = glm::dot(nl, ll);
    fin.check(double(ndl));

    // Cosines of unit vectors: error relative to the operands (floor 1).
    const T pc = phong_cosine(n, l, v, ndl);
    const ld pc_l = phong_cosine(nl, ll, vl, ndl_l);
    record(st.phong, pc_l, pc, 1);

    // N.H: conditioned by 1/|L + V| (H's direction from a short sum), so the error is
    // scaled by min(1, |L + V|) before it is compared.
    const V h = half_vector(n, l, v);
    const lvec hl = half_vector(nl, ll, vl);
    const T bc = glm::dot(n, h);
    const ld bc_l = glm::dot(nl, hl);
    const ld sum_len = glm::length(ll + vl);
    {
        const ld cond = std::min(ld(1), sum_len);
        fin.check(double(bc));
        if (st.blinn.add(bc_l * cond, ld(bc) * cond, 1, ulp_of<T>(1))) st.blinn.worst = in;
    }
    // The limit: L + V = 0 exactly gives H = N.
    {
        ++st.degenerate_half_cases;
        const V hd = half_vector(n, l, -l);
        if (hd != n) ++st.degenerate_half_wrong;
    }

    // The lobe, alone: std::pow and integer_power on the same rounded cosine.
    const T cosine = c.specular == SpecularModel::Phong ? pc : bc;
    record(st.lobe_pow, lobe_ref<T>(ld(cosine), ld(ex)), specular_lobe(cosine, ex), kLobeFloor);
    const int k = integer_exponent<T>(double(ex));
    if (k >= 0) {
        const T x = std::max(T(0), cosine);
        record(st.lobe_int, std::pow(ld(x), ld(k)), integer_power(x, unsigned(k)), kLobeFloor);
    }

    // Fresnel: F0 near ior = 1, Schlick and exact at every angle (grazing kinds give c -> 0,
    // light along N gives c = 1).
    record(st.f0, fresnel_f0(ld(ior)), fresnel_f0(ior), kLobeFloor);
    record(st.schlick, fresnel_schlick(ld(ndl), ld(ior)), fresnel_schlick(ndl, ior), kLobeFloor);
    {
        const ld ref = fresnel_exact(ld(ndl), ld(ior));
        const T got = fresnel_exact(ndl, ior);
        record(st.exact, ref, got, kLobeFloor);
        record(st.exact_abs, ref, got, 1);  // W weighs ks in [0, 1]: absolute error matters
    }

    // The angles of the claims: atan2(|a x b|, a.b), absolute error in radians.
    {
        const V r = T(2) * ndl * n - l;
        record(st.angle, angle_between(to_l(r), vl), angle_between(r, v), 1);
    }

    // A shading normal from a non-unit or zero vector, as render.cpp does it (s / |s|, the
    // facet normal when |s| = 0): max component error, floor 1.
    {
        const V s(c.raw_normal);
        const T len = glm::length(s);
        const V got = len > T(0) ? s / len : n;
        const lvec sl = to_l(s);
        const ld len_l = glm::length(sl);
        const lvec ref = len_l > 0 ? sl / len_l : nl;
        ld err = 0;
        for (int i = 0; i < 3; ++i) {
            fin.check(double(got[i]));
            err = std::max(err, std::abs(ld(got[i]) - ref[i]));
        }
        if (st.normal.add(0, err, 1, ulp_of<T>(1))) st.normal.worst = in;
    }

    // End to end, the renderer's term kd N.L + ks W S for one light. The lobe amplifies the
    // cosine's error by n, so the error is measured in units of (1 + n) eps (and 1/|L + V|
    // for Blinn); the sign of N.L is a branch, cases where T and long double disagree on it
    // (|N.L| within rounding of 0) are counted apart.
    if ((ndl > T(0)) != (ndl_l > 0)) {
        ++st.shade_branch_flips;
    } else if (ndl > T(0)) {
        const T s =
            k >= 0 ? integer_power(std::max(T(0), cosine), unsigned(k)) : specular_lobe(cosine, ex);
        const T w = fresnel(c.fresnel, ndl, ior);
        const T got = T(c.kd) * ndl + T(c.ks) * w * s;
        const ld cos_l = c.specular == SpecularModel::Phong ? pc_l : bc_l;
        const ld ref = ld(T(c.kd)) * ndl_l + ld(T(c.ks)) * fresnel(c.fresnel, ndl_l, ld(ior)) *
                                                 lobe_ref<T>(cos_l, ld(ex));
        fin.check(double(got));
        // The unit is the term's own sensitivity: how much it moves when N.L and the cosine
        // move by one eps (the cosine by eps / min(1, |L + V|) for Blinn). That covers S's
        // slope n c^(n-1) for large n, its jump-like rise c^n near c = 0 for n < 1, and
        // W's steep grazing edge for ior near 1 (width ~ sqrt(ior^2 - 1)).
        const ld cond = c.specular == SpecularModel::Blinn ? 1 / std::min(ld(1), sum_len) : 1;
        const ld dc = eps * cond;
        const ld s0 = lobe_ref<T>(cos_l, ld(ex));
        const ld ds = std::max(std::abs(lobe_ref<T>(cos_l + dc, ld(ex)) - s0),
                               std::abs(lobe_ref<T>(cos_l - dc, ld(ex)) - s0));
        auto w_at = [&](ld x) { return fresnel(c.fresnel, std::clamp(x, ld(0), ld(1)), ld(ior)); };
        const ld dw = std::max(std::abs(w_at(ndl_l + eps) - w_at(ndl_l)),
                               std::abs(w_at(ndl_l - eps) - w_at(ndl_l)));
        const ld unit = eps + ld(T(c.ks)) * (dw + ds);
        if (st.shade.add(ref, got, 1, unit)) st.shade.worst = in;
    }
}

nlohmann::json precision_json(const PrecisionStats& s) {
    return {{"phong_cosine", to_json(s.phong)},
            {"blinn_cosine", to_json(s.blinn)},
            {"specular_lobe_pow", to_json(s.lobe_pow)},
            {"integer_power", to_json(s.lobe_int)},
            {"fresnel_f0", to_json(s.f0)},
            {"fresnel_schlick", to_json(s.schlick)},
            {"fresnel_exact", to_json(s.exact)},
            {"fresnel_exact_abs", to_json(s.exact_abs)},
            {"angle_between", to_json(s.angle)},
            {"shading_normal", to_json(s.normal)},
            {"shade_term", to_json(s.shade)},
            {"shade_branch_flips", s.shade_branch_flips},
            {"degenerate_half_vector",
             {{"cases", s.degenerate_half_cases}, {"not_n", s.degenerate_half_wrong}}}};
}

}  // namespace

Part formulas_part(const StressOptions& o) {
    const uint64_t cases = scaled(o.scale, 1'000'000, 512);
    const FormulaAcc acc = run_chunks<FormulaAcc>(
        o.seed, 1, cases, 2048, [](std::mt19937_64& rng, uint64_t b, uint64_t e, FormulaAcc& a) {
            for (uint64_t i = b; i < e; ++i) {
                const Case c = make_case(rng, i);
                eval<float>(c, a.f, a.finite);
                eval<double>(c, a.d, a.finite);
            }
        });
    Part p;
    p.cases = cases;
    p.finite = acc.finite;
    p.json = {
        {"cases", cases}, {"float", precision_json(acc.f)}, {"double", precision_json(acc.d)}};

    // The stated bounds (docs/stress.md): in ULPs of the precision at max(|ref|, floor).
    auto bound = [&](const std::string& name, double value, double limit, const std::string& what) {
        p.bounds.push_back({name, value, limit, value <= limit, what});
    };
    for (const auto& [tag, s] :
         {std::pair<std::string, const PrecisionStats*>{"float", &acc.f}, {"double", &acc.d}}) {
        const std::string pre = "max_ulps." + tag + ".";
        bound(pre + "phong_cosine", s->phong.max_ulps, 8, "R.V, in ulps of 1");
        bound(pre + "blinn_cosine", s->blinn.max_ulps, 8, "N.H times min(1, |L+V|), ulps of 1");
        bound(pre + "specular_lobe_pow", s->lobe_pow.max_ulps, 2, "std::pow, ulps of the result");
        bound(pre + "integer_power", s->lobe_int.max_ulps, tag == "float" ? 64 : 4096,
              "x^n by squaring, ulps of the result (at most n)");
        bound(pre + "fresnel_f0", s->f0.max_ulps, 4, "ulps of F0");
        bound(pre + "fresnel_schlick", s->schlick.max_ulps, 8, "ulps of W");
        bound(pre + "fresnel_exact_abs", s->exact_abs.max_ulps, 16, "W in ulps of 1");
        bound(pre + "angle_between", s->angle.max_ulps, 8, "radians in ulps of 1");
        bound(pre + "shading_normal", s->normal.max_ulps, 4, "unit normal, ulps of 1");
        bound(pre + "shade_term", s->shade.max_ulps, 16,
              "kd N.L + ks W S in units of its change under one-eps moves of N.L and the cosine");
        bound("degenerate_half_vector." + tag, double(s->degenerate_half_wrong), 0,
              "H = N exactly when L + V = 0");
    }
    return p;
}

}  // namespace stress
}  // namespace shadeval
