// The far field's lines (core/geometry/far_field.h) and the ocean's grid mesh on them.
#include "core/geometry/far_field.h"
#include "core/ocean/ocean.h"
#include "core/ocean/ocean_frame.h"

#include <gtest/gtest.h>

#include <cmath>

using namespace celwater;

TEST(TestFarField, OffsetsGrowFromTheStepToTheReach) {
    const std::vector<double> off = farFieldOffsets(0.25);
    ASSERT_GE(off.size(), 10u);
    EXPECT_DOUBLE_EQ(off.front(), 0.25);
    EXPECT_DOUBLE_EQ(off.back(), kHorizonReach);
    for (std::size_t i = 1; i + 1 < off.size(); ++i) {
        const double gap = off[i] - off[i - 1], before = i > 1 ? off[i - 1] - off[i - 2] : 0.25;
        EXPECT_NEAR(gap / before, kFarFieldGrowth, 1e-9) << i;
    }
    EXPECT_LT(off.size(), 30u);  // a few lines, whatever the grid's spacing
    EXPECT_TRUE(farFieldOffsets(1.0, 0.0).empty());
}

TEST(TestFarField, AxisKeepsTheGridsLinesAndIndexesBothWays) {
    const int n = 9;
    const std::vector<double> axis = farFieldAxis(-10.0, 30.0, n);
    const std::size_t far = farFieldOffsets(5.0).size();
    ASSERT_EQ(axis.size(), 2 * far + n);
    for (int i = 0; i < n; ++i) EXPECT_EQ(axis[far + i], -10.0 + 40.0 * i / (n - 1));  // as buildRegionMesh
    EXPECT_DOUBLE_EQ(axis.front(), -10.0 - kHorizonReach);
    EXPECT_DOUBLE_EQ(axis.back(), 30.0 + kHorizonReach);
    for (double x : {-5000.0, -10.0, 3.3, 29.9, 700.0})
        EXPECT_NEAR(axisAt(axis, axisIndex(axis, x)), x, 1e-9 * std::max(1.0, std::abs(x)));
}

TEST(TestFarField, LinesMeshIsTheRegionMeshInsideAndCalmBeyond) {
    ocean::OceanSettings s;
    s.grid = 32;
    s.patchSize = 50.0;
    const ocean::Ocean o(s);
    const ocean::OceanFrame f = o.evaluate(1.5);
    const glm::dvec2 lo(-20.0, -10.0), hi(20.0, 10.0);
    const SurfaceMesh region = ocean::buildRegionMesh(f, lo, hi, 17, 9);
    const std::vector<double> xs = farFieldAxis(lo.x, hi.x, 17), zs = farFieldAxis(lo.y, hi.y, 9);
    SurfaceMesh lines;
    ocean::buildLinesMeshInto(f, xs, zs, lo, hi, 5.0, lines);
    const int far = int(farFieldOffsets(2.5).size());
    ASSERT_EQ(lines.nu, 17 + 2 * far);
    for (int j = 0; j < 9; ++j)
        for (int i = 0; i < 17; ++i) {
            const std::size_t a = std::size_t(j) * 17 + i, b = std::size_t(j + far) * lines.nu + (i + far);
            ASSERT_EQ(region.points[a], lines.points[b]) << i << "," << j;
            ASSERT_EQ(region.normals[a], lines.normals[b]);
        }
    // 5 m and more beyond the rectangle: calm, flat water at rest, facing up.
    const glm::vec3 corner = lines.points.back();
    EXPECT_FLOAT_EQ(corner.y, 0.0f);
    EXPECT_NEAR(corner.x, xs.back(), 1e-3);
    EXPECT_EQ(lines.normals.back(), glm::vec3(0.0f, 1.0f, 0.0f));
}
