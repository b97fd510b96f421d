// celwater — longshore texture maps: see maps.h.
#include "core/longshore/maps.h"

#include "core/foam/foam.h"
#include "core/math/random.h"
#include "core/raster/raster.h"
#include "core/raster/sample.h"

#include <glm/common.hpp>

#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace celwater {
namespace longshore {

namespace {

float clampf(float x, float lo, float hi) { return std::min(hi, std::max(lo, x)); }

/// Smooth value noise on a lattice of `cell` meters, in [0, 1].
double valueNoise(std::uint64_t seed, double x, double y, double cell) {
    const double fx = x / cell, fy = y / cell;
    const double ix = std::floor(fx), iy = std::floor(fy);
    double tx = fx - ix, ty = fy - iy;
    tx = tx * tx * (3.0 - 2.0 * tx);
    ty = ty * ty * (3.0 - 2.0 * ty);
    auto v = [&](double a, double b) {
        return toUniform(hashKeys(seed, {static_cast<std::int64_t>(a), static_cast<std::int64_t>(b)}));
    };
    const double a = v(ix, iy) + (v(ix + 1, iy) - v(ix, iy)) * tx;
    const double b = v(ix, iy + 1) + (v(ix + 1, iy + 1) - v(ix, iy + 1)) * tx;
    return a + (b - a) * ty;
}

/// The outline of a shore-space curve w = f(s) over [0, L], sampled every ds, in pixels.
template <typename F>
void appendCurve(const Swash& swash, const WorldRect& rect, int size, int count, bool reverse,
                 F&& f, std::vector<glm::dvec2>& ring) {
    const double length = swash.shore().length();
    for (int j = 0; j <= count; ++j) {
        const int i = reverse ? count - j : j;
        const double s = length * i / count;
        ring.push_back(rect.toPixel(swash.shore().world(s, f(s)), size));
    }
}

/// The band polygon and the hole rings of one wave, in pixels.
void addWave(const Swash& swash, const WaveState& wave, const WorldRect& rect, int size,
             Rasterizer& band, Rasterizer& holes) {
    const SwashSettings& st = swash.settings();
    const double length = swash.shore().length();
    const int count = std::max(8, static_cast<int>(std::ceil(length / (0.25 * st.cellSize))));
    std::vector<glm::dvec2> ring;
    ring.reserve(2 * static_cast<std::size_t>(count) + 2);
    appendCurve(swash, rect, size, count, false, [&](double s) { return swash.front(wave, s); },
                ring);
    appendCurve(swash, rect, size, count, true,
                [&](double s) { return swash.front(wave, s) - wave.width; }, ring);
    band.addPolygon(ring, FillRule::NonZero, static_cast<float>(wave.fade));

    const std::shared_ptr<const WaveCells> cells = swash.cells(wave.k);
    const VoronoiDiagram& diagram = cells->diagram;
    const std::size_t n = diagram.cells.size();
    std::vector<foam::Ring> rings(n);
    tbb::parallel_for(std::size_t(0), n, [&](std::size_t c) {
        const foam::Ring& unit = cells->unitHoles[c];
        const glm::dvec2 site = diagram.sites[c];
        const double u = swash.holeSize(wave, site.y / st.widthEnd);
        if (unit.size() < 3 || !(u > 0.0)) return;
        foam::Ring hole(unit.size());
        for (std::size_t j = 0; j < unit.size(); ++j) {
            const glm::dvec2 sw = swash.bandToShore(wave, site + u * (unit[j] - site));  // eq. 3
            hole[j] = rect.toPixel(swash.shore().world(sw.x, sw.y), size);
        }
        rings[c] = std::move(hole);
    });
    for (const foam::Ring& hole : rings)
        if (hole.size() >= 3) holes.addPolygon(hole);
}

}  // namespace

WorldRect shoreBounds(const Shore& shore, double w0, double w1, double margin) {
    WorldRect r{glm::dvec2(1e300), glm::dvec2(-1e300)};
    const int count = 512;
    for (int i = 0; i <= count; ++i) {
        const double s = shore.length() * i / count;
        for (double w : {w0, w1}) {
            const glm::dvec2 p = shore.world(s, w);
            r.lo = glm::min(r.lo, p);
            r.hi = glm::max(r.hi, p);
        }
    }
    r.lo -= glm::dvec2(margin);
    r.hi += glm::dvec2(margin);
    return r;
}

void renderWaterFoam(const Swash& swash, const std::vector<WaveState>& waves,
                     const WorldRect& rect, int size, glm::vec3 color, Image& out) {
    Rasterizer bandIn(size, size), holesIn(size, size), bandBack(size, size),
        holesBack(size, size);
    for (const WaveState& wave : waves) {
        if (wave.beta >= 1.0 || wave.fade <= 0.0) continue;
        if (wave.incoming) addWave(swash, wave, rect, size, bandIn, holesIn);
        else addWave(swash, wave, rect, size, bandBack, holesBack);
    }
    if (out.width != size || out.height != size || out.channels != waterFoamChannels())
        out = Image(size, size, waterFoamChannels());
    const Rasterizer* rs[4] = {&bandIn, &holesIn, &bandBack, &holesBack};
    Rasterizer::BandBins bins[4];
    for (int i = 0; i < 4; ++i) bins[i] = rs[i]->binBands(false);
    const int rowsPerBand = RasterOptions{}.bandHeight;
    // Coverage rows per worker thread, reused from band to band (fresh 256 KB buffers per band
    // were page faults); a band no shape touches is written as zeros without drawing.
    tbb::enumerable_thread_specific<std::array<std::vector<float>, 4>> scratch;
    tbb::parallel_for(0, bandIn.bandCount(), [&](int b) {
        const int row0 = b * rowsPerBand, row1 = std::min(size, row0 + rowsPerBand);
        const std::size_t n = static_cast<std::size_t>(row1 - row0) * size;
        float* px = out.pixels.data() + static_cast<std::size_t>(row0) * size * 7;
        if (bins[0][b].empty() && bins[2][b].empty()) {
            std::fill(px, px + n * 7, 0.0f);
            return;
        }
        std::array<std::vector<float>, 4>& cov = scratch.local();
        static const float kZero = 0.0f;
        const float* c[4];
        std::size_t stride[4];
        for (int i = 0; i < 4; ++i) {
            if (bins[i][b].empty()) {  // nothing drawn: coverage 0 everywhere in the band
                c[i] = &kZero;
                stride[i] = 0;
                continue;
            }
            cov[i].assign(n, 0.0f);
            rs[i]->renderBand(bins[i], b, cov[i].data(), false);
            c[i] = cov[i].data();
            stride[i] = 1;
        }
        for (std::size_t k = 0; k < n; ++k, px += 7) {
            const float in = c[0][k * stride[0]] * (1.0f - c[1][k * stride[1]]);
            const float back = c[2][k * stride[2]] * (1.0f - c[3][k * stride[3]]);
            const float f = std::max(in, back);
            px[0] = color.r * f;
            px[1] = color.g * f;
            px[2] = color.b * f;
            px[3] = f;
            px[4] = in;
            px[5] = back;
            px[6] = f;
        }
    });
}

void renderSheet(const Swash& swash, const std::vector<WaveState>& waves, const WorldRect& rect,
                 const Image& waterFoam, Image& out) {
    const int size = waterFoam.width;
    const int alpha = waterFoam.channelIndex("A");
    if (size != waterFoam.height || alpha < 0)
        throw std::invalid_argument("longshore: the sheet needs the square water foam map");
    // One polygon per wave between the shore line and max(0, C_f): shapes combine by maximum,
    // so the union is what any wave covers (clamped, a front still at sea adds no area).
    Rasterizer sheet(size, size);
    const double length = swash.shore().length();
    const int count =
        std::max(8, static_cast<int>(std::ceil(length / (0.25 * swash.settings().cellSize))));
    for (const WaveState& wave : waves) {
        if (wave.beta >= 1.0) continue;
        std::vector<glm::dvec2> ring;
        ring.reserve(2 * static_cast<std::size_t>(count) + 2);
        appendCurve(swash, rect, size, count, false, [](double) { return 0.0; }, ring);
        appendCurve(swash, rect, size, count, true,
                    [&](double s) { return std::max(0.0, swash.front(wave, s)); }, ring);
        sheet.addPolygon(ring);
    }
    if (out.width != size || out.height != size || out.channels != sheetChannels())
        out = Image(size, size, sheetChannels());
    const Rasterizer::BandBins bins = sheet.binBands(false);
    const int rowsPerBand = RasterOptions{}.bandHeight;
    const std::size_t stride = waterFoam.channels.size();
    tbb::parallel_for(0, sheet.bandCount(), [&](int b) {
        const int row0 = b * rowsPerBand, row1 = std::min(size, row0 + rowsPerBand);
        const std::size_t n = static_cast<std::size_t>(row1 - row0) * size;
        float* px = out.pixels.data() + static_cast<std::size_t>(row0) * size;
        std::fill(px, px + n, 0.0f);
        if (bins[b].empty()) return;
        sheet.renderBand(bins, b, px, false);
        const float* foam = waterFoam.pixels.data() + static_cast<std::size_t>(row0) * size * stride + alpha;
        for (std::size_t k = 0; k < n; ++k)
            px[k] *= kSheetSeeThrough * (1.0f - clampf(foam[k * stride], 0.0f, 1.0f));
    });
}

BeachGrid::BeachGrid(const Shore& shore, double w0, double w1, int size, std::uint64_t seed)
    : mSize(size), mW0(w0), mW1(w1) {
    const std::size_t n = static_cast<std::size_t>(size);
    mS.resize(n);
    mPoint.resize(n);
    mNormal.resize(n);
    for (int x = 0; x < size; ++x) {
        const double s = (x + 0.5) * shore.length() / size;
        mS[x] = s;
        mPoint[x] = shore.world(s, 0.0);
        mNormal[x] = shore.normal(s);
    }
    mGrain.resize(n * n);
    const std::uint64_t a = hashKeys(seed, {0x5a4d, 1}), b = hashKeys(seed, {0x5a4d, 2});
    tbb::parallel_for(0, size, [&](int y) {
        const double w = this->w(y);
        for (int x = 0; x < size; ++x) {
            const double s = mS[x];
            const double g = 0.07 * (2.0 * valueNoise(a, s, w, 0.9) - 1.0) +
                             0.035 * (2.0 * valueNoise(b, s, w, 0.13) - 1.0);
            mGrain[static_cast<std::size_t>(y) * n + x] = static_cast<float>(1.0 + g);
        }
    });
}

glm::vec3 BeachGrid::meanDry(const glm::vec3& sand) const {
    glm::dvec3 sum(0.0);
    if (textured())
        for (const glm::vec3& c : mTexture) sum += glm::dvec3(c);
    else
        for (float g : mGrain) sum += glm::dvec3(sand) * double(g);
    const std::size_t n = textured() ? mTexture.size() : mGrain.size();
    return n ? glm::vec3(sum / double(n)) : sand;
}

void BeachGrid::setTexture(const Image& texture, double tileSize) {
    if (texture.empty() || texture.channelIndex("B") != 2 || !(tileSize > 0.0))
        throw std::invalid_argument("longshore: a beach texture needs R, G, B and a tile size > 0");
    const std::size_t n = static_cast<std::size_t>(mSize);
    mTexture.resize(n * n);
    const int rgb[3] = {0, 1, 2};
    tbb::parallel_for(0, mSize, [&](int y) {
        // st.y = w / tile: up the beach is up in the image.
        const float t = static_cast<float>(w(y) / tileSize);
        for (int x = 0; x < mSize; ++x)
            mTexture[static_cast<std::size_t>(y) * n + x] = glm::vec3(
                sampleRepeat(texture, rgb, 3, glm::vec2(static_cast<float>(mS[x] / tileSize), t)));
    });
}

void renderBeach(const Swash& swash, const std::vector<WaveState>& recent, double t,
                 const BeachGrid& grid, const BeachLook& look, const Image& waterFoam,
                 const WorldRect& waterRect, Image& out) {
    const int size = grid.size();
    const SwashSettings& st = swash.settings();
    // Wetness after the backwash is exp(−(t − t_leave(w)) / dry), t_leave linear in w: a
    // product of a column factor E and a row factor F, exact, one multiply per pixel.
    const double c = swash.backwashTime() / (st.limit + st.widthEnd);
    struct Column {
        bool incoming;
        std::vector<double> edge;  ///< C_f (incoming) or the stop front
        std::vector<double> e;     ///< column factor (backwash)
        double fRate;              ///< F = exp(fRate · w)
    };
    std::vector<Column> cols(recent.size());
    tbb::parallel_for(std::size_t(0), recent.size(), [&](std::size_t i) {
        const WaveState& wave = recent[i];
        Column& col = cols[i];
        col.incoming = wave.incoming;
        col.edge.resize(static_cast<std::size_t>(size));
        col.e.resize(static_cast<std::size_t>(size));
        col.fRate = -c / st.dryTime;
        for (int x = 0; x < size; ++x) {
            const double s = grid.s(x);
            if (wave.incoming) {
                col.edge[x] = swash.front(wave, s);
            } else {
                const double cs = swash.stopFront(wave, s);
                col.edge[x] = cs;
                col.e[x] = std::exp((-(t - wave.t0 - swash.incomingTime()) + c * cs) / st.dryTime);
            }
        }
    });
    if (out.width != size || out.height != size || out.channels != beachChannels())
        out = Image(size, size, beachChannels());
    const int back = 5;  // waterFoam's "backwash"
    const int wfSize = waterFoam.width;
    // Per column: the highest edge of any wave (above it the sand is dry: no wave to test), and
    // the w range the backwash foam can reach there, the band between the backwash curves C_f
    // and C_b with room for the band polygon's chords and the bilinear footprint. Outside it the
    // water foam map's taps are exactly 0, so the residue is not looked up.
    std::vector<double> top(static_cast<std::size_t>(size), -std::numeric_limits<double>::infinity());
    for (const Column& col : cols)
        for (int x = 0; x < size; ++x) top[x] = std::max(top[x], col.edge[x]);
    const glm::dvec2 texel = (waterRect.hi - waterRect.lo) / double(std::max(1, wfSize));
    const double reach = 0.25 + 2.0 * std::max(texel.x, texel.y);
    std::vector<double> foamLo(static_cast<std::size_t>(size), std::numeric_limits<double>::infinity());
    std::vector<double> foamHi(static_cast<std::size_t>(size), -std::numeric_limits<double>::infinity());
    bool backwash = false;
    for (const WaveState& wave : recent) {
        if (wave.incoming || wave.beta >= 1.0 || wave.fade <= 0.0) continue;
        backwash = true;
        for (int x = 0; x < size; ++x) {
            const double f = swash.front(wave, grid.s(x));
            foamLo[x] = std::min(foamLo[x], f - wave.width - reach);
            foamHi[x] = std::max(foamHi[x], f + reach);
        }
    }
    tbb::parallel_for(0, size, [&](int y) {
        const double w = grid.w(y);
        // Backwash foam lies below the limit; under the water it is not seen on the sand.
        const bool foamRow = backwash && wfSize > 0 && w > -0.5 && w <= st.limit + 0.5;
        std::vector<double> f(cols.size());
        for (std::size_t i = 0; i < cols.size(); ++i) f[i] = std::exp(cols[i].fRate * w);
        float* px = out.pixels.data() + static_cast<std::size_t>(y) * size * 5;
        for (int x = 0; x < size; ++x, px += 5) {
            double wet = w <= 0.0 ? 1.0 : 0.0;
            if (w <= top[x]) {
                for (std::size_t i = 0; i < cols.size() && wet < 1.0; ++i) {
                    const Column& col = cols[i];
                    if (w > col.edge[x]) continue;
                    wet = col.incoming ? 1.0 : std::max(wet, std::min(1.0, col.e[x] * f[i]));
                }
            }
            float residue = 0.0f;
            if (foamRow && w >= foamLo[x] && w <= foamHi[x]) {
                const glm::dvec2 p = waterRect.toPixel(grid.world(x, w), wfSize);
                residue = clampf(sampleClamped(waterFoam, back, p.x, p.y), 0.0f, 1.0f) * look.residue;
            }
            const glm::vec3 dry = grid.textured() ? grid.texture(x, y) : look.sand * grid.grain(x, y);
            const glm::vec3 sand = dry * (1.0f - look.wetDarkening * static_cast<float>(wet));
            for (int k = 0; k < 3; ++k) px[k] = sand[k] + (look.foam[k] - sand[k]) * residue;
            px[3] = 1.0f;
            px[4] = static_cast<float>(wet);
        }
    });
}

}  // namespace longshore
}  // namespace celwater
