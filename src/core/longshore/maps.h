// celwater — the longshore texture maps: the foam on the water (a world rectangle over the swash
// zone) and the beach (its own shore-space rectangle), drawn from a Swash at one instant.
//
// Water foam (Fig. 9): for every wave in flight, the band between C_f and C_b is one polygon and
// the eq. 3 holes of its Voronoi cells are others, all mapped from shore space to the world and
// then to pixels; foam = band · (1 − holes). Incoming and backwash waves go to separate masks
// (their bands may overlap as the backwash meets the next wave). Rows are drawn band by band in
// parallel, each pixel by one task: same bytes for any thread count.
// Beach: sand colour (a procedural grain) darkened by the wetness, with the backwash foam left
// on the sand blended over it. Pixel (x, y) of the beach map is shore-space
// s = (x + ½) L / R, w = w1 − (y + ½)(w1 − w0) / R (row 0 the landward edge, st.y = 0 seaward).
#ifndef CELWATER_CORE_LONGSHORE_MAPS_H
#define CELWATER_CORE_LONGSHORE_MAPS_H

#include "core/longshore/swash.h"

#include <celwater/image.h>

#include <glm/vec2.hpp>
#include <glm/vec3.hpp>

#include <cmath>
#include <cstddef>
#include <vector>

namespace celwater {
namespace longshore {

/// An axis-aligned world rectangle of the water plane: lo = (x, z) minimum, hi maximum.
struct WorldRect {
    glm::dvec2 lo{0.0};
    glm::dvec2 hi{1.0};
    /// Pixel coordinates of a world point on a size² map (row 0 at z = hi).
    glm::dvec2 toPixel(glm::dvec2 p, int size) const {
        return {(p.x - lo.x) / (hi.x - lo.x) * size, (hi.y - p.y) / (hi.y - lo.y) * size};
    }
    bool contains(glm::dvec2 p) const { return p.x >= lo.x && p.x <= hi.x && p.y >= lo.y && p.y <= hi.y; }
};

/// The world rectangle around shore-space [0, L] × [w0, w1] (every sample of the band's
/// outline, with `margin` around).
WorldRect shoreBounds(const Shore& shore, double w0, double w1, double margin);

/// Channels of the water foam layer.
inline std::vector<std::string> waterFoamChannels() {
    return {"R", "G", "B", "A", "incoming", "backwash", "foam"};
}

/// Draws the foam of `waves` on the size² map over `rect` into `out` (resized to
/// waterFoamChannels(), every pixel written): R, G, B = colour × foam (premultiplied), A = foam,
/// incoming / backwash = the foam of the waves in each phase, foam = their maximum.
void renderWaterFoam(const Swash& swash, const std::vector<WaveState>& waves,
                     const WorldRect& rect, int size, glm::vec3 color, Image& out);

/// How much of the sand shows through the thin swash sheet on the beach (half and half): the
/// shot's composite and the stage's see-through layer, one number.
constexpr float kSheetSeeThrough = 0.5f;

/// Channel of the water's sheet layer.
inline std::vector<std::string> sheetChannels() { return {"sheet"}; }

/// The swash sheet's see-through on the map of renderWaterFoam (same `rect`, `waterFoam` its
/// output, out resized to its size and sheetChannels(), every pixel written): where water of
/// `waves` covers the beach (0 < w ≤ C_f of a wave not gone, as Swash::covered; anti-aliased),
/// sheet = kSheetSeeThrough · (1 − A), the foam hiding the sand; 0 elsewhere.
void renderSheet(const Swash& swash, const std::vector<WaveState>& waves, const WorldRect& rect,
                 const Image& waterFoam, Image& out);

/// The shore-space grid of the beach map, made once per job.
class BeachGrid {
public:
    BeachGrid() = default;
    BeachGrid(const Shore& shore, double w0, double w1, int size, std::uint64_t seed);
    int size() const { return mSize; }
    double w0() const { return mW0; }
    double w1() const { return mW1; }
    double s(int x) const { return mS[static_cast<std::size_t>(x)]; }
    double w(int y) const { return mW1 - (y + 0.5) * (mW1 - mW0) / mSize; }
    glm::dvec2 world(int x, double w) const {
        return mPoint[static_cast<std::size_t>(x)] + w * mNormal[static_cast<std::size_t>(x)];
    }
    /// Sand grain: a brightness factor around 1 per pixel.
    float grain(int x, int y) const {
        return mGrain[static_cast<std::size_t>(y) * mSize + x];
    }
    /// Dry sand from an image instead of the procedural colour and grain: `texture` (R, G, B,
    /// working space) tiled over shore space, one tile every `tileSize` metres along the shore
    /// (image +x) and up the beach (image up), bilinear with wrap-around; made once per job.
    void setTexture(const Image& texture, double tileSize);
    bool textured() const { return !mTexture.empty(); }
    /// The dry sand's mean over the grid: the texture's, or `sand` times the grain's mean.
    glm::vec3 meanDry(const glm::vec3& sand) const;
    glm::vec3 texture(int x, int y) const {
        return mTexture[static_cast<std::size_t>(y) * mSize + x];
    }

private:
    int mSize = 0;
    double mW0 = 0.0, mW1 = 1.0;
    std::vector<double> mS;
    std::vector<glm::dvec2> mPoint, mNormal;
    std::vector<float> mGrain;
    std::vector<glm::vec3> mTexture;  ///< empty: procedural sand
};

struct BeachLook {
    glm::vec3 sand{0.8f, 0.7f, 0.5f};  ///< dry sand, working space (unless the grid is textured)
    float wetDarkening = 0.45f;        ///< wet sand = sand · (1 − wetDarkening)
    glm::vec3 foam{1.0f};              ///< foam colour
    float residue = 0.85f;             ///< opacity of the backwash foam on the sand
};

inline std::vector<std::string> beachChannels() { return {"R", "G", "B", "A", "wet"}; }

/// The beach map at t: R, G, B (A = 1) = sand with wetness and the backwash foam (sampled from
/// `waterFoam` over `waterRect`) blended in; wet = wetness. `recent` from
/// swash.wavesSince(t, swash.dryHorizon()).
void renderBeach(const Swash& swash, const std::vector<WaveState>& recent, double t,
                 const BeachGrid& grid, const BeachLook& look, const Image& waterFoam,
                 const WorldRect& waterRect, Image& out);

/// Bilinear sample of channel c of `image` at pixel coordinates (x, y) (centres at +½),
/// 0 outside. Inline: the maps sample millions of texels per frame.
inline float sampleClamped(const Image& image, int c, double x, double y) {
    const double fx = x - 0.5, fy = y - 0.5;
    const int x0 = static_cast<int>(std::floor(fx)), y0 = static_cast<int>(std::floor(fy));
    const float tx = static_cast<float>(fx - x0), ty = static_cast<float>(fy - y0);
    float v00, v10, v01, v11;
    if (x0 >= 0 && y0 >= 0 && x0 + 1 < image.width && y0 + 1 < image.height) {
        const std::size_t stride = image.channels.size();
        const float* p = image.pixels.data() +
                         (static_cast<std::size_t>(y0) * image.width + x0) * stride + c;
        const float* q = p + static_cast<std::size_t>(image.width) * stride;
        v00 = p[0];
        v10 = p[stride];
        v01 = q[0];
        v11 = q[stride];
    } else {
        auto at = [&](int px, int py) {
            if (px < 0 || py < 0 || px >= image.width || py >= image.height) return 0.0f;
            return image.at(px, py, c);
        };
        v00 = at(x0, y0);
        v10 = at(x0 + 1, y0);
        v01 = at(x0, y0 + 1);
        v11 = at(x0 + 1, y0 + 1);
    }
    const float a = v00 + (v10 - v00) * tx;
    const float b = v01 + (v11 - v01) * tx;
    return a + (b - a) * ty;
}

}  // namespace longshore
}  // namespace celwater

#endif  // CELWATER_CORE_LONGSHORE_MAPS_H
