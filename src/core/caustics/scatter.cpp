#include "core/caustics/scatter.h"

#include "core/caustics/caustic_texture.h"
#include "core/memory/large_image.h"
#include "core/math/random.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <numeric>
#include <string>

namespace celwater {
namespace {

constexpr double kTwoPi = 6.283185307179586;
constexpr double kDegree = 0.017453292519943295;

}  // namespace

std::vector<double> beamAngles(const ScatterParams& params, std::uint64_t seed, double time) {
    std::vector<double> out;
    const int m = params.beams;
    if (m <= 0) return out;
    const double spacing = m > 1 ? 2.0 * params.spread / (m - 1) : 0.0;
    const double sway = loopPeriodOf(params.swayPeriod, params.loopPeriod);
    time = loopTime(time, params.loopPeriod);
    for (int i = 0; i < m; ++i) {
        CounterRng rng(hashKeys(seed, {0x5ca7, i}));
        const double base = (m > 1 ? -params.spread + spacing * i : 0.0) +
                            0.3 * spacing * rng.uniform(-1.0, 1.0);
        const double phase = rng.uniform(0.0, kTwoPi);
        double a = base;
        if (sway > 0.0) {
            const double cycles = time / sway;
            a += params.swayAmplitude * std::sin(kTwoPi * (cycles - std::floor(cycles)) + phase);
        }
        out.push_back(a);
    }
    std::sort(out.begin(), out.end());
    return out;
}

std::vector<int> centralBeamIndices(const std::vector<double>& angles, int count) {
    std::vector<int> idx(angles.size());
    std::iota(idx.begin(), idx.end(), 0);
    std::stable_sort(idx.begin(), idx.end(), [&](int a, int b) {
        return std::abs(angles[static_cast<std::size_t>(a)]) <
               std::abs(angles[static_cast<std::size_t>(b)]);
    });
    idx.resize(std::min(idx.size(), static_cast<std::size_t>(std::max(count, 0))));
    std::sort(idx.begin(), idx.end());
    return idx;
}

double pulseFactor(const ScatterParams& params, double time) {
    const double period = loopPeriodOf(params.pulsePeriod, params.loopPeriod);
    time = loopTime(time, params.loopPeriod);
    if (!(period > 0.0)) return 1.0;
    const double cycles = time / period;
    return 1.0 + params.pulseAmount * std::sin(kTwoPi * (cycles - std::floor(cycles)));
}

glm::vec3 backgroundAt(const SkyParams& sky, float v, double px, double py, int width,
                       int height) {
    const double sx = sky.sun.x * width;
    const double sy = sky.sun.y * height;
    const double sunR = sky.sunRadius * height;
    const double glowR = std::max(sky.glowRadius * height, 1e-9);
    const glm::vec3 grad = sky.top * (1.0f - v) + sky.bottom * v;
    const double d = std::hypot(px - sx, py - sy);
    const double g0 = std::max(0.0, 1.0 - d / glowR);
    const float g = static_cast<float>(g0 * g0);
    glm::vec3 c = grad * (1.0f - g) + sky.glow * g;
    const float s = static_cast<float>(std::clamp(sunR - d + 0.5, 0.0, 1.0));
    return c * (1.0f - s) + sky.sunColor * s;
}

Image renderBackground(const SkyParams& sky, int width, int height) {
    Image img(width, height, {"R", "G", "B", "A"}, 1.0f);
    tbb::parallel_for(tbb::blocked_range<int>(0, height), [&](const tbb::blocked_range<int>& r) {
        for (int y = r.begin(); y != r.end(); ++y) {
            const float v = height > 1 ? static_cast<float>(y) / (height - 1) : 0.0f;
            float* px = &img.pixels[static_cast<std::size_t>(y) * width * 4];
            for (int x = 0; x < width; ++x, px += 4) {
                const glm::vec3 c = backgroundAt(sky, v, x + 0.5, y + 0.5, width, height);
                px[0] = c.r;
                px[1] = c.g;
                px[2] = c.b;
            }
        }
    });
    return img;
}

namespace {

/// A polygon edge as the rasteriser stores it: y0 < y1, x interpolated on the way down.
struct Edge {
    double x0, y0, x1, y1;
    double xAt(double y) const { return x0 + (y - y0) * (x1 - x0) / (y1 - y0); }
};

/// A beam quadrilateral or the near-sun triangle: the region between two edges over the same
/// rows, [y0, y1) (their horizontal sides draw nothing).
struct Wedge {
    Edge a, b;
};

constexpr int kSamples = 4;  ///< sub-scanlines per row, as RasterOptions::samples

/// One wedge's coverage of row y, as the polygon rasteriser draws it (Rasterizer::
/// drawPolygon: kSamples sub-scanlines, each adding its exact overlap with every pixel, in
/// the same order, so the same floats), max-combined into `cov`. `acc` is zero on entry and
/// on return. Adds the pixels touched, [first, last), to `spans`.
void coverRow(const Wedge& wedge, int y, int width, float* acc, float* cov,
              std::vector<std::pair<int, int>>& spans) {
    const double weight = 1.0 / kSamples;
    const float w = static_cast<float>(weight);
    int first = width, last = 0;
    for (int sub = 0; sub < kSamples; ++sub) {
        const double sy = y + (sub + 0.5) / kSamples;
        if (sy < wedge.a.y0 || sy >= wedge.a.y1) continue;
        double xa = wedge.a.xAt(sy);
        double xb = wedge.b.xAt(sy);
        if (xb < xa) std::swap(xa, xb);
        xa = std::max(xa, 0.0);
        xb = std::min(xb, static_cast<double>(width));
        if (xb <= xa) continue;
        const int ia = static_cast<int>(std::floor(xa));
        const int ib = static_cast<int>(std::floor(xb));
        first = std::min(first, ia);
        last = std::max(last, std::min(ib + 1, width));
        if (ia == ib) {
            acc[ia] += static_cast<float>((xb - xa) * weight);
            continue;
        }
        acc[ia] += static_cast<float>((ia + 1 - xa) * weight);
        for (int x = ia + 1; x < ib; ++x) acc[x] += w;
        if (ib < width) acc[ib] += static_cast<float>((xb - ib) * weight);
    }
    for (int x = first; x < last; ++x) {
        if (acc[x] > 0.0f) {
            const float c = std::min(acc[x], 1.0f);
            if (c > cov[x]) cov[x] = c;
            acc[x] = 0.0f;
        }
    }
    if (first < last) spans.emplace_back(first, last);
}

/// Per-thread rows, zero between uses (only the touched span is cleared).
struct RowScratch {
    std::vector<float> acc, beam, tri;
    std::vector<double> keyX;
    std::vector<std::pair<int, int>> spans;
    void fit(int width) {
        const std::size_t n = static_cast<std::size_t>(width);
        if (acc.size() < n) {
            acc.resize(n, 0.0f);
            beam.resize(n, 0.0f);
            tri.resize(n, 0.0f);
        }
    }
};

}  // namespace

struct ScatterPlan::Impl {
    ScatterParams params;
    int width = 0;
    int height = 0;
    std::vector<double> angles;
    double sx = 0.0, sy = 0.0, y1 = 0.0, fadeSpan = 1.0;
    bool triangle = false;
    float nearAlpha = 0.0f;
    float clear[4] = {0.0f, 0.0f, 0.0f, 0.0f};  ///< beam colour × 0 (keeps the sign of zero)
    std::vector<double> keyAngle;  ///< dark side, bright line, dark midline, ..., dark side
    std::vector<int> keyBright;
    std::vector<Wedge> beams;
    Wedge tri{};
    double xAt(double angle, double y) const { return sx + (y - sy) * std::tan(angle); }
};

ScatterPlan::ScatterPlan(const ScatterParams& params, const SkyParams& sky, std::uint64_t seed,
                         double time, int width, int height)
    : mImpl(std::make_unique<Impl>()) {
    Impl& m = *mImpl;
    m.params = params;
    m.width = std::max(width, 0);
    m.height = std::max(height, 0);
    m.angles = beamAngles(params, seed, time);
    if (m.angles.empty() || width <= 0 || height <= 0) {
        m.angles.clear();
        return;  // all zeros
    }
    // Outside every shape a pixel is beam · (coverage 0 · alpha).
    const glm::vec3 clear = params.beam * 0.0f;
    m.clear[0] = clear.r;
    m.clear[1] = clear.g;
    m.clear[2] = clear.b;
    const std::vector<double>& angles = m.angles;
    m.sx = sky.sun.x * width;
    m.sy = sky.sun.y * height;
    const double y1 = (1.0 - params.h1) * height;
    const double y2 = (1.0 - params.h2) * height;
    m.y1 = y1;
    const double halfWidth = params.beamWidth * kDegree;

    // Deep-water beams: the quadrilaterals below H1 (corners at H1 and below the image).
    if (y1 > m.sy && y1 < height) {
        for (double a : angles) {
            const double l = a * kDegree - halfWidth;
            const double r = a * kDegree + halfWidth;
            const double yb = height + 2.0;
            m.beams.push_back({{m.xAt(r, y1), y1, m.xAt(r, yb), yb},
                               {m.xAt(l, y1), y1, m.xAt(l, yb), yb}});
        }
    }

    // The triangle near the sun, and its scan-line colour keys.
    const std::vector<int> central = centralBeamIndices(angles, params.centralBeams);
    double left = 0.0, right = 0.0;
    m.triangle = !central.empty() && y2 > m.sy;
    if (m.triangle) {
        left = angles[static_cast<std::size_t>(central.front())] * kDegree - halfWidth;
        right = angles[static_cast<std::size_t>(central.back())] * kDegree + halfWidth;
        m.tri = {{m.sx, m.sy, m.xAt(right, y2), y2}, {m.sx, m.sy, m.xAt(left, y2), y2}};
        m.keyAngle.push_back(left);
        m.keyBright.push_back(0);
        for (std::size_t i = 0; i < central.size(); ++i) {
            const double a = angles[static_cast<std::size_t>(central[i])] * kDegree;
            if (i > 0) {
                const double b = angles[static_cast<std::size_t>(central[i - 1])] * kDegree;
                m.keyAngle.push_back(0.5 * (a + b));
                m.keyBright.push_back(0);
            }
            m.keyAngle.push_back(a);
            m.keyBright.push_back(1);
        }
        m.keyAngle.push_back(right);
        m.keyBright.push_back(0);
    }
    const double pulse = pulseFactor(params, time);
    m.nearAlpha = static_cast<float>(std::clamp(params.nearOpacity * pulse, 0.0, 1.0));
    m.fadeSpan = std::max(height - y1, 1.0);
}

ScatterPlan::~ScatterPlan() = default;

int ScatterPlan::width() const { return mImpl->width; }
int ScatterPlan::height() const { return mImpl->height; }
int ScatterPlan::bandHeight() const { return 16; }
int ScatterPlan::bandCount() const { return (mImpl->height + 15) / 16; }
const float* ScatterPlan::transparent() const { return mImpl->clear; }

void ScatterPlan::renderRowSpan(int y, float* rgba, int& begin, int& end) const {
    const Impl& m = *mImpl;
    begin = end = 0;
    if (m.angles.empty() || y < 0 || y >= m.height) return;
    const int width = m.width;
    // In a shared library every access to a thread_local may be a __tls_get_addr call: the
    // loops below use plain pointers into it.
    thread_local RowScratch perThread;
    RowScratch& scratch = perThread;
    scratch.fit(width);
    float* const bc = scratch.beam.data();
    float* const tc = scratch.tri.data();
    // The shapes' pixel spans, sorted and merged: only those pixels are shaded.
    std::vector<std::pair<int, int>>& spans = scratch.spans;
    spans.clear();
    for (const Wedge& beam : m.beams) coverRow(beam, y, width, scratch.acc.data(), bc, spans);
    if (m.triangle) coverRow(m.tri, y, width, scratch.acc.data(), tc, spans);
    if (spans.empty()) return;
    std::sort(spans.begin(), spans.end());
    std::size_t merged = 0;
    for (std::size_t i = 1; i < spans.size(); ++i) {
        if (spans[i].first <= spans[merged].second)
            spans[merged].second = std::max(spans[merged].second, spans[i].second);
        else
            spans[++merged] = spans[i];
    }
    spans.resize(merged + 1);
    begin = spans.front().first;
    end = spans.back().second;
    // The shading of the rasterised masks, pixel by pixel, inside the spans only.
    const ScatterParams& params = m.params;
    const double py = y + 0.5;
    const float fade = static_cast<float>(
        std::clamp(1.0 - params.beamFade * (py - m.y1) / m.fadeSpan, 0.0, 1.0));
    const float beamAlpha = static_cast<float>(params.beamOpacity) * fade;
    scratch.keyX.resize(m.keyAngle.size());
    double* const keyX = scratch.keyX.data();
    const std::size_t keys = m.keyAngle.size();
    for (std::size_t k = 0; k < keys; ++k) keyX[k] = m.xAt(m.keyAngle[k], py);
    auto shade = [&](int x, float* px) {
        float a = bc[x] * beamAlpha;
        glm::vec3 c = params.beam * a;
        if (tc[x] > 0.0f) {
            const double qx = x + 0.5;
            std::size_t k = 1;
            while (k + 1 < keys && keyX[k] < qx) ++k;
            const double x0 = keyX[k - 1];
            const double x1 = keyX[k];
            const float u = static_cast<float>(
                x1 > x0 ? std::clamp((qx - x0) / (x1 - x0), 0.0, 1.0) : 0.0);
            const float b0 = static_cast<float>(m.keyBright[k - 1]);
            const float b1 = static_cast<float>(m.keyBright[k]);
            const float bright = b0 + (b1 - b0) * u;
            const glm::vec3 nc = params.dark + (params.bright - params.dark) * bright;
            const float ta = tc[x] * m.nearAlpha;
            c = nc * ta + c * (1.0f - ta);
            a = ta + a * (1.0f - ta);
        }
        px[0] = c.r;
        px[1] = c.g;
        px[2] = c.b;
        px[3] = a;
    };
    for (const std::pair<int, int>& span : spans) {
        for (int x = span.first; x < span.second; ++x)
            shade(x, rgba + static_cast<std::size_t>(x) * 4);
        // The masks back to zero for the next row.
        std::fill(bc + span.first, bc + span.second, 0.0f);
        std::fill(tc + span.first, tc + span.second, 0.0f);
    }
}

namespace {

/// Row y of ScatI, whole, into `out`.
void renderRow(const ScatterPlan& plan, int y, float* out) {
    const float* clear = plan.transparent();
    for (int x = 0; x < plan.width(); ++x)
        std::copy(clear, clear + 4, out + static_cast<std::size_t>(x) * 4);
    int begin = 0, end = 0;
    plan.renderRowSpan(y, out, begin, end);
}

}  // namespace

void ScatterPlan::renderBand(int band, float* rgba) const {
    const int row0 = band * bandHeight();
    const int row1 = std::min(mImpl->height, row0 + bandHeight());
    for (int y = row0; y < row1; ++y)
        renderRow(*this, y, rgba + static_cast<std::size_t>(y - row0) * mImpl->width * 4);
}

void renderScatterInto(Image& out, const ScatterParams& params, const SkyParams& sky,
                       std::uint64_t seed, double time, int width, int height) {
    static const std::vector<std::string> kRgba{"R", "G", "B", "A"};
    reuseLargeImage(out, width, height, kRgba);
    if (width <= 0 || height <= 0) return;
    const ScatterPlan plan(params, sky, seed, time, width, height);
    const std::size_t rowFloats = static_cast<std::size_t>(width) * 4;
    const float* clear = plan.transparent();
    tbb::parallel_for(tbb::blocked_range<int>(0, height, 8), [&](const tbb::blocked_range<int>& r) {
        // Rows are made in a transparent row buffer (only the shapes' span is drawn, then put
        // back) and copied out; SSE2 streams them past the cache (written once, mostly
        // transparent, no read of the old pixels). The same bytes either way. The buffer is
        // per thread (a fresh one per task would fault in new pages every frame).
        thread_local std::vector<float> perThread;
        perThread.resize(rowFloats);
        float* const row = perThread.data();  // a plain pointer (see renderRowSpan)
        for (std::size_t i = 0; i < rowFloats; i += 4) std::copy(clear, clear + 4, row + i);
        for (int y = r.begin(); y != r.end(); ++y) {
            float* dst = &out.pixels[static_cast<std::size_t>(y) * rowFloats];
            int begin = 0, end = 0;
            plan.renderRowSpan(y, row, begin, end);
            std::size_t i = 0;
#if defined(__SSE2__)
            if (reinterpret_cast<std::uintptr_t>(dst) % 16 == 0)
                for (; i < rowFloats; i += 4) _mm_stream_ps(dst + i, _mm_loadu_ps(row + i));
#endif
            std::copy(row + i, row + rowFloats, dst + i);
            for (int x = begin; x < end; ++x)
                std::copy(clear, clear + 4, row + static_cast<std::size_t>(x) * 4);
        }
#if defined(__SSE2__)
        _mm_sfence();
#endif
    });
}

Image renderScatter(const ScatterParams& params, const SkyParams& sky, std::uint64_t seed,
                    double time, int width, int height) {
    Image img;
    renderScatterInto(img, params, sky, seed, time, width, height);
    return img;
}

}  // namespace celwater
