#include "core/caustics/caustic_texture.h"

#include "core/geometry/spline.h"
#include "core/memory/pool.h"
#include "core/math/random.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <glm/geometric.hpp>

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace celwater {
namespace {

constexpr double kTwoPi = 6.283185307179586;
constexpr double kReference = 1024.0;  // widths and radii are pixels of a 1024 texture
// Arc length between the samples of a curvy line, pixels. A chord of length h departs from a
// curve of radius R by h² / (8 R): 4 px keeps that under 0.1 px for R above 20 px (the lines of
// a 2048² texture with 500 cells bend no tighter), and the width sinusoid (one cycle per edge)
// is followed as closely; shorter edges keep their 8 samples at least.
constexpr double kSampleSpacing = 4.0;

/// The edge's curve leaving one of its ends: points from that end (translated by `delta`),
/// followed for arc length `r` at most; the last point is exactly at r (or the far end).
std::vector<glm::dvec2> trace(const std::vector<glm::dvec2>& pts, bool forward, glm::dvec2 delta,
                              double r) {
    std::vector<glm::dvec2> out;
    const int n = static_cast<int>(pts.size());
    if (n < 2) return out;
    auto at = [&](int i) { return pts[static_cast<std::size_t>(forward ? i : n - 1 - i)] + delta; };
    out.push_back(at(0));
    double s = 0.0;
    for (int i = 1; i < n; ++i) {
        const glm::dvec2 a = at(i - 1);
        const glm::dvec2 b = at(i);
        const double l = glm::length(b - a);
        if (s + l >= r) {
            const double u = l > 0.0 ? (r - s) / l : 0.0;
            out.push_back(a + (b - a) * u);
            return out;
        }
        s += l;
        out.push_back(b);
    }
    return out;
}

double polylineLength(const std::vector<glm::dvec2>& pts) {
    double s = 0.0;
    for (std::size_t i = 1; i < pts.size(); ++i) s += glm::length(pts[i] - pts[i - 1]);
    return s;
}

}  // namespace

double loopPeriodOf(double period, double loop) {
    if (loop <= 0.0 || period <= 0.0) return period;
    const double n = std::max(1.0, std::round(loop / period));
    return loop / n;
}

double loopTime(double time, double loop) {
    if (!(loop > 0.0)) return time;
    double t = std::fmod(time, loop);
    if (t < 0.0) t += loop;
    return t >= loop ? 0.0 : t;
}

CausticNetwork::CausticNetwork(const CausticTextureParams& params, std::uint64_t seed)
    : mParams(params) {
    const CausticLineStyle& line = mParams.line;
    if (!(line.u1 > 0.0 && line.u1 < line.u2 && line.u2 < 1.0))
        throw std::invalid_argument("caustics: line.u1 and line.u2 must satisfy 0 < u1 < u2 < 1");
    const auto sites = uniformSites(hashKeys(seed, {1}), mParams.cells, {0.0, 0.0}, {1.0, 1.0});
    mDiagram = mParams.tileable ? buildPeriodicVoronoi(sites, {0.0, 0.0}, {1.0, 1.0})
                                : buildVoronoi(sites, {0.0, 0.0}, {1.0, 1.0});
    mEdgeRandom.resize(mDiagram.edges.size());
    for (std::size_t e = 0; e < mEdgeRandom.size(); ++e) {
        CounterRng rng(hashKeys(seed, {2, static_cast<std::int64_t>(e)}));
        mEdgeRandom[e].a = rng.uniform(-1.0, 1.0);
        mEdgeRandom[e].b = rng.uniform(-0.3, 0.3);
        mEdgeRandom[e].phase = rng.uniform(0.0, kTwoPi);
    }
    const CausticMotion& m = mParams.motion;
    const double jitter = std::clamp(m.periodJitter, 0.0, 0.9);
    mVertexMotion.resize(mDiagram.vertices.size());
    for (std::size_t v = 0; v < mVertexMotion.size(); ++v) {
        CounterRng rng(hashKeys(seed, {3, static_cast<std::int64_t>(v)}));
        const double alpha = rng.uniform(0.0, kTwoPi);
        const double rx = m.radiusX / kReference * rng.uniform(0.7, 1.3);
        const double ry = m.radiusY / kReference * rng.uniform(0.7, 1.3);
        VertexMotion& vm = mVertexMotion[v];
        vm.axisX = rx * glm::dvec2(std::cos(alpha), std::sin(alpha));
        vm.axisY = ry * glm::dvec2(-std::sin(alpha), std::cos(alpha));
        vm.period = loopPeriodOf(m.period * (1.0 + jitter * rng.uniform(-1.0, 1.0)),
                                 mParams.loopPeriod);
        vm.phase = rng.uniform(0.0, kTwoPi);
        vm.slide = glm::dvec2(1.0);
        if (!mDiagram.periodic) {
            const glm::dvec2 p = mDiagram.vertices[v];
            if (p.x < 1e-9 || p.x > 1.0 - 1e-9) vm.slide.x = 0.0;
            if (p.y < 1e-9 || p.y > 1.0 - 1e-9) vm.slide.y = 0.0;
        }
    }
}

std::vector<glm::dvec2> CausticNetwork::vertexPositions(double time) const {
    time = loopTime(time, mParams.loopPeriod);
    std::vector<glm::dvec2> out(mDiagram.vertices.size());
    for (std::size_t v = 0; v < out.size(); ++v) {
        const VertexMotion& vm = mVertexMotion[v];
        if (!(vm.period > 0.0)) {
            out[v] = mDiagram.vertices[v];
            continue;
        }
        // Reduce the time to one period first: large frame numbers keep full precision, and a
        // loop's frames t and t + loop give the same bytes.
        const double cycles = time / vm.period;
        const double angle = kTwoPi * (cycles - std::floor(cycles)) + vm.phase;
        const glm::dvec2 d = vm.axisX * std::cos(angle) + vm.axisY * std::sin(angle);
        out[v] = mDiagram.vertices[v] + d * vm.slide;
    }
    return out;
}

double CausticNetwork::maxSpeed() const {
    double best = 0.0;
    for (const VertexMotion& vm : mVertexMotion)
        if (vm.period > 0.0)
            best = std::max(best, kTwoPi * std::max(glm::length(vm.axisX), glm::length(vm.axisY)) /
                                      vm.period * kReference);
    return best;
}

std::vector<CausticNetwork::Stroke> CausticNetwork::strokes(double time, int resolution) const {
    const std::vector<glm::dvec2> pos = vertexPositions(time);
    const double res = resolution;
    const double scale = res / kReference;
    const CausticLineStyle& style = mParams.line;
    std::vector<Stroke> out(mDiagram.edges.size());
    tbb::parallel_for(std::size_t(0), out.size(), [&](std::size_t e) {
        const VoronoiEdge& edge = mDiagram.edges[e];
        const glm::dvec2 v1 = (pos[static_cast<std::size_t>(edge.v0)] + edge.shift0) * res;
        const glm::dvec2 v2 = (pos[static_cast<std::size_t>(edge.v1)] + edge.shift1) * res;
        Stroke& s = out[e];
        s.edge = static_cast<int>(e);
        const double len = glm::length(v2 - v1);
        if (!(len > 1e-9)) return;
        if (edge.site1 < 0) {  // box side of a bounded texture: straight, never drawn
            s.points = {v1, v2};
            s.widths = {0.0, 0.0};
            return;
        }
        const glm::dvec2 d = (v2 - v1) / len;
        const glm::dvec2 n(-d.y, d.x);
        const EdgeRandom& rnd = mEdgeRandom[e];
        const glm::dvec2 delta = len * style.perturbation * (rnd.a * n + rnd.b * d);
        CardinalSpline spline({v1, v1 + style.u1 * (v2 - v1) + delta,
                               v1 + style.u2 * (v2 - v1) + delta, v2},
                              style.tension);
        const double total = spline.length();
        const int count =
            std::clamp(static_cast<int>(std::ceil(total / kSampleSpacing)) + 1, 8, 128);
        const auto samples = spline.sampleByArcLength(count);
        s.points.reserve(samples.size());
        s.widths.reserve(samples.size());
        for (const SplineSample& smp : samples) {
            const double phase = kTwoPi * style.widthFrequency * smp.s / total + rnd.phase;
            const double w = style.width * scale * (1.0 + style.widthAmplitude * std::sin(phase));
            s.points.push_back(smp.point);
            s.widths.push_back(std::max(w, 0.0));
        }
    });
    return out;
}

CausticTexture CausticNetwork::render(double time, int resolution) const {
    CausticTexture tex;
    tex.line = CoverageImage(resolution, resolution, 0.0f);
    tex.corner = CoverageImage(resolution, resolution, 0.0f);
    tex.cellId = CoverageImage(resolution, resolution, -1.0f);
    renderBands(time, resolution,
                [&](int row0, int row1, const float* line, const float* corner,
                    const float* cellId) {
                    const std::size_t at = static_cast<std::size_t>(row0) * resolution;
                    const std::size_t n = static_cast<std::size_t>(row1 - row0) * resolution;
                    std::copy(line, line + n, tex.line.values.begin() + at);
                    std::copy(corner, corner + n, tex.corner.values.begin() + at);
                    std::copy(cellId, cellId + n, tex.cellId.values.begin() + at);
                });
    return tex;
}

void CausticNetwork::renderBands(double time, int resolution, const BandSink& emit) const {
    if (resolution <= 0) return;
    RasterOptions opt;
    opt.wrapX = opt.wrapY = mDiagram.periodic;
    opt.bandHeight = 16;
    const int bandHeight = opt.bandHeight;
    const int bandCount = (resolution + bandHeight - 1) / bandHeight;
    const std::size_t bandSize = static_cast<std::size_t>(bandHeight) * resolution;
    if (mDiagram.edges.empty()) {  // blank masks, no cells
        tbb::parallel_for(0, bandCount, [&](int b) {
            const int row0 = b * bandHeight;
            const int row1 = std::min(resolution, row0 + bandHeight);
            const std::vector<float> zero(bandSize, 0.0f);
            const std::vector<float> none(bandSize, -1.0f);
            emit(row0, row1, zero.data(), zero.data(), none.data());
        });
        return;
    }

    const std::vector<Stroke> all = strokes(time, resolution);
    Rasterizer lines(resolution, resolution, opt);
    Rasterizer corners(resolution, resolution, opt);
    Rasterizer labels(resolution, resolution, opt);
    for (std::size_t e = 0; e < all.size(); ++e)
        if (mDiagram.edges[e].site1 >= 0 && all[e].points.size() >= 2)
            lines.addStroke(all[e].points, all[e].widths);

    const double res = resolution;
    const double radius = mParams.corner.radius * res / kReference;
    std::vector<double> lengths(all.size());
    for (std::size_t e = 0; e < all.size(); ++e) lengths[e] = polylineLength(all[e].points);
    std::vector<glm::dvec2> ring;
    for (std::size_t c = 0; c < mDiagram.cells.size(); ++c) {
        const VoronoiCell& cell = mDiagram.cells[c];
        const int m = static_cast<int>(cell.corners.size());
        if (m < 3) continue;
        // Cell outline from the curvy lines (for the id map).
        ring.clear();
        for (int k = 0; k < m; ++k) {
            const VoronoiEdge& edge = mDiagram.edges[static_cast<std::size_t>(cell.edges[k])];
            const auto& pts = all[static_cast<std::size_t>(cell.edges[k])].points;
            const bool rev = cell.reversed[static_cast<std::size_t>(k)];
            const glm::dvec2 delta =
                (cell.shifts[static_cast<std::size_t>(k)] - (rev ? edge.shift1 : edge.shift0)) *
                res;
            for (std::size_t i = 0; i + 1 < pts.size(); ++i)
                ring.push_back(pts[rev ? pts.size() - 1 - i : i] + delta);
        }
        labels.addPolygon(ring, FillRule::NonZero, static_cast<float>(c));
        if (!mParams.corner.enabled || !(radius > 0.0)) continue;
        for (int k = 0; k < m; ++k) {
            const int kp = (k + m - 1) % m;
            const std::size_t ea = static_cast<std::size_t>(cell.edges[k]);
            const std::size_t eb = static_cast<std::size_t>(cell.edges[kp]);
            const VoronoiEdge& a = mDiagram.edges[ea];
            const VoronoiEdge& b = mDiagram.edges[eb];
            if (a.site1 < 0 || b.site1 < 0) continue;
            if (all[ea].points.size() < 2 || all[eb].points.size() < 2) continue;
            const double r = std::min(radius, 0.45 * std::min(lengths[ea], lengths[eb]));
            if (!(r > 0.25)) continue;
            const glm::dvec2 shift = cell.shifts[static_cast<std::size_t>(k)];
            const bool ra = cell.reversed[static_cast<std::size_t>(k)];
            const bool rb = cell.reversed[static_cast<std::size_t>(kp)];
            // Side k leaves the corner at its start (edge v0 unless reversed); side k-1 arrives
            // at the corner at its end (edge v1 unless reversed).
            const glm::dvec2 da = (shift - (ra ? a.shift1 : a.shift0)) * res;
            const glm::dvec2 db = (shift - (rb ? b.shift0 : b.shift1)) * res;
            const auto pa = trace(all[ea].points, !ra, da, r);
            const auto pb = trace(all[eb].points, rb, db, r);
            if (pa.size() < 2 || pb.size() < 2) continue;
            const glm::dvec2 v = pa.front();
            const glm::dvec2 qa = pa.back();
            const glm::dvec2 qb = pb.back();
            ring.assign(pa.begin(), pa.end());
            constexpr int kArc = 10;
            for (int i = 1; i < kArc; ++i) {
                const double u = static_cast<double>(i) / kArc;
                ring.push_back((1 - u) * (1 - u) * qa + 2 * u * (1 - u) * v + u * u * qb);
            }
            for (std::size_t i = pb.size(); i-- > 1;) ring.push_back(pb[i]);
            corners.addPolygon(ring, FillRule::NonZero);
        }
    }
    const Rasterizer::BandBins lineBins = lines.binBands(false);
    const Rasterizer::BandBins cornerBins = corners.binBands(false);
    const Rasterizer::BandBins labelBins = labels.binBands(true);
    const bool fillGaps = !mDiagram.cells.empty();
    // Band buffers are reused from band to band (fresh ones cost a fill each), from a pool:
    // `emit` may run parallel work, during which its thread could start another band.
    struct BandBuffers {
        std::vector<float> line, corner, cellId;
    };
    Pool<BandBuffers> pool;
    tbb::parallel_for(tbb::blocked_range<int>(0, bandCount, 1),
                      [&](const tbb::blocked_range<int>& r) {
        const Pool<BandBuffers>::Lease buf = pool.lease();
        std::vector<float>& line = buf->line;
        std::vector<float>& corner = buf->corner;
        std::vector<float>& cellId = buf->cellId;
        line.resize(bandSize);
        corner.resize(bandSize);
        cellId.resize(bandSize);
        for (int b = r.begin(); b != r.end(); ++b) {
            const int row0 = b * bandHeight;
            const int row1 = std::min(resolution, row0 + bandHeight);
            const std::size_t n = static_cast<std::size_t>(row1 - row0) * resolution;
            std::fill(line.begin(), line.begin() + n, 0.0f);
            std::fill(corner.begin(), corner.begin() + n, 0.0f);
            std::fill(cellId.begin(), cellId.begin() + n, -1.0f);
            lines.renderBand(lineBins, b, line.data(), false);
            corners.renderBand(cornerBins, b, corner.data(), false);
            labels.renderBand(labelBins, b, cellId.data(), true);
            // Pixel centres that fell exactly between two outlines (rounding): take a
            // neighbour's id.
            for (int y = row0; fillGaps && y < row1; ++y) {
                float* row = &cellId[static_cast<std::size_t>(y - row0) * resolution];
                float last = -1.0f;
                for (int x = 0; x < resolution; ++x) {
                    if (row[x] >= 0.0f) {
                        last = row[x];
                        continue;
                    }
                    if (last < 0.0f)
                        for (int k = x + 1; k < resolution && last < 0.0f; ++k) last = row[k];
                    row[x] = last;
                }
            }
            emit(row0, row1, line.data(), corner.data(), cellId.data());
        }
    });
}

}  // namespace celwater
