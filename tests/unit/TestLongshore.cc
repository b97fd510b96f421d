// Longshore currents (paper section 6): the closed-form model and the built effect.
#include "core/foam/foam.h"
#include "core/longshore/maps.h"
#include "core/longshore/swash.h"
#include "TestEffects.h"

#include <glm/geometric.hpp>
#include <gtest/gtest.h>
#include <tbb/global_control.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

using namespace celwater;
using namespace celwater::longshore;

namespace {

/// A straight shore along +X (beach at z > 0): shore space (s, w) is world (x + 20, z).
SwashSettings straightShore() {
    SwashSettings s;
    s.shore = {{-20.0, 0.0}, {20.0, 0.0}};
    s.limit = 5.0;
    s.trigger = 10.0;
    s.speed = 3.0;
    s.spacing = 9.0;
    s.waves = 2;
    s.widthStart = 1.2;
    s.widthEnd = 3.0;
    s.cellSize = 0.5;
    return s;
}

double maxFront(const Swash& swash, const WaveState& w) {
    double m = -1e300;
    for (int i = 0; i <= 2000; ++i) m = std::max(m, swash.front(w, swash.shore().length() * i / 2000));
    return m;
}

}  // namespace

TEST(TestLongshore, PeakHeightEq7) {
    EXPECT_DOUBLE_EQ(foam::peakHeight(0.0), 0.0);
    EXPECT_NEAR(foam::peakHeight(0.35), 0.5, 1e-12);
    EXPECT_NEAR(foam::peakHeight(0.7), 1.0, 1e-12);
    EXPECT_NEAR(foam::peakHeight(0.85), 0.5, 1e-12);
    EXPECT_NEAR(foam::peakHeight(1.0), 0.0, 1e-12);
    // The wave's peak on C_f follows it with u = 0 at the trigger, 1 at the limit.
    const Swash swash(straightShore(), 3);
    const double h = swash.settings().height;
    const double t0 = swash.triggerTime(4);
    const double expected[] = {0.0, 0.5, 1.0, 0.5};
    const double us[] = {0.0, 0.35, 0.7, 0.85};
    for (int i = 0; i < 4; ++i) {
        const WaveState w = swash.wave(4, t0 + us[i] * swash.incomingTime());
        EXPECT_NEAR(w.u, us[i], 1e-12);
        EXPECT_NEAR(w.peak, h * expected[i], 1e-9) << "u = " << us[i];
        EXPECT_NEAR(w.crest, -10.0 + us[i] * 15.0, 1e-9) << "u is the position from trigger to limit";
    }
    EXPECT_NEAR(swash.wave(4, t0 + swash.incomingTime()).peak, 0.0, 1e-12) << "u = 1: broken";
}

TEST(TestLongshore, HoleSizeGrowsFromFrontToBack) {
    const Swash swash(straightShore(), 3);
    const double t0 = swash.triggerTime(2);
    for (double tau : {0.5, 2.0, 4.9, 5.5, 7.0}) {
        const WaveState w = swash.wave(2, t0 + tau);
        double last = -1.0;
        for (int i = 0; i <= 20; ++i) {
            const double u = swash.holeSize(w, i / 20.0);
            EXPECT_GT(u, last) << "tau " << tau << " v " << i / 20.0;
            last = u;
        }
    }
    // In time, at one place in the band: growing while incoming, further in the backwash.
    double last = -1.0;
    for (double tau = 0.0; tau < swash.lifeTime(); tau += 0.25) {
        const double u = swash.holeSize(swash.wave(2, t0 + tau), 0.5);
        EXPECT_GE(u, last) << tau;
        last = u;
    }
    // The drawn foam: denser next to C_f than next to C_b.
    const WaveState w = swash.wave(2, t0 + 0.8 * swash.incomingTime());
    const WorldRect rect{{-20.0, -14.0}, {20.0, 6.0}};
    Image img;
    renderWaterFoam(swash, {w}, rect, 512, glm::vec3(1.0f), img);
    double nearFront = 0.0, nearBack = 0.0;
    int nf = 0, nb = 0;
    for (int x = 0; x < 512; ++x) {
        const double s = (x + 0.5) / 512 * 40.0;
        const double f = swash.front(w, s);
        for (int q = 0; q < 2; ++q) {
            const double z = f - (q == 0 ? 0.15 : 0.85) * w.width;
            const int y = static_cast<int>((6.0 - z) / 20.0 * 512);
            const float v = img.at(x, y, img.channelIndex("foam"));
            (q == 0 ? nearFront : nearBack) += v;
            ++(q == 0 ? nf : nb);
        }
    }
    EXPECT_GT(nearFront / nf, nearBack / nb + 0.1) << "holes get larger towards C_b";
    EXPECT_GT(nearFront / nf, 0.4);
}

TEST(TestLongshore, FrontStopsAtTheLimitAndTheBackwashMovesSeaward) {
    const Swash swash(straightShore(), 5);
    const double limit = swash.settings().limit;
    const double t0 = swash.triggerTime(7);
    double last = -1e300;
    for (double tau = 0.0; tau <= swash.incomingTime() + 1e-9; tau += 0.1) {
        const WaveState w = swash.wave(7, t0 + tau);
        EXPECT_TRUE(w.incoming || tau >= swash.incomingTime() - 1e-9);
        const double m = maxFront(swash, w);
        EXPECT_LE(m, limit + 1e-9) << "no point of C_f passes the limit, tau " << tau;
        EXPECT_GE(w.crest, last) << "incoming: towards the beach";
        last = w.crest;
    }
    const WaveState stop = swash.wave(7, t0 + swash.incomingTime());
    EXPECT_FALSE(stop.incoming);
    EXPECT_NEAR(stop.crest, limit, 1e-9) << "the crests reach the limit when the wave stops";
    // The highest lobe reaches within A (1 − its unit amplitude) of the limit.
    EXPECT_GT(maxFront(swash, stop), limit - 0.2 * swash.settings().amplitude);
    // Backwash: every point of both curves moves back out to sea.
    const double length = swash.shore().length();
    WaveState prev = stop;
    for (double tau = swash.incomingTime() + 0.2; tau < swash.lifeTime(); tau += 0.2) {
        const WaveState w = swash.wave(7, t0 + tau);
        EXPECT_FALSE(w.incoming);
        for (int i = 0; i <= 50; ++i) {
            const double s = length * i / 50;
            EXPECT_LT(swash.front(w, s), swash.front(prev, s)) << tau;
            EXPECT_LT(swash.front(w, s) - w.width, swash.front(prev, s) - prev.width);
        }
        prev = w;
    }
}

TEST(TestLongshore, SucceedingWavesKeepTheirSpacing) {
    const Swash swash(straightShore(), 5);
    const double spacing = swash.settings().spacing;
    for (std::int64_t set : {0, 3, -2}) {
        const std::int64_t k = set * 2;
        const double t1 = swash.triggerTime(k + 1);
        EXPECT_NEAR(t1 - swash.triggerTime(k), spacing / swash.settings().speed, 1e-9);
        for (double dt = 0.0; dt < swash.incomingTime() - (t1 - swash.triggerTime(k)); dt += 0.3) {
            const WaveState a = swash.wave(k, t1 + dt), b = swash.wave(k + 1, t1 + dt);
            ASSERT_TRUE(a.incoming && b.incoming);
            EXPECT_NEAR(a.crest - b.crest, spacing, 1e-9);
        }
        // Both in flight at once, and a set starts after the last one has washed back.
        EXPECT_EQ(swash.wavesInFlight(t1 + 0.1).size(), 2u);
        EXPECT_GE(swash.triggerTime(k + 2), t1 + swash.lifeTime() - 1e-9);
    }
}

TEST(TestLongshore, WetSandDriesAfterTheBackwash) {
    const Swash swash(straightShore(), 5);
    // The last wave of a set: no other wave comes up the beach while it dries.
    const double t0 = swash.triggerTime(1);
    const double s = 13.0;
    const WaveState stop = swash.wave(1, t0 + swash.incomingTime());
    const double w = 0.5 * swash.stopFront(stop, s);
    const double leave = swash.leaveTime(stop, s, w);
    ASSERT_GT(leave, t0 + swash.incomingTime());
    auto wet = [&](double t) { return swash.wetness(s, w, t, swash.wavesSince(t, swash.dryHorizon())); };
    EXPECT_DOUBLE_EQ(wet(leave - 0.05), 1.0);
    EXPECT_LT(wet(leave + 1.0), 1.0);
    EXPECT_GT(wet(leave + 1.0), wet(leave + 2.0)) << "drying";
    EXPECT_NEAR(wet(leave + 1.0), std::exp(-1.0 / swash.settings().dryTime), 1e-9);
    // The beach map's wet mask is the same closed form.
    const BeachGrid grid(swash.shore(), -5.0, 15.0, 200, 1);
    const double t = leave + 1.0;
    Image beach;
    renderBeach(swash, swash.wavesSince(t, swash.dryHorizon()), t, grid, BeachLook{}, Image(),
                WorldRect{}, beach);
    const int x = static_cast<int>(s / swash.shore().length() * 200);
    for (int y = 0; y < 200; y += 7) {
        const double expected = swash.wetness(grid.s(x), grid.w(y), t,
                                              swash.wavesSince(t, swash.dryHorizon()));
        EXPECT_NEAR(beach.at(x, y, 4), expected, 1e-5) << y;
    }
}

TEST(TestLongshore, MapsAreThePureFunctionOfTimeWhateverCameBeforeAndTheThreads) {
    const WorldRect rect{{-20.0, -16.0}, {20.0, 6.0}};
    auto draw = [&](const Swash& swash, double t, int threads) {
        tbb::global_control c(tbb::global_control::max_allowed_parallelism, threads);
        Image foamImg, beach;
        renderWaterFoam(swash, swash.wavesInFlight(t), rect, 256, glm::vec3(1.0f), foamImg);
        const BeachGrid grid(swash.shore(), -5.0, 15.0, 256, 9);
        renderBeach(swash, swash.wavesSince(t, swash.dryHorizon()), t, grid, BeachLook{}, foamImg,
                    rect, beach);
        foamImg.pixels.insert(foamImg.pixels.end(), beach.pixels.begin(), beach.pixels.end());
        return foamImg.pixels;
    };
    const double t = 13.1;
    const Swash alone(straightShore(), 21);
    const std::vector<float> a = draw(alone, t, 2);
    const Swash run(straightShore(), 21);
    for (double u = 0.0; u < t; u += 0.7) draw(run, u, 2);  // a full run before it
    EXPECT_TRUE(draw(run, t, 2) == a);
    EXPECT_TRUE(draw(alone, t, 1) == a) << "1 and 2 threads give the same bytes";
    float sum = 0.0f;
    for (float v : a) sum += v;
    EXPECT_GT(sum, 0.0f);
}

// ---- the built effect ----

using celwater::test::expectSameFrame;
using celwater::test::Loaded;

namespace {

/// The longshore example with `overrides`, loaded as the CLI loads it (TestEffects.h).
Loaded load(const std::vector<std::string>& overrides) {
    return celwater::test::load("longshore.json", overrides);
}

const std::vector<std::string> kSmall = {"output.resolution=128", "output.render_resolution=[96,54]",
                                         "params.water.mesh_spacing=1", "params.water.voxel_size=0.5",
                                         "params.water.sea_extent=10", "params.look.map_resolution=64"};

}  // namespace

TEST(TestLongshore, EffectFrameAloneEqualsTheFrameInAFullRunWithOneOrTwoThreads) {
    Loaded l = load(kSmall);
    FrameData alone;
    {
        tbb::global_control c(tbb::global_control::max_allowed_parallelism, 1);
        auto effect = l.plugin->create(l.context);
        alone = effect->evaluate(200.0);
        effect->render(alone, l.settings);
    }
    tbb::global_control c(tbb::global_control::max_allowed_parallelism, 2);
    auto effect = l.plugin->create(l.context);
    FrameData data;
    for (int f = 150; f <= 200; f += 5) effect->evaluateInto(f, data);
    effect->render(data, l.settings);
    expectSameFrame(alone, data);
    ASSERT_EQ(data.meshes.size(), 2u);
    EXPECT_EQ(data.meshes[0].name, "Beach");
    // The land beyond the beach, to the horizon (core/geometry/far_field.h) and past both ends
    // of the shore, just under the beach where the two overlap.
    const SurfaceMesh& ground = data.meshes[1].mesh;
    EXPECT_EQ(data.meshes[1].name, "Ground");
    float reach = 0.0f, highest = -1e9f;
    for (const glm::vec3& p : ground.points) {
        reach = std::max({reach, std::abs(p.x), std::abs(p.z)});
        highest = std::max(highest, p.y);
    }
    EXPECT_GT(reach, 8000.0f);
    float beachTop = -1e9f;
    for (const glm::vec3& p : data.meshes[0].mesh.points) beachTop = std::max(beachTop, p.y);
    EXPECT_NEAR(highest, beachTop - 0.01f, 1e-3f);
    // So does the sea: the water mesh's far field.
    float sea = 0.0f;
    for (const glm::vec3& p : data.surface.points) sea = std::max({sea, std::abs(p.x), std::abs(p.z)});
    EXPECT_GT(sea, 8000.0f);
    ASSERT_EQ(data.layers.size(), 4u);
    EXPECT_EQ(data.layers[1].target, "Beach");
    EXPECT_FALSE(data.layers[0].repeat);
    // The sheet (the water's see-through in the stage) lies on the foam's map.
    EXPECT_EQ(data.layers[2].name, "sheet");
    EXPECT_EQ(data.layers[2].image.width, data.layers[0].image.width);
    EXPECT_TRUE(data.layers[2].placement.scale == data.layers[0].placement.scale &&
                data.layers[2].placement.translation == data.layers[0].placement.translation);
    EXPECT_EQ(data.layers[3].name, "sky");  // the dome's environment
}

TEST(TestLongshore, BadShoreIsAParamError) {
    std::string message;
    try {
        Loaded l = load({"params.shore=[[1,2],[1,2]]"});
        l.plugin->create(l.context);
    } catch (const std::exception& e) {
        message = e.what();
    }
    EXPECT_NE(message.find("params.shore"), std::string::npos) << message;
}

// A shore through 13 points of a half circle of radius 20 m, run counter-clockwise (it turns
// towards its left, the beach): it bends towards the beach with a radius of 19–20.5 m between
// its ends and more tightly in its end segments, where a cardinal spline's end tangents make an
// S (≈ 10 m one way, then ≈ 20 m the other way). Run the other way round, the sides swap. A
// straight shore bends nowhere.
TEST(TestLongshore, TightestBendsAreTheRadiusOfCurvatureOnTheInside) {
    std::vector<glm::dvec2> arc;
    for (int i = 0; i <= 12; ++i) {
        const double a = -0.5 * M_PI + M_PI * i / 12.0;
        arc.push_back(20.0 * glm::dvec2(std::cos(a), std::sin(a)));
    }
    auto nearAnEnd = [&](glm::dvec2 p) {
        return std::min(glm::length(p - arc.front()), glm::length(p - arc.back())) < 5.3;  // one segment
    };
    for (int turn = 0; turn < 2; ++turn) {
        const auto bends = Shore(arc, 0.0).tightestBends();
        const Shore::Bend& inside = bends[turn == 0 ? 0 : 1];
        const Shore::Bend& outside = bends[turn == 0 ? 1 : 0];
        EXPECT_NEAR(inside.radius, 10.0, 1.0) << "turn " << turn;
        EXPECT_NEAR(outside.radius, 20.4, 0.5) << "turn " << turn;
        EXPECT_TRUE(nearAnEnd(inside.at) && nearAnEnd(outside.at)) << "turn " << turn;
        std::reverse(arc.begin(), arc.end());
    }
    const auto straight = Shore({{-20.0, 0.0}, {20.0, 0.0}}, 0.0).tightestBends();
    EXPECT_GT(std::min(straight[0].radius, straight[1].radius), 1e6);
}
