/**
 * .. _effect-longshore:
 *
 * Longshore currents (:monosp:`longshore`)
 * ----------------------------------------
 *
 * Waves that run up a beach as foamy bands and wash back, again and again: section 6 of the
 * paper (Figs. 9 and 12) on the pieces the wake uses — Voronoi holes by eq. 3, cardinal
 * splines, the ShipB-style height profile of section 5.2 — over the FFT ocean offshore. Each
 * incoming wave is the band between two parallel sinusoidal-like curves, its front C_f and the
 * back C_b of the foamy water behind it, whose lobes change their amplitude stochastically in
 * time. The band is filled with foam: Voronoi cells with holes growing from C_f to C_b (eq. 3).
 * A height ridge follows C_f with the peak of eq. 7, H_m(u) = u/0.7 (u ≤ 0.7), (1 − u)/0.3
 * (u > 0.7), u = 0 where the wave is triggered and 1 at the limit. When the crests reach the
 * limit the wave stops and washes back out to sea while its holes grow further and its foam is
 * left on the sand, which is wet and dries (darker sand fading back). Everything is closed form
 * in t = frame / fps (src/core/longshore/swash.h has the formulas): any frame alone gives the
 * same bytes as a full run, whatever the thread count.
 *
 * | parameter | type | units | default | range |
 * |---|---|---|---|---|
 * | shore | number[2][] | m, points [x, z], beach on the left | [[−30, 0], [30, 0]] | 2 – 1000 points, ≥ 2 distinct |
 * | shore_tension | number | – | 0 | −1 – 1 |
 * | limit | number | m up the beach from the shore line | 6 | 0.01 – 10000 |
 * | trigger | number | m out to sea from the shore line | 14 | 0.01 – 100000 |
 * | speed | number | m/s | 2.5 | 0.01 – 1000 |
 * | spacing | number | m between succeeding fronts | 12 | 0.01 – 100000 |
 * | waves | integer | waves per set (in flight) | 2 | 1 – 64 |
 * | wave.width_start | number | m | 1.2 | 0 – 1000 |
 * | wave.width_end | number | m | 3.5 | 0.01 – 1000 |
 * | wave.amplitude | number | m (lobes of C_f) | 1.2 | 0 – 1000 |
 * | wave.amplitude_jitter | number | – (relative, in time) | 0.35 | 0 – 1 |
 * | wave.lobe_length | number | m | 7 | 0.1 – 100000 |
 * | wave.drift | number | m/s along the shore | 0.3 | −100 – 100 |
 * | wave.height | number | m (peak at H_m = 1) | 0.6 | 0 – 100 |
 * | wave.ridge_radius | number | m (seaward of C_f) | 3 | 0.01 – 1000 |
 * | wave.ridge_front | number | m (beach side of C_f) | 0.6 | 0.01 – 1000 |
 * | wave.sheet | number | m (swash water depth) | 0.04 | 0 – 10 |
 * | foam.cell_size | number | m | 0.45 | 0.02 – 1000 |
 * | foam.hole_min | number | – (eq. 3 u at C_f) | 0.15 | 0 – 1 |
 * | foam.hole_max | number | – (eq. 3 u at C_b) | 0.8 | 0 – 1, ≥ hole_min |
 * | foam.hole_growth | number | – (factor when triggered) | 0.55 | 0 – 1 |
 * | foam.tension | number | – | 0 | −1 – 1 |
 * | beach.slope | number | rise per m | 0.08 | 0 – 10 |
 * | beach.width | number | m beyond the limit | 8 | 0 – 100000 |
 * | beach.texture | string | image file (relative to the job) | "" (procedural sand) | any format OIIO reads, ≤ 16384² |
 * | beach.texture_colorspace | string | OCIO colour space | "" (file's tag, else sRGB / linear) | a space of the config |
 * | beach.texture_size | number | m per tile | 4 | > 0 – 100000 |
 * | beach.color | number[3] | sRGB (dry sand) | [0.87, 0.76, 0.55] | 0 – 1 each |
 * | beach.wet_darkening | number | – | 0.4 | 0 – 1 |
 * | beach.dry_time | number | s | 3 | 0.01 – 100000 |
 * | beach.residue | number | – (backwash foam on sand) | 0.85 | 0 – 1 |
 * | water.sea_extent | number | m beyond the trigger line | 60 | 0 – 100000 |
 * | water.mesh_spacing | number | m | 0.25 | 0.01 – 1000 |
 * | water.margin | number | m | 2 | 0 – 1000 |
 * | water.voxel_size | number | m | 0.1 | 0.005 – 1000 |
 * | water.ocean_fade | number | m (0 = trigger) | 0 | 0 – 100000 |
 * | ocean.* | – | – | as the ocean effect | as the ocean effect (grid, patch_size, wind_speed, ...) |
 * | camera.mode | string | – | "fixed" | "fixed", "moving" |
 * | camera.position / target | number[3] | m | [−14, 7, −9] / [2, 0, 3] | target ≠ position |
 * | camera.end_position / end_target | number[3] | m (moving) | [14, 5, −7] / [−2, 0, 3] | ≠ |
 * | camera.focal_length | number | mm | 24 | 1 – 2000 |
 * | camera.horizontal_aperture / vertical_aperture | number | mm | 36 / 20.25 | 0.1 – 1000 |
 * | sun.elevation / azimuth | number | degrees | 35 / 150 | −90 – 90 / −360 – 360 |
 * | sun.color | number[3] | sRGB | [1.0, 0.96, 0.88] | 0 – 1 each |
 * | sun.intensity | number | – | 1 | 0 – 100000 |
 * | look.water_deep / water_shallow / foam / sky_zenith / sky_horizon | number[3] | sRGB | as ocean | 0 – 1 |
 * | look.cel_bands | integer | – | 3 | 0 – 16 |
 * | look.map_resolution | integer | texels | 1024 | 16 – 8192 |
 *
 * Timing: wave k = m·waves + i is triggered at t_k = m·T_set + i·spacing/speed; it comes in for
 * T_in = (trigger + limit)/speed, washes back for T_back = (limit + width_end)/speed;
 * T_set = (waves − 1)·spacing/speed + T_in + T_back. The dry sand is procedural (beach.color
 * with a grain) or beach.texture, an image the host reads and colour converts before create
 * (EffectContext::images; effects read no files), tiled along the shore's arc length.
 *
 * Outputs per frame
 * - `surface`: the water mesh over the world rectangle around shore space
 *   [0, L] × [−(trigger + sea_extent), limit + beach.width], vertices mesh_spacing apart: the
 *   FFT ocean (faded out towards the shore line, and calming over the rectangle's outer 40 m),
 *   the ridges of the incoming waves and the swash sheet on the beach; around it the far field
 *   (core/geometry/far_field.h: lines farther and farther apart, out to 9 km) takes the calm sea
 *   to the horizon and past the shore's ends (inland it lies under the ground); normals from the
 *   displaced grid; velocities the ocean's (faded) plus the vertical rate of the longshore
 *   heights (a central difference of the closed form). st = rest / patch_size + ½ (the ocean's).
 * - `meshes`: "Beach", the sand over shore space [0, L] × [−limit, limit + beach.width] at
 *   y = slope · w, st = (s / L, (w + limit) / (2 limit + beach.width)); static. "Ground", the
 *   land it runs on into so that no shot sees the world end: flat from the beach's top to the
 *   horizon and on past both ends of the shore (straight on along its end tangents), 1 cm under
 *   the beach where they overlap, the dry sand's mean colour; static.
 * - `layers`: "foam" (water; R, G, B = look.foam premultiplied, A, and data masks `incoming`,
 *   `backwash`, `foam`) over the swash zone, placed on the water's st by `placement`, repeat off;
 *   "beach" (target "Beach"; R, G, B, A = 1 sand with wetness and backwash foam blended in, data
 *   mask `wet`); "sheet" (water, written only with the textures; data: how much of the sand
 *   shows through the swash sheet, kSheetSeeThrough · (1 − foam) where it covers the beach, as
 *   the shot mixes it; on the foam's map and placement). Each resolution².
 * - `fields`: "height" (water surface y, m) and "mask" (foam on the water) over the swash zone,
 *   voxel_size apart.
 * - `camera` (fixed or moving), one distant light "Sun".
 * - `render`: the core shot renderer on a render-only mesh y = max(water, beach or ground) over
 *   the water mesh's grid, far field included, with a colour map of sand, swash and foam over
 *   the grid's index space (beyond the beach's and the foam's maps: the ground's dry sand, calm
 *   water); mattes (docs/COMPOSITING.md): water, foam_bands (all the foam on the water),
 *   backwash_foam (the foam of the waves washing back, the foam layer's `backwash`), wet_sand
 *   (under the swash, not foam), dry_sand, sky, from a mask map of the render mesh at the colour
 *   map's size; Cryptomatte /World/FX/Beach where the mesh is sand.
 * - `looks` (docs/LOOK.md): the water emits the calm water's cel colour with the foam layer
 *   mixed over it (its premultiplied rgb by a per-channel gain) and is see-through by the sheet
 *   layer (the beach mesh under the swash sheet shows as in the shot); the beach emits its layer as
 *   it is, the ground its colour; each with the shot's own shading for DCC helpers
 *   (MaterialLook::cel: water, flat in the haze); `sky`: a dome of the mean sky colour, with the textures the layer "sky" (as the
 *   ocean's: the renderer's sky, latitude-longitude).
 *
 * Checks before any work: a shore with two distinct points, foam.hole_min ≤ foam.hole_max,
 * camera targets away from their positions, meshes and height field of at most 16M samples.
 *
 * Example job (examples/longshore.json): a straight shore along X (z = 0, beach at z > 0),
 * two succeeding waves; examples/longshore_moving.json is the same with a moving camera.
 */
#include <celwater/effect.h>

#include "core/geometry/far_field.h"
#include "core/longshore/maps.h"
#include "core/longshore/swash.h"
#include "core/math/xform.h"
#include "core/ocean/ocean.h"
#include "core/ocean/ocean_frame.h"
#include "core/ocean/ocean_params.h"
#include "core/render/aov.h"
#include "core/render/look_params.h"
#include "core/render/shot.h"

#include <glm/common.hpp>
#include <glm/geometric.hpp>
#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_invoke.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <memory>
#include <string>

extern const char* const celwater_schema_longshore;

namespace celwater {
namespace {

constexpr double kMaxSamples = 16.0 * 1024 * 1024;
constexpr double kGroundCell = 8.0;   ///< m: the ground grid's lines within the beach's reach
constexpr double kGroundDrop = 0.01;  ///< m: the ground below the beach where they overlap

double smoothstep(double a, double b, double x) {
    const double t = std::min(1.0, std::max(0.0, (x - a) / (b - a)));
    return t * t * (3.0 - 2.0 * t);
}

/// Vertex normals of a grid mesh from central differences of its points.
void gridNormals(SurfaceMesh& m) {
    m.normals.resize(m.points.size());
    tbb::parallel_for(0, m.nv, [&](int j) {
        for (int i = 0; i < m.nu; ++i) {
            auto at = [&](int a, int b) {
                return m.points[static_cast<std::size_t>(std::clamp(b, 0, m.nv - 1)) * m.nu +
                                std::clamp(a, 0, m.nu - 1)];
            };
            const glm::vec3 du = at(i + 1, j) - at(i - 1, j);
            const glm::vec3 dv = at(i, j + 1) - at(i, j - 1);
            glm::vec3 n = glm::cross(dv, du);
            const float len = glm::length(n);
            m.normals[static_cast<std::size_t>(j) * m.nu + i] =
                len > 0.0f ? n / len : glm::vec3(0.0f, 1.0f, 0.0f);
        }
    });
}

/// Refuses a shore that bends more tightly than the distances measured along its normals: past
/// its radius of curvature, on the inside of a bend, the normals cross and shore space (the foam
/// band, the beach) would fold over itself.
void checkShoreBends(const longshore::Shore& shore, double beachReach, double seaReach) {
    const auto bends = shore.tightestBends();
    const struct { const longshore::Shore::Bend& bend; double reach; const char* side; const char* what; }
        sides[] = {{bends[0], beachReach, "beach", "limit + beach.width"},
                   {bends[1], seaReach, "sea", "trigger + the wave's amplitude and width"}};
    for (const auto& c : sides)
        if (c.bend.radius <= c.reach) {
            char text[512];
            std::snprintf(text, sizeof text,
                          "params.shore: expected a radius of curvature above %.2f m towards the "
                          "%s (%s), found %.2f m near (%.2f, %.2f): the distances along the "
                          "shore's normals would cross; smooth the bend or shorten the reach",
                          c.reach, c.side, c.what, c.bend.radius, c.bend.at.x, c.bend.at.y);
            throw ParamError(text);
        }
}

int gridCount(double extent, double spacing, const std::string& what) {
    const double n = std::ceil(extent / spacing) + 1.0;
    if (n > 65536.0) throw ParamError(what + ": too many samples (" + std::to_string(n) + ")");
    return std::max(2, static_cast<int>(n));
}

}  // namespace

class LongshoreEffect : public Effect {
public:
    explicit LongshoreEffect(const EffectContext& context)
        : mFps(context.frames.fps), mFrames(context.frames), mNeeds(context.needs),
          mResolution(context.resolution) {
        const Params& p = context.params;
        if (!(mFps > 0.0)) throw ParamError("frames.fps: expected a number > 0");
        longshore::SwashSettings s = readSwash(p);
        mSwash = std::make_unique<longshore::Swash>(s, context.seed);
        const longshore::Shore& shore = mSwash->shore();

        const Params water = p.child("water");
        const double seaExtent = water.get<double>("sea_extent");
        const double spacing = water.get<double>("mesh_spacing");
        const double margin = water.get<double>("margin");
        const double voxel = water.get<double>("voxel_size");
        const double fade = water.get<double>("ocean_fade");
        mOceanFade = fade > 0.0 ? fade : s.trigger;
        const Params beach = p.child("beach");
        const double beachWidth = beach.get<double>("width");

        mOcean = std::make_unique<ocean::Ocean>(ocean::readWaveSettings(p.child("ocean"), context.seed));
        mPatch = mOcean->settings().patchSize;

        // Where things lie: the water mesh, the swash-zone maps, the beach.
        mWaterRect = longshore::shoreBounds(shore, -(s.trigger + seaExtent), s.limit + beachWidth, 0.0);
        mSwashRect = longshore::shoreBounds(
            shore, -(s.trigger + s.amplitude * (1.0 + s.amplitudeJitter) + s.widthEnd), s.limit,
            margin);
        mBeachW0 = -s.limit;
        mBeachW1 = s.limit + beachWidth;
        checkShoreBends(shore, mBeachW1, s.trigger + s.amplitude * (1.0 + s.amplitudeJitter) + s.widthEnd);
        buildWaterGrid(spacing);
        buildBeachMesh(spacing);
        buildGroundMesh();
        buildHeightGrid(voxel);
        mBeachGrid = longshore::BeachGrid(shore, mBeachW0, mBeachW1, mResolution, context.seed);
        if (const auto image = context.images.find(beach.path() + ".texture");
            image != context.images.end())
            mBeachGrid.setTexture(*image->second, beach.get<double>("texture_size"));

        readLook(context, p);
        mBeachLook.sand = toWorkingColor(context, beach.getVec3("color"));
        mBeachLook.wetDarkening = static_cast<float>(beach.get<double>("wet_darkening"));
        mBeachLook.residue = static_cast<float>(beach.get<double>("residue"));
        mBeachLook.foam = mLook.foamColor;
        readCamera(p.child("camera"));
        mDrySand = mBeachGrid.meanDry(mBeachLook.sand);
        mLooks = {waterLook(), beachLook(), groundLook()};
        // With the textures, the dome shows the renderer's sky: one image for the job.
        mSky = skyDome(mLook, &mSun, mResolution, mNeeds.layers ? &mSkyLayer : nullptr);
    }

    FrameData evaluate(double frame, const Interrupter* interrupt) const override {
        FrameData data;
        evaluateInto(frame, data, interrupt);
        return data;
    }

    /// Reuses the two large map images of `data` (each overwritten whole).
    void evaluateInto(double frame, FrameData& data, const Interrupter* interrupt) const override {
        const double t = frame / mFps;
        const std::vector<longshore::WaveState> waves = mSwash->wavesInFlight(t);
        const std::vector<longshore::WaveState> recent = mSwash->wavesSince(t, mSwash->dryHorizon());
        const bool maps = mNeeds.layers || mNeeds.render || mNeeds.fields;
        const bool surface = mNeeds.surface || mNeeds.render;
        data.frame = frame;
        data.effectState = keepShot(data);
        data.props.clear();
        if (maps) {
            data.layers.resize(mNeeds.layers ? 4 : 2);  // the sheet and sky: the stage's alone
        } else {
            data.layers.clear();
        }
        tbb::this_task_arena::isolate([&] {
            ocean::OceanFrame& f = mScratch.local();
            unsigned outputs = ocean::kDisplacement;
            if (surface) outputs |= ocean::kNormals | ocean::kVelocity;
            mOcean->evaluateInto(t, f, outputs, interrupt);
            tbb::parallel_invoke(
                [&] {
                    if (surface) buildSurface(f, t, waves, data.surface);
                    else data.surface = SurfaceMesh();
                },
                [&] {
                    if (!maps) return;
                    foamLayer(waves, data.layers[0]);
                    tbb::parallel_invoke(
                        [&] { beachLayer(t, recent, data.layers[0].image, data.layers[1]); },
                        [&] {
                            if (data.layers.size() > 2)
                                sheetLayer(waves, data.layers[0], data.layers[2]);
                        });
                    if (mNeeds.fields) heightFields(f, waves, data.layers[0].image, data.fields);
                });
        });
        if (!mNeeds.fields) data.fields.clear();
        data.meshes.clear();
        if (mNeeds.surface || mNeeds.layers) {
            data.meshes.push_back(mBeach);
            data.meshes.push_back(mGround);
        }
        data.camera = cameraAt(frame);
        data.lights.assign(1, mSun);
        data.looks = mLooks;
        data.sky = mSky;
        if (data.layers.size() > 3) data.layers[3] = mSkyLayer;  // into the storage it had
        // The shot's mattes (docs/COMPOSITING.md), from the render's own "shot_masks" layer.
        data.mattes = {{"water", kWaterObject, "", "", false},
                       {"foam_bands", "", kMaskLayer, "foam", false},
                       {"backwash_foam", "", kMaskLayer, "backwash", false},
                       {"wet_sand", "", kMaskLayer, "wet_sand", false},
                       {"dry_sand", "", kMaskLayer, "dry_sand", false},
                       {"sky", kSkyObject, "", "", false}};
    }

    void render(FrameData& data, const RenderSettings& settings) const override;

    ScenePose pose(double frame) const override { return {cameraAt(frame), {}}; }

    /// The render mesh's masks (render()): beach (the dry sand, the object /World/FX/Beach: where
    /// the swash covers it the water is on top, as in the stage), foam,
    /// wet_sand (under the swash, foam-free), dry_sand, backwash (the foam of waves washing
    /// back: the foam layer's backwash channel, where the foam is).
    static constexpr const char* kMaskLayer = "shot_masks";

private:
    static longshore::SwashSettings readSwash(const Params& p) {
        longshore::SwashSettings s;
        s.shore = p.getPoints2("shore");
        bool distinct = false;
        for (const glm::dvec2& q : s.shore) distinct |= glm::length(q - s.shore.front()) > 1e-9;
        if (!distinct) throw ParamError(p.path() + ".shore: needs at least two distinct points");
        s.shoreTension = p.get<double>("shore_tension");
        s.limit = p.get<double>("limit");
        s.trigger = p.get<double>("trigger");
        s.speed = p.get<double>("speed");
        s.spacing = p.get<double>("spacing");
        s.waves = p.get<int>("waves");
        for (const char* key : {"limit", "trigger", "speed", "spacing"})
            if (!(p.get<double>(key) > 0.0)) throw ParamError(p.path() + "." + key + ": must be > 0");
        const Params wave = p.child("wave");
        s.widthStart = wave.get<double>("width_start");
        s.widthEnd = wave.get<double>("width_end");
        s.amplitude = wave.get<double>("amplitude");
        s.amplitudeJitter = wave.get<double>("amplitude_jitter");
        s.lobeLength = wave.get<double>("lobe_length");
        s.drift = wave.get<double>("drift");
        s.height = wave.get<double>("height");
        s.ridgeRadius = wave.get<double>("ridge_radius");
        s.ridgeFront = wave.get<double>("ridge_front");
        s.sheet = wave.get<double>("sheet");
        const Params foam = p.child("foam");
        s.cellSize = foam.get<double>("cell_size");
        s.holeMin = foam.get<double>("hole_min");
        s.holeMax = foam.get<double>("hole_max");
        s.holeGrowth = foam.get<double>("hole_growth");
        s.holeTension = foam.get<double>("tension");
        if (s.holeMin > s.holeMax)
            throw ParamError(foam.path() + ".hole_min: must not exceed hole_max");
        const Params beach = p.child("beach");
        s.slope = beach.get<double>("slope");
        s.dryTime = beach.get<double>("dry_time");
        return s;
    }

    void readCamera(const Params& cam) {
        mMoving = cam.get<std::string>("mode") == "moving";
        mCamPos[0] = cam.getVec3("position");
        mCamTarget[0] = cam.getVec3("target");
        mCamPos[1] = mMoving ? cam.getVec3("end_position") : mCamPos[0];
        mCamTarget[1] = mMoving ? cam.getVec3("end_target") : mCamTarget[0];
        for (int i = 0; i < 2; ++i)
            if (!(glm::length(mCamTarget[i] - mCamPos[i]) > 0.0))
                throw ParamError(cam.path() + (i ? ".end_target" : ".target") +
                                 ": must differ from the camera position");
        mCamera.focalLength = static_cast<float>(cam.get<double>("focal_length"));
        mCamera.horizontalAperture = static_cast<float>(cam.get<double>("horizontal_aperture"));
        mCamera.verticalAperture = static_cast<float>(cam.get<double>("vertical_aperture"));
    }

    void readLook(const EffectContext& context, const Params& p) {
        mSun = readSun(context, p.child("sun"));
        const Params look = p.child("look");
        readWaterColors(context, look, mLook);
        mLook.colorLayer = "look";
        mLook.tileRepeat = 0;
        mLook.hazeDistance = 400.0f;
        mMapResolution = look.get<int>("map_resolution");
        buildLookTable();
    }

    /// The water's USD look (docs/LOOK.md): the calm water's cel colour, emitted, with the foam
    /// layer laid over it as the shot draws it, mix(water, foam, A). The layer holds foam · A
    /// (premultiplied, one colour), so the per-channel gain (foam − water) / foam on its rgb
    /// gives exactly that mix (a foam channel of 0 would leave the water's there).
    MaterialLook waterLook() const {
        MaterialLook m = calmWaterLook(mLook, &mSun, "foam", "A");
        const glm::vec3 foam = glm::max(mLook.foamColor, glm::vec3(1e-3f));
        m.overlayColor = premultipliedOverlayGain(m.color, foam, foam);
        m.seeThroughLayer = "sheet";  // the sand through the swash sheet, as the shot has it
        // The shot lays the foam over the water unlit, as a colour (its render-only look map).
        m.cel.foamMasks.clear();
        m.cel.overLayers = {"foam"};
        return m;
    }

    /// The beach's USD look: the beach layer as it is (sand with its wetness and the backwash
    /// foam, A = 1), emitted like the shot's unlit sand, matte and without a specular (ior 1).
    MaterialLook beachLook() const {
        MaterialLook m;
        m.target = "Beach";
        m.color = glm::vec3(0.0f);
        m.overlayLayer = "beach";
        m.overlayChannel = "A";
        m.overlayColor = glm::vec3(1.0f);
        m.roughness = 1.0f;
        m.ior = 1.0f;
        m.opacity = 1.0f;
        m.emissive = true;
        m.cel.model = "flat";  // the shot draws the sand unlit, in the haze
        m.cel.skyHorizon = mLook.skyHorizon;
        m.cel.hazeDistance = mLook.hazeDistance;
        return m;
    }

    /// The ground's USD look: the dry sand's mean colour, flat and unlit, as the shot draws the
    /// land beyond the beach.
    MaterialLook groundLook() const {
        MaterialLook m = beachLook();
        m.target = "Ground";
        m.color = mDrySand;
        m.overlayLayer.clear();
        m.overlayChannel.clear();
        m.overlayColor = glm::vec3(0.0f);
        return m;
    }

    Camera cameraAt(double frame) const {
        double a = 0.0;
        if (mMoving && mFrames.end > mFrames.start)
            a = smoothstep(0.0, 1.0, (frame - mFrames.start) / double(mFrames.end - mFrames.start));
        const glm::dvec3 pos = glm::mix(mCamPos[0], mCamPos[1], a);
        const glm::dvec3 target = glm::mix(mCamTarget[0], mCamTarget[1], a);
        Camera c = mCamera;
        c.xform.translate = pos;
        c.xform.rotateXYZ = rotateXYZLookAt(pos, target);
        c.focusDistance = static_cast<float>(glm::length(target - pos));
        return c;
    }

    // ---- set-up: shore-space coordinates of every fixed sample, computed once ----

    /// The water's grid over mWaterRect, `spacing` apart, and its far field around it
    /// (core/geometry/far_field.h): the calm sea out to the horizon, under the ground inland.
    void buildWaterGrid(double spacing) {
        const glm::dvec2 size = mWaterRect.hi - mWaterRect.lo;
        mGridNu = gridCount(size.x, spacing, "params.water.mesh_spacing");
        mGridNv = gridCount(size.y, spacing, "params.water.mesh_spacing");
        mXs = farFieldAxis(mWaterRect.lo.x, mWaterRect.hi.x, mGridNu);
        mZs = farFieldAxis(mWaterRect.lo.y, mWaterRect.hi.y, mGridNv);
        mNu = static_cast<int>(mXs.size());
        mNv = static_cast<int>(mZs.size());
        if (double(mNu) * mNv > kMaxSamples)
            throw ParamError("params.water.mesh_spacing: the water mesh would have more than 16M vertices");
        const std::size_t n = static_cast<std::size_t>(mNu) * mNv;
        mVertexShore.resize(n);
        mVertexFade.resize(n);
        tbb::parallel_for(0, mNv, [&](int j) {
            const std::size_t row = static_cast<std::size_t>(j) * mNu;
            shoreSpaceOfRow(mXs, mZs[std::size_t(j)], &mVertexShore[row]);
            for (int i = 0; i < mNu; ++i)
                mVertexFade[row + i] =
                    static_cast<float>(smoothstep(0.0, mOceanFade, -mVertexShore[row + i].y));
        });
    }

    /// Shore space of the points (xs[i], z) (one search, then warm starts along the row).
    void shoreSpaceOfRow(const std::vector<double>& xs, double z, glm::dvec2* out) const {
        const longshore::Shore& shore = mSwash->shore();
        for (std::size_t i = 0; i < xs.size(); ++i) {
            const glm::dvec2 p(xs[i], z);
            out[i] = i == 0 ? shore.shoreSpace(p) : shore.shoreSpaceFrom(p, out[i - 1].x);
        }
    }

    /// The land around the beach: the ground the sand runs on into, flat from the beach's top
    /// (w1) to the horizon and on past both ends of the shore (straight on along its ends'
    /// tangents), kGroundDrop below the beach where the two overlap (so the beach mesh shows),
    /// a coarse grid in shore space: lines every few metres within the beach's reach, the far
    /// field's beyond it.
    void buildGroundMesh() {
        const longshore::Shore& shore = mSwash->shore();
        const double length = shore.length();
        const int ns = std::max(2, static_cast<int>(std::ceil(length / kGroundCell)) + 1);
        const int nw = std::max(2, static_cast<int>(std::ceil((mBeachW1 - mBeachW0) / kGroundCell)) + 1);
        const std::vector<double> ss = farFieldAxis(0.0, length, ns);
        std::vector<double> ws = farFieldAxis(mBeachW0, mBeachW1, nw);
        ws.erase(ws.begin(), ws.begin() + static_cast<std::ptrdiff_t>(ws.size() - nw) / 2);  // none seaward
        SurfaceMesh& m = mGround.mesh;
        mGround.name = "Ground";
        m.nu = static_cast<int>(ss.size());
        m.nv = static_cast<int>(ws.size());
        const double slope = mSwash->settings().slope;
        for (double w : ws)
            for (double sv : ss) {
                const glm::dvec2 p = shore.world(sv, w);
                m.points.emplace_back(float(p.x), float(slope * std::min(w, mBeachW1) - kGroundDrop), float(p.y));
                m.st.emplace_back(float(sv / length), float((w - mBeachW0) / (mBeachW1 - mBeachW0)));
            }
        gridNormals(m);
    }

    void buildBeachMesh(double spacing) {
        const longshore::Shore& shore = mSwash->shore();
        SurfaceMesh& m = mBeach.mesh;
        mBeach.name = "Beach";
        m.nu = gridCount(shore.length(), spacing, "params.water.mesh_spacing");
        m.nv = gridCount(mBeachW1 - mBeachW0, spacing, "params.water.mesh_spacing");
        if (double(m.nu) * m.nv > kMaxSamples)
            throw ParamError("params.water.mesh_spacing: the beach mesh would have more than 16M vertices");
        const double slope = mSwash->settings().slope;
        for (int j = 0; j < m.nv; ++j)
            for (int i = 0; i < m.nu; ++i) {
                const double a = double(i) / (m.nu - 1), b = double(j) / (m.nv - 1);
                const double w = mBeachW0 + b * (mBeachW1 - mBeachW0);
                const glm::dvec2 p = shore.world(a * shore.length(), w);
                m.points.emplace_back(float(p.x), float(slope * w), float(p.y));
                m.st.emplace_back(float(a), float(b));
            }
        gridNormals(m);
    }

    void buildHeightGrid(double voxel) {
        const glm::dvec2 size = mSwashRect.hi - mSwashRect.lo;
        mFieldNx = gridCount(size.x, voxel, "params.water.voxel_size");
        mFieldNz = gridCount(size.y, voxel, "params.water.voxel_size");
        if (double(mFieldNx) * mFieldNz > kMaxSamples)
            throw ParamError("params.water.voxel_size: the height field would have more than 16M samples");
        mVoxel = voxel;
        mFieldShore.resize(static_cast<std::size_t>(mFieldNx) * mFieldNz);
        tbb::parallel_for(0, mFieldNz, [&](int k) {
            mSwash->shore().shoreSpaceRow(mSwashRect.lo + glm::dvec2(0.0, k * voxel),
                                          glm::dvec2(voxel, 0.0), mFieldNx,
                                          &mFieldShore[static_cast<std::size_t>(k) * mFieldNx]);
        });
    }

    /// The render-only colour map's texels: it spans the water mesh's grid in index space (its
    /// st is the vertex's (i, j) over the grid), map_resolution texels across the water
    /// rectangle and as many per line in the far field; each texel's world point and shore space.
    void buildLookTable() {
        mLookW = std::max(2, int(std::lround(double(mMapResolution) * (mNu - 1) / (mGridNu - 1))));
        mLookH = std::max(2, int(std::lround(double(mMapResolution) * (mNv - 1) / (mGridNv - 1))));
        const std::size_t n = static_cast<std::size_t>(mLookW) * mLookH;
        mLookWorld.resize(n);
        mLookShore.resize(n);
        std::vector<double> xs(static_cast<std::size_t>(mLookW));
        for (int x = 0; x < mLookW; ++x) xs[std::size_t(x)] = axisAt(mXs, (x + 0.5) / mLookW * (mNu - 1));
        tbb::parallel_for(0, mLookH, [&](int y) {
            const double z = axisAt(mZs, (1.0 - (y + 0.5) / mLookH) * (mNv - 1));
            std::vector<glm::dvec2> row(xs.size());
            shoreSpaceOfRow(xs, z, row.data());
            for (int x = 0; x < mLookW; ++x) {
                const std::size_t k = static_cast<std::size_t>(y) * mLookW + x;
                mLookWorld[k] = glm::dvec2(xs[std::size_t(x)], z);
                mLookShore[k] = glm::vec2(row[std::size_t(x)]);
            }
        });
    }

    // ---- per frame ----

    void buildSurface(const ocean::OceanFrame& f, double t,
                      const std::vector<longshore::WaveState>& waves, SurfaceMesh& m) const {
        // The waves calm over the water grid's outer metres, into the far field's calm sea.
        const glm::dvec2 rect = mWaterRect.hi - mWaterRect.lo;
        const double calm = std::min(kFarFieldFade, 0.25 * std::min(rect.x, rect.y));
        ocean::buildLinesMeshInto(f, mXs, mZs, mWaterRect.lo + calm, mWaterRect.hi - calm, calm, m);
        const double h = 1e-3;  // s: the vertical rate of the closed-form heights
        const std::vector<longshore::WaveState> before = mSwash->wavesInFlight(t - h);
        const std::vector<longshore::WaveState> after = mSwash->wavesInFlight(t + h);
        const bool vel = m.velocities.size() == m.points.size();
        tbb::parallel_for(0, mNv, [&](int j) {
            for (int i = 0; i < mNu; ++i) {
                const std::size_t k = static_cast<std::size_t>(j) * mNu + i;
                const glm::dvec2 rest(mXs[std::size_t(i)], mZs[std::size_t(j)]);
                const float fade = mVertexFade[k];
                glm::vec3& p = m.points[k];
                const glm::vec3 r(float(rest.x), 0.0f, float(rest.y));
                p = r + (p - r) * fade;
                const glm::dvec2 sw = mVertexShore[k];
                p.y = float(mSwash->waterHeight(sw.x, sw.y, p.y, waves));
                if (vel) {
                    const double up = mSwash->waterHeight(sw.x, sw.y, 0.0, after) -
                                      mSwash->waterHeight(sw.x, sw.y, 0.0, before);
                    m.velocities[k] = m.velocities[k] * fade + glm::vec3(0.0f, float(up / (2 * h)), 0.0f);
                }
            }
        });
        m.accelerations.clear();
        gridNormals(m);
    }

    void foamLayer(const std::vector<longshore::WaveState>& waves, TextureLayer& layer) const {
        layer.name = "foam";
        layer.hasColor = true;
        layer.materialInput = "diffuse";
        layer.floatChannels.clear();
        layer.target.clear();
        layer.repeat = false;
        // The water's st is rest / L + ½; the map covers mSwashRect.
        const glm::dvec2 size = mSwashRect.hi - mSwashRect.lo;
        layer.placement.scale = glm::vec2(glm::dvec2(mPatch) / size);
        layer.placement.rotation = 0.0f;
        layer.placement.translation = glm::vec2((glm::dvec2(-0.5 * mPatch) - mSwashRect.lo) / size);
        longshore::renderWaterFoam(*mSwash, waves, toRect(mSwashRect), mResolution, mLook.foamColor,
                                   layer.image);
    }

    /// The swash sheet's see-through (maps.h renderSheet) on the foam layer's map and placement:
    /// the water's opacity in the stage, so the beach mesh shows through as in the shot.
    void sheetLayer(const std::vector<longshore::WaveState>& waves, const TextureLayer& foam,
                    TextureLayer& layer) const {
        layer.name = "sheet";
        layer.hasColor = false;
        layer.materialInput.clear();  // the look connects it (MaterialLook::seeThroughLayer)
        layer.floatChannels.clear();
        layer.target.clear();
        layer.repeat = false;
        layer.placement = foam.placement;
        longshore::renderSheet(*mSwash, waves, toRect(mSwashRect), foam.image, layer.image);
    }

    void beachLayer(double t, const std::vector<longshore::WaveState>& recent,
                    const Image& waterFoam, TextureLayer& layer) const {
        layer.name = "beach";
        layer.continuousTone = true;  // sand grain
        layer.hasColor = true;
        layer.materialInput = "diffuse";
        layer.floatChannels.clear();
        layer.target = "Beach";
        layer.repeat = false;
        layer.placement = Transform2d();
        longshore::renderBeach(*mSwash, recent, t, mBeachGrid, mBeachLook, waterFoam,
                               toRect(mSwashRect), layer.image);
    }

    void heightFields(const ocean::OceanFrame& f, const std::vector<longshore::WaveState>& waves,
                      const Image& foam, std::vector<HeightField>& out) const {
        out = ocean::regionHeightFields(f, mSwashRect.lo, mVoxel, mFieldNx, mFieldNz);
        HeightField* height = nullptr;
        for (HeightField& h : out)
            if (h.name == "height") height = &h;
        if (!height) return;
        HeightField mask = *height;
        mask.name = "mask";
        const int a = foam.channelIndex("foam");
        tbb::parallel_for(0, mFieldNz, [&](int k) {
            for (int i = 0; i < mFieldNx; ++i) {
                const std::size_t idx = static_cast<std::size_t>(k) * mFieldNx + i;
                const glm::dvec2 sw = mFieldShore[idx];
                const double fade = smoothstep(0.0, mOceanFade, -sw.y);
                height->values[idx] = float(mSwash->waterHeight(sw.x, sw.y, fade * height->values[idx], waves));
                const glm::dvec2 px = toRect(mSwashRect).toPixel(mSwashRect.lo + glm::dvec2(i, k) * mVoxel,
                                                                  foam.width);
                mask.values[idx] = a >= 0 ? longshore::sampleClamped(foam, a, px.x, px.y) : 0.0f;
            }
        });
        std::vector<HeightField> fields{std::move(*height), std::move(mask)};
        out = std::move(fields);
    }

    static longshore::WorldRect toRect(const longshore::WorldRect& r) { return r; }

    double mFps;
    FrameRange mFrames;
    OutputNeeds mNeeds;
    int mResolution;
    std::unique_ptr<longshore::Swash> mSwash;
    std::unique_ptr<ocean::Ocean> mOcean;
    double mPatch = 200.0;
    double mOceanFade = 1.0;
    longshore::WorldRect mWaterRect, mSwashRect;
    double mBeachW0 = 0.0, mBeachW1 = 1.0;
    int mGridNu = 2, mGridNv = 2;  ///< the water grid's own lines over mWaterRect
    std::vector<double> mXs, mZs;   ///< the water mesh's lines: the grid's, with the far field
    int mNu = 2, mNv = 2;           ///< their counts: the water mesh's vertices a side
    std::vector<glm::dvec2> mVertexShore;
    std::vector<float> mVertexFade;
    int mFieldNx = 2, mFieldNz = 2;
    double mVoxel = 1.0;
    std::vector<glm::dvec2> mFieldShore;
    SceneMesh mBeach;
    SceneMesh mGround;   ///< the land beyond the beach, to the horizon
    glm::vec3 mDrySand{0.0f};  ///< the dry sand's mean colour: the ground's
    longshore::BeachGrid mBeachGrid;
    longshore::BeachLook mBeachLook;
    bool mMoving = false;
    glm::dvec3 mCamPos[2], mCamTarget[2];
    Camera mCamera;
    DistantLight mSun;
    ShotLook mLook;
    std::vector<MaterialLook> mLooks;  ///< the water's and the beach's
    SkyLook mSky;
    TextureLayer mSkyLayer;  ///< the dome's environment (with the textures)
    int mMapResolution = 1024;
    int mLookW = 2, mLookH = 2;          ///< the render-only colour map's size
    std::vector<glm::dvec2> mLookWorld;  ///< its texels' world (x, z)
    std::vector<glm::vec2> mLookShore;   ///< and shore space
    mutable tbb::enumerable_thread_specific<ocean::OceanFrame> mScratch;
};

// The shot: the core renderer draws one mesh, so the water and the beach are merged into a
// render-only mesh y = max(water, beach) over the water's grid, whose st spans a colour map of
// sand (beach layer), swash and foam (foam layer) made here.
void LongshoreEffect::render(FrameData& data, const RenderSettings& settings) const {
    FrameData shot;
    shot.frame = data.frame;
    shot.camera = data.camera;
    shot.lights = data.lights;
    SurfaceMesh& m = shot.surface;
    m = data.surface;
    const double slope = mSwash->settings().slope;
    if (m.points.size() == mVertexShore.size()) {
        m.st.resize(m.points.size());
        for (int j = 0; j < m.nv; ++j)
            for (int i = 0; i < m.nu; ++i) {
                const std::size_t k = static_cast<std::size_t>(j) * m.nu + i;
                // The sand up to the beach's top, then the flat ground (buildGroundMesh).
                const float beach = float(slope * std::min(mVertexShore[k].y, mBeachW1));
                if (beach > m.points[k].y) {
                    m.points[k].y = beach;
                    m.normals[k] = glm::vec3(0.0f, 1.0f, 0.0f);  // refined below
                }
                m.st[k] = glm::vec2(float(i) / (m.nu - 1), float(j) / (m.nv - 1));
            }
        gridNormals(m);
    }
    const Image* foam = nullptr;
    const Image* beach = nullptr;
    for (const TextureLayer& l : data.layers) {
        if (l.name == "foam") foam = &l.image;
        if (l.name == "beach") beach = &l.image;
    }
    const double t = data.frame / mFps;
    const std::vector<longshore::WaveState> waves = mSwash->wavesInFlight(t);
    // The highest water on the beach along the shore, in bins of s.
    const int bins = 2048;
    const double length = mSwash->shore().length();
    std::vector<double> reach(bins, -1e300);
    for (int b = 0; b < bins; ++b)
        for (const longshore::WaveState& w : waves)
            if (w.beta < 1.0) reach[b] = std::max(reach[b], mSwash->front(w, (b + 0.5) * length / bins));

    TextureLayer look;
    look.name = "look";
    look.hasColor = true;
    const int nx = mLookW, ny = mLookH;
    look.image = Image(nx, ny, {"R", "G", "B", "A"});
    TextureLayer masks;
    masks.name = kMaskLayer;
    if (settings.aovs) masks.image = Image(nx, ny, {"beach", "foam", "wet_sand", "dry_sand", "backwash"});
    const int backwash = foam ? foam->channelIndex("backwash") : -1;
    const longshore::WorldRect swash = mSwashRect;
    tbb::parallel_for(0, ny, [&](int y) {
        for (int x = 0; x < nx; ++x) {
            const std::size_t k = static_cast<std::size_t>(y) * nx + x;
            const glm::vec2 sw = mLookShore[k];
            const glm::dvec2 world = mLookWorld[k];
            // Beyond the beach's and the swash's maps: the ground's dry sand, calm water.
            const bool alongShore = sw.x >= 0.0f && sw.x <= float(length);
            glm::vec3 sand = mDrySand;
            if (beach && sw.y > mBeachW0 && sw.y <= mBeachW1 && alongShore) {
                const double bx = sw.x / length * beach->width;
                const double by = (mBeachW1 - sw.y) / (mBeachW1 - mBeachW0) * beach->height;
                for (int c = 0; c < 3; ++c) sand[c] = longshore::sampleClamped(*beach, c, bx, by);
            }
            float f = 0.0f, back = 0.0f;
            if (foam && swash.contains(world)) {
                const glm::dvec2 px = swash.toPixel(world, foam->width);
                f = std::min(1.0f, longshore::sampleClamped(*foam, 3, px.x, px.y));
                if (backwash >= 0 && !masks.image.empty())
                    back = std::min(f, longshore::sampleClamped(*foam, backwash, px.x, px.y));
            }
            const int b = std::clamp(int(sw.x / length * bins), 0, bins - 1);
            const bool onBeach = sw.y > 0.0f;
            const bool wetBySwash = onBeach && alongShore && sw.y <= reach[b];
            float* px = &look.image.at(x, y, 0);
            glm::vec3 rgb;
            float a;
            if (onBeach && !wetBySwash) {
                rgb = sand;
                a = 1.0f;
            } else {
                // Water: the foam, and on the beach the sand seen through the thin sheet.
                const float sheet = onBeach ? longshore::kSheetSeeThrough : 0.0f;
                a = f + (1.0f - f) * sheet;
                rgb = a > 0.0f ? (mLook.foamColor * f + sand * ((1.0f - f) * sheet)) / a : glm::vec3(0.0f);
            }
            px[0] = rgb.r;
            px[1] = rgb.g;
            px[2] = rgb.b;
            px[3] = a;
            if (!masks.image.empty()) {
                float* m = &masks.image.at(x, y, 0);
                m[0] = onBeach && !wetBySwash ? 1.0f : 0.0f;  // under the swash: the water
                m[1] = onBeach && !wetBySwash ? 0.0f : f;
                m[2] = wetBySwash ? 1.0f - f : 0.0f;
                m[3] = onBeach && !wetBySwash ? 1.0f : 0.0f;
                m[4] = onBeach && !wetBySwash ? 0.0f : back;
            }
        }
    });
    shot.layers.push_back(std::move(look));
    shot.layers.push_back(std::move(masks));
    // The objects and mattes the AOVs name (the beach by name only: it is merged in the mesh).
    for (const SceneMesh& mesh : data.meshes) shot.meshes.push_back({mesh.name, {}});
    shot.props = data.props;
    shot.mattes = data.mattes;
    ShotLook look2 = mLook;
    look2.objectLayer = kMaskLayer;
    look2.objectChannel = "beach";
    look2.object = "/World/FX/Beach";
    const ShotMotion motion = shotMotion(*this, data, settings);
    renderShotInto(shotStorage(data), shot, settings, look2, &motion);
}

}  // namespace celwater

CELWATER_EXPORT_EFFECT(longshore,
                       "Longshore currents: foamy waves running up a beach and washing back",
                       celwater_schema_longshore, celwater::LongshoreEffect)
