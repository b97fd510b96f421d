// The foamy wake (see wake.h).
#include "core/wake/wake.h"

#include "core/math/random.h"
#include "core/raster/raster.h"
#include "core/voronoi/voronoi.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <glm/geometric.hpp>

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace celwater {
namespace wake {

namespace {

constexpr double kPi = 3.14159265358979323846;
/// Half-angle of the Kelvin wedge: asin(1/3), about 19.47 degrees.
const double kKelvinAngle = std::asin(1.0 / 3.0);
/// Sites alive at once at most (cells × trail length / region height): a bound on the work of
/// a frame whatever the parameters.
constexpr std::int64_t kMaxSites = 200000;
/// Fading trail cells are drawn in this many opacity steps.
constexpr int kOpacityLevels = 64;

double positiveFmod(double x, double period) {
    const double r = std::fmod(x, period);
    return r < 0.0 ? r + period : r;
}

}  // namespace

const std::vector<std::string>& mapChannels() {
    static const std::vector<std::string> names{"R",     "G",     "B",       "A",         "foam",
                                                "holes", "forms", "ripples", "whitecaps", "hull"};
    return names;
}

struct WakeModel::Shapes {
    Rasterizer holes, forms, ripples, hull;
    explicit Shapes(int r)
        : holes(r, r), forms(r, r), ripples(r, r), hull(r, r) {}
};

WakeModel::WakeModel(WakeSettings settings, PathMotion ship)
    : mSettings(std::move(settings)), mShip(std::move(ship)) {
    foam::Ring& region = mSettings.region;
    if (region.size() < 3 || std::abs(foam::signedArea(region)) <= 1e-9)
        throw std::invalid_argument("wake region needs at least three points and an area");
    if (foam::signedArea(region) < 0.0) std::reverse(region.begin(), region.end());
    double lo = std::numeric_limits<double>::max(), hi = -lo;
    for (const glm::dvec2& p : region) {
        lo = std::min(lo, p.x);
        hi = std::max(hi, p.x);
    }
    mTop = hi;
    mHeight = hi - lo;
    if (!(mSettings.driftSpeed > 0.0) || mSettings.cells < 1)
        throw std::invalid_argument("wake speed must be > 0 and cells >= 1");
    mBirthInterval = mHeight / (mSettings.driftSpeed * mSettings.cells);
    const double alive = mSettings.cells * (1.0 + mSettings.driftSpeed * mSettings.trail / mHeight);
    if (alive > double(kMaxSites))
        throw std::invalid_argument("wake: cells x (trail length / region height) exceeds " +
                                    std::to_string(kMaxSites) + " living sites");

    std::vector<glm::dvec2> pts = mSettings.shipb;
    if (pts.size() < 3) throw std::invalid_argument("ShipB needs at least three points");
    if (foam::signedArea(pts) < 0.0) std::reverse(pts.begin(), pts.end());
    const CardinalSpline spline(pts, 0.0, true);
    mShipB = foam::CurveDistance(spline, std::max(0.02, spline.length() / 600.0));
    const double len = mShipB.length();
    mPeak = foam::SinusoidalUnits(hashKeys(mSettings.seed, {0x5b1b}), len, mSettings.shipbUnit,
                                  0.5, 0.4, true);
    mForms = foam::SinusoidalUnits(hashKeys(mSettings.seed, {0xf047}), len, mSettings.formUnit,
                                   0.5, 0.3, true);
}

Extent WakeModel::extentAt(double d) const {
    // Inside WakeR: where the line x = top − d crosses the polygon (the outer crossings).
    auto crossing = [&](double dd) {
        const double x = mTop - dd;
        Extent e{std::numeric_limits<double>::max(), -std::numeric_limits<double>::max()};
        const foam::Ring& r = mSettings.region;
        for (std::size_t i = 0; i < r.size(); ++i) {
            const glm::dvec2 a = r[i], b = r[(i + 1) % r.size()];
            if ((a.x - x) * (b.x - x) > 0.0 || a.x == b.x) continue;
            const double z = a.y + (b.y - a.y) * (x - a.x) / (b.x - a.x);
            e.lo = std::min(e.lo, z);
            e.hi = std::max(e.hi, z);
        }
        if (e.lo > e.hi) e.lo = e.hi = 0.0;
        return e;
    };
    const double eps = 1e-6 * mHeight;
    if (d <= mHeight - eps) return crossing(std::max(d, eps));
    // The trail: the base's extent, spreading on at the top-to-base rate of the width.
    const Extent top = crossing(eps), base = crossing(mHeight - eps);
    const double rate = ((base.hi - base.lo) - (top.hi - top.lo)) / mHeight;
    const double half = 0.5 * std::max(0.0, (base.hi - base.lo) + rate * (d - mHeight));
    const double mid = 0.5 * (base.lo + base.hi);
    return {mid - half, mid + half};
}

std::vector<WakeSite> WakeModel::sites(double t) const {
    const WakeSettings& s = mSettings;
    const double v = s.driftSpeed;
    const double maxDepth = mHeight + v * s.trail;
    const double sTop = mShip.arcLengthAt(t) + mTop;
    const std::int64_t k0 =
        static_cast<std::int64_t>(std::floor((t - maxDepth / v) / mBirthInterval)) - 1;
    const std::int64_t k1 = static_cast<std::int64_t>(std::floor(t / mBirthInterval));
    std::vector<WakeSite> out;
    out.reserve(static_cast<std::size_t>(std::max<std::int64_t>(0, k1 - k0 + 1)));
    for (std::int64_t k = k0; k <= k1; ++k) {
        CounterRng rng(hashKeys(s.seed, {0x3a4e, k}));
        const double birth = (double(k) + rng.uniform()) * mBirthInterval;
        const double across = rng.uniform();
        const double d = v * (t - birth);
        if (d < 0.0 || d > maxDepth) continue;
        WakeSite site;
        site.index = k;
        site.depth = d;
        const Extent e = extentAt(d);
        const PathPose at = mShip.poseAt(sTop - d);
        site.world = at.position + (e.lo + across * (e.hi - e.lo)) * at.side();
        if (d <= mHeight) {
            site.u = s.holeAmplitude * d / mHeight;
        } else {
            const double f = std::min(1.0, (d - mHeight) / (v * s.trail));
            site.u = s.holeAmplitude + (1.0 - s.holeAmplitude) * f;
            site.opacity = 1.0 - f;
        }
        if (site.opacity > 0.0) out.push_back(site);
    }
    return out;
}

// ---------------------------------------------------------------------------------------------
// Water surface deformation (5.2).

double WakeModel::shipbRaise(glm::dvec2 local, double t) const {
    const double r = mSettings.shipbRadius;
    if (mSettings.shipbHeight == 0.0 || !(r > 0.0)) return 0.0;
    const foam::Nearest n = mShipB.nearest(local, r);
    if (!(n.distance < r) || n.signedDistance > 0.0) return 0.0;  // inside the hull: none
    const double hm = mPeak(positiveFmod(n.s + mSettings.formFlow * t, mShipB.length()));
    return mSettings.shipbHeight * foam::ridgeHeight(hm, n.distance, r);
}

double WakeModel::kelvinRaise(glm::dvec2 local) const {
    const WakeSettings& s = mSettings;
    if (s.kelvinAmplitude == 0.0) return 0.0;
    const glm::dvec2 q = local - glm::dvec2(0.5 * s.shipLength, 0.0);
    double h = 0.0;
    for (double side : {-1.0, 1.0}) {
        const glm::dvec2 e(-std::cos(kKelvinAngle), side * std::sin(kKelvinAngle));
        const double along = glm::dot(q, e);
        if (along <= 0.0) continue;
        const double across = std::abs(q.x * e.y - q.y * e.x);
        h += foam::ridgeHeight(1.0, across, s.kelvinWidth) * std::exp(-along / s.kelvinLength);
    }
    return s.kelvinAmplitude * h;
}

double WakeModel::raise(const PathPose& pose, glm::dvec2 world, double t) const {
    const glm::dvec2 local = pose.toLocal(world);
    double h = 0.0;
    const double d = mTop - local.x;
    if (mSettings.raise != 0.0 && d >= 0.0 && d <= mHeight) {
        const Extent e = extentAt(d);
        if (e.hi > e.lo)
            h += mSettings.raise * foam::wakeHeight((local.y - e.lo) / (e.hi - e.lo), d / mHeight);
    }
    return h + shipbRaise(local, t) + kelvinRaise(local);
}

void WakeModel::raiseBounds(glm::dvec2& lo, glm::dvec2& hi) const {
    const WakeSettings& s = mSettings;
    lo = glm::dvec2(std::numeric_limits<double>::max());
    hi = -lo;
    auto add = [&](glm::dvec2 p) {
        lo = glm::min(lo, p);
        hi = glm::max(hi, p);
    };
    for (const glm::dvec2& p : s.region) add(p);
    const double r = s.shipbRadius;
    for (const SplineSample& p : mShipB.samples()) {
        add(p.point - glm::dvec2(r));
        add(p.point + glm::dvec2(r));
    }
    if (s.kelvinAmplitude != 0.0) {
        // Five e-folding lengths: the arms are below 1 % of their amplitude beyond.
        const double reach = 5.0 * s.kelvinLength;
        const glm::dvec2 bow(0.5 * s.shipLength, 0.0);
        add(bow + glm::dvec2(s.kelvinWidth));
        add(bow + glm::dvec2(-reach * std::cos(kKelvinAngle),
                             reach * std::sin(kKelvinAngle) + s.kelvinWidth));
        add(bow + glm::dvec2(-reach * std::cos(kKelvinAngle),
                             -reach * std::sin(kKelvinAngle) - s.kelvinWidth));
    }
}

// ---------------------------------------------------------------------------------------------
// Map placement.

glm::dvec2 WakeModel::mapToShip(double px, double py, int resolution) const {
    const double m = mSettings.mapSize, front = 0.5 * mSettings.shipLength + mSettings.mapMargin;
    return {front - py * m / resolution, px * m / resolution - 0.5 * m};
}

glm::dvec2 WakeModel::shipToMap(glm::dvec2 ship, int resolution) const {
    const double m = mSettings.mapSize, front = 0.5 * mSettings.shipLength + mSettings.mapMargin;
    return {(ship.y + 0.5 * m) * resolution / m, (front - ship.x) * resolution / m};
}

Transform2d WakeModel::placement(const PathPose& pose, double patchSize) const {
    // uv = B (W − P) + c with W = (st − ½) L the rest point of a mesh vertex:
    // u = ½ + side·(W − P)/M, v = 1 − front/M + forward·(W − P)/M. The world's (x, z) plane
    // seen from above is the mirror of an image's (u, v), so B = R(θ) diag(−L/M, L/M) / L.
    const double m = mSettings.mapSize, front = 0.5 * mSettings.shipLength + mSettings.mapMargin;
    const glm::dvec2 f = pose.forward, n = pose.side(), p = pose.position;
    const double theta = std::atan2(-f.x, f.y);
    const glm::dvec2 c0(0.5 - glm::dot(n, p) / m, 1.0 - front / m - glm::dot(f, p) / m);
    const glm::dvec2 half(-0.5 * patchSize);
    const glm::dvec2 bHalf(glm::dot(n, half) / m, glm::dot(f, half) / m);
    Transform2d t;
    const float k = static_cast<float>(patchSize / m);
    t.scale = glm::vec2(-k, k);
    t.rotation = static_cast<float>(theta * 180.0 / kPi);
    t.translation = glm::vec2(bHalf + c0);
    return t;
}

// ---------------------------------------------------------------------------------------------
// Map shapes (5.1).

void WakeModel::addHoles(double t, const PathPose& pose, int resolution, Shapes& shapes) const {
    const WakeSettings& s = mSettings;
    const std::vector<WakeSite> living = sites(t);
    if (living.empty()) return;
    std::vector<glm::dvec2> px(living.size());
    glm::dvec2 lo(0.0), hi(resolution);
    for (std::size_t i = 0; i < living.size(); ++i) {
        px[i] = shipToMap(pose.toLocal(living[i].world), resolution);
        lo = glm::min(lo, px[i]);
        hi = glm::max(hi, px[i]);
    }
    const VoronoiDiagram vd = buildVoronoi(px, lo - glm::dvec2(8.0), hi + glm::dvec2(8.0));
    const double sTop = mShip.arcLengthAt(t) + mTop;
    std::vector<std::vector<foam::Ring>> byOpacity(kOpacityLevels);
    for (std::size_t i = 0; i < living.size(); ++i) {
        const WakeSite& site = living[i];
        const VoronoiCell& cell = vd.cells[i];
        if (cell.corners.size() < 3) continue;
        foam::Ring ring(cell.corners.size());
        glm::dvec2 clo(std::numeric_limits<double>::max()), chi = -clo;
        for (std::size_t k = 0; k < ring.size(); ++k) {
            ring[k] = vd.corner(static_cast<int>(i), static_cast<int>(k));
            clo = glm::min(clo, ring[k]);
            chi = glm::max(chi, ring[k]);
        }
        if (chi.x < 0.0 || chi.y < 0.0 || clo.x > resolution || clo.y > resolution) continue;
        // The region around the site: its sides over ±reach of depth, as a convex quad
        // (exact on a straight path; follows a turning one).
        const Extent here = extentAt(site.depth);
        const double cellSize =
            std::sqrt(s.driftSpeed * mBirthInterval * std::max(here.hi - here.lo, 1e-3));
        const double reach = 4.0 * cellSize;
        const PathPose at = mShip.poseAt(sTop - site.depth);
        foam::Ring quad;
        for (double dd : {std::max(0.0, site.depth - reach), site.depth + reach}) {
            const Extent e = extentAt(dd);
            const glm::dvec2 centre = at.position - (dd - site.depth) * at.forward;
            for (double b : {e.lo, e.hi})
                quad.push_back(shipToMap(pose.toLocal(centre + b * at.side()), resolution));
        }
        std::swap(quad[2], quad[3]);  // lo, hi, hi, lo: a simple quad
        foam::Ring clipped = foam::clipByConvex(ring, quad);
        if (clipped.size() < 3) continue;
        foam::Ring hole = foam::holeOutline(clipped, px[i], site.u, s.holeTension, 2.0);
        // A cardinal spline bulges past the corners: keep the hole inside its cell.
        if (!hole.empty()) hole = foam::clipByConvex(hole, clipped);
        // Cells of one opacity are one non-zero polygon, holes wound against their cells:
        // shared cell sides then get full coverage (separate shapes would meet at half).
        const int level = static_cast<int>(std::lround(site.opacity * (kOpacityLevels - 1)));
        std::vector<foam::Ring>& rings = byOpacity[static_cast<std::size_t>(level)];
        if (foam::signedArea(clipped) < 0.0) std::reverse(clipped.begin(), clipped.end());
        if (hole.size() >= 3) {
            if (foam::signedArea(hole) > 0.0) std::reverse(hole.begin(), hole.end());
            rings.push_back(std::move(hole));
        }
        rings.push_back(std::move(clipped));
    }
    for (int level = 1; level < kOpacityLevels; ++level)
        if (!byOpacity[static_cast<std::size_t>(level)].empty())
            shapes.holes.addPolygon(byOpacity[static_cast<std::size_t>(level)], FillRule::NonZero,
                                    static_cast<float>(level) / (kOpacityLevels - 1));
}

void WakeModel::addForms(double t, int resolution, Shapes& shapes) const {
    const WakeSettings& s = mSettings;
    auto toMap = [&](foam::Ring ring) {
        for (glm::dvec2& p : ring) p = shipToMap(p, resolution);
        return ring;
    };
    foam::Ring hull;
    for (const SplineSample& p : mShipB.samples()) hull.push_back(p.point);
    shapes.hull.addPolygon(toMap(hull), FillRule::NonZero);
    if (!(s.formWidth > 0.0)) return;
    // Outside a counter-clockwise ShipB is its right side; the forms flow aft along it.
    std::vector<foam::Ring> rings = foam::formOutline(mShipB, mForms, s.formWidth, -1,
                                                      s.mapSize / resolution * 2.0,
                                                      s.formFlow * t);
    for (foam::Ring& r : rings) r = toMap(std::move(r));
    shapes.forms.addPolygon(rings, FillRule::EvenOdd);
}

void WakeModel::addRipples(double t, int resolution, Shapes& shapes) const {
    const WakeSettings& s = mSettings;
    if (s.ripples <= 0 || !(s.rippleLife > 0.0)) return;
    const double toPx = resolution / s.mapSize;
    const std::vector<SplineSample>& curve = mShipB.samples();
    for (int r = 0; r < s.ripples; ++r) {
        // Ripple r is reborn at the forms every rippleLife seconds, staggered, and moves out.
        const double clock = t + r * s.rippleLife / s.ripples;
        const double age = positiveFmod(clock, s.rippleLife);
        const std::int64_t generation = static_cast<std::int64_t>(std::floor(clock / s.rippleLife));
        const double offset = s.formWidth + 0.5 + s.rippleSpeed * age;
        const float opacity = static_cast<float>(1.0 - age / s.rippleLife);
        const foam::SinusoidalUnits dashes(hashKeys(s.seed, {0x41bb, r, generation}),
                                           mShipB.length(), 4.0, 0.6, 0.0, true);
        std::vector<glm::dvec2> stroke;
        auto flush = [&] {
            if (stroke.size() >= 2)
                shapes.ripples.addStroke(stroke, s.rippleWidth * toPx, opacity);
            stroke.clear();
        };
        for (const SplineSample& p : curve) {
            if (dashes(p.s) < 0.35) {
                flush();
                continue;
            }
            const glm::dvec2 out(p.tangent.y, -p.tangent.x);  // right of the tangent
            stroke.push_back(shipToMap(p.point + offset * out, resolution));
        }
        flush();
    }
}

void WakeModel::renderMap(double t, int resolution, const glm::vec3& foamColor,
                          const RowSampler& whitecaps, Image& image) const {
    const PathPose pose = mShip.pose(t);
    Shapes shapes(resolution);
    addHoles(t, pose, resolution, shapes);
    addForms(t, resolution, shapes);
    addRipples(t, resolution, shapes);

    const std::vector<std::string>& names = mapChannels();
    const std::size_t nc = names.size();
    const std::size_t size = static_cast<std::size_t>(resolution) * resolution * nc;
    if (image.width != resolution || image.height != resolution || image.channels != names) {
        image.width = resolution;
        image.height = resolution;
        image.channels = names;
    }
    image.pixels.resize(size);
    const Rasterizer* rasters[4] = {&shapes.holes, &shapes.forms, &shapes.ripples, &shapes.hull};
    Rasterizer::BandBins bins[4];
    for (int k = 0; k < 4; ++k) bins[k] = rasters[k]->binBands(false);
    const int bandRows = RasterOptions{}.bandHeight;
    tbb::parallel_for(0, shapes.holes.bandCount(), [&](int band) {
        const int y0 = band * bandRows, y1 = std::min(resolution, y0 + bandRows);
        const std::size_t n = static_cast<std::size_t>(y1 - y0) * resolution;
        std::vector<float> cov[4];
        for (int k = 0; k < 4; ++k) {
            cov[k].assign(n, 0.0f);
            rasters[k]->renderBand(bins[k], band, cov[k].data(), false);
        }
        std::vector<float> caps(static_cast<std::size_t>(resolution), 0.0f);
        for (int y = y0; y < y1; ++y) {
            if (whitecaps) {
                const glm::dvec2 w0 = pose.toWorld(mapToShip(0.5, y + 0.5, resolution));
                const glm::dvec2 w1 = pose.toWorld(mapToShip(1.5, y + 0.5, resolution));
                whitecaps(w0, w1 - w0, resolution, caps.data());
            }
            for (int x = 0; x < resolution; ++x) {
                const std::size_t q = static_cast<std::size_t>(y - y0) * resolution + x;
                const float cap = caps[static_cast<std::size_t>(x)];
                const float f = std::min(1.0f, std::max({cov[0][q], cov[1][q], cov[2][q], cap}));
                float* o = &image.pixels[(static_cast<std::size_t>(y) * resolution + x) * nc];
                o[0] = foamColor.x * f;
                o[1] = foamColor.y * f;
                o[2] = foamColor.z * f;
                o[3] = f;
                o[4] = f;
                o[5] = cov[0][q];
                o[6] = cov[1][q];
                o[7] = cov[2][q];
                o[8] = cap;
                o[9] = cov[3][q];
            }
        }
    });
}

}  // namespace wake
}  // namespace celwater
