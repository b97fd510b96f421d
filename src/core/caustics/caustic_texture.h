// celwater — the caustic texture of water seen from below (paper section 4.1, Fig. 4, and
// the vertex motion of section 4.3): a Voronoi diagram of uniformly distributed sites whose
// edges are drawn as curvy lines of sinusoidally varying width, with round corners inside every
// cell.
//
// - Curvy line of edge V1→V2 (eq. 2): P1 = V1 + u1 (V2 - V1) + Δ, P2 = V1 + u2 (V2 - V1) + Δ,
//   with Δ = L · perturbation · (a n + b d) fixed per edge (a in [-1, 1], b in [-0.3, 0.3] from
//   the seed; d the unit direction V1→V2, n its left normal, L the edge length), interpolated by a
//   cardinal spline of the given tension through V1, P1, P2, V2.
// - Width at arc length s (Fig. 4b): w(s) = width · (1 + amplitude · sin(2π f s / L + φ_e)),
//   f = widthFrequency in cycles per edge, φ_e a random phase per edge; clamped at 0.
// - Round corner (Fig. 4c): at every corner V of every cell, the two curvy lines leaving V into
//   that cell are followed for an arc length r = min(radius, 0.45 · shorter side); the points
//   reached are joined by a quadratic Bézier arc with V as control point, and the region bounded
//   by the arc and the two lines is filled (the `corner` mask).
// - Motion (4.3): vertex v moves on an ellipse around its initial position,
//   V(t) = V0 + R(α_v) (rx_v cos(ω_v t + φ_v), ry_v sin(ω_v t + φ_v)), ω_v = 2π / T_v, with
//   rx_v, ry_v the radii times a random factor in [0.7, 1.3], α_v, φ_v random and
//   T_v = period · (1 + periodJitter · (2u - 1)); with loopPeriod > 0, T_v is quantised to
//   loop / max(1, round(loop / T_v)) so the animation repeats after loopPeriod seconds. The
//   diagram is built once; only its vertices move, so the topology never pops. Speed is at most
//   2π · max(rx_v, ry_v) / T_v. In a bounded (non-tileable) texture, vertices on the box sides
//   slide along them and box corners stay.
//
// Units: texture pixels of a 1024-pixel texture for widths, radii and motion (they scale with the
// resolution, so a job looks the same at every resolution); time in seconds. Texture x runs right
// and y down (row 0 of the image first); the diagram lives in the unit square.
// Everything is a pure function of (params, seed, time, resolution). cells <= 0 gives blank
// masks and cell ids of -1.
#ifndef CELWATER_CORE_CAUSTICS_CAUSTIC_TEXTURE_H
#define CELWATER_CORE_CAUSTICS_CAUSTIC_TEXTURE_H

#include "core/raster/raster.h"
#include "core/voronoi/voronoi.h"

#include <cstdint>
#include <functional>
#include <vector>

namespace celwater {

struct CausticLineStyle {
    double width = 5.0;            ///< mean full width, pixels at 1024
    double widthAmplitude = 0.45;  ///< relative amplitude of the sinusoid, [0, 1]
    double widthFrequency = 1.0;   ///< cycles along one edge
    double u1 = 0.33;              ///< eq. (2), 0 < u1 < u2 < 1
    double u2 = 0.67;
    double perturbation = 0.12;    ///< |Δ| as a fraction of the edge length
    double tension = 0.0;          ///< cardinal spline tension (0 = Catmull-Rom)
};

struct CausticCornerStyle {
    bool enabled = true;
    double radius = 24.0;  ///< arc length along each line from the corner, pixels at 1024
};

struct CausticMotion {
    double radiusX = 5.0;       ///< ellipse semi-axes, pixels at 1024
    double radiusY = 3.0;
    double period = 4.0;        ///< seconds per turn
    double periodJitter = 0.3;  ///< relative random spread of the period per vertex, [0, 0.9]
};

struct CausticTextureParams {
    int cells = 100;        ///< number of Voronoi sites
    bool tileable = true;   ///< periodic diagram and wrap-around drawing
    CausticLineStyle line;
    CausticCornerStyle corner;
    CausticMotion motion;
    double loopPeriod = 0.0;  ///< seconds; 0 = no loop
};

/// One frame of the texture, resolution × resolution.
struct CausticTexture {
    CoverageImage line;    ///< line coverage, 0..1
    CoverageImage corner;  ///< round-corner fill coverage, 0..1
    CoverageImage cellId;  ///< site index of the cell under each pixel centre (-1: none)
};

/// Quantises a period to divide the loop: loop / max(1, round(loop / period)); unchanged when
/// loop <= 0 or period <= 0.
double loopPeriodOf(double period, double loop);
/// Time reduced into [0, loop) (exactly, with fmod), unchanged when loop <= 0: frames t and
/// t + loop then give the same bytes whenever t + loop is exact in floating point.
double loopTime(double time, double loop);

class CausticNetwork {
public:
    /// Builds the diagram (once) and every per-edge and per-vertex random value.
    /// Throws std::invalid_argument for u1, u2 outside 0 < u1 < u2 < 1.
    CausticNetwork(const CausticTextureParams& params, std::uint64_t seed);

    const CausticTextureParams& params() const { return mParams; }
    /// The diagram in the unit square (periodic when tileable).
    const VoronoiDiagram& diagram() const { return mDiagram; }
    /// Vertex positions at time t (seconds), unit square coordinates.
    std::vector<glm::dvec2> vertexPositions(double time) const;
    /// Period of vertex v's ellipse (after loop quantisation), seconds.
    double vertexPeriod(int v) const { return mVertexMotion[static_cast<std::size_t>(v)].period; }
    /// Largest speed of any vertex, texture pixels at 1024 per second.
    double maxSpeed() const;

    /// Centre lines of every drawn edge at time t, in pixels of a `resolution` texture, with the
    /// full width at every sample. Border edges of a bounded texture are not drawn.
    struct Stroke {
        std::vector<glm::dvec2> points;
        std::vector<double> widths;
        int edge = -1;
    };
    std::vector<Stroke> strokes(double time, int resolution) const;
    /// Draws the texture at time t.
    CausticTexture render(double time, int resolution) const;
    /// The same texture band by band, without full-size masks: `emit(row0, row1, line, corner,
    /// cellId)` gets rows [row0, row1) of the three masks (row-major, resolution wide, valid
    /// during the call). Called once per band, bands in parallel (disjoint rows), so a sink
    /// that writes only those rows of its output is deterministic.
    using BandSink = std::function<void(int row0, int row1, const float* line,
                                        const float* corner, const float* cellId)>;
    void renderBands(double time, int resolution, const BandSink& emit) const;

private:
    struct EdgeRandom {
        double a;      ///< Δ along the normal, [-1, 1]
        double b;      ///< Δ along the edge, [-0.3, 0.3]
        double phase;  ///< width sinusoid phase
    };
    struct VertexMotion {
        glm::dvec2 axisX;  ///< R(α) (rx, 0), unit-square units
        glm::dvec2 axisY;  ///< R(α) (0, ry)
        double period;
        double phase;
        glm::dvec2 slide;  ///< bounded texture: 1 = free, 0 = locked, per axis
    };

    CausticTextureParams mParams;
    VoronoiDiagram mDiagram;
    std::vector<EdgeRandom> mEdgeRandom;
    std::vector<VertexMotion> mVertexMotion;
};

}  // namespace celwater

#endif  // CELWATER_CORE_CAUSTICS_CAUSTIC_TEXTURE_H
