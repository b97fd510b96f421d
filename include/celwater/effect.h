// celwater — the effect plugin interface. One shared module per effect exports one entry point,
// `celwater_effect_module`, made by CELWATER_EXPORT_EFFECT at the end of the effect's entry file.
// The host checks `apiVersion` on load, validates the job's `params` against `paramsSchema`
// (defaults applied) and only then calls `create`. Every call into a module is guarded: an
// exception becomes an error message naming the effect, never a crash of the run.
#ifndef CELWATER_EFFECT_H
#define CELWATER_EFFECT_H

#include <celwater/framedata.h>
#include <celwater/params.h>

#include <glm/vec3.hpp>

#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <string>

namespace celwater {

/// Bumped whenever a type in this header or in framedata.h / image.h / params.h changes layout.
/// 9: asset meshes, AOVs, poses. 10: EffectModule::version. 11: MaterialLook::cel (the
/// preview's cel shading, for DCC helpers).
constexpr int kEffectApiVersion = 11;

/// Polled by long computations; `true` means stop as soon as possible (OpenVDB's interrupter idea).
class Interrupter {
public:
    virtual ~Interrupter() = default;
    virtual bool wasInterrupted() const { return false; }
};

/// The frame range of the job (inclusive), as the job file gives it.
struct FrameRange {
    int start = 1;
    int end = 1;
    int step = 1;
    double fps = 24.0;
};

/// Which parts of a FrameData the host will use, from the job's `output.write` (and the shot
/// render, which needs the surface and its layers). An effect may leave the others empty to save
/// time; filling them anyway is never wrong. Part of the job, so evaluate stays pure.
struct OutputNeeds {
    bool surface = true;  ///< SurfaceMesh (USD mesh, shot render)
    bool layers = true;   ///< texture layers (EXR maps, USD material, shot render)
    bool fields = true;   ///< height fields (VDB, USD volume)
    bool render = true;   ///< the shot render (Effect::render: render EXR, preview)
};

/// Everything an effect may know about its job. No file names, no environment: effects are pure.
struct EffectContext {
    std::string jobName;
    FrameRange frames;
    int resolution = 1024;       ///< texture maps' width and height, pixels
    std::uint64_t seed = 0;      ///< the job's seed
    Params params;               ///< the effect's parameters, validated, defaults applied
    OutputNeeds needs;           ///< what the host will write
    std::string workingSpace;    ///< name of the scene-linear working space (e.g. "ACEScg")
    /// Converts a colour given in the job (sRGB texture encoding) to the working space.
    std::function<glm::vec3(const glm::vec3&)> srgbToWorking;
    /// The image files the params name, read by the host before `create` (effects read no
    /// files): every non-empty string field whose schema has `"x-image"`, keyed by its path
    /// (e.g. "params.beach.texture" = Params::path() + "." + key), channels R, G, B in the
    /// working space, top row first.
    std::map<std::string, std::shared_ptr<const Image>> images;
    /// The prop assets the params name, read by the host before `create`: every non-empty
    /// string field whose schema has `"x-asset": true` (a USD file), keyed by its path as
    /// `images` is ("params.ship.asset", "params.props[0].asset"). An asset the host could not
    /// read is missing (the host warned once, naming it): the stage still references it, the
    /// shot leaves it out. Effect API 9.
    std::map<std::string, std::shared_ptr<const AssetMesh>> assets;
};

/// The AOV groups of the render EXR (RenderSettings::aovs, the job's `output.render_aovs`):
/// bits, each one or more channels after R, G, B, A (docs/COMPOSITING.md). Effect API 9.
enum AovGroup : unsigned {
    kAovDepth = 1u << 0,        ///< Z: distance along the view axis, m (sky +inf), float
    kAovNormal = 1u << 1,       ///< N.X N.Y N.Z: world-space unit normal, half
    kAovPosition = 1u << 2,     ///< P.X P.Y P.Z: world position, m, float
    kAovMotion = 1u << 3,       ///< forward.u/.v, backward.u/.v: pixels to frame +1 / −1, half
    kAovMattes = 1u << 4,       ///< matte_<element>.A: the effect's mattes (ShotLook::mattes), half
    kAovCryptomatte = 1u << 5,  ///< CryptoObject00..02 R G B A: Cryptomatte v1.2, float
    kAovAll = (1u << 6) - 1u,
};

/// Where the camera and the props are at a frame: what evaluate(frame) gives in `camera` and
/// `props[i].xform`, without the rest. Effect API 9.
struct ScenePose {
    Camera camera;
    std::vector<Xform> props;
};

/// Settings of the shot render (the paper's "Rendering" step).
struct RenderSettings {
    int width = 1280;
    int height = 720;
    /// AovGroup bits: the AOVs to add to FrameData::render after R, G, B, A (0 = the beauty
    /// alone, whose bytes do not depend on the AOVs asked for). Effect API 9.
    unsigned aovs = 0;
    /// The job's frames per second: motion vectors reach frame ± 1, i.e. ± 1 / fps seconds.
    double fps = 24.0;
};

/// An effect: built once per job from its context, then asked for frames, possibly from many
/// threads at once. `evaluate` must be a pure function of (context, frame): no state carried
/// between frames, so any frame can be computed alone, in any order, on any machine.
class Effect {
public:
    virtual ~Effect() = default;
    /// Surface, texture layers, height fields, camera, ship and lights of one frame.
    virtual FrameData evaluate(double frame, const Interrupter* interrupt = nullptr) const = 0;
    /// The same answer written into `data`, which holds an earlier answer of this effect (any
    /// frame, from any thread) or is empty. An effect may reuse that storage (a frame's images
    /// are tens of MB: fresh pages cost more than drawing them) but must leave in `data` exactly
    /// what evaluate(frame) returns, whatever was there. The default assigns evaluate().
    virtual void evaluateInto(double frame, FrameData& data,
                              const Interrupter* interrupt = nullptr) const {
        data = evaluate(frame, interrupt);
    }
    /// Fills `data.render` with the shot seen through `data.camera` (its storage may be reused,
    /// as in evaluateInto). The default projects the
    /// displaced, textured surface over a sky (core renderer); effects with their own composite
    /// (e.g. underwater light scattering) override it.
    virtual void render(FrameData& data, const RenderSettings& settings) const;
    /// The camera and the props' transforms at `frame` (any frame: the renderer's motion
    /// vectors ask for frame ± 1), exactly as evaluate(frame) gives them. The default calls
    /// evaluate(); an effect whose poses are cheap in closed form overrides it. Effect API 9.
    virtual ScenePose pose(double frame) const;
};

/// What a module exports. Plain data so that the host can read it before creating anything.
struct EffectModule {
    int apiVersion;               ///< must equal the host's kEffectApiVersion
    const char* name;             ///< the job's `effect` value, and the module's file stem
    const char* summary;          ///< one line for `celwater effects`
    const char* paramsSchema;     ///< JSON Schema (draft 7) of `params`, with defaults
    std::unique_ptr<Effect> (*create)(const EffectContext& context);
    /// The effect's own version ("1.2.0"; null or "" = unversioned), for a pipeline's records of
    /// what made a cache. celwater_add_effect sets it from its VERSION (default: the project's).
    const char* version;
};

}  // namespace celwater

#if defined(_WIN32)
#define CELWATER_EFFECT_API extern "C" __declspec(dllexport)
#else
#define CELWATER_EFFECT_API extern "C" __attribute__((visibility("default")))
#endif

/// The version an exported effect reports: celwater_add_effect defines it (its VERSION).
#ifndef CELWATER_EFFECT_VERSION
#define CELWATER_EFFECT_VERSION ""
#endif

/// Exports an effect: CELWATER_EXPORT_EFFECT(ocean, "FFT ocean", kSchemaText, OceanEffect)
/// where OceanEffect has a constructor taking `const celwater::EffectContext&`.
#define CELWATER_EXPORT_EFFECT(NAME, SUMMARY, SCHEMA, CLASS)                                  \
    CELWATER_EFFECT_API const celwater::EffectModule* celwater_effect_module() {              \
        static const celwater::EffectModule module{                                           \
            celwater::kEffectApiVersion, #NAME, SUMMARY, SCHEMA,                              \
            [](const celwater::EffectContext& c) -> std::unique_ptr<celwater::Effect> {       \
                return std::make_unique<CLASS>(c);                                            \
            },                                                                                \
            CELWATER_EFFECT_VERSION};                                                         \
        return &module;                                                                       \
    }

#endif  // CELWATER_EFFECT_H
