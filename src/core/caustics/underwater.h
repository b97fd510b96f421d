// celwater — the underwater view of the caustics effect (paper section 4, Fig. 3): the caustic
// texture mapped on a flat, horizontal water plane, plane and background image projected onto
// the view plane of a perspective camera below the surface, and ScatI blended over the result.
//
// Scene: Y up, meters. The plane is y = height over x, z in [-size/2, size/2]; its texture
// coordinates are st = ((x + size/2) / size, (z + size/2) / size) · tiles (repeating), with t = 0
// on the bottom row of the texture image (USD UsdUVTexture's convention). The camera follows
// celwater::Camera: it looks down its local -Z, +Y up, rotateXYZ in degrees applied X, then Y,
// then Z; the horizontal aperture and the image's aspect ratio fix the field of view (the
// vertical aperture is horizontalAperture · height / width, so pixels stay square).
// The background is an image surface filling the view behind the water (Fig. 3a): it is mapped
// to the view plane as is. Per pixel (colours scene-linear, working space):
//     f = exp(-distance / fogDistance) · edge for a ray reaching the plane, else 0, where edge
//       fades linearly from 1 to 0 over the outer quarter of the plane (no visible border)
//     c = background · (1 - a_s) + surfaceColor · a_s,  a_s = surfaceOpacity · f
//     c = c · (1 - a_l) + lineColor · a_l,              a_l = coverage(st) · f
//     c = c · (1 - A) + RGB                             (ScatI, premultiplied)
// The texture is filtered with a box mip-map (trilinear, footprint from the analytic ray
// derivatives), so the distant network fades smoothly instead of aliasing. The per-frame
// composite addresses the texels in float arithmetic (TextureMips::sampleWrapped, within about
// 2e-4 texel of sample()), four pixels at a time with SSE2 where available.
// Rows are rendered in parallel; the result does not depend on the thread count, nor on SSE2
// (the vector path does the scalar path's float operations lane by lane).
#ifndef CELWATER_CORE_CAUSTICS_UNDERWATER_H
#define CELWATER_CORE_CAUSTICS_UNDERWATER_H

#include "core/raster/raster.h"
#include "core/render/aov.h"
#include "core/render/shot.h"

#include <celwater/framedata.h>
#include <celwater/image.h>

#include <glm/mat3x3.hpp>
#include <glm/vec3.hpp>

#include <cstddef>
#include <cstdint>
#include <memory>
#include <vector>

namespace celwater {

class ScatterPlan;

/// What an underwater matte element is (FrameData::mattes of the caustics, in order): the
/// weight of its part in the composite, so that the mattes of a pixel sum to 1.
enum class UnderwaterMatte {
    Object,  ///< a prop by its object (MatteElement::object): its coverage under ScatI
    Lines,   ///< the caustic lines
    Sun,     ///< the sun's disc, where the sky shows
    Beams,   ///< ScatI: the beams and the light near the sun (in front of everything)
    Water,   ///< the plane's tint
    Sky,     ///< the background image surface (sky and sun)
};

/// What UnderwaterView::renderInto needs besides the view: the layout, the objects' indices, the
/// kind of every matte element, the sun disc (pixels) and the poses at frame ± 1.
struct UnderwaterAovs {
    const AovLayout* layout = nullptr;
    std::uint32_t water = 0, sky = 0;                ///< object indices
    std::vector<std::uint32_t> matteObject;          ///< per element (Object kind)
    std::vector<UnderwaterMatte> matteKind;          ///< per element
    std::vector<std::pair<float, std::uint32_t>> ids;  ///< Cryptomatte id → object index
    glm::dvec2 sunCentre{0.0};                       ///< pixels
    double sunRadius = 0.0;                          ///< pixels
    Camera before, after;                            ///< the camera at frame − 1, + 1
};

/// The props laid into the view (UnderwaterView::renderInto): a renderShot pass over nothing
/// (ShotLook::transparentSky) of `window` of the frame, premultiplied R, G, B, A first, then
/// the AOV channels the view's AOVs read (Z, N, P, forward, backward, Cryptomatte).
struct UnderwaterProps {
    const Image* image = nullptr;
    ShotWindow window;
};

struct UnderwaterLook {
    double height = 0.0;     ///< water plane height, meters
    double size = 60.0;      ///< plane extent, meters
    double tiles = 12.0;     ///< texture repeats across the plane
    glm::vec3 surfaceColor{0.1f, 0.45f, 0.55f};
    double surfaceOpacity = 0.45;
    glm::vec3 lineColor{0.8f, 0.95f, 1.0f};
    double fogDistance = 30.0;  ///< meters
};

/// World direction (unit) of the ray through image point (px, py) in pixels of a w × h image.
glm::dvec3 cameraRay(const Camera& camera, double px, double py, int width, int height);

struct SkyParams;

/// The underwater view's background and ScatI as a dome around the camera, for a USD DomeLight
/// (docs/LOOK.md): `out` becomes a width × width/2 R, G, B image in the OpenEXR
/// latitude-longitude layout (row 0 the +Y pole, the centre column towards +Z, longitude
/// growing to the left). A direction in front of the camera shows what the view shows there:
/// the background (renderBackground's gradient, glow and sun, continued past the frame's
/// edges), with `scatter` (ScatI of the view, premultiplied RGBA, any size) laid over it inside
/// the frame; behind the camera the gradient mirrored (continuous at the sides). Every texel
/// is written; rows in parallel, the same bytes for any thread count.
void renderEnvironmentInto(Image& out, const Camera& camera, const SkyParams& sky,
                           const Image& scatter, int width);

/// A box-filtered mip pyramid of a square or rectangular coverage image, wrapped in x and y.
class TextureMips {
public:
    TextureMips() = default;
    explicit TextureMips(const CoverageImage& base);
    /// Level 0 read in place: texel (x, y) is data[(y · width + x) · stride] · scale (one
    /// channel of an interleaved image, scaled as it is read). `data` must outlive the mips;
    /// the same bytes as the CoverageImage constructor given those products.
    TextureMips(const float* data, int width, int height, std::size_t stride, float scale);
    TextureMips(const TextureMips&) = delete;
    TextureMips& operator=(const TextureMips&) = delete;
    TextureMips(TextureMips&&) = default;
    TextureMips& operator=(TextureMips&&) = default;

    /// Level 0 filled by the caller, for a pyramid reused frame after frame: makes the pyramid
    /// own a dense width × height plane (row-major, row 0 first) and returns it. With the size
    /// of the previous call the storage is reused as is (no allocation, no clearing): the
    /// caller writes every texel, from any number of threads on disjoint rows, then calls
    /// finishLevels(). Until then the pyramid must not be sampled. A size <= 0 empties the
    /// pyramid and returns nullptr.
    float* beginLevels(int width, int height);
    /// Builds levels 1, 2, ... from level 0 (in parallel, the same bytes for any thread count,
    /// in the storage of the previous frame when the size is unchanged). Afterwards the pyramid
    /// samples exactly like one constructed from a CoverageImage of the same level-0 values.
    void finishLevels();
    bool empty() const { return mLevels.empty(); }
    int levels() const { return static_cast<int>(mLevels.size()); }
    int width() const { return mLevels.empty() ? 0 : mLevels[0].width; }
    int height() const { return mLevels.empty() ? 0 : mLevels[0].height; }
    /// Trilinear sample at texel coordinates (x, y) of level 0 (wrapped), level of detail lod.
    float sample(double x, double y, double lod) const { return fetch(lookup(x, y, lod)); }

    /// Where sample(x, y, lod) reads and with which weights: it depends only on the pyramid's
    /// size, so it can be computed once and replayed on every frame's texels with fetch().
    struct Lookup {
        std::uint32_t x0[2];  ///< texel column and row of the lower corner, per level used
        std::uint32_t y0[2];
        float ux[2];          ///< bilinear weights
        float uy[2];
        float u;              ///< weight of the second level
        std::uint8_t level;   ///< first level
        std::uint8_t two;     ///< 1 when the second level (level + 1) is blended in
    };
    /// A pyramid of this size without texels, for lookup() only.
    static TextureMips layout(int width, int height);
    Lookup lookup(double x, double y, double lod) const;
    /// The sample a lookup describes (the same float as sample()).
    float fetch(const Lookup& at) const;

    /// The fast form of sample() used by UnderwaterView, whose per-pixel input is 12 bytes
    /// instead of a Lookup: (x, y) already reduced to one period, [0, width) × [0, height),
    /// and lod in [0, levels() - 1], all floats; the trilinear addressing is recomputed in
    /// float arithmetic, so it agrees with sample() to about 2e-4 texel (not to the bit).
    float sampleWrapped(float x, float y, float lod) const;

    /// What sampleWrapped() needs of a level, in floats, packed for the per-pixel loop
    /// (an implementation detail, public for the vector path in underwater.cpp).
    struct FastLevel {
        const float* data = nullptr;
        std::size_t stride = 1;
        float scale = 1.0f;
        int width = 0;
        int height = 0;
        float ratioX = 1.0f;  ///< width / level-0 width
        float ratioY = 1.0f;
        float offsetX = 0.5f;  ///< width - 0.5
        float offsetY = 0.5f;
        int shift = -1;  ///< log2(width) for a power-of-two width, else -1
    };

private:
    template <bool Dense>
    static float bilinearWrapped(const FastLevel& level, float x, float y);
    template <bool Dense>
    static float trilinearWrapped(const FastLevel* levels, int count, float x, float y,
                                  float lod);
    friend class UnderwaterView;
    struct Level {
        const float* data = nullptr;
        std::size_t stride = 1;
        float scale = 1.0f;
        int width = 0;
        int height = 0;
        bool pow2 = false;   ///< both sizes and level 0's are powers of two: exact fast path
        double ratioX = 1.0;  ///< width / level-0 width
        double ratioY = 1.0;
        double invWidth = 1.0;
        double invHeight = 1.0;
        float at(int x, int y) const {
            return data[(static_cast<std::size_t>(y) * static_cast<std::size_t>(width) +
                         static_cast<std::size_t>(x)) * stride] * scale;
        }
    };
    void build(const float* data, int width, int height, std::size_t stride, float scale);
    /// The levels' sizes and addressing for a level 0 at `data` (nullptr: no texels), with
    /// storage for levels 1.. (reused when its size is unchanged).
    void shape(const float* data, int width, int height, std::size_t stride, float scale);
    /// Levels 1.. as box averages of the level above.
    void downsample();
    void locate(int level, double x, double y, std::uint32_t& x0, std::uint32_t& y0, float& ux,
                float& uy) const;
    float bilinear(int level, std::uint32_t x0, std::uint32_t y0, float ux, float uy) const;
    CoverageImage mOwnBase;               ///< level 0 when copied
    std::vector<CoverageImage> mStorage;  ///< levels 1, 2, ...
    std::vector<Level> mLevels;
    std::vector<FastLevel> mFast;         ///< mLevels for sampleWrapped()
};

/// The time-independent part of the underwater frame for one camera, look, texture size and
/// background: per pixel the colour after the surface tint, the lines' fog factor and where
/// the texture is sampled. render() then only fetches texels and blends, with the same bytes as
/// renderUnderwater. Build it once and reuse it while matches() holds.
class UnderwaterView {
public:
    UnderwaterView(const Camera& camera, const UnderwaterLook& look, int textureWidth,
                   int textureHeight, std::shared_ptr<const Image> background);
    bool matches(const Camera& camera, int textureWidth, int textureHeight,
                 const Image& background) const;
    /// `texture` must have the size given at construction (else std::invalid_argument);
    /// `scatter` the background's size (or be empty).
    Image render(const TextureMips& texture, const Image& scatter) const;
    /// The same with ScatI drawn row by row as it is blended (no full-size ScatI image);
    /// `scatter` may be null (none) and is ignored unless it has the background's size.
    Image render(const TextureMips& texture, const ScatterPlan* scatter) const;
    /// render(texture, scatter) into `out`, for a frame loop that keeps its image: when `out`
    /// already is background-sized RGBA its storage is reused (no allocation, no clearing;
    /// every pixel is overwritten, A = 1), else it is resized. The same bytes as render().
    void renderInto(Image& out, const TextureMips& texture, const ScatterPlan* scatter) const;
    /// The same with `props` laid over the plane and its lines, under ScatI, and, given
    /// `aovs`, with every AOV channel of aovs->layout after R, G, B, A, from the same per-pixel
    /// values (aov.h's accumulation): the props' fragments from their pass (its A, Z, N, P,
    /// motion and Cryptomatte channels), the plane where the ray meets it, else the sky. The
    /// same R, G, B, A bytes with AOVs or without.
    void renderInto(Image& out, const TextureMips& texture, const ScatterPlan* scatter,
                    const UnderwaterProps* props, const UnderwaterAovs* aovs = nullptr) const;

private:
    /// Row y into `out`; ScatI's row (if any) is blended over pixels [scatterBegin,
    /// scatterEnd) only, being transparent elsewhere. The lines' opacity per pixel goes to
    /// `alphas` too (unless null).
    void compositeRow(const TextureMips& texture, int y, const float* scatterRow,
                      int scatterChannels, int scatterBegin, int scatterEnd, const float* propRow,
                      float* out, float* alphas = nullptr) const;
    template <bool Dense>
    void compositeRowT(const TextureMips& texture, int y, const float* scatterRow,
                       int scatterChannels, int scatterBegin, int scatterEnd,
                       const float* propRow, float* out, float* alphas) const;
    struct AovFrame;
    /// Row y's AOVs into `out` (the row of the frame, every channel), its R, G, B, A copied from
    /// `beauty` and the lines' opacity read from `lineAlphas` (compositeRow's): ScatI's row
    /// over [begin, end), the props' row of their window (null: none on this row).
    void aovRow(const AovFrame& frame, PixelAovs& acc, int y, const float* beauty,
                const float* lineAlphas, const float* scatterRow, int begin, int end,
                const float* propsRow, std::size_t propChannels, const ShotWindow& window,
                float* out) const;
    /// The props' fragments of a pixel of their pass (its values at q; one per Cryptomatte rank)
    /// into `acc`, cleared first; their coverage (0: none, `acc` untouched).
    float propFragments(const AovFrame& frame, const float* q, float beams, PixelAovs& acc) const;
    /// Row y's block of per-pixel values (see mPixels).
    const float* rowBlock(int y) const {
        return mPixels.data() + static_cast<std::size_t>(y) * kValues * mPitch;
    }
    /// Where value k (0 R, 1 G, 2 B, 3 f, 4 x, 5 y, 6 lod) of pixel x lies in its row's block:
    /// plane by plane, so that a pass that needs only some planes reads only those.
    std::size_t slot(int k, int x) const {
        return static_cast<std::size_t>(k) * mPitch + static_cast<std::size_t>(x);
    }
    static constexpr std::size_t kValues = 7;
    Camera mCamera;
    UnderwaterLook mLook;
    int mTextureWidth = 0;
    int mTextureHeight = 0;
    std::shared_ptr<const Image> mBackground;
    /// Per pixel, 28 bytes read once per frame (instead of a 60-byte Hit with its Lookup):
    /// the background tinted by the surface, f (0 where the ray misses the plane) and the
    /// texel position reduced to one period with its level of detail. Row by row, each row
    /// plane by plane (slot()).
    std::size_t mPitch = 0;  ///< pixels per plane row, rounded up to a multiple of 4
    std::vector<float> mPixels;
};

/// The final underwater frame, RGBA (A = 1), background.width × background.height; `scatter`
/// must have the same size (or be empty). An empty `texture` draws the plane without lines.
Image renderUnderwater(const Camera& camera, const UnderwaterLook& look,
                       const TextureMips& texture, const Image& background, const Image& scatter);

}  // namespace celwater

#endif  // CELWATER_CORE_CAUSTICS_UNDERWATER_H
