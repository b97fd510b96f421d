// celwater — what an effect answers for one frame. Writers turn it into files; they never add content.
#ifndef CELWATER_FRAMEDATA_H
#define CELWATER_FRAMEDATA_H

#include <celwater/image.h>

#include <glm/vec2.hpp>
#include <glm/vec3.hpp>

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace celwater {

/// A regular grid mesh on the water plane (scene Y up, meters). Vertex (i, j) is
/// `points[j * nu + i]`; quad (i, j) joins (i,j) (i+1,j) (i+1,j+1) (i,j+1). The topology and
/// `st` must be the same on every frame of a job (USD keeps them unsampled).
struct SurfaceMesh {
    int nu = 0;  ///< vertices along +X (u)
    int nv = 0;  ///< vertices along +Z (v)
    std::vector<glm::vec3> points;         ///< meters
    std::vector<glm::vec3> normals;        ///< unit, per vertex
    std::vector<glm::vec3> velocities;     ///< meters per second (analytic, not differenced)
    std::vector<glm::vec3> accelerations;  ///< meters per second², may be empty
    std::vector<glm::vec2> st;             ///< texture coordinates, per vertex, in [0, 1]

    bool empty() const { return nu < 2 || nv < 2; }
};

/// The period (Lx, Lz) of a mesh that closes one period of a repeating sea with its last row
/// and column (last = first + L): last minus first vertex along each grid axis, in double. What
/// the shot renderer tiles by and the USD stage places its copies by (FrameData::surfaceRepeat).
/// Needs points.size() == nu · nv and a non-empty mesh.
inline glm::dvec2 surfacePeriod(const SurfaceMesh& m) {
    const std::size_t nu = static_cast<std::size_t>(m.nu), nv = static_cast<std::size_t>(m.nv);
    return {double(m.points[nu - 1].x) - m.points[0].x,
            double(m.points[(nv - 1) * nu].z) - m.points[0].z};
}

/// UsdTransform2d's mapping of texture coordinates, applied in its order: scale, then rotate
/// (degrees, counter-clockwise), then translate: out = R(rotation) · (st ⊙ scale) + translation.
struct Transform2d {
    glm::vec2 scale{1.0f};
    float rotation = 0.0f;  ///< degrees
    glm::vec2 translation{0.0f};

    bool identity() const {
        return scale == glm::vec2(1.0f) && rotation == 0.0f && translation == glm::vec2(0.0f);
    }
};

/// One texture map, written as `textures/<name>.####.exr`.
struct TextureLayer {
    std::string name;  ///< file stem and USD shader name stem, e.g. "foam", "caustics"
    /// Colour channels (R, G, B) are scene-linear in the working space and tagged so in the EXR
    /// header; every other channel is data and is never converted.
    bool hasColor = false;
    /// Material input the layer drives in USD: "diffuse", "emissive", "displacement" or "" (none).
    std::string materialInput;
    /// Channels stored as 32-bit float (exact integers such as cell ids above 2048); every
    /// other channel is half float.
    std::vector<std::string> floatChannels;
    /// true: continuous-tone content (a displacement, sand grain), which PIZ's wavelet packs
    /// best; false: flat cel content (foam, caustic lines, masks, the sky's gradient), which zip
    /// packs smaller and faster. Read by the maps' `output.compression` "auto" only.
    bool continuousTone = false;
    /// Where the layer lies on its mesh: the texture is looked up at placement(st) (a layer that
    /// follows a ship is placed anew every frame). Identity for layers in the mesh's st space.
    Transform2d placement;
    /// true: the texture repeats (periodic maps); false: outside [0, 1]² it is 0 (black), as a
    /// map that covers only part of the mesh must be.
    bool repeat = true;
    /// The mesh whose material the layer feeds: "" = the water surface, else the name of one of
    /// FrameData::meshes.
    std::string target;
    Image image;
};

/// A height field on the water plane, written as a one-voxel-thick FloatGrid slab.
/// Sample (i, k) sits at world (origin.x + i * voxelSize, 0, origin.y + k * voxelSize);
/// `values[k * nx + i]`.
struct HeightField {
    std::string name;  ///< grid name: "height", "mask"
    int nx = 0;
    int nz = 0;
    double voxelSize = 1.0;  ///< meters
    glm::dvec2 origin{0.0};  ///< world (x, z) of sample (0, 0), meters
    std::vector<float> values;
};

/// Translate then rotate (XformCommonAPI order), rotations in degrees about X, Y, Z.
struct Xform {
    glm::dvec3 translate{0.0};
    glm::vec3 rotateXYZ{0.0f};
};

/// A perspective camera looking down its local -Z with +Y up. Lens and film back in millimetres.
struct Camera {
    Xform xform;
    float focalLength = 35.0f;         ///< mm
    float horizontalAperture = 36.0f;  ///< mm
    float verticalAperture = 20.25f;   ///< mm
    float focusDistance = 10.0f;       ///< meters
    float fStop = 0.0f;                ///< 0 = no depth of field
    glm::vec2 clippingRange{0.1f, 10000.0f};  ///< meters
};

/// A light infinitely far away (the sun), shining along its local -Z.
struct DistantLight {
    std::string name = "Sun";
    Xform xform;
    glm::vec3 color{1.0f};  ///< working space, linear
    float intensity = 1.0f;
    float angle = 0.53f;  ///< degrees, angular diameter
};

/// A prop's geometry as the host reads it from its asset (EffectContext::assets): the meshes
/// below the asset's defaultPrim, with their transform ops, fan-triangulated, in the space the
/// referencing prim sees them in. Effect API 9.
struct AssetMesh {
    std::vector<glm::vec3> points;          ///< meters, asset space
    std::vector<std::uint32_t> triangles;   ///< three indices into `points` per triangle
    /// Per triangle, the flat colour of its mesh: the mesh's `primvars:displayColor`, else its
    /// bound UsdPreviewSurface's `diffuseColor`, else mid grey; working space, linear.
    std::vector<glm::vec3> colors;
};

/// An asset placed in the scene and moved every frame: a ship, a fish. Written as an Xform at
/// `/World/<path>` referencing `asset`, with sampled transforms; drawn in the shot from `mesh`.
struct Prop {
    std::string path;   ///< prim path below /World, e.g. "Ship" or "Props/Fish_1"
    std::string asset;  ///< as the job gives it (relative to the job file, or absolute)
    Xform xform;
    /// The asset's geometry (EffectContext::assets), drawn by the shot renderer at `xform`;
    /// null = not drawn (no asset, or one the host could not read). Effect API 9.
    std::shared_ptr<const AssetMesh> mesh;
};

/// A mesh of the scene that does not move (e.g. the beach), with its own material fed by the
/// layers whose TextureLayer::target is `name`. Its points and st must be the same every frame.
struct SceneMesh {
    std::string name;  ///< e.g. "Beach": /World/FX/Beach/Geom/BeachSurface, material BeachMat
    SurfaceMesh mesh;  ///< normals required; velocities may be empty (static)
};

/// A mask read from one channel of a texture layer (the layer's name and the channel's).
struct CelMask {
    std::string layer;
    std::string channel;
};

/// How the effect's own shot renderer shades a material, for a DCC helper that rebuilds the
/// preview's cel look from the stage's maps and lights (docs/LOOK.md §7): UsdPreviewSurface
/// cannot say it. The USD export writes it into the facts file beside the stage. Colours are
/// working space, linear. Constant over a job. Effect API 11.
struct CelShading {
    /// "" = none (the MaterialLook alone). "water": water seen from above as the core shot
    /// renderer shades it (src/core/render/shot.h): mix(waterDeep, waterShallow · sun, band of
    /// the sun's elevation over the normal, `bands` flat levels), the Fresnel sky reflection cut
    /// into bands, the sun's glint, lit foam, the colour layers over it, then haze. "flat": the
    /// material's own colour (its look) as it is, then haze. "underwater": a plane seen from
    /// below as the caustics' view composites it over what lies behind: the look's colour at the
    /// look's opacity, the colour layers over it, all fading out with distance (fogDistance)
    /// and over the outer quarter of the square |x|, |z| ≤ fadeHalfSize.
    std::string model;
    glm::vec3 waterDeep{0.0f}, waterShallow{0.0f};
    glm::vec3 foam{0.0f};  ///< foam colour (lit by the band: × mix(foamShadow, sun, band))
    glm::vec3 skyZenith{0.0f}, skyHorizon{0.0f};  ///< the reflected sky's gradient; haze colour
    int bands = 0;              ///< light bands (0 = smooth)
    float glintSize = 0.0f;     ///< degrees between the mirror direction and the sun
    float glintStrength = 0.0f;  ///< × the sun's colour × intensity
    float hazeDistance = 0.0f;  ///< metres: haze 1 − exp(−distance / hazeDistance); 0 = none
    float foamShadow = 0.0f;    ///< the foam's brightness in the darkest band
    std::vector<CelMask> foamMasks;  ///< foam coverage: the maximum of these masks
    /// Colour layers (R, G, B premultiplied by A) laid over the water, in order, each at
    /// `overOpacity`: out · (1 − A · o) + rgb · o.
    std::vector<std::string> overLayers;
    float overOpacity = 1.0f;
    float fogDistance = 0.0f;   ///< "underwater": metres to 1/e
    float fadeHalfSize = 0.0f;  ///< "underwater": half the plane's side, metres
};

/// What a material looks like in the effect's own preview, for the USD stage's UsdPreviewSurface
/// (docs/LOOK.md): the base colour with one texture layer laid over it. Constant over a job.
struct MaterialLook {
    /// The mesh: "" = the water surface, else the name of one of FrameData::meshes.
    std::string target;
    glm::vec3 color{0.0f};  ///< base colour, working space, linear
    /// The TextureLayer laid over the base colour ("" = none; it must target the same mesh).
    /// A data layer (hasColor false) holds the mask alone, in its one channel: the colour is
    /// base + mask · (overlayColor − base). A colour layer (hasColor) holds its colour
    /// premultiplied by its alpha: the colour is base + overlayColor · rgb (per channel gain).
    std::string overlayLayer;
    std::string overlayChannel;  ///< the mask's channel (data layer) or the alpha's ("A")
    /// Data layer: the colour where the mask is 1 (foam), working space, linear. Colour layer:
    /// the gain on its rgb (1 = as is).
    glm::vec3 overlayColor{0.0f};
    float roughness = 0.0f;        ///< specular roughness, 0 (mirror) – 1
    float ior = 1.0f;              ///< index of refraction (specular strength)
    float opacity = 1.0f;          ///< 0 (clear) – 1 (opaque)
    /// A data layer (its one channel; it must target the same mesh) of how much of what lies
    /// behind the surface shows through it: the opacity is opacity · (1 − texel), so 0 (and
    /// outside a map that does not repeat) keeps `opacity`. "" = `opacity` alone. Effect API 7.
    std::string seeThroughLayer;
    /// true: the colour is emitted and the diffuse is black, so the surface looks the same
    /// under any light (the cel look is flat); false: the colour is the diffuse albedo.
    bool emissive = false;
    /// The preview's shading of the material, for DCC helpers (not the stage). Effect API 11.
    CelShading cel;
};

/// The light of the sky as a dome around the scene (a UsdLux DomeLight), so a render of the
/// stage alone is lit and has a background.
struct SkyLook {
    glm::vec3 color{0.0f};  ///< the dome as one colour, working space, linear
    float intensity = 0.0f;  ///< 0 = no dome
    /// A colour layer (R, G, B; target "", repeating, no materialInput) that is the dome's
    /// environment in the OpenEXR latitude-longitude layout (2N × N, +Y the top pole, the
    /// centre column towards +Z); where it is written the dome shows it (colour 1) instead of
    /// `color`. "" = the colour alone. Effect API 6.
    std::string textureLayer;
};

/// One element the effect draws, as a matte of the render EXR: channel `matte_<name>.A`, the
/// pixel's antialiased coverage by the element, from the beauty's own samples (its edges are
/// the beauty's). The element is the part of `object` where `layer`'s `channel` (a data mask in
/// 0..1 on that object's surface, looked up as the beauty looks up its layers) covers it:
/// - `object`: the scene object by its USD path, as the Cryptomatte names it:
///   "/World/FX/Water" (the water surface), "/World/FX/<mesh>" (a FrameData::meshes entry),
///   "/World/<prop path>" (a prop: "/World/Ship", "/World/Props/Fish_1"), "/World/Lights/Sky"
///   (what no surface covers);
/// - `layer` "" = the whole object; else a TextureLayer of the frame (or one the effect's
///   renderer makes for the shot) and `channel` its mask channel;
/// - `invert`: the element is where the mask is 0 (1 − mask);
/// - `object` "" with a `layer`: the mask on every surface fragment (the water and what an
///   effect merged into its render mesh, as the longshore's beach).
/// Declared by the effect (the same every frame); the renderer fills them (kAovMattes).
/// An effect with its own renderer may fill elements of its own by name (the caustics' lines,
/// sun, beams) and leaves `object` empty for them. Effect API 9.
struct MatteElement {
    std::string name;     ///< letters, digits, '_': the channel is matte_<name>.A
    std::string object;   ///< USD path of the object, or "" (filled by the effect's renderer)
    std::string layer;    ///< mask layer, "" = the whole object
    std::string channel;  ///< the mask's channel in `layer`
    bool invert = false;
};

/// The whole answer of `Effect::evaluate(frame)`.
struct FrameData {
    double frame = 0.0;                ///< the frame number (USD time code)
    SurfaceMesh surface;               ///< may be empty (an effect without a displaced mesh)
    /// The surface is one period of a sea that repeats: it is seen repeated this many times on
    /// each side, (2k+1)² patches in all, patch (a, b) (a, b in [−k, k]) offset by (a·Lx, 0,
    /// b·Lz), (Lx, Lz) = surfacePeriod(surface), as the shot renderer tiles it. The USD stage
    /// instances the (2k+1)² − 1 copies (docs/USD_TILES.md). 0 = the patch alone. The same every
    /// frame. Effect API 8.
    int surfaceRepeat = 0;
    std::vector<TextureLayer> layers;  ///< texture maps
    std::vector<HeightField> fields;   ///< height fields (same grid for all of one frame)
    Camera camera;                     ///< the shot camera
    std::vector<Prop> props;           ///< ship, fish, ... (same paths every frame)
    std::vector<SceneMesh> meshes;     ///< static meshes besides the water (the beach)
    std::vector<DistantLight> lights;
    /// The materials' looks (at most one per target; the same every frame) and the sky.
    std::vector<MaterialLook> looks;
    SkyLook sky;
    /// The mattes of the render EXR (kAovMattes), in channel order. Effect API 9.
    std::vector<MatteElement> mattes;
    /// The shot through the camera, filled by Effect::render: R, G, B, A, then the AOVs that
    /// RenderSettings::aovs asks for, named as docs/COMPOSITING.md lists them (Z, N.X, ...,
    /// matte_<element>.A, CryptoObject00.R, ...).
    Image render;
    /// Opaque to hosts and writers: what an effect hands from evaluate to render of the same
    /// frame (e.g. a mip pyramid of a layer), and its buffers to the next evaluateInto. Hosts
    /// keep it with the FrameData, never read it, never give one effect's FrameData to another,
    /// and drop it before unloading the effect's module (its deleter is the module's code).
    std::shared_ptr<void> effectState;
};

}  // namespace celwater

#endif  // CELWATER_FRAMEDATA_H
