/**
 * .. _effect-caustics:
 *
 * Caustics (:monosp:`caustics`)
 * -----------------------------
 *
 * Water caustics seen from underwater, after section 4 of the paper (Fig. 3, 4, 5, 10): a
 * Voronoi diagram of uniformly distributed sites, its edges drawn as curvy cardinal-spline lines
 * (eq. 2) of sinusoidally varying width with round corners inside the cells, mapped on a flat
 * water plane; a background image of the sky with the sun; light-scattering beams (ScatI) from
 * the sun into the deep water; all projected through a camera below the surface. The Voronoi
 * diagram is built once per job; its vertices move on small ellipses (4.3), the beams sway and
 * the light near the sun pulses, all in closed form of t = frame / fps, so any frame can be
 * computed alone. The generators are in `src/core/caustics/` (caustic_texture.h, scatter.h,
 * underwater.h); this file reads the parameters and assembles the FrameData.
 *
 * | parameter | type | units | default | range | animatable |
 * |---|---|---|---|---|---|
 * | cells | integer | sites per tile | 100 | 1 – 20000 | no |
 * | tileable | boolean | – | true | – | no |
 * | loop_period | number | s (0 = off) | 0 | 0 – 100000 | no |
 * | line.color | number[3] | sRGB | [0.9, 0.98, 1.0] | 0 – 1 each | no |
 * | line.width | number | px at 1024 | 5 | 0 – 64 | no |
 * | line.width_amplitude | number | – (relative) | 0.45 | 0 – 1 | no |
 * | line.width_frequency | number | cycles per edge | 1 | 0 – 16 | no |
 * | line.u1 | number | – (eq. 2) | 0.33 | 0.01 – 0.99, < u2 | no |
 * | line.u2 | number | – (eq. 2) | 0.67 | 0.01 – 0.99, > u1 | no |
 * | line.perturbation | number | fraction of edge length | 0.12 | 0 – 0.5 | no |
 * | line.tension | number | – | 0 | −1 – 1 | no |
 * | corner.enabled | boolean | – | true | – | no |
 * | corner.radius | number | px at 1024 | 24 | 0 – 64 | no |
 * | motion.radius_x | number | px at 1024 | 5 | 0 – 100 | no |
 * | motion.radius_y | number | px at 1024 | 3 | 0 – 100 | no |
 * | motion.period | number | s | 4 | 0.01 – 100000 | no |
 * | motion.period_jitter | number | – (relative) | 0.3 | 0 – 0.9 | no |
 * | sky.sun | number[2] | fraction of view (x →right, y →down) | [0.5, 0.25] | 0 – 1 | no |
 * | sky.sun_radius | number | fraction of view height | 0.035 | 0 – 1 | no |
 * | sky.glow_radius | number | fraction of view height | 0.45 | 0 – 4 | no |
 * | sky.top_color | number[3] | sRGB | [0.25, 0.62, 0.74] | 0 – 1 each | no |
 * | sky.bottom_color | number[3] | sRGB | [0.0, 0.22, 0.38] | 0 – 1 each | no |
 * | sky.sun_color | number[3] | sRGB | [1.0, 0.99, 0.92] | 0 – 1 each | no |
 * | sky.glow_color | number[3] | sRGB | [0.62, 0.89, 0.9] | 0 – 1 each | no |
 * | sky.sun_intensity | number | – | 1 | 0 – 100000 | no |
 * | scatter.beams | integer | m1 | 7 | 0 – 64 | no |
 * | scatter.spread | number | degrees | 50 | 0 – 89 | no |
 * | scatter.beam_width | number | degrees (Δ) | 2.2 | 0.01 – 45 | no |
 * | scatter.h1 | number | fraction of height from bottom | 0.38 | 0 – 1, < h2 | no |
 * | scatter.h2 | number | fraction of height from bottom | 0.45 | 0 – 1, < 1 − sky.sun[1] | no |
 * | scatter.central_beams | integer | beams | 3 | 0 – 64, ≤ beams | no |
 * | scatter.beam_color | number[3] | sRGB | [0.75, 0.94, 0.96] | 0 – 1 each | no |
 * | scatter.beam_opacity | number | – | 0.22 | 0 – 1 | no |
 * | scatter.beam_fade | number | – | 0.8 | 0 – 1 | no |
 * | scatter.bright_color | number[3] | sRGB | [1.0, 0.99, 0.9] | 0 – 1 each | no |
 * | scatter.dark_color | number[3] | sRGB | [0.62, 0.89, 0.9] | 0 – 1 each | no |
 * | scatter.near_opacity | number | – | 0.55 | 0 – 1 | no |
 * | scatter.opacity | number | – | 1 | 0 – 1 | no |
 * | scatter.sway_amplitude | number | degrees | 3 | 0 – 45 | no |
 * | scatter.sway_period | number | s | 5 | 0.01 – 100000 | no |
 * | scatter.pulse_period | number | s | 3 | 0.01 – 100000 | no |
 * | scatter.pulse_amount | number | – (relative) | 0.25 | 0 – 1 | no |
 * | water.height | number | m | 0 | −1e5 – 1e5 | no |
 * | water.size | number | m | 60 | 0.01 – 1e6 | no |
 * | water.tiles | number | repeats across the plane | 12 | 0.01 – 10000 | no |
 * | water.mesh_resolution | integer | vertices per side | 33 | 2 – 1025 | no |
 * | water.color | number[3] | sRGB | [0.36, 0.72, 0.78] | 0 – 1 each | no |
 * | water.opacity | number | – | 0.45 | 0 – 1 | no |
 * | water.line_opacity | number | – | 1 | 0 – 1 | no |
 * | water.fog_distance | number | m | 30 | 0.01 – 1e6 | no |
 * | camera.position | number[3] | m | [0, −3, 4] | below water.height | no |
 * | camera.target | number[3] | m | [0, −1.2, −6] | ≠ position | no |
 * | camera.focal_length | number | mm | 18 | 1 – 2000 | no |
 * | camera.horizontal_aperture | number | mm | 36 | 0.1 – 1000 | no |
 * | camera.vertical_aperture | number | mm | 20.25 | 0.1 – 1000 | no |
 * | props | object[] | assets on paths: name, asset, path, speed, offset, height, bob, bob_period (schemas/shared/props.json) | [] | – | no |
 *
 * No parameter is keyed over time: the motion is a closed-form function of time. The job's
 * `seed` picks the sites, the per-edge perturbations and phases, the ellipses and the beams;
 * `output.resolution` sets the caustic texture's size (widths and radii are given at 1024 and
 * scale with it); `output.render_resolution` sets the underwater frame (1920 × 1080 suits).
 *
 * Outputs
 * - layer `caustics` (resolution²): R, G, B = line colour × A (premultiplied, working space),
 *   A = max(line, corner); data channels `line` (line coverage), `corner` (round-corner fill),
 *   `cellid` (site index of the Voronoi cell under each pixel centre, as a float; in a tileable
 *   texture a cell crossing the border has one id on both sides). Material input "emissive".
 * - layer `scatter`: ScatI (R, G, B premultiplied, A), resolution wide and
 *   resolution · vertical_aperture / horizontal_aperture high. No material input.
 * - layer `sky`: R, G, B, the USD stage's dome (docs/LOOK.md): the background (gradient, glow,
 *   sun) with ScatI over it as seen from the camera, in the latitude-longitude layout,
 *   min(2 · resolution, 1024) × half that. No material input.
 * - surface: the water plane, a mesh_resolution² grid at y = water.height over
 *   x, z ∈ [−size/2, size/2], normals +Y (the underside is seen through USD's doubleSided),
 *   velocities zero, st = ((x + size/2)/size, (z + size/2)/size) · tiles — st exceeds 1 and
 *   relies on repeat wrap (t = 0 is the texture's bottom row).
 * - camera: camera.*; lights: DistantLight "Sun" pointing from the sun seen at sky.sun.
 * - render: the underwater composite (own projection, see underwater.h: the background image
 *   surface and the mip-mapped texture are not what the core shot renderer draws), with the
 *   props (fish) drawn from their assets' meshes by the core renderer (cel bands, the caustic
 *   lines falling on them, the water's fog) laid over the plane, under ScatI; the AOVs from
 *   the same per-pixel values; mattes (docs/COMPOSITING.md): lines, sun, beams, water, sky,
 *   one per prop (its name), each the element's share of the pixel (they sum to 1).
 * - looks: the plane's USD material (docs/LOOK.md): water.color emitted at water.opacity, the
 *   `caustics` layer's lines added (× water.line_opacity / water.opacity); sky: a dome showing
 *   the `sky` layer (without textures, the mean of sky.top_color and sky.bottom_color).
 *
 * Checks before any work: line.u1 < line.u2, scatter.h1 < scatter.h2 < 1 − sky.sun[1],
 * scatter.central_beams ≤ scatter.beams, camera below the water and not at its target.
 *
 * Example job (`examples/caustics.json`):
 *
 * .. code-block:: json
 *
 *     {"name": "caustics", "effect": "caustics",
 *      "frames": {"start": 1, "end": 24, "fps": 24},
 *      "output": {"resolution": 1024, "render_resolution": [1920, 1080]},
 *      "seed": 3, "params": {"cells": 100}}
 */
#include <celwater/effect.h>

#include "core/caustics/caustic_texture.h"
#include "core/memory/large_image.h"
#include "core/caustics/scatter.h"
#include "core/caustics/underwater.h"
#include "core/math/srgb.h"
#include "core/math/xform.h"
#include "core/render/aov.h"
#include "core/render/shot.h"
#include "core/math/random.h"
#include "core/scene/path_motion.h"

#include <tbb/parallel_for.h>
#include <tbb/parallel_invoke.h>

#include <glm/geometric.hpp>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <memory>
#include <mutex>
#include <string>

extern const char* const celwater_schema_caustics;

namespace celwater {
namespace {

class CausticsEffect : public Effect {
public:
    explicit CausticsEffect(const EffectContext& context)
        : mResolution(context.resolution), mSeed(context.seed), mFps(context.frames.fps),
          mNeedsRender(context.needs.render),
          mNetwork(readTexture(context.params), hashKeys(context.seed, {0xca057})) {
        const Params& p = context.params;
        auto colour = [&](const Params& q, const std::string& key, const glm::dvec3& def) {
            const glm::vec3 c(q.getVec3(key, def));
            // Without a colour manager the working space is linear sRGB.
            return context.srgbToWorking ? context.srgbToWorking(c) : srgbToLinear(c);
        };
        mProps = readPropTracks(p, context.frames.start / mFps, context.seed, context.assets);
        const double loop = p.get<double>("loop_period");
        // Whole-frame loops are reduced on the frame number, exactly, so that frame f and
        // f + loop·fps give the same bytes.
        const double loopFrames = loop * mFps;
        if (loop > 0.0 && std::abs(loopFrames - std::round(loopFrames)) < 1e-9)
            mLoopFrames = std::round(loopFrames);

        const Params line = p.childOrEmpty("line");
        mLineColor = colour(line, "color", {0.9, 0.98, 1.0});

        const Params sky = p.childOrEmpty("sky");
        mSky.sun = p.has("sky") && sky.has("sun") ? sky.getVec2("sun") : glm::dvec2(0.5, 0.25);
        mSky.sunRadius = sky.get<double>("sun_radius");
        mSky.glowRadius = sky.get<double>("glow_radius");
        mSky.top = colour(sky, "top_color", {0.25, 0.62, 0.74});
        mSky.bottom = colour(sky, "bottom_color", {0.0, 0.22, 0.38});
        mSky.sunColor = colour(sky, "sun_color", {1.0, 0.99, 0.92});
        mSky.glow = colour(sky, "glow_color", {0.62, 0.89, 0.9});
        mSunIntensity = static_cast<float>(sky.get<double>("sun_intensity"));

        const Params sc = p.childOrEmpty("scatter");
        mScatter.beams = sc.get<int>("beams");
        mScatter.spread = sc.get<double>("spread");
        mScatter.beamWidth = sc.get<double>("beam_width");
        mScatter.h1 = sc.get<double>("h1", 0.38);
        mScatter.h2 = sc.get<double>("h2", 0.45);
        mScatter.centralBeams = sc.get<int>("central_beams");
        mScatter.beam = colour(sc, "beam_color", {0.75, 0.94, 0.96});
        mScatter.bright = colour(sc, "bright_color", {1.0, 0.99, 0.9});
        mScatter.dark = colour(sc, "dark_color", {0.62, 0.89, 0.9});
        const double opacity = sc.get<double>("opacity");
        mScatter.beamOpacity = sc.get<double>("beam_opacity") * opacity;
        mScatter.beamFade = sc.get<double>("beam_fade");
        mScatter.nearOpacity = sc.get<double>("near_opacity") * opacity;
        mScatter.swayAmplitude = sc.get<double>("sway_amplitude");
        mScatter.swayPeriod = sc.get<double>("sway_period");
        mScatter.pulsePeriod = sc.get<double>("pulse_period");
        mScatter.pulseAmount = sc.get<double>("pulse_amount");
        mScatter.loopPeriod = loop;
        if (!(mScatter.h1 < mScatter.h2))
            throw ParamError(sc.path() + ".h1: must be below h2 (H1 < H2)");
        if (!(mScatter.h2 < 1.0 - mSky.sun.y))
            throw ParamError(sc.path() + ".h2: must be below the sun (h2 < 1 - sky.sun[1])");
        if (mScatter.centralBeams > mScatter.beams)
            throw ParamError(sc.path() + ".central_beams: must not exceed beams");

        const Params water = p.childOrEmpty("water");
        mLook.height = water.get<double>("height");
        mLook.size = water.get<double>("size");
        mLook.tiles = water.get<double>("tiles");
        mMeshResolution = water.get<int>("mesh_resolution");
        mLook.surfaceColor = colour(water, "color", {0.36, 0.72, 0.78});
        mLook.surfaceOpacity = water.get<double>("opacity");
        mLineOpacity = water.get<double>("line_opacity");
        mLook.lineColor = mLineColor;
        mLook.fogDistance = water.get<double>("fog_distance");

        const Params cam = p.childOrEmpty("camera");
        const glm::dvec3 from = cam.getVec3("position");
        const glm::dvec3 to = cam.getVec3("target");
        if (!(glm::length(to - from) > 0.0))
            throw ParamError(cam.path() + ".target: must differ from position");
        if (!(from.y < mLook.height))
            throw ParamError(cam.path() + ".position: must be below water.height");
        mCamera.xform.translate = from;
        mCamera.xform.rotateXYZ = rotateXYZLookAt(from, to);
        mCamera.focalLength = static_cast<float>(cam.get<double>("focal_length"));
        mCamera.horizontalAperture = static_cast<float>(cam.get<double>("horizontal_aperture"));
        mCamera.verticalAperture = static_cast<float>(cam.get<double>("vertical_aperture"));
        mCamera.focusDistance = static_cast<float>(glm::length(to - from));

        // The Sun: the world direction of the ray through the sun seen in the background.
        const int aw = 1000;
        const double aspect = mCamera.verticalAperture / mCamera.horizontalAperture;
        const int ah = std::max(1, static_cast<int>(std::lround(aw * aspect)));
        const glm::dvec3 toward = cameraRay(mCamera, mSky.sun.x * aw, mSky.sun.y * ah, aw, ah);
        mSun.name = "Sun";
        mSun.xform.rotateXYZ = rotateXYZLookingAlong(-toward);  // shines away from the sun
        mSun.color = mSky.sunColor;
        mSun.intensity = mSunIntensity;
        mScatterHeight = std::max(1, static_cast<int>(std::lround(mResolution * ah / double(aw))));
        buildSurface();
        mWaterLook = waterLook(mLook, mLineOpacity);
        mSkyLook = {0.5f * (mSky.top + mSky.bottom), 1.0f, "sky"};
        declareMattes();
        // The props under water: the sun's bands, the caustic lines falling on them from the
        // plane above (its texture at their x, z), fogged towards the background's colours.
        mPropLook.underwater = true;
        mPropLook.transparentSky = true;
        mPropLook.waterDeep = mSky.bottom;
        mPropLook.waterShallow = mSky.top;
        mPropLook.underwaterVisibility = static_cast<float>(mLook.fogDistance);
        mPropLook.foamLayers.clear();
        mPropLook.propLightLayer = "caustics";
        mPropLook.propLightChannel = "A";
        mPropLook.propLightColor = mLineColor * static_cast<float>(mLineOpacity);
        const float tilesPerMeter = static_cast<float>(mLook.tiles / mLook.size);
        mPropLook.propLightScale = glm::vec2(tilesPerMeter);
        mPropLook.propLightOffset = glm::vec2(static_cast<float>(0.5 * mLook.tiles));
    }

    FrameData evaluate(double frame, const Interrupter* interrupt) const override {
        FrameData data;
        evaluateInto(frame, data, interrupt);
        return data;
    }

    /// Reuses the layers' images, the mip pyramid and the render image of the FrameData it is
    /// given (each overwritten whole), so a steady run of frames allocates nothing large.
    void evaluateInto(double frame, FrameData& data, const Interrupter* interrupt) const override {
        (void)interrupt;
        const double t = timeOf(frame);
        std::shared_ptr<FrameState> state = std::static_pointer_cast<FrameState>(data.effectState);
        if (!state || state.use_count() > 2) state = std::make_shared<FrameState>();
        // The last render's image is kept for the next render, out of sight: evaluate's answer
        // has no render.
        if (!data.render.pixels.empty()) state->spareRender = std::move(data.render);
        data.render = Image();
        state->mipsReady = false;
        data.frame = frame;
        data.surface = mSurface;
        data.fields.clear();
        data.camera = mCamera;
        data.props.clear();
        // Props swim on in real time: a loop_period loops the water, not the fish.
        for (const PropTrack& track : mProps) data.props.push_back(track.at(frame / mFps));
        data.meshes.clear();
        data.lights.assign(1, mSun);
        data.looks.assign(1, mWaterLook);
        data.sky = mSkyLook;
        data.mattes = mMattes;
        data.layers.resize(3);

        // The layers side by side: each thread picks up the other's work while one is in a
        // serial step (set-up). The dome is drawn from ScatI.
        tbb::parallel_invoke([&] { causticsLayer(t, data.layers[0], *state); },
                             [&] {
                                 scatterLayer(t, data.layers[1]);
                                 skyLayer(data.layers[1].image, data.layers[2]);
                             });
        data.effectState = std::move(state);
    }

    void render(FrameData& data, const RenderSettings& settings) const override {
        const double t = timeOf(data.frame);
        std::shared_ptr<FrameState> state = std::static_pointer_cast<FrameState>(data.effectState);
        if (!state || (!state->mipsReady && state.use_count() > 2))
            state = std::make_shared<FrameState>();
        // Without a pyramid from evaluate (the job said no render, or no such state), it is made
        // from the layer; without a layer, the plane is drawn without lines.
        if (!state->mipsReady) state->mipsReady = mipsFromLayer(data, state->mips);
        static const TextureMips kNoTexture;
        const TextureMips& mips = state->mipsReady ? state->mips : kNoTexture;
        const std::shared_ptr<const Image> background = backgroundOf(settings);
        const ScatterPlan scatter(mScatter, mSky, mSeed, t, settings.width, settings.height);
        const std::shared_ptr<const UnderwaterView> view =
            viewOf(data.camera, mips.width(), mips.height(), background);
        const ShotMotion motion = shotMotion(*this, data, settings);
        UnderwaterProps fish;
        if (renderProps(data, settings, motion, state->props, fish.window)) fish.image = &state->props;
        if (data.render.pixels.empty()) data.render = std::move(state->spareRender);
        if (settings.aovs == 0) {
            view->renderInto(data.render, mips, &scatter, &fish);
        } else {
            const AovLayout layout(settings.aovs, data.mattes, shotObjects(data));
            const UnderwaterAovs aovs = underwaterAovs(data, settings, layout, motion);
            view->renderInto(data.render, mips, &scatter, &fish, &aovs);
        }
        data.effectState = std::move(state);
    }

    ScenePose pose(double frame) const override {
        ScenePose out;
        out.camera = mCamera;
        for (const PropTrack& track : mProps) out.props.push_back(track.at(frame / mFps).xform);
        return out;
    }

private:
    /// The props with a mesh through the shot renderer over nothing, in the window of the frame
    /// they cover (premultiplied RGBA, with the geometry AOVs and the Cryptomatte the composite
    /// needs), into `out`, whose storage is kept from frame to frame: lit by the sun's bands and
    /// the caustic lines above them, fogged like the water. False without such props in view.
    bool renderProps(FrameData& data, const RenderSettings& settings, const ShotMotion& motion,
                     Image& out, ShotWindow& window) const {
        window = propsWindow(data, settings);
        if (window.width <= 0 || window.height <= 0) return false;
        RenderSettings pass = settings;
        pass.aovs = settings.aovs ? (settings.aovs & ~unsigned(kAovMattes)) | kAovCryptomatte : 0u;
        // The props alone: the plane is the view's (its surface would hide them from below).
        SurfaceMesh surface = std::move(data.surface);
        data.surface = SurfaceMesh();
        try {
            renderShotInto(out, data, pass, mPropLook, &motion, &window);
        } catch (...) {
            data.surface = std::move(surface);
            throw;
        }
        data.surface = std::move(surface);
        return true;
    }

    /// The AOV inputs of the view: the objects, the kinds of the mattes (lines, sun, beams,
    /// water and sky are the view's own; the rest are props), the sun's disc, the poses.
    UnderwaterAovs underwaterAovs(const FrameData& data, const RenderSettings& settings,
                                  const AovLayout& layout, const ShotMotion& motion) const {
        UnderwaterAovs in;
        in.layout = &layout;
        const std::vector<std::string> objects = shotObjects(data);
        in.water = 0;
        in.sky = skyIndex(data);
        in.matteObject = matteObjects(data.mattes, objects);
        in.matteKind = mMatteKinds;
        for (std::size_t k = 0; k < objects.size(); ++k)
            in.ids.emplace_back(cryptomatteId(cryptomatteHash(objects[k])), std::uint32_t(k));
        in.sunCentre = {mSky.sun.x * settings.width, mSky.sun.y * settings.height};
        in.sunRadius = mSky.sunRadius * settings.height;
        in.before = settings.aovs & kAovMotion ? motion.before.camera : data.camera;
        in.after = settings.aovs & kAovMotion ? motion.after.camera : data.camera;
        return in;
    }

    /// The shot's mattes (docs/COMPOSITING.md) and what each is in the view: the view's
    /// elements, then each prop.
    void declareMattes() {
        const std::pair<const char*, UnderwaterMatte> view[] = {
            {"lines", UnderwaterMatte::Lines}, {"sun", UnderwaterMatte::Sun},
            {"beams", UnderwaterMatte::Beams}, {"water", UnderwaterMatte::Water},
            {"sky", UnderwaterMatte::Sky}};
        for (const auto& [name, kind] : view) {
            mMattes.push_back({name, "", "", "", false});
            mMatteKinds.push_back(kind);
        }
        for (const PropTrack& track : mProps) {
            mMattes.push_back({track.name, "/World/Props/" + track.name, "", "", false});
            mMatteKinds.push_back(UnderwaterMatte::Object);
        }
    }

    /// What one frame hands from evaluate to render, kept with its FrameData for the next one.
    struct FrameState {
        TextureMips mips;    ///< of the caustics layer's A times the line opacity
        bool mipsReady = false;
        Image spareRender;   ///< the previous render's storage
        Image props;         ///< the props' pass (renderProps), its storage kept
    };

    /// The render's mip pyramid from the layer itself (A × line opacity), when evaluate did not
    /// build it. False without a caustics layer.
    bool mipsFromLayer(const FrameData& data, TextureMips& mips) const {
        for (const TextureLayer& layer : data.layers) {
            if (layer.name != "caustics") continue;
            const int a = layer.image.channelIndex("A");
            if (a < 0 || layer.image.empty()) return false;
            const Image& img = layer.image;
            float* level0 = mips.beginLevels(img.width, img.height);
            const std::size_t stride = static_cast<std::size_t>(img.channelCount());
            const float opacity = static_cast<float>(mLineOpacity);
            tbb::parallel_for(0, img.height, [&](int y) {
                const std::size_t row = static_cast<std::size_t>(y) * img.width;
                for (int x = 0; x < img.width; ++x)
                    level0[row + x] = img.pixels[(row + x) * stride + a] * opacity;
            });
            mips.finishLevels();
            return true;
        }
        return false;
    }

    /// Layer "caustics": the texture's masks, band by band, interleaved into R, G, B, A, line,
    /// corner, cellid; with a render to come, A × line opacity also goes to the level 0 of the
    /// render's mip pyramid while the band is in cache.
    void causticsLayer(double t, TextureLayer& caustics, FrameState& state) const {
        caustics.name = "caustics";
        caustics.hasColor = true;
        caustics.materialInput = "emissive";
        caustics.floatChannels = {"cellid"};  // ids above 2048 are not exact in half float
        reuseLargeImage(caustics.image, mResolution, mResolution,
                        {"R", "G", "B", "A", "line", "corner", "cellid"});
        const std::size_t row = static_cast<std::size_t>(std::max(mResolution, 0));
        float* const out = caustics.image.pixels.data();
        float* const level0 = mNeedsRender && mResolution > 0
                                  ? state.mips.beginLevels(mResolution, mResolution)
                                  : nullptr;
        const float opacity = static_cast<float>(mLineOpacity);
        mNetwork.renderBands(t, mResolution,
                             [&](int row0, int row1, const float* line, const float* corner,
                                 const float* cellId) {
            const std::size_t first = static_cast<std::size_t>(row0) * row;
            float* px = out + first * 7;
            const std::size_t n = static_cast<std::size_t>(row1 - row0) * row;
            if (level0)
                for (std::size_t k = 0; k < n; ++k)
                    level0[first + k] = std::max(line[k], corner[k]) * opacity;
            std::size_t i = 0;
#if defined(__SSE2__)
            // Four pixels are seven aligned vectors: streamed past the cache (the layer is far
            // larger than it), which saves reading every line back before writing it.
            if (reinterpret_cast<std::uintptr_t>(px) % 16 == 0) {
                const float r = mLineColor.r, g = mLineColor.g, b = mLineColor.b;
                for (; i + 4 <= n; i += 4, px += 28) {
                    float a[4];
                    for (int k = 0; k < 4; ++k) a[k] = std::max(line[i + k], corner[i + k]);
                    const float* l = line + i;
                    const float* c = corner + i;
                    const float* id = cellId + i;
                    _mm_stream_ps(px, _mm_setr_ps(r * a[0], g * a[0], b * a[0], a[0]));
                    _mm_stream_ps(px + 4, _mm_setr_ps(l[0], c[0], id[0], r * a[1]));
                    _mm_stream_ps(px + 8, _mm_setr_ps(g * a[1], b * a[1], a[1], l[1]));
                    _mm_stream_ps(px + 12, _mm_setr_ps(c[1], id[1], r * a[2], g * a[2]));
                    _mm_stream_ps(px + 16, _mm_setr_ps(b * a[2], a[2], l[2], c[2]));
                    _mm_stream_ps(px + 20, _mm_setr_ps(id[2], r * a[3], g * a[3], b * a[3]));
                    _mm_stream_ps(px + 24, _mm_setr_ps(a[3], l[3], c[3], id[3]));
                }
                _mm_sfence();
            }
#endif
            for (; i < n; ++i, px += 7) {
                const float a = std::max(line[i], corner[i]);
                px[0] = mLineColor.r * a;
                px[1] = mLineColor.g * a;
                px[2] = mLineColor.b * a;
                px[3] = a;
                px[4] = line[i];
                px[5] = corner[i];
                px[6] = cellId[i];
            }
        });
        if (level0) {
            state.mips.finishLevels();
            state.mipsReady = true;
        }
    }

    /// Layer "scatter": ScatI at the texture's width.
    void scatterLayer(double t, TextureLayer& scatter) const {
        scatter.name = "scatter";
        scatter.hasColor = true;
        scatter.materialInput.clear();
        scatter.floatChannels.clear();
        renderScatterInto(scatter.image, mScatter, mSky, mSeed, t, mResolution, mScatterHeight);
    }

    /// Layer "sky": the dome of the USD stage (SkyLook::textureLayer), the background and
    /// ScatI seen from the camera in every direction, twice the texture's width (at most 1024:
    /// 256 texels across the 90° view; at 2048 it took ~16 % of a 1024² export's CPU, now ~6.5 %)
    /// by half that.
    void skyLayer(const Image& scatter, TextureLayer& sky) const {
        sky.name = "sky";
        sky.hasColor = true;
        sky.materialInput.clear();
        sky.floatChannels.clear();
        sky.repeat = true;
        renderEnvironmentInto(sky.image, mCamera, mSky, scatter, std::min(2 * mResolution, 1024));
    }

    /// The background image is static: drawn once per render size, shared by every frame.
    std::shared_ptr<const Image> backgroundOf(const RenderSettings& settings) const {
        std::lock_guard<std::mutex> lock(mBackgroundMutex);
        if (!mBackground || mBackground->width != settings.width ||
            mBackground->height != settings.height)
            mBackground = std::make_shared<const Image>(
                renderBackground(mSky, settings.width, settings.height));
        return mBackground;
    }

    /// The projection of the plane (per pixel: tinted background, fog, texture lookup) depends
    /// on the camera and sizes only: built once, shared by every frame.
    std::shared_ptr<const UnderwaterView> viewOf(const Camera& camera, int textureWidth,
                                                 int textureHeight,
                                                 const std::shared_ptr<const Image>& bg) const {
        std::lock_guard<std::mutex> lock(mViewMutex);
        if (!mView || !mView->matches(camera, textureWidth, textureHeight, *bg))
            mView = std::make_shared<const UnderwaterView>(camera, mLook, textureWidth,
                                                           textureHeight, bg);
        return mView;
    }

    double timeOf(double frame) const {
        if (mLoopFrames > 0.0) {
            frame = std::fmod(frame, mLoopFrames);
            if (frame < 0.0) frame += mLoopFrames;
        }
        return frame / mFps;
    }

    /// The USD look (docs/LOOK.md): the plane emits the water colour with the caustic lines
    /// added, as see-through as the view draws it. A renderer multiplies emission by the
    /// opacity; the lines' gain undoes that, so they keep their strength.
    static MaterialLook waterLook(const UnderwaterLook& look, double lineOpacity) {
        MaterialLook m;
        m.color = look.surfaceColor;
        m.overlayLayer = "caustics";
        m.overlayChannel = "A";
        m.opacity = static_cast<float>(look.surfaceOpacity);
        m.overlayColor = glm::vec3(static_cast<float>(lineOpacity) / std::max(m.opacity, 1e-3f));
        m.roughness = 1.0f;  // the underside shows no mirror image of the deep
        m.ior = 1.333f;
        m.emissive = true;
        // The view's composite (core/caustics/underwater.h), for DCC helpers.
        m.cel.model = "underwater";
        m.cel.overLayers = {"caustics"};
        m.cel.overOpacity = static_cast<float>(lineOpacity);
        m.cel.fogDistance = static_cast<float>(look.fogDistance);
        m.cel.fadeHalfSize = static_cast<float>(0.5 * look.size);
        return m;
    }

    static CausticTextureParams readTexture(const Params& p) {
        CausticTextureParams tp;
        tp.cells = p.get<int>("cells");
        tp.tileable = p.get<bool>("tileable");
        tp.loopPeriod = p.get<double>("loop_period");
        const Params line = p.childOrEmpty("line");
        tp.line.width = line.get<double>("width");
        tp.line.widthAmplitude = line.get<double>("width_amplitude");
        tp.line.widthFrequency = line.get<double>("width_frequency");
        tp.line.u1 = line.get<double>("u1", 0.33);
        tp.line.u2 = line.get<double>("u2", 0.67);
        tp.line.perturbation = line.get<double>("perturbation");
        tp.line.tension = line.get<double>("tension");
        if (!(tp.line.u1 < tp.line.u2))
            throw ParamError(line.path() + ".u1: must be smaller than u2 (0 < u1 < u2 < 1)");
        const Params corner = p.childOrEmpty("corner");
        tp.corner.enabled = corner.get<bool>("enabled");
        tp.corner.radius = corner.get<double>("radius");
        const Params motion = p.childOrEmpty("motion");
        tp.motion.radiusX = motion.get<double>("radius_x");
        tp.motion.radiusY = motion.get<double>("radius_y");
        tp.motion.period = motion.get<double>("period");
        tp.motion.periodJitter = motion.get<double>("period_jitter");
        return tp;
    }

    void buildSurface() {
        const int n = std::max(mMeshResolution, 2);
        mSurface.nu = mSurface.nv = n;
        const double half = 0.5 * mLook.size;
        for (int j = 0; j < n; ++j)
            for (int i = 0; i < n; ++i) {
                const double u = static_cast<double>(i) / (n - 1);
                const double v = static_cast<double>(j) / (n - 1);
                mSurface.points.emplace_back(static_cast<float>(-half + u * mLook.size),
                                             static_cast<float>(mLook.height),
                                             static_cast<float>(-half + v * mLook.size));
                mSurface.normals.emplace_back(0.0f, 1.0f, 0.0f);
                mSurface.velocities.emplace_back(0.0f);
                mSurface.st.emplace_back(static_cast<float>(u * mLook.tiles),
                                         static_cast<float>(v * mLook.tiles));
            }
    }

    int mResolution;
    std::uint64_t mSeed;
    double mFps;
    bool mNeedsRender = true;
    std::vector<PropTrack> mProps;  ///< fish and other assets on paths (section 7)
    double mLoopFrames = 0.0;
    CausticNetwork mNetwork;
    glm::vec3 mLineColor{1.0f};
    SkyParams mSky;
    ScatterParams mScatter;
    UnderwaterLook mLook;
    double mLineOpacity = 1.0;
    float mSunIntensity = 1.0f;
    int mMeshResolution = 33;
    int mScatterHeight = 1;
    Camera mCamera;
    DistantLight mSun;
    MaterialLook mWaterLook;
    SkyLook mSkyLook;
    SurfaceMesh mSurface;
    std::vector<MatteElement> mMattes;
    std::vector<UnderwaterMatte> mMatteKinds;  ///< per element of mMattes
    ShotLook mPropLook;  ///< the props' pass (renderProps)
    mutable std::mutex mBackgroundMutex;
    mutable std::shared_ptr<const Image> mBackground;
    mutable std::mutex mViewMutex;
    mutable std::shared_ptr<const UnderwaterView> mView;
};

}  // namespace
}  // namespace celwater

CELWATER_EXPORT_EFFECT(caustics,
                       "Water caustics seen from underwater: Voronoi caustic texture, sun, beams",
                       celwater_schema_caustics, celwater::CausticsEffect)
