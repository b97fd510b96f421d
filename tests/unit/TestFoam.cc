// Foam shapes and height profiles (src/core/foam): eqs. 3–7 of the paper, clipping, sinusoidal
// units, curve distance against brute force, form outlines.
#include "core/foam/foam.h"

#include "core/math/random.h"

#include <gtest/gtest.h>

#include <glm/geometric.hpp>

#include <chrono>
#include <cmath>
#include <limits>

using namespace celwater;
using namespace celwater::foam;

namespace {

constexpr double kPi = 3.14159265358979323846;

/// An irregular convex pentagon (counter-clockwise) around the site (0.2, 0.1).
Ring pentagon() { return {{2.0, 0.0}, {1.0, 1.8}, {-1.2, 1.4}, {-1.6, -0.6}, {0.4, -1.7}}; }

Ring square(double x0, double y0, double x1, double y1) {
    return {{x0, y0}, {x1, y0}, {x1, y1}, {x0, y1}};
}

Ring reversed(Ring r) { return Ring(r.rbegin(), r.rend()); }

/// The L of three unit squares by three: the square [0,3]² minus [1,3]×[1,3]. Area 5.
Ring lShape() { return {{0, 0}, {3, 0}, {3, 1}, {1, 1}, {1, 3}, {0, 3}}; }

/// Brute-force closest point over every segment of the polyline: distance and arc length.
struct Brute {
    double distance = std::numeric_limits<double>::infinity();
    double s = 0.0;
    bool ambiguous = false;  ///< another part of the curve is (almost) as near
};

Brute bruteNearest(const std::vector<SplineSample>& smp, glm::dvec2 p, double apart) {
    Brute best;
    std::vector<std::pair<double, double>> all;  // (distance, s) per segment
    for (std::size_t i = 0; i + 1 < smp.size(); ++i) {
        const glm::dvec2 a = smp[i].point;
        const glm::dvec2 e = smp[i + 1].point - a;
        const double ee = glm::dot(e, e);
        const double t = ee > 0.0 ? std::clamp(glm::dot(p - a, e) / ee, 0.0, 1.0) : 0.0;
        const double d = glm::length(a + t * e - p);
        all.emplace_back(d, smp[i].s + t * (smp[i + 1].s - smp[i].s));
        if (d < best.distance) {
            best.distance = d;
            best.s = all.back().second;
        }
    }
    for (const auto& [d, s] : all)
        if (d < best.distance + 1e-9 && std::abs(s - best.s) > apart) best.ambiguous = true;
    return best;
}

/// A wavy open curve, x increasing (a graph y = f(x)), so "left" is "above".
CardinalSpline wavyOpen() {
    std::vector<glm::dvec2> p;
    for (int i = 0; i <= 12; ++i)
        p.emplace_back(i * 1.0, 1.5 * std::sin(0.9 * i) + 0.3 * std::cos(2.1 * i));
    return CardinalSpline(p, 0.3, false);
}

/// A closed, counter-clockwise, non-convex blob (a five-armed star with round tips).
CardinalSpline starClosed() {
    std::vector<glm::dvec2> p;
    for (int i = 0; i < 10; ++i) {
        const double r = i % 2 == 0 ? 5.0 : 2.0;
        const double a = 2.0 * kPi * i / 10;
        p.emplace_back(r * std::cos(a), r * std::sin(a));
    }
    return CardinalSpline(p, 0.0, true);
}

/// The polyline's y at x (samples ascending in x).
double polylineY(const std::vector<SplineSample>& smp, double x) {
    for (std::size_t i = 0; i + 1 < smp.size(); ++i) {
        const glm::dvec2 a = smp[i].point;
        const glm::dvec2 b = smp[i + 1].point;
        if (x >= a.x && x <= b.x) return a.y + (b.y - a.y) * (x - a.x) / (b.x - a.x);
    }
    return std::numeric_limits<double>::quiet_NaN();
}

Ring samplePoints(const std::vector<SplineSample>& smp) {
    Ring r;
    for (const SplineSample& x : smp) r.push_back(x.point);
    return r;
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// Height profiles, eqs. 4–7

TEST(FoamHeights, W1MatchesEq5) {
    for (int i = 0; i <= 1000; ++i) {
        const double u = i / 1000.0;
        const double expected = u <= 0.2   ? std::sin(2.5 * kPi * u)
                                : u < 0.8  ? 1.0
                                           : std::cos(2.5 * kPi * (u - 0.8));
        EXPECT_NEAR(w1(u), expected, 1e-15) << u;
    }
    EXPECT_NEAR(w1(0.0), 0.0, 1e-15);
    EXPECT_NEAR(w1(0.1), std::sqrt(0.5), 1e-15);
    EXPECT_NEAR(w1(0.5), 1.0, 1e-15);
    EXPECT_NEAR(w1(0.9), std::sqrt(0.5), 1e-15);
    EXPECT_NEAR(w1(1.0), 0.0, 1e-15);
    EXPECT_EQ(w1(-0.01), 0.0);
    EXPECT_EQ(w1(1.01), 0.0);
    EXPECT_EQ(w1(std::nan("")), 0.0);
}

TEST(FoamHeights, W1IsContinuousAtItsBreakpoints) {
    for (double b : {0.2, 0.8}) {
        EXPECT_NEAR(w1(b), 1.0, 1e-15);
        EXPECT_NEAR(w1(b - 1e-9), w1(b + 1e-9), 1e-12) << b;
        EXPECT_NEAR(w1(std::nextafter(b, 0.0)), w1(std::nextafter(b, 1.0)), 1e-12) << b;
    }
}

TEST(FoamHeights, W2MatchesEq6AndIsContinuousAt04) {
    for (int i = 0; i <= 1000; ++i) {
        const double v = i / 1000.0;
        const double expected = v <= 0.4 ? 0.5 * (1.0 + std::cos(2.5 * kPi * v)) : 0.0;
        EXPECT_NEAR(w2(v), expected, 1e-15) << v;
    }
    EXPECT_NEAR(w2(0.0), 1.0, 1e-15);
    EXPECT_NEAR(w2(0.2), 0.5, 1e-15);
    EXPECT_NEAR(w2(0.4), 0.0, 1e-15);
    EXPECT_NEAR(w2(0.4 - 1e-9), w2(0.4 + 1e-9), 1e-12);
    EXPECT_NEAR(w2(std::nextafter(0.4, 0.0)), w2(std::nextafter(0.4, 1.0)), 1e-12);
    EXPECT_EQ(w2(0.7), 0.0);
    EXPECT_EQ(w2(-0.01), 0.0);
}

TEST(FoamHeights, WakeHeightIsTheProductEq4) {
    for (int i = -2; i <= 22; ++i)
        for (int j = -2; j <= 22; ++j) {
            const double u = i / 20.0, v = j / 20.0;
            EXPECT_DOUBLE_EQ(wakeHeight(u, v), w1(u) * w2(v)) << u << " " << v;
            EXPECT_GE(wakeHeight(u, v), 0.0);
            EXPECT_LE(wakeHeight(u, v), 1.0);
        }
    EXPECT_NEAR(wakeHeight(0.5, 0.0), 1.0, 1e-15);
    EXPECT_NEAR(wakeHeight(0.1, 0.2), std::sqrt(0.5) * 0.5, 1e-15);
    EXPECT_EQ(wakeHeight(0.5, 0.5), 0.0);
}

TEST(FoamHeights, PeakHeightMatchesEq7) {
    EXPECT_NEAR(peakHeight(0.0), 0.0, 1e-15);
    EXPECT_NEAR(peakHeight(0.35), 0.5, 1e-15);
    EXPECT_NEAR(peakHeight(0.7), 1.0, 1e-15);
    EXPECT_NEAR(peakHeight(0.85), 0.5, 1e-14);
    EXPECT_NEAR(peakHeight(1.0), 0.0, 1e-15);
    EXPECT_NEAR(peakHeight(0.7 - 1e-9), peakHeight(0.7 + 1e-9), 1e-8);
    EXPECT_EQ(peakHeight(-0.1), 0.0);
    EXPECT_EQ(peakHeight(1.1), 0.0);
    for (int i = 0; i <= 100; ++i) {
        const double u = i / 100.0;
        EXPECT_NEAR(peakHeight(u), u <= 0.7 ? u / 0.7 : (1.0 - u) / 0.3, 1e-15);
    }
}

TEST(FoamHeights, RidgeHeightFallsFromHmToZeroAtR) {
    const double hm = 0.8, r = 2.5;
    EXPECT_NEAR(ridgeHeight(hm, 0.0, r), hm, 1e-15);
    EXPECT_NEAR(ridgeHeight(hm, 0.5 * r, r), hm * std::sqrt(0.5), 1e-15);
    EXPECT_EQ(ridgeHeight(hm, r, r), 0.0);
    EXPECT_EQ(ridgeHeight(hm, 1.5 * r, r), 0.0);
    EXPECT_EQ(ridgeHeight(hm, 1.0, 0.0), 0.0);
    EXPECT_EQ(ridgeHeight(hm, 1.0, -1.0), 0.0);
    EXPECT_NEAR(ridgeHeight(hm, std::nextafter(r, 0.0), r), 0.0, 1e-12);
    double prev = ridgeHeight(hm, 0.0, r);
    for (int i = 1; i < 100; ++i) {
        const double h = ridgeHeight(hm, r * i / 100.0, r);
        EXPECT_LT(h, prev);
        EXPECT_GT(h, 0.0);
        prev = h;
    }
}

// ---------------------------------------------------------------------------------------------
// Holes, eq. 3

TEST(FoamHoles, HolePointsAreEq3) {
    const Ring corners = pentagon();
    const glm::dvec2 site(0.2, 0.1);
    for (double u : {0.0, 0.25, 0.5, 0.9, 1.0}) {
        const Ring p = holePoints(corners, site, u);
        ASSERT_EQ(p.size(), corners.size());
        for (std::size_t k = 0; k < p.size(); ++k) {
            EXPECT_EQ(p[k].x, u * corners[k].x + (1.0 - u) * site.x);
            EXPECT_EQ(p[k].y, u * corners[k].y + (1.0 - u) * site.y);
        }
    }
    EXPECT_EQ(holePoints(corners, site, 0.0)[2], site);
    EXPECT_EQ(holePoints(corners, site, 1.0)[2], corners[2]);
    EXPECT_EQ(holePoints(corners, site, 7.0)[3], corners[3]);  // clamped
    EXPECT_EQ(holePoints(corners, site, -2.0)[3], site);
    EXPECT_TRUE(holePoints({}, site, 0.5).empty());
}

TEST(FoamHoles, OutlineIsSampledClosedAndInsideTheCell) {
    const Ring cell = pentagon();
    const glm::dvec2 site(0.2, 0.1);
    EXPECT_TRUE(holeOutline(cell, site, 0.0, 0.0, 0.05).empty());
    EXPECT_TRUE(holeOutline(cell, site, -0.5, 0.0, 0.05).empty());
    EXPECT_TRUE(holeOutline({{0, 0}, {1, 0}}, site, 0.5, 0.0, 0.05).empty());
    // A coarse spacing still gives 4 points per corner.
    EXPECT_GE(holeOutline(cell, site, 0.5, 0.0, 100.0).size(), 4 * cell.size());
    const Ring hole = holeOutline(cell, site, 0.6, 0.0, 0.05);
    ASSERT_GE(hole.size(), 4 * cell.size());
    EXPECT_GT(glm::length(hole.back() - hole.front()), 1e-6);  // start not repeated
    for (std::size_t i = 0; i < hole.size(); ++i) {
        EXPECT_LE(glm::length(hole[(i + 1) % hole.size()] - hole[i]), 0.05 + 1e-9);
        EXPECT_TRUE(contains(cell, hole[i])) << i;
    }
    // The spline passes through every P_k.
    for (const glm::dvec2& pk : holePoints(cell, site, 0.6)) {
        double nearest = 1e9;
        for (std::size_t i = 0; i < hole.size(); ++i) {
            const glm::dvec2 a = hole[i], e = hole[(i + 1) % hole.size()] - a;
            const double t = std::clamp(glm::dot(pk - a, e) / glm::dot(e, e), 0.0, 1.0);
            nearest = std::min(nearest, glm::length(a + t * e - pk));
        }
        EXPECT_LT(nearest, 1e-3);
    }
}

TEST(FoamHoles, AreaGrowsWithUFromZeroToTheCell) {
    const Ring cell = pentagon();
    const glm::dvec2 site(0.2, 0.1);
    const double cellArea = signedArea(cell);
    ASSERT_GT(cellArea, 0.0);
    const double full = signedArea(holeOutline(cell, site, 1.0, 0.0, 0.01));
    // A Catmull-Rom spline through the corners bulges past the straight sides, towards the
    // circumscribed circle (1.32 times a regular pentagon's area).
    EXPECT_GT(full, cellArea);
    EXPECT_LT(full, 1.35 * cellArea);
    EXPECT_LT(std::abs(signedArea(holeOutline(cell, site, 1e-3, 0.0, 0.01))), 1e-5 * cellArea);
    double prev = 0.0;
    for (int i = 1; i <= 20; ++i) {
        const double u = i / 20.0;
        const double area = signedArea(holeOutline(cell, site, u, 0.0, 0.01));
        EXPECT_GT(area, prev) << u;
        // Eq. 3 is a scaling about the site, and so is the spline through the scaled points.
        EXPECT_NEAR(area, u * u * full, 2e-3 * full) << u;
        prev = area;
    }
    // Tension 1 follows the polygon: the full hole is the cell, less corners cut by sampling.
    const double tight = signedArea(holeOutline(cell, site, 1.0, 1.0, 0.01));
    EXPECT_LE(tight, cellArea + 1e-12);
    EXPECT_GT(tight, 0.999 * cellArea);
}

// ---------------------------------------------------------------------------------------------
// Polygons

TEST(FoamPolygons, SignedAreaFollowsOrientation) {
    EXPECT_DOUBLE_EQ(signedArea(square(0, 0, 2, 3)), 6.0);
    EXPECT_DOUBLE_EQ(signedArea(reversed(square(0, 0, 2, 3))), -6.0);
    EXPECT_DOUBLE_EQ(signedArea(lShape()), 5.0);
    EXPECT_DOUBLE_EQ(signedArea({{0, 0}, {4, 0}, {0, 3}}), 6.0);
    EXPECT_EQ(signedArea({{0, 0}, {1, 1}}), 0.0);
    EXPECT_EQ(signedArea({}), 0.0);
}

TEST(FoamPolygons, ContainsIsEvenOdd) {
    const Ring l = lShape();
    EXPECT_TRUE(contains(l, {0.5, 0.5}));
    EXPECT_TRUE(contains(l, {2.5, 0.5}));
    EXPECT_TRUE(contains(l, {0.5, 2.5}));
    EXPECT_FALSE(contains(l, {2.0, 2.0}));  // the notch
    EXPECT_FALSE(contains(l, {-0.5, 0.5}));
    EXPECT_FALSE(contains(l, {0.5, 3.5}));
    EXPECT_TRUE(contains(reversed(l), {0.5, 0.5}));
    EXPECT_FALSE(contains({{0, 0}, {1, 1}}, {0.5, 0.5}));
    // Even-odd: a square traced twice around is empty.
    Ring twice = square(0, 0, 1, 1);
    const Ring once = twice;
    twice.insert(twice.end(), once.begin(), once.end());
    EXPECT_FALSE(contains(twice, {0.5, 0.5}));
}

TEST(FoamPolygons, ClipSquareByTriangle) {
    const Ring sq = square(1, 1, 3, 3);
    const Ring tri = {{0, 0}, {4, 0}, {0, 4}};  // cuts the corner x + y > 4 off the square
    for (const Ring& clipper : {tri, reversed(tri)}) {
        const Ring out = clipByConvex(sq, clipper);
        EXPECT_NEAR(signedArea(out), 2.0, 1e-12);
        for (const glm::dvec2& p : out) EXPECT_LE(p.x + p.y, 4.0 + 1e-12);
    }
    // The result keeps the subject's orientation.
    EXPECT_NEAR(signedArea(clipByConvex(reversed(sq), tri)), -2.0, 1e-12);
    // A triangle inside the square comes back whole; a square inside the triangle too.
    const Ring small = {{1.5, 1.5}, {2.5, 1.5}, {1.5, 2.5}};
    EXPECT_NEAR(signedArea(clipByConvex(sq, small)), 0.5, 1e-12);
    EXPECT_NEAR(signedArea(clipByConvex(square(0.5, 0.5, 1.5, 1.5), tri)), 1.0, 1e-12);
    EXPECT_NEAR(signedArea(clipByConvex(sq, {{1, 1}, {3, 1}, {1, 3}})), 2.0, 1e-12);
    // A clipper with a collinear corner (1, 1) on its base; the square is inside it.
    EXPECT_NEAR(signedArea(clipByConvex(sq, {{1, 1}, {5, 1}, {1, 5}, {-3, 1}})), 4.0, 1e-12);
    EXPECT_NEAR(signedArea(clipByConvex(sq, {{0, 0}, {4, 0}, {0, 2}})), 0.25, 1e-12);
}

TEST(FoamPolygons, ClipDegenerateAndDisjoint) {
    const Ring sq = square(0, 0, 1, 1);
    EXPECT_TRUE(clipByConvex(sq, square(2, 2, 3, 3)).empty());
    EXPECT_TRUE(clipByConvex(sq, {{2, -1}, {3, 0}, {2, 2}}).empty());
    EXPECT_TRUE(clipByConvex({{0, 0}, {1, 0}, {0, 1}}, {{1, 1}, {2, 1}, {1, 2}}).empty());
    // Sharing a side only: Sutherland–Hodgman leaves a zero-area sliver, reported as empty.
    EXPECT_TRUE(clipByConvex(square(1, 0, 2, 1), sq).empty());
    EXPECT_TRUE(clipByConvex(sq, square(1, 1, 2, 2)).empty());
    EXPECT_TRUE(clipByConvex({{1, 0}, {2, 0}, {2, 1}, {1, 1}, {1, 0.5}}, sq).empty());
    EXPECT_TRUE(clipByConvex({{0, 0}, {1, 0}}, sq).empty());
    EXPECT_TRUE(clipByConvex(sq, {{0, 0}, {1, 1}}).empty());
    EXPECT_TRUE(clipByConvex(sq, {{0, 0}, {1, 1}, {2, 2}}).empty());  // collinear
    EXPECT_TRUE(clipByConvex({}, sq).empty());
}

TEST(FoamPolygons, ClipNonConvexLByConvexCell) {
    const Ring l = lShape();
    EXPECT_NEAR(signedArea(clipByConvex(l, square(0.5, 0.5, 2.5, 2.5))), 1.75, 1e-12);
    // x + y >= 2.5 within [0,3]²: keeps both arms' tips, not the corner: two parts, 1 each.
    const Ring cell = {{2.5, 0}, {3, 0}, {3, 3}, {0, 3}, {0, 2.5}};
    for (const Ring& clipper : {cell, reversed(cell)}) {
        const Ring out = clipByConvex(l, clipper);
        EXPECT_NEAR(signedArea(out), 2.0, 1e-12);
        CounterRng rng(hashKeys(7, {1}));
        for (int i = 0; i < 4000; ++i) {
            const glm::dvec2 p(rng.uniform(-0.5, 3.5), rng.uniform(-0.5, 3.5));
            EXPECT_EQ(contains(out, p), contains(l, p) && contains(cell, p)) << p.x << " " << p.y;
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Sinusoidal units

namespace {

/// Values of `units` every `step` over [0, length].
std::vector<double> scan(const SinusoidalUnits& units, double step) {
    std::vector<double> v;
    const int n = static_cast<int>(std::round(units.length() / step));
    for (int i = 0; i <= n; ++i) v.push_back(units(units.length() * i / n));
    return v;
}

}  // namespace

TEST(FoamUnits, ZeroAtJoinsWithBoundedAmplitudesAndLengths) {
    const double mean = 2.0, jitter = 0.4, minA = 0.3, step = 1e-3;
    for (bool closed : {false, true}) {
        const SinusoidalUnits units(42, 50.0, mean, jitter, minA, closed);
        ASSERT_GT(units.unitCount(), 10);
        EXPECT_EQ(units.length(), 50.0);
        const std::vector<double> v = scan(units, step);
        std::vector<double> zeros{0.0}, peaks;
        for (std::size_t i = 1; i + 1 < v.size(); ++i) {
            EXPECT_GE(v[i], 0.0);
            EXPECT_LE(v[i], 1.0);
            if (v[i] <= v[i - 1] && v[i] < v[i + 1]) {  // a join: the value there is ~0
                EXPECT_LT(v[i], 2.0 * kPi * step / (mean * (1 - jitter)));
                zeros.push_back(static_cast<double>(i) * step);
            }
            if (v[i] > v[i - 1] && v[i] >= v[i + 1]) peaks.push_back(v[i]);
        }
        for (double a : peaks) {
            EXPECT_GE(a, minA - 1e-6);
            EXPECT_LT(a, 1.0);
        }
        EXPECT_NEAR(v.front(), 0.0, 1e-12);
        if (closed) {
            zeros.push_back(units.length());
            EXPECT_EQ(static_cast<int>(zeros.size()) - 1, units.unitCount());
            EXPECT_EQ(static_cast<int>(peaks.size()), units.unitCount());
        } else {  // the last unit may be cut before its peak or its end
            EXPECT_GE(static_cast<int>(peaks.size()), units.unitCount() - 1);
            EXPECT_LE(static_cast<int>(peaks.size()), units.unitCount());
        }
        // Unit lengths within meanLength (1 ± jitter); closed ones scaled by at most one unit.
        const double slack = closed ? 1.0 + 1.0 / units.unitCount() : 1.0;
        for (std::size_t k = 1; k < zeros.size(); ++k) {
            EXPECT_GE(zeros[k] - zeros[k - 1], mean * (1 - jitter) / slack - 2 * step);
            EXPECT_LE(zeros[k] - zeros[k - 1], mean * (1 + jitter) * slack + 2 * step);
        }
    }
}

TEST(FoamUnits, ClosedWrapsContinuouslyOpenIsZeroOutside) {
    for (std::uint64_t seed = 0; seed < 40; ++seed) {  // the last unit ends exactly at the join
        const SinusoidalUnits units(seed, 20.0 + seed, 1.7, 0.5, 0.2, true);
        EXPECT_NEAR(units(units.length() - 1e-9), 0.0, 1e-8) << seed;
        EXPECT_NEAR(units(-1e-9), 0.0, 1e-8) << seed;
    }
    const SinusoidalUnits closed(5, 31.4, 1.7, 0.5, 0.2, true);
    const double length = closed.length();
    EXPECT_NEAR(closed(length - 1e-9), 0.0, 1e-8);
    EXPECT_NEAR(closed(1e-9), 0.0, 1e-8);
    EXPECT_NEAR(closed(length), closed(0.0), 1e-12);
    for (double s : {0.3, 2.9, 11.0, 30.0}) {
        EXPECT_NEAR(closed(s + length), closed(s), 1e-9) << s;
        EXPECT_NEAR(closed(s - 3.0 * length), closed(s), 1e-9) << s;
        EXPECT_NEAR(closed(-s), closed(length - s), 1e-9) << s;
    }
    for (double s = -0.01; s <= 0.01; s += 1e-4)  // across the join
        EXPECT_LT(closed(s), 0.02);

    const SinusoidalUnits open(5, 31.4, 1.7, 0.5, 0.2, false);
    EXPECT_EQ(open(-0.1), 0.0);
    EXPECT_EQ(open(31.5), 0.0);
    EXPECT_EQ(open(1e9), 0.0);
    EXPECT_GT(open(0.5), 0.0);
}

TEST(FoamUnits, DeterministicForASeed) {
    const SinusoidalUnits a(1234, 40.0, 1.5, 0.3, 0.5, false);
    const SinusoidalUnits b(1234, 40.0, 1.5, 0.3, 0.5, false);
    const SinusoidalUnits c(1235, 40.0, 1.5, 0.3, 0.5, false);
    EXPECT_EQ(a.unitCount(), b.unitCount());
    bool differs = false;
    for (int i = 0; i <= 4000; ++i) {
        const double s = i * 0.01;
        EXPECT_EQ(a(s), b(s));
        differs = differs || a(s) != c(s);
    }
    EXPECT_TRUE(differs);
    // No jitter: every unit has the mean length.
    const SinusoidalUnits even(9, 10.0, 2.0, 0.0, 1.0 - 1e-12, false);
    EXPECT_EQ(even.unitCount(), 5);
    EXPECT_NEAR(even(1.0), 1.0, 1e-9);
    EXPECT_NEAR(even(4.0), 0.0, 1e-9);
    EXPECT_NEAR(even(5.0), 1.0, 1e-9);
    // Closed: the unit count whose lengths sum nearest the length, then scaled to tile it.
    EXPECT_EQ(SinusoidalUnits(1, 10.0, 3.0, 0.0, 0.5, true).unitCount(), 3);  // 9 beats 12
    EXPECT_EQ(SinusoidalUnits(1, 11.0, 3.0, 0.0, 0.5, true).unitCount(), 4);  // 12 beats 9
    EXPECT_EQ(SinusoidalUnits(1, 1.0, 3.0, 0.0, 0.5, true).unitCount(), 1);
    EXPECT_EQ(SinusoidalUnits(1, 1.0, 3.0, 0.0, 0.5, false).unitCount(), 1);  // cut
    const SinusoidalUnits third(1, 10.0, 3.0, 0.0, 1.0, true);
    EXPECT_NEAR(third(10.0 / 6), 1.0, 1e-12);
    EXPECT_NEAR(third(10.0 / 3), 0.0, 1e-12);
}

TEST(FoamUnits, DegenerateInputIsZeroAndQuick) {
    for (const SinusoidalUnits& u :
         {SinusoidalUnits(), SinusoidalUnits(1, 10.0, 0.0, 0.2, 0.5, false),
          SinusoidalUnits(1, 10.0, -1.0, 0.2, 0.5, true),
          SinusoidalUnits(1, 0.0, 1.0, 0.2, 0.5, true),
          SinusoidalUnits(1, -5.0, 1.0, 0.2, 0.5, false),
          SinusoidalUnits(1, std::nan(""), 1.0, 0.2, 0.5, false),
          SinusoidalUnits(1, 10.0, std::numeric_limits<double>::infinity(), 0.2, 0.5, false)}) {
        EXPECT_EQ(u.unitCount(), 0);
        EXPECT_EQ(u(0.5), 0.0);
        EXPECT_EQ(u(-3.0), 0.0);
    }
    const auto t0 = std::chrono::steady_clock::now();
    const SinusoidalUnits huge(1, 1e12, 1e-3, 1.0, 0.0, true);
    EXPECT_LT(std::chrono::steady_clock::now() - t0, std::chrono::seconds(10));
    EXPECT_LE(huge.unitCount(), 1000000);
    EXPECT_GE(huge(0.37e12), 0.0);
    const SinusoidalUnits full(3, 10.0, 1.0, 1.0, 0.5, false);  // jitter 1: no zero lengths
    for (int i = 0; i <= 1000; ++i) EXPECT_TRUE(std::isfinite(full(i * 0.01)));
    EXPECT_EQ(full(std::nan("")), 0.0);
}

// ---------------------------------------------------------------------------------------------
// Curve distance

TEST(FoamCurve, OpenMatchesBruteForce) {
    const CardinalSpline spline = wavyOpen();
    const CurveDistance curve(spline, 0.05);
    ASSERT_FALSE(curve.empty());
    EXPECT_NEAR(curve.length(), spline.length(), 1e-9);
    const std::vector<SplineSample>& smp = curve.samples();
    CounterRng rng(hashKeys(11, {2}));
    int signsChecked = 0;
    for (int i = 0; i < 3000; ++i) {
        const glm::dvec2 p(rng.uniform(-3.0, 15.0), rng.uniform(-5.0, 5.0));
        const Nearest n = curve.nearest(p);
        const Brute b = bruteNearest(smp, p, 0.2);
        ASSERT_NEAR(n.distance, b.distance, 1e-12) << p.x << " " << p.y;
        EXPECT_NEAR(std::abs(n.signedDistance), n.distance, 0.0);
        EXPECT_NEAR(glm::length(n.point - p), n.distance, 1e-12);
        EXPECT_NEAR(glm::length(n.tangent), 1.0, 1e-12);
        if (!b.ambiguous) {
            EXPECT_NEAR(n.s, b.s, 1e-9) << p.x << " " << p.y;
        }
        EXPECT_NEAR(glm::length(curve.at(n.s).point - n.point), 0.0, 1e-9);
        const double y = polylineY(smp, p.x);
        if (std::isnan(y) || n.distance < 1e-9) continue;
        EXPECT_EQ(n.signedDistance > 0.0, p.y > y) << p.x << " " << p.y;
        ++signsChecked;
    }
    EXPECT_GT(signsChecked, 2000);
}

TEST(FoamCurve, ClosedMatchesBruteForceInsideIsPositive) {
    const CardinalSpline spline = starClosed();
    const CurveDistance curve(spline, 0.1);
    const std::vector<SplineSample>& smp = curve.samples();
    const Ring ring = samplePoints(smp);
    ASSERT_GT(signedArea(ring), 0.0);
    EXPECT_NEAR(curve.length(), spline.length(), 1e-9);
    CounterRng rng(hashKeys(11, {3}));
    int inside = 0;
    for (int i = 0; i < 3000; ++i) {
        const glm::dvec2 p(rng.uniform(-8.0, 8.0), rng.uniform(-8.0, 8.0));
        const Nearest n = curve.nearest(p);
        const Brute b = bruteNearest(smp, p, 0.3);
        ASSERT_NEAR(n.distance, b.distance, 1e-12) << p.x << " " << p.y;
        // s is ambiguous only at the closing point (0 or the length).
        const double ds = std::abs(n.s - b.s);
        if (!b.ambiguous) {
            EXPECT_NEAR(std::min(ds, curve.length() - ds), 0.0, 1e-9);
        }
        if (n.distance < 1e-9) continue;
        EXPECT_EQ(n.signedDistance > 0.0, contains(ring, p)) << p.x << " " << p.y;
        inside += contains(ring, p) ? 1 : 0;
    }
    EXPECT_GT(inside, 300);
}

TEST(FoamCurve, FarPointsAndPointsOnTheCurve) {
    const CurveDistance curve(starClosed(), 0.1);
    const std::vector<SplineSample>& smp = curve.samples();
    for (const glm::dvec2& p : {glm::dvec2(1e6, -3e5), glm::dvec2(-40.0, 2.0),
                                glm::dvec2(0.0, 0.0), glm::dvec2(1e12, 1e12)}) {
        const Nearest n = curve.nearest(p);
        EXPECT_NEAR(n.distance, bruteNearest(smp, p, 0.3).distance, 1e-9 * (1.0 + n.distance));
    }
    EXPECT_GT(curve.nearest({0.0, 0.0}).signedDistance, 0.0);
    EXPECT_LT(curve.nearest({-40.0, 2.0}).signedDistance, 0.0);
    for (std::size_t i = 0; i < smp.size(); i += 7) {
        const Nearest n = curve.nearest(smp[i].point);
        EXPECT_NEAR(n.distance, 0.0, 1e-12);
        EXPECT_EQ(n.signedDistance, 0.0);
    }
    EXPECT_EQ(curve.nearest({std::nan(""), 0.0}).distance, std::numeric_limits<double>::infinity());
}

TEST(FoamCurve, MaxDistanceRejectsFarPointsOnly) {
    const CurveDistance curve(wavyOpen(), 0.05);
    CounterRng rng(hashKeys(11, {4}));
    const double maxDistance = 0.7;
    int rejected = 0;
    for (int i = 0; i < 2000; ++i) {
        const glm::dvec2 p(rng.uniform(-3.0, 15.0), rng.uniform(-5.0, 5.0));
        const Nearest all = curve.nearest(p);
        const Nearest near = curve.nearest(p, maxDistance);
        if (all.distance > maxDistance) {
            EXPECT_EQ(near.distance, std::numeric_limits<double>::infinity());
            ++rejected;
        } else {
            EXPECT_EQ(near.distance, all.distance);
            EXPECT_EQ(near.s, all.s);
            EXPECT_EQ(near.signedDistance, all.signedDistance);
        }
    }
    EXPECT_GT(rejected, 500);
    EXPECT_EQ(curve.nearest({100.0, 100.0}, 1.0).distance,
              std::numeric_limits<double>::infinity());
}

TEST(FoamCurve, AtInterpolatesAndWraps) {
    const CurveDistance open(wavyOpen(), 0.1);
    const std::vector<SplineSample>& smp = open.samples();
    for (std::size_t i = 0; i + 1 < smp.size(); i += 5) {
        EXPECT_NEAR(glm::length(open.at(smp[i].s).point - smp[i].point), 0.0, 1e-12);
        const SplineSample mid = open.at(0.5 * (smp[i].s + smp[i + 1].s));
        EXPECT_NEAR(glm::length(mid.point - 0.5 * (smp[i].point + smp[i + 1].point)), 0.0, 1e-9);
        EXPECT_NEAR(glm::length(mid.tangent), 1.0, 1e-12);
    }
    EXPECT_EQ(open.at(-5.0).point, smp.front().point);
    EXPECT_EQ(open.at(open.length() + 5.0).point, smp.back().point);

    const CurveDistance closed(starClosed(), 0.1);
    const double length = closed.length();
    for (double s : {0.0, 1.3, 17.2}) {
        EXPECT_NEAR(glm::length(closed.at(s + length).point - closed.at(s).point), 0.0, 1e-9);
        EXPECT_NEAR(glm::length(closed.at(s - 2 * length).point - closed.at(s).point), 0.0, 1e-9);
    }
    EXPECT_NEAR(glm::length(closed.at(length - 1e-9).point - closed.at(0.0).point), 0.0, 1e-6);
}

TEST(FoamCurve, HandMadeSamplesWithoutArcLengths) {
    // A closed counter-clockwise unit square, start not repeated, no s, no tangents.
    std::vector<SplineSample> smp(4);
    const Ring sq = square(0, 0, 1, 1);
    for (std::size_t i = 0; i < 4; ++i) {
        smp[i].point = sq[i];
        smp[i].tangent = glm::dvec2(0.0);
    }
    const CurveDistance curve(smp, true);
    EXPECT_NEAR(curve.length(), 4.0, 1e-12);
    EXPECT_EQ(curve.samples().size(), 5u);
    const Nearest in = curve.nearest({0.5, 0.2});
    EXPECT_NEAR(in.signedDistance, 0.2, 1e-12);
    EXPECT_NEAR(in.s, 0.5, 1e-12);
    const Nearest corner = curve.nearest({1.5, 1.5});  // outside a convex corner
    EXPECT_NEAR(corner.signedDistance, -std::sqrt(0.5), 1e-12);
    EXPECT_NEAR(corner.s, 2.0, 1e-12);
    EXPECT_NEAR(curve.nearest({-0.3, -0.3}).signedDistance, -std::sqrt(0.18), 1e-12);
    EXPECT_NEAR(curve.nearest({0.1, 0.1}).signedDistance, 0.1, 1e-12);
    EXPECT_NEAR(curve.at(3.5).point.y, 0.5, 1e-12);  // on the closing side
    EXPECT_NEAR(curve.at(3.5).point.x, 0.0, 1e-12);

    // Reflex corner of the L: inside points near it are positive.
    std::vector<SplineSample> lsmp;
    for (const glm::dvec2& p : lShape()) lsmp.push_back(SplineSample{p, {0.0, 0.0}, 0.0, 0.0});
    const CurveDistance l(lsmp, true);
    EXPECT_NEAR(l.nearest({0.9, 0.9}).signedDistance, std::sqrt(0.02), 1e-12);  // the corner
    EXPECT_NEAR(l.nearest({0.9, 0.9}).s, 6.0, 1e-12);
    EXPECT_NEAR(l.nearest({1.2, 1.3}).signedDistance, -0.2, 1e-12);  // in the notch

    // Sharp corners (turns past 90°), where one segment alone would give the wrong side.
    std::vector<SplineSample> spike;
    for (const glm::dvec2& p : Ring{{0, 0}, {10, 0}, {0, 1}, {5, 0.3}})
        spike.push_back(SplineSample{p, {0.0, 0.0}, 0.0, 0.0});
    const CurveDistance sharp(spike, true);
    const Ring spikeRing = samplePoints(sharp.samples());
    CounterRng rng(hashKeys(11, {5}));
    for (int i = 0; i < 4000; ++i) {
        const glm::dvec2 p(rng.uniform(-1.0, 11.0), rng.uniform(-1.0, 2.0));
        EXPECT_EQ(sharp.nearest(p).signedDistance > 0.0, contains(spikeRing, p))
            << p.x << " " << p.y;
    }

    EXPECT_TRUE(CurveDistance().empty());
    EXPECT_TRUE(CurveDistance({SplineSample{}}, false).empty());
    EXPECT_EQ(CurveDistance().nearest({0, 0}).distance, std::numeric_limits<double>::infinity());
    EXPECT_EQ(CurveDistance().length(), 0.0);
}

// ---------------------------------------------------------------------------------------------
// Form outlines

TEST(FoamOutline, StraightOpenAreaIsTheIntegralOfWidthTimesUnits) {
    const CurveDistance line(CardinalSpline({{0, 0}, {5, 0}, {10, 0}}), 0.5);
    ASSERT_NEAR(line.length(), 10.0, 1e-9);
    const SinusoidalUnits units(77, line.length(), 1.3, 0.3, 0.4, false);
    const double width = 0.5;
    double integral = 0.0;  // midpoint rule, fine
    const int n = 200000;
    for (int i = 0; i < n; ++i) integral += width * units((i + 0.5) * 10.0 / n) * 10.0 / n;
    for (int side : {1, -1}) {
        const std::vector<Ring> rings = formOutline(line, units, width, side, 0.005);
        ASSERT_EQ(rings.size(), 1u);
        const double area = signedArea(rings[0]);
        EXPECT_NEAR(side * area, integral, 3e-4 * integral) << side;
        for (const glm::dvec2& p : rings[0]) EXPECT_GE(side * p.y, -1e-12);
    }
    EXPECT_TRUE(formOutline(CurveDistance(), units, width, 1, 0.01).empty());
}

TEST(FoamOutline, ClosedGivesOffsetRingThenTheCurve) {
    std::vector<glm::dvec2> p;
    const double radius = 4.0;
    for (int i = 0; i < 24; ++i)
        p.emplace_back(radius * std::cos(2 * kPi * i / 24), radius * std::sin(2 * kPi * i / 24));
    const CurveDistance circle(CardinalSpline(p, 0.0, true), 0.05);
    const SinusoidalUnits units(3, circle.length(), 2.0, 0.3, 0.5, true);
    const double width = 0.6;
    const std::vector<Ring> rings = formOutline(circle, units, width, -1, 0.02);  // outwards
    ASSERT_EQ(rings.size(), 2u);
    EXPECT_NE(rings[0].back(), rings[0].front());
    for (const glm::dvec2& q : rings[1]) EXPECT_NEAR(glm::length(q), radius, 1e-2);
    for (const glm::dvec2& q : rings[0]) {
        EXPECT_GE(glm::length(q), radius - 1e-2);
        EXPECT_LE(glm::length(q), radius + width + 1e-2);
    }
    // Polar: the band between r and r + h(s) holds ∫ (h + h² / 2r) ds.
    double expected = 0.0;
    const int n = 100000;
    const double ds = circle.length() / n;
    for (int i = 0; i < n; ++i) {
        const double h = width * units((i + 0.5) * ds);
        expected += (h + h * h / (2 * radius)) * ds;
    }
    EXPECT_NEAR(signedArea(rings[0]) - signedArea(rings[1]), expected, 5e-3 * expected);
}
