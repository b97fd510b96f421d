// The caustics effect's generators (src/core/caustics): closed-form checks of paper section 4.
#include "core/caustics/caustic_texture.h"
#include "core/caustics/scatter.h"
#include "core/caustics/underwater.h"

#include "core/math/xform.h"

#include <gtest/gtest.h>

#include <glm/geometric.hpp>

#include <algorithm>
#include <cmath>
#include <memory>
#include <vector>

using namespace celwater;

namespace {

class TestCaustics : public ::testing::Test {};

CausticTextureParams still(int cells) {
    CausticTextureParams p;
    p.cells = cells;
    p.line.perturbation = 0.0;
    p.line.widthAmplitude = 0.0;
    p.motion.radiusX = p.motion.radiusY = 0.0;
    return p;
}

float bilinear(const CoverageImage& img, glm::dvec2 q) {
    const double x = q.x - 0.5, y = q.y - 0.5;
    const int x0 = static_cast<int>(std::floor(x)), y0 = static_cast<int>(std::floor(y));
    const double ux = x - x0, uy = y - y0;
    auto at = [&](int i, int j) {
        i = ((i % img.width) + img.width) % img.width;
        j = ((j % img.height) + img.height) % img.height;
        return static_cast<double>(img.at(i, j));
    };
    return static_cast<float>((at(x0, y0) * (1 - ux) + at(x0 + 1, y0) * ux) * (1 - uy) +
                              (at(x0, y0 + 1) * (1 - ux) + at(x0 + 1, y0 + 1) * ux) * uy);
}

int wrap(double v, int n) { return ((static_cast<int>(std::floor(v)) % n) + n) % n; }

}  // namespace

TEST_F(TestCaustics, EveryVoronoiEdgeIsDrawnAndCellInteriorsStayDark) {
    const int res = 512;
    CausticNetwork net(still(16), 5);
    const CausticTexture tex = net.render(0.0, res);
    const VoronoiDiagram& d = net.diagram();
    ASSERT_EQ(d.cells.size(), 16u);
    for (const VoronoiEdge& e : d.edges) {
        const glm::dvec2 a = (d.vertices[static_cast<std::size_t>(e.v0)] + e.shift0) * double(res);
        const glm::dvec2 b = (d.vertices[static_cast<std::size_t>(e.v1)] + e.shift1) * double(res);
        for (double u : {0.3, 0.5, 0.7}) {
            const glm::dvec2 q = a + (b - a) * u;
            EXPECT_GT(tex.line.at(wrap(q.x, res), wrap(q.y, res)), 0.5f);
        }
    }
    // Sites far from their cell boundary (half the distance to the nearest other site).
    int checked = 0;
    for (std::size_t i = 0; i < d.sites.size(); ++i) {
        double nearest = 1e9;
        for (std::size_t j = 0; j < d.sites.size(); ++j)
            for (int oy = -1; oy <= 1; ++oy)
                for (int ox = -1; ox <= 1; ++ox)
                    if (j != i || ox || oy)
                        nearest = std::min(nearest, glm::length(d.sites[i] - d.sites[j] -
                                                                glm::dvec2(ox, oy)));
        if (nearest * res * 0.5 < 20.0) continue;
        const glm::dvec2 q = d.sites[i] * double(res);
        EXPECT_EQ(tex.line.at(wrap(q.x, res), wrap(q.y, res)), 0.0f);
        EXPECT_EQ(tex.corner.at(wrap(q.x, res), wrap(q.y, res)), 0.0f);
        EXPECT_EQ(tex.cellId.at(wrap(q.x, res), wrap(q.y, res)), static_cast<float>(i));
        ++checked;
    }
    EXPECT_GT(checked, 5);
}

TEST_F(TestCaustics, WidthFollowsTheSinusoid) {
    const int res = 1024;
    CausticTextureParams p = still(12);
    p.line.width = 8.0;
    p.line.widthAmplitude = 0.5;
    p.line.widthFrequency = 2.0;
    p.corner.enabled = false;
    CausticNetwork net(p, 9);
    const CausticTexture tex = net.render(0.0, res);
    const auto strokes = net.strokes(0.0, res);
    // The longest edge: straight (Δ = 0), its measured cross-section is the set width.
    std::size_t best = 0;
    double bestLen = 0.0;
    for (std::size_t e = 0; e < strokes.size(); ++e) {
        const auto& pts = strokes[e].points;
        if (pts.size() < 2) continue;
        const double l = glm::length(pts.back() - pts.front());
        if (l > bestLen) bestLen = l, best = e;
    }
    ASSERT_GT(bestLen, 150.0);
    const auto& s = strokes[best];
    const glm::dvec2 a = s.points.front(), b = s.points.back();
    const glm::dvec2 dir = (b - a) / bestLen;
    const glm::dvec2 n(-dir.y, dir.x);
    double minW = 1e9, maxW = 0.0;
    for (std::size_t i = s.points.size() / 5; i < s.points.size() * 4 / 5; ++i) {
        double measured = 0.0;
        for (double o = -12.0; o <= 12.0; o += 0.125)
            measured += bilinear(tex.line, s.points[i] + n * o) * 0.125;
        EXPECT_NEAR(measured, s.widths[i], 0.35) << "sample " << i;
        minW = std::min(minW, measured);
        maxW = std::max(maxW, measured);
    }
    EXPECT_GT(maxW - minW, 4.0);  // 8 · (1 ± 0.5) over more than a half cycle
    // Two cycles along the edge: the width crosses its mean four times.
    int crossings = 0;
    for (std::size_t i = 1; i < s.widths.size(); ++i)
        crossings += (s.widths[i] - 8.0) * (s.widths[i - 1] - 8.0) < 0.0 ? 1 : 0;
    EXPECT_GE(crossings, 3);
    EXPECT_LE(crossings, 5);
}

TEST_F(TestCaustics, RoundCornersFillEveryCorner) {
    const int res = 512;
    CausticTextureParams p = still(16);
    p.corner.radius = 40.0;  // 20 pixels at 512
    CausticNetwork net(p, 5);
    const CausticTexture tex = net.render(0.0, res);
    const VoronoiDiagram& d = net.diagram();
    int checked = 0;
    for (std::size_t c = 0; c < d.cells.size(); ++c)
        for (std::size_t k = 0; k < d.cells[c].corners.size(); ++k) {
            const std::size_t m = d.cells[c].corners.size();
            const glm::dvec2 v = d.corner(static_cast<int>(c), static_cast<int>(k)) * double(res);
            const glm::dvec2 na =
                d.corner(static_cast<int>(c), static_cast<int>((k + 1) % m)) * double(res);
            const glm::dvec2 nb =
                d.corner(static_cast<int>(c), static_cast<int>((k + m - 1) % m)) * double(res);
            // Straight lines (Δ = 0): the arc's apex lies r |e_a + e_b| / 4 from the corner.
            const double r = std::min(20.0, 0.45 * std::min(glm::length(na - v),
                                                             glm::length(nb - v)));
            const glm::dvec2 ea = glm::normalize(na - v), eb = glm::normalize(nb - v);
            const double depth = r * glm::length(ea + eb) / 4.0;
            if (depth < 2.0) continue;
            const glm::dvec2 q = v + glm::normalize(ea + eb) * (0.6 * depth);
            EXPECT_GT(tex.corner.at(wrap(q.x, res), wrap(q.y, res)), 0.5f) << c << " " << k;
            ++checked;
        }
    EXPECT_GT(checked, 40);
    p.corner.enabled = false;
    const CausticTexture plain = CausticNetwork(p, 5).render(0.0, res);
    for (float v : plain.corner.values) ASSERT_EQ(v, 0.0f);
}

TEST_F(TestCaustics, TileableTextureHasNoSeam) {
    const int res = 256;
    CausticTextureParams p;
    p.cells = 40;
    CausticNetwork net(p, 2);
    const CausticTexture tex = net.render(1.3, res);
    // Opposite borders are neighbours: column 0 continues column res-1 as any column continues
    // the one before it (and the same for rows).
    auto colStep = [&](int x0, int x1) {
        double s = 0.0;
        for (int y = 0; y < res; ++y) s += std::abs(tex.line.at(x0, y) - tex.line.at(x1, y));
        return s;
    };
    auto rowStep = [&](int y0, int y1) {
        double s = 0.0;
        for (int x = 0; x < res; ++x) s += std::abs(tex.line.at(x, y0) - tex.line.at(x, y1));
        return s;
    };
    double meanCol = 0.0, meanRow = 0.0, far = 0.0;
    for (int i = 1; i < res; ++i) meanCol += colStep(i - 1, i) / (res - 1);
    for (int i = 1; i < res; ++i) meanRow += rowStep(i - 1, i) / (res - 1);
    for (int i = 0; i < res / 2; ++i) far += colStep(i, i + res / 2) / (res / 2);
    EXPECT_LT(colStep(res - 1, 0), 2.0 * meanCol);
    EXPECT_LT(rowStep(res - 1, 0), 2.0 * meanRow);
    EXPECT_GT(far, 1.5 * meanCol);  // the measure does see unrelated columns
    int sameId = 0;
    for (int y = 0; y < res; ++y) {
        sameId += tex.cellId.at(0, y) == tex.cellId.at(res - 1, y) ? 1 : 0;
        sameId += tex.cellId.at(y, 0) == tex.cellId.at(y, res - 1) ? 1 : 0;
    }
    EXPECT_GT(sameId, 2 * res * 9 / 10);
    for (float id : tex.cellId.values) ASSERT_GE(id, 0.0f);
}

TEST_F(TestCaustics, VertexMotionIsSmoothAndBounded) {
    CausticTextureParams p;
    p.cells = 50;
    CausticNetwork net(p, 4);
    const double dt = 1.0 / 24.0;
    const double bound = net.maxSpeed() / 1024.0 * dt + 1e-12;
    EXPECT_LE(net.maxSpeed(), 2 * 3.141592653589793 * 5.0 * 1.3 / (4.0 * 0.7) + 1e-9);
    for (int f = 0; f < 48; ++f) {
        const auto a = net.vertexPositions(f * dt);
        const auto b = net.vertexPositions((f + 1) * dt);
        const auto c = net.vertexPositions((f + 2) * dt);
        for (std::size_t v = 0; v < a.size(); ++v) {
            EXPECT_LE(glm::length(b[v] - a[v]), bound);
            const double omega = 2 * 3.141592653589793 / net.vertexPeriod(static_cast<int>(v));
            // Second difference of an ellipse: |P''| dt² <= ω² r dt².
            EXPECT_LE(glm::length(c[v] - 2.0 * b[v] + a[v]),
                      omega * omega * (6.5 / 1024.0) * dt * dt + 1e-12);
            EXPECT_LE(glm::length(a[v] - net.diagram().vertices[v]), 6.5 / 1024.0 + 1e-12);
        }
    }
}

TEST_F(TestCaustics, SameSeedSameBytesOtherSeedOtherBytes) {
    CausticTextureParams p;
    p.cells = 30;
    const auto a = CausticNetwork(p, 11).render(0.7, 128);
    const auto b = CausticNetwork(p, 11).render(0.7, 128);
    const auto c = CausticNetwork(p, 12).render(0.7, 128);
    EXPECT_EQ(a.line.values, b.line.values);
    EXPECT_EQ(a.corner.values, b.corner.values);
    EXPECT_EQ(a.cellId.values, b.cellId.values);
    EXPECT_NE(a.line.values, c.line.values);
    ScatterParams sp;
    SkyParams sky;
    EXPECT_EQ(renderScatter(sp, sky, 1, 0.7, 96, 54).pixels,
              renderScatter(sp, sky, 1, 0.7, 96, 54).pixels);
    EXPECT_NE(renderScatter(sp, sky, 1, 0.7, 96, 54).pixels,
              renderScatter(sp, sky, 2, 0.7, 96, 54).pixels);
}

TEST_F(TestCaustics, LoopRepeatsExactly) {
    CausticTextureParams p;
    p.cells = 30;
    p.loopPeriod = 2.0;
    CausticNetwork net(p, 3);
    for (std::size_t v = 0; v < net.diagram().vertices.size(); ++v) {
        const double n = 2.0 / net.vertexPeriod(static_cast<int>(v));
        EXPECT_NEAR(n, std::round(n), 1e-9);  // every period divides the loop
    }
    EXPECT_EQ(net.render(0.5, 96).line.values, net.render(2.5, 96).line.values);
    EXPECT_NE(net.render(0.5, 96).line.values, net.render(1.5, 96).line.values);
    ScatterParams sp;
    sp.loopPeriod = 2.0;
    EXPECT_EQ(beamAngles(sp, 1, 0.5), beamAngles(sp, 1, 2.5));
    EXPECT_EQ(pulseFactor(sp, 0.5), pulseFactor(sp, 2.5));
    EXPECT_DOUBLE_EQ(loopPeriodOf(3.0, 2.0), 2.0);
    EXPECT_DOUBLE_EQ(loopPeriodOf(0.9, 2.0), 1.0);
}

TEST_F(TestCaustics, ScatterBeamsAndNearSunTriangle) {
    ScatterParams sp;
    sp.beams = 5;
    sp.spread = 40.0;
    sp.swayAmplitude = 0.0;
    sp.centralBeams = 3;
    SkyParams sky;
    const int w = 400, h = 300;
    const Image img = renderScatter(sp, sky, 1, 0.0, w, h);
    const auto angles = beamAngles(sp, 1, 0.0);
    ASSERT_EQ(angles.size(), 5u);
    const double sx = sky.sun.x * w, sy = sky.sun.y * h;
    const double kDeg = 3.141592653589793 / 180.0;
    // Below H1 along every skeletal line: a beam; just above H1, between H2 and H1: nothing.
    const double yBeam = (1.0 - sp.h1) * h + 20.0;
    const double yGap = 0.5 * ((1.0 - sp.h1) * h + (1.0 - sp.h2) * h);
    for (double a : angles) {
        const double xb = sx + (yBeam - sy) * std::tan(a * kDeg);
        if (xb < 0 || xb >= w) continue;
        EXPECT_GT(img.at(static_cast<int>(xb), static_cast<int>(yBeam), 3), 0.1f);
        const double xg = sx + (yGap - sy) * std::tan(a * kDeg);
        EXPECT_EQ(img.at(static_cast<int>(xg), static_cast<int>(yGap), 3), 0.0f);
    }
    // In the triangle: brighter on the central skeletal line than on the midline.
    const auto central = centralBeamIndices(angles, 3);
    ASSERT_EQ(central.size(), 3u);
    const double y = (1.0 - sp.h2) * h - 4.0;
    const double a1 = angles[static_cast<std::size_t>(central[1])] * kDeg;
    const double a0 = angles[static_cast<std::size_t>(central[0])] * kDeg;
    const int xs = static_cast<int>(sx + (y - sy) * std::tan(a1));
    const int xm = static_cast<int>(sx + (y - sy) * std::tan(0.5 * (a0 + a1)));
    EXPECT_GT(img.at(xs, static_cast<int>(y), 0), img.at(xm, static_cast<int>(y), 0) + 0.05f);
    // Nothing above the sun.
    for (int x = 0; x < w; ++x) EXPECT_EQ(img.at(x, 2, 3), 0.0f);
}

TEST_F(TestCaustics, CameraHelpersFollowUsdConventions) {
    Camera cam;
    cam.xform.translate = {0, -3, 0};
    cam.xform.rotateXYZ = rotateXYZLookAt({0, -3, 0}, {0, -3 + std::tan(0.3), -1});
    const glm::dvec3 centre = cameraRay(cam, 50, 50, 100, 100);
    EXPECT_NEAR(std::asin(centre.y), 0.3, 1e-6);
    EXPECT_NEAR(centre.x, 0.0, 1e-9);
    const glm::dvec3 d = glm::normalize(glm::dvec3(0.3, 0.8, -0.5));
    const glm::dvec3 z = rotationXYZ(rotateXYZLookingAlong(-d)) * glm::dvec3(0, 0, 1);
    EXPECT_NEAR(glm::length(z - d), 0.0, 1e-6);
}

TEST_F(TestCaustics, FastPathsGiveTheSameBytes) {
    // Band-by-band texture == whole masks, at a size that is not a power of two.
    CausticTextureParams p;
    p.cells = 40;
    const CausticNetwork net(p, 7);
    const int res = 200;
    const CausticTexture tex = net.render(0.4, res);
    CoverageImage line(res, res), corner(res, res), ids(res, res);
    int bands = 0;
    net.renderBands(0.4, res, [&](int row0, int row1, const float* l, const float* c,
                                  const float* id) {
        const std::size_t at = static_cast<std::size_t>(row0) * res;
        const std::size_t n = static_cast<std::size_t>(row1 - row0) * res;
        std::copy(l, l + n, line.values.begin() + at);
        std::copy(c, c + n, corner.values.begin() + at);
        std::copy(id, id + n, ids.values.begin() + at);
        ++bands;
    });
    EXPECT_GT(bands, 1);
    EXPECT_EQ(line.values, tex.line.values);
    EXPECT_EQ(corner.values, tex.corner.values);
    EXPECT_EQ(ids.values, tex.cellId.values);

    // Mips read in place from an interleaved channel, scaled == mips of the scaled copy.
    for (const int size : {128, 100}) {
        CausticTexture t = net.render(0.0, size);
        std::vector<float> interleaved(t.line.values.size() * 3, 7.0f);
        CoverageImage scaled(size, size);
        for (std::size_t i = 0; i < t.line.values.size(); ++i) {
            interleaved[i * 3 + 1] = t.line.values[i];
            scaled.values[i] = t.line.values[i] * 0.5f;
        }
        const TextureMips copied(scaled);
        const TextureMips inPlace(interleaved.data() + 1, size, size, 3, 0.5f);
        const TextureMips layout = TextureMips::layout(size, size);
        ASSERT_EQ(copied.levels(), inPlace.levels());
        for (int k = 0; k < 500; ++k) {
            const double x = -300.0 + 1.37 * k * k / 7.0, y = 5000.0 - 3.11 * k;
            const double lod = std::fmod(0.013 * k, 9.0) - 0.5;
            const float s = copied.sample(x, y, lod);
            EXPECT_EQ(s, inPlace.sample(x, y, lod));
            EXPECT_EQ(s, inPlace.fetch(layout.lookup(x, y, lod)));
        }
    }

    // The cached view with ScatI drawn band by band == the direct composite.
    Camera cam;
    cam.xform.translate = {0.0, -3.0, 4.0};
    cam.xform.rotateXYZ = rotateXYZLookAt({0.0, -3.0, 4.0}, {0.0, -1.2, -6.0});
    cam.focalLength = 18.0f;
    const UnderwaterLook look;
    SkyParams sky;
    ScatterParams sp;
    const int w = 160, h = 90;
    const auto bg = std::make_shared<const Image>(renderBackground(sky, w, h));
    const TextureMips mips(tex.line);
    const Image direct =
        renderUnderwater(cam, look, mips, *bg, renderScatter(sp, sky, 3, 1.5, w, h));
    const UnderwaterView view(cam, look, mips.width(), mips.height(), bg);
    EXPECT_TRUE(view.matches(cam, res, res, *bg));
    const ScatterPlan plan(sp, sky, 3, 1.5, w, h);
    EXPECT_EQ(view.render(mips, &plan).pixels, direct.pixels);
    EXPECT_EQ(renderScatter(sp, sky, 3, 1.5, w, h).pixels.size(),
              static_cast<std::size_t>(w * h * 4));
}

// ---------------------------------------------------------------------------------------------
// Reusable frame buffers: TextureMips::beginLevels/finishLevels, UnderwaterView::renderInto,
// renderScatterInto, and ScatI drawn span by span (underwater.h, scatter.h).
// ---------------------------------------------------------------------------------------------

TEST_F(TestCaustics, BeginFinishLevelsSampleAsTheConstructor) {
    TextureMips reused;
    for (const auto& size : std::vector<std::pair<int, int>>{
             {128, 128}, {100, 100}, {64, 16}, {1, 8}, {128, 128}}) {
        const int w = size.first, h = size.second;
        CoverageImage base(w, h);
        for (std::size_t i = 0; i < base.values.size(); ++i)
            base.values[i] = static_cast<float>((i * 7919u + w) % 1000u) / 999.0f;
        const TextureMips built(base);
        float* level0 = reused.beginLevels(w, h);
        ASSERT_NE(level0, nullptr);
        std::copy(base.values.begin(), base.values.end(), level0);
        reused.finishLevels();
        ASSERT_EQ(reused.levels(), built.levels());
        for (int k = 0; k < 400; ++k) {
            const double x = -300.0 + 1.37 * k * k / 7.0, y = 5000.0 - 3.11 * k;
            const double lod = std::fmod(0.013 * k, 9.0) - 0.5;
            ASSERT_EQ(reused.sample(x, y, lod), built.sample(x, y, lod)) << w << "x" << h;
        }
        // The float fast path agrees to well below what the eye sees.
        for (int k = 0; k < 400; ++k) {
            const double x = std::fmod(0.731 * k * k, double(w)), y = std::fmod(3.3 * k, double(h));
            const double lod = std::fmod(0.017 * k, double(built.levels() - 1));
            EXPECT_NEAR(built.sampleWrapped(static_cast<float>(x), static_cast<float>(y),
                                            static_cast<float>(lod)),
                        built.sample(x, y, lod), 2e-4);
        }
    }
    // The same size again: the same storage.
    float* a = reused.beginLevels(128, 128);
    EXPECT_EQ(reused.beginLevels(128, 128), a);
    EXPECT_EQ(reused.beginLevels(0, 0), nullptr);
    EXPECT_TRUE(reused.empty());
}

TEST_F(TestCaustics, RenderIntoADirtyImageGivesTheSameBytes) {
    CausticTextureParams p;
    p.cells = 40;
    const CausticTexture tex = CausticNetwork(p, 7).render(0.4, 128);
    Camera cam;
    cam.xform.translate = {0.0, -3.0, 4.0};
    cam.xform.rotateXYZ = rotateXYZLookAt({0.0, -3.0, 4.0}, {0.0, -1.2, -6.0});
    cam.focalLength = 18.0f;
    SkyParams sky;
    ScatterParams sp;
    const int w = 160, h = 90;
    const auto bg = std::make_shared<const Image>(renderBackground(sky, w, h));
    TextureMips mips;
    float* level0 = mips.beginLevels(tex.line.width, tex.line.height);
    std::copy(tex.line.values.begin(), tex.line.values.end(), level0);
    mips.finishLevels();
    const UnderwaterView view(cam, UnderwaterLook(), mips.width(), mips.height(), bg);
    const ScatterPlan plan(sp, sky, 3, 1.5, w, h);
    const Image fresh = view.render(mips, &plan);
    // The band-by-band full ScatI gives the same composite as the row-by-row plan, and so
    // does a 5-channel one (blended by the scalar loop only: the vector path's bytes).
    const Image full = renderScatter(sp, sky, 3, 1.5, w, h);
    EXPECT_EQ(view.render(mips, full).pixels, fresh.pixels);
    Image five(w, h, {"R", "G", "B", "A", "Z"});
    for (std::size_t i = 0; i < static_cast<std::size_t>(w) * h; ++i)
        std::copy(&full.pixels[i * 4], &full.pixels[i * 4] + 4, &five.pixels[i * 5]);
    EXPECT_EQ(view.render(mips, five).pixels, fresh.pixels);

    Image dirty = Image(w, h, {"R", "G", "B", "A"}, std::nanf(""));
    const float* storage = dirty.pixels.data();
    view.renderInto(dirty, mips, &plan);
    EXPECT_EQ(dirty.pixels.data(), storage);  // reused, not reallocated
    EXPECT_EQ(dirty.pixels, fresh.pixels);
    Image wrong = Image(7, 3, {"R", "G", "B", "A"}, 2.0f);
    view.renderInto(wrong, mips, &plan);
    EXPECT_EQ(wrong.width, w);
    EXPECT_EQ(wrong.pixels, fresh.pixels);

    Image scatter = Image(w, h, {"R", "G", "B", "A"}, -5.0f);
    storage = scatter.pixels.data();
    renderScatterInto(scatter, sp, sky, 3, 1.5, w, h);
    EXPECT_EQ(scatter.pixels.data(), storage);
    EXPECT_EQ(scatter.pixels, renderScatter(sp, sky, 3, 1.5, w, h).pixels);
    std::vector<float> bands(static_cast<std::size_t>(w) * h * 4, 9.0f);
    for (int b = 0; b < plan.bandCount(); ++b)
        plan.renderBand(b, &bands[static_cast<std::size_t>(b) * plan.bandHeight() * w * 4]);
    EXPECT_EQ(bands, scatter.pixels);
}

TEST_F(TestCaustics, ScatterSpansCoverAsThePolygonRasteriser) {
    // ScatI's alpha is the rasteriser's coverage of the beam quadrilaterals (times the beam's
    // alpha on that row) and of the near-sun triangle (times its alpha), to the bit.
    ScatterParams sp;
    sp.beams = 9;
    sp.spread = 70.0;  // beams leaving the image at the sides
    sp.pulseAmount = 0.0;
    SkyParams sky;
    sky.sun = {0.43, 0.2};
    const int w = 301, h = 170;
    const double time = 0.9;
    const auto angles = beamAngles(sp, 5, time);
    const double kDeg = 3.141592653589793 / 180.0;
    const double sx = sky.sun.x * w, sy = sky.sun.y * h;
    auto xAt = [&](double a, double y) { return sx + (y - sy) * std::tan(a); };
    const double y1 = (1.0 - sp.h1) * h, y2 = (1.0 - sp.h2) * h, half = sp.beamWidth * kDeg;
    RasterOptions opt;
    opt.bandHeight = 16;
    Rasterizer beams(w, h, opt), tri(w, h, opt);
    for (double a : angles) {
        const double l = a * kDeg - half, r = a * kDeg + half, yb = h + 2.0;
        beams.addPolygon(std::vector<glm::dvec2>{
            {xAt(l, y1), y1}, {xAt(r, y1), y1}, {xAt(r, yb), yb}, {xAt(l, yb), yb}});
    }
    const auto central = centralBeamIndices(angles, sp.centralBeams);
    const double left = angles[static_cast<std::size_t>(central.front())] * kDeg - half;
    const double right = angles[static_cast<std::size_t>(central.back())] * kDeg + half;
    tri.addPolygon(std::vector<glm::dvec2>{{sx, sy}, {xAt(right, y2), y2}, {xAt(left, y2), y2}});
    CoverageImage beamCov, triCov;
    beams.render(beamCov);
    tri.render(triCov);

    ScatterParams beamsOnly = sp;
    beamsOnly.nearOpacity = 0.0;
    const Image a = renderScatter(beamsOnly, sky, 5, time, w, h);
    ScatterParams triOnly = sp;
    triOnly.beamOpacity = 0.0;
    const Image b = renderScatter(triOnly, sky, 5, time, w, h);
    int inBeams = 0, inTriangle = 0;
    for (int y = 0; y < h; ++y) {
        const float fade = static_cast<float>(
            std::clamp(1.0 - sp.beamFade * (y + 0.5 - y1) / std::max(h - y1, 1.0), 0.0, 1.0));
        const float beamAlpha = static_cast<float>(sp.beamOpacity) * fade;
        for (int x = 0; x < w; ++x) {
            ASSERT_EQ(a.at(x, y, 3), beamCov.at(x, y) * beamAlpha) << x << " " << y;
            ASSERT_EQ(b.at(x, y, 3), triCov.at(x, y) * static_cast<float>(sp.nearOpacity))
                << x << " " << y;
            inBeams += beamCov.at(x, y) > 0.0f ? 1 : 0;
            inTriangle += triCov.at(x, y) > 0.0f ? 1 : 0;
        }
    }
    EXPECT_GT(inBeams, 1000);
    EXPECT_GT(inTriangle, 1000);
}
