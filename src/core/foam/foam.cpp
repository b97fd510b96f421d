#include "core/foam/foam.h"

#include "core/math/random.h"

#include <glm/common.hpp>
#include <glm/geometric.hpp>

#include <algorithm>
#include <cmath>
#include <limits>

namespace celwater {
namespace foam {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kInf = std::numeric_limits<double>::infinity();
// Hostile sizes (tiny spacings, huge lengths) are capped so that no call can hang or exhaust
// memory; real jobs stay far below these.
constexpr int kMaxUnits = 1000000;
constexpr int kMaxSamples = 1 << 20;
constexpr long long kMaxCells = 1 << 22;

double cross(glm::dvec2 a, glm::dvec2 b) { return a.x * b.y - a.y * b.x; }

glm::dvec2 leftNormal(glm::dvec2 t) { return glm::dvec2(-t.y, t.x); }

glm::dvec2 unitOr(glm::dvec2 v, glm::dvec2 fallback) {
    const double len = glm::length(v);
    return len > 1e-300 ? v / len : fallback;
}

bool finite(glm::dvec2 p) { return std::isfinite(p.x) && std::isfinite(p.y); }

/// Sample count for `length` at most `spacing` apart, at least `minCount`, capped.
int countFor(double length, double spacing, int minCount) {
    double count = minCount;
    if (spacing > 0.0 && length > 0.0) count = std::max(count, std::ceil(length / spacing) + 1.0);
    return static_cast<int>(std::min(count, static_cast<double>(kMaxSamples)));
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// Holes and polygons

Ring holePoints(const Ring& corners, glm::dvec2 site, double u) {
    u = std::isnan(u) ? 0.0 : std::clamp(u, 0.0, 1.0);
    Ring out;
    out.reserve(corners.size());
    for (const glm::dvec2& v : corners) out.push_back(u * v + (1.0 - u) * site);
    return out;
}

Ring holeOutline(const Ring& corners, glm::dvec2 site, double u, double tension, double spacing) {
    if (corners.size() < 3 || !(u > 0.0)) return {};
    const CardinalSpline spline(holePoints(corners, site, u), tension, true);
    const int minCount = 4 * static_cast<int>(corners.size()) + 1;
    std::vector<SplineSample> samples =
        spline.sampleByArcLength(countFor(spline.length(), spacing, minCount));
    Ring out;
    out.reserve(samples.size());
    for (const SplineSample& smp : samples) out.push_back(smp.point);
    if (!out.empty()) out.pop_back();  // the closed spline repeats its start
    return out;
}

double signedArea(const Ring& ring) {
    const std::size_t n = ring.size();
    if (n < 3) return 0.0;
    double sum = 0.0;
    for (std::size_t i = 0; i < n; ++i) sum += cross(ring[i], ring[(i + 1) % n]);
    return 0.5 * sum;
}

bool contains(const Ring& ring, glm::dvec2 p) {
    const std::size_t n = ring.size();
    if (n < 3) return false;
    bool inside = false;
    for (std::size_t i = 0, j = n - 1; i < n; j = i++) {
        const glm::dvec2 a = ring[i];
        const glm::dvec2 b = ring[j];
        if ((a.y > p.y) != (b.y > p.y) && p.x < a.x + (p.y - a.y) * (b.x - a.x) / (b.y - a.y))
            inside = !inside;
    }
    return inside;
}

namespace {

/// One Sutherland–Hodgman step: the part of `in` where orientation · cross(b − a, p − a) >= 0.
Ring clipByHalfPlane(const Ring& in, glm::dvec2 a, glm::dvec2 b, double orientation) {
    Ring out;
    const std::size_t n = in.size();
    if (n == 0) return out;
    out.reserve(n + 4);
    const glm::dvec2 e = b - a;
    auto side = [&](glm::dvec2 p) { return orientation * cross(e, p - a); };
    glm::dvec2 prev = in[n - 1];
    double dPrev = side(prev);
    for (std::size_t i = 0; i < n; ++i) {
        const glm::dvec2 cur = in[i];
        const double dCur = side(cur);
        if ((dPrev >= 0.0) != (dCur >= 0.0))
            out.push_back(prev + (cur - prev) * (dPrev / (dPrev - dCur)));
        if (dCur >= 0.0) out.push_back(cur);
        prev = cur;
        dPrev = dCur;
    }
    return out;
}

}  // namespace

Ring clipByConvex(const Ring& subject, const Ring& convex) {
    if (subject.size() < 3 || convex.size() < 3) return {};
    const double clipArea = signedArea(convex);
    if (!(std::abs(clipArea) > 0.0)) return {};
    const double orientation = clipArea > 0.0 ? 1.0 : -1.0;
    Ring out = subject;
    for (std::size_t i = 0; i < convex.size() && !out.empty(); ++i) {
        const glm::dvec2 a = convex[i];
        const glm::dvec2 b = convex[(i + 1) % convex.size()];
        if (a != b) out = clipByHalfPlane(out, a, b, orientation);
    }
    Ring clean;
    clean.reserve(out.size());
    for (const glm::dvec2& p : out)
        if (clean.empty() || p != clean.back()) clean.push_back(p);
    while (clean.size() > 1 && clean.front() == clean.back()) clean.pop_back();
    // Disjoint inputs can leave a zero-area sliver along the clipper's sides.
    if (clean.size() < 3 || std::abs(signedArea(clean)) <= 1e-12 * std::abs(clipArea)) return {};
    return clean;
}

// ---------------------------------------------------------------------------------------------
// Height profiles

double w1(double u) {
    if (!(u >= 0.0 && u <= 1.0)) return 0.0;
    if (u <= 0.2) return std::sin(2.5 * kPi * u);
    if (u < 0.8) return 1.0;
    return std::cos(2.5 * kPi * (u - 0.8));
}

double w2(double v) {
    if (!(v >= 0.0 && v <= 0.4)) return 0.0;
    return 0.5 * (1.0 + std::cos(2.5 * kPi * v));
}

double wakeHeight(double u, double v) { return w1(u) * w2(v); }

double peakHeight(double u) {
    if (!(u >= 0.0 && u <= 1.0)) return 0.0;
    return u <= 0.7 ? u / 0.7 : (1.0 - u) / 0.3;
}

double ridgeHeight(double hm, double d, double r) {
    if (!(r > 0.0) || !(d >= 0.0) || !(d < r)) return 0.0;
    return hm * std::cos(0.5 * kPi * d / r);
}

// ---------------------------------------------------------------------------------------------
// Sinusoidal units

SinusoidalUnits::SinusoidalUnits(std::uint64_t seed, double length, double meanLength,
                                 double lengthJitter, double minAmplitude, bool closed)
    : mClosed(closed) {
    if (!(length > 0.0) || !std::isfinite(length) || !(meanLength > 0.0) ||
        !std::isfinite(meanLength))
        return;  // zero everywhere
    mLength = length;
    const double jitter = std::isnan(lengthJitter) ? 0.0 : std::clamp(lengthJitter, 0.0, 1.0);
    const double minA = std::isnan(minAmplitude) ? 0.0 : std::clamp(minAmplitude, 0.0, 1.0);
    // A floor on unit lengths keeps jitter = 1 from making (near) zero-length units.
    const double shortest = 0.01 * meanLength;
    double sum = 0.0;
    while (sum < length && static_cast<int>(mStart.size()) < kMaxUnits) {
        CounterRng rng(hashKeys(seed, {static_cast<std::int64_t>(mStart.size())}));
        const double l = meanLength * (1.0 + jitter * (2.0 * rng.uniform() - 1.0));
        mStart.push_back(sum);
        mUnitLength.push_back(std::max(l, shortest));
        mAmplitude.push_back(minA + (1.0 - minA) * rng.uniform());
        sum += mUnitLength.back();
    }
    // Closed: end on the unit count whose total is nearest the length, then scale to tile it.
    if (closed && mStart.size() > 1 && sum - length > length - mStart.back()) {
        sum = mStart.back();
        mStart.pop_back();
        mUnitLength.pop_back();
        mAmplitude.pop_back();
    }
    if (closed || sum < length) {  // open: only when the unit cap stopped short
        const double scale = length / sum;
        for (std::size_t k = 0; k < mStart.size(); ++k) {
            mStart[k] *= scale;
            mUnitLength[k] *= scale;
        }
    }
}

double SinusoidalUnits::operator()(double s) const {
    if (mStart.empty() || !std::isfinite(s)) return 0.0;
    if (mClosed) {
        s = std::fmod(s, mLength);
        if (s < 0.0) s += mLength;
        if (s >= mLength) s = 0.0;
    } else if (s < 0.0 || s > mLength) {
        return 0.0;
    }
    const auto it = std::upper_bound(mStart.begin(), mStart.end(), s);
    const std::size_t k =
        static_cast<std::size_t>(std::max<std::ptrdiff_t>(it - mStart.begin() - 1, 0));
    const double x = (s - mStart[k]) / mUnitLength[k];
    if (x <= 0.0 || x >= 1.0) return 0.0;
    return mAmplitude[k] * std::sin(kPi * x);
}

// ---------------------------------------------------------------------------------------------
// Curve distance

namespace {

/// Makes the samples a usable polyline: closed curves end on their start, arc lengths ascend,
/// tangents are unit. Any non-finite point empties the curve.
std::vector<SplineSample> tidySamples(std::vector<SplineSample> samples, bool closed) {
    for (const SplineSample& smp : samples)
        if (!finite(smp.point) || !std::isfinite(smp.s)) return {};
    if (samples.size() < 2) return samples;
    // Arc lengths must grow wherever the points move; otherwise use the chords' lengths.
    bool usable = true;
    for (std::size_t i = 1; i < samples.size() && usable; ++i)
        usable = samples[i].s > samples[i - 1].s ||
                 (samples[i].s == samples[i - 1].s && samples[i].point == samples[i - 1].point);
    if (!usable) samples[0].s = 0.0;
    for (std::size_t i = 0; i < samples.size(); ++i) {
        const std::size_t a = i > 0 ? i - 1 : 0;
        const std::size_t b = std::min(i + 1, samples.size() - 1);
        const glm::dvec2 chord = unitOr(samples[b].point - samples[a].point, {1.0, 0.0});
        samples[i].tangent = unitOr(samples[i].tangent, chord);
        if (!usable && i > 0)
            samples[i].s = samples[i - 1].s + glm::length(samples[i].point - samples[i - 1].point);
    }
    if (closed && samples.back().point != samples.front().point) {
        SplineSample end = samples.front();
        end.s = samples.back().s + glm::length(samples.front().point - samples.back().point);
        end.t = samples.back().t + 1.0;
        samples.push_back(end);
    }
    return samples;
}

/// The closest point of segment a–b to p: parameter t in [0, 1] and squared distance.
void closestOnSegment(glm::dvec2 a, glm::dvec2 b, glm::dvec2 p, double& t, double& d2) {
    const glm::dvec2 e = b - a;
    const double ee = glm::dot(e, e);
    t = ee > 0.0 ? std::clamp(glm::dot(p - a, e) / ee, 0.0, 1.0) : 0.0;
    const glm::dvec2 q = a + t * e - p;
    d2 = glm::dot(q, q);
}

/// The grid cell of coordinate v along one axis, clamped to [0, n).
int cellIndex(double v, double lo, double cell, int n) {
    const double x = std::floor((v - lo) / cell);
    return x <= 0.0 ? 0 : x >= n - 1 ? n - 1 : static_cast<int>(x);
}

/// How many (cell, segment) entries the grid would hold.
long long gridEntries(const std::vector<SplineSample>& smp, glm::dvec2 lo, double cell, int nx,
                      int ny) {
    long long total = 0;
    for (std::size_t i = 0; i + 1 < smp.size(); ++i) {
        const glm::dvec2 a = glm::min(smp[i].point, smp[i + 1].point);
        const glm::dvec2 b = glm::max(smp[i].point, smp[i + 1].point);
        total += static_cast<long long>(cellIndex(b.x, lo.x, cell, nx) -
                                        cellIndex(a.x, lo.x, cell, nx) + 1) *
                 (cellIndex(b.y, lo.y, cell, ny) - cellIndex(a.y, lo.y, cell, ny) + 1);
    }
    return total;
}

/// CSR lists of the segments whose bounding boxes overlap each cell, ascending, built in two
/// passes (count, then fill).
void fillGrid(const std::vector<SplineSample>& smp, glm::dvec2 lo, double cell, int nx, int ny,
              std::vector<std::uint32_t>& start, std::vector<std::uint32_t>& segments) {
    const std::size_t cells = static_cast<std::size_t>(nx) * static_cast<std::size_t>(ny);
    start.assign(cells + 1, 0);
    for (int pass = 0; pass < 2; ++pass) {
        std::vector<std::uint32_t> fill(start.begin(), start.end() - 1);
        for (std::size_t i = 0; i + 1 < smp.size(); ++i) {
            const glm::dvec2 a = glm::min(smp[i].point, smp[i + 1].point);
            const glm::dvec2 b = glm::max(smp[i].point, smp[i + 1].point);
            const int x0 = cellIndex(a.x, lo.x, cell, nx), x1 = cellIndex(b.x, lo.x, cell, nx);
            const int y0 = cellIndex(a.y, lo.y, cell, ny), y1 = cellIndex(b.y, lo.y, cell, ny);
            for (int y = y0; y <= y1; ++y)
                for (int x = x0; x <= x1; ++x) {
                    const std::size_t c = static_cast<std::size_t>(y) * nx + x;
                    if (pass == 0)
                        ++start[c + 1];
                    else
                        segments[fill[c]++] = static_cast<std::uint32_t>(i);
                }
        }
        if (pass == 0) {
            for (std::size_t c = 0; c < cells; ++c) start[c + 1] += start[c];
            segments.assign(start.back(), 0);
        }
    }
}

}  // namespace

CurveDistance::CurveDistance(std::vector<SplineSample> samples, bool closed)
    : mSamples(tidySamples(std::move(samples), closed)), mClosed(closed) {
    if (empty()) return;
    mLo = mHi = mSamples[0].point;
    double chords = 0.0;
    for (std::size_t i = 1; i < mSamples.size(); ++i) {
        mLo = glm::min(mLo, mSamples[i].point);
        mHi = glm::max(mHi, mSamples[i].point);
        chords += glm::length(mSamples[i].point - mSamples[i - 1].point);
    }
    const long long segs = static_cast<long long>(mSamples.size()) - 1;
    // A few segments per cell; coarser when that would make too many cells.
    mCell = chords > 0.0 ? 3.0 * chords / static_cast<double>(segs) : 1.0;
    const long long maxCells = std::min(kMaxCells, std::max(64LL, 4 * segs));
    const glm::dvec2 size = mHi - mLo;
    for (;;) {
        mNx = static_cast<int>(std::max(1.0, std::ceil(size.x / mCell)));
        mNy = static_cast<int>(std::max(1.0, std::ceil(size.y / mCell)));
        const long long cells = static_cast<long long>(mNx) * mNy;
        // Long segments crossing many cells (a hostile zig-zag) also make the grid coarser.
        if (cells <= maxCells && gridEntries(mSamples, mLo, mCell, mNx, mNy) <= 16 * segs + cells)
            break;
        mCell *= 1.5;
    }
    fillGrid(mSamples, mLo, mCell, mNx, mNy, mCellStart, mCellSegments);
}

CurveDistance::CurveDistance(const CardinalSpline& spline, double spacing)
    : CurveDistance(spline.sampleByArcLength(
                        countFor(spline.length(), spacing, 8 * spline.segmentCount() + 1)),
                    spline.closed()) {}

double CurveDistance::length() const {
    return empty() ? 0.0 : mSamples.back().s - mSamples.front().s;
}

namespace {

/// The unit direction of the first non-degenerate segment from segment i on, stepping by
/// `step` (wrapping when closed); zero when there is none.
glm::dvec2 directionFrom(const std::vector<SplineSample>& smp, bool closed, long long i,
                         int step) {
    const long long segs = static_cast<long long>(smp.size()) - 1;
    for (long long k = 0; k < segs; ++k, i += step) {
        if (closed) i = ((i % segs) + segs) % segs;
        if (i < 0 || i >= segs) break;
        const std::size_t a = static_cast<std::size_t>(i);
        const glm::dvec2 d = smp[a + 1].point - smp[a].point;
        if (d != glm::dvec2(0.0)) return glm::normalize(d);
    }
    return glm::dvec2(0.0);
}

/// Which side of the polyline p lies on (> 0 left), its closest point being at t on segment
/// `seg`. At a vertex the two segments' bisector decides, which is right on both sides of
/// convex and reflex corners alike (a 2D angle-weighted pseudo-normal).
double sideOf(const std::vector<SplineSample>& smp, bool closed, std::size_t seg, double t,
              glm::dvec2 p) {
    const glm::dvec2 a = smp[seg].point;
    const glm::dvec2 b = smp[seg + 1].point;
    if (t > 0.0 && t < 1.0) return cross(b - a, p - (a + t * (b - a)));
    const long long v = static_cast<long long>(seg) + (t >= 1.0 ? 1 : 0);
    const glm::dvec2 in = directionFrom(smp, closed, v - 1, -1);
    const glm::dvec2 out = directionFrom(smp, closed, v, 1);
    glm::dvec2 dir = in + out;
    if (glm::dot(dir, dir) < 1e-24) dir = out != glm::dvec2(0.0) ? out : in;  // a U-turn
    return cross(dir, p - smp[static_cast<std::size_t>(v)].point);
}

/// Visits the grid cells in square rings around p's cell, outwards, until no unvisited cell can
/// hold a segment nearer than sqrt(best2) (updated by `visit`) or within `limit`.
template <class Visit>
void searchRings(glm::dvec2 p, glm::dvec2 lo, double cell, int nx, int ny, double limit,
                 const double& best2, Visit&& visit) {
    // Far points keep exact ring bounds up to 1e9 cells away; beyond, the bounds only get
    // conservative (every cell is visited), never wrong.
    auto index = [&](double v, double l) {
        return static_cast<long long>(std::clamp(std::floor((v - l) / cell), -1e9, 1e9));
    };
    const long long ix = index(p.x, lo.x), iy = index(p.y, lo.y);
    // Rings closer than r0 miss the grid entirely.
    const long long r0 = std::max({0LL, -ix, ix - (nx - 1), -iy, iy - (ny - 1)});
    const long long rEnd = r0 + std::max(nx, ny);
    for (long long r = r0; r <= rEnd; ++r) {
        const long long x0 = ix - r, x1 = ix + r, y0 = iy - r, y1 = iy + r;
        const long long cx0 = std::max(x0, 0LL), cx1 = std::min(x1, nx - 1LL);
        const long long cy0 = std::max(y0 + 1, 0LL), cy1 = std::min(y1 - 1, ny - 1LL);
        for (long long x = cx0; x <= cx1; ++x) {
            if (y0 >= 0 && y0 < ny) visit(x, y0);
            if (y1 != y0 && y1 >= 0 && y1 < ny) visit(x, y1);
        }
        for (long long y = cy0; y <= cy1; ++y) {
            if (x0 >= 0 && x0 < nx) visit(x0, y);
            if (x1 != x0 && x1 >= 0 && x1 < nx) visit(x1, y);
        }
        // Distance from p to the outside of the block of rings 0..r.
        const double bound = std::min({p.x - (lo.x + x0 * cell), lo.x + (x1 + 1) * cell - p.x,
                                       p.y - (lo.y + y0 * cell), lo.y + (y1 + 1) * cell - p.y});
        if (bound >= 0.0 && (best2 <= bound * bound || bound >= limit)) return;
    }
}

/// The Nearest record for the closest point at t on segment `seg`.
Nearest makeNearest(const std::vector<SplineSample>& smp, bool closed, std::size_t seg, double t,
                    glm::dvec2 p) {
    const SplineSample& a = smp[seg];
    const SplineSample& b = smp[seg + 1];
    Nearest out;
    out.s = a.s + t * (b.s - a.s);
    out.point = a.point + t * (b.point - a.point);
    out.distance = glm::length(p - out.point);
    out.tangent = unitOr(a.tangent + t * (b.tangent - a.tangent),
                         unitOr(b.point - a.point, a.tangent));
    out.signedDistance = sideOf(smp, closed, seg, t, p) >= 0.0 ? out.distance : -out.distance;
    return out;
}

}  // namespace

Nearest CurveDistance::nearest(glm::dvec2 p, double maxDistance) const {
    Nearest out;
    out.distance = out.signedDistance = kInf;
    if (empty() || !finite(p)) return out;
    const bool limited = maxDistance > 0.0;
    const glm::dvec2 gap = glm::max(glm::max(mLo - p, p - mHi), glm::dvec2(0.0));
    if (limited && glm::dot(gap, gap) > maxDistance * maxDistance) return out;

    constexpr std::size_t kNone = std::numeric_limits<std::size_t>::max();
    std::size_t bestSeg = kNone;
    double best2 = limited ? maxDistance * maxDistance : kInf;
    double bestT = 0.0;
    auto visit = [&](long long x, long long y) {
        const std::size_t c = static_cast<std::size_t>(y * mNx + x);
        for (std::uint32_t k = mCellStart[c]; k < mCellStart[c + 1]; ++k) {
            const std::size_t i = mCellSegments[k];
            double t, d2;
            closestOnSegment(mSamples[i].point, mSamples[i + 1].point, p, t, d2);
            // Ties go to the lower segment, so the answer does not depend on the visiting order.
            if (d2 < best2 || (d2 == best2 && i < bestSeg)) {
                best2 = d2;
                bestSeg = i;
                bestT = t;
            }
        }
    };
    searchRings(p, mLo, mCell, mNx, mNy, limited ? maxDistance : kInf, best2, visit);
    if (bestSeg == kNone) return out;
    return makeNearest(mSamples, mClosed, bestSeg, bestT, p);
}

SplineSample CurveDistance::at(double s) const {
    if (mSamples.empty()) return SplineSample();
    if (mSamples.size() == 1) return mSamples[0];
    const double s0 = mSamples.front().s;
    const double total = length();
    if (!std::isfinite(s)) s = s0;
    if (mClosed && total > 0.0) {
        s = std::fmod(s - s0, total);
        if (s < 0.0) s += total;
        s += s0;
    } else {
        s = std::clamp(s, s0, s0 + total);
    }
    const auto it = std::upper_bound(mSamples.begin(), mSamples.end(), s,
                                     [](double v, const SplineSample& x) { return v < x.s; });
    const std::ptrdiff_t last = static_cast<std::ptrdiff_t>(mSamples.size()) - 2;
    const std::size_t i =
        static_cast<std::size_t>(std::clamp<std::ptrdiff_t>(it - mSamples.begin() - 1, 0, last));
    const SplineSample& a = mSamples[i];
    const SplineSample& b = mSamples[i + 1];
    const double ds = b.s - a.s;
    const double t = ds > 0.0 ? std::clamp((s - a.s) / ds, 0.0, 1.0) : 0.0;
    SplineSample out;
    out.point = a.point + t * (b.point - a.point);
    out.tangent = unitOr(a.tangent + t * (b.tangent - a.tangent),
                         unitOr(b.point - a.point, a.tangent));
    out.s = s;
    out.t = a.t + t * (b.t - a.t);
    return out;
}

// ---------------------------------------------------------------------------------------------
// Form outlines

std::vector<Ring> formOutline(const CurveDistance& curve, const SinusoidalUnits& units,
                              double width, int side, double spacing, double phase) {
    if (curve.empty()) return {};
    const std::vector<SplineSample>& smp = curve.samples();
    const double s0 = smp.front().s;
    const double total = curve.length();
    // The curve's own samples keep its shape; the even spacing resolves the units.
    std::vector<double> ss;
    const int count = countFor(total, spacing, 2);
    ss.reserve(smp.size() + static_cast<std::size_t>(count));
    for (const SplineSample& x : smp) ss.push_back(x.s);
    for (int j = 0; j < count; ++j) ss.push_back(s0 + total * j / (count - 1));
    std::sort(ss.begin(), ss.end());
    const double tolerance = 1e-9 * std::max(total, 1.0);
    std::size_t kept = 0;
    for (double v : ss)
        if (kept == 0 || v - ss[kept - 1] > tolerance) ss[kept++] = v;
    ss.resize(kept);
    // CurveDistance ends a closed curve on its start; an open curve that returns to its start
    // encloses the same area, so it is treated alike.
    const bool closed = smp.size() > 2 && smp.back().point == smp.front().point;
    if (closed && ss.size() > 1) ss.pop_back();  // the end repeats the start

    const double offset = (side < 0 ? -1.0 : 1.0) * width;
    Ring base, outer;
    base.reserve(ss.size());
    outer.reserve(ss.size());
    for (double s : ss) {
        const SplineSample at = curve.at(s);
        base.push_back(at.point);
        outer.push_back(at.point + offset * units(s - s0 + phase) * leftNormal(at.tangent));
    }
    if (closed) return {outer, base};
    base.insert(base.end(), outer.rbegin(), outer.rend());
    return {base};
}

}  // namespace foam
}  // namespace celwater
