#include "core/caustics/underwater.h"

#include "core/caustics/large_image.h"
#include "core/caustics/scatter.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <glm/geometric.hpp>

#include <algorithm>
#include "core/math/xform.h"

#include <cmath>
#include <stdexcept>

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
    if (width <= 0 || height <= 0) return;
    std::vector<Level> levels;
    Level base;
    base.data = data;
    base.stride = stride;
    base.scale = scale;
    base.width = width;
    base.height = height;
    levels.push_back(base);
    // The level sizes first, so that the storage never moves under a level's pointer.
    std::vector<std::pair<int, int>> sizes;
    for (int w = width, h = height; w > 1 || h > 1;) {
        w = std::max(1, w / 2);
        h = std::max(1, h / 2);
        sizes.emplace_back(w, h);
    }
    if (data != nullptr) mStorage.reserve(sizes.size());
    for (const auto& wh : sizes) {
        Level l;
        l.width = wh.first;
        l.height = wh.second;
        if (data != nullptr) {
            const Level& prev = levels.back();
            mStorage.emplace_back(wh.first, wh.second);
            CoverageImage& next = mStorage.back();
            tbb::parallel_for(
                tbb::blocked_range<int>(0, next.height, 8), [&](const tbb::blocked_range<int>& r) {
                    for (int y = r.begin(); y != r.end(); ++y) {
                        const int y0 = wrapIndex(2 * y, prev.height);
                        const int y1 = wrapIndex(2 * y + 1, prev.height);
                        float* row = &next.values[static_cast<std::size_t>(y) * next.width];
                        for (int x = 0; x < next.width; ++x) {
                            const int x0 = wrapIndex(2 * x, prev.width);
                            const int x1 = wrapIndex(2 * x + 1, prev.width);
                            row[x] = 0.25f * (prev.at(x0, y0) + prev.at(x1, y0) +
                                              prev.at(x0, y1) + prev.at(x1, y1));
                        }
                    }
                });
            l.data = next.values.data();
        }
        levels.push_back(l);
    }
    const bool pow2 = isPow2(width) && isPow2(height);
    for (Level& l : levels) {
        l.pow2 = pow2 && isPow2(l.width) && isPow2(l.height);
        l.ratioX = static_cast<double>(l.width) / width;
        l.ratioY = static_cast<double>(l.height) / height;
        l.invWidth = 1.0 / l.width;
        l.invHeight = 1.0 / l.height;
    }
    mLevels = std::move(levels);
}

TextureMips TextureMips::layout(int width, int height) {
    TextureMips m;
    m.build(nullptr, width, height, 1, 1.0f);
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

namespace {

bool sameCamera(const Camera& a, const Camera& b) {
    return a.xform.translate == b.xform.translate && a.xform.rotateXYZ == b.xform.rotateXYZ &&
           a.focalLength == b.focalLength && a.horizontalAperture == b.horizontalAperture;
}

}  // namespace

UnderwaterView::UnderwaterView(const Camera& camera, const UnderwaterLook& look,
                               int textureWidth, int textureHeight,
                               std::shared_ptr<const Image> background)
    : mCamera(camera), mLook(look), mTextureWidth(std::max(textureWidth, 0)),
      mTextureHeight(std::max(textureHeight, 0)), mBackground(std::move(background)) {
    const Image& bgImage = *mBackground;
    const int w = bgImage.width;
    const int h = bgImage.height;
    mRowStart.assign(static_cast<std::size_t>(std::max(h, 0)) + 1, 0);
    if (w <= 0 || h <= 0) return;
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
    std::vector<std::vector<Hit>> rows(static_cast<std::size_t>(h));
    tbb::parallel_for(tbb::blocked_range<int>(0, h), [&](const tbb::blocked_range<int>& r) {
        for (int y = r.begin(); y != r.end(); ++y) {
            const float* bg = &bgImage.pixels[static_cast<std::size_t>(y) * w * bgc];
            std::vector<Hit>& hits = rows[static_cast<std::size_t>(y)];
            for (int x = 0; x < w; ++x, bg += bgc) {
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
                Hit hit{};
                hit.x = static_cast<std::uint32_t>(x);
                hit.lineFog = static_cast<float>(f);
                hit.color[0] = c.r;
                hit.color[1] = c.g;
                hit.color[2] = c.b;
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
                    hit.texel = texture.lookup(u0 * resX, v0 * resY, lod);
                }
                hits.push_back(hit);
            }
        }
    });
    std::size_t total = 0;
    for (int y = 0; y < h; ++y) {
        mRowStart[static_cast<std::size_t>(y)] = total;
        total += rows[static_cast<std::size_t>(y)].size();
    }
    mRowStart[static_cast<std::size_t>(h)] = total;
    mHits.resize(total);
    tbb::parallel_for(0, h, [&](int y) {
        const std::vector<Hit>& row = rows[static_cast<std::size_t>(y)];
        std::copy(row.begin(), row.end(),
                  mHits.begin() +
                      static_cast<std::ptrdiff_t>(mRowStart[static_cast<std::size_t>(y)]));
    });
}

bool UnderwaterView::matches(const Camera& camera, int textureWidth, int textureHeight,
                             const Image& background) const {
    return sameCamera(camera, mCamera) && textureWidth == mTextureWidth &&
           textureHeight == mTextureHeight && &background == mBackground.get();
}

void UnderwaterView::compositeRow(const TextureMips& texture, int y, const float* sc, int scc,
                                  float* px) const {
    const Image& background = *mBackground;
    const int w = background.width;
    const int bgc = background.channelCount();
    const bool lines = !texture.empty();
    const glm::vec3 lineColor = mLook.lineColor;
    const float* bg = &background.pixels[static_cast<std::size_t>(y) * w * bgc];
    const Hit* hit = mHits.data() + mRowStart[static_cast<std::size_t>(y)];
    const Hit* end = mHits.data() + mRowStart[static_cast<std::size_t>(y) + 1];
    for (int x = 0; x < w; ++x, px += 4, bg += bgc) {
        glm::vec3 c;
        if (hit != end && hit->x == static_cast<std::uint32_t>(x)) {
            c = glm::vec3(hit->color[0], hit->color[1], hit->color[2]);
            if (lines) {
                const float al = texture.fetch(hit->texel) * hit->lineFog;
                c = c * (1.0f - al) + lineColor * al;
            }
            ++hit;
        } else {
            c = glm::vec3(bg[0], bg[1], bg[2]);
        }
        if (sc) {
            const float* s = sc + static_cast<std::size_t>(x) * scc;
            c = c * (1.0f - s[3]) + glm::vec3(s[0], s[1], s[2]);
        }
        px[0] = c.r;
        px[1] = c.g;
        px[2] = c.b;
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
                         scc, &out.pixels[static_cast<std::size_t>(y) * w * 4]);
    });
    return out;
}

Image UnderwaterView::render(const TextureMips& texture, const ScatterPlan* scatter) const {
    if (texture.width() != mTextureWidth || texture.height() != mTextureHeight)
        throw std::invalid_argument("UnderwaterView::render: texture size differs");
    const int w = mBackground->width;
    const int h = mBackground->height;
    Image out = makeLargeImage(w, h, {"R", "G", "B", "A"}, 1.0f);
    if (w <= 0 || h <= 0) return out;
    if (!scatter || scatter->width() != w || scatter->height() != h) scatter = nullptr;
    const int band = scatter ? scatter->bandHeight() : 16;
    const int bands = (h + band - 1) / band;
    tbb::parallel_for(0, bands, [&](int b) {
        thread_local std::vector<float> rows;
        const int row0 = b * band;
        const int row1 = std::min(h, row0 + band);
        if (scatter) {
            rows.resize(static_cast<std::size_t>(row1 - row0) * w * 4);
            scatter->renderBand(b, rows.data());
        }
        for (int y = row0; y < row1; ++y)
            compositeRow(texture, y,
                         scatter ? &rows[static_cast<std::size_t>(y - row0) * w * 4] : nullptr,
                         4, &out.pixels[static_cast<std::size_t>(y) * w * 4]);
    });
    return out;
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
