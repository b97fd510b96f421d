// celwater — longshore swash model: see swash.h.
#include "core/longshore/swash.h"

#include "core/math/random.h"

#include <glm/geometric.hpp>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <mutex>
#include <stdexcept>

namespace celwater {
namespace longshore {

namespace {

constexpr double kTwoPi = 6.283185307179586;
/// Diagrams and lobes kept per job (a frame needs a few waves; older ones are dropped).
constexpr std::size_t kCacheSize = 32;

double clamp01(double x) { return std::min(1.0, std::max(0.0, x)); }

double smoothstep(double a, double b, double x) {
    const double t = clamp01((x - a) / (b - a));
    return t * t * (3.0 - 2.0 * t);
}

std::int64_t floorDiv(std::int64_t a, std::int64_t b) {
    std::int64_t q = a / b;
    if ((a % b != 0) && ((a < 0) != (b < 0))) --q;
    return q;
}

std::vector<glm::dvec2> distinctPoints(const std::vector<glm::dvec2>& points) {
    std::vector<glm::dvec2> out;
    for (const glm::dvec2& p : points)
        if (out.empty() || glm::length(p - out.back()) > 1e-9) out.push_back(p);
    return out;
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// Shore

Shore::Shore(const std::vector<glm::dvec2>& points, double tension) {
    const std::vector<glm::dvec2> pts = distinctPoints(points);
    if (pts.size() < 2) throw std::invalid_argument("shore: needs two distinct points");
    const CardinalSpline spline(pts, tension, false);
    mLength = spline.length();
    mCurve = foam::CurveDistance(spline, std::max(mLength / 4096.0, 0.01));
    mLength = mCurve.length();
}

glm::dvec2 Shore::normal(double s) const {
    const SplineSample a = mCurve.at(std::min(std::max(s, 0.0), mLength));
    return {-a.tangent.y, a.tangent.x};
}

glm::dvec2 Shore::world(double s, double w) const {
    const double c = std::min(std::max(s, 0.0), mLength);
    const SplineSample a = mCurve.at(c);
    const glm::dvec2 n(-a.tangent.y, a.tangent.x);
    // Beyond the ends the shore goes on straight along its end tangent.
    return a.point + (s - c) * a.tangent + w * n;
}

glm::dvec2 Shore::shoreSpace(glm::dvec2 p) const {
    const foam::Nearest n = mCurve.nearest(p);
    if (n.s <= 0.0 || n.s >= mLength) {
        const SplineSample a = mCurve.at(n.s <= 0.0 ? 0.0 : mLength);
        const glm::dvec2 d = p - a.point;
        const glm::dvec2 nl(-a.tangent.y, a.tangent.x);
        return {a.s + glm::dot(d, a.tangent), glm::dot(d, nl)};
    }
    return {n.s, n.signedDistance};
}

glm::dvec2 Shore::shoreSpaceFrom(glm::dvec2 p, double s) const {
    // One curve lookup per step: the sample at s gives both the foot point (world(s, 0), straight
    // on beyond the ends) and the tangent. A straight shore converges in one step.
    auto foot = [&](double at, glm::dvec2& point, glm::dvec2& tangent) {
        const double c = std::min(std::max(at, 0.0), mLength);
        const SplineSample a = mCurve.at(c);
        point = a.point + (at - c) * a.tangent;
        tangent = a.tangent;
    };
    glm::dvec2 point, tangent;
    for (int i = 0; i < 6; ++i) {
        foot(s, point, tangent);
        const double step = glm::dot(p - point, tangent);
        s += step;
        if (std::abs(step) < 1e-9) break;
    }
    foot(s, point, tangent);
    return {s, glm::dot(p - point, glm::dvec2(-tangent.y, tangent.x))};
}

std::array<Shore::Bend, 2> Shore::tightestBends() const {
    // Frenet: dN/ds = −κ T, κ > 0 where the shore turns towards its left normal (the beach).
    std::array<Bend, 2> out;
    const int steps = 2048;
    const double ds = mLength / steps;
    for (int i = 0; i < steps; ++i) {
        const double s0 = i * ds, s1 = s0 + ds;
        const glm::dvec2 chord = world(s1, 0.0) - world(s0, 0.0);
        const double len = glm::length(chord);
        if (!(len > 0.0)) continue;
        const double kappa = -glm::dot(normal(s1) - normal(s0), chord / len) / ds;
        Bend& side = out[kappa > 0.0 ? 0 : 1];
        if (kappa != 0.0 && 1.0 / std::abs(kappa) < side.radius)
            side = {1.0 / std::abs(kappa), world(0.5 * (s0 + s1), 0.0)};
    }
    return out;
}

void Shore::shoreSpaceRow(glm::dvec2 first, glm::dvec2 step, int count, glm::dvec2* out) const {
    double s = 0.0;
    for (int i = 0; i < count; ++i) {
        const glm::dvec2 p = first + static_cast<double>(i) * step;
        out[i] = i == 0 ? shoreSpace(p) : shoreSpaceFrom(p, s);
        s = out[i].x;
    }
}

// ---------------------------------------------------------------------------------------------
// Swash

struct Swash::Cache {
    std::mutex mutex;
    std::map<std::int64_t, std::shared_ptr<const WaveCells>> cells;
    std::map<std::int64_t, std::shared_ptr<const foam::SinusoidalUnits>> lobes;
};

Swash::Swash(const SwashSettings& settings, std::uint64_t seed)
    : mS(settings), mSeed(seed), mShore(settings.shore, settings.shoreTension),
      mCache(std::make_shared<Cache>()) {
    if (!(mS.speed > 0.0) || !(mS.trigger > 0.0) || !(mS.limit > 0.0) || !(mS.spacing > 0.0) ||
        mS.waves < 1 || !(mS.widthEnd > 0.0) || !(mS.cellSize > 0.0))
        throw std::invalid_argument("longshore: speed, trigger, limit, spacing, widths, cell "
                                    "size must be > 0 and waves >= 1");
    mInterval = mS.spacing / mS.speed;
    mTin = (mS.trigger + mS.limit) / mS.speed;
    mTback = (mS.limit + mS.widthEnd) / mS.speed;
    mTset = (mS.waves - 1) * mInterval + mTin + mTback;
}

double Swash::triggerTime(std::int64_t k) const {
    const std::int64_t m = floorDiv(k, mS.waves);
    const std::int64_t i = k - m * mS.waves;
    return static_cast<double>(m) * mTset + static_cast<double>(i) * mInterval;
}

double Swash::amplitudeAt(std::int64_t k, double t) const {
    CounterRng rng(hashKeys(mSeed, {0xa3b1, k}));
    double sum = 0.0, norm = 0.0;
    for (int i = 0; i < 3; ++i) {
        const double a = rng.uniform(0.5, 1.0);
        const double f = rng.uniform(0.08, 0.35);  // Hz: slow wobble of the front
        const double phase = rng.uniform(0.0, kTwoPi);
        sum += a * std::sin(kTwoPi * f * t + phase);
        norm += a;
    }
    return mS.amplitude * std::max(0.0, 1.0 + mS.amplitudeJitter * sum / norm);
}

std::shared_ptr<const foam::SinusoidalUnits> Swash::lobesOf(std::int64_t k) const {
    {
        std::lock_guard<std::mutex> lock(mCache->mutex);
        auto it = mCache->lobes.find(k);
        if (it != mCache->lobes.end()) return it->second;
    }
    auto units = std::make_shared<const foam::SinusoidalUnits>(
        hashKeys(mSeed, {0x10be, k}), mShore.length(), mS.lobeLength, 0.4, 0.35, true);
    std::lock_guard<std::mutex> lock(mCache->mutex);
    if (mCache->lobes.size() >= kCacheSize) mCache->lobes.erase(mCache->lobes.begin());
    return mCache->lobes.emplace(k, std::move(units)).first->second;
}

std::shared_ptr<const WaveCells> Swash::cells(std::int64_t k) const {
    {
        std::lock_guard<std::mutex> lock(mCache->mutex);
        auto it = mCache->cells.find(k);
        if (it != mCache->cells.end()) return it->second;
    }
    const glm::dvec2 hi(mShore.length(), mS.widthEnd);
    const int count = std::max(
        1, static_cast<int>(std::lround(hi.x * hi.y / (mS.cellSize * mS.cellSize))));
    auto cells = std::make_shared<WaveCells>();
    cells->diagram =
        buildVoronoi(uniformSites(hashKeys(mSeed, {0xce11, k}), count, {0.0, 0.0}, hi), {0.0, 0.0}, hi);
    const VoronoiDiagram& d = cells->diagram;
    cells->unitHoles.resize(d.cells.size());
    tbb::parallel_for(std::size_t(0), d.cells.size(), [&](std::size_t c) {
        foam::Ring corners;
        for (std::size_t j = 0; j < d.cells[c].corners.size(); ++j)
            corners.push_back(d.corner(static_cast<int>(c), static_cast<int>(j)));
        cells->unitHoles[c] = foam::holeOutline(corners, d.sites[c], 1.0, mS.holeTension,
                                                0.12 * mS.cellSize);
    });
    std::lock_guard<std::mutex> lock(mCache->mutex);
    if (mCache->cells.size() >= kCacheSize) mCache->cells.erase(mCache->cells.begin());
    return mCache->cells.emplace(k, std::shared_ptr<const WaveCells>(std::move(cells))).first->second;
}

WaveState Swash::wave(std::int64_t k, double t) const {
    WaveState w;
    w.k = k;
    w.t0 = triggerTime(k);
    w.lobes = lobesOf(k);
    const double tau = t - w.t0;
    if (tau < mTin) {
        w.incoming = true;
        w.u = tau / mTin;
        const double u = clamp01(w.u);
        w.crest = -mS.trigger + w.u * (mS.trigger + mS.limit);
        w.amplitude = amplitudeAt(k, t);
        w.shift = mS.drift * tau;
        w.width = mS.widthStart + (mS.widthEnd - mS.widthStart) * u;
        w.growth = mS.holeGrowth + (1.0 - mS.holeGrowth) * u;
        w.fade = smoothstep(0.0, 0.12, w.u);
        w.peak = mS.height * foam::peakHeight(u);
    } else {
        // Stopped: the shape is frozen at the stop and carried back out to sea.
        w.incoming = false;
        w.u = 1.0;
        w.beta = (tau - mTin) / mTback;
        w.crest = mS.limit - (mS.limit + mS.widthEnd) * w.beta;
        w.amplitude = amplitudeAt(k, w.t0 + mTin);
        w.shift = mS.drift * mTin;
        w.width = mS.widthEnd;
        w.growth = 1.0;
        w.fade = 1.0 - smoothstep(0.55, 1.0, w.beta);
        w.peak = 0.0;
    }
    return w;
}

std::vector<WaveState> Swash::wavesSince(double t, double horizon) const {
    std::vector<WaveState> out;
    const double life = lifeTime();
    const auto m0 = static_cast<std::int64_t>(std::floor((t - life - horizon) / mTset)) - 1;
    const auto m1 = static_cast<std::int64_t>(std::floor(t / mTset)) + 1;
    for (std::int64_t m = m0; m <= m1; ++m)
        for (int i = 0; i < mS.waves; ++i) {
            const std::int64_t k = m * mS.waves + i;
            const double t0 = triggerTime(k);
            if (t0 <= t && t < t0 + life + horizon) out.push_back(wave(k, t));
        }
    return out;
}

std::vector<WaveState> Swash::wavesInFlight(double t) const { return wavesSince(t, 0.0); }

double Swash::front(const WaveState& wave, double s) const {
    return wave.crest - wave.amplitude * (1.0 - (*wave.lobes)(s - wave.shift));
}

double Swash::stopFront(const WaveState& wave, double s) const {
    return mS.limit - amplitudeAt(wave.k, wave.t0 + mTin) *
                          (1.0 - (*wave.lobes)(s - mS.drift * mTin));
}

double Swash::leaveTime(const WaveState& wave, double s, double w) const {
    const double cs = stopFront(wave, s);
    if (w > cs) return std::numeric_limits<double>::infinity();
    return wave.t0 + mTin + mTback * (cs - w) / (mS.limit + mS.widthEnd);
}

double Swash::holeSize(const WaveState& wave, double v) const {
    const double base = wave.growth * (mS.holeMin + (mS.holeMax - mS.holeMin) * clamp01(v));
    if (wave.incoming) return clamp01(base);
    return clamp01(base + (1.0 - base) * 0.9 * clamp01(wave.beta));
}

double Swash::wetness(double s, double w, double t, const std::vector<WaveState>& recent) const {
    if (w <= 0.0) return 1.0;
    double wet = 0.0;
    for (const WaveState& wave : recent) {
        if (t < wave.t0) continue;
        if (wave.incoming) {
            if (w <= front(wave, s)) return 1.0;
            continue;
        }
        const double leave = leaveTime(wave, s, w);
        if (!std::isfinite(leave)) continue;
        if (t < leave) return 1.0;
        wet = std::max(wet, std::exp(-(t - leave) / mS.dryTime));
    }
    return wet;
}

bool Swash::covered(double s, double w, const std::vector<WaveState>& waves) const {
    for (const WaveState& wave : waves)
        if (wave.beta < 1.0 && w <= front(wave, s)) return true;
    return false;
}

double Swash::waterHeight(double s, double w, double oceanY,
                          const std::vector<WaveState>& waves) const {
    double base = oceanY;
    double ridges = 0.0;
    const double farSea = std::max(mS.ridgeRadius, 0.5);
    for (const WaveState& wave : waves) {
        if (wave.beta >= 1.0) continue;
        const bool ridge = wave.peak > 0.0;
        if (w <= 0.0 && !ridge) continue;  // neither sheet nor ridge
        // C_f lies in [crest − A, crest] (lobes in [0, 1]). Beyond the ridge's reach on either
        // side the lobes need not be evaluated: the same terms as below, without the sines.
        if (w > wave.crest && w - wave.crest >= mS.ridgeFront) continue;  // d > 0, no ridge
        if ((wave.crest - wave.amplitude) - w >= farSea) {  // -d >= ridge_radius and >= 0.5
            if (w > 0.0) base = std::max(base, mS.slope * w + mS.sheet);
            continue;
        }
        const double f = front(wave, s);
        const double d = w - f;
        // The swash sheet: a thin layer of water over the sand up to the front.
        if (w > 0.0 && d <= 0.0)
            base = std::max(base, mS.slope * w + mS.sheet * std::min(1.0, -d / 0.5));
        if (wave.peak > 0.0)
            ridges += foam::ridgeHeight(wave.peak, std::abs(d), d < 0.0 ? mS.ridgeRadius
                                                                         : mS.ridgeFront);
    }
    return base + ridges;
}

glm::dvec2 Swash::bandToShore(const WaveState& wave, glm::dvec2 sq) const {
    return {sq.x, front(wave, sq.x) - sq.y / mS.widthEnd * wave.width};
}

}  // namespace longshore
}  // namespace celwater
