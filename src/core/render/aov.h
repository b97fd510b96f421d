// celwater — the AOVs of the shot (docs/COMPOSITING.md): the one accumulation and filter that
// every renderer of a shot uses (the core shot renderer, the caustics' underwater view), so that
// the beauty and every AOV come from the same samples.
//
// A renderer resolves each pixel into fragments: the parts of the pixel one surface (a triangle's
// samples, the sky, an underwater layer) covers, each with its weight (the fraction of the pixel,
// summing to at most 1), its object (an index into shotObjects()) and what the AOVs need there.
// PixelAovs takes a pixel's fragments and writes the channels AovLayout lays out after R, G, B, A:
// - Z, N, P, forward, backward: the values of the pixel's heaviest fragment (the earlier on a
//   tie), not averaged: a depth or position half-way between two surfaces is neither;
// - matte_<element>.A: the sum over fragments of weight × the fragment's matte value (0..1), so a
//   matte's edge is the beauty's edge;
// - CryptoObject00..02: Cryptomatte v1.2, the weights summed per object, the six largest as
//   (id, coverage) pairs in rank order (ties by object order).
// Everything is a pure function of the fragments and their order: the same bytes on any thread.
#ifndef CELWATER_CORE_RENDER_AOV_H
#define CELWATER_CORE_RENDER_AOV_H

#include <celwater/effect.h>
#include <celwater/framedata.h>

#include <glm/mat3x3.hpp>
#include <glm/vec2.hpp>
#include <glm/vec3.hpp>

#include <array>
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

namespace celwater {

/// Cryptomatte names of the scene's objects (their USD paths).
inline const char* const kWaterObject = "/World/FX/Water";
inline const char* const kSkyObject = "/World/Lights/Sky";
/// "/World/" + prop.path.
std::string propObject(const Prop& prop);
/// "/World/FX/" + mesh.name.
std::string meshObject(const SceneMesh& mesh);

/// The shot's objects in their fixed order (the index is AovFragment::object): the water, each
/// prop, each scene mesh, the sky. The render EXR's Cryptomatte manifest lists them.
std::vector<std::string> shotObjects(const FrameData& data);
/// Index of the sky in shotObjects(data), and of prop k.
inline std::uint32_t skyIndex(const FrameData& data) {
    return std::uint32_t(1 + data.props.size() + data.meshes.size());
}
inline std::uint32_t propIndex(std::size_t k) { return std::uint32_t(1 + k); }
inline std::uint32_t meshIndex(const FrameData& data, std::size_t k) {
    return std::uint32_t(1 + data.props.size() + k);
}

/// MurmurHash3_x86_32 of `name` with seed 0, as Cryptomatte hashes names, with its float fix:
/// a hash whose float exponent is all zeros or all ones gets bit 23 flipped, so that the id read
/// as a float32 is a normal number. The manifest writes it as 8 hex digits.
std::uint32_t cryptomatteHash(const std::string& name);
/// The hash's bits as the float32 that Cryptomatte's channels hold.
float cryptomatteId(std::uint32_t hash);
/// The hex digits of MurmurHash3_x86_32 of a layer name ("CryptoObject"): its first 7 are the
/// key of the cryptomatte/<key>/... header attributes.
std::string cryptomatteKey(const std::string& layerName);
/// The Cryptomatte layer name of the render EXR.
inline const char* const kCryptoLayer = "CryptoObject";
/// Ranks (id, coverage pairs) the render keeps per pixel: 3 RGBA channel sets.
constexpr int kCryptoRanks = 6;
/// Z of the sky (what no surface covers): far, finite, as Blender's own depth pass gives its
/// background, since compositing nodes turn +inf into NaN (Blender's Vector Blur does). The
/// render EXR's header states it (`celwater/skyDepth`).
constexpr float kSkyDepth = 1e10f;
/// The most matte elements an effect may declare (FrameData::mattes).
constexpr int kMaxMattes = 64;

/// The channels of a render with the AOVs of `groups` (AovGroup bits): R, G, B, A, then Z, N.X
/// N.Y N.Z, P.X P.Y P.Z, forward.u forward.v backward.u backward.v, matte_<name>.A per element,
/// CryptoObject00.R … CryptoObject02.A, each group present only if asked for (mattes only if
/// the effect declares some).
class AovLayout {
public:
    AovLayout() = default;
    AovLayout(unsigned groups, const std::vector<MatteElement>& mattes,
              const std::vector<std::string>& objects);
    unsigned groups = 0;
    int channelCount = 4;
    int z = -1, n = -1, p = -1, forward = -1, backward = -1, matte = -1, crypto = -1;
    int mattes = 0;                ///< matte channels (0 unless kAovMattes)
    std::vector<std::string> channels;
    std::vector<float> objectIds;  ///< cryptomatteId of each object
    bool any() const { return channelCount > 4; }
    /// The fragment data the renderer must compute (a group was asked for).
    bool wantsGeometry() const { return z >= 0 || n >= 0 || p >= 0; }
    bool wantsMotion() const { return forward >= 0; }
};

/// Per element of `mattes`, the index of its object in `objects` (kNoObject: none, or an
/// element the effect's own renderer fills).
constexpr std::uint32_t kNoObject = 0xffffffffu;
std::vector<std::uint32_t> matteObjects(const std::vector<MatteElement>& mattes,
                                        const std::vector<std::string>& objects);

/// The channels written as float32 (Z, P, Cryptomatte); every other one is half.
bool aovFloatChannel(const std::string& name);

/// One fragment of a pixel (see the file's comment).
struct AovFragment {
    float weight = 0.0f;
    std::uint32_t object = 0;
    float depth = kSkyDepth;   ///< m along the view axis
    glm::vec3 normal{0.0f};    ///< world, unit (0 for the sky)
    glm::vec3 position{0.0f};  ///< world, m (0 for the sky)
    glm::vec2 forward{0.0f};   ///< pixels to frame + 1 (u right, v up)
    glm::vec2 backward{0.0f};  ///< pixels to frame − 1
};

/// A pixel's fragments, accumulated, then written into its channels after R, G, B, A.
class PixelAovs {
public:
    explicit PixelAovs(const AovLayout& layout);
    /// Starts a new pixel.
    void clear();
    /// Adds a fragment; `mattes` holds layout.mattes values in 0..1 (nullptr = all 0).
    void add(const AovFragment& f, const float* mattes);
    /// Channels 4.. of the pixel whose first channel (R) is at `px`.
    void write(float* px) const;
    /// clear(), add(f with weight 1, mattes), write(px) in one step, for the many pixels that
    /// one fragment covers whole (the same values).
    void writeWhole(const AovFragment& f, const float* mattes, float* px) const;

private:
    const AovLayout* mLayout;
    AovFragment mBest;
    bool mHave = false;
    std::vector<float> mMattes;
    std::vector<float> mCoverage;          ///< per object
    std::vector<std::uint32_t> mTouched;   ///< objects with coverage, in first-seen order
};

/// The camera at `frame ± 1` and the props' transforms there, for the motion vectors.
struct ShotMotion {
    double dt = 1.0 / 24.0;  ///< seconds to frame + 1
    ScenePose before;        ///< frame − 1
    ScenePose after;         ///< frame + 1
};
/// The poses of `effect` at data.frame ± 1 (nullopt-like: an empty result when the settings ask
/// for no motion).
ShotMotion shotMotion(const Effect& effect, const FrameData& data, const RenderSettings& settings);

/// The projection of a world point through a camera into a w × h image (USD's horizontal
/// fit, as the renderers draw): pixel coordinates (x right, y down, centres at +½), false when
/// the point is not in front of the camera.
struct PixelProjector {
    PixelProjector(const Camera& camera, int width, int height);
    bool project(const glm::dvec3& world, glm::dvec2& pixel) const;
    /// A direction at infinity (the sky).
    bool projectDirection(const glm::dvec3& dir, glm::dvec2& pixel) const;
    glm::dmat3 viewRot;  ///< camera from world
    glm::dvec3 eye;
    double f, cx, cy;    ///< pixels
};

/// The screen motion in pixels (u right, v up) of a point from `from` (pixel now) to `to`
/// (pixel then); 0 when `ok` is false.
inline glm::vec2 pixelMotion(const glm::dvec2& from, const glm::dvec2& to, bool ok) {
    return ok ? glm::vec2(float(to.x - from.x), float(from.y - to.y)) : glm::vec2(0.0f);
}

/// OpenEXR's standard camera attributes of `camera` for a w × h image, as row-vector Imath
/// matrices (m[row][col], p' = p · M): worldToCamera (left-handed, +z the view direction) and
/// worldToNDC ((0, 0) the image's top-left corner, (1, 1) its bottom-right, after the divide by w).
std::array<float, 16> worldToCameraMatrix(const Camera& camera);
std::array<float, 16> worldToNdcMatrix(const Camera& camera, int width, int height);

}  // namespace celwater

#endif  // CELWATER_CORE_RENDER_AOV_H
