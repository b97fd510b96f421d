// The shot renderer: closed-form cases (flat plane from above, horizon rows), clipping, layers,
// determinism across thread counts.
#include "core/render/shot.h"

#include <gtest/gtest.h>
#include <tbb/global_control.h>

#include <glm/geometric.hpp>
#include <glm/gtc/constants.hpp>

#include <cmath>
#include <utility>
#include <vector>

namespace celwater {
namespace {

class RenderTest : public ::testing::Test {
protected:
    /// A flat square grid on y = height, side `size` meters centred on the origin, n × n
    /// vertices, normals up, st over [0, 1].
    static SurfaceMesh flatPlane(int n, float size, float height = 0.0f) {
        SurfaceMesh m;
        m.nu = m.nv = n;
        for (int j = 0; j < n; ++j)
            for (int i = 0; i < n; ++i) {
                const float u = float(i) / float(n - 1), v = float(j) / float(n - 1);
                m.points.push_back({(u - 0.5f) * size, height, (v - 0.5f) * size});
                m.normals.push_back({0.0f, 1.0f, 0.0f});
                m.st.push_back({u, v});
            }
        return m;
    }

    /// A wavy periodic patch (period L, n × n vertices closing the period).
    static SurfaceMesh wavyPatch(int n, float L) {
        SurfaceMesh m;
        m.nu = m.nv = n;
        const float k1 = 2.0f * glm::pi<float>() / L * 3.0f;
        const float k2 = 2.0f * glm::pi<float>() / L * 5.0f;
        for (int j = 0; j < n; ++j)
            for (int i = 0; i < n; ++i) {
                const float x = -0.5f * L + L * float(i) / float(n - 1);
                const float z = -0.5f * L + L * float(j) / float(n - 1);
                const float h = 0.3f * std::sin(k1 * x) + 0.2f * std::sin(k2 * (x + z));
                const float dx = 0.3f * k1 * std::cos(k1 * x) + 0.2f * k2 * std::cos(k2 * (x + z));
                const float dz = 0.2f * k2 * std::cos(k2 * (x + z));
                m.points.push_back({x, h, z});
                m.normals.push_back(glm::normalize(glm::vec3(-dx, 1.0f, -dz)));
                m.st.push_back({float(i) / float(n - 1), float(j) / float(n - 1)});
            }
        return m;
    }

    /// A look without view-dependent terms, so that closed forms hold.
    static ShotLook plainLook() {
        ShotLook look;
        look.hazeDistance = 0.0f;
        look.glintStrength = 0.0f;
        look.sunGlow = 0.0f;
        look.sunDiscIntensity = 0.0f;
        return look;
    }

    static DistantLight sunFromAbove() {
        DistantLight sun;
        sun.xform.rotateXYZ = glm::vec3(-90.0f, 0.0f, 0.0f);  // shines down -Y
        return sun;
    }

    /// `mesh` under the sun from above, seen straight down from 10 m over the origin.
    static FrameData seenFromAbove(SurfaceMesh mesh) {
        FrameData data;
        data.surface = std::move(mesh);
        data.lights.push_back(sunFromAbove());
        data.camera.xform.translate = glm::dvec3(0.0, 10.0, 0.0);
        data.camera.xform.rotateXYZ = glm::vec3(-90.0f, 0.0f, 0.0f);
        return data;
    }

    static RenderSettings settings(int w, int h) {
        RenderSettings s;
        s.width = w;
        s.height = h;
        return s;
    }

    static glm::vec3 pixel(const Image& im, int x, int y) {
        return {im.at(x, y, 0), im.at(x, y, 1), im.at(x, y, 2)};
    }

    static void expectColor(const Image& im, int x, int y, const glm::vec3& c, float tol) {
        const glm::vec3 p = pixel(im, x, y);
        EXPECT_NEAR(p.x, c.x, tol) << "at " << x << "," << y;
        EXPECT_NEAR(p.y, c.y, tol) << "at " << x << "," << y;
        EXPECT_NEAR(p.z, c.z, tol) << "at " << x << "," << y;
    }

    /// The sky gradient of renderShot for a view direction (no sun terms).
    static glm::vec3 skyColor(const ShotLook& look, const glm::vec3& d) {
        const float e = d.y > 0.0f ? std::sqrt(d.y) : 0.0f;
        return look.skyHorizon + (look.skyZenith - look.skyHorizon) * e;
    }
};

TEST_F(RenderTest, XformConventionMatchesUsd) {
    // rotateXYZ applies X first, then Y, then Z: R = Rz · Ry · Rx for column vectors.
    const glm::dmat3 r = rotationXYZ(glm::vec3(90.0f, 90.0f, 0.0f));
    // X first: -Z -> +Y (rotation about X by +90 takes Y to Z, Z to -Y); then Y leaves +Y.
    const glm::dvec3 view = r * glm::dvec3(0, 0, -1);
    EXPECT_NEAR(view.x, 0.0, 1e-12);
    EXPECT_NEAR(view.y, 1.0, 1e-12);
    EXPECT_NEAR(view.z, 0.0, 1e-12);
    // +Y: Rx(90) gives +Z, Ry(90) turns +Z into +X.
    const glm::dvec3 up = r * glm::dvec3(0, 1, 0);
    EXPECT_NEAR(up.x, 1.0, 1e-12);
    EXPECT_NEAR(up.y, 0.0, 1e-12);
    EXPECT_NEAR(up.z, 0.0, 1e-12);
    // The sun of rotateXYZ (-90, 0, 0) shines straight down, so it is straight up.
    FrameData data;
    data.lights.push_back(sunFromAbove());
    const glm::vec3 s = sunDirection(data);
    EXPECT_NEAR(s.y, 1.0f, 1e-6f);
}

TEST_F(RenderTest, FlatPlaneFromAboveIsUniform) {
    const FrameData data = seenFromAbove(flatPlane(9, 400.0f));
    ShotLook look = plainLook();
    look.foamLayers.clear();
    const Image im = renderShot(data, settings(64, 36), look);
    ASSERT_EQ(im.width, 64);
    ASSERT_EQ(im.height, 36);
    ASSERT_EQ(im.channelCount(), 4);
    // Lambert 1 -> top band -> waterShallow × sun colour; the Fresnel term (< 1/3 everywhere in
    // this narrow view) falls into band 0.
    for (int y = 0; y < im.height; ++y)
        for (int x = 0; x < im.width; ++x) {
            expectColor(im, x, y, look.waterShallow, 1e-5f);
            EXPECT_EQ(im.at(x, y, 3), 1.0f);
        }
}

TEST_F(RenderTest, MeshFinerThanTheSamplesLeavesNoHoles) {
    // Quads a quarter of a sample wide: most triangles and many quads hold no sample centre
    // and are dropped at set-up by their integer sample box; one dropped wrongly would leave
    // the sky showing through.
    const FrameData data = seenFromAbove(flatPlane(561, 12.0f));
    const float footprint = 10.0f * data.camera.horizontalAperture / data.camera.focalLength;
    ASSERT_LT(footprint, 11.0f);  // the plane fills the view (its height is 36/64 of this)
    ASSERT_GT(footprint / (64.0f * 2.0f), 3.0f * 12.0f / 560.0f);  // a sample spans > 3 quads
    ShotLook look = plainLook();
    look.foamLayers.clear();
    const Image im = renderShot(data, settings(64, 36), look);
    for (int y = 0; y < im.height; ++y)
        for (int x = 0; x < im.width; ++x) expectColor(im, x, y, look.waterShallow, 1e-5f);
}

TEST_F(RenderTest, LambertBandsAreFlat) {
    // The sun 50 degrees from the normal: Lambert 0.643 -> band floor(1.93) = 1 of 0..2 -> 0.5.
    FrameData data;
    data.surface = flatPlane(5, 400.0f);
    DistantLight sun;
    sun.xform.rotateXYZ = glm::vec3(-40.0f, 0.0f, 0.0f);
    data.lights.push_back(sun);
    data.camera.xform.translate = glm::dvec3(0.0, 10.0, 0.0);
    data.camera.xform.rotateXYZ = glm::vec3(-90.0f, 0.0f, 0.0f);
    ShotLook look = plainLook();
    const Image im = renderShot(data, settings(32, 18), look);
    const glm::vec3 expected = look.waterDeep + (look.waterShallow - look.waterDeep) * 0.5f;
    for (int y = 0; y < im.height; ++y)
        for (int x = 0; x < im.width; ++x) expectColor(im, x, y, expected, 1e-5f);
}

TEST_F(RenderTest, HorizonRowMatchesProjection) {
    // A camera 2 m over a huge plane, level or pitched: sky above the horizon row, water below.
    const int w = 160, h = 90;
    for (float pitch : {0.0f, 8.0f, -6.0f}) {
        SCOPED_TRACE(pitch);
        FrameData data;
        data.surface = flatPlane(3, 2.0e6f);
        data.lights.push_back(sunFromAbove());
        data.camera.xform.translate = glm::dvec3(0.0, 2.0, 0.0);
        data.camera.xform.rotateXYZ = glm::vec3(pitch, 0.0f, 0.0f);
        data.camera.clippingRange = glm::vec2(0.1f, 1.0e7f);
        const ShotLook look = plainLook();
        const Image im = renderShot(data, settings(w, h), look);
        // Projection: f = focal / aperture · width pixels; the ray of row centre y has elevation
        // pitch + atan((h/2 - y) / f), so the horizon sits at y = h/2 + f·tan(pitch).
        const double f = data.camera.focalLength / data.camera.horizontalAperture * w;
        const double p = double(pitch) * glm::pi<double>() / 180.0;
        const double horizon = 0.5 * h + f * std::tan(p);
        int skyRows = 0, waterRows = 0;
        for (int y = 0; y < h; ++y) {
            const double centre = y + 0.5;
            if (std::abs(centre - horizon) < 1.0) continue;  // the anti-aliased row
            const double elev = p + std::atan((0.5 * h - centre) / f);
            const glm::vec3 d(0.0f, float(std::sin(elev)), -float(std::cos(elev)));
            if (centre < horizon) {
                expectColor(im, w / 2, y, skyColor(look, d), 2e-3f);  // the sky gradient
                ++skyRows;
            } else {
                // Water: waterShallow (Lambert 1), Fresnel-mixed towards the mirrored sky.
                const float fres = 0.02f + 0.98f * std::pow(1.0f - std::abs(d.y), 5.0f);
                const float bands = float(look.celBands);
                if (std::abs(fres * bands - std::round(fres * bands)) < 0.02f) continue;
                const float q = std::floor(fres * bands) / bands;
                const glm::vec3 refl(d.x, -d.y, d.z);
                const glm::vec3 sky = skyColor(look, refl);
                const glm::vec3 c = look.waterShallow + (sky - look.waterShallow) * q;
                expectColor(im, w / 2, y, c, 2e-3f);
                ++waterRows;
            }
        }
        EXPECT_GT(skyRows, 20);
        EXPECT_GT(waterRows, 20);
    }
}

TEST_F(RenderTest, TileRepeatReachesTheHorizon) {
    // A 100 m patch (all foam, red) seen by a level camera 1 m up: alone it ends 50 m away, a
    // pixel or so below the horizon; repeated 40 times each way it reaches 4 km, within half a
    // row of the horizon (between rows 26 and 27 here).
    FrameData data;
    data.surface = flatPlane(5, 100.0f);
    data.lights.push_back(sunFromAbove());
    data.camera.xform.translate = glm::dvec3(0.0, 1.0, 0.0);
    TextureLayer foam;
    foam.name = "foam";
    foam.image = Image(4, 4, {"Y"}, 1.0f);
    data.layers.push_back(foam);
    ShotLook look = plainLook();
    look.foamColor = glm::vec3(1.0f, 0.0f, 0.0f);
    look.tileRepeat = 40;
    const Image tiled = renderShot(data, settings(96, 54), look);
    for (int y = 27; y < 54; ++y) expectColor(tiled, 48, y, look.foamColor, 1e-4f);
    expectColor(tiled, 48, 26, look.skyHorizon, 0.05f);
    look.tileRepeat = 0;
    const Image alone = renderShot(data, settings(96, 54), look);
    expectColor(alone, 48, 27, look.skyHorizon, 1e-4f);
    expectColor(alone, 48, 40, look.foamColor, 1e-4f);
}

TEST_F(RenderTest, LevelOfDetailMeetsWithoutCracks) {
    // A wavy patch tiled far out, seen low: with level of detail the far bands are drawn from
    // coarser grids. Coarse and fine parts share their edge vertices, so no sky shows through
    // below the horizon; near the camera the full grid is drawn, bit for bit the same.
    FrameData data;
    data.surface = wavyPatch(65, 40.0f);
    data.lights.push_back(sunFromAbove());
    data.camera.xform.translate = glm::dvec3(3.0, 2.5, 7.0);
    data.camera.xform.rotateXYZ = glm::vec3(-4.0f, 20.0f, 0.0f);
    data.camera.clippingRange = glm::vec2(0.1f, 1.0e5f);
    TextureLayer foam;
    foam.name = "foam";
    foam.image = Image(4, 4, {"Y"}, 1.0f);
    data.layers.push_back(foam);
    ShotLook look = plainLook();
    look.foamColor = glm::vec3(1.0f, 0.0f, 0.0f);  // water is pure red, the sky is not
    look.tileRepeat = 12;
    const RenderSettings s = settings(320, 180);
    const Image full = renderShot(data, s, look);
    look.lodPixels = 4.0f;
    const Image lod = renderShot(data, s, look);
    EXPECT_NE(full.pixels, lod.pixels);  // the far water did change
    // Horizon at row 90 - f·tan(4°) ≈ 68; the water's far edge (480 m) is about a row lower.
    for (int y = 76; y < 180; ++y)
        for (int x = 0; x < 320; ++x) {
            ASSERT_EQ(full.at(x, y, 1), 0.0f) << "sky at " << x << "," << y;
            ASSERT_EQ(lod.at(x, y, 1), 0.0f) << "crack at " << x << "," << y;
        }
    for (int y = 160; y < 180; ++y)
        for (int x = 0; x < 320; ++x)
            for (int c = 0; c < 3; ++c) ASSERT_EQ(full.at(x, y, c), lod.at(x, y, c));
}

TEST_F(RenderTest, GeometryBehindTheCameraDoesNotDraw) {
    // A grid whose first two columns stand behind the camera (z = 20..25, which looks down -Z)
    // and whose last two lie in front but far off to the left, so its bounds are not culled as a
    // whole and every triangle goes through set-up and clipping. Nothing may show.
    FrameData data;
    SurfaceMesh& m = data.surface;
    m.nu = 4;
    m.nv = 2;
    const float xs[4] = {5.0f, -5.0f, -1000.0f, -1000.0f};
    const float zs[4] = {20.0f, 25.0f, -10.0f, -5.0f};
    for (int j = 0; j < 2; ++j)
        for (int i = 0; i < 4; ++i) {
            m.points.push_back({xs[i], j == 0 ? -5.0f : 5.0f, zs[i]});
            m.normals.push_back({0.0f, 0.0f, 1.0f});
            m.st.push_back({0.0f, 0.0f});
        }
    FrameData empty = data;
    empty.surface = SurfaceMesh{};
    const ShotLook look;
    const Image a = renderShot(data, settings(48, 27), look);
    const Image b = renderShot(empty, settings(48, 27), look);
    EXPECT_EQ(a.pixels, b.pixels);
    // Moved in front of the camera, the same grid does draw (the test is not vacuous).
    for (glm::vec3& p : m.points) p.z -= 60.0f;
    for (int k = 0; k < 2; ++k) m.points[std::size_t(k) * 4 + 1].x = 5.0f - 10.0f;
    const Image c = renderShot(data, settings(48, 27), look);
    EXPECT_NE(c.pixels, b.pixels);
}

TEST_F(RenderTest, NearPlaneCrossingIsClippedNotDropped) {
    // One quad of 200 m around a camera 1 m above it, looking level: every triangle crosses the
    // camera plane. The lower half must be water (nothing dropped), with no NaN anywhere.
    FrameData data;
    data.surface = flatPlane(2, 200.0f);
    data.lights.push_back(sunFromAbove());
    data.camera.xform.translate = glm::dvec3(0.0, 1.0, 0.0);
    data.camera.xform.rotateXYZ = glm::vec3(-30.0f, 15.0f, 0.0f);
    data.camera.clippingRange = glm::vec2(0.01f, 1000.0f);
    const ShotLook look = plainLook();
    const Image im = renderShot(data, settings(80, 45), look);
    for (float v : im.pixels) ASSERT_TRUE(std::isfinite(v));
    for (int x = 0; x < im.width; ++x) expectColor(im, x, im.height - 1, look.waterShallow, 2e-3f);
    // Seen from right at the surface (the camera plane through the mesh), still no NaN.
    data.camera.xform.translate = glm::dvec3(0.3, 0.0, 0.2);
    data.camera.xform.rotateXYZ = glm::vec3(-89.0f, 0.0f, 0.0f);
    const Image flat = renderShot(data, settings(80, 45), look);
    for (float v : flat.pixels) ASSERT_TRUE(std::isfinite(v));
}

TEST_F(RenderTest, FoamLayerColoursTheSurface) {
    FrameData data;
    data.surface = flatPlane(9, 400.0f);
    data.lights.push_back(sunFromAbove());
    data.camera.xform.translate = glm::dvec3(0.0, 10.0, 0.0);
    data.camera.xform.rotateXYZ = glm::vec3(-90.0f, 0.0f, 0.0f);
    TextureLayer foam;
    foam.name = "foam";
    foam.image = Image(8, 8, {"Y"}, 1.0f);
    data.layers.push_back(foam);
    const ShotLook look = plainLook();
    const Image im = renderShot(data, settings(40, 24), look);
    for (int y = 0; y < im.height; ++y)
        for (int x = 0; x < im.width; ++x) expectColor(im, x, y, look.foamColor, 1e-5f);
}

TEST_F(RenderTest, LayersAreSampledBottomUp) {
    // A colour layer red in its bottom half (image rows 2..3 of 4), blue in its top half, on a
    // 20 m plane whose st.y grows with +Z, seen from 10 m above. st.y = 0 is the bottom row, so
    // st.y in [0.125, 0.375] (z in [-7.5, -2.5]) is pure red, [0.625, 0.875] pure blue.
    FrameData data;
    data.surface = flatPlane(2, 20.0f);
    data.lights.push_back(sunFromAbove());
    data.camera.xform.translate = glm::dvec3(0.0, 10.0, 0.0);
    data.camera.xform.rotateXYZ = glm::vec3(-90.0f, 0.0f, 0.0f);
    TextureLayer layer;
    layer.name = "paint";
    layer.image = Image(4, 4, {"R", "G", "B", "A"}, 0.0f);
    for (int y = 0; y < 4; ++y)
        for (int x = 0; x < 4; ++x) {
            layer.image.at(x, y, y >= 2 ? 0 : 2) = 1.0f;
            layer.image.at(x, y, 3) = 1.0f;
        }
    data.layers.push_back(layer);
    ShotLook look = plainLook();
    look.colorLayer = "paint";
    look.foamLayers.clear();
    const Image im = renderShot(data, settings(32, 32), look);
    // Camera up = Rx(-90)·(0,1,0) = (0, 0, -1): the image top is world -Z (small st.y, red).
    // Row 4 sees z = -10·(16 - 4.5)/f = -3.7 m, row 27 sees +3.7 m (f = 31.1 px).
    const glm::dvec3 up = rotationXYZ(data.camera.xform.rotateXYZ) * glm::dvec3(0, 1, 0);
    ASSERT_NEAR(up.z, -1.0, 1e-9);
    expectColor(im, 16, 4, glm::vec3(1, 0, 0), 1e-4f);
    expectColor(im, 16, 27, glm::vec3(0, 0, 1), 1e-4f);
}

TEST_F(RenderTest, UnderwaterSeesTheSkyThroughTheSurface) {
    FrameData data;
    data.surface = flatPlane(5, 400.0f);
    data.lights.push_back(sunFromAbove());
    data.camera.xform.translate = glm::dvec3(0.0, -3.0, 0.0);
    data.camera.xform.rotateXYZ = glm::vec3(90.0f, 0.0f, 0.0f);  // straight up
    ShotLook look = plainLook();
    look.underwater = true;
    look.underwaterVisibility = 1.0e9f;  // no fog: the closed form
    const Image im = renderShot(data, settings(32, 18), look);
    // The centre looks straight up through a flat surface: the zenith, times the window factor.
    const glm::vec3 c = pixel(im, 16, 9);
    EXPECT_NEAR(c.x, look.skyZenith.x * 0.9f, 0.02f);
    EXPECT_NEAR(c.z, look.skyZenith.z * 0.9f, 0.02f);
    // Fog pulls everything towards the water colours.
    look.underwaterVisibility = 0.01f;
    const Image fogged = renderShot(data, settings(32, 18), look);
    const glm::vec3 f = pixel(fogged, 16, 9);
    EXPECT_LT(glm::length(f - look.waterShallow), glm::length(c - look.waterShallow));
    for (float v : fogged.pixels) ASSERT_TRUE(std::isfinite(v));
}

TEST_F(RenderTest, DeterministicAcrossRunsAndThreadCounts) {
    FrameData data;
    data.surface = wavyPatch(65, 40.0f);
    TextureLayer foam;
    foam.name = "foam";
    foam.image = Image(32, 32, {"Y"}, 0.0f);
    for (int y = 0; y < 32; ++y)
        for (int x = 0; x < 32; ++x)
            foam.image.at(x, y, 0) = ((x / 4 + y / 4) % 3 == 0) ? 1.0f : 0.0f;
    data.layers.push_back(foam);
    DistantLight sun;
    sun.xform.rotateXYZ = glm::vec3(-25.0f, 150.0f, 0.0f);
    data.lights.push_back(sun);
    data.camera.xform.translate = glm::dvec3(3.0, 3.0, 25.0);
    data.camera.xform.rotateXYZ = glm::vec3(-8.0f, 10.0f, 0.0f);
    ShotLook look;
    look.tileRepeat = 2;
    const RenderSettings s = settings(320, 180);
    Image one, two;
    {
        tbb::global_control c(tbb::global_control::max_allowed_parallelism, 1);
        one = renderShot(data, s, look);
    }
    {
        tbb::global_control c(tbb::global_control::max_allowed_parallelism, 2);
        two = renderShot(data, s, look);
    }
    const Image again = renderShot(data, s, look);
    EXPECT_EQ(one.pixels, two.pixels);
    EXPECT_EQ(one.pixels, again.pixels);
    look.shadePerSample = true;
    look.supersample = 3;
    Image a, b;
    {
        tbb::global_control c(tbb::global_control::max_allowed_parallelism, 1);
        a = renderShot(data, s, look);
    }
    b = renderShot(data, s, look);
    EXPECT_EQ(a.pixels, b.pixels);
    for (float v : a.pixels) ASSERT_TRUE(std::isfinite(v));
}

/// The wavy patch seen at a slant, with a foam layer, a mask layer and a box prop floating on
/// it, with mattes of the water, a mask, the prop and the sky: the AOVs' test scene.
FrameData aovScene() {
    FrameData data;
    SurfaceMesh m;
    m.nu = m.nv = 65;
    for (int j = 0; j < 65; ++j)
        for (int i = 0; i < 65; ++i) {
            const float x = -20.0f + 40.0f * float(i) / 64.0f, z = -20.0f + 40.0f * float(j) / 64.0f;
            m.points.push_back({x, 0.3f * std::sin(0.5f * x) * std::cos(0.3f * z), z});
            m.normals.push_back(glm::normalize(glm::vec3(-0.15f * std::cos(0.5f * x), 1.0f, 0.0f)));
            m.velocities.push_back({0.5f, 0.0f, 0.0f});
            m.st.push_back({float(i) / 64.0f, float(j) / 64.0f});
        }
    data.surface = std::move(m);
    TextureLayer masks;
    masks.name = "masks";
    masks.image = Image(16, 16, {"foam", "band"}, 0.0f);
    for (int y = 0; y < 16; ++y)
        for (int x = 0; x < 16; ++x) {
            masks.image.at(x, y, 0) = (x + y) % 5 == 0 ? 1.0f : 0.0f;
            masks.image.at(x, y, 1) = float(x) / 15.0f;
        }
    data.layers.push_back(masks);
    auto box = std::make_shared<AssetMesh>();
    for (int c = 0; c < 8; ++c)
        box->points.push_back({c & 1 ? 1.0f : -1.0f, c & 2 ? 1.5f : -0.5f, c & 4 ? 1.0f : -1.0f});
    const std::uint32_t faces[6][4] = {{0, 1, 3, 2}, {4, 6, 7, 5}, {0, 4, 5, 1},
                                       {2, 3, 7, 6}, {0, 2, 6, 4}, {1, 5, 7, 3}};
    for (const auto& f : faces) {
        box->triangles.insert(box->triangles.end(), {f[0], f[1], f[2], f[0], f[2], f[3]});
        box->colors.insert(box->colors.end(), 2, glm::vec3(0.6f, 0.2f, 0.1f));
    }
    Prop prop;
    prop.path = "Props/Box";
    prop.mesh = box;
    prop.xform.translate = glm::dvec3(2.0, 0.0, 5.0);
    data.props.push_back(prop);
    data.mattes = {{"water", kWaterObject, "", "", false},
                   {"foam", kWaterObject, "masks", "foam", false},
                   {"band", kWaterObject, "masks", "band", true},
                   {"box", "/World/Props/Box", "", "", false},
                   {"sky", kSkyObject, "", "", false}};
    DistantLight sun;
    sun.xform.rotateXYZ = glm::vec3(-35.0f, 120.0f, 0.0f);
    data.lights.push_back(sun);
    data.camera.xform.translate = glm::dvec3(0.0, 4.0, 18.0);
    data.camera.xform.rotateXYZ = glm::vec3(-6.0f, 0.0f, 0.0f);
    return data;
}

TEST(Cryptomatte, HashesAsThePublicSpecification) {
    // MurmurHash3_x86_32, seed 0 (the reference implementation's vector for "hello").
    EXPECT_EQ(cryptomatteHash("hello"), 0x248bfa47u);
    // A hash whose float exponent is all ones gets bit 23 flipped: a normal float id.
    EXPECT_EQ(cryptomatteHash("/World/Props/Fish_104"), 0x7fa1d2deu ^ (1u << 23));
    EXPECT_TRUE(std::isnormal(cryptomatteId(cryptomatteHash("/World/Props/Fish_104"))));
    // The layer's key: the first 7 hex digits of the layer name's hash.
    EXPECT_EQ(cryptomatteKey("CryptoObject"), "3ae39a5");
}

TEST_F(RenderTest, AovsComeFromTheBeautysSamples) {
    const FrameData data = aovScene();
    ShotLook look;
    look.foamLayers = {"masks"};
    RenderSettings s = settings(160, 90);
    const Image beauty = renderShot(data, s, look);
    s.aovs = kAovAll;
    const Image all = renderShot(data, s, look);
    const AovLayout layout(kAovAll, data.mattes, shotObjects(data));
    ASSERT_EQ(all.channels, layout.channels);
    const int water = all.channelIndex("matte_water.A"), box = all.channelIndex("matte_box.A");
    const int sky = all.channelIndex("matte_sky.A"), z = all.channelIndex("Z");
    const int crypto = all.channelIndex("CryptoObject00.R");
    int onBox = 0;
    for (int y = 0; y < 90; ++y)
        for (int x = 0; x < 160; ++x) {
            for (int c = 0; c < 4; ++c) ASSERT_EQ(all.at(x, y, c), beauty.at(x, y, c)) << x << "," << y;
            // The whole objects' mattes share the pixel; the ranks' coverage sums to it too.
            EXPECT_NEAR(all.at(x, y, water) + all.at(x, y, box) + all.at(x, y, sky), 1.0f, 1e-5f);
            float coverage = 0.0f;
            for (int r = 0; r < kCryptoRanks; ++r) coverage += all.at(x, y, crypto + 2 * r + 1);
            EXPECT_NEAR(coverage, 1.0f, 1e-5f);
            if (all.at(x, y, box) == 1.0f) {
                ++onBox;
                EXPECT_EQ(all.at(x, y, crypto), cryptomatteId(cryptomatteHash("/World/Props/Box")));
                EXPECT_GT(all.at(x, y, z), 10.0f);
                EXPECT_LT(all.at(x, y, z), 16.0f);
            }
            if (all.at(x, y, sky) == 1.0f) EXPECT_EQ(all.at(x, y, z), kSkyDepth);
        }
    EXPECT_GT(onBox, 50) << "the box is drawn";
}

TEST_F(RenderTest, AWindowIsThatPartOfTheFrame) {
    const FrameData data = aovScene();
    ShotLook look;
    look.foamLayers = {"masks"};
    RenderSettings s = settings(160, 90);
    s.aovs = kAovAll;
    const ShotMotion motion = {1.0 / 24.0, {data.camera, {}}, {data.camera, {}}};
    const Image whole = renderShot(data, s, look, &motion);
    const ShotWindow window{37, 21, 50, 30};
    Image part;
    renderShotInto(part, data, s, look, &motion, &window);
    ASSERT_EQ(part.width, 50);
    ASSERT_EQ(part.height, 30);
    std::size_t differ = 0;
    for (int y = 0; y < 30; ++y)
        for (int x = 0; x < 50; ++x)
            for (int c = 0; c < whole.channelCount(); ++c) {
                const float a = whole.at(37 + x, 21 + y, c), b = part.at(x, y, c);
                // The same samples, projected from the window's corner: equal to rounding.
                differ += std::abs(a - b) > 1e-3f * std::max(1.0f, std::abs(a)) ? 1 : 0;
            }
    EXPECT_LE(differ, std::size_t(50 * 30 * whole.channelCount()) / 1000);
    // Storage kept from an earlier shot of that shape: the same values as a fresh image.
    Image reused = whole;
    renderShotInto(reused, data, s, look, &motion);
    EXPECT_EQ(reused.pixels, whole.pixels);
    // The props' window covers the box.
    const ShotWindow props = propsWindow(data, s);
    EXPECT_GT(props.width, 0);
    EXPECT_LT(props.width * props.height, 160 * 90 / 2);
    const int box = whole.channelIndex("matte_box.A");
    for (int y = 0; y < 90; ++y)
        for (int x = 0; x < 160; ++x)
            if (whole.at(x, y, box) > 0.0f) {
                EXPECT_GE(x, props.x0);
                EXPECT_LT(x, props.x0 + props.width);
                EXPECT_GE(y, props.y0);
                EXPECT_LT(y, props.y0 + props.height);
            }
}

TEST_F(RenderTest, DegenerateInputs) {
    FrameData data;
    EXPECT_TRUE(renderShot(data, settings(0, 10), ShotLook{}).empty());
    const Image sky = renderShot(data, settings(8, 4), ShotLook{});
    EXPECT_EQ(sky.width, 8);
    for (float v : sky.pixels) EXPECT_TRUE(std::isfinite(v));
    data.surface = flatPlane(3, 10.0f);
    data.surface.points.pop_back();
    EXPECT_THROW(renderShot(data, settings(8, 4), ShotLook{}), std::invalid_argument);
    data.surface = flatPlane(3, 10.0f);
    data.camera.focalLength = 0.0f;
    EXPECT_THROW(renderShot(data, settings(8, 4), ShotLook{}), std::invalid_argument);
    // Missing normals and st: computed normals, no layers.
    data.camera.focalLength = 35.0f;
    data.surface.normals.clear();
    data.surface.st.clear();
    data.camera.xform.translate = glm::dvec3(0.0, 3.0, 0.0);
    data.camera.xform.rotateXYZ = glm::vec3(-90.0f, 0.0f, 0.0f);
    data.lights.push_back(sunFromAbove());
    const Image im = renderShot(data, settings(16, 9), plainLook());
    expectColor(im, 8, 4, plainLook().waterShallow, 1e-5f);
}

}  // namespace
}  // namespace celwater
