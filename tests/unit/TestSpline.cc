// Cardinal splines (src/core/geometry/spline): interpolation, tension, arc length.
#include "core/geometry/spline.h"

#include <gtest/gtest.h>

#include <glm/geometric.hpp>

#include <cmath>

using namespace celwater;

namespace {
class TestSpline : public ::testing::Test {};
constexpr double kPi = 3.14159265358979323846;
}  // namespace

TEST_F(TestSpline, EmptyAndSinglePoint) {
    CardinalSpline empty;
    EXPECT_TRUE(empty.empty());
    EXPECT_EQ(empty.segmentCount(), 0);
    EXPECT_EQ(empty.length(), 0.0);
    EXPECT_TRUE(empty.sampleByArcLength(5).empty());
    CardinalSpline one({{3.0, 4.0}});
    EXPECT_EQ(one.point(0.7), glm::dvec2(3.0, 4.0));
    EXPECT_EQ(one.length(), 0.0);
}

TEST_F(TestSpline, InterpolatesPointsWithCardinalTangents) {
    const std::vector<glm::dvec2> p{{0, 0}, {1, 2}, {3, 3}, {4, 0}};
    for (double c : {0.0, 0.5, 1.0}) {
        CardinalSpline s(p, c);
        ASSERT_EQ(s.segmentCount(), 3);
        for (int i = 0; i < 4; ++i) {
            EXPECT_NEAR(s.point(i).x, p[static_cast<std::size_t>(i)].x, 1e-12);
            EXPECT_NEAR(s.point(i).y, p[static_cast<std::size_t>(i)].y, 1e-12);
        }
        const glm::dvec2 m1 = 0.5 * (1.0 - c) * (p[2] - p[0]);
        EXPECT_NEAR(s.tangent(1.0).x, m1.x, 1e-12);
        EXPECT_NEAR(s.tangent(1.0).y, m1.y, 1e-12);
        const glm::dvec2 m0 = (1.0 - c) * (p[1] - p[0]);  // reflected end
        EXPECT_NEAR(s.tangent(0.0).x, m0.x, 1e-12);
        EXPECT_NEAR(s.tangent(0.0).y, m0.y, 1e-12);
    }
    // Tension 1: every segment lies on its chord.
    CardinalSpline tight(p, 1.0);
    for (double t = 0.0; t <= 3.0; t += 0.05) {
        const int i = std::min(static_cast<int>(t), 2);
        const glm::dvec2 a = p[static_cast<std::size_t>(i)];
        const glm::dvec2 b = p[static_cast<std::size_t>(i + 1)];
        const glm::dvec2 q = tight.point(t) - a;
        EXPECT_NEAR(q.x * (b - a).y - q.y * (b - a).x, 0.0, 1e-12);
    }
}

TEST_F(TestSpline, StraightLineArcLengthIsExact) {
    CardinalSpline s({{0, 0}, {1, 1}, {2, 2}, {3, 3}});
    EXPECT_NEAR(s.length(), 3.0 * std::sqrt(2.0), 1e-12);
    const auto samples = s.sampleByArcLength(7);
    ASSERT_EQ(samples.size(), 7u);
    for (std::size_t i = 0; i < samples.size(); ++i) {
        EXPECT_NEAR(samples[i].point.x, 0.5 * static_cast<double>(i), 1e-9);
        EXPECT_NEAR(samples[i].tangent.x, std::sqrt(0.5), 1e-9);
    }
}

TEST_F(TestSpline, ClosedCircleLengthAndEvenSpacing) {
    std::vector<glm::dvec2> p;
    for (int i = 0; i < 32; ++i)
        p.emplace_back(10.0 * std::cos(2 * kPi * i / 32), 10.0 * std::sin(2 * kPi * i / 32));
    CardinalSpline s(p, 0.0, true);
    EXPECT_EQ(s.segmentCount(), 32);
    EXPECT_NEAR(s.length(), 2 * kPi * 10.0, 2e-3);
    EXPECT_NEAR(glm::length(s.point(32.0) - s.point(0.0)), 0.0, 1e-12);
    EXPECT_NEAR(s.arcLength(s.parameterAt(20.0)), 20.0, 1e-9);
    const auto samples = s.sampleBySpacing(0.5);
    for (std::size_t i = 1; i < samples.size(); ++i) {
        EXPECT_NEAR(samples[i].s - samples[i - 1].s, samples[1].s, 1e-9);
        EXPECT_NEAR(glm::length(samples[i].point - samples[i - 1].point), samples[1].s, 1e-3);
        EXPECT_NEAR(glm::length(samples[i].point), 10.0, 0.01);
    }
}

TEST_F(TestSpline, ArcLengthInverseOnACurvyLine) {
    CardinalSpline s({{0, 0}, {3, 2}, {5, -1}, {9, 1}}, 0.2);
    for (double target = 0.0; target <= s.length(); target += s.length() / 17.0)
        EXPECT_NEAR(s.arcLength(s.parameterAt(target)), target, 1e-9);
}
