// celwater — the background sky and the underwater light scattering image ScatI (paper section
// 4.2, Fig. 5, animated as in 4.3).
//
// Images are w × h, row 0 at the top. Positions are fractions: x of the width from the left,
// heights `h1`, `h2` of the height from the BOTTOM (the paper's H1 < H2, so the H2 line lies
// between the sun and the H1 line), the sun's y of the height from the top.
// - Background: a vertical gradient from `top` to `bottom`, a glow of colour `glow` around the
//   sun fading as (1 - d / glowRadius)² , and the sun disc (anti-aliased) of colour `sun`.
// - Beams: m1 skeletal lines from the sun S downwards at angles θ_m from the vertical (positive
//   towards +x), evenly spread over [-spread, spread] with a random offset of up to ±0.3 of
//   their spacing. Beam m is bounded by θ_m ± Δ; below the line at height H1 it is a
//   quadrilateral, filled with `beam` at opacity `beamOpacity`, fading linearly by `beamFade`
//   towards the bottom of the image.
// - Near the sun: the `centralBeams` beams closest to the vertical give a triangle with apex S,
//   sides along their outermost boundaries and base at height H2. On each scan line the colour
//   is `bright` on the selected skeletal lines and `dark` on the triangle's sides and on the
//   midlines between neighbouring skeletal lines, linearly interpolated in between; the triangle
//   is drawn at opacity `nearOpacity` times the pulse.
// - Motion: θ_m(t) = θ_m + swayAmplitude · sin(2π t / swayPeriod + φ_m), φ_m random per beam;
//   the near-sun brightness is multiplied by 1 + pulseAmount · sin(2π t / pulsePeriod). With a
//   loop, both periods are quantised to divide it (loopPeriodOf in caustic_texture.h).
// ScatI is RGBA, premultiplied by its alpha, to be composited over the projected scene.
// Angles in degrees, times in seconds, colours scene-linear (working space).
// beams = 0 gives no beams and no near-sun triangle (a transparent ScatI).
#ifndef CELWATER_CORE_CAUSTICS_SCATTER_H
#define CELWATER_CORE_CAUSTICS_SCATTER_H

#include <celwater/image.h>

#include <glm/vec2.hpp>
#include <glm/vec3.hpp>

#include <cstdint>
#include <memory>
#include <vector>

namespace celwater {

struct SkyParams {
    glm::dvec2 sun{0.5, 0.25};   ///< sun centre: x from the left, y from the top, fractions
    double sunRadius = 0.035;   ///< fraction of the image height
    double glowRadius = 0.45;   ///< fraction of the image height
    glm::vec3 top{0.05f, 0.35f, 0.52f};
    glm::vec3 bottom{0.0f, 0.04f, 0.12f};
    glm::vec3 sunColor{1.0f, 0.98f, 0.85f};
    glm::vec3 glow{0.35f, 0.75f, 0.80f};
};

struct ScatterParams {
    int beams = 7;              ///< m1
    double spread = 50.0;       ///< degrees: skeletal lines within ±spread of the vertical
    double beamWidth = 2.2;     ///< Δ, degrees
    double h1 = 0.38;           ///< H1, fraction of the height from the bottom
    double h2 = 0.45;           ///< H2 > H1
    int centralBeams = 3;       ///< beams forming the near-sun triangle
    glm::vec3 beam{0.55f, 0.85f, 0.90f};
    double beamOpacity = 0.22;
    double beamFade = 0.8;      ///< 0 = flat, 1 = transparent at the bottom
    glm::vec3 bright{1.0f, 0.97f, 0.80f};
    glm::vec3 dark{0.35f, 0.75f, 0.80f};
    double nearOpacity = 0.55;
    double swayAmplitude = 3.0;  ///< degrees
    double swayPeriod = 5.0;     ///< seconds
    double pulsePeriod = 3.0;    ///< seconds
    double pulseAmount = 0.25;   ///< relative, [0, 1]
    double loopPeriod = 0.0;     ///< seconds, 0 = off
};

/// Skeletal line angles θ_m(t) in degrees, sorted increasing (a pure function of the seed).
std::vector<double> beamAngles(const ScatterParams& params, std::uint64_t seed, double time);
/// Indices (into beamAngles' order) of the central beams, sorted.
std::vector<int> centralBeamIndices(const std::vector<double>& angles, int count);
/// Near-sun brightness factor 1 + pulseAmount sin(2π t / pulsePeriod).
double pulseFactor(const ScatterParams& params, double time);

/// The background: sky gradient, glow and sun, RGBA (A = 1).
Image renderBackground(const SkyParams& sky, int width, int height);
/// One point of the background of a width × height view: `v` the gradient's fraction (0 at
/// the top row, 1 at the bottom row), (px, py) in pixels (centres at +½); what renderBackground
/// draws at pixel (x, y) with v = y / (height − 1), px = x + ½, py = y + ½.
glm::vec3 backgroundAt(const SkyParams& sky, float v, double px, double py, int width,
                       int height);
/// ScatI at time t.
Image renderScatter(const ScatterParams& params, const SkyParams& sky, std::uint64_t seed,
                    double time, int width, int height);
/// renderScatter into `out`, for a frame loop that keeps its image: when `out` already is a
/// width × height RGBA image its storage is reused (no allocation, no clearing; every pixel is
/// overwritten), else it is resized. The same bytes as renderScatter.
void renderScatterInto(Image& out, const ScatterParams& params, const SkyParams& sky,
                       std::uint64_t seed, double time, int width, int height);

/// ScatI at time t drawn band by band or row by row, for consumers that use it as they go (no
/// full-size image): the same bytes as renderScatter. Band b holds rows [b · bandHeight(),
/// min(height, (b + 1) · bandHeight())); renderBand and renderRowSpan are thread-safe.
/// The shapes are drawn span by span: per row the beams' and the triangle's extents are
/// computed from their edges (the coverage of the polygon rasteriser, 4 sub-scanlines with
/// exact horizontal overlap, to the bit), and only pixels inside them are shaded.
class ScatterPlan {
public:
    ScatterPlan(const ScatterParams& params, const SkyParams& sky, std::uint64_t seed,
                double time, int width, int height);
    ~ScatterPlan();
    ScatterPlan(const ScatterPlan&) = delete;
    ScatterPlan& operator=(const ScatterPlan&) = delete;
    int width() const;
    int height() const;
    int bandHeight() const;
    int bandCount() const;
    /// Writes the band's rows, RGBA interleaved, width() · 4 floats per row, into `rgba`.
    void renderBand(int band, float* rgba) const;
    /// Row y where it is not transparent: writes those pixels of `rgba` (the whole row,
    /// width() · 4 floats), all within [begin, end), and sets begin and end (equal when the
    /// row is fully transparent). Every pixel not written is transparent() and is left
    /// untouched in `rgba`: a row buffer kept transparent is the row once this returns.
    void renderRowSpan(int y, float* rgba, int& begin, int& end) const;
    /// A transparent ScatI pixel, RGBA (4 floats), as renderBand writes it.
    const float* transparent() const;

private:
    struct Impl;
    std::unique_ptr<Impl> mImpl;
};

}  // namespace celwater

#endif  // CELWATER_CORE_CAUSTICS_SCATTER_H
