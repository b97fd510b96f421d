// celwater — the shot renderer (the paper's "Rendering" step, Table 1): projects the displaced,
// textured water surface of a FrameData through its camera over a sky, into a scene-linear image.
#ifndef CELWATER_CORE_RENDER_SHOT_H
#define CELWATER_CORE_RENDER_SHOT_H

#include <celwater/effect.h>
#include <celwater/framedata.h>

#include <glm/vec3.hpp>

#include <string>

namespace celwater {

/// Colours are scene-linear in the working space.
struct ShotLook {
    glm::vec3 skyZenith{0.18f, 0.36f, 0.80f};
    glm::vec3 skyHorizon{0.62f, 0.78f, 0.95f};
    glm::vec3 waterDeep{0.01f, 0.08f, 0.20f};
    glm::vec3 waterShallow{0.05f, 0.32f, 0.45f};
    glm::vec3 foamColor{0.95f, 0.97f, 1.0f};
    /// TextureLayer whose first channel (0..1) mixes foamColor over the water ("" = none).
    std::string foamLayer = "foam";
    /// TextureLayer whose R,G,B,A is composited over the water colour ("" = none).
    std::string colorLayer;
    /// Number of light bands of the cel shading (0 = smooth).
    int celBands = 3;
    /// Draw the periodic surface patch repeated this many times around its centre on each side
    /// (0 = the patch alone), so a wide camera sees open water to the horizon.
    int tileRepeat = 0;
    /// The camera is under the surface, looking up (caustics): the sky is seen through the water.
    bool underwater = false;
};

/// Renders `data.surface` (with its texture layers and `data.lights`) through `data.camera`.
/// Returns an RGBA image of settings.width × settings.height. Deterministic, thread-safe.
Image renderShot(const FrameData& data, const RenderSettings& settings, const ShotLook& look);

}  // namespace celwater

#endif  // CELWATER_CORE_RENDER_SHOT_H
