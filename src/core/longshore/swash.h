// celwater — longshore currents (paper section 6, Figs. 9 and 12): waves that run up a beach as
// foamy bands and wash back, in closed form of time.
//
// Shore space. The shore line is an open cardinal spline in the water plane (x, z); a point is
// (s, w): s the arc length of its closest shore point, w its signed distance along the shore's
// normal, w > 0 on the left of the shore's direction (the beach), w < 0 out at sea. A shore-space
// point maps back to the world as P(s) + w N(s), N the left normal, so every distance of the
// model (limit, trigger, widths) is measured along the normal field and the bands keep their
// width on a curved shore (while |w| stays below the radius of curvature).
//
// One wave (Fig. 9). Wave k is triggered at t_k. Its front C_f and the back C_b of the foamy
// water behind it are two parallel sinusoidal-like curves in shore space:
//     C_f(s) = crest − A(t) · (1 − lobes_k(s − drift τ)),   C_b(s) = C_f(s) − W,
// lobes_k a series of half-sine units (foam::SinusoidalUnits, seeded by k) with values in
// [0, 1], A(t) = A0 (1 + j n_k(t)) the stochastic amplitude (n_k a seeded sum of three
// sinusoids, |n_k| <= 1), drift the longshore drift of the lobes. Every point of C_f lies at
// or behind `crest`.
// - Incoming, τ = t − t_k in [0, T_in), T_in = (trigger + limit) / speed: u = τ / T_in (eq. 7's
//   u: 0 where the wave is triggered, 1 at the limit), crest = −trigger + u (trigger + limit),
//   so the crests reach the limit line exactly at u = 1 and never pass it. The width grows
//   W = W0 + (W1 − W0) u, the holes grow (growth factor g0 + (1 − g0) u), the peak height on
//   C_f is height · H_m(u) (eq. 7).
// - Backwash, β = (τ − T_in) / T_back in [0, 1), T_back = (limit + W1) / speed: the wave has
//   stopped; A and the drift are frozen at their values at the stop and both curves move back
//   out to sea by (limit + W1) β; the holes grow further towards u = 1 and the foam fades.
// Waves come in sets of `waves` waves, spacing / speed apart (so their fronts keep `spacing`
// between them); a set starts when the last wave of the previous one has washed back:
//     t_k = m T_set + i spacing / speed,  k = m waves + i,  T_set = (waves − 1) spacing/speed + T_life.
// Every quantity is a pure function of (settings, seed, t).
//
// Foam (eq. 3): each wave has a Voronoi diagram of uniform sites in its band space
// (s, q) ∈ [0, L] × [0, W1], mapped onto the band as w = C_f(s) − q W / W1; cell i gets the hole
// of eq. 3 with u_i = growth · (hole_min + (hole_max − hole_min) q_i / W1): small at C_f, large
// at C_b. Wet sand: a beach point is wet while water covers it and dries as
// exp(−(t − t_leave) / dry_time) after the backwash has left it.
#ifndef CELWATER_CORE_LONGSHORE_SWASH_H
#define CELWATER_CORE_LONGSHORE_SWASH_H

#include "core/foam/foam.h"
#include "core/geometry/spline.h"
#include "core/voronoi/voronoi.h"

#include <glm/vec2.hpp>

#include <array>
#include <cstdint>
#include <limits>
#include <memory>
#include <vector>

namespace celwater {
namespace longshore {

/// Everything that defines the swash. Meters, seconds.
struct SwashSettings {
    std::vector<glm::dvec2> shore;  ///< shore line points (x, z), beach on the left
    double shoreTension = 0.0;      ///< cardinal spline tension of the shore line
    double limit = 6.0;             ///< how far up the beach C_f reaches, from the shore line
    double trigger = 14.0;          ///< how far out to sea waves are triggered
    double speed = 2.5;             ///< speed of the curves (incoming and backwash), m/s
    double spacing = 12.0;          ///< distance between succeeding incoming waves
    int waves = 2;                  ///< waves per set (in flight at once)
    double widthStart = 1.2;        ///< W0: C_f to C_b when triggered
    double widthEnd = 3.5;          ///< W1: at the limit
    double amplitude = 1.2;         ///< A0 of the lobes of C_f
    double amplitudeJitter = 0.35;  ///< j: relative stochastic variation of A in time
    double lobeLength = 7.0;        ///< mean length of a lobe (sinusoidal unit) along the shore
    double drift = 0.3;             ///< longshore drift of the lobes along +s, m/s
    double height = 0.6;            ///< peak wave height on C_f at H_m = 1
    double ridgeRadius = 3.0;       ///< radius of influence of the height around C_f (seaward)
    double ridgeFront = 0.6;        ///< the same on the beach side of C_f
    double sheet = 0.04;            ///< depth of the swash water sheet on the beach
    double slope = 0.08;            ///< beach rise per meter
    double cellSize = 0.45;         ///< mean Voronoi cell size of the foam
    double holeMin = 0.15;          ///< eq. 3 u at C_f (before growth)
    double holeMax = 0.8;           ///< eq. 3 u at C_b
    double holeGrowth = 0.55;       ///< g0: hole growth factor when triggered (1 at the limit)
    double holeTension = 0.0;       ///< spline tension of the hole outlines
    double dryTime = 3.0;           ///< wet sand dries as exp(−Δt / dryTime)
};

/// The shore line and its normal field.
class Shore {
public:
    Shore() = default;
    Shore(const std::vector<glm::dvec2>& points, double tension);
    double length() const { return mLength; }
    /// World (x, z) of shore-space (s, w).
    glm::dvec2 world(double s, double w) const;
    /// Unit left normal at s.
    glm::dvec2 normal(double s) const;
    /// Shore-space (s, w) of a world point (x, z).
    glm::dvec2 shoreSpace(glm::dvec2 p) const;
    /// The same by Newton steps s ← s + (p − P(s))·T(s) from a nearby point's s (exact on a
    /// straight shore, converging while |w| stays below the radius of curvature): for grids of
    /// points, each warm-started from its neighbour, far cheaper than a nearest-point search.
    glm::dvec2 shoreSpaceFrom(glm::dvec2 p, double sGuess) const;
    /// shoreSpace of the points `first + i · step`, i < count (one search, then warm starts).
    void shoreSpaceRow(glm::dvec2 first, glm::dvec2 step, int count, glm::dvec2* out) const;
    /// A tightest bend: the smallest radius of curvature on one side, and where (world x, z).
    struct Bend {
        double radius = std::numeric_limits<double>::infinity();
        glm::dvec2 at{0.0};
    };
    /// [0]: where the shore bends towards the beach (its left; the normals meet `radius` up the
    /// beach), [1]: towards the sea. Shore space is one-to-one only within these distances.
    std::array<Bend, 2> tightestBends() const;

private:
    foam::CurveDistance mCurve;
    double mLength = 0.0;
};

/// The foam cells of one wave in its band space: the Voronoi diagram and, per cell, the eq. 3
/// hole outline at u = 1 (the closed spline through the corners). Eq. 3 scales the corners
/// about the site by u and a cardinal spline commutes with that scaling, so the hole at any u
/// is site + u (outline − site): the splines are made once per wave, not once per frame.
struct WaveCells {
    VoronoiDiagram diagram;
    std::vector<std::vector<glm::dvec2>> unitHoles;
};

/// One wave at one instant.
struct WaveState {
    std::int64_t k = 0;
    double t0 = 0.0;         ///< trigger time t_k
    bool incoming = true;
    double u = 0.0;          ///< eq. 7 parameter (1 in the backwash)
    double beta = 0.0;       ///< backwash progress (0 while incoming)
    double crest = 0.0;      ///< w of the crests of C_f
    double amplitude = 0.0;  ///< A of the lobes
    double shift = 0.0;      ///< drift τ of the lobes
    double width = 0.0;      ///< W
    double growth = 0.0;     ///< hole growth factor g
    double fade = 1.0;       ///< opacity of the foam band
    double peak = 0.0;       ///< height · H_m(u)
    std::shared_ptr<const foam::SinusoidalUnits> lobes;  ///< lobes_k
};

/// The closed-form model of the waves, shared by every frame (immutable, thread-safe).
class Swash {
public:
    Swash(const SwashSettings& settings, std::uint64_t seed);

    const SwashSettings& settings() const { return mS; }
    const Shore& shore() const { return mShore; }
    double incomingTime() const { return mTin; }   ///< T_in
    double backwashTime() const { return mTback; }  ///< T_back
    double lifeTime() const { return mTin + mTback; }
    double setPeriod() const { return mTset; }
    /// t_k.
    double triggerTime(std::int64_t k) const;

    /// Wave k at time t (any t: before t_k it is incoming with u < 0, after its life β > 1).
    WaveState wave(std::int64_t k, double t) const;
    /// The waves alive at t (t_k <= t < t_k + T_life), by k.
    std::vector<WaveState> wavesInFlight(double t) const;
    /// Waves triggered before t whose trace may still matter: alive, or washed back less than
    /// `horizon` seconds ago.
    std::vector<WaveState> wavesSince(double t, double horizon) const;

    /// C_f of a wave at arc length s (shore w).
    double front(const WaveState& wave, double s) const;
    /// C_f at the moment the wave stopped (its highest reach; its crest is the limit).
    double stopFront(const WaveState& wave, double s) const;
    /// The time the backwash of `wave` leaves point (s, w): +inf if its water never reached
    /// it (w above the stop front).
    double leaveTime(const WaveState& wave, double s, double w) const;
    /// Eq. 3's u for a cell whose site is at fraction v in [0, 1] of the band (0 at C_f).
    double holeSize(const WaveState& wave, double v) const;
    /// Wetness in [0, 1] of beach point (s, w) at t: 1 below the still water line and under
    /// water, then drying after the backwash.
    /// `recent` from wavesSince(t, horizon).
    double wetness(double s, double w, double t, const std::vector<WaveState>& recent) const;
    /// Horizon for wavesSince so that wetness misses less than 1e-3.
    double dryHorizon() const { return 7.0 * mS.dryTime; }
    /// Longshore part of the water height at (s, w) on top of an ocean height `oceanY`
    /// (already faded): the ridges around C_f (5.2-style, peak by eq. 7) and the swash sheet
    /// on the beach. Returns the surface y.
    double waterHeight(double s, double w, double oceanY,
                       const std::vector<WaveState>& waves) const;
    /// Whether water from any of `waves` covers beach point (s, w > 0).
    bool covered(double s, double w, const std::vector<WaveState>& waves) const;

    /// The cells of wave k's band space [0, L] × [0, W1] (cached; the same for every call).
    std::shared_ptr<const WaveCells> cells(std::int64_t k) const;
    /// Band-space (s, q) of wave `wave` to shore space.
    glm::dvec2 bandToShore(const WaveState& wave, glm::dvec2 sq) const;

private:
    double amplitudeAt(std::int64_t k, double t) const;
    std::shared_ptr<const foam::SinusoidalUnits> lobesOf(std::int64_t k) const;

    SwashSettings mS;
    std::uint64_t mSeed;
    Shore mShore;
    double mTin = 1.0, mTback = 1.0, mTset = 1.0, mInterval = 1.0;
    struct Cache;
    std::shared_ptr<Cache> mCache;
};

}  // namespace longshore
}  // namespace celwater

#endif  // CELWATER_CORE_LONGSHORE_SWASH_H
