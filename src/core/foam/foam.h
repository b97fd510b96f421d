// celwater — foam shapes and height profiles shared by the foamy wake (paper section 5) and the
// longshore currents (section 6). Pure functions of their arguments (no I/O, no state).
//
// - Holes (5.1, eq. 3, Fig. 7): inside a Voronoi cell VP(p_i) with corners V_k, the points
//       P_k = u V_k + (1 − u) p_i,   k = 1 … vn_i,
//   interpolated by a closed cardinal spline, outline a hole; foam is the cell minus its hole.
//   u in [0, 1] sets the hole size (u = 0: no hole, u = 1: the hole is the whole cell).
// - Clipping: a simple polygon clipped by a convex polygon (Sutherland–Hodgman with the convex
//   polygon as the clipper), e.g. the wake region WakeR clipped by a Voronoi cell: the result is
//   the part of the cell inside WakeR, for any simple WakeR.
// - Wake height map (5.2, eqs. 4–6): h(u, v) = w1(u) · w2(v) on the unit square.
// - Longshore peak height (6, eq. 7): H_m(u) = u / 0.7 (u <= 0.7), (1 − u) / 0.3 (u > 0.7).
// - Sinusoidal units (5.1 forms, 5.2 H_m(s)): a series of half-sine bumps along an arc length,
//   each with its own length (radian frequency) and amplitude, drawn from a seed.
// - Ridge height (5.2): ΔH = H_m(s_c) · cos(0.5 π |C(s_c) − p| / r) within r of a curve C,
//   s_c the arc length of the closest curve point; 0 beyond r.
// - Curve distance: closest point, arc length and signed distance of a point to a polyline
//   (a spline sampled by arc length), accelerated by a uniform grid of segments.
//
// Units are the caller's (meters in ship or shore space, or texture pixels). Orientation: y up,
// counter-clockwise polygons have positive area; "left" of a curve is the side its tangent
// turned by +90° points to (the inside of a counter-clockwise closed curve).
#ifndef CELWATER_CORE_FOAM_FOAM_H
#define CELWATER_CORE_FOAM_FOAM_H

#include "core/geometry/spline.h"

#include <glm/vec2.hpp>

#include <cstdint>
#include <vector>

namespace celwater {
namespace foam {

using Ring = std::vector<glm::dvec2>;

/// Eq. 3: P_k = u V_k + (1 − u) p for every corner V_k of a cell with site p. u is clamped to
/// [0, 1].
Ring holePoints(const Ring& corners, glm::dvec2 site, double u);

/// The hole outline: the closed cardinal spline (tension `tension`) through holePoints(),
/// sampled at most `spacing` apart (at least 4 points per corner). Fewer than 3 corners or
/// u <= 0 give an empty ring.
Ring holeOutline(const Ring& corners, glm::dvec2 site, double u, double tension, double spacing);

/// Signed area (shoelace), positive for counter-clockwise rings (y up).
double signedArea(const Ring& ring);

/// Even-odd point-in-polygon test.
bool contains(const Ring& ring, glm::dvec2 p);

/// `subject` (any simple polygon) clipped by the convex polygon `convex` (either orientation).
/// Empty when they do not overlap. Where the intersection has several parts, they come joined
/// by zero-area bridges along the clipper's sides (fill it with either fill rule).
Ring clipByConvex(const Ring& subject, const Ring& convex);

/// Eq. 5: w1(u) = sin(2.5 π u) for u <= 0.2, 1 for 0.2 < u < 0.8, cos(2.5 π (u − 0.8)) for
/// u >= 0.8. Outside [0, 1]: 0.
double w1(double u);
/// Eq. 6: w2(v) = 0.5 (1 + cos(2.5 π v)) for v <= 0.4, 0 above. Below 0: 0.
double w2(double v);
/// Eq. 4: h(u, v) = w1(u) · w2(v).
double wakeHeight(double u, double v);

/// Eq. 7: H_m(u) = u / 0.7 for u <= 0.7, (1 − u) / 0.3 for u > 0.7; 0 outside [0, 1].
double peakHeight(double u);

/// Ridge profile of 5.2: hm · cos(0.5 π d / r) for 0 <= d < r, else 0 (r <= 0: 0).
double ridgeHeight(double hm, double d, double r);

/// A series of half-sine units along arc length s in [0, length]: unit k covers
/// [s_k, s_k + l_k), value a_k · sin(π (s − s_k) / l_k), zero at every join. Unit lengths are
/// meanLength · (1 ± lengthJitter) (uniform), amplitudes in [minAmplitude, 1] (uniform), each a
/// pure function of (seed, k). Closed: the lengths are scaled so that the units tile the
/// length exactly and s wraps; open: s outside [0, length] gives 0.
class SinusoidalUnits {
public:
    SinusoidalUnits() = default;
    SinusoidalUnits(std::uint64_t seed, double length, double meanLength, double lengthJitter,
                    double minAmplitude, bool closed);
    double operator()(double s) const;
    double length() const { return mLength; }
    int unitCount() const { return static_cast<int>(mAmplitude.size()); }

private:
    std::vector<double> mStart;  ///< s_k, ascending; closed: mStart.back() + last length = mLength
    std::vector<double> mUnitLength;
    std::vector<double> mAmplitude;
    double mLength = 0.0;
    bool mClosed = false;
};

/// The closest point of a curve to a query point.
struct Nearest {
    double s = 0.0;         ///< arc length of the closest point
    double distance = 0.0;  ///< >= 0
    double signedDistance = 0.0;  ///< > 0 on the left of the curve (see the file comment)
    glm::dvec2 point{0.0};
    glm::dvec2 tangent{1.0, 0.0};  ///< unit tangent there
};

/// A curve as a polyline of arc-length samples (CardinalSpline::sampleBySpacing), with a
/// uniform grid over its segments for fast nearest-point queries. Immutable once built:
/// thread-safe to query.
class CurveDistance {
public:
    CurveDistance() = default;
    /// `closed`: the last sample joins the first (a closed spline's samples repeat the start).
    CurveDistance(std::vector<SplineSample> samples, bool closed);
    /// Samples the spline every `spacing` units.
    CurveDistance(const CardinalSpline& spline, double spacing);

    bool empty() const { return mSamples.size() < 2; }
    double length() const;
    /// The closest point of the curve. With maxDistance > 0, a point farther than that from
    /// every segment returns distance = +infinity (cheap rejection for ridge heights).
    Nearest nearest(glm::dvec2 p, double maxDistance = 0.0) const;
    /// Position and unit tangent at arc length s (clamped, or wrapped when closed).
    SplineSample at(double s) const;
    const std::vector<SplineSample>& samples() const { return mSamples; }

private:
    std::vector<SplineSample> mSamples;
    bool mClosed = false;
    glm::dvec2 mLo{0.0}, mHi{0.0};
    double mCell = 1.0;
    int mNx = 0, mNy = 0;
    std::vector<std::uint32_t> mCellStart;  ///< CSR offsets into mCellSegments
    std::vector<std::uint32_t> mCellSegments;
};

/// The outline of foam forms along a curve (5.1: "sinusoidal units attached to the mapped
/// ShipB"): the ring between the curve and its offset by width · units(s) towards `side`
/// (+1 left, −1 right), sampled every `spacing`. For a closed curve two rings (outer, inner) are
/// returned, to fill with the even-odd rule; for an open one a single ring. The units are read
/// at s + phase, so a growing phase makes the forms flow along the curve.
std::vector<Ring> formOutline(const CurveDistance& curve, const SinusoidalUnits& units,
                              double width, int side, double spacing, double phase = 0.0);

}  // namespace foam
}  // namespace celwater

#endif  // CELWATER_CORE_FOAM_FOAM_H
