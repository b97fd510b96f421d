#include "core/geometry/spline.h"

#include <glm/geometric.hpp>

#include <algorithm>
#include <cmath>

namespace celwater {
namespace {

constexpr int kSubdivisions = 8;  // arc-length table entries per segment

}  // namespace

CardinalSpline::CardinalSpline(std::vector<glm::dvec2> points, double tension, bool closed)
    : mPoints(std::move(points)), mTension(tension), mClosed(closed) {
    const int n = static_cast<int>(mPoints.size());
    mTangents.resize(mPoints.size());
    for (int i = 0; i < n; ++i) mTangents[static_cast<std::size_t>(i)] = tangentAt(i);
    buildTable();
}

int CardinalSpline::segmentCount() const {
    const int n = static_cast<int>(mPoints.size());
    if (n < 2) return 0;
    return mClosed ? n : n - 1;
}

glm::dvec2 CardinalSpline::tangentAt(int i) const {
    const int n = static_cast<int>(mPoints.size());
    if (n < 2) return glm::dvec2(0.0);
    glm::dvec2 prev;
    glm::dvec2 next;
    if (mClosed) {
        prev = mPoints[static_cast<std::size_t>((i + n - 1) % n)];
        next = mPoints[static_cast<std::size_t>((i + 1) % n)];
    } else {
        const glm::dvec2& p = mPoints[static_cast<std::size_t>(i)];
        prev = i > 0 ? mPoints[static_cast<std::size_t>(i - 1)]
                     : 2.0 * p - mPoints[static_cast<std::size_t>(i + 1)];
        next = i < n - 1 ? mPoints[static_cast<std::size_t>(i + 1)]
                         : 2.0 * p - mPoints[static_cast<std::size_t>(i - 1)];
    }
    return 0.5 * (1.0 - mTension) * (next - prev);
}

void CardinalSpline::segment(double t, std::size_t& a, std::size_t& b, double& u) const {
    const int segs = segmentCount();
    if (mClosed) {
        t = std::fmod(t, static_cast<double>(segs));
        if (t < 0.0) t += segs;
    } else {
        t = std::clamp(t, 0.0, static_cast<double>(segs));
    }
    const int index = std::min(static_cast<int>(std::floor(t)), segs - 1);
    u = t - index;
    a = static_cast<std::size_t>(index);
    b = (a + 1) % mPoints.size();
}

glm::dvec2 CardinalSpline::point(double t) const {
    if (mPoints.empty()) return glm::dvec2(0.0);
    if (mPoints.size() == 1) return mPoints[0];
    std::size_t a, b;
    double u;
    segment(t, a, b, u);
    const double u2 = u * u;
    const double u3 = u2 * u;
    const double h00 = 2.0 * u3 - 3.0 * u2 + 1.0;
    const double h10 = u3 - 2.0 * u2 + u;
    const double h01 = -2.0 * u3 + 3.0 * u2;
    const double h11 = u3 - u2;
    return h00 * mPoints[a] + h10 * mTangents[a] + h01 * mPoints[b] + h11 * mTangents[b];
}

glm::dvec2 CardinalSpline::tangent(double t) const {
    if (mPoints.size() < 2) return glm::dvec2(0.0);
    std::size_t a, b;
    double u;
    segment(t, a, b, u);
    const double u2 = u * u;
    const double d00 = 6.0 * u2 - 6.0 * u;
    const double d10 = 3.0 * u2 - 4.0 * u + 1.0;
    const double d01 = -6.0 * u2 + 6.0 * u;
    const double d11 = 3.0 * u2 - 2.0 * u;
    return d00 * mPoints[a] + d10 * mTangents[a] + d01 * mPoints[b] + d11 * mTangents[b];
}

double CardinalSpline::integrate(int seg, double u0, double u1) const {
    static const double kNodes[3] = {-0.7745966692414834, 0.0, 0.7745966692414834};
    static const double kWeights[3] = {0.5555555555555556, 0.8888888888888888,
                                       0.5555555555555556};
    const double half = 0.5 * (u1 - u0);
    const double mid = 0.5 * (u1 + u0);
    double sum = 0.0;
    for (int k = 0; k < 3; ++k)
        sum += kWeights[k] * glm::length(tangent(seg + mid + half * kNodes[k]));
    return sum * half;
}

void CardinalSpline::buildTable() {
    const int segs = segmentCount();
    mTable.assign(static_cast<std::size_t>(segs * kSubdivisions + 1), 0.0);
    double s = 0.0;
    for (int i = 0; i < segs; ++i)
        for (int k = 0; k < kSubdivisions; ++k) {
            // Stay inside segment i: evaluate at u < 1 so segment() does not step to i + 1.
            s += integrate(i, static_cast<double>(k) / kSubdivisions,
                           static_cast<double>(k + 1) / kSubdivisions);
            mTable[static_cast<std::size_t>(i * kSubdivisions + k + 1)] = s;
        }
}

double CardinalSpline::length() const { return mTable.empty() ? 0.0 : mTable.back(); }

double CardinalSpline::arcLength(double t) const {
    const int segs = segmentCount();
    if (segs == 0) return 0.0;
    if (!mClosed) t = std::clamp(t, 0.0, static_cast<double>(segs));
    double laps = 0.0;
    if (mClosed) {
        laps = std::floor(t / segs);
        t -= laps * segs;
    }
    const double x = t * kSubdivisions;
    int k = std::min(static_cast<int>(std::floor(x)), segs * kSubdivisions - 1);
    const int seg = k / kSubdivisions;
    const double u0 = static_cast<double>(k % kSubdivisions) / kSubdivisions;
    const double u1 = t - seg;
    return laps * length() + mTable[static_cast<std::size_t>(k)] + integrate(seg, u0, u1);
}

double CardinalSpline::parameterAt(double s) const {
    const int segs = segmentCount();
    if (segs == 0) return 0.0;
    const double total = length();
    s = std::clamp(s, 0.0, total);
    auto it = std::upper_bound(mTable.begin(), mTable.end(), s);
    int k = static_cast<int>(it - mTable.begin()) - 1;
    k = std::clamp(k, 0, segs * kSubdivisions - 1);
    const double s0 = mTable[static_cast<std::size_t>(k)];
    const double s1 = mTable[static_cast<std::size_t>(k + 1)];
    const double t0 = static_cast<double>(k) / kSubdivisions;
    const double t1 = static_cast<double>(k + 1) / kSubdivisions;
    double t = s1 > s0 ? t0 + (t1 - t0) * (s - s0) / (s1 - s0) : t0;
    const int seg = k / kSubdivisions;
    const double useg0 = t0 - seg;
    // Newton on s(t) - s within the sub-interval. It converges quadratically: once a step
    // corrects less than 1e-7 of the sub-interval's length, the next error is far below the
    // 1e-9 the samples need, so that step is the last.
    const double settled = 1e-7 * (s1 - s0);
    for (int iter = 0; iter < 4; ++iter) {
        const double speed = glm::length(tangent(std::min(t, seg + 0.999999999999)));
        if (speed <= 1e-300) break;
        const double err = s0 + integrate(seg, useg0, t - seg) - s;
        t = std::clamp(t - err / speed, t0, t1);
        if (std::abs(err) <= settled) break;
    }
    return t;
}

std::vector<SplineSample> CardinalSpline::sampleByArcLength(int count) const {
    std::vector<SplineSample> out;
    if (count < 2 || mPoints.empty()) return out;
    out.reserve(static_cast<std::size_t>(count));
    const double total = length();
    const int segs = segmentCount();
    for (int i = 0; i < count; ++i) {
        SplineSample smp;
        smp.s = total * i / (count - 1);
        smp.t = i == count - 1 ? static_cast<double>(segs) : parameterAt(smp.s);
        smp.point = mClosed && i == count - 1 ? mPoints[0] : point(smp.t);
        glm::dvec2 d = tangent(smp.t);
        double len = glm::length(d);
        if (len <= 1e-300 && segs > 0) {  // a cusp of c = 1: use the chord direction
            d = point(std::min(smp.t + 1e-3, static_cast<double>(segs))) -
                point(std::max(smp.t - 1e-3, 0.0));
            len = glm::length(d);
        }
        if (len > 1e-300) smp.tangent = d / len;
        out.push_back(smp);
    }
    return out;
}

std::vector<SplineSample> CardinalSpline::sampleBySpacing(double spacing, int minCount) const {
    const double total = length();
    int count = std::max(minCount, 2);
    if (spacing > 0.0) count = std::max(count, static_cast<int>(std::ceil(total / spacing)) + 1);
    return sampleByArcLength(count);
}

}  // namespace celwater
