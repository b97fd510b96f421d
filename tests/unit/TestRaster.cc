// Anti-aliased rasteriser (src/core/raster): areas, widths, wrap-around, determinism.
#include "core/raster/raster.h"

#include <gtest/gtest.h>

#include <glm/common.hpp>

#include <tbb/global_control.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <numeric>
#include <random>
#include <utility>
#include <vector>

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

/// The polygon scan conversion in its plainest form (what the rasteriser did before its active
/// edge lists): every edge tested on every sub-scanline, crossings sorted as (x, direction) pairs,
/// spans accumulated pixel by pixel, each wrapped copy on its own, rows combined by maximum.
struct RefPolygon {
    std::vector<std::vector<glm::dvec2>> rings;
    FillRule rule;
    float value;
};
void referencePolygons(const std::vector<RefPolygon>& polys, const RasterOptions& opt,
                       bool labels, CoverageImage& img) {
    const int w = img.width, h = img.height;
    const int samples = labels ? 1 : opt.samples;
    const double weight = 1.0 / samples;
    struct E {
        double x0, y0, x1, y1;
        int dir;
    };
    std::vector<float> acc(static_cast<std::size_t>(w));
    for (const RefPolygon& p : polys) {
        std::vector<E> edges;
        for (const auto& ring : p.rings) {
            if (ring.size() < 3) continue;
            for (std::size_t i = 0; i < ring.size(); ++i) {
                const glm::dvec2 a = ring[i], b = ring[(i + 1) % ring.size()];
                if (a.y == b.y) continue;
                edges.push_back(a.y < b.y ? E{a.x, a.y, b.x, b.y, 1} : E{b.x, b.y, a.x, a.y, -1});
            }
        }
        // Every copy that may reach the image.
        glm::dvec2 lo(1e300), hi(-1e300);
        for (const E& e : edges) {
            lo = glm::min(lo, glm::dvec2(std::min(e.x0, e.x1), e.y0));
            hi = glm::max(hi, glm::dvec2(std::max(e.x0, e.x1), e.y1));
        }
        const int kx0 = opt.wrapX ? static_cast<int>(std::floor(-hi.x / w)) - 1 : 0;
        const int kx1 = opt.wrapX ? static_cast<int>(std::ceil((w - lo.x) / w)) + 1 : 0;
        const int ky0 = opt.wrapY ? static_cast<int>(std::floor(-hi.y / h)) - 1 : 0;
        const int ky1 = opt.wrapY ? static_cast<int>(std::ceil((h - lo.y) / h)) + 1 : 0;
        for (int oy = ky0; oy <= ky1; ++oy)
            for (int ox = kx0; ox <= kx1; ++ox) {
                const glm::dvec2 off(ox * static_cast<double>(w), oy * static_cast<double>(h));
                for (int y = 0; y < h; ++y) {
                    float* row = &img.values[static_cast<std::size_t>(y) * w];
                    std::fill(acc.begin(), acc.end(), 0.0f);
                    for (int sub = 0; sub < samples; ++sub) {
                        const double sy = y + (sub + 0.5) / samples - off.y;
                        std::vector<std::pair<double, int>> xs;
                        for (const E& e : edges)
                            if (sy >= e.y0 && sy < e.y1)
                                xs.emplace_back(e.x0 + (sy - e.y0) * (e.x1 - e.x0) / (e.y1 - e.y0) +
                                                    off.x,
                                                e.dir);
                        std::sort(xs.begin(), xs.end());
                        int winding = 0;
                        for (std::size_t k = 0; k + 1 < xs.size(); ++k) {
                            winding += p.rule == FillRule::EvenOdd ? 1 : xs[k].second;
                            if (p.rule == FillRule::EvenOdd ? winding % 2 == 0 : winding == 0)
                                continue;
                            const double xa = std::max(xs[k].first, 0.0);
                            const double xb = std::min(xs[k + 1].first, static_cast<double>(w));
                            if (xb <= xa) continue;
                            if (labels) {
                                const int ia = std::max(0, static_cast<int>(std::ceil(xa - 0.5)));
                                const int ib = std::min(w, static_cast<int>(std::ceil(xb - 0.5)));
                                for (int x = ia; x < ib; ++x) row[x] = std::max(row[x], p.value);
                                continue;
                            }
                            const int ia = static_cast<int>(std::floor(xa));
                            const int ib = static_cast<int>(std::floor(xb));
                            if (ia == ib) {
                                acc[ia] += static_cast<float>((xb - xa) * weight);
                                continue;
                            }
                            acc[ia] += static_cast<float>((ia + 1 - xa) * weight);
                            for (int x = ia + 1; x < ib; ++x) acc[x] += static_cast<float>(weight);
                            if (ib < w) acc[ib] += static_cast<float>((xb - ib) * weight);
                        }
                    }
                    for (int x = 0; !labels && x < w; ++x) {
                        const float c = std::min(acc[x], 1.0f) * p.value;
                        if (acc[x] > 0.0f && c > row[x]) row[x] = c;
                    }
                }
            }
    }
}

bool sameBytes(const CoverageImage& a, const CoverageImage& b) {
    return a.values.size() == b.values.size() &&
           std::memcmp(a.values.data(), b.values.data(), a.values.size() * sizeof(float)) == 0;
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

TEST_F(TestRaster, PolygonsMatchThePlainScanConversionBitForBit) {
    // Random polygons (convex, star-shaped, self-intersecting, with holes of either orientation;
    // vertices on the half-pixel grid in some images, so that pixel centres fall exactly on
    // edges and vertices) against the reference: the same bytes for coverage and for labels,
    // whatever the sizes, band heights, sample counts and wrapping. Several rasterisers in a row
    // on the same threads: the per-thread scratch must not carry anything over.
    std::mt19937 rng(20261214);
    double covered = 0.0;  // the trials draw something
    auto uni = [&](double a, double b) {
        return std::uniform_real_distribution<double>(a, b)(rng);
    };
    for (int trial = 0; trial < 60; ++trial) {
        const int w = trial % 10 == 0 ? 3 : 20 + static_cast<int>(uni(0, 60));
        const int h = 10 + static_cast<int>(uni(0, 50));
        RasterOptions opt;
        opt.wrapX = trial % 3 != 0;
        opt.wrapY = trial % 4 != 0;
        opt.samples = 1 + trial % 5;
        opt.bandHeight = 1 + static_cast<int>(uni(0, 20));
        const bool snap = trial % 2 == 1;
        auto point = [&](glm::dvec2 c, double r, double t) {
            glm::dvec2 q = c + r * glm::dvec2(std::cos(t), std::sin(t));
            if (snap) q = glm::round(q * 2.0) * 0.5;
            return q;
        };
        std::vector<RefPolygon> polys;
        const int n = 1 + static_cast<int>(uni(0, 8));
        for (int i = 0; i < n; ++i) {
            const glm::dvec2 c(uni(-0.2 * w, 1.2 * w), uni(-0.2 * h, 1.2 * h));
            const double r = uni(1.0, 0.6 * std::max(w, h));
            const int m = 3 + static_cast<int>(uni(0, 40));
            const int kind = static_cast<int>(uni(0, 4));
            std::vector<glm::dvec2> ring;
            for (int k = 0; k < m; ++k) {
                const double t = kind == 2 ? uni(0, 6.3) : 6.283185307179586 * k / m;
                ring.push_back(point(c, kind == 0 ? r : r * uni(0.3, 1.0), t));
            }
            RefPolygon p{{ring}, i % 2 ? FillRule::EvenOdd : FillRule::NonZero,
                         static_cast<float>(i) + 0.5f * static_cast<float>(i % 3)};
            if (kind == 3) {  // a hole
                std::vector<glm::dvec2> hole;
                const double turn = (i % 4 < 2 ? -1 : 1) * 6.283185307179586 / 12;
                for (int k = 0; k < 12; ++k) hole.push_back(point(c, 0.25 * r, turn * k));
                p.rings.push_back(hole);
            }
            polys.push_back(p);
        }
        for (bool labels : {false, true}) {
            Rasterizer r(w, h, opt);
            for (const RefPolygon& p : polys) r.addPolygon(p.rings, p.rule, p.value);
            CoverageImage got, want(w, h, labels ? -1.0f : 0.0f);
            if (labels)
                r.renderLabels(got, -1.0f);
            else
                r.render(got);
            referencePolygons(polys, opt, labels, want);
            ASSERT_TRUE(sameBytes(got, want)) << "trial " << trial << " labels " << labels;
            if (!labels) covered += total(got);
            // Band by band in reverse order into one buffer: the same bytes.
            const Rasterizer::BandBins bins = r.binBands(labels);
            CoverageImage bands(w, h, labels ? -1.0f : 0.0f);
            for (int b = r.bandCount(); b-- > 0;)
                r.renderBand(bins, b,
                             &bands.values[static_cast<std::size_t>(b) * opt.bandHeight * w],
                             labels);
            ASSERT_TRUE(sameBytes(bands, want)) << "trial " << trial << " labels " << labels;
        }
    }
    EXPECT_GT(covered, 10000.0);
}

TEST_F(TestRaster, LabelTieRuleOnEdgesThroughPixelCentres) {
    // A 4 x 3 grid of cells whose borders run exactly through pixel centres (x = 10.5, ...):
    // a centre on a vertical border belongs to the cell on its right, on a horizontal border to
    // the cell below (edges hold y0 <= y < y1, spans x0 <= x < x1), so every centre gets exactly
    // one cell, the same as the reference.
    RasterOptions opt;
    opt.wrapX = opt.wrapY = true;
    opt.bandHeight = 5;
    const int w = 40, h = 30;
    std::vector<RefPolygon> polys;
    for (int j = 0; j < 3; ++j)
        for (int i = 0; i < 4; ++i) {
            const double xa = i * 10 + 0.5, xb = xa + 10, ya = j * 10 + 0.5, yb = ya + 10;
            // Extra vertices mid-side, so that some crossings fall on vertices.
            polys.push_back({{{{xa, ya}, {xa + 5, ya}, {xb, ya}, {xb, yb}, {xa, yb}, {xa, ya + 5}}},
                             FillRule::NonZero, static_cast<float>(j * 4 + i)});
        }
    Rasterizer r(w, h, opt);
    for (const RefPolygon& p : polys) r.addPolygon(p.rings, p.rule, p.value);
    CoverageImage got, want(w, h, -1.0f);
    r.renderLabels(got, -1.0f);
    referencePolygons(polys, opt, true, want);
    EXPECT_TRUE(sameBytes(got, want));
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            const int i = x / 10, j = y / 10;  // centre x + 0.5 >= 10 i + 0.5
            ASSERT_EQ(got.at(x, y), static_cast<float>(j * 4 + i)) << x << "," << y;
        }
}
