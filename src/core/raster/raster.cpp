#include "core/raster/raster.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <glm/geometric.hpp>

#include <algorithm>
#include <cmath>
#include <cstdint>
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
    mEdgeRows.clear();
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
    // Row index: start[r] is the first edge reaching below edgeTop + r (y1 > edgeTop + r), so
    // that a band starts its scan there without a search. Edges before it all end above.
    shape.edgeTop = std::floor(first->y0);
    shape.rowFirst = mEdgeRows.size();
    std::uint32_t i = 0;
    const auto reach = [&](std::uint32_t k) {  // rows r >= 0 with edgeTop + r < y1
        return static_cast<std::size_t>(std::ceil(first[k].y1 - shape.edgeTop));
    };
    std::size_t m = reach(0);  // the largest reach of edges [0, i]
    for (std::size_t r = 0;; ++r) {
        while (i < shape.count && m <= r)
            if (++i < shape.count) m = std::max(m, reach(i));
        if (i == shape.count) break;
        mEdgeRows.push_back(i);
    }
    shape.rowCount = mEdgeRows.size() - shape.rowFirst;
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
    draw(out, false);
}

void Rasterizer::renderMax(CoverageImage& target) const {
    if (target.width != mWidth || target.height != mHeight)
        throw std::invalid_argument("Rasterizer::renderMax: target size differs");
    draw(target, false);
}

void Rasterizer::renderLabels(CoverageImage& out, float background) const {
    out = CoverageImage(mWidth, mHeight, background);
    draw(out, true);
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
    const std::vector<std::size_t>& bin = bins[static_cast<std::size_t>(band)];
#if defined(__SSE2__)
    // Where each polygon's edges start, looked up for all of them first: independent loads whose
    // cache misses overlap, rather than one after the other while drawing.
    for (std::size_t i : bin) {
        const Instance& in = mInstances[i];
        const Shape& shape = mShapes[in.shape];
        if (!shape.polygon) continue;
        if (const Edge* e = firstEdge(shape, in, std::max(row0, in.y0)))
            _mm_prefetch(reinterpret_cast<const char*>(e), _MM_HINT_T0);
    }
#endif
    for (std::size_t i : bin) {
        const Instance& in = mInstances[i];
        const int y0 = std::max(row0, in.y0);
        const int y1 = std::min(row1, in.y1);
        if (y0 >= y1) continue;
        if (mShapes[in.shape].polygon && labels)
            drawPolygon<true>(rows, row0, in, y0, y1, scratch);
        else if (mShapes[in.shape].polygon)
            drawPolygon<false>(rows, row0, in, y0, y1, scratch);
        else if (!labels)
            drawStroke(rows, row0, in, y0, y1);
    }
}

void Rasterizer::draw(CoverageImage& target, bool labels) const {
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

void Rasterizer::drawStroke(float* rows, int rowBase, const Instance& in, int row0,
                            int row1) const {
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

namespace {

/// static_cast<int>(std::floor(v)) and std::ceil for v well inside the int range, without the
/// general rounding sequence (no SSE4.1 round on plain x86-64).
inline int floorInt(double v) {
    const int t = static_cast<int>(v);  // towards zero
    return t - (static_cast<double>(t) > v);
}
inline int ceilInt(double v) {
    const int t = static_cast<int>(v);
    return t + (static_cast<double>(t) < v);
}

/// row[x] = max(row[x], value) for x in [from, to).
inline void fillMax(float* row, int from, int to, float value) {
    int x = from;
#if defined(__SSE2__)
    if (to - from >= 4) {
        // Groups of four, the last one flush with the end: max is idempotent, so a pixel may be
        // done twice. maxps(v, r) = v > r ? v : r, the same as std::max(r, v).
        const __m128 v = _mm_set1_ps(value);
        for (; x < to - 4; x += 4)
            _mm_storeu_ps(row + x, _mm_max_ps(v, _mm_loadu_ps(row + x)));
        _mm_storeu_ps(row + to - 4, _mm_max_ps(v, _mm_loadu_ps(row + to - 4)));
        return;
    }
#endif
    for (; x < to; ++x) row[x] = std::max(row[x], value);
}

/// Padding of the polygon accumulator on either side: the SIMD paths touch whole groups of four
/// pixels.
constexpr int kAccPad = 4;

/// Adds the span [xa, xb) (xa < xb, within the accumulator) of one sub-scanline to `a`: pixel x
/// gets its overlap max(0, min(xb, x + 1) - max(xa, x)) times `weight`, rounded to float. That is
/// the partial first and last pixel and exactly `weight` in between; pixels past the span get
/// +0, which leaves the (non-negative) sums as they are, so whole groups of four may be added.
inline void addSpan(float* a, double xa, double xb, double weight) {
    const int ia = floorInt(xa);
    const int ib = floorInt(xb);
#if defined(__SSE2__)
    const __m128d va = _mm_set1_pd(xa), vb = _mm_set1_pd(xb), vw = _mm_set1_pd(weight);
    const __m128d zero = _mm_setzero_pd(), one = _mm_set1_pd(1.0), two = _mm_set1_pd(2.0);
    // The scalar formula below, lane by lane, on pixels (x, x + 1) and (x + 2, x + 3).
    auto overlap = [&](__m128d x) {
        const __m128d d = _mm_sub_pd(_mm_min_pd(vb, _mm_add_pd(x, one)), _mm_max_pd(va, x));
        return _mm_cvtpd_ps(_mm_mul_pd(_mm_max_pd(zero, d), vw));
    };
    __m128d x = _mm_add_pd(_mm_set1_pd(ia), _mm_set_pd(1.0, 0.0));
    for (int i = ia; i <= ib; i += 4) {
        const __m128d y = _mm_add_pd(x, two);
        const __m128 c = _mm_movelh_ps(overlap(x), overlap(y));
        _mm_storeu_ps(a + i, _mm_add_ps(_mm_loadu_ps(a + i), c));
        x = _mm_add_pd(y, two);
    }
#else
    for (int x = ia; x <= ib; ++x) {
        const double d = std::min(xb, x + 1.0) - std::max(xa, static_cast<double>(x));
        a[x] += static_cast<float>(std::max(0.0, d) * weight);
    }
#endif
}

}  // namespace

const Rasterizer::Edge* Rasterizer::firstEdge(const Shape& shape, const Instance& in,
                                              int row0) const {
    // One row of slack for the rounding of ya.
    const double ya = row0 - in.offset.y;
    const long r = static_cast<long>(std::floor(ya - shape.edgeTop)) - 1;
    if (r >= static_cast<long>(shape.rowCount)) return nullptr;
    return mEdges.data() + shape.first +
           (r < 0 ? 0 : mEdgeRows[shape.rowFirst + static_cast<std::size_t>(r)]);
}

template <bool labels>
void Rasterizer::drawPolygon(float* rows, int rowBase, const Instance& in, int row0, int row1,
                             Scratch& scratch) const {
    const Shape& shape = mShapes[in.shape];
    const int x0 = std::max(0, static_cast<int>(std::floor(shape.lo.x + in.offset.x)));
    const int x1 = std::min(mWidth, static_cast<int>(std::ceil(shape.hi.x + in.offset.x)) + 1);
    if (x0 >= x1) return;
    // Labels: one scanline through the pixel centres, no accumulator.
    const int samples = labels ? 1 : mOptions.samples;
    const double weight = 1.0 / samples;
    const bool evenOdd = shape.rule == FillRule::EvenOdd;
    const Edge* next = firstEdge(shape, in, row0);
    if (!next) return;
    const Edge* const end = mEdges.data() + shape.first + shape.count;
    // Active edges, kept in the order of their last crossings: the scanlines go down, so an edge
    // enters once and leaves for good (crossed iff y0 <= sy < y1), and the next scanline's
    // crossings are nearly sorted already.
    if (scratch.active.size() < shape.count) scratch.active.resize(shape.count);
    Crossing* const act = scratch.active.data();
    std::size_t count = 0;
    // Coverage of the current row, a[x] for x in [x0 - kAccPad, x1 + kAccPad); all zero between
    // rows (and calls): a row's flush clears what it wrote.
    const std::size_t accSize = static_cast<std::size_t>(x1 - x0 + 2 * kAccPad);
    if (!labels && scratch.acc.size() < accSize) scratch.acc.resize(accSize, 0.0f);
    float* const a = labels ? nullptr : scratch.acc.data() + kAccPad - x0;
    for (int y = row0; y < row1; ++y) {
        if (count == 0 && next == end) break;  // below the polygon
#if defined(__SSE2__)
        // The edges still to come are read in order, a few per row: ask for them early.
        if (end - next > 8) _mm_prefetch(reinterpret_cast<const char*>(next + 8), _MM_HINT_T0);
#endif
        float* const row = rows + static_cast<std::size_t>(y - rowBase) * mWidth;
        int touchLo = x1, touchHi = x0;  // pixels [touchLo, touchHi) of acc written this row
        for (int sub = 0; sub < samples; ++sub) {
            const double sy = y + (sub + 0.5) / samples - in.offset.y;
            std::size_t n = 0;
            for (std::size_t i = 0; i < count; ++i)
                if (sy < act[i].edge->y1) act[n++] = act[i];
            count = n;
            for (; next != end && next->y0 <= sy; ++next)
                if (sy < next->y1) act[count++] = {0.0, next};
            if (count < 2) continue;
            for (std::size_t i = 0; i < count; ++i) {
                const Edge& e = *act[i].edge;
                const double x = e.x0 + (sy - e.y0) * (e.x1 - e.x0) / (e.y1 - e.y0);
                act[i].x = x + in.offset.x;
            }
            // Insertion sort: (nearly) sorted already. Crossings at the same x bound only empty
            // spans and leave the same winding after them, so their order does not matter.
            for (std::size_t i = 1; i < count; ++i) {
                const Crossing c = act[i];
                std::size_t j = i;
                for (; j > 0 && c.x < act[j - 1].x; --j) act[j] = act[j - 1];
                act[j] = c;
            }
            int winding = 0;
            for (std::size_t k = 0; k + 1 < count; ++k) {
                winding += evenOdd ? 1 : act[k].edge->dir;
                if (evenOdd ? (winding & 1) == 0 : winding == 0) continue;
                const double xa = std::max(act[k].x, static_cast<double>(x0));
                const double xb = std::min(act[k + 1].x, static_cast<double>(x1));
                if (xb <= xa) continue;
                if (labels) {
                    // Centres in [xa, xb).
                    fillMax(row, std::max(x0, ceilInt(xa - 0.5)), std::min(x1, ceilInt(xb - 0.5)),
                            shape.value);
                    continue;
                }
                touchLo = std::min(touchLo, floorInt(xa));
                touchHi = std::max(touchHi, floorInt(xb) + 1);
                addSpan(a, xa, xb, weight);
            }
        }
        if (labels || touchLo >= touchHi) continue;
        flushRow(row, a, std::max(x0, touchLo), std::min(x1, touchHi), shape.value);
    }
}

void Rasterizer::flushRow(float* row, float* a, int from, int to, float value) const {
    int x = from;
#if defined(__SSE2__)
    if (mWidth >= 4) {
        // Groups of four inside the image; a pixel flushed twice has a zero sum the second time
        // and keeps its value.
        const __m128 zero = _mm_setzero_ps(), one = _mm_set1_ps(1.0f), v = _mm_set1_ps(value);
        for (; x < to; x += 4) {
            const int xq = std::min(x, mWidth - 4);
            const __m128 s = _mm_loadu_ps(a + xq);
            const __m128 c = _mm_mul_ps(_mm_min_ps(s, one), v);
            const __m128 old = _mm_loadu_ps(row + xq);
            const __m128 raise = _mm_and_ps(_mm_cmpgt_ps(s, zero), _mm_cmpgt_ps(c, old));
            _mm_storeu_ps(row + xq, _mm_or_ps(_mm_and_ps(raise, c), _mm_andnot_ps(raise, old)));
            _mm_storeu_ps(a + xq, zero);
        }
        return;
    }
#endif
    for (; x < to; ++x) {
        const float c = std::min(a[x], 1.0f) * value;
        row[x] = a[x] > 0.0f && c > row[x] ? c : row[x];
        a[x] = 0.0f;
    }
}

}  // namespace celwater
