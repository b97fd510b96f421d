#include "core/caustics/scatter.h"

#include "core/caustics/caustic_texture.h"
#include "core/caustics/large_image.h"
#include "core/math/random.h"
#include "core/raster/raster.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <numeric>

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

Image renderBackground(const SkyParams& sky, int width, int height) {
    Image img(width, height, {"R", "G", "B", "A"}, 1.0f);
    const double sx = sky.sun.x * width;
    const double sy = sky.sun.y * height;
    const double sunR = sky.sunRadius * height;
    const double glowR = std::max(sky.glowRadius * height, 1e-9);
    tbb::parallel_for(tbb::blocked_range<int>(0, height), [&](const tbb::blocked_range<int>& r) {
        for (int y = r.begin(); y != r.end(); ++y) {
            const float v = height > 1 ? static_cast<float>(y) / (height - 1) : 0.0f;
            const glm::vec3 grad = sky.top * (1.0f - v) + sky.bottom * v;
            float* px = &img.pixels[static_cast<std::size_t>(y) * width * 4];
            for (int x = 0; x < width; ++x, px += 4) {
                const double d = std::hypot(x + 0.5 - sx, y + 0.5 - sy);
                const double g0 = std::max(0.0, 1.0 - d / glowR);
                const float g = static_cast<float>(g0 * g0);
                glm::vec3 c = grad * (1.0f - g) + sky.glow * g;
                const float s = static_cast<float>(std::clamp(sunR - d + 0.5, 0.0, 1.0));
                c = c * (1.0f - s) + sky.sunColor * s;
                px[0] = c.r;
                px[1] = c.g;
                px[2] = c.b;
            }
        }
    });
    return img;
}

struct ScatterPlan::Impl {
    ScatterParams params;
    int width = 0;
    int height = 0;
    std::vector<double> angles;
    double sx = 0.0, sy = 0.0, y1 = 0.0, fadeSpan = 1.0;
    bool triangle = false;
    float nearAlpha = 0.0f;
    std::vector<double> keyAngle;  ///< dark side, bright line, dark midline, ..., dark side
    std::vector<int> keyBright;
    std::unique_ptr<Rasterizer> beams;
    std::unique_ptr<Rasterizer> tri;
    Rasterizer::BandBins beamBins;
    Rasterizer::BandBins triBins;
    double xAt(double angle, double y) const { return sx + (y - sy) * std::tan(angle); }
};

ScatterPlan::ScatterPlan(const ScatterParams& params, const SkyParams& sky, std::uint64_t seed,
                         double time, int width, int height)
    : mImpl(std::make_unique<Impl>()) {
    Impl& m = *mImpl;
    m.params = params;
    m.width = std::max(width, 0);
    m.height = std::max(height, 0);
    RasterOptions opt;
    opt.samples = 4;
    opt.bandHeight = 16;
    m.beams = std::make_unique<Rasterizer>(m.width, m.height, opt);
    m.tri = std::make_unique<Rasterizer>(m.width, m.height, opt);
    m.angles = beamAngles(params, seed, time);
    if (m.angles.empty() || width <= 0 || height <= 0) {
        m.angles.clear();
        return;
    }
    const std::vector<double>& angles = m.angles;
    m.sx = sky.sun.x * width;
    m.sy = sky.sun.y * height;
    const double y1 = (1.0 - params.h1) * height;
    const double y2 = (1.0 - params.h2) * height;
    m.y1 = y1;
    const double halfWidth = params.beamWidth * kDegree;

    // Deep-water beams: the quadrilaterals below H1.
    if (y1 > m.sy && y1 < height) {
        for (double a : angles) {
            const double l = a * kDegree - halfWidth;
            const double r = a * kDegree + halfWidth;
            const double yb = height + 2.0;
            m.beams->addPolygon(std::vector<glm::dvec2>{
                {m.xAt(l, y1), y1}, {m.xAt(r, y1), y1}, {m.xAt(r, yb), yb}, {m.xAt(l, yb), yb}});
        }
    }

    // The triangle near the sun, and its scan-line colour keys.
    const std::vector<int> central = centralBeamIndices(angles, params.centralBeams);
    double left = 0.0, right = 0.0;
    m.triangle = !central.empty() && y2 > m.sy;
    if (m.triangle) {
        left = angles[static_cast<std::size_t>(central.front())] * kDegree - halfWidth;
        right = angles[static_cast<std::size_t>(central.back())] * kDegree + halfWidth;
        m.tri->addPolygon(std::vector<glm::dvec2>{
            {m.sx, m.sy}, {m.xAt(right, y2), y2}, {m.xAt(left, y2), y2}});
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
    m.beamBins = m.beams->binBands(false);
    m.triBins = m.tri->binBands(false);
}

ScatterPlan::~ScatterPlan() = default;

int ScatterPlan::width() const { return mImpl->width; }
int ScatterPlan::height() const { return mImpl->height; }
int ScatterPlan::bandHeight() const { return 16; }
int ScatterPlan::bandCount() const { return (mImpl->height + 15) / 16; }

void ScatterPlan::renderBand(int band, float* rgba) const {
    const Impl& m = *mImpl;
    const int width = m.width;
    const int row0 = band * bandHeight();
    const int row1 = std::min(m.height, row0 + bandHeight());
    if (row0 >= row1) return;
    const std::size_t n = static_cast<std::size_t>(row1 - row0) * width;
    if (m.angles.empty()) {
        std::fill(rgba, rgba + n * 4, 0.0f);
        return;
    }
    thread_local std::vector<float> beamCov;
    thread_local std::vector<float> triCov;
    thread_local std::vector<double> keyX;
    beamCov.assign(n, 0.0f);
    triCov.assign(n, 0.0f);
    m.beams->renderBand(m.beamBins, band, beamCov.data(), false);
    if (m.triangle) m.tri->renderBand(m.triBins, band, triCov.data(), false);
    keyX.resize(m.keyAngle.size());
    const ScatterParams& params = m.params;
    for (int y = row0; y < row1; ++y) {
        const double py = y + 0.5;
        const float fade = static_cast<float>(
            std::clamp(1.0 - params.beamFade * (py - m.y1) / m.fadeSpan, 0.0, 1.0));
        const float beamAlpha = static_cast<float>(params.beamOpacity) * fade;
        for (std::size_t k = 0; k < m.keyAngle.size(); ++k) keyX[k] = m.xAt(m.keyAngle[k], py);
        float* px = rgba + static_cast<std::size_t>(y - row0) * width * 4;
        const float* bc = &beamCov[static_cast<std::size_t>(y - row0) * width];
        const float* tc = &triCov[static_cast<std::size_t>(y - row0) * width];
        for (int x = 0; x < width; ++x, px += 4) {
            float a = bc[x] * beamAlpha;
            glm::vec3 c = params.beam * a;
            if (tc[x] > 0.0f) {
                const double qx = x + 0.5;
                std::size_t k = 1;
                while (k + 1 < keyX.size() && keyX[k] < qx) ++k;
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
        }
    }
}

Image renderScatter(const ScatterParams& params, const SkyParams& sky, std::uint64_t seed,
                    double time, int width, int height) {
    Image img = makeLargeImage(width, height, {"R", "G", "B", "A"}, 0.0f);
    if (width <= 0 || height <= 0) return img;
    const ScatterPlan plan(params, sky, seed, time, width, height);
    tbb::parallel_for(0, plan.bandCount(), [&](int b) {
        plan.renderBand(b, &img.pixels[static_cast<std::size_t>(b) * plan.bandHeight() *
                                       static_cast<std::size_t>(width) * 4]);
    });
    return img;
}

}  // namespace celwater
