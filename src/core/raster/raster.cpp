#include "core/raster/raster.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <glm/geometric.hpp>

#include <algorithm>
#include <cmath>
#include <stdexcept>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

namespace celwater {

Rasterizer::Rasterizer(int width, int height, RasterOptions options)
    : mWidth(std::max(width, 0)), mHeight(std::max(height, 0)), mOptions(options) {
    mOptions.samples = std::max(mOptions.samples, 1);
    mOptions.bandHeight = std::max(mOptions.bandHeight, 1);
}

void Rasterizer::clear() {
    mShapes.clear();
    mSegments.clear();
    mEdges.clear();
    mInstances.clear();
}

void Rasterizer::addStroke(const std::vector<glm::dvec2>& points, double width, float value) {
    addStroke(points, std::vector<double>(points.size(), width), value);
}

void Rasterizer::addStroke(const std::vector<glm::dvec2>& points,
                           const std::vector<double>& widths, float value) {
    if (widths.size() != points.size())
        throw std::invalid_argument("Rasterizer::addStroke: one width per point expected");
    if (points.size() < 2) return;
    Shape shape;
    shape.first = mSegments.size();
    shape.lo = glm::dvec2(1e300);
    shape.hi = glm::dvec2(-1e300);
    for (std::size_t i = 0; i + 1 < points.size(); ++i) {
        const double ra = 0.5 * widths[i];
        const double rb = 0.5 * widths[i + 1];
        if (!(ra > 0.0 || rb > 0.0)) continue;
        Segment s{points[i], points[i + 1], std::max(ra, 0.0), std::max(rb, 0.0), 0.0, 0.0};
        const double r = std::max(s.ra, s.rb) + 1.0;
        s.ylo = std::min(s.a.y, s.b.y) - r;
        s.yhi = std::max(s.a.y, s.b.y) + r;
        shape.lo = glm::min(shape.lo, glm::min(s.a, s.b) - r);
        shape.hi = glm::max(shape.hi, glm::max(s.a, s.b) + r);
        mSegments.push_back(s);
    }
    shape.count = mSegments.size() - shape.first;
    if (shape.count == 0) return;
    shape.value = value;
    addShape(shape);
}

void Rasterizer::addPolygon(const std::vector<std::vector<glm::dvec2>>& rings, FillRule rule,
                            float value) {
    Shape shape;
    shape.polygon = true;
    shape.rule = rule;
    shape.value = value;
    shape.first = mEdges.size();
    shape.lo = glm::dvec2(1e300);
    shape.hi = glm::dvec2(-1e300);
    for (const auto& ring : rings) {
        if (ring.size() < 3) continue;
        for (std::size_t i = 0; i < ring.size(); ++i) {
            const glm::dvec2 a = ring[i];
            const glm::dvec2 b = ring[(i + 1) % ring.size()];
            shape.lo = glm::min(shape.lo, a);
            shape.hi = glm::max(shape.hi, a);
            if (a.y == b.y) continue;
            if (a.y < b.y)
                mEdges.push_back({a.x, a.y, b.x, b.y, 1});
            else
                mEdges.push_back({b.x, b.y, a.x, a.y, -1});
        }
    }
    shape.count = mEdges.size() - shape.first;
    if (shape.count == 0) return;
    // By top end, so that a band finds its edges by bisection (the crossings are sorted when
    // drawn, so the order does not change the result).
    const auto first = mEdges.begin() + static_cast<std::ptrdiff_t>(shape.first);
    std::sort(first, mEdges.end(), [](const Edge& p, const Edge& q) {
        if (p.y0 != q.y0) return p.y0 < q.y0;
        if (p.y1 != q.y1) return p.y1 < q.y1;
        if (p.x0 != q.x0) return p.x0 < q.x0;
        if (p.x1 != q.x1) return p.x1 < q.x1;
        return p.dir < q.dir;
    });
    for (auto it = first; it != mEdges.end(); ++it)
        shape.maxEdgeHeight = std::max(shape.maxEdgeHeight, it->y1 - it->y0);
    shape.lo -= 1.0;
    shape.hi += 1.0;
    addShape(shape);
}

void Rasterizer::addShape(Shape shape) {
    const std::size_t index = mShapes.size();
    mShapes.push_back(shape);
    const double w = mWidth;
    const double h = mHeight;
    int kx0 = 0, kx1 = 0, ky0 = 0, ky1 = 0;
    if (mOptions.wrapX && mWidth > 0) {
        kx0 = static_cast<int>(std::ceil(-shape.hi.x / w));
        kx1 = static_cast<int>(std::floor((w - shape.lo.x) / w));
    }
    if (mOptions.wrapY && mHeight > 0) {
        ky0 = static_cast<int>(std::ceil(-shape.hi.y / h));
        ky1 = static_cast<int>(std::floor((h - shape.lo.y) / h));
    }
    for (int ky = ky0; ky <= ky1; ++ky)
        for (int kx = kx0; kx <= kx1; ++kx) {
            const glm::dvec2 off(kx * w, ky * h);
            const glm::dvec2 lo = shape.lo + off;
            const glm::dvec2 hi = shape.hi + off;
            if (hi.x < 0.0 || hi.y < 0.0 || lo.x > w || lo.y > h) continue;
            Instance in;
            in.shape = index;
            in.offset = off;
            in.y0 = std::max(0, static_cast<int>(std::floor(lo.y)));
            in.y1 = std::min(mHeight, static_cast<int>(std::ceil(hi.y)) + 1);
            if (in.y1 > in.y0) mInstances.push_back(in);
        }
}

void Rasterizer::render(CoverageImage& out) const {
    out = CoverageImage(mWidth, mHeight, 0.0f);
    draw(out, false, 0.0f);
}

void Rasterizer::renderMax(CoverageImage& target) const {
    if (target.width != mWidth || target.height != mHeight)
        throw std::invalid_argument("Rasterizer::renderMax: target size differs");
    draw(target, false, 0.0f);
}

void Rasterizer::renderLabels(CoverageImage& out, float background) const {
    out = CoverageImage(mWidth, mHeight, background);
    draw(out, true, background);
}

int Rasterizer::bandCount() const {
    return mHeight > 0 ? (mHeight + mOptions.bandHeight - 1) / mOptions.bandHeight : 0;
}

Rasterizer::BandBins Rasterizer::binBands(bool labels) const {
    const int band = mOptions.bandHeight;
    const int bands = bandCount();
    BandBins bins(static_cast<std::size_t>(bands));
    for (std::size_t i = 0; i < mInstances.size(); ++i) {
        const Instance& in = mInstances[i];
        if (labels && !mShapes[in.shape].polygon) continue;
        for (int b = in.y0 / band; b <= (in.y1 - 1) / band && b < bands; ++b)
            bins[static_cast<std::size_t>(b)].push_back(i);
    }
    return bins;
}

void Rasterizer::renderBand(const BandBins& bins, int band, float* rows, bool labels) const {
    if (mWidth == 0 || band < 0 || band >= bandCount()) return;
    thread_local Scratch scratch;
    const int row0 = band * mOptions.bandHeight;
    const int row1 = std::min(mHeight, row0 + mOptions.bandHeight);
    for (std::size_t i : bins[static_cast<std::size_t>(band)]) {
        const Instance& in = mInstances[i];
        const int y0 = std::max(row0, in.y0);
        const int y1 = std::min(row1, in.y1);
        if (y0 >= y1) continue;
        if (mShapes[in.shape].polygon)
            drawPolygon(rows, row0, in, y0, y1, labels, scratch);
        else if (!labels)
            drawStroke(rows, row0, in, y0, y1, scratch);
    }
}

void Rasterizer::draw(CoverageImage& target, bool labels, float background) const {
    (void)background;
    if (mWidth == 0 || mHeight == 0) return;
    const BandBins bins = binBands(labels);
    const int band = mOptions.bandHeight;
    tbb::parallel_for(tbb::blocked_range<int>(0, bandCount()),
                      [&](const tbb::blocked_range<int>& r) {
                          for (int b = r.begin(); b != r.end(); ++b)
                              renderBand(bins, b,
                                         &target.values[static_cast<std::size_t>(b) * band *
                                                        static_cast<std::size_t>(mWidth)],
                                         labels);
                      });
}

namespace {

// Branch-free min / max with the operand order of SSE's minps / maxps (x < y ? x : y), so the
// scalar and the SIMD stroke paths give the same bytes.
inline float minf(float x, float y) { return x < y ? x : y; }
inline float maxf(float x, float y) { return x > y ? x : y; }

/// One segment of a stroke on one row, in float relative to the segment's start a: the pixel
/// x0 has its centre at (apx0, apy) from a; the segment is a + u·(abx, aby), u in [0, 1],
/// with radius ra + dr·u; inv = 1 / |ab|² (0 for a point).
struct StrokeRow {
    float apx0, apy, abx, aby, inv, ra, dr, value;
    int x0;
};

/// Coverage of the pixel whose centre is `apx` right of a: the 1-D box-filter overlap
/// min(d + ½, rad) - max(d - ½, -rad) across the nearest centre-line point (d its distance,
/// rad the radius there), written min(1, rad + ½ - d, rad + ½ + d, 2 rad): exactly 1 inside.
inline float strokeCoverage(const StrokeRow& r, float apx) {
    const float t = (apx * r.abx + r.apy * r.aby) * r.inv;
    const float u = minf(1.0f, maxf(0.0f, t));
    const float rad = r.ra + r.dr * u;
    const float qx = apx - r.abx * u;
    const float qy = r.apy - r.aby * u;
    const float d = std::sqrt(qx * qx + qy * qy);
    const float s = rad + 0.5f;
    return minf(minf(1.0f, s - d), minf(s + d, rad + rad));
}

/// Combines the segment's coverage of pixels [from, to) of `row` by maximum. Any pixel may be
/// drawn (a pixel beyond the segment's reach gets no coverage) and drawn again (combining by
/// maximum): the SIMD path draws whole groups of four.
void strokeSpan(const StrokeRow& r, float* row, int width, int from, int to) {
    int x = from;
#if defined(__SSE2__)
    if (width >= 4) {
        const __m128 zero = _mm_setzero_ps();
        const __m128 one = _mm_set1_ps(1.0f);
        const __m128 half = _mm_set1_ps(0.5f);
        const __m128 abx = _mm_set1_ps(r.abx), aby = _mm_set1_ps(r.aby);
        const __m128 apy = _mm_set1_ps(r.apy), dotY = _mm_set1_ps(r.apy * r.aby);
        const __m128 inv = _mm_set1_ps(r.inv), ra = _mm_set1_ps(r.ra), dr = _mm_set1_ps(r.dr);
        const __m128 value = _mm_set1_ps(r.value), apx0 = _mm_set1_ps(r.apx0);
        const __m128i lanes = _mm_set_epi32(3, 2, 1, 0);
        // Groups on a fixed grid of the row: the segments of a stroke overlap, and a load of
        // a group just stored by the previous segment is then forwarded, not stalled.
        for (x -= x % 4; x < to; x += 4) {
            const int xq = std::min(x, width - 4);
            const __m128 apx = _mm_add_ps(
                apx0, _mm_cvtepi32_ps(_mm_add_epi32(_mm_set1_epi32(xq - r.x0), lanes)));
            // The scalar strokeCoverage, lane by lane.
            const __m128 t = _mm_mul_ps(_mm_add_ps(_mm_mul_ps(apx, abx), dotY), inv);
            const __m128 u = _mm_min_ps(one, _mm_max_ps(zero, t));
            const __m128 rad = _mm_add_ps(ra, _mm_mul_ps(dr, u));
            const __m128 qx = _mm_sub_ps(apx, _mm_mul_ps(abx, u));
            const __m128 qy = _mm_sub_ps(apy, _mm_mul_ps(aby, u));
            const __m128 d = _mm_sqrt_ps(_mm_add_ps(_mm_mul_ps(qx, qx), _mm_mul_ps(qy, qy)));
            const __m128 s = _mm_add_ps(rad, half);
            const __m128 cov = _mm_min_ps(_mm_min_ps(one, _mm_sub_ps(s, d)),
                                          _mm_min_ps(_mm_add_ps(s, d), _mm_add_ps(rad, rad)));
            const __m128 c = _mm_mul_ps(cov, value);
            const __m128 old = _mm_loadu_ps(row + xq);
            const __m128 raise = _mm_and_ps(_mm_cmpgt_ps(cov, zero), _mm_cmpgt_ps(c, old));
            _mm_storeu_ps(row + xq, _mm_or_ps(_mm_and_ps(raise, c), _mm_andnot_ps(raise, old)));
        }
        return;
    }
#endif
    (void)width;
    for (; x < to; ++x) {
        const float cov = strokeCoverage(r, r.apx0 + static_cast<float>(x - r.x0));
        if (!(cov > 0.0f)) continue;
        const float c = cov * r.value;
        if (c > row[x]) row[x] = c;
    }
}

}  // namespace

void Rasterizer::drawStroke(float* rows, int rowBase, const Instance& in, int row0, int row1,
                            Scratch& scratch) const {
    (void)scratch;
    const Shape& shape = mShapes[in.shape];
    for (std::size_t k = shape.first; k < shape.first + shape.count; ++k) {
        const Segment& s = mSegments[k];
        // Cheap reject first: most segments of a stroke miss a given band.
        if (s.yhi + in.offset.y < row0 - 1.0 || s.ylo + in.offset.y > row1 + 1.0) continue;
        const glm::dvec2 a = s.a + in.offset;
        const glm::dvec2 b = s.b + in.offset;
        // A pixel centre farther than max(ra, rb) + 0.5 from the segment gets no coverage; the
        // 1e-3 px margin dwarfs the float rounding of the coverage.
        const double reach = std::max(s.ra, s.rb) + 0.5 + 1e-3;
        const double ylo = std::min(a.y, b.y);
        const double yhi = std::max(a.y, b.y);
        const double xlo = std::min(a.x, b.x);
        const double xhi = std::max(a.x, b.x);
        const int y0 = std::max(row0, static_cast<int>(std::floor(ylo - reach - 0.5)));
        const int y1 = std::min(row1, static_cast<int>(std::ceil(yhi + reach - 0.5)) + 1);
        if (y0 >= y1) continue;
        const glm::dvec2 ab = b - a;
        const double l2 = glm::dot(ab, ab);
        StrokeRow r;
        r.abx = static_cast<float>(ab.x);
        r.aby = static_cast<float>(ab.y);
        r.inv = l2 > 1e-12 ? static_cast<float>(1.0 / l2) : 0.0f;  // shorter: a point
        r.ra = static_cast<float>(s.ra);
        r.dr = static_cast<float>(s.rb - s.ra);
        r.value = shape.value;
        for (int y = y0; y < y1; ++y) {
            const double py = y + 0.5;
            // Row span: within `reach` of the segment, |dx| <= sqrt(reach² - dy²) with dy at
            // least the distance from the row to the segment's y extent.
            const double dy = std::max({0.0, ylo - py, py - yhi});
            if (dy >= reach) continue;
            const double half = std::sqrt(reach * reach - dy * dy);
            const int x0 = std::max(0, static_cast<int>(std::floor(xlo - half - 0.5)));
            const int x1 =
                std::min(mWidth, static_cast<int>(std::ceil(xhi + half - 0.5)) + 1);
            if (x0 >= x1) continue;
            r.x0 = x0;
            r.apx0 = static_cast<float>((x0 + 0.5) - a.x);
            r.apy = static_cast<float>(py - a.y);
            strokeSpan(r, rows + static_cast<std::size_t>(y - rowBase) * mWidth, mWidth, x0, x1);
        }
    }
}

void Rasterizer::drawPolygon(float* rows, int rowBase, const Instance& in, int row0, int row1,
                             bool labels, Scratch& scratch) const {
    const Shape& shape = mShapes[in.shape];
    const int x0 = std::max(0, static_cast<int>(std::floor(shape.lo.x + in.offset.x)));
    const int x1 = std::min(mWidth, static_cast<int>(std::ceil(shape.hi.x + in.offset.x)) + 1);
    if (x0 >= x1) return;
    const int samples = labels ? 1 : mOptions.samples;
    const double weight = 1.0 / samples;
    std::vector<float>& acc = scratch.acc;
    std::vector<std::pair<double, int>>& xs = scratch.xs;
    // Only the edges reaching these rows (sub-scanlines lie in [row0, row1)).
    std::vector<std::size_t>& edges = scratch.edges;
    edges.clear();
    const double ya = row0 - in.offset.y;
    const double yb = row1 - in.offset.y;
    {
        // Edges are sorted by y0 and at most maxEdgeHeight tall: those reaching [ya, yb] start
        // in [ya - maxEdgeHeight, yb].
        const auto begin = mEdges.begin() + static_cast<std::ptrdiff_t>(shape.first);
        const auto end = begin + static_cast<std::ptrdiff_t>(shape.count);
        const double from = ya - shape.maxEdgeHeight - 1.0;
        auto it = std::lower_bound(begin, end, from,
                                   [](const Edge& e, double v) { return e.y0 < v; });
        for (; it != end && it->y0 <= yb; ++it)
            if (it->y1 > ya) edges.push_back(static_cast<std::size_t>(it - mEdges.begin()));
    }
    if (edges.size() < 2) return;
    // Bucket them by row (a row's list may hold a few extra edges; the exact test follows),
    // keeping each row's edges in shape order.
    const int nrows = row1 - row0;
    std::vector<std::size_t>& rowStart = scratch.rowStart;
    std::vector<std::size_t>& rowEdges = scratch.rowEdges;
    std::vector<int>& edgeRows = scratch.edgeRows;
    rowStart.assign(static_cast<std::size_t>(nrows) + 1, 0);
    edgeRows.resize(edges.size() * 2);
    for (std::size_t i = 0; i < edges.size(); ++i) {
        const Edge& e = mEdges[edges[i]];
        // Rows whose sub-scanlines may fall in [y0, y1); the 1e-6 margin covers the rounding
        // of the sub-scanline heights (the exact test follows).
        const double lo = std::max(e.y0 + in.offset.y - 1e-6, static_cast<double>(row0));
        const double hi = std::min(e.y1 + in.offset.y + 1e-6, static_cast<double>(row1));
        const int ra = std::max(row0, static_cast<int>(std::floor(lo)));
        const int rb = std::min(row1 - 1, static_cast<int>(std::floor(hi)));
        edgeRows[2 * i] = ra;
        edgeRows[2 * i + 1] = rb;
        for (int r = ra; r <= rb; ++r) ++rowStart[static_cast<std::size_t>(r - row0) + 1];
    }
    for (int r = 0; r < nrows; ++r)
        rowStart[static_cast<std::size_t>(r) + 1] += rowStart[static_cast<std::size_t>(r)];
    rowEdges.resize(rowStart.back());
    std::vector<std::size_t>& cursor = scratch.cursor;
    cursor.assign(rowStart.begin(), rowStart.end() - 1);
    for (std::size_t i = 0; i < edges.size(); ++i)
        for (int r = edgeRows[2 * i]; r <= edgeRows[2 * i + 1]; ++r)
            rowEdges[cursor[static_cast<std::size_t>(r - row0)]++] = edges[i];
    acc.assign(static_cast<std::size_t>(x1 - x0), 0.0f);
    int touchLo = x1, touchHi = x0;  // pixels [touchLo, touchHi) of acc written this row
    for (int y = row0; y < row1; ++y) {
        bool any = false;
        float* row = rows + static_cast<std::size_t>(y - rowBase) * mWidth;
        const std::size_t* rowFirst =
            rowEdges.data() + rowStart[static_cast<std::size_t>(y - row0)];
        const std::size_t* rowLast =
            rowEdges.data() + rowStart[static_cast<std::size_t>(y - row0) + 1];
        for (int sub = 0; sub < samples; ++sub) {
            const double sy = y + (sub + 0.5) / samples - in.offset.y;
            xs.clear();
            for (const std::size_t* it = rowFirst; it != rowLast; ++it) {
                const std::size_t k = *it;
                const Edge& e = mEdges[k];
                if (sy < e.y0 || sy >= e.y1) continue;
                const double x = e.x0 + (sy - e.y0) * (e.x1 - e.x0) / (e.y1 - e.y0);
                xs.emplace_back(x + in.offset.x, e.dir);
            }
            if (xs.size() < 2) continue;
            // Few crossings per sub-scanline: insertion sort (the same order as std::sort, the
            // pairs being totally ordered).
            for (std::size_t i = 1; i < xs.size(); ++i) {
                const std::pair<double, int> e = xs[i];
                std::size_t j = i;
                for (; j > 0 && e < xs[j - 1]; --j) xs[j] = xs[j - 1];
                xs[j] = e;
            }
            int winding = 0;
            for (std::size_t k = 0; k + 1 < xs.size(); ++k) {
                winding += shape.rule == FillRule::EvenOdd ? 1 : xs[k].second;
                const bool inside =
                    shape.rule == FillRule::EvenOdd ? (winding & 1) != 0 : winding != 0;
                if (!inside) continue;
                double xa = std::max(xs[k].first, static_cast<double>(x0));
                double xb = std::min(xs[k + 1].first, static_cast<double>(x1));
                if (xb <= xa) continue;
                any = true;
                if (labels) {
                    const int ia = std::max(x0, static_cast<int>(std::ceil(xa - 0.5)));
                    const int ib = std::min(x1, static_cast<int>(std::ceil(xb - 0.5)));
                    for (int x = ia; x < ib; ++x) row[x] = std::max(row[x], shape.value);
                    continue;
                }
                const int ia = static_cast<int>(std::floor(xa));
                const int ib = static_cast<int>(std::floor(xb));
                touchLo = std::min(touchLo, ia);
                touchHi = std::max(touchHi, ib + 1);
                const float w = static_cast<float>(weight);
                float* a = &acc[0] - x0;
                if (ia == ib) {
                    a[ia] += static_cast<float>((xb - xa) * weight);
                    continue;
                }
                a[ia] += static_cast<float>((ia + 1 - xa) * weight);
                for (int x = ia + 1; x < ib; ++x) a[x] += w;
                if (ib < x1) a[ib] += static_cast<float>((xb - ib) * weight);
            }
        }
        if (labels || !any) continue;
        // Only the pixels this row touched; branch-free, so that it vectorises.
        float* a = &acc[0] - x0;
        const float value = shape.value;
        for (int x = std::max(x0, touchLo); x < std::min(x1, touchHi); ++x) {
            const float c = std::min(a[x], 1.0f) * value;
            row[x] = a[x] > 0.0f && c > row[x] ? c : row[x];
            a[x] = 0.0f;
        }
        touchLo = x1;
        touchHi = x0;
    }
}

}  // namespace celwater
