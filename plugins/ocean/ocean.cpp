/**
 * .. _effect-ocean:
 *
 * Ocean (:monosp:`ocean`)
 * -----------------------
 *
 * FFT random-wave water (Mastin, Watterberg, Mareda 1987; Tessendorf 2001), the water surface
 * the paper's wake and longshore shots stand on: a periodic square patch of random waves drawn
 * from a Phillips or JONSWAP spectrum, with choppy (sharpened) crests and whitecap foam where
 * the surface is compressed. Every frame is a pure function of t = frame / fps. A wave's
 * amplitude and phase depend only on its wave vector and the seed, so a `grid` 64 preview has
 * the same big waves as the `grid` 2048 final.
 *
 * | parameter | type | units | default | range | animatable |
 * |---|---|---|---|---|---|
 * | grid | integer | samples per side | 256 | 64, 128, 256, 512, 1024, 2048 | no |
 * | patch_size | number | m | 200 | 1 – 10000 | no |
 * | wind_speed | number | m/s | 12 | 0.1 – 60 | no |
 * | wind_direction | number | degrees from +X towards +Z | 90 | −360 – 360 | no |
 * | spectrum | string | – | "phillips" | "phillips", "jonswap" | no |
 * | jonswap_gamma | number | – | 3.3 | 1 – 10 | no |
 * | fetch | number | m | 100000 | 100 – 1e7 | no |
 * | small_wave_cutoff | number | m | 0.1 | 0 – 100 | no |
 * | choppiness | number | – (λ) | 1.3 | 0 – 5 | no |
 * | depth | number | m (0 = deep water) | 0 | 0 – 100000 | no |
 * | amplitude | number | – (height scale) | 1 | 0 – 100 | no |
 * | loop_period | number | s (0 = off) | 0 | 0 – 100000 | no |
 * | foam_threshold | number | – (Jacobian) | 0.75 | −2 – 2 | no |
 * | foam_gain | number | – | 3 | 0 – 1000 | no |
 * | mesh_grid | integer | quads per side (0 = grid) | 0 | 0, 2 – 4096 | no |
 * | accelerations | boolean | – | false | – | no |
 * | simd_fft | boolean | – | false (same bytes on every CPU) | – | no |
 * | camera.position | number[3] | m | [0, 10, 0] | any | no |
 * | camera.target | number[3] | m | [0, 0, −120] | ≠ position | no |
 * | camera.focal_length | number | mm | 35 | 1 – 2000 | no |
 * | camera.horizontal_aperture | number | mm | 36 | 0.1 – 1000 | no |
 * | camera.vertical_aperture | number | mm | 20.25 | 0.1 – 1000 | no |
 * | sun.elevation | number | degrees | 35 | −90 – 90 | no |
 * | sun.azimuth | number | degrees (0 = −Z, 90 = +X) | 150 | −360 – 360 | no |
 * | sun.color | number[3] | sRGB | [1.0, 0.96, 0.88] | 0 – 1 each | no |
 * | sun.intensity | number | – | 1 | 0 – 100000 | no |
 * | look.water_deep | number[3] | sRGB | [0.1, 0.313, 0.485] | 0 – 1 each | no |
 * | look.water_shallow | number[3] | sRGB | [0.248, 0.601, 0.701] | 0 – 1 each | no |
 * | look.foam | number[3] | sRGB | [0.978, 0.987, 1.0] | 0 – 1 each | no |
 * | look.sky_zenith | number[3] | sRGB | [0.461, 0.634, 0.906] | 0 – 1 each | no |
 * | look.sky_horizon | number[3] | sRGB | [0.809, 0.896, 0.978] | 0 – 1 each | no |
 * | look.cel_bands | integer | bands (0 = smooth) | 3 | 0 – 16 | no |
 * | look.tile_repeat | integer | patches on each side | 2 | 0 – 64 | no |
 *
 * No parameter is keyed over time; the waves move because the surface is a function of time.
 * The job's `seed` picks the waves; `output.resolution` sets the texture maps' size.
 *
 * - **Spectrum** — phillips: P(k) = α/(2π) · exp(−1/(k U²/g)²) / k⁴ · |k̂·ŵ|² · exp(−k² l²),
 *   α = 0.0081 (l = small_wave_cutoff). jonswap: the JONSWAP frequency spectrum of wind speed,
 *   fetch and gamma (peak ωp = 22 (g²/(U F))^⅓), mapped to wave numbers through the dispersion
 *   and spread with the same cos² around the wind. Waves travel both up- and down-wind.
 * - **Dispersion** — ω² = g k tanh(k depth); with loop_period T every ω is rounded to a
 *   non-zero multiple of 2π/T and frame f and f + T·fps are identical.
 * - **Choppiness** — rest point x moves to x + λD, D = Σ i k̂ h̃ e^{ik·x} (towards the crests).
 * - **Foam** — J = (1 + λ∂Dx/∂x)(1 + λ∂Dz/∂z) − (λ∂Dx/∂z)² at each rest point,
 *   foam = clamp((foam_threshold − J) · foam_gain, 0, 1), carried with the rest point. No state
 *   from earlier frames: foam does not linger after the crest has passed.
 *
 * Outputs per frame:
 * - `surface`: (M+1)² vertices, M = mesh_grid or grid, rest positions covering
 *   [−L/2, L/2]² in X and Z (Y up); the last row and column repeat the first shifted by L so
 *   patches tile. Normals and velocities analytic (m/s); with `accelerations` on, also
 *   analytic accelerations (m/s²).
 *   st = rest position / L + ½, in [0, 1].
 * - `layers`: "displacement" (dx, dy, dz in m, data, material input displacement) and "foam"
 *   (foam, data, material input diffuse), resolution² texels sampled at texel centres in st
 *   (rest) space, so mapped through st they follow the displaced surface. Row 0 is the top,
 *   st.y = 0 the bottom row.
 * - `fields`: "height" (m) and "mask" (foam) — grid × grid samples of the displaced surface
 *   over world points (−L/2 + i L/N, −L/2 + k L/N), voxel size L/N, origin (−L/2, −L/2).
 * - `camera` looking from camera.position at camera.target without roll, and one distant
 *   light "Sun" shining from (elevation, azimuth).
 * - `surfaceRepeat` = look.tile_repeat: the sea is the patch repeated that many times on each
 *   side, in the shot and in the USD stage, where a PointInstancer `/World/FX/Water/Tiles`
 *   places the (2k+1)² − 1 copies of the patch around it (docs/USD_TILES.md), so a DCC's render
 *   through ShotCam shows sea to the horizon as the preview does.
 * - mattes (docs/COMPOSITING.md): water, foam and whitecaps (both the Jacobian foam), sky.
 * - `render`: the core shot renderer over a sky, the patch repeated look.tile_repeat times on
 *   each side, foam from the "foam" layer.
 * - `looks`: the water's USD material (docs/LOOK.md): the colour this renderer gives calm water
 *   under the sun (look.water_deep/water_shallow, the sun's band), emitted; look.foam over it
 *   by the "foam" mask; `sky`: a dome of look.sky_horizon/sky_zenith's mean, and with the
 *   textures the layer "sky" (colour, min(2 · resolution, 1024) × half that, the same every
 *   frame): the renderer's sky in every direction (gradient, sun disc and glow), latitude-
 *   longitude, the dome's environment.
 *
 * `simd_fft` lets FFTW use the CPU's SIMD codelets: on this project's 2-core bench machine the
 * FFT synthesis at 1024² takes ~25 ms instead of ~50–58 ms a frame, at the price of bytes that
 * depend on the node's CPU features; the default gives every node the same bytes.
 *
 * Cost per frame, CPU time (one core's worth): the FFTs (11; `accelerations` adds 3) about
 * 2 ms at grid 256 and 45 ms at grid 1024; the whole evaluate (mesh, texture maps at
 * resolution = grid, height fields) about 7 ms and 120 ms. The pieces run in parallel.
 *
 * Example job (examples/ocean.json):
 *
 * .. code-block:: json
 *
 *     {
 *       "name": "ocean",
 *       "effect": "ocean",
 *       "frames": {"start": 1001, "end": 1024, "fps": 24},
 *       "output": {"resolution": 512},
 *       "seed": 7,
 *       "params": {
 *         "grid": 256, "patch_size": 200, "wind_speed": 12, "wind_direction": 90,
 *         "spectrum": "phillips", "choppiness": 1.3, "small_wave_cutoff": 0.1,
 *         "foam_threshold": 0.75, "foam_gain": 3,
 *         "camera": {"position": [0, 10, 0], "target": [0, 0, -120], "focal_length": 35},
 *         "sun": {"elevation": 35, "azimuth": 150},
 *         "look": {"cel_bands": 3, "tile_repeat": 2}
 *       }
 *     }
 */
#include <celwater/effect.h>

#include "core/math/srgb.h"
#include "core/math/xform.h"
#include "core/ocean/ocean.h"
#include "core/ocean/ocean_frame.h"
#include "core/ocean/ocean_params.h"
#include "core/render/aov.h"
#include "core/render/look_params.h"
#include "core/render/shot.h"

#include <glm/geometric.hpp>
#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_invoke.h>
#include <tbb/task_arena.h>

#include <cmath>
#include <memory>
#include <sstream>
#include <string>

extern const char* const celwater_schema_ocean;

namespace celwater {

namespace {

// Readers with the default at the call and the range checked (the host fills schema defaults;
// these keep the effect usable and identical when it is created with a partial params object).
double number(const Params& p, const std::string& key, double def, double lo, double hi) {
    const double v = p.get<double>(key, def);
    if (!(v >= lo && v <= hi)) {
        std::ostringstream msg;
        msg << p.path() << "." << key << ": expected a number in [" << lo << ", " << hi
            << "], found " << v;
        throw ParamError(msg.str());
    }
    return v;
}

int integer(const Params& p, const std::string& key, int def, int lo, int hi) {
    const int v = p.get<int>(key, def);
    if (v < lo || v > hi)
        throw ParamError(p.path() + "." + key + ": expected an integer in [" +
                         std::to_string(lo) + ", " + std::to_string(hi) + "], found " +
                         std::to_string(v));
    return v;
}


}  // namespace

class OceanEffect : public Effect {
public:
    explicit OceanEffect(const EffectContext& context) : mFps(context.frames.fps) {
        const Params& p = context.params;
        if (!(mFps > 0.0)) throw ParamError("frames.fps: expected a number > 0");

        // The waves, as the wake and longshore effects read them too.
        const ocean::OceanSettings s = ocean::readWaveSettings(p, context.seed);
        mMeshGrid = integer(p, "mesh_grid", 0, 0, 4096);
        if (mMeshGrid == 1) throw ParamError(p.path() + ".mesh_grid: expected 0 or >= 2, found 1");
        // Only the FFT fields that the wanted outputs are made of: the mesh needs slopes and
        // velocities, the maps and height fields the Jacobian (foam).
        mNeeds = context.needs;
        mOutputs = ocean::kDisplacement;
        if (mNeeds.surface) {
            mOutputs |= ocean::kNormals | ocean::kVelocity;
            if (p.get<bool>("accelerations")) mOutputs |= ocean::kAcceleration;
        }
        if (mNeeds.layers || mNeeds.fields) mOutputs |= ocean::kFoam;
        mResolution = context.resolution;
        if (mResolution <= 0) throw ParamError("output.resolution: expected an integer > 0");

        const Params cam = p.childOrEmpty("camera");
        const glm::dvec3 position = cam.getVec3("position");
        const glm::dvec3 target = cam.getVec3("target");
        if (glm::length(target - position) <= 0.0)
            throw ParamError(cam.path() + ".target: must differ from camera.position");
        mCamera.xform.translate = position;
        mCamera.xform.rotateXYZ = rotateXYZLookAt(position, target);
        mCamera.focalLength = static_cast<float>(number(cam, "focal_length", 35.0, 1.0, 2000.0));
        mCamera.horizontalAperture =
            static_cast<float>(number(cam, "horizontal_aperture", 36.0, 0.1, 1000.0));
        mCamera.verticalAperture =
            static_cast<float>(number(cam, "vertical_aperture", 20.25, 0.1, 1000.0));
        mCamera.focusDistance = static_cast<float>(glm::length(target - position));

        mSun = readSun(context, p.child("sun"));
        const Params look = p.child("look");
        readWaterColors(context, look, mLook);
        // The schema holds the default and the range; the stage instances the same copies.
        mLook.tileRepeat = look.get<int>("tile_repeat");
        mLook.foamLayers = {"foam"};
        // The USD look (docs/LOOK.md): the cel colour of calm water, foam over it, the sky.
        mWaterLook = calmWaterLook(mLook, &mSun, "foam", "foam");
        // With the textures, the dome shows the renderer's sky: one image for the job.
        mSky = skyDome(mLook, &mSun, mResolution, mNeeds.layers ? &mSkyLayer : nullptr);

        mOcean = std::make_unique<ocean::Ocean>(s);
    }

    FrameData evaluate(double frame, const Interrupter* interrupt) const override {
        FrameData data;
        evaluateInto(frame, data, interrupt);
        return data;
    }

    /// Reuses the maps' images and the mesh's arrays of the FrameData it is given (overwritten
    /// whole): two 2048² maps are 64 MB, and fresh pages cost more than filling them.
    void evaluateInto(double frame, FrameData& data, const Interrupter* interrupt) const override {
        TextureLayer spare[3];
        SurfaceMesh mesh = std::move(data.surface);
        for (TextureLayer& l : data.layers)
            if (l.name == "displacement") spare[0] = std::move(l);
            else if (l.name == "foam") spare[1] = std::move(l);
            else if (l.name == "sky") spare[2] = std::move(l);
        std::shared_ptr<void> shot = keepShot(data);
        data = FrameData();
        data.effectState = std::move(shot);
        data.frame = frame;
        // The FFT fields are scratch, kept per thread; isolated so that this thread cannot
        // start another frame (and reuse them) while it waits for its own parallel loops.
        // The four pieces only read the fields and each writes its own output, side by side.
        tbb::this_task_arena::isolate([&] {
            ocean::OceanFrame& f = mScratch.local();
            mOcean->evaluateInto(frame / mFps, f, mOutputs, interrupt);
            tbb::parallel_invoke(
                [&] { if (mNeeds.surface) ocean::buildSurfaceMeshInto(f, mMeshGrid, mesh); },
                [&] { if (mNeeds.layers) ocean::displacementLayerInto(f, mResolution, spare[0]); },
                [&] { if (mNeeds.layers) ocean::foamLayerInto(f, mResolution, spare[1]); },
                [&] { if (mNeeds.fields) data.fields = ocean::worldHeightFields(f); });
        });
        if (mNeeds.surface) {
            data.surface = std::move(mesh);
            data.surfaceRepeat = mLook.tileRepeat;
        }
        if (mNeeds.layers) {
            data.layers.push_back(std::move(spare[0]));
            data.layers.push_back(std::move(spare[1]));
            spare[2] = mSkyLayer;  // into the storage it had
            data.layers.push_back(std::move(spare[2]));
        }
        data.camera = mCamera;
        data.lights.push_back(mSun);
        data.looks.push_back(mWaterLook);
        data.sky = mSky;
        // The shot's mattes (docs/COMPOSITING.md): the ocean's foam is its whitecaps.
        data.mattes = {{"water", kWaterObject, "", "", false},
                       {"foam", kWaterObject, "foam", "foam", false},
                       {"whitecaps", kWaterObject, "foam", "foam", false},
                       {"sky", kSkyObject, "", "", false}};
    }

    void render(FrameData& data, const RenderSettings& settings) const override {
        const ShotMotion motion = shotMotion(*this, data, settings);
        renderShotInto(shotStorage(data), data, settings, mLook, &motion);
    }

    /// The camera stands still.
    ScenePose pose(double) const override { return {mCamera, {}}; }

private:
    double mFps;
    int mMeshGrid = 0;
    unsigned mOutputs = ocean::kAllOutputs;
    OutputNeeds mNeeds;
    int mResolution = 512;
    Camera mCamera;
    DistantLight mSun;
    ShotLook mLook;
    MaterialLook mWaterLook;
    SkyLook mSky;
    TextureLayer mSkyLayer;  ///< the dome's environment (with the textures)
    std::unique_ptr<ocean::Ocean> mOcean;
    mutable tbb::enumerable_thread_specific<ocean::OceanFrame> mScratch;
};

}  // namespace celwater

CELWATER_EXPORT_EFFECT(ocean, "FFT random-wave ocean with choppy crests and whitecap foam",
                       celwater_schema_ocean, celwater::OceanEffect)
