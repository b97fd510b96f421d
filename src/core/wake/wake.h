// celwater — the foamy wake of a ship (paper section 5, Figs. 6–8, 11): the wake region WakeR
// behind the stern filled with Voronoi cells whose holes grow from the top of the region to its
// base (5.1, eq. 3), foam forms along the ship boundary ShipB with ripple lines beside them
// (5.1), and the water raised in the wake near the stern (eqs. 4–6) and around the hull
// (5.2, ΔH), all moving with the ship along its path (5.3). Pure computation; the effect
// (plugins/wake) reads the parameters and assembles the FrameData.
//
// Ship space: x forward (the bow at +length/2, the stern at −length/2), z to the side
// (PathPose::side), meters, 2-D vectors (x, z). The ship's origin travels the path.
//
// Dynamics in closed form (5.3). Sites are born at the top of WakeR one after another, site k
// at t_k = (k + j_k) Δt (j_k a seeded jitter in [0, 1)), at a seeded lateral fraction a_k of the
// region's width. At time t it is d_k = wake.speed · (t − t_k) behind the top, measured along
// the ship's path (arc length s_top(t) − d_k), and a_k across the region's width there: the
// width grows with d (top → base and on along the trail), so sites spread as they move. With
// wake.speed equal to the ship's speed a site stays where it was born on the water. Δt makes
// `cells` sites live in WakeR at once. A site's cell is its Voronoi cell among all living
// sites, clipped to the region around it (a convex quad of the region's sides there), so cells
// never overlap and the trail follows a turning path without folding. The hole of a cell is
// eq. 3 with u = A · d / H inside WakeR (A = hole_amplitude, H the region's height); beyond the
// base, in the trail, u grows on to 1 and the foam fades out over `trail` seconds of age.
// Nothing depends on an earlier frame.
//
// Maps: a square of side map_size in ship space, its top edge at the bow plus a margin,
// covering [front − map_size, front] in x and ±map_size/2 in z. Image row 0 is the front; the
// image's +x is the ship's +z side, its starboard (x forward, y up: +z is on the right), so
// the map looks like the ship seen from above, bow up.
#ifndef CELWATER_CORE_WAKE_WAKE_H
#define CELWATER_CORE_WAKE_WAKE_H

#include "core/foam/foam.h"
#include "core/scene/path_motion.h"

#include <celwater/framedata.h>

#include <glm/vec2.hpp>

#include <cstdint>
#include <functional>
#include <vector>

namespace celwater {
namespace wake {

struct WakeSettings {
    double shipLength = 30.0;  ///< m
    double sternWidth = 8.0;   ///< m
    /// WakeR in ship space (any simple polygon); its top is its largest x, its height H its
    /// extent in x. The default is the paper's isosceles trapezoid.
    foam::Ring region;
    double raise = 0.0;           ///< wake.height: peak of h, m
    double driftSpeed = 6.0;      ///< wake.speed, m/s
    int cells = 240;              ///< sites inside WakeR at any time
    double holeAmplitude = 0.8;   ///< A of u = A d / H
    double holeTension = 0.0;     ///< cardinal tension of the hole splines
    double trail = 8.0;           ///< s of foam behind the base
    std::vector<glm::dvec2> shipb;  ///< ShipB control points, ship space
    double shipbHeight = 0.0;     ///< peak of ΔH, m
    double shipbRadius = 3.0;     ///< r, m
    double shipbUnit = 3.0;       ///< mean length of a sinusoidal unit of H_m(s), m
    double formWidth = 1.2;       ///< foam forms reach this far out from ShipB, m
    double formUnit = 2.0;        ///< mean length of a form unit along ShipB, m
    double formFlow = 1.5;        ///< forms flow aft along ShipB, m/s
    int ripples = 3;              ///< ripple lines alive at once on each side
    double rippleWidth = 0.15;    ///< m
    double rippleSpeed = 1.0;     ///< ripples move outwards, m/s
    double rippleLife = 3.0;      ///< s from birth at the forms to gone
    double kelvinAmplitude = 0.0; ///< m (0 = off)
    double kelvinWidth = 2.0;     ///< m, half width of each arm's ridge
    double kelvinLength = 60.0;   ///< m, e-folding length of the arms behind the bow
    double mapSize = 120.0;       ///< m
    double mapMargin = 4.0;       ///< m of water ahead of the bow in the map
    std::uint64_t seed = 0;
};

/// The 2-D extent of WakeR across the ship at depth d behind its top, continued past its base
/// with the same spread (the trail).
struct Extent {
    double lo = 0.0;  ///< smallest z
    double hi = 0.0;  ///< largest z
};

/// One living foam site.
struct WakeSite {
    glm::dvec2 world{0.0};  ///< (x, z)
    double depth = 0.0;     ///< d behind the top of WakeR along the path, m
    double u = 0.0;         ///< hole size parameter (eq. 3)
    double opacity = 1.0;   ///< fades in the trail
    std::int64_t index = 0; ///< k
};

/// Channels of the wake map, in this order.
const std::vector<std::string>& mapChannels();

class WakeModel {
public:
    /// Throws std::invalid_argument for a region without area or fewer than 3 ShipB points.
    WakeModel(WakeSettings settings, PathMotion ship);

    const WakeSettings& settings() const { return mSettings; }
    const PathMotion& ship() const { return mShip; }
    double top() const { return mTop; }       ///< x of WakeR's top, ship space
    double height() const { return mHeight; } ///< H

    /// WakeR's width at depth d behind its top (d beyond H continues the spread).
    Extent extentAt(double d) const;
    /// The sites alive at time t (inside WakeR or the trail).
    std::vector<WakeSite> sites(double t) const;

    /// Height added to the water at world point `world` when the ship is at `pose` (time t):
    /// wake.height · h(u, v) in WakeR + shipb.height · ΔH near ShipB + the Kelvin arms.
    double raise(const PathPose& pose, glm::dvec2 world, double t) const;
    /// The ship-space rectangle outside which raise() is 0: lo, hi.
    void raiseBounds(glm::dvec2& lo, glm::dvec2& hi) const;

    /// Ship space of a map pixel centre and back (pixels of a resolution² map).
    glm::dvec2 mapToShip(double px, double py, int resolution) const;
    glm::dvec2 shipToMap(glm::dvec2 ship, int resolution) const;
    /// The UsdTransform2d that takes a mesh's st (= rest / patch + ½) to this map's uv at `pose`.
    Transform2d placement(const PathPose& pose, double patchSize) const;

    /// The ocean's foam along a row of world points world0 + k · step, k < count, into out[k]
    /// (a row at a time: 4 M calls of a per-point function cost more than the whole map).
    using RowSampler =
        std::function<void(glm::dvec2 world0, glm::dvec2 step, int count, float* out)>;

    /// The wake map at time t into `image` (resolution², channels mapChannels(); reused when its
    /// size fits). `whitecaps` gives the ocean's foam under the map (none when empty).
    /// Colours: foam colour × coverage, premultiplied, in R, G, B; A = the union foam mask.
    void renderMap(double t, int resolution, const glm::vec3& foamColor,
                   const RowSampler& whitecaps, Image& image) const;

private:
    struct Shapes;
    void addHoles(double t, const PathPose& pose, int resolution, Shapes& shapes) const;
    void addForms(double t, int resolution, Shapes& shapes) const;
    void addRipples(double t, int resolution, Shapes& shapes) const;
    double shipbRaise(glm::dvec2 local, double t) const;
    double kelvinRaise(glm::dvec2 local) const;

    WakeSettings mSettings;
    PathMotion mShip;
    double mTop = 0.0, mHeight = 1.0;
    double mBirthInterval = 0.1;  ///< Δt, s
    foam::CurveDistance mShipB;   ///< closed, counter-clockwise
    foam::SinusoidalUnits mPeak;  ///< H_m(s) along ShipB
    foam::SinusoidalUnits mForms; ///< form widths along ShipB
};

}  // namespace wake
}  // namespace celwater

#endif  // CELWATER_CORE_WAKE_WAKE_H
