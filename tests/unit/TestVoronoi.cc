// Voronoi diagrams (src/core/voronoi): closed-form properties of eq. (1) on random sites.
#include "core/voronoi/voronoi.h"

#include <gtest/gtest.h>

#include <glm/geometric.hpp>

#include <cmath>
#include <limits>

using namespace celwater;

namespace {

double cross(glm::dvec2 a, glm::dvec2 b) { return a.x * b.y - a.y * b.x; }

double polygonArea(const VoronoiDiagram& d, int c) {
    const VoronoiCell& cell = d.cells[static_cast<std::size_t>(c)];
    double area = 0.0;
    for (std::size_t k = 0; k < cell.corners.size(); ++k)
        area += cross(d.corner(c, static_cast<int>(k)),
                      d.corner(c, static_cast<int>((k + 1) % cell.corners.size())));
    return 0.5 * area;
}

/// Distance from q to the nearest site, periodic or not.
double nearest(const VoronoiDiagram& d, glm::dvec2 q) {
    double best = std::numeric_limits<double>::max();
    const glm::dvec2 period = d.hi - d.lo;
    const int k = d.periodic ? 1 : 0;
    for (const glm::dvec2& s : d.sites)
        for (int oy = -k; oy <= k; ++oy)
            for (int ox = -k; ox <= k; ++ox)
                best = std::min(best, glm::length(q - s - glm::dvec2(ox, oy) * period));
    return best;
}

class TestVoronoi : public ::testing::Test {};

}  // namespace

TEST_F(TestVoronoi, EmptyInputGivesEmptyDiagram) {
    VoronoiDiagram d = buildPeriodicVoronoi({}, {0, 0}, {1, 1});
    EXPECT_TRUE(d.vertices.empty());
    EXPECT_TRUE(d.edges.empty());
    EXPECT_TRUE(d.cells.empty());
    VoronoiDiagram b = buildVoronoi({}, {0, 0}, {1, 1});
    EXPECT_TRUE(b.cells.empty());
    EXPECT_THROW(buildVoronoi({{0.5, 0.5}}, {0, 0}, {0, 1}), std::invalid_argument);
}

TEST_F(TestVoronoi, BoundedCellsPartitionTheBoxAndSatisfyEq1) {
    const glm::dvec2 lo(0, 0), hi(200, 100);
    const auto sites = uniformSites(7, 60, lo, hi);
    VoronoiDiagram d = buildVoronoi(sites, lo, hi);
    ASSERT_EQ(d.cells.size(), sites.size());
    double total = 0.0;
    int boundary = 0;
    for (int c = 0; c < static_cast<int>(d.cells.size()); ++c) {
        const VoronoiCell& cell = d.cells[static_cast<std::size_t>(c)];
        ASSERT_GE(cell.corners.size(), 3u);
        const double a = polygonArea(d, c);
        EXPECT_GT(a, 0.0) << "cell " << c << " is counter-clockwise";
        total += a;
        for (std::size_t k = 0; k < cell.corners.size(); ++k) {
            const glm::dvec2 q = d.corner(c, static_cast<int>(k));
            EXPECT_GE(q.x, lo.x - 1e-9);
            EXPECT_LE(q.x, hi.x + 1e-9);
            EXPECT_NEAR(glm::length(q - d.sites[static_cast<std::size_t>(c)]), nearest(d, q),
                        1e-7);
        }
    }
    for (const VoronoiEdge& e : d.edges) boundary += e.site1 < 0 ? 1 : 0;
    EXPECT_NEAR(total, 200.0 * 100.0, 1e-6);
    EXPECT_GT(boundary, 4);
}

TEST_F(TestVoronoi, PeriodicCellsTileTheTorus) {
    const glm::dvec2 lo(0, 0), hi(1024, 1024);
    const auto sites = uniformSites(3, 100, lo, hi);
    VoronoiDiagram d = buildPeriodicVoronoi(sites, lo, hi);
    ASSERT_EQ(d.cells.size(), 100u);
    double total = 0.0;
    std::vector<int> uses(d.edges.size(), 0);
    for (int c = 0; c < 100; ++c) {
        const VoronoiCell& cell = d.cells[static_cast<std::size_t>(c)];
        ASSERT_GE(cell.corners.size(), 3u);
        total += polygonArea(d, c);
        for (std::size_t k = 0; k < cell.corners.size(); ++k) {
            const glm::dvec2 q = d.corner(c, static_cast<int>(k));
            EXPECT_NEAR(glm::length(q - d.sites[static_cast<std::size_t>(c)]), nearest(d, q),
                        1e-7);
            ++uses[static_cast<std::size_t>(cell.edges[k])];
        }
    }
    EXPECT_NEAR(total, 1024.0 * 1024.0, 1e-4);
    for (int u : uses) EXPECT_EQ(u, 2);  // every edge separates two cells
    // Euler on the torus, generic position: V = 2F, E = 3F.
    EXPECT_EQ(d.vertices.size(), 200u);
    EXPECT_EQ(d.edges.size(), 300u);
    for (const glm::dvec2& v : d.vertices) {
        EXPECT_GE(v.x, 0.0);
        EXPECT_LT(v.x, 1024.0);
        EXPECT_GE(v.y, 0.0);
        EXPECT_LT(v.y, 1024.0);
    }
}

TEST_F(TestVoronoi, EdgesAreBisectorsWithSite0OnTheLeft) {
    const glm::dvec2 lo(0, 0), hi(300, 300);
    const auto sites = uniformSites(11, 40, lo, hi);
    VoronoiDiagram d = buildPeriodicVoronoi(sites, lo, hi);
    const glm::dvec2 period = hi - lo;
    for (const VoronoiEdge& e : d.edges) {
        const glm::dvec2 a = d.vertices[static_cast<std::size_t>(e.v0)] + e.shift0;
        const glm::dvec2 b = d.vertices[static_cast<std::size_t>(e.v1)] + e.shift1;
        const glm::dvec2 s0 = d.sites[static_cast<std::size_t>(e.site0)];
        EXPECT_GT(cross(b - a, s0 - a), 0.0);
        // The nearest copy of site1 to the edge midpoint is at the same distance as site0.
        const glm::dvec2 mid = 0.5 * (a + b);
        double best = 1e30;
        for (int oy = -1; oy <= 1; ++oy)
            for (int ox = -1; ox <= 1; ++ox)
                best = std::min(best, glm::length(mid - d.sites[static_cast<std::size_t>(
                                                            e.site1)] -
                                                  glm::dvec2(ox, oy) * period));
        EXPECT_NEAR(glm::length(mid - s0), best, 1e-7);
    }
}

TEST_F(TestVoronoi, FewSitesAndDuplicates) {
    const glm::dvec2 lo(0, 0), hi(10, 10);
    VoronoiDiagram d = buildPeriodicVoronoi({{2.1, 3.3}, {7.2, 6.1}, {2.1, 3.3}, {5.3, 1.4}},
                                            lo, hi);
    ASSERT_EQ(d.cells.size(), 4u);
    EXPECT_TRUE(d.cells[2].corners.empty());  // the duplicate
    double total = 0.0;
    for (int c = 0; c < 4; ++c)
        if (!d.cells[static_cast<std::size_t>(c)].corners.empty()) total += polygonArea(d, c);
    EXPECT_NEAR(total, 100.0, 1e-9);
    VoronoiDiagram one = buildVoronoi({{4.0, 4.0}}, lo, hi);
    ASSERT_EQ(one.cells[0].corners.size(), 4u);
    EXPECT_NEAR(polygonArea(one, 0), 100.0, 1e-9);
}
