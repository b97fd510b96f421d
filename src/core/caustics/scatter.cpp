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

Image renderScatter(const ScatterParams& params, const SkyParams& sky, std::uint64_t seed,
                    double time, int width, int height) {
    Image img = makeLargeImage(width, height, {"R", "G", "B", "A"}, 0.0f);
    const std::vector<double> angles = beamAngles(params, seed, time);
    if (angles.empty() || width <= 0 || height <= 0) return img;
    const double sx = sky.sun.x * width;
    const double sy = sky.sun.y * height;
    const double y1 = (1.0 - params.h1) * height;
    const double y2 = (1.0 - params.h2) * height;
    const double halfWidth = params.beamWidth * kDegree;
    auto xAt = [&](double angle, double y) { return sx + (y - sy) * std::tan(angle); };

    // Deep-water beams: the quadrilaterals below H1.
    RasterOptions opt;
    opt.samples = 4;
    Rasterizer beams(width, height, opt);
    if (y1 > sy && y1 < height) {
        for (double a : angles) {
            const double l = a * kDegree - halfWidth;
            const double r = a * kDegree + halfWidth;
            const double yb = height + 2.0;
            beams.addPolygon(std::vector<glm::dvec2>{
                {xAt(l, y1), y1}, {xAt(r, y1), y1}, {xAt(r, yb), yb}, {xAt(l, yb), yb}});
        }
    }
    CoverageImage beamCov;
    beams.render(beamCov);

    // The triangle near the sun, and its scan-line colour keys.
    const std::vector<int> central = centralBeamIndices(angles, params.centralBeams);
    CoverageImage triCov(width, height, 0.0f);
    double left = 0.0, right = 0.0;
    const bool triangle = !central.empty() && y2 > sy;
    if (triangle) {
        left = angles[static_cast<std::size_t>(central.front())] * kDegree - halfWidth;
        right = angles[static_cast<std::size_t>(central.back())] * kDegree + halfWidth;
        Rasterizer tri(width, height, opt);
        tri.addPolygon(
            std::vector<glm::dvec2>{{sx, sy}, {xAt(right, y2), y2}, {xAt(left, y2), y2}});
        tri.render(triCov);
    }
    // Keys along a scan line as angles: dark side, bright line, dark midline, ..., dark side.
    std::vector<double> keyAngle;
    std::vector<int> keyBright;
    if (triangle) {
        keyAngle.push_back(left);
        keyBright.push_back(0);
        for (std::size_t i = 0; i < central.size(); ++i) {
            const double a = angles[static_cast<std::size_t>(central[i])] * kDegree;
            if (i > 0) {
                const double b = angles[static_cast<std::size_t>(central[i - 1])] * kDegree;
                keyAngle.push_back(0.5 * (a + b));
                keyBright.push_back(0);
            }
            keyAngle.push_back(a);
            keyBright.push_back(1);
        }
        keyAngle.push_back(right);
        keyBright.push_back(0);
    }
    const double pulse = pulseFactor(params, time);
    const float nearAlpha = static_cast<float>(std::clamp(params.nearOpacity * pulse, 0.0, 1.0));
    const double fadeSpan = std::max(height - y1, 1.0);

    tbb::parallel_for(tbb::blocked_range<int>(0, height), [&](const tbb::blocked_range<int>& rr) {
        std::vector<double> keyX(keyAngle.size());
        for (int y = rr.begin(); y != rr.end(); ++y) {
            const double py = y + 0.5;
            const float fade = static_cast<float>(
                std::clamp(1.0 - params.beamFade * (py - y1) / fadeSpan, 0.0, 1.0));
            const float beamAlpha = static_cast<float>(params.beamOpacity) * fade;
            for (std::size_t k = 0; k < keyAngle.size(); ++k) keyX[k] = xAt(keyAngle[k], py);
            float* px = &img.pixels[static_cast<std::size_t>(y) * width * 4];
            const float* bc = &beamCov.values[static_cast<std::size_t>(y) * width];
            const float* tc = &triCov.values[static_cast<std::size_t>(y) * width];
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
                    const float b0 = static_cast<float>(keyBright[k - 1]);
                    const float b1 = static_cast<float>(keyBright[k]);
                    const float bright = b0 + (b1 - b0) * u;
                    const glm::vec3 nc = params.dark + (params.bright - params.dark) * bright;
                    const float ta = tc[x] * nearAlpha;
                    c = nc * ta + c * (1.0f - ta);
                    a = ta + a * (1.0f - ta);
                }
                px[0] = c.r;
                px[1] = c.g;
                px[2] = c.b;
                px[3] = a;
            }
        }
    });
    return img;
}

}  // namespace celwater
