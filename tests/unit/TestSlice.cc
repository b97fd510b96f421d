// Plane sections of meshes: the waterline (ShipB) of a hull.
#include "core/geometry/slice.h"

#include <gtest/gtest.h>

#include <cmath>

using namespace celwater;

namespace {

/// A closed prism: a regular n-gon of radius r in (x, z), from y = -1 to y = 2.
PolyMesh prism(int n, double r) {
    PolyMesh m;
    for (double y : {-1.0, 2.0})
        for (int k = 0; k < n; ++k) {
            const double a = 2.0 * 3.14159265358979323846 * k / n;
            m.points.emplace_back(r * std::cos(a), y, r * std::sin(a));
        }
    for (int k = 0; k < n; ++k) {
        const int k1 = (k + 1) % n;
        m.faceCounts.push_back(4);
        m.faceIndices.insert(m.faceIndices.end(), {k, k1, n + k1, n + k});
    }
    m.faceCounts.push_back(n);  // bottom and top caps (do not cross the plane)
    for (int k = 0; k < n; ++k) m.faceIndices.push_back(k);
    m.faceCounts.push_back(n);
    for (int k = 0; k < n; ++k) m.faceIndices.push_back(n + k);
    return m;
}

double area(const std::vector<glm::dvec2>& p) {
    double a = 0.0;
    for (std::size_t i = 0; i < p.size(); ++i)
        a += p[i].x * p[(i + 1) % p.size()].y - p[(i + 1) % p.size()].x * p[i].y;
    return 0.5 * a;
}

}  // namespace

TEST(TestSlice, APrismCutsInOneLoopOfItsCrossSection) {
    const PolyMesh m = prism(24, 3.0);
    const auto loops = sliceAtHeight(m, 0.25);
    ASSERT_EQ(loops.size(), 1u);
    EXPECT_EQ(loops[0].size(), 48u);  // a vertical edge and a fan diagonal per side quad
    const double polygon = 0.5 * 24 * 9.0 * std::sin(2.0 * 3.14159265358979323846 / 24);
    EXPECT_NEAR(std::abs(area(loops[0])), polygon, 1e-9);
    EXPECT_TRUE(sliceAtHeight(m, 5.0).empty()) << "the plane misses the prism";
}

TEST(TestSlice, WaterlineIsCounterClockwiseFromTheBowAndEvenlySpaced) {
    PolyMesh m = prism(32, 2.0);
    for (glm::dvec3& p : m.points) p.x *= 4.0;  // a long hull along x
    const auto ring = waterline(sliceAtHeight(m, 0.0), 10);
    ASSERT_EQ(ring.size(), 10u);
    EXPECT_GT(area(ring), 0.0);
    EXPECT_NEAR(ring[0].x, 8.0, 1e-9) << "starts at the bow";
    for (const glm::dvec2& p : ring) EXPECT_LE(std::hypot(p.x / 8.0, p.y / 2.0), 1.0 + 1e-9);
    EXPECT_TRUE(waterline({}, 10).empty());
}

TEST(TestSlice, TheLargestLoopWins) {
    PolyMesh a = prism(16, 1.0), b = prism(16, 3.0);
    for (glm::dvec3& p : b.points) p.x += 10.0;
    const int base = static_cast<int>(a.points.size());
    a.points.insert(a.points.end(), b.points.begin(), b.points.end());
    a.faceCounts.insert(a.faceCounts.end(), b.faceCounts.begin(), b.faceCounts.end());
    for (int i : b.faceIndices) a.faceIndices.push_back(i + base);
    const auto loops = sliceAtHeight(a, 0.5);
    EXPECT_EQ(loops.size(), 2u);
    const auto ring = waterline(loops, 8);
    ASSERT_EQ(ring.size(), 8u);
    for (const glm::dvec2& p : ring) EXPECT_GT(p.x, 6.5);
}
