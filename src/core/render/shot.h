// celwater — the shot renderer (the paper's "Rendering" step, Table 1): projects the displaced,
// textured water surface of a FrameData through its camera over a sky, into a scene-linear image.
//
// Conventions
// - Scene: Y up, meters. Image: row 0 is the top; pixel (x, y) has its centre at (x+0.5, y+0.5).
// - Transforms (`Xform`) follow USD's XformCommonAPI with xformOpOrder
//   ["xformOp:translate", "xformOp:rotateXYZ"]: for column vectors
//       world = T(translate) · Rz(rz) · Ry(ry) · Rx(rx) · local,
//   i.e. a point is rotated about X first, then Y, then Z, then translated. (UsdGeomXformOp: "the
//   first axis named is the most local, so a single rotateXYZ is equivalent to the ordered ops
//   rotateZ rotateY rotateX"; ops listed first in xformOpOrder are the outermost.) Angles are
//   degrees, right-handed: rotateXYZ = (-90, 0, 0) turns the camera's view (-Z) to look straight
//   down (-Y); (+10, 0, 0) tilts it 10 degrees up.
// - Camera: looks down its local -Z, +Y up, square pixels. The horizontal aperture fits the image
//   width (horizontal field of view 2·atan(horizontalAperture / (2·focalLength))); the vertical
//   aperture is derived from the image aspect (Camera::verticalAperture is ignored), which is
//   USD's "fit horizontal" behaviour. clippingRange bounds what is drawn: geometry nearer than
//   the near plane is clipped (triangles crossing it are cut, never dropped), fragments beyond the
//   far plane are not drawn. fStop / focus distance (depth of field) are ignored.
// - Sun: `data.lights[0]` shines along its local -Z; the direction towards the sun is
//   R·(0, 0, 1). Without lights a default sun is used (elevation about 33 degrees, from -Z/+X).
//   Its colour × intensity tints the lit bands, the glint and the sun disc.
// - Surface: `data.surface`, drawn two-sided, quads split along (i,j)-(i+1,j+1). Normals are the
//   mesh's (or, when their count does not match the points, computed from the grid). Texture
//   layers are sampled at the interpolated `st`, bilinear, repeat wrap, with st.y = 0 the BOTTOM
//   row of the layer image (USD/RenderMan texture convention), after the layer's placement
//   (TextureLayer::placement); a layer that does not repeat is 0 outside [0, 1]². Layers aimed
//   at another mesh (TextureLayer::target) are not drawn. Without matching `st` (size not
//   nu·nv) layers are not applied. Layers are not mip-mapped: supersampling is the only filter.
// - Determinism: the image depends only on (data, settings, look), never on the thread count.
//   Triangles are binned per screen tile in mesh order, each tile rasterised by one task; a depth
//   tie keeps the earlier triangle.
//
// - Cost: set-up is linear in the triangles of the visible 16×16-quad blocks of the visible
//   patch copies, rasterisation in the covered samples, shading (the largest part) in pixels
//   (shadePerSample: in samples). The ocean example at 1280×720, supersample 2 (257² mesh,
//   tileRepeat 2: 7 of 25 copies and ~450k of their 920k triangles survive culling) costs
//   about 120–130 ms of CPU per frame on one core (set-up ~20, raster ~20, shading ~80: far
//   water puts several triangles in a pixel, each shaded once).
//
// Degenerate inputs: width or height <= 0 gives an empty RGBA image; an empty surface (nu or
// nv < 2) gives the sky (or, underwater, the water) alone; `points.size() != nu·nv`, focal length
// or horizontal aperture <= 0 throw std::invalid_argument; supersample is clamped to [1, 4];
// a near plane <= 0 is taken as 1 mm.
#ifndef CELWATER_CORE_RENDER_SHOT_H
#define CELWATER_CORE_RENDER_SHOT_H

#include <celwater/effect.h>
#include <celwater/framedata.h>

#include "core/math/xform.h"  // rotationXYZ: the convention cameras and lights use here
#include "core/render/aov.h"

#include <glm/mat3x3.hpp>
#include <glm/vec3.hpp>

#include <string>
#include <vector>

namespace celwater {

/// Colours are scene-linear in the working space.
struct ShotLook {
    glm::vec3 skyZenith{0.18f, 0.36f, 0.80f};
    glm::vec3 skyHorizon{0.62f, 0.78f, 0.95f};
    glm::vec3 waterDeep{0.01f, 0.08f, 0.20f};
    glm::vec3 waterShallow{0.05f, 0.32f, 0.45f};
    glm::vec3 foamColor{0.95f, 0.97f, 1.0f};
    /// TextureLayers whose first channel (0..1) mixes foamColor over the water, combined by
    /// maximum (the ocean's whitecaps and a wake's foam, each with its own placement).
    std::vector<std::string> foamLayers{"foam"};
    /// TextureLayer whose R,G,B,A is composited over the water colour ("" = none):
    /// out = mix(water, rgb, a). Channels are found by name ("R","G","B","A"); without names the
    /// first four are taken; a missing alpha is 1; a one-channel layer is grey.
    std::string colorLayer;
    /// Number of light bands of the cel shading (0 = smooth). The sun's Lambert term is cut into
    /// this many flat levels; the Fresnel sky reflection is cut likewise.
    int celBands = 3;
    /// Draw the periodic surface patch repeated this many times around its centre on each side
    /// (0 = the patch alone), so a wide camera sees open water to the horizon. The period is read
    /// from the mesh by surfacePeriod(): Lx = points[nu-1].x - points[0].x,
    /// Lz = points[(nv-1)·nu].z - points[0].z, which is exact when the mesh closes its period
    /// with (N+1)² vertices, last = first + L.
    /// Copies meet without cracks only if the mesh really is periodic (the last row and column
    /// equal the first plus L). Copies, and blocks of 16×16 quads of a copy, that lie outside the
    /// view are skipped before any triangle set-up.
    int tileRepeat = 0;
    /// The camera is under the surface, looking up (caustics): the surface is seen from below,
    /// the sky through it (refracted, Snell's window; total internal reflection shows the deep),
    /// and everything is fogged towards the water colour by distance (underwaterVisibility).
    bool underwater = false;

    // Added fields (defaults keep the look above).
    /// Samples per pixel along each axis (1..4), box-filtered down: 2 = 4 samples per pixel.
    int supersample = 2;
    /// false: visibility is resolved per sample, but the shader runs once per pixel for each
    /// distinct triangle (or the sky) among its samples, at their centroid (as MSAA does):
    /// silhouettes, the horizon and patch edges are anti-aliased, band and texture edges inside a
    /// triangle are not. true: every sample is shaded (full supersampling, about supersample²
    /// times the shading cost).
    bool shadePerSample = false;
    /// Distance haze towards skyHorizon: fraction 1 - exp(-distance / hazeDistance), meters.
    /// 0 = no haze.
    float hazeDistance = 3000.0f;
    /// Underwater: distance at which the fog reaches 1 - 1/e, meters (> 0).
    float underwaterVisibility = 40.0f;
    /// Sun disc brightness in the sky (× light colour × intensity), scene-linear. 0 = no disc.
    float sunDiscIntensity = 20.0f;
    /// Brightness of the soft glow around the sun (× light colour × intensity). 0 = none.
    float sunGlow = 0.25f;
    /// Hard-edged sun glint on the water: drawn where the mirror direction is within glintSize
    /// degrees of the sun, adding glintStrength × light colour × intensity. 0 = none.
    float glintSize = 2.0f;
    float glintStrength = 1.0f;
    /// Level of detail of the surface: where a grid edge spanning several vertices still
    /// projects to at most this many output pixels, the surface is drawn from that coarser
    /// subset of its vertices (every 2nd … 16th row or column, chosen per band of 16 quads of
    /// the tiled copies, so coarse and fine parts share their edge vertices and meet without
    /// cracks). Near the camera the full grid is always drawn. 0 = always the full grid.
    /// Off by default: on the ocean example far wave faces still project several samples tall,
    /// so a useful setting (4 and up) visibly changes the horizon's waves.
    float lodPixels = 0.0f;
    /// Where the surface is another object than the water (the longshore's beach, merged into
    /// its render mesh): the surface layer `objectLayer`'s channel `objectChannel` >= 0.5 makes
    /// a fragment `object` (a name of shotObjects()) for the Cryptomatte and the mattes. "" =
    /// the surface is the water everywhere.
    std::string objectLayer, objectChannel, object;
    /// Props alone over nothing (the caustics' fish, composited into the underwater view): what
    /// no surface covers is transparent black, A is the props' coverage, and the AOVs get no
    /// fragment for it.
    bool transparentSky = false;
    /// Light falling straight down onto the props (the caustic network): the surface layer
    /// `propLightLayer`'s channel `propLightChannel` at st = (x, z) · propLightScale +
    /// propLightOffset of a prop point adds propLightColor × mask × max(0, n · up). "" = none.
    std::string propLightLayer, propLightChannel;
    glm::vec3 propLightColor{0.0f};
    glm::vec2 propLightScale{1.0f}, propLightOffset{0.0f};
};

/// The water surface's look for a USD material (docs/LOOK.md): what this renderer draws on calm
/// water facing up under `sun` (lights[0] of the frames; nullptr = the default sun), emitted so
/// that any renderer shows the flat cel colour whatever its lights, with `foamLayer` ("" =
/// none; channel `foamChannel`) mixing in the foam as lit by the same band; roughness from the
/// glint's size, water's index of refraction; `cel` the renderer's own shading
/// (celWaterShading) with `foamLayer`'s channel as its foam mask.
MaterialLook calmWaterLook(const ShotLook& look, const DistantLight* sun,
                           const std::string& foamLayer, const std::string& foamChannel);

/// What surface() does to water seen from above, for MaterialLook::cel (model "water"): the
/// look's colours, bands, glint, haze and the foam's shadow; no masks or layers (the caller's).
CelShading celWaterShading(const ShotLook& look);

/// The per-channel gain (a MaterialLook's overlayColor) that turns an overlay layer of one colour,
/// premultiplied (rgb = layerColor · A), into mix(base, target, A) through UsdUVTexture's
/// scale: (target − base) / layerColor. A channel the layer never has (layerColor 0) gets 0.
glm::vec3 premultipliedOverlayGain(const glm::vec3& base, const glm::vec3& target,
                                   const glm::vec3& layerColor);

/// The sky of `look` as one dome colour: the mean of the renderer's sky over the hemisphere.
SkyLook skyDomeLook(const ShotLook& look);

/// The sun as the renderer's sky draws it (from `sun`, lights[0] of the frames; nullptr = the
/// default sun): the unit direction towards it, its tint (colour × intensity) and the cosine of
/// its disc's angular radius (half the light's angle, at least 0.25°).
struct SkySun {
    glm::vec3 towards{0.0f, 1.0f, 0.0f};
    glm::vec3 tint{1.0f};
    float cosRadius = 1.0f;
};
SkySun skySun(const DistantLight* sun);

/// The renderer's sky along the unit direction `d` (what a ray that misses the water shows, and,
/// without the sun, what the water reflects): look.skyHorizon to look.skyZenith by √d.y (the
/// horizon colour below it), with the sun's disc and glow when `withSun`.
glm::vec3 skyColor(const ShotLook& look, const SkySun& sun, const glm::vec3& d, bool withSun);

/// skyColor with the sun in every direction, as a dome's environment (SkyLook::textureLayer):
/// R, G, B of `width` × width/2 texels in the OpenEXR latitude-longitude layout (+Y the top
/// pole, the centre column towards +Z, each texel the direction of its centre). width ≥ 2.
Image skyEnvironment(const ShotLook& look, const SkySun& sun, int width);

/// The layer "sky" for SkyLook::textureLayer of an effect drawn by this renderer (ocean, wake,
/// longshore): skyEnvironment of `look` under `sun` (nullptr = the default sun), as wide as the
/// caustics' dome, min(2 · resolution, 1024); a repeating colour layer on no material.
TextureLayer skyDomeLayer(const ShotLook& look, const DistantLight* sun, int resolution);

/// The dome of an effect drawn by this renderer: skyDomeLook(look), and, given `layer`,
/// skyDomeLayer into it, named in the dome's textureLayer (its environment).
SkyLook skyDome(const ShotLook& look, const DistantLight* sun, int resolution,
                TextureLayer* layer);

/// The unit direction towards the sun used for `data` (lights[0], or the default sun).
glm::vec3 sunDirection(const FrameData& data);

/// Renders `data.surface` (with its texture layers and `data.lights`) and the props that have a
/// mesh (`data.props[k].mesh` at `xform`, cel-shaded: their flat colour under the sun's bands,
/// hazed or fogged as the water, in the same z-buffer, so the water cuts them) through
/// `data.camera`. Returns an image of settings.width × settings.height: R, G, B, A (A = 1, the
/// sky is opaque), then the AOVs of settings.aovs (AovLayout, from the same samples: see aov.h),
/// the mattes being `data.mattes`. Motion vectors need `motion` (the poses at frame ± 1; null =
/// none: the camera and props still, the mesh moving by its velocities). The beauty's bytes do
/// not depend on the AOVs. Deterministic, thread-safe (uses TBB inside; safe to call from many
/// threads at once).
Image renderShot(const FrameData& data, const RenderSettings& settings, const ShotLook& look,
                 const ShotMotion* motion = nullptr);
/// A part of the shot: pixels [x0, x0 + width) × [y0, y0 + height) of the settings' frame.
struct ShotWindow {
    int x0 = 0, y0 = 0, width = 0, height = 0;
};
/// `window` clamped to the frame (null: the whole frame).
ShotWindow clampedWindow(const RenderSettings& settings, const ShotWindow* window);
/// The part of the frame that data.props' meshes can cover (their projected points' bounds and
/// a pixel around them; the whole frame when a point is not in front of the camera; empty
/// without a mesh in view).
ShotWindow propsWindow(const FrameData& data, const RenderSettings& settings);

/// renderShot into `out`, whose storage is kept when it already has the shot's size and
/// channels (a frame loop's previous shot: no fresh pages); every value is overwritten. `out`
/// may be `data.render` (the renderer never reads it). With a `window`, only that part of the
/// frame is drawn, into an image of its size, with the values the whole frame has there (the
/// motion vectors in the frame's pixels).
void renderShotInto(Image& out, const FrameData& data, const RenderSettings& settings,
                    const ShotLook& look, const ShotMotion* motion = nullptr,
                    const ShotWindow* window = nullptr);

/// An effect drawn by renderShotInto keeps its shot's storage from frame to frame (hundreds of
/// MB with every AOV at 1920×1080, whose fresh pages cost more than drawing them): its
/// evaluateInto takes the previous shot out of `data` with keepShot(data) before it resets
/// `data`, and puts the result in data.effectState (a host sees no stale shot); its render()
/// draws into shotStorage(data), which is data.render with that storage moved back in. Only for
/// an effect that uses FrameData::effectState for nothing else.
std::shared_ptr<void> keepShot(FrameData& data);
Image& shotStorage(FrameData& data);

}  // namespace celwater

#endif  // CELWATER_CORE_RENDER_SHOT_H
