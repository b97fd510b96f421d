#include "core/caustics/underwater.h"

#include "core/memory/large_image.h"
#include "core/caustics/scatter.h"

#include <tbb/blocked_range.h>
#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>

#include <glm/geometric.hpp>
#include <glm/vec4.hpp>

#include "core/math/latlong.h"
#include "core/math/xform.h"

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <optional>
#include <stdexcept>
#include <string>

namespace celwater {
namespace {

int wrapIndex(int i, int n) {
    const int r = i % n;
    return r < 0 ? r + n : r;
}

/// log2(max(hypot(ax, ay), hypot(bx, by), 1e-9)), clamped to [0, top]: the same value as
/// computing all of it, with one hypot when the two footprints clearly differ and no log2
/// when the clamp decides.
double footprintLod(double ax, double ay, double bx, double by, double top) {
    const double sa = ax * ax + ay * ay;
    const double sb = bx * bx + by * by;
    double m;
    if (sa > sb * (1.0 + 1e-9))
        m = std::hypot(ax, ay);
    else if (sb > sa * (1.0 + 1e-9))
        m = std::hypot(bx, by);
    else
        m = std::max(std::hypot(ax, ay), std::hypot(bx, by));
    if (m <= 1.0) return 0.0;  // log2 <= 0 (also covers the 1e-9 floor)
    if (m >= std::exp2(top)) return top;
    return std::min(std::log2(m), top);
}

}  // namespace

glm::dvec3 cameraRay(const Camera& camera, double px, double py, int width, int height) {
    const double hAp = camera.horizontalAperture;
    const double vAp = hAp * height / std::max(width, 1);
    const glm::dvec3 local((px / width - 0.5) * hAp, (0.5 - py / height) * vAp,
                           -static_cast<double>(camera.focalLength));
    return glm::normalize(rotationXYZ(camera.xform.rotateXYZ) * local);
}

namespace {

/// Bilinear RGBA of a premultiplied image at pixel coordinates (centres at +½), transparent
/// outside (the frame's edge fades over half a pixel).
glm::vec4 sampleRgba(const Image& img, double x, double y) {
    const double fx = x - 0.5, fy = y - 0.5;
    const int x0 = static_cast<int>(std::floor(fx)), y0 = static_cast<int>(std::floor(fy));
    const float tx = static_cast<float>(fx - x0), ty = static_cast<float>(fy - y0);
    auto at = [&](int px, int py) {
        if (px < 0 || py < 0 || px >= img.width || py >= img.height) return glm::vec4(0.0f);
        const float* p = &img.pixels[(static_cast<std::size_t>(py) * img.width + px) * 4];
        return glm::vec4(p[0], p[1], p[2], p[3]);
    };
    const glm::vec4 a = at(x0, y0) + (at(x0 + 1, y0) - at(x0, y0)) * tx;
    const glm::vec4 b = at(x0, y0 + 1) + (at(x0 + 1, y0 + 1) - at(x0, y0 + 1)) * tx;
    return a + (b - a) * ty;
}

}  // namespace

void renderEnvironmentInto(Image& out, const Camera& camera, const SkyParams& sky,
                           const Image& scatter, int width) {
    const int w = std::max(2, width - width % 2), h = w / 2;
    if (out.width != w || out.height != h || out.channels != std::vector<std::string>{"R", "G", "B"})
        out = Image(w, h, {"R", "G", "B"});
    // The view: the scatter image's pixels (its size sets the aspect, as the render's does).
    const int vw = std::max(1, scatter.width), vh = std::max(1, scatter.height);
    const bool haveScatter = scatter.channelCount() == 4 && !scatter.empty();
    const double hAp = camera.horizontalAperture, vAp = hAp * vh / vw;
    const double f = camera.focalLength;
    const glm::dmat3 toCamera = glm::transpose(rotationXYZ(camera.xform.rotateXYZ));
    const LatLongMap map(w, h);
    tbb::parallel_for(0, h, [&](int y) {
        const glm::dvec2 lat = map.row(y);
        float* px = &out.pixels[static_cast<std::size_t>(y) * w * 3];
        for (int x = 0; x < w; ++x, px += 3) {
            const glm::dvec3 d = map.direction(x, lat);
            const glm::dvec3 l = toCamera * d;
            // Where the ray crosses the view plane (behind: its mirror image, gradient only).
            const double depth = std::max(std::abs(l.z), 1e-9);
            const double sx = (l.x * f / depth / hAp + 0.5) * vw;
            const double sy = (0.5 - l.y * f / depth / vAp) * vh;
            const float v = static_cast<float>(
                std::clamp(vh > 1 ? (sy - 0.5) / (vh - 1) : 0.0, 0.0, 1.0));
            glm::vec3 c;
            if (l.z < 0.0) {
                c = backgroundAt(sky, v, sx, sy, vw, vh);
                if (haveScatter) {
                    const glm::vec4 s = sampleRgba(scatter, sx, sy);
                    c = c * (1.0f - s.a) + glm::vec3(s);
                }
            } else {
                c = sky.top * (1.0f - v) + sky.bottom * v;
            }
            px[0] = c.r;
            px[1] = c.g;
            px[2] = c.b;
        }
    });
}

TextureMips::TextureMips(const CoverageImage& base) : mOwnBase(base) {
    build(mOwnBase.values.data(), mOwnBase.width, mOwnBase.height, 1, 1.0f);
}

TextureMips::TextureMips(const float* data, int width, int height, std::size_t stride,
                         float scale) {
    build(data, width, height, stride, scale);
}

namespace {

bool isPow2(int n) { return n > 0 && (n & (n - 1)) == 0; }

}  // namespace

void TextureMips::build(const float* data, int width, int height, std::size_t stride,
                        float scale) {
    shape(data, width, height, stride, scale);
    downsample();
}

void TextureMips::shape(const float* data, int width, int height, std::size_t stride,
                        float scale) {
    mLevels.clear();
    mFast.clear();
    if (width <= 0 || height <= 0) {
        mStorage.clear();
        return;
    }
    std::vector<std::pair<int, int>> sizes{{width, height}};
    for (int w = width, h = height; w > 1 || h > 1;) {
        w = std::max(1, w / 2);
        h = std::max(1, h / 2);
        sizes.emplace_back(w, h);
    }
    // Storage for levels 1..: a level of the same size keeps its buffer (a frame loop
    // allocates nothing); vectors moved by the resize keep theirs too.
    if (data != nullptr) {
        mStorage.resize(sizes.size() - 1);
        for (std::size_t i = 1; i < sizes.size(); ++i) {
            CoverageImage& img = mStorage[i - 1];
            if (img.width != sizes[i].first || img.height != sizes[i].second)
                img = CoverageImage(sizes[i].first, sizes[i].second);
        }
    } else {
        mStorage.clear();
    }
    const bool pow2 = isPow2(width) && isPow2(height);
    for (std::size_t i = 0; i < sizes.size(); ++i) {
        Level l;
        l.width = sizes[i].first;
        l.height = sizes[i].second;
        if (i == 0) {
            l.data = data;
            l.stride = stride;
            l.scale = scale;
        } else if (data != nullptr) {
            l.data = mStorage[i - 1].values.data();
        }
        l.pow2 = pow2 && isPow2(l.width) && isPow2(l.height);
        l.ratioX = static_cast<double>(l.width) / width;
        l.ratioY = static_cast<double>(l.height) / height;
        l.invWidth = 1.0 / l.width;
        l.invHeight = 1.0 / l.height;
        mLevels.push_back(l);
        FastLevel f;
        f.data = l.data;
        f.stride = l.stride;
        f.scale = l.scale;
        f.width = l.width;
        f.height = l.height;
        f.ratioX = static_cast<float>(l.ratioX);
        f.ratioY = static_cast<float>(l.ratioY);
        f.offsetX = static_cast<float>(l.width) - 0.5f;
        f.offsetY = static_cast<float>(l.height) - 0.5f;
        f.shift = isPow2(l.width) ? static_cast<int>(std::log2(l.width) + 0.5) : -1;
        mFast.push_back(f);
    }
}

void TextureMips::downsample() {
    if (mLevels.empty() || mLevels[0].data == nullptr) return;
    for (std::size_t i = 1; i < mLevels.size(); ++i) {
        const Level& prev = mLevels[i - 1];
        CoverageImage& next = mStorage[i - 1];
        // The box of texel (x, y) is columns 2x, 2x + 1 and rows 2y, 2y + 1 of the level
        // above, all inside it (no wrap) unless that side is 1 texel (then both are 0).
        const int dx = prev.width > 1 ? 1 : 0;
        const int dy = prev.height > 1 ? 1 : 0;
        const bool dense = prev.stride == 1 && prev.scale == 1.0f;
        tbb::parallel_for(
            tbb::blocked_range<int>(0, next.height, 8), [&](const tbb::blocked_range<int>& r) {
                for (int y = r.begin(); y != r.end(); ++y) {
                    const int y0 = 2 * y, y1 = y0 + dy;
                    float* row = &next.values[static_cast<std::size_t>(y) * next.width];
                    if (dense) {
                        const float* a = prev.data + static_cast<std::size_t>(y0) * prev.width;
                        const float* b = prev.data + static_cast<std::size_t>(y1) * prev.width;
                        int x = 0;
#if defined(__SSE2__)
                        // Four texels from two rows of eight, split into even and odd
                        // columns: the same sums in the same order as below.
                        for (; dx == 1 && x + 4 <= next.width; x += 4) {
                            const __m128 a0 = _mm_loadu_ps(a + 2 * x);
                            const __m128 a1 = _mm_loadu_ps(a + 2 * x + 4);
                            const __m128 b0 = _mm_loadu_ps(b + 2 * x);
                            const __m128 b1 = _mm_loadu_ps(b + 2 * x + 4);
                            const __m128 even = _mm_add_ps(
                                _mm_add_ps(_mm_shuffle_ps(a0, a1, _MM_SHUFFLE(2, 0, 2, 0)),
                                           _mm_shuffle_ps(a0, a1, _MM_SHUFFLE(3, 1, 3, 1))),
                                _mm_shuffle_ps(b0, b1, _MM_SHUFFLE(2, 0, 2, 0)));
                            const __m128 sum =
                                _mm_add_ps(even, _mm_shuffle_ps(b0, b1, _MM_SHUFFLE(3, 1, 3, 1)));
                            _mm_storeu_ps(row + x, _mm_mul_ps(_mm_set1_ps(0.25f), sum));
                        }
#endif
                        for (; x < next.width; ++x) {
                            const int x0 = 2 * x, x1 = x0 + dx;
                            row[x] = 0.25f * (a[x0] + a[x1] + b[x0] + b[x1]);
                        }
                    } else {
                        for (int x = 0; x < next.width; ++x) {
                            const int x0 = 2 * x, x1 = x0 + dx;
                            row[x] = 0.25f * (prev.at(x0, y0) + prev.at(x1, y0) +
                                              prev.at(x0, y1) + prev.at(x1, y1));
                        }
                    }
                }
            });
    }
}

float* TextureMips::beginLevels(int width, int height) {
    if (width <= 0 || height <= 0) {
        shape(nullptr, 0, 0, 1, 1.0f);
        mOwnBase = CoverageImage();
        return nullptr;
    }
    if (mOwnBase.width != width || mOwnBase.height != height)
        mOwnBase = CoverageImage(width, height);
    shape(mOwnBase.values.data(), width, height, 1, 1.0f);
    return mOwnBase.values.data();
}

void TextureMips::finishLevels() { downsample(); }

TextureMips TextureMips::layout(int width, int height) {
    TextureMips m;
    m.shape(nullptr, width, height, 1, 1.0f);
    return m;
}

inline void TextureMips::locate(int level, double x, double y, std::uint32_t& x0,
                                std::uint32_t& y0, float& ux, float& uy) const {
    const Level& img = mLevels[static_cast<std::size_t>(level)];
    double sx, sy, rx, ry;
    if (img.pow2) {
        // Powers of two: x · w / W = x · (w / W) and a / w = a · (1 / w) exactly.
        sx = x * img.ratioX - 0.5;
        sy = y * img.ratioY - 0.5;
        rx = sx - std::floor(sx * img.invWidth) * img.width;
        ry = sy - std::floor(sy * img.invHeight) * img.height;
    } else {
        sx = x * img.width / mLevels[0].width - 0.5;
        sy = y * img.height / mLevels[0].height - 0.5;
        // Reduce to one period first (sx can be large far away), then split.
        rx = sx - std::floor(sx / img.width) * img.width;
        ry = sy - std::floor(sy / img.height) * img.height;
    }
    const double fx = std::floor(rx);
    const double fy = std::floor(ry);
    ux = static_cast<float>(rx - fx);
    uy = static_cast<float>(ry - fy);
    // rx, ry lie in [0, size] up to rounding: wrap without a division.
    int ix = static_cast<int>(fx);
    int iy = static_cast<int>(fy);
    if (ix >= img.width || ix < 0) ix = wrapIndex(ix, img.width);
    if (iy >= img.height || iy < 0) iy = wrapIndex(iy, img.height);
    x0 = static_cast<std::uint32_t>(ix);
    y0 = static_cast<std::uint32_t>(iy);
}

inline float TextureMips::bilinear(int level, std::uint32_t x0, std::uint32_t y0, float ux,
                                   float uy) const {
    const Level& img = mLevels[static_cast<std::size_t>(level)];
    const int ix0 = static_cast<int>(x0);
    const int iy0 = static_cast<int>(y0);
    const int x1 = ix0 + 1 < img.width ? ix0 + 1 : 0;
    const int y1 = iy0 + 1 < img.height ? iy0 + 1 : 0;
    const float top = img.at(ix0, iy0) * (1.0f - ux) + img.at(x1, iy0) * ux;
    const float bottom = img.at(ix0, y1) * (1.0f - ux) + img.at(x1, y1) * ux;
    return top * (1.0f - uy) + bottom * uy;
}

TextureMips::Lookup TextureMips::lookup(double x, double y, double lod) const {
    Lookup at{};
    if (mLevels.empty()) return at;
    const double top = static_cast<double>(mLevels.size() - 1);
    lod = std::clamp(lod, 0.0, top);
    const int l0 = static_cast<int>(std::floor(lod));
    const int l1 = std::min(l0 + 1, static_cast<int>(top));
    at.u = static_cast<float>(lod - l0);
    at.level = static_cast<std::uint8_t>(l0);
    locate(l0, x, y, at.x0[0], at.y0[0], at.ux[0], at.uy[0]);
    at.two = at.u <= 0.0f || l1 == l0 ? 0 : 1;
    if (at.two) locate(l1, x, y, at.x0[1], at.y0[1], at.ux[1], at.uy[1]);
    return at;
}

float TextureMips::fetch(const Lookup& at) const {
    if (mLevels.empty()) return 0.0f;
    const float a = bilinear(at.level, at.x0[0], at.y0[0], at.ux[0], at.uy[0]);
    if (!at.two) return a;
    return a * (1.0f - at.u) + bilinear(at.level + 1, at.x0[1], at.y0[1], at.ux[1], at.uy[1]) *
                                   at.u;
}

/// One level's bilinear sample at level-0 texel position (x, y) in [0, W) × [0, H), in float
/// arithmetic. The position on the level is offset by one period, x · w / W - 0.5 + w, so that
/// it is positive (truncation is floor) and wraps back by a subtraction: [w - 0.5, 2w - 0.5)
/// minus w is [-0.5, w - 0.5), so only -1 needs w added; the right or lower neighbour of the
/// last texel is the first.
template <bool Dense>
inline float TextureMips::bilinearWrapped(const FastLevel& l, float x, float y) {
    const float sx = x * l.ratioX + l.offsetX;
    const float sy = y * l.ratioY + l.offsetY;
    int ix = static_cast<int>(sx);
    int iy = static_cast<int>(sy);
    const float ux = sx - static_cast<float>(ix);
    const float uy = sy - static_cast<float>(iy);
    ix -= l.width;
    iy -= l.height;
    if (ix < 0) ix += l.width;
    if (iy < 0) iy += l.height;
    const std::size_t x0 = static_cast<std::size_t>(ix);
    const std::size_t x1 = ix + 1 < l.width ? x0 + 1 : 0;
    const std::size_t r0 = static_cast<std::size_t>(iy) * static_cast<std::size_t>(l.width);
    const std::size_t r1 =
        iy + 1 < l.height ? r0 + static_cast<std::size_t>(l.width) : 0;
    auto at = [&](std::size_t i) { return Dense ? l.data[i] : l.data[i * l.stride] * l.scale; };
    const float top = at(r0 + x0) * (1.0f - ux) + at(r0 + x1) * ux;
    const float bottom = at(r1 + x0) * (1.0f - ux) + at(r1 + x1) * ux;
    return top * (1.0f - uy) + bottom * uy;
}

/// Trilinear: levels floor(lod) and the next, blended by the fraction (as fetch()).
template <bool Dense>
inline float TextureMips::trilinearWrapped(const FastLevel* levels, int count, float x, float y,
                                           float lod) {
    const int l0 = static_cast<int>(lod);  // lod >= 0
    const float u = lod - static_cast<float>(l0);
    // Levels above 0 are always dense; level 0 is when the pyramid owns it.
    const float a = l0 == 0 ? bilinearWrapped<Dense>(levels[0], x, y)
                            : bilinearWrapped<true>(levels[l0], x, y);
    if (!(u > 0.0f) || l0 + 1 >= count) return a;
    return a * (1.0f - u) + bilinearWrapped<true>(levels[l0 + 1], x, y) * u;
}

namespace {

/// x reduced to [0, n) as a float (x - floor(x / n) · n can round to n, or below 0 by an ulp).
float wrapToPeriod(double x, int n) {
    const double r = x - std::floor(x / n) * n;
    float f = static_cast<float>(r);
    if (f < 0.0f) f += static_cast<float>(n);
    if (f >= static_cast<float>(n)) f = 0.0f;
    return f;
}

bool sameCamera(const Camera& a, const Camera& b) {
    return a.xform.translate == b.xform.translate && a.xform.rotateXYZ == b.xform.rotateXYZ &&
           a.focalLength == b.focalLength && a.horizontalAperture == b.horizontalAperture;
}

}  // namespace

float TextureMips::sampleWrapped(float x, float y, float lod) const {
    if (mFast.empty() || mFast[0].data == nullptr) return 0.0f;
    const int count = static_cast<int>(mFast.size());
    return mFast[0].stride == 1 && mFast[0].scale == 1.0f
               ? trilinearWrapped<true>(mFast.data(), count, x, y, lod)
               : trilinearWrapped<false>(mFast.data(), count, x, y, lod);
}

UnderwaterView::UnderwaterView(const Camera& camera, const UnderwaterLook& look,
                               int textureWidth, int textureHeight,
                               std::shared_ptr<const Image> background)
    : mCamera(camera), mLook(look), mTextureWidth(std::max(textureWidth, 0)),
      mTextureHeight(std::max(textureHeight, 0)), mBackground(std::move(background)) {
    const Image& bgImage = *mBackground;
    const int w = bgImage.width;
    const int h = bgImage.height;
    if (w <= 0 || h <= 0) return;
    mPitch = (static_cast<std::size_t>(w) + 3) & ~std::size_t(3);
    mPixels.assign(static_cast<std::size_t>(h) * kValues * mPitch, 0.0f);
    const TextureMips texture = TextureMips::layout(mTextureWidth, mTextureHeight);
    const int bgc = bgImage.channelCount();
    const glm::dmat3 rot = rotationXYZ(camera.xform.rotateXYZ);
    const glm::dvec3 eye = camera.xform.translate;
    const double hAp = camera.horizontalAperture;
    const double vAp = hAp * h / w;
    // Unnormalised ray direction, linear in the pixel position.
    const glm::dvec3 base = rot * glm::dvec3(-0.5 * hAp, 0.5 * vAp, -camera.focalLength);
    const glm::dvec3 dx = rot * glm::dvec3(hAp / w, 0.0, 0.0);
    const glm::dvec3 dy = rot * glm::dvec3(0.0, -vAp / h, 0.0);
    const double half = 0.5 * look.size;
    const double rise = look.height - eye.y;
    const double fog = std::max(look.fogDistance, 1e-9);
    const double tileScale = look.tiles / look.size;
    const double resX = texture.width();
    const double resY = texture.height();
    const double maxLod = texture.empty() ? 0.0 : texture.levels() - 1;
    tbb::parallel_for(tbb::blocked_range<int>(0, h), [&](const tbb::blocked_range<int>& r) {
        for (int y = r.begin(); y != r.end(); ++y) {
            const float* bg = &bgImage.pixels[static_cast<std::size_t>(y) * w * bgc];
            float* const p = mPixels.data() + static_cast<std::size_t>(y) * kValues * mPitch;
            for (int x = 0; x < w; ++x, bg += bgc) {
                // Missing the plane: the background, f = 0 (no lines).
                p[slot(0, x)] = bg[0];
                p[slot(1, x)] = bg[1];
                p[slot(2, x)] = bg[2];
                const glm::dvec3 d = base + dx * (x + 0.5) + dy * (y + 0.5);
                if (!(d.y > 1e-12 && rise > 0.0)) continue;
                const double t = rise / d.y;
                const double hx = eye.x + t * d.x;
                const double hz = eye.z + t * d.z;
                if (!(std::abs(hx) <= half && std::abs(hz) <= half)) continue;
                // Fog by distance, and a fade over the outer quarter of the plane so its edge
                // never shows.
                const double edge =
                    std::min(1.0, (half - std::max(std::abs(hx), std::abs(hz))) / (0.25 * half));
                const double f = std::exp(-t * glm::length(d) / fog) * edge;
                const float as = static_cast<float>(look.surfaceOpacity * f);
                const glm::vec3 c =
                    glm::vec3(bg[0], bg[1], bg[2]) * (1.0f - as) + look.surfaceColor * as;
                p[slot(0, x)] = c.r;
                p[slot(1, x)] = c.g;
                p[slot(2, x)] = c.b;
                p[slot(3, x)] = static_cast<float>(f);
                if (!texture.empty()) {
                    // Texel coordinates here and one pixel right and down.
                    auto texel = [&](const glm::dvec3& dir, double& u, double& v) {
                        const double tt = rise / dir.y;
                        u = (eye.x + tt * dir.x + half) * tileScale;
                        v = 1.0 - (eye.z + tt * dir.z + half) * tileScale;
                    };
                    double u0, v0, u1, v1, u2, v2;
                    texel(d, u0, v0);
                    const glm::dvec3 ddx = d + dx;
                    const glm::dvec3 ddy = d + dy;
                    u1 = u0, v1 = v0, u2 = u0, v2 = v0;
                    if (ddx.y > 1e-12) texel(ddx, u1, v1);
                    if (ddy.y > 1e-12) texel(ddy, u2, v2);
                    const double lod = footprintLod((u1 - u0) * resX, (v1 - v0) * resY,
                                                    (u2 - u0) * resX, (v2 - v0) * resY, maxLod);
                    // One period of the wrapped texture, so that floats hold it to ~1e-4
                    // texel (the plane spans many periods).
                    p[slot(4, x)] = wrapToPeriod(u0 * resX, texture.width());
                    p[slot(5, x)] = wrapToPeriod(v0 * resY, texture.height());
                    p[slot(6, x)] = static_cast<float>(lod);
                }
            }
        }
    });
}

bool UnderwaterView::matches(const Camera& camera, int textureWidth, int textureHeight,
                             const Image& background) const {
    return sameCamera(camera, mCamera) && textureWidth == mTextureWidth &&
           textureHeight == mTextureHeight && &background == mBackground.get();
}

void UnderwaterView::compositeRow(const TextureMips& texture, int y, const float* sc, int scc,
                                  int scBegin, int scEnd, const float* pr, float* px,
                                  float* alphas) const {
    const bool dense = !texture.mFast.empty() && texture.mFast[0].stride == 1 &&
                       texture.mFast[0].scale == 1.0f;
    if (dense)
        compositeRowT<true>(texture, y, sc, scc, scBegin, scEnd, pr, px, alphas);
    else
        compositeRowT<false>(texture, y, sc, scc, scBegin, scEnd, pr, px, alphas);
}

#if defined(__SSE2__)
namespace {

/// a · b lane by lane, low 32 bits (SSE4.1's _mm_mullo_epi32 in SSE2).
inline __m128i mullo4(__m128i a, __m128i b) {
    const __m128i even = _mm_mul_epu32(a, b);
    const __m128i odd = _mm_mul_epu32(_mm_srli_epi64(a, 32), _mm_srli_epi64(b, 32));
    return _mm_unpacklo_epi32(_mm_shuffle_epi32(even, _MM_SHUFFLE(0, 0, 2, 0)),
                              _mm_shuffle_epi32(odd, _MM_SHUFFLE(0, 0, 2, 0)));
}

/// bilinearWrapped for 4 positions on one level: the same float operations lane by lane (so
/// the same bytes), the texel loads scalar (SSE2 has no gather).
#if defined(__GNUC__)
#define CELWATER_INLINE inline __attribute__((always_inline))
#else
#define CELWATER_INLINE inline
#endif

template <bool Dense>
CELWATER_INLINE __m128 bilinear4(const TextureMips::FastLevel& l, __m128 x, __m128 y) {
    const __m128 sx = _mm_add_ps(_mm_mul_ps(x, _mm_set1_ps(l.ratioX)), _mm_set1_ps(l.offsetX));
    const __m128 sy = _mm_add_ps(_mm_mul_ps(y, _mm_set1_ps(l.ratioY)), _mm_set1_ps(l.offsetY));
    __m128i ix = _mm_cvttps_epi32(sx);
    __m128i iy = _mm_cvttps_epi32(sy);
    const __m128 ux = _mm_sub_ps(sx, _mm_cvtepi32_ps(ix));
    const __m128 uy = _mm_sub_ps(sy, _mm_cvtepi32_ps(iy));
    const __m128i w = _mm_set1_epi32(l.width);
    const __m128i h = _mm_set1_epi32(l.height);
    const __m128i zero = _mm_setzero_si128();
    ix = _mm_sub_epi32(ix, w);
    iy = _mm_sub_epi32(iy, h);
    ix = _mm_add_epi32(ix, _mm_and_si128(_mm_cmplt_epi32(ix, zero), w));
    iy = _mm_add_epi32(iy, _mm_and_si128(_mm_cmplt_epi32(iy, zero), h));
    // Row starts (a shift for a power-of-two width, else SSE2's 32-bit multiply as two
    // 2-lane ones); the row below the last is row 0.
    const __m128i r0 = l.shift >= 0 ? _mm_sll_epi32(iy, _mm_cvtsi32_si128(l.shift)) : mullo4(iy, w);
    const __m128i last = _mm_sub_epi32(h, _mm_set1_epi32(1));
    const __m128i r1 = _mm_andnot_si128(_mm_cmpeq_epi32(iy, last), _mm_add_epi32(r0, w));
    alignas(16) std::int32_t i0[4], i1[4];
    _mm_store_si128(reinterpret_cast<__m128i*>(i0), _mm_add_epi32(r0, ix));
    _mm_store_si128(reinterpret_cast<__m128i*>(i1), _mm_add_epi32(r1, ix));
    const __m128i lastColumn = _mm_cmpeq_epi32(ix, _mm_sub_epi32(w, _mm_set1_epi32(1)));
    const bool wrapX = _mm_movemask_epi8(lastColumn) != 0;
    __m128 t00, t10, t01, t11;
    if (Dense && !wrapX) {
        // Texels x and x + 1 are adjacent: one 8-byte load per lane and row, then split.
        auto pairs = [&](const std::int32_t* i, __m128& left, __m128& right) {
            auto at = [&](int k) { return reinterpret_cast<const __m64*>(l.data + i[k]); };
            const __m128 p01 = _mm_loadh_pi(_mm_loadl_pi(_mm_setzero_ps(), at(0)), at(1));
            const __m128 p23 = _mm_loadh_pi(_mm_loadl_pi(_mm_setzero_ps(), at(2)), at(3));
            left = _mm_shuffle_ps(p01, p23, _MM_SHUFFLE(2, 0, 2, 0));
            right = _mm_shuffle_ps(p01, p23, _MM_SHUFFLE(3, 1, 3, 1));
        };
        pairs(i0, t00, t10);
        pairs(i1, t01, t11);
    } else {
        // Texel by texel, x + 1 wrapping to column 0 after the last.
        alignas(16) std::int32_t dx[4];
        _mm_store_si128(reinterpret_cast<__m128i*>(dx),
                        _mm_sub_epi32(_mm_set1_epi32(1), _mm_and_si128(lastColumn, w)));
        auto at = [&](std::int32_t i) {
            const std::size_t k = static_cast<std::size_t>(i);
            return Dense ? l.data[k] : l.data[k * l.stride] * l.scale;
        };
        auto gather = [&](const std::int32_t* i, int right) {
            return _mm_setr_ps(at(i[0] + right * dx[0]), at(i[1] + right * dx[1]),
                               at(i[2] + right * dx[2]), at(i[3] + right * dx[3]));
        };
        t00 = gather(i0, 0);
        t10 = gather(i0, 1);
        t01 = gather(i1, 0);
        t11 = gather(i1, 1);
    }
    const __m128 vx = _mm_sub_ps(_mm_set1_ps(1.0f), ux);
    const __m128 vy = _mm_sub_ps(_mm_set1_ps(1.0f), uy);
    const __m128 top = _mm_add_ps(_mm_mul_ps(t00, vx), _mm_mul_ps(t10, ux));
    const __m128 bottom = _mm_add_ps(_mm_mul_ps(t01, vx), _mm_mul_ps(t11, ux));
    return _mm_add_ps(_mm_mul_ps(top, vy), _mm_mul_ps(bottom, uy));
}

/// a · (1 - u) + b · u, in the same order as the scalar code.
inline __m128 mix4(__m128 a, __m128 b, __m128 u) {
    return _mm_add_ps(_mm_mul_ps(a, _mm_sub_ps(_mm_set1_ps(1.0f), u)), _mm_mul_ps(b, u));
}

/// Four premultiplied RGBA pixels at `over` (interleaved) blended over the planes r, g, b:
/// c · (1 − A) + C, as the scalar code.
inline void over4(const float* over, __m128& r, __m128& g, __m128& b) {
    __m128 s0 = _mm_loadu_ps(over);
    __m128 s1 = _mm_loadu_ps(over + 4);
    __m128 s2 = _mm_loadu_ps(over + 8);
    __m128 s3 = _mm_loadu_ps(over + 12);
    _MM_TRANSPOSE4_PS(s0, s1, s2, s3);
    const __m128 keep = _mm_sub_ps(_mm_set1_ps(1.0f), s3);
    r = _mm_add_ps(_mm_mul_ps(r, keep), s0);
    g = _mm_add_ps(_mm_mul_ps(g, keep), s1);
    b = _mm_add_ps(_mm_mul_ps(b, keep), s2);
}

}  // namespace
#endif

template <bool Dense>
void UnderwaterView::compositeRowT(const TextureMips& texture, int y, const float* sc, int scc,
                                   int scBegin, int scEnd, const float* pr, float* px,
                                   float* alphas) const {
    const int w = mBackground->width;
    const bool lines = !texture.empty() && texture.mFast[0].data != nullptr;
    const TextureMips::FastLevel* levels = texture.mFast.data();
    const int count = static_cast<int>(texture.mFast.size());
    const glm::vec3 lineColor = mLook.lineColor;
    const float* const p = rowBlock(y);
    // The lines' opacity at pixel x: f = 0 (no plane, or faded out) needs no texel.
    auto lineAlpha = [&](int x) {
        const float f = p[slot(3, x)];
        if (!lines || !(f > 0.0f)) return 0.0f;
        return TextureMips::trilinearWrapped<Dense>(levels, count, p[slot(4, x)],
                                                    p[slot(5, x)], p[slot(6, x)]) *
               f;
    };
    int x = 0;
#if defined(__SSE2__)
    // Four pixels at a time, the same operations as the scalar loop below, lane by lane. The
    // frame is written once and not read back here: streamed past the cache when aligned.
    const bool stream = reinterpret_cast<std::uintptr_t>(px) % 16 == 0;
    // (Texel indices are 32-bit there.)
    const bool small = static_cast<double>(texture.width()) * texture.height() < 2147483648.0;
    if ((!sc || scc == 4) && small) {
        const __m128 one = _mm_set1_ps(1.0f);
        const __m128 lr = _mm_set1_ps(lineColor.r);
        const __m128 lg = _mm_set1_ps(lineColor.g);
        const __m128 lb = _mm_set1_ps(lineColor.b);
        for (; x + 4 <= w; x += 4, px += 16) {
            const float* const q = p + slot(0, x);
            const std::size_t step = slot(1, x) - slot(0, x);
            if (x % 16 == 0) {
                // The 7 streams, a few cache lines ahead: they miss the cache every frame
                // (28 MB), and the texel loads keep the hardware prefetcher behind.
                for (std::size_t k = 0; k < kValues; ++k)
                    _mm_prefetch(reinterpret_cast<const char*>(q + k * step + 128), _MM_HINT_T0);
            }
            __m128 r = _mm_loadu_ps(q);
            __m128 g = _mm_loadu_ps(q + step);
            __m128 b = _mm_loadu_ps(q + 2 * step);
            __m128 al = _mm_setzero_ps();
            if (lines) {
                const __m128 f = _mm_loadu_ps(q + 3 * step);
                const int hit = _mm_movemask_ps(_mm_cmpgt_ps(f, _mm_setzero_ps()));
                const __m128 lod = _mm_loadu_ps(q + 6 * step);
                const __m128i level = _mm_cvttps_epi32(lod);
                const int l0 = _mm_cvtsi128_si32(level);
                const bool oneLevel =
                    _mm_movemask_epi8(_mm_cmpeq_epi32(level, _mm_set1_epi32(l0))) == 0xFFFF;
                if (hit == 0xF && oneLevel) {
                    const __m128 u = _mm_sub_ps(lod, _mm_cvtepi32_ps(level));
                    const __m128 lx = _mm_loadu_ps(q + 4 * step);
                    const __m128 ly = _mm_loadu_ps(q + 5 * step);
                    __m128 t = l0 == 0 ? bilinear4<Dense>(levels[0], lx, ly)
                                       : bilinear4<true>(levels[l0], lx, ly);
                    if (l0 + 1 < count) {
                        // Lanes with u = 0 keep the first level alone, as the scalar code.
                        const __m128 two = _mm_cmpgt_ps(u, _mm_setzero_ps());
                        const __m128 t2 = mix4(t, bilinear4<true>(levels[l0 + 1], lx, ly), u);
                        t = _mm_or_ps(_mm_and_ps(two, t2), _mm_andnot_ps(two, t));
                    }
                    al = _mm_mul_ps(t, f);
                } else if (hit != 0) {
                    // Lanes on different levels, or some off the plane: one by one.
                    al = _mm_setr_ps(lineAlpha(x), lineAlpha(x + 1), lineAlpha(x + 2),
                                     lineAlpha(x + 3));
                }
            }
            if (alphas) _mm_storeu_ps(alphas + x, al);
            r = mix4(r, lr, al);
            g = mix4(g, lg, al);
            b = mix4(b, lb, al);
            // The props, then ScatI (in front of everything), premultiplied RGBA per pixel.
            if (pr) over4(pr + static_cast<std::size_t>(x) * 4, r, g, b);
            if (sc && x + 4 > scBegin && x < scEnd) over4(sc + static_cast<std::size_t>(x) * 4, r, g, b);
            __m128 a = one;
            _MM_TRANSPOSE4_PS(r, g, b, a);
            if (stream) {
                _mm_stream_ps(px, r);
                _mm_stream_ps(px + 4, g);
                _mm_stream_ps(px + 8, b);
                _mm_stream_ps(px + 12, a);
            } else {
                _mm_storeu_ps(px, r);
                _mm_storeu_ps(px + 4, g);
                _mm_storeu_ps(px + 8, b);
                _mm_storeu_ps(px + 12, a);
            }
        }
    }
#endif
    for (; x < w; ++x, px += 4) {
        const float al = lineAlpha(x);
        if (alphas) alphas[x] = al;
        float r = p[slot(0, x)] * (1.0f - al) + lineColor.r * al;
        float g = p[slot(1, x)] * (1.0f - al) + lineColor.g * al;
        float b = p[slot(2, x)] * (1.0f - al) + lineColor.b * al;
        if (pr) {
            const float* q = pr + static_cast<std::size_t>(x) * 4;
            r = r * (1.0f - q[3]) + q[0];
            g = g * (1.0f - q[3]) + q[1];
            b = b * (1.0f - q[3]) + q[2];
        }
        if (sc && x >= scBegin && x < scEnd) {
            const float* s = sc + static_cast<std::size_t>(x) * scc;
            r = r * (1.0f - s[3]) + s[0];
            g = g * (1.0f - s[3]) + s[1];
            b = b * (1.0f - s[3]) + s[2];
        }
        px[0] = r;
        px[1] = g;
        px[2] = b;
        px[3] = 1.0f;
    }
}

Image UnderwaterView::render(const TextureMips& texture, const Image& scatter) const {
    if (texture.width() != mTextureWidth || texture.height() != mTextureHeight)
        throw std::invalid_argument("UnderwaterView::render: texture size differs");
    const int w = mBackground->width;
    const int h = mBackground->height;
    Image out = makeLargeImage(w, h, {"R", "G", "B", "A"}, 1.0f);
    if (w <= 0 || h <= 0) return out;
    const bool haveScatter = scatter.width == w && scatter.height == h &&
                             scatter.channelCount() >= 4;
    const int scc = scatter.channelCount();
    tbb::parallel_for(tbb::blocked_range<int>(0, h), [&](const tbb::blocked_range<int>& r) {
        for (int y = r.begin(); y != r.end(); ++y)
            compositeRow(texture, y,
                         haveScatter ? &scatter.pixels[static_cast<std::size_t>(y) * w * scc]
                                     : nullptr,
                         scc, 0, w, nullptr, &out.pixels[static_cast<std::size_t>(y) * w * 4]);
#if defined(__SSE2__)
        _mm_sfence();  // the streamed rows are complete before the task ends
#endif
    });
    return out;
}

Image UnderwaterView::render(const TextureMips& texture, const ScatterPlan* scatter) const {
    Image out;
    renderInto(out, texture, scatter);
    return out;
}

void UnderwaterView::renderInto(Image& out, const TextureMips& texture,
                                const ScatterPlan* scatter) const {
    renderInto(out, texture, scatter, nullptr);
}

namespace {

/// A props pass's AOV channels, found by name (-1: absent).
struct PropChannels {
    int a = -1, z = -1, n = -1, p = -1, fwd = -1, bwd = -1, crypto = -1;
    PropChannels() = default;
    explicit PropChannels(const Image& img)
        : a(img.channelIndex("A")), z(img.channelIndex("Z")), n(img.channelIndex("N.X")),
          p(img.channelIndex("P.X")), fwd(img.channelIndex("forward.u")),
          bwd(img.channelIndex("backward.u")),
          crypto(img.channelIndex(std::string(kCryptoLayer) + "00.R")) {}
};

}  // namespace

/// What the AOVs of the view need for one frame, fixed before the rows are drawn.
struct UnderwaterView::AovFrame {
    const UnderwaterAovs& in;
    const AovLayout& layout;
    PixelProjector now, before, after;
    bool still;  ///< the camera does not move: the plane and the sky stand still on screen
    glm::dmat3 rot;
    glm::dvec3 eye;
    double hAp, vAp, focal, rise;
    PropChannels props;
    std::uint32_t objectOf(float id) const {
        for (const auto& [value, index] : in.ids)
            if (value == id) return index;
        return kNoObject;
    }
};

void UnderwaterView::renderInto(Image& out, const TextureMips& texture, const ScatterPlan* scatter,
                                const UnderwaterProps* props, const UnderwaterAovs* aovs) const {
    if (texture.width() != mTextureWidth || texture.height() != mTextureHeight)
        throw std::invalid_argument("UnderwaterView::render: texture size differs");
    const int w = mBackground->width;
    const int h = mBackground->height;
    static const std::vector<std::string> kRgba{"R", "G", "B", "A"};
    const std::size_t nc = aovs ? std::size_t(aovs->layout->channelCount) : 4;
    reuseLargeImage(out, w, h, aovs ? aovs->layout->channels : kRgba, 1.0f);
    if (w <= 0 || h <= 0) return;
    if (!scatter || scatter->width() != w || scatter->height() != h) scatter = nullptr;
    const Image* propImage = props ? props->image : nullptr;
    if (propImage && propImage->empty()) propImage = nullptr;
    const ShotWindow win = propImage ? props->window : ShotWindow{};
    if (propImage && (propImage->width != win.width || propImage->height != win.height ||
                      propImage->channelCount() < 4 || win.x0 < 0 || win.y0 < 0 ||
                      win.x0 + win.width > w || win.y0 + win.height > h))
        throw std::invalid_argument("UnderwaterView::render: the props' image is not its window");
    std::optional<AovFrame> frame;
    std::optional<tbb::enumerable_thread_specific<PixelAovs>> accumulators;
    if (aovs) {
        accumulators.emplace(*aovs->layout);
        const double hAp = mCamera.horizontalAperture;
        frame.emplace(AovFrame{*aovs, *aovs->layout, PixelProjector(mCamera, w, h),
                               PixelProjector(aovs->before, w, h), PixelProjector(aovs->after, w, h),
                               sameCamera(aovs->before, mCamera) && sameCamera(aovs->after, mCamera),
                               rotationXYZ(mCamera.xform.rotateXYZ), mCamera.xform.translate, hAp,
                               hAp * h / w, double(mCamera.focalLength),
                               mLook.height - mCamera.xform.translate.y,
                               propImage ? PropChannels(*propImage) : PropChannels()});
    }
    tbb::parallel_for(tbb::blocked_range<int>(0, h, 4), [&](const tbb::blocked_range<int>& r) {
        // ScatI row by row into a transparent row: only its non-transparent span is written,
        // and put back to transparent after the row is blended; the props' row likewise (their
        // window's part); with AOVs the beauty's row first apart, then every channel.
        // (Plain pointers into the thread_locals: in a shared library each access to one may
        // be a __tls_get_addr call.)
        thread_local std::vector<float> scatterRows, propRows, beautyRows, alphaRows;
        float* row = nullptr;
        const float* const clear = scatter ? scatter->transparent() : nullptr;
        if (scatter) {
            scatterRows.resize(static_cast<std::size_t>(w) * 4);
            row = scatterRows.data();
            for (int x = 0; x < w; ++x)
                std::copy(clear, clear + 4, row + static_cast<std::size_t>(x) * 4);
        }
        float* propRow = nullptr;
        if (propImage) {
            propRows.assign(static_cast<std::size_t>(w) * 4, 0.0f);
            propRow = propRows.data();
        }
        float* beautyRow = nullptr;
        float* alphaRow = nullptr;  // the lines' opacity per pixel, as the beauty drew them
        if (aovs) {
            beautyRows.resize(static_cast<std::size_t>(w) * 4);
            beautyRow = beautyRows.data();
            alphaRows.resize(static_cast<std::size_t>(w));
            alphaRow = alphaRows.data();
        }
        const std::size_t pnc = propImage ? std::size_t(propImage->channelCount()) : 0;
        for (int y = r.begin(); y != r.end(); ++y) {
            int begin = 0, end = 0;
            if (scatter) scatter->renderRowSpan(y, row, begin, end);
            // The props' window covers this row: its RGBA into the transparent row.
            const bool propsHere = propImage && y >= win.y0 && y < win.y0 + win.height;
            const float* propsOfRow =
                propsHere ? &propImage->pixels[std::size_t(y - win.y0) * win.width * pnc] : nullptr;
            if (propsHere)
                for (int x = 0; x < win.width; ++x)
                    std::copy(propsOfRow + x * pnc, propsOfRow + x * pnc + 4,
                              propRow + std::size_t(win.x0 + x) * 4);
            // Outside ScatI's span its pixels are transparent: c · (1 - 0) + 0 = c, skipped.
            float* const dst = &out.pixels[static_cast<std::size_t>(y) * w * nc];
            compositeRow(texture, y, row, 4, begin, end, propsHere ? propRow : nullptr,
                         aovs ? beautyRow : dst, alphaRow);
            if (aovs)
                aovRow(*frame, accumulators->local(), y, beautyRow, alphaRow, row, begin, end,
                       propsHere ? propsOfRow : nullptr, pnc, win, dst);
            for (int x = begin; x < end; ++x)
                std::copy(clear, clear + 4, row + static_cast<std::size_t>(x) * 4);
            if (propsHere)
                std::fill(propRow + std::size_t(win.x0) * 4,
                          propRow + std::size_t(win.x0 + win.width) * 4, 0.0f);
        }
#if defined(__SSE2__)
        _mm_sfence();  // the streamed rows are complete before the task ends
#endif
    });
}

float UnderwaterView::propFragments(const AovFrame& F, const float* q, float beams,
                                    PixelAovs& acc) const {
    const PropChannels& pc = F.props;
    if (pc.a < 0 || !(q[pc.a] > 0.0f)) return 0.0f;
    const UnderwaterAovs& in = F.in;
    const std::size_t nm = in.matteKind.size();
    acc.clear();
    AovFragment f;
    if (pc.z >= 0) f.depth = q[pc.z];
    if (pc.n >= 0) f.normal = {q[pc.n], q[pc.n + 1], q[pc.n + 2]};
    if (pc.p >= 0) f.position = {q[pc.p], q[pc.p + 1], q[pc.p + 2]};
    if (pc.fwd >= 0) f.forward = {q[pc.fwd], q[pc.fwd + 1]};
    if (pc.bwd >= 0) f.backward = {q[pc.bwd], q[pc.bwd + 1]};
    float mattes[kMaxMattes];
    for (int k = 0; pc.crypto >= 0 && k < kCryptoRanks; ++k) {
        f.weight = q[pc.crypto + 2 * k + 1];
        if (!(f.weight > 0.0f)) break;
        f.object = F.objectOf(q[pc.crypto + 2 * k]);
        // Beams lie over everything; a prop's matte is its share under them.
        for (std::size_t m = 0; m < nm; ++m)
            mattes[m] = in.matteKind[m] == UnderwaterMatte::Beams ? beams
                        : in.matteKind[m] == UnderwaterMatte::Object && in.matteObject[m] == f.object
                            ? 1.0f - beams
                            : 0.0f;
        acc.add(f, mattes);
    }
    return std::min(1.0f, q[pc.a]);
}

void UnderwaterView::aovRow(const AovFrame& F, PixelAovs& acc, int y, const float* beauty,
                            const float* alphas, const float* scatterRow, int begin, int end,
                            const float* propsRow, std::size_t pnc, const ShotWindow& win,
                            float* out) const {
    const UnderwaterAovs& in = F.in;
    const int w = mBackground->width, h = mBackground->height;
    const std::size_t nc = std::size_t(F.layout.channelCount);
    const std::size_t nm = in.matteKind.size();
    const float* const p = rowBlock(y);
    float mattes[kMaxMattes];
    const double sy = y + 0.5 - in.sunCentre.y;
    for (int x = 0; x < w; ++x) {
        float* o = out + std::size_t(x) * nc;
        std::copy(beauty + std::size_t(x) * 4, beauty + std::size_t(x) * 4 + 4, o);
        const float beams =
            scatterRow && x >= begin && x < end ? scatterRow[std::size_t(x) * 4 + 3] : 0.0f;
        const float under = 1.0f - beams;  // what ScatI lets through
        // The props' fragments.
        const bool inWindow = propsRow && x >= win.x0 && x < win.x0 + win.width;
        const float covered =
            inWindow ? propFragments(F, propsRow + std::size_t(x - win.x0) * pnc, beams, acc) : 0.0f;
        // What lies behind them: the plane where the ray meets it, else the sky.
        AovFragment f;
        f.weight = 1.0f - covered;
        const float hit = p[slot(3, x)];
        const float lines = alphas[x];
        const float tint = static_cast<float>(mLook.surfaceOpacity) * hit;
        const glm::dvec3 d = F.rot * glm::dvec3(((x + 0.5) / w - 0.5) * F.hAp,
                                                (0.5 - (y + 0.5) / h) * F.vAp, -F.focal);
        glm::dvec2 at, then;
        float skyShare = 1.0f;
        if (hit > 0.0f && d.y > 1e-12 && F.rise > 0.0) {
            const double t = F.rise / d.y;
            const glm::dvec3 point = F.eye + t * d;
            f.object = in.water;
            f.depth = float(t * F.focal);
            f.position = glm::vec3(point);
            f.normal = glm::vec3(0.0f, -1.0f, 0.0f);  // the underside, facing the camera
            if (!F.still) {
                const bool ok = F.now.project(point, at);
                f.forward = pixelMotion(at, then, ok && F.after.project(point, then));
                f.backward = pixelMotion(at, then, ok && F.before.project(point, then));
            }
            skyShare = (1.0f - tint) * (1.0f - lines);
        } else {
            f.object = in.sky;
            if (!F.still) {
                const glm::dvec3 dir = glm::normalize(d);
                const bool ok = F.now.projectDirection(dir, at);
                f.forward = pixelMotion(at, then, ok && F.after.projectDirection(dir, then));
                f.backward = pixelMotion(at, then, ok && F.before.projectDirection(dir, then));
            }
        }
        // The sun's disc, antialiased over its edge's pixel.
        const double sx = x + 0.5 - in.sunCentre.x, reach = in.sunRadius + 0.5;
        const double d2 = sx * sx + sy * sy;
        const float disc =
            d2 < reach * reach ? float(std::clamp(reach - std::sqrt(d2), 0.0, 1.0)) : 0.0f;
        for (std::size_t m = 0; m < nm; ++m) {
            float v = 0.0f;
            switch (in.matteKind[m]) {
                case UnderwaterMatte::Object: v = in.matteObject[m] == f.object ? under : 0.0f; break;
                case UnderwaterMatte::Lines: v = lines * under; break;
                case UnderwaterMatte::Sun: v = skyShare * disc * under; break;
                case UnderwaterMatte::Beams: v = beams; break;
                case UnderwaterMatte::Water: v = tint * (1.0f - lines) * under; break;
                case UnderwaterMatte::Sky: v = skyShare * under; break;
            }
            mattes[m] = v;
        }
        if (covered > 0.0f) {
            acc.add(f, mattes);
            acc.write(o);
        } else {
            acc.writeWhole(f, mattes, o);
        }
    }
}

Image renderUnderwater(const Camera& camera, const UnderwaterLook& look,
                       const TextureMips& texture, const Image& background,
                       const Image& scatter) {
    // A non-owning handle: the view lives only for this call.
    const std::shared_ptr<const Image> bg(&background, [](const Image*) {});
    return UnderwaterView(camera, look, texture.width(), texture.height(), bg)
        .render(texture, scatter);
}

}  // namespace celwater
