// The foamy wake (paper section 5): the model's closed forms and the built plugin's purity.
#include "TestEffects.h"

#include "core/foam/foam.h"
#include "core/scene/path_motion.h"
#include "core/wake/wake.h"

#include <tbb/global_control.h>

#include <glm/geometric.hpp>

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

using namespace celwater;
using namespace celwater::test;

namespace {

constexpr double kPi = 3.14159265358979323846;

/// The paper's trapezoid behind a 30 m ship with an 8 m stern, on a straight path along +X.
wake::WakeSettings paperSettings() {
    wake::WakeSettings s;
    s.shipLength = 30.0;
    s.sternWidth = 8.0;
    s.region = {{-15.0, 4.8}, {-30.0, 6.4}, {-30.0, -6.4}, {-15.0, -4.8}};
    s.raise = 0.5;
    s.shipb = {{15, 0}, {11, 2.6}, {4, 3.9}, {-6, 3.9}, {-13, 3.5}, {-15, 2.2},
               {-15, -2.2}, {-13, -3.5}, {-6, -3.9}, {4, -3.9}, {11, -2.6}};
    s.shipbHeight = 0.35;
    s.shipbRadius = 3.0;
    s.cells = 60;
    s.seed = 5;
    return s;
}

wake::WakeModel straightWake(wake::WakeSettings s = paperSettings()) {
    return wake::WakeModel(s, PathMotion({{0.0, 0.0}, {1000.0, 0.0}}, 6.0, 100.0, 0.0));
}

}  // namespace

TEST(TestWake, RaiseInWakeRIsHOfEq4MappedOntoTheTrapezoid) {
    wake::WakeModel w = straightWake();
    const PathPose pose = w.ship().pose(0.0);  // ship at x = 100 heading +X
    // Depth d behind the stern, lateral fraction u across the trapezoid's width there.
    for (double v : {0.0, 0.1, 0.25, 0.39, 0.45, 0.8}) {
        for (double u : {0.05, 0.2, 0.5, 0.81, 0.95}) {
            const double d = v * 15.0;
            const double half = 0.5 * (9.6 + (12.8 - 9.6) * v);
            const glm::dvec2 local(-15.0 - d, -half + u * 2.0 * half);
            // Far enough from ShipB for its raise to be 0 (except right at the stern).
            if (v < 0.2) continue;
            const double expected = 0.5 * foam::w1(u) * foam::w2(v);
            EXPECT_NEAR(w.raise(pose, pose.toWorld(local), 0.0), expected, 1e-9)
                << "u " << u << " v " << v;
        }
    }
    // w2 is 0 beyond v = 0.4: no raise in the back of WakeR.
    EXPECT_EQ(w.raise(pose, pose.toWorld({-15.0 - 0.5 * 15.0, 0.0}), 0.0), 0.0);
}

TEST(TestWake, DeltaHFallsAsACosineFromTheCurveToZeroAtR) {
    wake::WakeSettings s = paperSettings();
    s.raise = 0.0;  // ShipB alone
    wake::WakeModel w = straightWake(s);
    const PathPose pose = w.ship().pose(0.0);
    // ShipB as the model makes it (a closed Catmull-Rom spline, counter-clockwise): walk out
    // along the outward normal from points of its side where H_m is well above 0.
    const CardinalSpline shipb(s.shipb, 0.0, true);
    int checked = 0;
    for (const SplineSample& c : shipb.sampleByArcLength(40)) {
        if (std::abs(c.point.x) > 8.0) continue;  // the straight sides: one closest point
        const glm::dvec2 out(c.tangent.y, -c.tangent.x);
        const double at0 = w.raise(pose, pose.toWorld(c.point + 1e-4 * out), 0.0);
        EXPECT_LE(at0, 0.35 + 1e-9);  // H_m <= 1
        if (at0 < 0.1) continue;
        for (double d : {0.5, 1.0, 1.5, 2.5, 2.9}) {
            const double h = w.raise(pose, pose.toWorld(c.point + d * out), 0.0);
            EXPECT_NEAR(h, at0 * std::cos(0.5 * kPi * d / 3.0), 0.01 * 0.35) << d;
        }
        EXPECT_EQ(w.raise(pose, pose.toWorld(c.point + 3.001 * out), 0.0), 0.0);
        // Inside the hull the water is not raised (the ship covers it).
        EXPECT_EQ(w.raise(pose, pose.toWorld(c.point - 0.5 * out), 0.0), 0.0);
        ++checked;
    }
    EXPECT_GE(checked, 3);
}

TEST(TestWake, NothingIsRaisedFarFromTheShip) {
    wake::WakeSettings s = paperSettings();
    s.kelvinAmplitude = 0.3;
    wake::WakeModel w = straightWake(s);
    const PathPose pose = w.ship().pose(0.0);
    glm::dvec2 lo, hi;
    w.raiseBounds(lo, hi);
    for (glm::dvec2 local : {glm::dvec2(hi.x + 1.0, 0.0), glm::dvec2(0.0, hi.y + 1.0),
                             glm::dvec2(lo.x - 1.0, 3.0), glm::dvec2(0.0, 6.0 * 30.0)})
        EXPECT_EQ(w.raise(pose, pose.toWorld(local), 0.0), 0.0);
    // The Kelvin arms, on: raised along the 19.47 degree line behind the bow.
    const double a = std::asin(1.0 / 3.0);
    const glm::dvec2 onArm = glm::dvec2(15.0, 0.0) + 20.0 * glm::dvec2(-std::cos(a), std::sin(a));
    EXPECT_GT(w.raise(pose, pose.toWorld(onArm), 0.0), 0.1);
}

TEST(TestWake, HolesGrowMonotonicallyWithDepthAndSitesStayInTheRegion) {
    wake::WakeModel w = straightWake();
    for (double t : {0.0, 1.7, 13.25}) {
        std::vector<wake::WakeSite> sites = w.sites(t);
        ASSERT_GT(sites.size(), 60u);
        std::sort(sites.begin(), sites.end(),
                  [](const wake::WakeSite& a, const wake::WakeSite& b) { return a.depth < b.depth; });
        const PathPose pose = w.ship().pose(t);
        int inRegion = 0;
        for (std::size_t i = 0; i < sites.size(); ++i) {
            if (i > 0) EXPECT_GE(sites[i].u, sites[i - 1].u);
            EXPECT_GE(sites[i].u, 0.0);
            EXPECT_LE(sites[i].u, 1.0);
            const glm::dvec2 local = pose.toLocal(sites[i].world);
            const wake::Extent e = w.extentAt(sites[i].depth);
            EXPECT_NEAR(local.x, -15.0 - sites[i].depth, 1e-6);
            EXPECT_GE(local.y, e.lo - 1e-9);
            EXPECT_LE(local.y, e.hi + 1e-9);
            if (sites[i].depth <= 15.0) ++inRegion;
        }
        // About `cells` sites live in WakeR at a time (births are jittered).
        EXPECT_NEAR(inRegion, 60, 12);
    }
    // The hole area of eq. 3 grows with u, so with depth.
    const foam::Ring cell{{0, 0}, {4, 0}, {5, 3}, {2, 5}, {-1, 3}};
    double last = -1.0;
    for (double u = 0.0; u <= 1.0; u += 0.1) {
        const double area = std::abs(foam::signedArea(foam::holeOutline(cell, {2, 2}, u, 0.0, 0.05)));
        EXPECT_GT(area, last);
        last = area;
    }
}

TEST(TestWake, FoamCellsLieInsideWakeR) {
    wake::WakeSettings s = paperSettings();
    s.formWidth = 0.0;
    s.ripples = 0;
    s.mapSize = 60.0;
    wake::WakeModel w = straightWake(s);
    Image map;
    const int r = 512;
    w.renderMap(3.0, r, glm::vec3(1.0f), {}, map);
    const int holes = map.channelIndex("holes");
    ASSERT_GE(holes, 0);
    const double pixel = s.mapSize / r;
    int inside = 0;
    for (int y = 0; y < r; ++y)
        for (int x = 0; x < r; ++x) {
            if (map.at(x, y, holes) <= 0.0f) continue;
            const glm::dvec2 p = w.mapToShip(x + 0.5, y + 0.5, r);
            const double d = -15.0 - p.x;
            ASSERT_GE(d, -pixel) << "foam ahead of the stern at " << x << "," << y;
            const wake::Extent e = w.extentAt(std::max(0.0, d));
            ASSERT_GE(p.y, e.lo - pixel) << x << "," << y;
            ASSERT_LE(p.y, e.hi + pixel) << x << "," << y;
            if (d <= 15.0) ++inside;
        }
    EXPECT_GT(inside, 1000);  // the wake is there at all
}

TEST(TestWake, MapPlacementTakesTheMeshStOntoTheMap) {
    wake::WakeModel w = straightWake();
    const PathMotion turning({{0, 0}, {50, 20}, {80, 90}}, 6.0, 10.0, 0.0);
    wake::WakeModel curved(paperSettings(), turning);
    for (const wake::WakeModel* m : {&w, &curved}) {
        const PathPose pose = m->ship().pose(4.0);
        const double patch = 200.0;
        const Transform2d t = m->placement(pose, patch);
        for (glm::dvec2 local : {glm::dvec2(0, 0), glm::dvec2(15, 2), glm::dvec2(-40, -7)}) {
            const glm::dvec2 world = pose.toWorld(local);
            const glm::dvec2 st = world / patch + 0.5;
            const double a = t.rotation * kPi / 180.0;
            const glm::dvec2 sc(st.x * t.scale.x, st.y * t.scale.y);
            const glm::dvec2 uv(std::cos(a) * sc.x - std::sin(a) * sc.y + t.translation.x,
                                std::sin(a) * sc.x + std::cos(a) * sc.y + t.translation.y);
            const glm::dvec2 px = m->shipToMap(local, 1000);
            EXPECT_NEAR(uv.x, px.x / 1000.0, 1e-5);
            EXPECT_NEAR(uv.y, 1.0 - px.y / 1000.0, 1e-5);
        }
    }
}

TEST(TestWake, ATurningPathLeavesATrailThatFollowsIt) {
    // A right-angle turn: sites sit on the path they were born on, never folded across it.
    const PathMotion turning({{0, 0}, {60, 0}, {60, 60}}, 6.0, 0.0, 0.0);
    wake::WakeModel w(paperSettings(), turning);
    const double t = 16.0;  // the ship is past the corner
    for (const wake::WakeSite& s : w.sites(t)) {
        const double sAlong = turning.arcLengthAt(t) - 15.0 - s.depth;
        const PathPose on = turning.poseAt(sAlong);
        const wake::Extent e = w.extentAt(s.depth);
        const double across = glm::dot(s.world - on.position, on.side());
        EXPECT_NEAR(glm::dot(s.world - on.position, on.forward), 0.0, 1e-6);
        EXPECT_GE(across, e.lo - 1e-6);
        EXPECT_LE(across, e.hi + 1e-6);
    }
}

TEST(TestWake, AFrameAloneEqualsTheFrameInARunWithOneOrTwoThreads) {
    const std::vector<std::string> small{"params.ocean.grid=64", "output.resolution=128",
                                         "output.render_resolution=[96,54]",
                                         "params.mesh.margin=10"};
    FrameData alone, inRun, twoThreads;
    {
        Loaded l = load("wake.json", small);
        l.effect = l.plugin->create(l.context);
        alone = l.effect->evaluate(1030.0);
    }
    {
        tbb::global_control one(tbb::global_control::max_allowed_parallelism, 1);
        Loaded l = load("wake.json", small);
        l.effect = l.plugin->create(l.context);
        for (double f : {1001.0, 1029.0, 1072.0}) (void)l.effect->evaluate(f);
        inRun = l.effect->evaluate(1030.0);
    }
    {
        tbb::global_control two(tbb::global_control::max_allowed_parallelism, 2);
        Loaded l = load("wake.json", small);
        l.effect = l.plugin->create(l.context);
        twoThreads = l.effect->evaluate(1030.0);
    }
    expectSameFrame(alone, inRun);
    expectSameFrame(alone, twoThreads);
    ASSERT_FALSE(alone.props.empty());
    EXPECT_EQ(alone.props[0].path, "Ship");
}

TEST(TestWake, BadParametersNameTheirField) {
    auto create = [](const std::vector<std::string>& overrides) {
        std::vector<std::string> all{"params.ocean.grid=64", "output.resolution=64"};
        all.insert(all.end(), overrides.begin(), overrides.end());
        Loaded l = load("wake.json", all);
        l.effect = l.plugin->create(l.context);
    };
    auto message = [&](const std::vector<std::string>& overrides) {
        try {
            create(overrides);
        } catch (const std::exception& e) {
            return std::string(e.what());
        }
        return std::string();
    };
    EXPECT_NE(message({"params.ship.path=[[1,1],[1,1]]"}).find("params.ship.path"), std::string::npos);
    EXPECT_NE(message({"params.wake.polygon=[[0,0],[1,1]]"}).find("params.wake.polygon"),
              std::string::npos);
    EXPECT_NE(message({"params.camera.target=[-50,20,-12]", "params.camera.position=[-50,20,-12]"})
                  .find("params.camera.target"),
              std::string::npos);
}
