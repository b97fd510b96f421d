// celwater — cardinal splines in the plane: the curvy lines of the caustic network (paper 4.1,
// Fig. 4a: V1, P1, P2, V2 "interpolated with the cardinal spline"), the holes of wake and
// longshore foam (paper 5.1, Fig. 7) and the ship boundary ShipB.
//
// A cardinal spline is the C1 piecewise cubic Hermite curve through the points p_i with tangents
//     m_i = (1 - c) (p_{i+1} - p_{i-1}) / 2,
// c the tension: c = 0 is the Catmull-Rom spline, c = 1 gives zero tangents (the curve follows
// the polygon, easing in and out of each point); c < 0 overshoots. An open spline reflects the end
// points (p_{-1} = 2 p_0 - p_1), so its end tangents are (1 - c)(p_1 - p_0); a closed one wraps.
//
// Parameter t runs over [0, segmentCount()]: segment i is t in [i, i+1], from p_i to p_{i+1}.
// Arc lengths are integrated with 3-point Gauss-Legendre on 8 sub-intervals per segment
// (relative error < 1e-6 on typical curves) and inverted with Newton steps.
// Empty input: an empty spline (point() is (0,0), length 0, no samples); one point: a constant.
#ifndef CELWATER_CORE_GEOMETRY_SPLINE_H
#define CELWATER_CORE_GEOMETRY_SPLINE_H

#include <glm/vec2.hpp>

#include <cstddef>
#include <vector>

namespace celwater {

/// A point of a spline sampled by arc length.
struct SplineSample {
    glm::dvec2 point{0.0};
    glm::dvec2 tangent{1.0, 0.0};  ///< unit tangent (direction of increasing t)
    double s = 0.0;                ///< arc length from the start
    double t = 0.0;                ///< spline parameter
};

class CardinalSpline {
public:
    CardinalSpline() = default;
    /// `tension` c as above; `closed` joins the last point back to the first.
    CardinalSpline(std::vector<glm::dvec2> points, double tension = 0.0, bool closed = false);

    bool empty() const { return mPoints.empty(); }
    bool closed() const { return mClosed; }
    double tension() const { return mTension; }
    const std::vector<glm::dvec2>& points() const { return mPoints; }
    /// Open: n - 1 segments; closed: n (n >= 2); 0 for fewer than two points.
    int segmentCount() const;

    /// Position at parameter t (clamped to [0, segmentCount()] when open, wrapped when closed).
    glm::dvec2 point(double t) const;
    /// Derivative dP/dt at t (not normalised; may vanish at a point when c = 1).
    glm::dvec2 tangent(double t) const;

    /// Total arc length.
    double length() const;
    /// Arc length from t = 0 to t.
    double arcLength(double t) const;
    /// The parameter t at arc length s from the start (s clamped to [0, length()]).
    double parameterAt(double s) const;
    /// `count` >= 2 samples equally spaced in arc length, first and last at the ends (a closed
    /// spline repeats its start at the end). count < 2 or an empty spline gives none.
    std::vector<SplineSample> sampleByArcLength(int count) const;
    /// Samples at most `spacing` apart (at least `minCount`, at least 2).
    std::vector<SplineSample> sampleBySpacing(double spacing, int minCount = 2) const;

private:
    /// The segment holding t: its end points' indices a, b and u in [0, 1] within it.
    void segment(double t, std::size_t& a, std::size_t& b, double& u) const;
    glm::dvec2 tangentAt(int i) const;
    double integrate(int seg, double u0, double u1) const;
    void buildTable();

    std::vector<glm::dvec2> mPoints;
    std::vector<glm::dvec2> mTangents;  ///< m_i per point
    std::vector<double> mTable;         ///< cumulative arc length at every sub-interval end
    double mTension = 0.0;
    bool mClosed = false;
};

}  // namespace celwater

#endif  // CELWATER_CORE_GEOMETRY_SPLINE_H
