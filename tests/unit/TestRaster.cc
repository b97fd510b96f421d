// Anti-aliased rasteriser (src/core/raster): areas, widths, wrap-around, determinism.
#include "core/raster/raster.h"

#include <gtest/gtest.h>

#include <tbb/global_control.h>

#include <cmath>
#include <numeric>

using namespace celwater;

namespace {
class TestRaster : public ::testing::Test {};

double total(const CoverageImage& img) {
    return std::accumulate(img.values.begin(), img.values.end(), 0.0);
}
double column(const CoverageImage& img, int x) {
    double s = 0.0;
    for (int y = 0; y < img.height; ++y) s += img.at(x, y);
    return s;
}
}  // namespace

TEST_F(TestRaster, EmptyGivesZeros) {
    Rasterizer r(16, 8);
    CoverageImage img;
    r.render(img);
    EXPECT_EQ(img.width, 16);
    EXPECT_EQ(total(img), 0.0);
    r.addStroke({{1, 1}}, 3.0);  // one point: nothing
    r.addPolygon(std::vector<glm::dvec2>{{1, 1}, {2, 2}});
    EXPECT_EQ(r.shapeCount(), 0u);
    EXPECT_THROW(r.addStroke({{1, 1}, {2, 2}}, std::vector<double>{1.0}), std::invalid_argument);
}

TEST_F(TestRaster, PolygonAreaIsExact) {
    Rasterizer r(64, 64);
    r.addPolygon(std::vector<glm::dvec2>{{10.25, 10.25}, {30.75, 10.25}, {30.75, 30.75},
                                         {10.25, 30.75}});
    CoverageImage img;
    r.render(img);
    EXPECT_NEAR(total(img), 20.5 * 20.5, 1e-3);
    EXPECT_FLOAT_EQ(img.at(20, 20), 1.0f);
    EXPECT_NEAR(img.at(10, 20), 0.75f, 1e-6);
    // A triangle: area within sub-scanline error.
    Rasterizer t(64, 64, RasterOptions{false, false, 16});
    t.addPolygon(std::vector<glm::dvec2>{{5, 5}, {55, 9}, {20, 50}});
    t.render(img);
    const double area = 0.5 * std::abs((55 - 5) * (50 - 5) - (20 - 5) * (9 - 5));
    EXPECT_NEAR(total(img), area, 0.5);
}

TEST_F(TestRaster, FillRules) {
    const std::vector<glm::dvec2> a{{4, 4}, {20, 4}, {20, 20}, {4, 20}};
    const std::vector<glm::dvec2> b{{12, 12}, {28, 12}, {28, 28}, {12, 28}};
    CoverageImage nz, eo;
    Rasterizer r1(32, 32), r2(32, 32);
    r1.addPolygon({a, b}, FillRule::NonZero);
    r2.addPolygon({a, b}, FillRule::EvenOdd);
    r1.render(nz);
    r2.render(eo);
    EXPECT_FLOAT_EQ(nz.at(16, 16), 1.0f);
    EXPECT_FLOAT_EQ(eo.at(16, 16), 0.0f);
    EXPECT_FLOAT_EQ(eo.at(6, 6), 1.0f);
    EXPECT_NEAR(total(nz), 256 + 256 - 64, 1e-3);
    EXPECT_NEAR(total(eo), 256 + 256 - 128, 1e-3);
}

TEST_F(TestRaster, StrokeWidthIsMeasurable) {
    Rasterizer r(200, 40);
    r.addStroke({{10, 20.3}, {190, 20.3}}, 4.0);
    r.addStroke({{10, 5.5}, {190, 5.5}}, 0.5);  // a hairline
    CoverageImage img;
    r.render(img);
    double thick = 0.0, thin = 0.0;
    for (int y = 0; y < 13; ++y) thin += img.at(100, y);
    for (int y = 13; y < 40; ++y) thick += img.at(100, y);
    EXPECT_NEAR(thick, 4.0, 1e-5);
    EXPECT_NEAR(thin, 0.5, 1e-5);
    // Linear width 2 -> 10 along the line.
    Rasterizer v(200, 40);
    v.addStroke({{0, 20}, {200, 20}}, std::vector<double>{2.0, 10.0});
    v.render(img);
    for (int x : {20, 100, 180})
        EXPECT_NEAR(column(img, x), 2.0 + 8.0 * (x + 0.5) / 200.0, 0.02);
}

TEST_F(TestRaster, WrapAroundMatchesAShiftedDrawing) {
    RasterOptions wrap;
    wrap.wrapX = wrap.wrapY = true;
    Rasterizer a(64, 64, wrap), b(64, 64, wrap);
    const std::vector<glm::dvec2> line{{50, 40}, {70, 45}, {90, 75}};
    std::vector<glm::dvec2> shifted;
    for (const auto& p : line) shifted.push_back(p - glm::dvec2(32, 32));
    a.addStroke(line, 3.0);
    b.addStroke(shifted, 3.0);
    a.addPolygon(std::vector<glm::dvec2>{{60, 60}, {70, 60}, {70, 70}});
    b.addPolygon(std::vector<glm::dvec2>{{28, 28}, {38, 28}, {38, 38}});
    CoverageImage ia, ib;
    a.render(ia);
    b.render(ib);
    double sum = 0.0;
    for (int y = 0; y < 64; ++y)
        for (int x = 0; x < 64; ++x) {
            EXPECT_NEAR(ia.at(x, y), ib.at((x + 32) % 64, (y + 32) % 64), 1e-5);
            sum += ia.at(x, y);
        }
    EXPECT_GT(sum, 50.0);
    EXPECT_GT(ia.at(3, 44), 0.5f);  // the part beyond the right side shows on the left
}

TEST_F(TestRaster, DeterministicWhateverThreadsAndOrder) {
    auto draw = [](bool reverse) {
        Rasterizer r(256, 256, RasterOptions{true, true, 4, 8});
        std::vector<int> order(40);
        std::iota(order.begin(), order.end(), 0);
        if (reverse) std::reverse(order.begin(), order.end());
        for (int i : order) {
            const double a = i * 0.7;
            r.addStroke({{128 + 100 * std::cos(a), 128 + 90 * std::sin(a)},
                         {128 + 60 * std::cos(3 * a), 128 + 130 * std::sin(2 * a)}},
                        std::vector<double>{1.0 + i % 5, 3.0});
            r.addPolygon(std::vector<glm::dvec2>{{i * 6.0, 10.0 + i}, {i * 6.0 + 20, 30.0},
                                                 {i * 6.0 + 5, 40.0 + i}});
        }
        CoverageImage img;
        r.render(img);
        return img.values;
    };
    const auto ref = draw(false);
    EXPECT_EQ(ref, draw(true));
    tbb::global_control one(tbb::global_control::max_allowed_parallelism, 1);
    EXPECT_EQ(ref, draw(false));
}

TEST_F(TestRaster, LabelsPartition) {
    Rasterizer r(40, 40, RasterOptions{true, false, 4});
    r.addPolygon(std::vector<glm::dvec2>{{-5.3, 0}, {20.7, 0}, {20.2, 40}, {-5.3, 40}},
                 FillRule::NonZero, 1.0f);
    r.addPolygon(std::vector<glm::dvec2>{{20.7, 0}, {34.7, 0}, {34.7, 40}, {20.2, 40}},
                 FillRule::NonZero, 2.0f);
    CoverageImage img;
    r.renderLabels(img, -1.0f);
    for (int y = 0; y < 40; ++y)
        for (int x = 0; x < 40; ++x) {
            const float v = img.at(x, y);
            EXPECT_TRUE(v == 1.0f || v == 2.0f) << x << "," << y;
        }
    EXPECT_EQ(img.at(38, 5), 1.0f);  // wrapped from the left
}

TEST_F(TestRaster, StrokeInteriorIsExactlyTheValue) {
    // Coverage min(1, rad + ½ - d, rad + ½ + d, 2 rad) is exactly 1 inside a wide stroke.
    Rasterizer r(64, 64);
    r.addStroke({{8, 30.2}, {56, 33.7}}, std::vector<double>{9.0, 12.0}, 0.5f);
    CoverageImage img;
    r.render(img);
    for (int y = 29; y <= 34; ++y) EXPECT_EQ(img.at(32, y), 0.5f) << y;
    for (float v : img.values) {
        EXPECT_GE(v, 0.0f);
        EXPECT_LE(v, 0.5f);
    }
}

TEST_F(TestRaster, StrokeSimdAndScalarPathsGiveTheSameBytes) {
    // An image narrower than four pixels takes the scalar path; a wide one draws groups of four.
    // The first columns must match bit for bit (hairline, wide, tapered, oblique, a point).
    auto draw = [](int width) {
        Rasterizer r(width, 40);
        r.addStroke({{-6.3, 3.1}, {1.7, 12.9}, {2.2, 30.4}}, std::vector<double>{0.4, 6.5, 2.0});
        r.addStroke({{1.1, 20.0}, {1.1, 20.0}}, 3.0);
        r.addStroke({{-20, 35.5}, {40, 34.25}}, 0.7, 0.75f);
        CoverageImage img;
        r.render(img);
        return img;
    };
    const CoverageImage narrow = draw(3);
    const CoverageImage wide = draw(64);
    double sum = 0.0;
    for (int y = 0; y < 40; ++y)
        for (int x = 0; x < 3; ++x) {
            EXPECT_EQ(narrow.at(x, y), wide.at(x, y)) << x << "," << y;
            sum += narrow.at(x, y);
        }
    EXPECT_GT(sum, 20.0);
}
