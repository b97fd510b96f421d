/**
 * .. _effect-wake:
 *
 * Wake (:monosp:`wake`)
 * ---------------------
 *
 * The foamy wake of a ship, after section 5 of the paper (Figs. 6–8, 11): a ship moves along a
 * user path on the FFT ocean; behind its stern the wake region WakeR (an isosceles trapezoid,
 * or any polygon) is filled with Voronoi cells whose holes grow from the stern towards the
 * base (eq. 3, u = A d / H), so the foam looks hand-drawn; foam forms (sinusoidal units) and
 * curved ripple lines surround the hull line ShipB; the water is raised in WakeR near the stern
 * (h(u, v) = w1(u) w2(v), eqs. 4–6) and around ShipB (ΔH = H_m(s_c) cos(0.5 π |ShipB(s_c) − p| /
 * r)). Everything moves with the ship (5.3): the sites drift from WakeR's top to its base and
 * spread, leaving a trail that follows the path, in closed form of t = frame / fps. The model is
 * in `src/core/wake/wake.h`; this file reads the parameters and assembles the FrameData.
 *
 * | parameter | type | units | default | range |
 * |---|---|---|---|---|
 * | ship.path | [x, z][] | m | [[0, 0], [200, 0]] | ≥ 2 distinct points |
 * | ship.speed | number | m/s | 6 | 0 – 200 |
 * | ship.offset | number | m (arc length at the first frame) | 0 | any |
 * | ship.length | number | m | 30 | > 0 |
 * | ship.stern_width | number | m | 8 | > 0 |
 * | ship.asset | string | USD file (relative to the job) | "" (none) | – |
 * | shipb.points | [x, z][] | m, ship space (`celwater shipb ASSET` slices them from a hull) | the example boat's waterline | ≥ 3 points |
 * | shipb.height | number | m (peak of ΔH; 0 = off) | 0.35 | 0 – 100 |
 * | shipb.radius | number | m (r) | 3 | > 0 |
 * | shipb.unit | number | m (mean unit of H_m(s)) | 3 | > 0 |
 * | wake.height | number | m (peak of h; 0 = off) | 0.5 | 0 – 100 |
 * | wake.length | number | m (0 = ship.length / 2) | 0 | ≥ 0 |
 * | wake.top_width | number | m (0 = 1.2 stern width) | 0 | ≥ 0 |
 * | wake.base_width | number | m (0 = 1.6 stern width) | 0 | ≥ 0 |
 * | wake.polygon | [x, z][] | m, ship space (replaces the trapezoid) | [] | 0 or ≥ 3 points |
 * | wake.speed | number | m/s (site drift, top → base) | 6 | > 0 |
 * | wake.cells | integer | sites in WakeR | 60 | 1 – 20000 |
 * | wake.hole_amplitude | number | – (A) | 0.8 | 0 – 1 |
 * | wake.hole_tension | number | – | 0 | −1 – 1 |
 * | wake.trail | number | s of foam behind the base | 8 | ≥ 0 |
 * | forms.width | number | m | 1.2 | ≥ 0 |
 * | forms.unit | number | m | 2 | > 0 |
 * | forms.flow | number | m/s along ShipB | 1.5 | any |
 * | ripples.count | integer | lines | 3 | 0 – 64 |
 * | ripples.width | number | m | 0.3 | ≥ 0 |
 * | ripples.speed | number | m/s outwards | 1 | ≥ 0 |
 * | ripples.life | number | s | 3 | > 0 |
 * | kelvin.amplitude | number | m (0 = off) | 0 | 0 – 100 |
 * | kelvin.width | number | m | 2 | > 0 |
 * | kelvin.length | number | m (1/e) | 60 | > 0 |
 * | map.size | number | m (side of the wake maps) | 120 | ≥ 1 |
 * | map.margin | number | m ahead of the bow | 4 | ≥ 0 |
 * | mesh.spacing | number | m (0 = the ocean's) | 0 | ≥ 0 |
 * | mesh.margin | number | m around the path | 60 | ≥ 0 |
 * | mesh.max_vertices | integer | per side | 1025 | 2 – 8193 |
 * | vdb.size | number | m (0 = 8 ship lengths) | 0 | ≥ 0 |
 * | ocean.* | – | the ocean effect's wave parameters (grid, patch_size, wind_speed, …) | as there | |
 * | look.* | – | water_deep, water_shallow, foam, sky_zenith, sky_horizon (sRGB), cel_bands | as the ocean | |
 * | sun.* | – | elevation, azimuth (deg), color (sRGB), intensity | as the ocean | |
 * | camera.mode | string | fixed, follow, up_and_away | fixed | – |
 * | camera.position, camera.target | number[3] | m (world; ship space unless fixed) | [−50, 20, −12], [25, 0, 4] | |
 * | camera.rise, camera.retreat | number | m/s (up_and_away) | 2, 3 | |
 * | camera.focal_length, horizontal_aperture, vertical_aperture | number | mm | 35, 36, 20.25 | |
 * | props | object[] | other assets on paths (name, asset, path, speed, offset, height, bob, bob_period) | [] | |
 *
 * Ship space: x forward (bow at +length/2), y up, z to the side (the asset's local axes).
 * The job's `seed` picks the sites, the form and peak units and the ripple dashes;
 * `output.resolution` sets the wake maps' and the ocean maps' size.
 *
 * Outputs per frame
 * - surface: the ocean tiled over the ship's whole path (a grid of `mesh.spacing` over the
 *   bounding box of the ship's positions over the job, plus `mesh.margin`), raised by the wake
 *   and ShipB (and Kelvin) terms near the ship only: elsewhere it is the ocean's surface, sample
 *   for sample, calming over the grid's outer 40 m (kFarFieldFade). Around the grid its far
 *   field (core/geometry/far_field.h) takes the calm sea to the horizon: lines farther and
 *   farther apart, out to 9 km, so no shot sees the sea end. st = rest / patch_size + ½ (the
 *   ocean's maps repeat).
 * - layers: `wake` (placed, not repeating: follows the ship; channels R, G, B = foam colour ×
 *   foam, A = foam, and data masks `foam` (union), `holes` (wake cells), `forms`, `ripples`,
 *   `whitecaps` (the ocean's foam under the map), `hull` (inside ShipB: a holdout)); the ocean's
 *   `displacement` and `foam`. The wake layer's placement maps the mesh's st onto the map.
 * - fields: `height` (ocean + raise) and `mask` (union foam) on a world square of `vdb.size`
 *   around the ship, voxel = the ocean's sample spacing, aligned to its grid.
 * - props: `/World/Ship` (ship.asset) on the path, heading along it, and every `props` entry.
 * - camera by camera.mode; the sun; render: the core renderer with the ocean's and the wake's
 *   foam and the ship drawn from its asset's meshes (cel-shaded, cut by the water), with the
 *   AOVs; mattes (docs/COMPOSITING.md): water, foam (the wake map's union), trail_foam (its
 *   holes), hull_forms, ripples, whitecaps (the ocean's foam), ship, one per prop, sky.
 * - `looks`: the water's USD material (docs/LOOK.md): the ocean's emitted colour of calm water,
 *   the wake map's foam laid over it (the renderer's mix, by a per-channel gain); `sky`: the
 *   ocean's dome, with the textures its layer "sky" (the renderer's sky, latitude-longitude).
 *
 * Example job (examples/wake.json): a 30 m boat on a gentle S curve at 6 m/s.
 */
#include <celwater/effect.h>

#include "core/geometry/far_field.h"
#include "core/math/xform.h"
#include "core/ocean/ocean.h"
#include "core/ocean/ocean_frame.h"
#include "core/ocean/ocean_params.h"
#include "core/render/aov.h"
#include "core/render/look_params.h"
#include "core/render/shot.h"
#include "core/scene/path_motion.h"
#include "core/wake/wake.h"

#include <tbb/blocked_range.h>
#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_invoke.h>
#include <tbb/task_arena.h>

#include <glm/geometric.hpp>

#include <algorithm>
#include <cmath>
#include <memory>
#include <string>

extern const char* const celwater_schema_wake;

namespace celwater {
namespace {

/// The trapezoid of 5.1 in ship space: top at the stern, `length` long.
foam::Ring trapezoid(double stern, double length, double top, double base) {
    return {{stern, 0.5 * top}, {stern - length, 0.5 * base}, {stern - length, -0.5 * base},
            {stern, -0.5 * top}};
}

wake::WakeSettings readWake(const EffectContext& context) {
    const Params& p = context.params;
    const Params ship = p.child("ship"), shipb = p.child("shipb"), w = p.child("wake");
    wake::WakeSettings s;
    s.seed = context.seed;
    s.shipLength = ship.get<double>("length");
    s.sternWidth = ship.get<double>("stern_width");
    const std::vector<glm::dvec2> polygon = w.getPoints2("polygon");
    if (!polygon.empty() && polygon.size() < 3)
        throw ParamError(w.path() + ".polygon: expected no points or at least 3");
    const double length = w.get<double>("length") > 0.0 ? w.get<double>("length")
                                                          : 0.5 * s.shipLength;
    const double top = w.get<double>("top_width") > 0.0 ? w.get<double>("top_width")
                                                         : 1.2 * s.sternWidth;
    const double base = w.get<double>("base_width") > 0.0 ? w.get<double>("base_width")
                                                           : 1.6 * s.sternWidth;
    s.region = polygon.empty() ? trapezoid(-0.5 * s.shipLength, length, top, base) : polygon;
    s.raise = w.get<double>("height");
    s.driftSpeed = w.get<double>("speed");
    s.cells = w.get<int>("cells");
    s.holeAmplitude = w.get<double>("hole_amplitude");
    s.holeTension = w.get<double>("hole_tension");
    s.trail = w.get<double>("trail");
    s.shipb = shipb.getPoints2("points");
    s.shipbHeight = shipb.get<double>("height");
    s.shipbRadius = shipb.get<double>("radius");
    s.shipbUnit = shipb.get<double>("unit");
    const Params forms = p.child("forms"), ripples = p.child("ripples"), kelvin = p.child("kelvin");
    s.formWidth = forms.get<double>("width");
    s.formUnit = forms.get<double>("unit");
    s.formFlow = forms.get<double>("flow");
    s.ripples = ripples.get<int>("count");
    s.rippleWidth = ripples.get<double>("width");
    s.rippleSpeed = ripples.get<double>("speed");
    s.rippleLife = ripples.get<double>("life");
    s.kelvinAmplitude = kelvin.get<double>("amplitude");
    s.kelvinWidth = kelvin.get<double>("width");
    s.kelvinLength = kelvin.get<double>("length");
    const Params map = p.child("map");
    s.mapSize = map.get<double>("size");
    s.mapMargin = map.get<double>("margin");
    return s;
}

PathMotion readShipPath(const EffectContext& context) {
    const Params ship = context.params.child("ship");
    const double t0 = context.frames.start / context.frames.fps;
    try {
        return PathMotion(ship.getPoints2("path"), ship.get<double>("speed"),
                          ship.get<double>("offset"), t0);
    } catch (const std::invalid_argument&) {
        throw ParamError(ship.path() + ".path: expected at least two distinct points");
    }
}

/// A grid over a world rectangle: its corner, spacing and vertex counts.
struct Grid {
    glm::dvec2 lo{0.0};
    double spacing = 1.0;
    int nu = 2, nv = 2;
    glm::dvec2 hi() const { return lo + spacing * glm::dvec2(nu - 1, nv - 1); }
};

/// Vertices on the ocean's own sample lattice (x = −L/2 + i L/N) where the spacing allows, so
/// that far from the ship the mesh is the ocean's samples themselves.
Grid alignedGrid(glm::dvec2 lo, glm::dvec2 hi, double spacing, double patch, int maxPerSide) {
    Grid g;
    g.spacing = spacing;
    const double widest = std::max(hi.x - lo.x, hi.y - lo.y);
    if (widest / g.spacing + 2.0 > maxPerSide)
        g.spacing = std::ceil(widest / (maxPerSide - 2) / spacing) * spacing;
    g.lo = glm::floor((lo + 0.5 * patch) / g.spacing) * g.spacing - 0.5 * patch;
    g.nu = std::max(2, static_cast<int>(std::ceil((hi.x - g.lo.x) / g.spacing)) + 1);
    g.nv = std::max(2, static_cast<int>(std::ceil((hi.y - g.lo.y) / g.spacing)) + 1);
    return g;
}

}  // namespace

class WakeEffect : public Effect {
public:
    explicit WakeEffect(const EffectContext& context)
        : mFps(context.frames.fps), mResolution(context.resolution), mNeeds(context.needs) {
        const Params& p = context.params;
        if (!(mFps > 0.0)) throw ParamError("frames.fps: expected a number > 0");
        mShipAsset = p.child("ship").get<std::string>("asset");
        if (auto found = context.assets.find(p.child("ship").path() + ".asset");
            found != context.assets.end())
            mShipMesh = found->second;
        try {
            mModel = std::make_unique<wake::WakeModel>(readWake(context), readShipPath(context));
        } catch (const std::invalid_argument& e) {
            throw ParamError(p.path() + ".wake: " + e.what());
        }
        const ocean::OceanSettings waves = ocean::readWaveSettings(p.child("ocean"), context.seed);
        mPatch = waves.patchSize;
        mOcean = std::make_unique<ocean::Ocean>(waves);
        mOutputs = ocean::kDisplacement | ocean::kFoam;
        if (mNeeds.surface) mOutputs |= ocean::kNormals | ocean::kVelocity;
        mProps = readPropTracks(p, context.frames.start / mFps, context.seed, context.assets);
        readLayout(context);
        mFirstTime = context.frames.start / mFps;
        readCamera(p.child("camera"));
        mSun = readSun(context, p.child("sun"));
        readWaterColors(context, p.child("look"), mLook);
        mLook.tileRepeat = 0;  // the mesh already spans the path: no copies of it
        mLook.foamLayers = {"foam", "wake"};
        mMattes = wakeMattes();
        mWaterLook = wakeWaterLook();
        // With the textures, the dome shows the renderer's sky: one image for the job.
        mSky = skyDome(mLook, &mSun, mResolution, mNeeds.layers ? &mSkyLayer : nullptr);
    }

    FrameData evaluate(double frame, const Interrupter* interrupt) const override {
        FrameData data;
        evaluateInto(frame, data, interrupt);
        return data;
    }

    /// Reuses the wake map's image, the ocean maps' and the mesh's storage of the FrameData it is
    /// given (overwritten whole): a 2048² wake map is 170 MB, and fresh pages cost more than
    /// drawing it.
    void evaluateInto(double frame, FrameData& data, const Interrupter* interrupt) const override {
        Image spare;
        TextureLayer displacement, foam, sky;  // the ocean's maps and the dome, storage reused
        SurfaceMesh mesh = std::move(data.surface);
        for (TextureLayer& l : data.layers)
            if (l.name == "wake") spare = std::move(l.image);
            else if (l.name == "displacement") displacement = std::move(l);
            else if (l.name == "foam") foam = std::move(l);
            else if (l.name == "sky") sky = std::move(l);
        std::shared_ptr<void> shot = keepShot(data);
        data = FrameData();
        data.effectState = std::move(shot);
        data.frame = frame;
        const double t = frame / mFps;
        const PathPose pose = mModel->ship().pose(t);
        tbb::this_task_arena::isolate([&] {
            ocean::OceanFrame& f = mScratch.local();
            mOcean->evaluateInto(t, f, mOutputs, interrupt);
            TextureLayer wakeLayer;
            wakeLayer.image = std::move(spare);
            tbb::parallel_invoke(
                [&] { if (mNeeds.surface) surface(f, pose, t, mesh); },
                [&] { if (mNeeds.layers || mNeeds.fields) wakeMap(f, pose, t, wakeLayer); },
                [&] { if (mNeeds.layers) ocean::displacementLayerInto(f, mResolution, displacement); },
                [&] { if (mNeeds.layers) ocean::foamLayerInto(f, mResolution, foam); });
            if (mNeeds.surface) data.surface = std::move(mesh);
            if (mNeeds.fields) data.fields = fields(f, pose, t, wakeLayer.image);
            // The wake map drives the material's diffuse: it goes first.
            if (mNeeds.layers) {
                data.layers.push_back(std::move(wakeLayer));
                data.layers.push_back(std::move(displacement));
                data.layers.push_back(std::move(foam));
                sky = mSkyLayer;
                data.layers.push_back(std::move(sky));
            }
        });
        data.looks.push_back(mWaterLook);
        data.sky = mSky;
        data.camera = camera(pose, t);
        data.lights.push_back(mSun);
        data.props = props(pose, t);
        data.mattes = mMattes;
    }

    void render(FrameData& data, const RenderSettings& settings) const override {
        const ShotMotion motion = shotMotion(*this, data, settings);
        renderShotInto(shotStorage(data), data, settings, mLook, &motion);
    }

    ScenePose pose(double frame) const override {
        const double t = frame / mFps;
        const PathPose at = mModel->ship().pose(t);
        ScenePose out;
        out.camera = camera(at, t);
        for (const Prop& p : props(at, t)) out.props.push_back(p.xform);
        return out;
    }

private:
    /// The ship on its path, then every `props` entry.
    std::vector<Prop> props(const PathPose& pose, double t) const {
        std::vector<Prop> out;
        Prop ship;
        ship.path = "Ship";
        ship.asset = mShipAsset;
        ship.mesh = mShipMesh;
        ship.xform.translate = glm::dvec3(pose.position.x, 0.0, pose.position.y);
        ship.xform.rotateXYZ = glm::vec3(0.0f, static_cast<float>(pose.headingDegrees()), 0.0f);
        out.push_back(std::move(ship));
        for (const PropTrack& track : mProps) out.push_back(track.at(t));
        return out;
    }

    /// The shot's mattes (docs/COMPOSITING.md): the wake map's masks on the water, the ocean's
    /// whitecaps everywhere, the ship, every prop and the sky.
    std::vector<MatteElement> wakeMattes() const {
        std::vector<MatteElement> m = {
            {"water", kWaterObject, "", "", false},
            {"foam", kWaterObject, "wake", "foam", false},
            {"trail_foam", kWaterObject, "wake", "holes", false},
            {"hull_forms", kWaterObject, "wake", "forms", false},
            {"ripples", kWaterObject, "wake", "ripples", false},
            {"whitecaps", kWaterObject, "foam", "foam", false},
            {"ship", "/World/Ship", "", "", false}};
        for (const PropTrack& track : mProps) m.push_back({track.name, "/World/Props/" + track.name, "", "", false});
        m.push_back({"sky", kSkyObject, "", "", false});
        return m;
    }

    void readLayout(const EffectContext& context) {
        const Params& p = context.params;
        const Params mesh = p.child("mesh");
        const double oceanSpacing = mPatch / p.child("ocean").get<int>("grid");
        const double spacing =
            mesh.get<double>("spacing") > 0.0 ? mesh.get<double>("spacing") : oceanSpacing;
        // The ship's positions over the job, plus the margin (and the map, which follows it).
        glm::dvec2 lo(std::numeric_limits<double>::max()), hi = -lo;
        const FrameRange& r = context.frames;
        const int steps = std::max(2, std::min(100000, (r.end - r.start) * 4 + 2));
        for (int k = 0; k <= steps; ++k) {
            const double frame = r.start + (r.end - r.start) * double(k) / steps;
            const glm::dvec2 at = mModel->ship().pose(frame / mFps).position;
            lo = glm::min(lo, at);
            hi = glm::max(hi, at);
        }
        const double margin = mesh.get<double>("margin") + mModel->settings().shipLength;
        mMesh = alignedGrid(lo - margin, hi + margin, spacing, mPatch,
                            mesh.get<int>("max_vertices"));
        mXs = farFieldAxis(mMesh.lo.x, mMesh.hi().x, mMesh.nu);
        mZs = farFieldAxis(mMesh.lo.y, mMesh.hi().y, mMesh.nv);
        mFar = static_cast<int>(farFieldOffsets(mMesh.spacing).size());
        const double vdbSize = p.child("vdb").get<double>("size") > 0.0
                                   ? p.child("vdb").get<double>("size")
                                   : 8.0 * mModel->settings().shipLength;
        mVoxel = oceanSpacing;
        mVdbCount = std::max(2, static_cast<int>(std::ceil(vdbSize / mVoxel)) + 1);
        if (mVdbCount > 4097)
            throw ParamError(p.path() + ".vdb.size: more than 4097 voxels per side at the "
                             "ocean's spacing of " + std::to_string(oceanSpacing) + " m");
        mModel->raiseBounds(mRaiseLo, mRaiseHi);
    }

    void readCamera(const Params& cam) {
        const std::string mode = cam.get<std::string>("mode");
        mCameraMode = mode == "follow" ? CameraMode::Follow
                      : mode == "up_and_away" ? CameraMode::UpAndAway : CameraMode::Fixed;
        mCamPosition = cam.getVec3("position");
        mCamTarget = cam.getVec3("target");
        if (glm::length(mCamTarget - mCamPosition) <= 0.0)
            throw ParamError(cam.path() + ".target: must differ from camera.position");
        mRise = cam.get<double>("rise");
        mRetreat = cam.get<double>("retreat");
        mLens.focalLength = static_cast<float>(cam.get<double>("focal_length"));
        mLens.horizontalAperture = static_cast<float>(cam.get<double>("horizontal_aperture"));
        mLens.verticalAperture = static_cast<float>(cam.get<double>("vertical_aperture"));
    }

    Camera camera(const PathPose& pose, double t) const {
        Camera c = mLens;
        glm::dvec3 position = mCamPosition, target = mCamTarget;
        if (mCameraMode != CameraMode::Fixed) {
            glm::dvec3 local = mCamPosition;
            if (mCameraMode == CameraMode::UpAndAway) {
                const double tau = t - mFirstTime;
                local += glm::dvec3(-mRetreat * tau, mRise * tau, 0.0);
            }
            auto toWorld = [&](const glm::dvec3& l) {
                const glm::dvec2 w = pose.toWorld({l.x, l.z});
                return glm::dvec3(w.x, l.y, w.y);
            };
            position = toWorld(local);
            target = toWorld(mCamTarget);
        }
        c.xform.translate = position;
        c.xform.rotateXYZ = rotateXYZLookAt(position, target);
        c.focusDistance = static_cast<float>(glm::length(target - position));
        return c;
    }

    /// The world box outside which the raise is 0 at `pose`: the ship-space box's corners,
    /// transformed (the mesh and the height field skip the raise beyond it).
    void raiseBox(const PathPose& pose, glm::dvec2& lo, glm::dvec2& hi) const {
        lo = glm::dvec2(std::numeric_limits<double>::max());
        hi = -lo;
        for (glm::dvec2 c : {mRaiseLo, mRaiseHi, glm::dvec2(mRaiseLo.x, mRaiseHi.y),
                             glm::dvec2(mRaiseHi.x, mRaiseLo.y)}) {
            lo = glm::min(lo, pose.toWorld(c));
            hi = glm::max(hi, pose.toWorld(c));
        }
    }

    /// The ocean over the path, raised near the ship (normals and velocities of the raise by
    /// central differences of its closed form), into `m` (its arrays reused).
    void surface(const ocean::OceanFrame& f, const PathPose& pose, double t, SurfaceMesh& m) const {
        // The waves calm over the grid's outer kFarFieldFade metres (at most a quarter of it).
        const glm::dvec2 size = mMesh.hi() - mMesh.lo;
        const double fade = std::min(kFarFieldFade, 0.25 * std::min(size.x, size.y));
        ocean::buildLinesMeshInto(f, mXs, mZs, mMesh.lo + fade, mMesh.hi() - fade, fade, m);
        glm::dvec2 lo, hi;
        raiseBox(pose, lo, hi);
        const int i0 = std::max(0, int(std::floor((lo.x - mMesh.lo.x) / mMesh.spacing)));
        const int i1 = std::min(mMesh.nu - 1, int(std::ceil((hi.x - mMesh.lo.x) / mMesh.spacing)));
        const int j0 = std::max(0, int(std::floor((lo.y - mMesh.lo.y) / mMesh.spacing)));
        const int j1 = std::min(mMesh.nv - 1, int(std::ceil((hi.y - mMesh.lo.y) / mMesh.spacing)));
        if (i0 > i1 || j0 > j1) return;
        const double h = 0.25 * mMesh.spacing, dt = 1e-3;
        const PathPose before = mModel->ship().pose(t - dt), after = mModel->ship().pose(t + dt);
        const bool vel = !m.velocities.empty();
        tbb::parallel_for(tbb::blocked_range<int>(j0, j1 + 1), [&](const tbb::blocked_range<int>& r) {
            for (int j = r.begin(); j != r.end(); ++j) {
                for (int i = i0; i <= i1; ++i) {
                    const glm::dvec2 w = mMesh.lo + mMesh.spacing * glm::dvec2(i, j);
                    const double z = mModel->raise(pose, w, t);
                    if (z == 0.0) continue;
                    const std::size_t q = std::size_t(j + mFar) * mXs.size() + std::size_t(i + mFar);
                    m.points[q].y += static_cast<float>(z);
                    const double gx = (mModel->raise(pose, w + glm::dvec2(h, 0), t) -
                                       mModel->raise(pose, w - glm::dvec2(h, 0), t)) / (2 * h);
                    const double gz = (mModel->raise(pose, w + glm::dvec2(0, h), t) -
                                       mModel->raise(pose, w - glm::dvec2(0, h), t)) / (2 * h);
                    // Tilt the ocean's normal by the raise's slope.
                    const glm::dvec3 n0(m.normals[q]);
                    const glm::dvec3 n = glm::normalize(n0 - n0.y * glm::dvec3(gx, 0.0, gz));
                    m.normals[q] = glm::vec3(n);
                    if (vel)
                        m.velocities[q].y += static_cast<float>(
                            (mModel->raise(after, w, t + dt) - mModel->raise(before, w, t - dt)) /
                            (2 * dt));
                }
            }
        });
    }

    /// The wake map into `layer` (its image's storage reused).
    void wakeMap(const ocean::OceanFrame& f, const PathPose& pose, double t,
                 TextureLayer& layer) const {
        layer.name = "wake";
        layer.hasColor = true;
        layer.materialInput = "diffuse";
        layer.repeat = false;
        layer.placement = mModel->placement(pose, mPatch);
        const double toSamples = f.n / mPatch;
        auto caps = [&](glm::dvec2 w0, glm::dvec2 step, int count, float* out) {
            ocean::samplePeriodicRow(f.foam, f.n, (w0.x + 0.5 * mPatch) * toSamples,
                                     (w0.y + 0.5 * mPatch) * toSamples, step.x * toSamples,
                                     step.y * toSamples, count, out);
        };
        mModel->renderMap(t, mResolution, mLook.foamColor, caps, layer.image);
    }

    /// Height and union foam on a world square around the ship, on the ocean's lattice.
    std::vector<HeightField> fields(const ocean::OceanFrame& f, const PathPose& pose, double t,
                                    const Image& map) const {
        const double half = 0.5 * (mVdbCount - 1) * mVoxel;
        const glm::dvec2 origin =
            glm::floor((pose.position - half + 0.5 * mPatch) / mVoxel) * mVoxel - 0.5 * mPatch;
        std::vector<HeightField> out =
            ocean::regionHeightFields(f, origin, mVoxel, mVdbCount, mVdbCount);
        if (out.size() < 2) return out;
        const int foamCh = map.channelIndex("foam");
        glm::dvec2 lo, hi;
        raiseBox(pose, lo, hi);
        const std::size_t nc = map.channels.size();
        tbb::parallel_for(0, mVdbCount, [&](int k) {
            // A row's map texels are found (and prefetched) first, then read: neighbouring
            // voxels are several texels apart, so every read misses the cache, and the misses
            // overlap instead of waiting one by one.
            std::vector<std::ptrdiff_t> texel(static_cast<std::size_t>(mVdbCount), -1);
            for (int i = 0; i < mVdbCount; ++i) {
                const glm::dvec2 w = origin + mVoxel * glm::dvec2(i, k);
                const std::size_t q = std::size_t(k) * mVdbCount + i;
                if (w.x >= lo.x && w.x <= hi.x && w.y >= lo.y && w.y <= hi.y)
                    out[0].values[q] += static_cast<float>(mModel->raise(pose, w, t));
                if (foamCh < 0) continue;
                const glm::dvec2 px = mModel->shipToMap(pose.toLocal(w), map.width);
                const int x = int(std::floor(px.x)), y = int(std::floor(px.y));
                if (x < 0 || y < 0 || x >= map.width || y >= map.height) continue;
                texel[std::size_t(i)] =
                    static_cast<std::ptrdiff_t>((std::size_t(y) * map.width + x) * nc + foamCh);
                __builtin_prefetch(&map.pixels[std::size_t(texel[std::size_t(i)])]);
            }
            for (int i = 0; i < mVdbCount; ++i) {
                if (texel[std::size_t(i)] < 0) continue;
                float& m = out[1].values[std::size_t(k) * mVdbCount + i];
                m = std::max(m, map.pixels[std::size_t(texel[std::size_t(i)])]);
            }
        });
        return out;
    }

    /// The USD look (docs/LOOK.md): the ocean's emitted cel colour of calm water, the wake map's
    /// foam over it. The map's R, G, B are look.foam × foam (premultiplied), so a per-channel
    /// gain of (lit foam − water) / look.foam makes UsdUVTexture's scale/bias give
    /// water + foam · (lit foam − water): the renderer's mix, from the map's union foam.
    MaterialLook wakeWaterLook() const {
        MaterialLook m = calmWaterLook(mLook, &mSun, "wake", "A");
        m.overlayColor = premultipliedOverlayGain(m.color, m.overlayColor, mLook.foamColor);
        // The shot's foam: the ocean's whitecaps everywhere, the map's union foam (A) on it.
        m.cel.foamMasks = {{"foam", "foam"}, {"wake", "A"}};
        return m;
    }

    enum class CameraMode { Fixed, Follow, UpAndAway };

    double mFps;
    int mResolution;
    OutputNeeds mNeeds;
    std::string mShipAsset;
    std::shared_ptr<const AssetMesh> mShipMesh;  ///< drawn in the shot (null: none, or unreadable)
    std::vector<MatteElement> mMattes;
    std::unique_ptr<wake::WakeModel> mModel;
    std::unique_ptr<ocean::Ocean> mOcean;
    unsigned mOutputs = 0;
    double mPatch = 200.0;
    std::vector<PropTrack> mProps;
    Grid mMesh;
    std::vector<double> mXs, mZs;  ///< the mesh's lines: mMesh's, with the far field around
    int mFar = 0;                  ///< far field lines before mMesh's first, each way
    glm::dvec2 mRaiseLo{0.0}, mRaiseHi{0.0};
    double mVoxel = 1.0;
    int mVdbCount = 2;
    CameraMode mCameraMode = CameraMode::Fixed;
    glm::dvec3 mCamPosition{0.0}, mCamTarget{0.0};
    double mRise = 0.0, mRetreat = 0.0;
    double mFirstTime = 0.0;  ///< the job's first frame, s: up_and_away starts there
    Camera mLens;
    DistantLight mSun;
    ShotLook mLook;
    MaterialLook mWaterLook;
    SkyLook mSky;
    TextureLayer mSkyLayer;  ///< the dome's environment (with the textures)
    mutable tbb::enumerable_thread_specific<ocean::OceanFrame> mScratch;
};

}  // namespace celwater

CELWATER_EXPORT_EFFECT(wake, "Foamy wake of a ship on the FFT ocean (paper section 5)",
                       celwater_schema_wake, celwater::WakeEffect)
