// The shot renderer: a tiled, binned triangle rasteriser with a z-buffer, near-plane clipping,
// perspective-correct attributes and supersampling, and a cel shader for water and sky.
//
// Pipeline (every stage is a pure function of its inputs, so the image does not depend on how
// TBB splits the work):
//   1. Vertices to camera space (relative to the eye in double precision, stored as float).
//   2. Triangles in a fixed global order (visible patch copies, then mesh triangles) are cut into
//      chunks of one row of 16×16-quad blocks each; blocks outside the frustum are skipped (and,
//      with ShotLook::lodPixels, far bands use a coarser grid). Each chunk clips its triangles
//      against the near plane, projects them and records screen-space planes (barycentrics,
//      1/w, perspective-correct barycentrics of the source triangle) plus the screen tiles
//      ("bins") each result touches.
//   3. The (bin, triangle) pairs are counting-sorted into per-bin lists, chunk by chunk, which
//      keeps the global order inside every bin.
//   4. One task per bin rasterises its list in order into a small local z-buffer (ties keep the
//      earlier triangle), shades every sample and box-filters the samples into output pixels.
#include "core/render/shot.h"

#include "core/math/latlong.h"
#include "core/memory/large_image.h"
#include "core/raster/sample.h"

#include <tbb/blocked_range.h>
#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>

#include <glm/geometric.hpp>
#include <glm/gtc/constants.hpp>
#include <glm/mat2x2.hpp>
#include <glm/mat3x3.hpp>
#include <glm/vec2.hpp>
#include <glm/vec4.hpp>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <mutex>
#include <stdexcept>
#include <tuple>
#include <utility>
#include <vector>

namespace celwater {

namespace {

constexpr int kBinPixels = 32;           ///< output pixels per bin side
constexpr double kMinNear = 1e-3;        ///< meters
constexpr float kWaterIor = 1.333f;      ///< water's index of refraction (underwater view)
constexpr float kFoamShadow = 0.8f;      ///< brightness of foam in the darkest band
constexpr float kPropShadow = 0.45f;     ///< brightness of a prop's colour in the darkest band
constexpr float kSnellWindow = 0.9f;     ///< sky transmitted through the surface from below
constexpr float kGlowWidth = 0.08f;      ///< radians, e-folding width of the sun glow
constexpr float kGlowCutoff = 0.73f;     ///< cos of the angle (0.75 rad) where the glow is < 1e-4
const glm::vec3 kDefaultSun = glm::normalize(glm::vec3(0.4f, 0.55f, -0.73f));

/// floor() for values well inside int's range, without a libm call (baseline x86-64 has no
/// rounding instruction).
inline int floorInt(float x) {
    const int i = int(x);
    return x < float(i) ? i - 1 : i;
}
inline int floorInt(double x) {
    const int i = int(x);
    return x < double(i) ? i - 1 : i;
}
inline int ceilInt(double x) {
    const int i = int(x);
    return x > double(i) ? i + 1 : i;
}

/// A triangle after clipping and projection, with everything the bin tasks need as screen-space
/// planes f(x, y) = a·x + b·y + c over supersample coordinates.
/// A frame holds one per visible triangle (millions at grid 1024: 152 bytes each), so what the
/// bin tasks can recompute bit for bit is not stored: the third barycentric plane (1 minus the
/// other two) and the reciprocals of the planes' x slopes.
struct ScreenTri {
    double lam[2][3];  ///< barycentrics 0 and 1 of the (clipped) screen triangle: {a, b, c}
    double iw[3];      ///< 1 / view depth
    double bw[2][3];   ///< (1/w) · barycentrics of the source mesh triangle, weights 0 and 1
    std::uint32_t v[3];  ///< the source mesh triangle's vertex indices
    /// The surface's patch copy (index in the render's visible copies), or kPropSource | the
    /// prop triangle's index (PropScene). Fits the struct's padding.
    std::uint32_t source;
    int x0, y0, x1, y1;  ///< inclusive sample bounding box, clamped to the image
};
static_assert(sizeof(ScreenTri) == 152, "ScreenTri: a frame holds millions, keep it at 152 bytes");
constexpr std::uint32_t kPropSource = 0x80000000u;

/// The three barycentric planes of `t`, as set-up computed them.
inline void barycentricPlanes(const ScreenTri& t, double lam[3][3]) {
    for (int c = 0; c < 3; ++c) {
        lam[0][c] = t.lam[0][c];
        lam[1][c] = t.lam[1][c];
    }
    lam[2][0] = -t.lam[0][0] - t.lam[1][0];
    lam[2][1] = -t.lam[0][1] - t.lam[1][1];
    lam[2][2] = 1.0 - t.lam[0][2] - t.lam[1][2];
}

struct BinRef {
    std::uint32_t bin;
    std::uint32_t local;  ///< index in the chunk's ScreenTri list
};

struct Chunk {
    std::vector<ScreenTri> tris;
    std::vector<BinRef> refs;
};

/// Set-up storage kept between renders. A frame's chunks hold tens to hundreds of MB of
/// triangles; allocating, growing and page-faulting them afresh every frame cost about as much
/// as the set-up itself (at grid 1024, a fifth of the render: 1.30 s against 1.63 s a frame on
/// one core). At most kKeep sets are kept (one per concurrent render), together at most
/// kKeepBytes, so that many renders in flight on a large machine do not keep gigabytes between
/// frames; what they held before never reaches an image, since every chunk is cleared on
/// hand-out.
class ChunkPool {
public:
    std::vector<Chunk> acquire(std::size_t n) {
        std::vector<Chunk> chunks;
        {
            std::lock_guard<std::mutex> lock(mMutex);
            if (!mFree.empty()) {
                chunks = std::move(mFree.back().chunks);
                mKept -= mFree.back().bytes;
                mFree.pop_back();
            }
        }
        chunks.resize(n);
        for (Chunk& c : chunks) {
            c.tris.clear();
            c.refs.clear();
        }
        return chunks;
    }
    void release(std::vector<Chunk>& chunks) {
        std::size_t bytes = 0;
        for (const Chunk& c : chunks)
            bytes += c.tris.capacity() * sizeof(ScreenTri) + c.refs.capacity() * sizeof(BinRef);
        std::lock_guard<std::mutex> lock(mMutex);
        if (mFree.size() >= kKeep || mKept + bytes > kKeepBytes) return;
        mFree.push_back({std::move(chunks), bytes});
        mKept += bytes;
    }

private:
    struct Set {
        std::vector<Chunk> chunks;
        std::size_t bytes;
    };
    static constexpr std::size_t kKeep = 4;
    // Two grid-1024 sets (~350 MB each with the example's camera); peak memory with 4096² maps
    // measured 0.92 against 0.89 GB when no grid-1024 set was kept.
    static constexpr std::size_t kKeepBytes = std::size_t(768) << 20;
    std::mutex mMutex;
    std::vector<Set> mFree;
    std::size_t mKept = 0;
};

ChunkPool& chunkPool() {
    static ChunkPool pool;
    return pool;
}

/// Hands a render's chunks back to the pool when the render ends (or throws).
struct PooledChunks {
    std::vector<Chunk> chunks;
    explicit PooledChunks(std::size_t n) : chunks(chunkPool().acquire(n)) {}
    ~PooledChunks() { chunkPool().release(chunks); }
    PooledChunks(const PooledChunks&) = delete;
    PooledChunks& operator=(const PooledChunks&) = delete;
};

/// A texture layer ready for sampling.
struct Sampler {
    const Image* image = nullptr;
    int ch[4] = {0, 0, 0, -1};  ///< channel of R, G, B, A (-1 = constant 1)
    bool placed = false;        ///< apply `placement` to st first
    glm::mat2 rotScale{1.0f};   ///< placement: R(rotation) · diag(scale)
    glm::vec2 translation{0.0f};
    bool repeat = true;

    explicit operator bool() const { return image != nullptr && !image->empty(); }

    /// Bilinear, repeat wrap (or 0 outside [0, 1]² for a layer that does not repeat); st.y = 0 is
    /// the bottom row. Returns RGBA (A = 1 if absent).
    glm::vec4 sample(glm::vec2 st, int count) const {
        if (placed) st = rotScale * st + translation;
        if (!repeat && !(st.x >= 0.0f && st.x <= 1.0f && st.y >= 0.0f && st.y <= 1.0f))
            return glm::vec4(0.0f);
        return sampleRepeat(*image, ch, count, st);
    }
};

const TextureLayer* findLayer(const FrameData& data, const std::string& name) {
    if (name.empty()) return nullptr;
    for (const TextureLayer& layer : data.layers)
        if (layer.name == name && layer.target.empty() && !layer.image.empty()) return &layer;
    return nullptr;
}

/// A sampler of the layer's first channel, with the layer's placement and wrap.
Sampler foamSampler(const FrameData& data, const std::string& name) {
    Sampler s;
    const TextureLayer* layer = findLayer(data, name);
    if (!layer) return s;
    s.image = &layer->image;
    // A layer with several channels gives its "foam" mask (e.g. a wake map's union foam).
    s.ch[0] = std::max(0, layer->image.channelIndex("foam"));
    s.repeat = layer->repeat;
    s.placed = !layer->placement.identity();
    if (s.placed) {
        const float a = layer->placement.rotation * glm::pi<float>() / 180.0f;
        const float c = std::cos(a), sn = std::sin(a);
        // Column-major: R = [[c, s], [-s, c]] as columns, times diag(scale).
        s.rotScale = glm::mat2(c * layer->placement.scale.x, sn * layer->placement.scale.x,
                               -sn * layer->placement.scale.y, c * layer->placement.scale.y);
        s.translation = layer->placement.translation;
    }
    return s;
}

Sampler colorSampler(const FrameData& data, const std::string& name) {
    Sampler s = foamSampler(data, name);
    if (!s.image) return s;
    const Image& im = *s.image;
    const int r = im.channelIndex("R"), g = im.channelIndex("G"), b = im.channelIndex("B");
    if (r >= 0 && g >= 0 && b >= 0) {
        s.ch[0] = r;
        s.ch[1] = g;
        s.ch[2] = b;
        s.ch[3] = im.channelIndex("A");
    } else if (im.channelCount() >= 3) {
        s.ch[0] = 0;
        s.ch[1] = 1;
        s.ch[2] = 2;
        s.ch[3] = im.channelCount() >= 4 ? 3 : -1;
    } else {
        s.ch[0] = s.ch[1] = s.ch[2] = 0;
        s.ch[3] = im.channelCount() >= 2 ? 1 : -1;
    }
    return s;
}

float quantize(float v, int bands) {
    if (bands <= 0) return v;
    if (bands == 1) return 1.0f;
    const float x = v * float(bands);
    const int b = x < float(bands - 1) ? floorInt(x) : bands - 1;
    return float(b) / float(bands - 1);
}

glm::vec3 mix3(const glm::vec3& a, const glm::vec3& b, float t) { return a + (b - a) * t; }

/// Everything the shader needs, fixed for one render.
struct Shader {
    const ShotLook* look = nullptr;
    glm::vec3 sun{0.0f, 1.0f, 0.0f};  ///< towards the sun
    glm::vec3 sunTint{1.0f};          ///< light colour × intensity
    float sunCosRadius = 1.0f;        ///< cos of the disc's angular radius
    float glintCos = 1.0f;
    /// The layers a surface point looks up, each once per point, every channel any reader wants
    /// at once (a bilinear lookup of four channels costs little more than of one): first the
    /// foam layers (lookup i < foamCount, its channel 0 the foam), then the mattes' masks
    /// (ShotFragments adds them, into a foam layer's lookup when they share its layer).
    std::vector<Sampler> lookups;
    std::vector<std::string> lookupLayers;
    std::vector<int> lookupCounts;
    int foamCount = 0;
    Sampler color;
    Sampler propLight;  ///< ShotLook::propLightLayer
    // Mesh attributes.
    const glm::vec3* normals = nullptr;
    const glm::vec2* st = nullptr;

    glm::vec3 sky(const glm::vec3& d, bool withSun) const {
        return skyColor(*look, SkySun{sun, sunTint, sunCosRadius}, d, withSun);
    }

    /// Underwater fog colour seen along d: deep when looking down, shallow when looking up.
    glm::vec3 fog(const glm::vec3& d) const {
        const float t = std::min(1.0f, std::max(0.0f, 0.5f + 0.5f * d.y));
        return mix3(look->waterDeep, look->waterShallow, t);
    }

    glm::vec3 miss(const glm::vec3& d) const {
        if (look->transparentSky) return glm::vec3(0.0f);
        return look->underwater ? fog(d) : sky(d, true);
    }

    /// What the shading and the AOVs of a surface hit share: at barycentrics b of the source
    /// triangle v, seen along the unit view ray d (world), its unit normal turned towards the
    /// camera (drawn two-sided) and its texture coordinates.
    /// The layers' values there go to `looked` (lookups.size() of them, none without st).
    struct Point {
        glm::vec3 n;
        glm::vec2 uv;
        const glm::vec4* looked;
    };
    Point point(const glm::vec3& d, const std::uint32_t v[3], const glm::vec3& b,
                glm::vec4* looked) const {
        glm::vec3 n = normals[v[0]] * b.x + normals[v[1]] * b.y + normals[v[2]] * b.z;
        const float len2 = glm::dot(n, n);
        n = len2 > 0.0f ? n * (1.0f / std::sqrt(len2)) : glm::vec3(0.0f, 1.0f, 0.0f);
        if (glm::dot(n, d) > 0.0f) n = -n;  // two-sided: face the camera
        glm::vec2 uv(0.0f);
        if (st) {
            uv = st[v[0]] * b.x + st[v[1]] * b.y + st[v[2]] * b.z;
            for (std::size_t k = 0; k < lookups.size(); ++k)
                looked[k] = lookups[k].sample(uv, lookupCounts[k]);
        }
        return {n, uv, looked};
    }

    /// Where channel `channel` of the surface layer `name` is looked up: (lookup, component),
    /// added to a lookup of that layer with room for it, else a new one; (-1, 0) when the
    /// layer or the channel is missing. Before any point() only.
    std::pair<int, int> lookup(const FrameData& data, const std::string& name,
                               const std::string& channel) {
        Sampler one = foamSampler(data, name);
        if (!one) return {-1, 0};
        const int c = one.image->channelIndex(channel);
        if (c < 0) return {-1, 0};
        for (std::size_t k = 0; k < lookups.size(); ++k) {
            if (lookupLayers[k] != name) continue;
            for (int j = 0; j < lookupCounts[k]; ++j)
                if (lookups[k].ch[j] == c) return {int(k), j};
            if (lookupCounts[k] < 4) {
                lookups[k].ch[lookupCounts[k]] = c;
                return {int(k), lookupCounts[k]++};
            }
        }
        one.ch[0] = c;
        lookups.push_back(one);
        lookupLayers.push_back(name);
        lookupCounts.push_back(1);
        return {int(lookups.size() - 1), 0};
    }

    /// Shades the surface point p seen along d, dist meters away.
    glm::vec3 surface(const glm::vec3& d, float dist, const Point& p) const {
        const ShotLook& L = *look;
        const glm::vec3& n = p.n;
        const glm::vec2& uv = p.uv;
        const glm::vec3 view = -d;
        const float facing = std::min(1.0f, std::max(0.0f, glm::dot(n, view)));

        glm::vec3 out;
        float band;
        if (!L.underwater) {
            band = quantize(std::max(0.0f, glm::dot(n, sun)), L.celBands);
            out = mix3(L.waterDeep, L.waterShallow * sunTint, band);
            const float g = 1.0f - facing, g2 = g * g;
            const float f5 = g2 * g2 * g;
            float fres = 0.02f + 0.98f * f5;
            if (L.celBands > 0)
                fres = float(floorInt(fres * float(L.celBands))) / float(L.celBands);
            const glm::vec3 refl = glm::reflect(d, n);
            if (fres > 0.0f) out = mix3(out, sky(refl, false), fres);
            if (L.glintStrength > 0.0f && glm::dot(refl, sun) >= glintCos)
                out += sunTint * L.glintStrength;
        } else {
            // From below: the sky through Snell's window, the deep beyond it.
            band = quantize(std::max(0.0f, -glm::dot(n, sun)), L.celBands);
            const glm::vec3 t = glm::refract(d, n, kWaterIor);
            if (glm::dot(t, t) > 0.0f)
                out = sky(glm::normalize(t), true) * kSnellWindow;
            else
                out = L.waterDeep;
        }
        float f = 0.0f;
        for (int k = 0; k < foamCount; ++k) f = std::max(f, p.looked[k].x);
        f = std::min(1.0f, f);
        if (f > 0.0f) {
            const glm::vec3 lit = L.foamColor * mix3(glm::vec3(kFoamShadow), sunTint, band);
            out = mix3(out, lit, f);
        }
        if (color) {
            const glm::vec4 c = color.sample(uv, 4);
            const float a = std::min(1.0f, std::max(0.0f, c.w));
            out = mix3(out, glm::vec3(c), a);
        }
        return distanceFade(out, d, dist);
    }

    /// The haze (above water) or the fog (underwater) over `dist` meters along d.
    glm::vec3 distanceFade(const glm::vec3& out, const glm::vec3& d, float dist) const {
        const ShotLook& L = *look;
        if (!L.underwater) {
            if (L.hazeDistance > 0.0f) {
                const float h = 1.0f - std::exp(-dist / L.hazeDistance);
                return mix3(out, L.skyHorizon, h);
            }
            return out;
        }
        const float vis = std::max(1e-6f, L.underwaterVisibility);
        return mix3(out, fog(d), 1.0f - std::exp(-dist / vis));
    }

    /// Shades a prop's face (flat normal n, world): its colour under the sun's cel bands, the
    /// darkest band kPropShadow of it, faded by distance like the water.
    glm::vec3 prop(const glm::vec3& d, float dist, glm::vec3 n, const glm::vec3& color,
                   const glm::vec3& at) const {
        if (glm::dot(n, d) > 0.0f) n = -n;  // two-sided
        const float band = quantize(std::max(0.0f, glm::dot(n, sun)), look->celBands);
        glm::vec3 out = color * mix3(glm::vec3(kPropShadow), sunTint, band);
        if (propLight && n.y > 0.0f) {
            const glm::vec2 st = glm::vec2(at.x, at.z) * look->propLightScale + look->propLightOffset;
            out += look->propLightColor * (propLight.sample(st, 1).x * n.y);
        }
        return distanceFade(out, d, dist);
    }
};

void computeNormals(const SurfaceMesh& m, std::vector<glm::vec3>& out) {
    out.assign(m.points.size(), glm::vec3(0.0f));
    for (int j = 0; j + 1 < m.nv; ++j)
        for (int i = 0; i + 1 < m.nu; ++i) {
            const int a = j * m.nu + i, b = a + 1, c = a + m.nu + 1, d = a + m.nu;
            const glm::vec3 n1 = glm::cross(m.points[c] - m.points[a], m.points[b] - m.points[a]);
            const glm::vec3 n2 = glm::cross(m.points[d] - m.points[a], m.points[c] - m.points[a]);
            out[a] += n1 + n2;
            out[b] += n1;
            out[c] += n1 + n2;
            out[d] += n2;
        }
    for (glm::vec3& n : out) {
        const float l = glm::length(n);
        n = l > 0.0f ? n / l : glm::vec3(0.0f, 1.0f, 0.0f);
        if (n.y < 0.0f) n = -n;  // the grid may run either way round; normals point up
    }
}

struct Projection {
    double f;   ///< focal length in samples
    double cx;  ///< principal point, samples
    double cy;
    int sw, sh;  ///< supersampled image size
    double nearZ, farZ;
};

/// A projected vertex: screen position in samples and 1 / view depth (valid when in front of
/// the near plane), with the sample columns and rows its position bounds.
/// Most triangles of far water lie between sample centres. Their box test needs only these
/// integers: ceil and floor are monotone, so the min / max over a triangle's corners of
/// (ceil / floor of each corner) equals the ceil / floor of the corners' min / max coordinate,
/// the triangle's exact sample box.
struct ProjVert {
    double x, y, iw;
    int cx, fx, cy, fy;  ///< ceil / floor of x − 0.5 and y − 0.5 (clamped just outside the image)
    bool front;   ///< z <= -near
    bool far;     ///< z < -far
    bool finite;  ///< x and y are finite (cx … fy are 0 otherwise)
};

/// Sets v's sample bounds from v.x, v.y (which must be final).
inline void sampleBounds(ProjVert& v, const Projection& P) {
    v.finite = std::isfinite(v.x) && std::isfinite(v.y);
    if (!v.finite) {
        v.cx = v.fx = v.cy = v.fy = 0;
        return;
    }
    // Clamped to just outside the image, so that the casts cannot overflow.
    const double x = std::min(double(P.sw) + 1.0, std::max(-1.0, v.x)) - 0.5;
    const double y = std::min(double(P.sh) + 1.0, std::max(-1.0, v.y)) - 0.5;
    v.cx = ceilInt(x);
    v.fx = floorInt(x);
    v.cy = ceilInt(y);
    v.fy = floorInt(y);
}

/// Projects p into v in place: the set-up writes a chunk's rows of vertices this way, since
/// building each on the stack and copying it stalled on the copy (a third of the loop's time).
inline void projectTo(ProjVert& v, const glm::dvec3& p, const Projection& P) {
    v.front = p.z <= -P.nearZ;
    v.far = p.z < -P.farZ;
    v.iw = v.front ? 1.0 / -p.z : 0.0;
    v.x = P.cx + P.f * p.x * v.iw;
    v.y = P.cy - P.f * p.y * v.iw;
    sampleBounds(v, P);
}

inline ProjVert project(const glm::dvec3& p, const Projection& P) {
    ProjVert v;
    projectTo(v, p, P);
    return v;
}

/// The inclusive sample box of the corners `v` (n of them), clamped to the image; empty (x0 > x1
/// or y0 > y1) when it holds no sample centre.
struct SampleBox {
    int x0, x1, y0, y1;
    bool empty() const { return x0 > x1 || y0 > y1; }
};
inline SampleBox sampleBox(const ProjVert* const* v, int n, const Projection& P) {
    SampleBox b{v[0]->cx, v[0]->fx, v[0]->cy, v[0]->fy};
    for (int k = 1; k < n; ++k) {
        b.x0 = std::min(b.x0, v[k]->cx);
        b.x1 = std::max(b.x1, v[k]->fx);
        b.y0 = std::min(b.y0, v[k]->cy);
        b.y1 = std::max(b.y1, v[k]->fy);
    }
    b.x0 = std::max(0, b.x0);
    b.x1 = std::min(P.sw - 1, b.x1);
    b.y0 = std::max(0, b.y0);
    b.y1 = std::min(P.sh - 1, b.y1);
    return b;
}

/// The triangle's three barycentric planes with the reciprocals of their x slopes: what the
/// coverage of a sample row needs. Set-up and rasterisation both build it from the same stored
/// planes, so they agree on every sample.
struct RowPlanes {
    double lam[3][3];
    double rcpA[3];
};

inline RowPlanes rowPlanes(const ScreenTri& t) {
    RowPlanes p;
    barycentricPlanes(t, p.lam);
    for (int k = 0; k < 3; ++k) p.rcpA[k] = p.lam[k][0] != 0.0 ? 1.0 / p.lam[k][0] : 0.0;
    return p;
}

/// The samples [sx0, sx1] of row y within columns [x0, x1] where all three barycentrics are
/// >= 0; false when there are none.
inline bool rowSpan(const RowPlanes& p, int y, int x0, int x1, int& sx0, int& sx1) {
    const double py = double(y) + 0.5;
    double lo = double(x0) + 0.5, hi = double(x1) + 0.5;
    for (int k = 0; k < 3; ++k) {
        const double a = p.lam[k][0];
        const double r = p.lam[k][1] * py + p.lam[k][2];
        if (a > 0.0) {
            lo = std::max(lo, -r * p.rcpA[k]);
        } else if (a < 0.0) {
            hi = std::min(hi, -r * p.rcpA[k]);
        } else if (r < 0.0) {
            return false;
        }
    }
    if (!(lo <= hi)) return false;
    sx0 = std::max(x0, ceilInt(lo - 0.5));
    sx1 = std::min(x1, floorInt(hi - 0.5));
    return sx0 <= sx1;
}

/// Far water makes most triangles smaller than a sample: their boxes hold a few sample centres
/// and often none inside the triangle. Set-up scans the rows of boxes up to this many rows tall
/// (a few rowSpan() calls), drops a triangle that covers no sample and shrinks the box of one
/// that does to the samples it covers, so that it is neither stored nor binned for nothing.
constexpr int kScanRows = 4;

/// Shrinks t's box to the samples t covers (exactly those rasterise() would write); false when
/// it covers none.
bool coveredBox(ScreenTri& t) {
    const RowPlanes planes = rowPlanes(t);
    int x0 = t.x1 + 1, x1 = t.x0 - 1, y0 = t.y1 + 1, y1 = t.y0 - 1;
    for (int y = t.y0; y <= t.y1; ++y) {
        int sx0, sx1;
        if (!rowSpan(planes, y, t.x0, t.x1, sx0, sx1)) continue;
        x0 = std::min(x0, sx0);
        x1 = std::max(x1, sx1);
        y0 = std::min(y0, y);
        y1 = y;
    }
    if (y0 > y1) return false;
    t.x0 = x0;
    t.x1 = x1;
    t.y0 = y0;
    t.y1 = y1;
    return true;
}

/// Appends one projected triangle (vertices in front of the near plane) with the source
/// barycentrics of its corners, and the bins it touches.
void emitTriangle(const ProjVert* v[3], const glm::dvec3* bary[3], const std::uint32_t tri[3],
                  std::uint32_t source, const Projection& P, int binSide, int binsX, Chunk& out) {
    if (!(v[0]->finite && v[1]->finite && v[2]->finite)) return;
    const SampleBox box = sampleBox(v, 3, P);  // samples sit at integer + 0.5
    if (box.empty()) return;  // off screen, or between sample centres
    const int x0 = box.x0, x1 = box.x1, y0 = box.y0, y1 = box.y1;
    const double det = (v[1]->y - v[2]->y) * (v[0]->x - v[2]->x) +
                       (v[2]->x - v[1]->x) * (v[0]->y - v[2]->y);
    if (!(std::abs(det) > 1e-12)) return;  // degenerate
    ScreenTri st;
    const double a0 = (v[1]->y - v[2]->y) / det, b0 = (v[2]->x - v[1]->x) / det;
    const double a1 = (v[2]->y - v[0]->y) / det, b1 = (v[0]->x - v[2]->x) / det;
    const double c0 = -(a0 * v[2]->x + b0 * v[2]->y);
    const double c1 = -(a1 * v[2]->x + b1 * v[2]->y);
    const double lam[3][3] = {{a0, b0, c0}, {a1, b1, c1}, {-a0 - a1, -b0 - b1, 1.0 - c0 - c1}};
    for (int k = 0; k < 2; ++k)
        for (int c = 0; c < 3; ++c) st.lam[k][c] = lam[k][c];
    st.x0 = x0;
    st.x1 = x1;
    st.y0 = y0;
    st.y1 = y1;
    if (y1 - y0 < kScanRows && !coveredBox(st)) return;  // covers no sample centre
    for (int c = 0; c < 3; ++c) {
        st.iw[c] = lam[0][c] * v[0]->iw + lam[1][c] * v[1]->iw + lam[2][c] * v[2]->iw;
        for (int j = 0; j < 2; ++j)
            st.bw[j][c] = lam[0][c] * v[0]->iw * (*bary[0])[j] +
                          lam[1][c] * v[1]->iw * (*bary[1])[j] +
                          lam[2][c] * v[2]->iw * (*bary[2])[j];
    }
    st.v[0] = tri[0];
    st.v[1] = tri[1];
    st.v[2] = tri[2];
    st.source = source;
    const std::uint32_t local = std::uint32_t(out.tris.size());
    out.tris.push_back(st);
    for (int by = st.y0 / binSide; by <= st.y1 / binSide; ++by)
        for (int bx = st.x0 / binSide; bx <= st.x1 / binSide; ++bx)
            out.refs.push_back({std::uint32_t(by * binsX + bx), local});
}

const glm::dvec3 kCorner[3] = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}};

/// Sets up one mesh triangle (vertex indices `tri`): pv are its projected vertices, pc its
/// camera-space positions
/// (used only when it crosses the near plane, which is then clipped, never dropped).
void setupTriangle(const ProjVert pv[3], const glm::dvec3 pc[3], const std::uint32_t tri[3],
                   std::uint32_t source, const Projection& P, int binSide, int binsX, Chunk& out) {
    if (pv[0].far && pv[1].far && pv[2].far) return;
    if (!pv[0].front && !pv[1].front && !pv[2].front) return;
    if (pv[0].front && pv[1].front && pv[2].front) {
        const ProjVert* v[3] = {&pv[0], &pv[1], &pv[2]};
        const glm::dvec3* b[3] = {&kCorner[0], &kCorner[1], &kCorner[2]};
        emitTriangle(v, b, tri, source, P, binSide, binsX, out);
        return;
    }
    // Sutherland–Hodgman against z = -near (inside: z <= -near): a triangle or a quad.
    const double zn = -P.nearZ;
    ProjVert poly[4];
    glm::dvec3 bary[4];
    int count = 0;
    for (int k = 0; k < 3; ++k) {
        const int k1 = (k + 1) % 3;
        const bool ia = pv[k].front, ib = pv[k1].front;
        if (ia) {
            poly[count] = pv[k];
            bary[count++] = kCorner[k];
        }
        if (ia != ib) {
            const double t = (zn - pc[k].z) / (pc[k1].z - pc[k].z);
            glm::dvec3 c = pc[k] + (pc[k1] - pc[k]) * t;
            c.z = zn;
            poly[count] = project(c, P);
            poly[count].front = true;
            poly[count].iw = 1.0 / P.nearZ;
            bary[count++] = kCorner[k] + (kCorner[k1] - kCorner[k]) * t;
        }
    }
    for (int fan = 1; fan + 1 < count; ++fan) {
        const ProjVert* v[3] = {&poly[0], &poly[fan], &poly[fan + 1]};
        const glm::dvec3* b[3] = {&bary[0], &bary[fan], &bary[fan + 1]};
        emitTriangle(v, b, tri, source, P, binSide, binsX, out);
    }
}

constexpr std::uint32_t kNoOwner = 0xffffffffu;
constexpr std::uint32_t kPrefetch = 4;  ///< triangles a bin task fetches ahead of rasterise()
constexpr std::size_t kCacheLine = 64;  ///< bytes (x86-64)

/// Rasterises `t` (number `id` of the bin's list) into a bin's local buffers (origin ox, oy;
/// side n samples).
void rasterise(const ScreenTri& t, std::uint32_t id, int ox, int oy, int n, float nearIw,
               float farIw, float* depth, std::uint32_t* owner) {
    const int x0 = std::max(t.x0, ox), x1 = std::min(t.x1, ox + n - 1);
    const int y0 = std::max(t.y0, oy), y1 = std::min(t.y1, oy + n - 1);
    const RowPlanes planes = rowPlanes(t);
    for (int y = y0; y <= y1; ++y) {
        int sx0, sx1;
        if (!rowSpan(planes, y, x0, x1, sx0, sx1)) continue;
        const double py = double(y) + 0.5;
        float* drow = depth + std::size_t(y - oy) * std::size_t(n) - ox;
        std::uint32_t* orow = owner + std::size_t(y - oy) * std::size_t(n) - ox;
        const double iwRow = t.iw[1] * py + t.iw[2];
        for (int x = sx0; x <= sx1; ++x) {
            const float iw = float(t.iw[0] * (double(x) + 0.5) + iwRow);
            if (!(iw <= nearIw) || iw < farIw) continue;  // outside the clipping range
            if (iw > drow[x]) {  // nearer wins; a tie keeps the earlier triangle
                drow[x] = iw;
                orow[x] = id;
            }
        }
    }
}

constexpr int kBlockQuads = 16;  ///< culling block side, in quads

/// World-space bounds of the mesh's blocks of kBlockQuads² quads (vertices on block edges
/// belong to both neighbours).
struct BlockGrid {
    int nbu = 0, nbv = 0;
    std::vector<glm::dvec3> lo, hi;  ///< per block, row-major
};

BlockGrid blockBoxes(const SurfaceMesh& m) {
    BlockGrid g;
    g.nbu = (m.nu - 1 + kBlockQuads - 1) / kBlockQuads;
    g.nbv = (m.nv - 1 + kBlockQuads - 1) / kBlockQuads;
    const std::size_t n = std::size_t(g.nbu) * std::size_t(g.nbv);
    g.lo.assign(n, glm::dvec3(std::numeric_limits<double>::max()));
    g.hi.assign(n, glm::dvec3(-std::numeric_limits<double>::max()));
    tbb::parallel_for(0, g.nbv, [&](int bj) {
        const int j0 = bj * kBlockQuads, j1 = std::min(m.nv - 1, j0 + kBlockQuads);
        for (int bi = 0; bi < g.nbu; ++bi) {
            const int i0 = bi * kBlockQuads, i1 = std::min(m.nu - 1, i0 + kBlockQuads);
            glm::vec3 lo(std::numeric_limits<float>::max()), hi(-std::numeric_limits<float>::max());
            for (int j = j0; j <= j1; ++j)
                for (int i = i0; i <= i1; ++i) {
                    const glm::vec3& p = m.points[std::size_t(j) * std::size_t(m.nu) + i];
                    lo = glm::min(lo, p);
                    hi = glm::max(hi, p);
                }
            g.lo[std::size_t(bj) * g.nbu + bi] = glm::dvec3(lo);
            g.hi[std::size_t(bj) * g.nbu + bi] = glm::dvec3(hi);
        }
    });
    return g;
}

/// Conservative: false only if the box [lo, hi] (world) lies wholly behind the near plane,
/// beyond the far plane or outside one side plane of the view (with a margin of a few samples).
bool boxInFrustum(const glm::dvec3& lo, const glm::dvec3& hi, const glm::dvec3& eye,
                  const glm::dmat3& viewRot, const Projection& P) {
    // Side planes through the eye, widened by 4 samples each way; every test also keeps a
    // margin m well above float rounding of the camera-space vertices.
    const double right = (double(P.sw) - P.cx + 4.0) / P.f, left = (P.cx + 4.0) / P.f;
    const double top = (P.cy + 4.0) / P.f, bottom = (double(P.sh) - P.cy + 4.0) / P.f;
    bool behind = true, far = true, r = true, l = true, t = true, d = true;
    for (int c = 0; c < 8; ++c) {
        const glm::dvec3 w((c & 1) ? hi.x : lo.x, (c & 2) ? hi.y : lo.y, (c & 4) ? hi.z : lo.z);
        const glm::dvec3 p = viewRot * (w - eye);
        const double m =
            1e-5 * (1.0 + std::max({std::abs(p.x), std::abs(p.y), std::abs(p.z)}));
        behind = behind && p.z > -P.nearZ + m;
        far = far && p.z < -P.farZ - m;
        r = r && p.x + right * p.z > m;
        l = l && -p.x + left * p.z > m;
        t = t && p.y + top * p.z > m;
        d = d && -p.y + bottom * p.z > m;
    }
    return !(behind || far || r || l || t || d);
}

/// Level of detail of the tiled copies: grid steps (powers of two up to kBlockQuads) along i
/// for each column band (copy column a, block column bi) and along j for each row band (copy
/// row b, block row bj). Because a step is shared by a whole band, the two sides of every block
/// or copy edge use the same vertices there, so coarse and fine parts meet without cracks.
struct Lod {
    std::vector<int> stepU;  ///< [a · nbu + bi]
    std::vector<int> stepV;  ///< [b · nbv + bj]
};

/// The largest step (power of two <= kBlockQuads) along one grid axis at which, from each
/// corner of the block [i0, i1] × [j0, j1], the edge to the vertex `step` further in projects
/// to at most `limit` samples; 1 if a corner or its neighbour is not in front of the camera.
int blockStep(const std::vector<glm::vec3>& camPts, int nu, const glm::dvec3& off, int i0,
              int i1, int j0, int j1, bool alongI, const Projection& P, double limit) {
    auto at = [&](int i, int j) {
        return glm::dvec3(camPts[std::size_t(j) * std::size_t(nu) + std::size_t(i)]) + off;
    };
    int best = 1;
    for (int s = 2; s <= kBlockQuads; s *= 2) {
        bool ok = true;
        for (int c = 0; c < 4 && ok; ++c) {
            const int i = (c & 1) ? i1 : i0, j = (c & 2) ? j1 : j0;
            int in = i, jn = j;
            if (alongI)
                in = i == i0 ? std::min(i1, i0 + s) : std::max(i0, i1 - s);
            else
                jn = j == j0 ? std::min(j1, j0 + s) : std::max(j0, j1 - s);
            const ProjVert a = project(at(i, j), P), b = project(at(in, jn), P);
            if (!a.front || !b.front) return 1;
            const double dx = a.x - b.x, dy = a.y - b.y;
            ok = dx * dx + dy * dy <= limit * limit;
        }
        if (!ok) break;
        best = s;
    }
    return best;
}

Lod levelOfDetail(const SurfaceMesh& mesh, const BlockGrid& blocks,
                  const std::vector<glm::vec3>& camPts, const std::vector<glm::dvec3>& copies,
                  const std::vector<glm::dvec3>& offsets, const glm::dvec3& eye,
                  const std::vector<glm::ivec2>& cells, const std::vector<std::uint8_t>& visible,
                  int nCells, const Projection& P, double limit) {
    Lod lod;
    const bool on = limit > 0.0;
    lod.stepU.assign(std::size_t(nCells) * blocks.nbu, on ? kBlockQuads : 1);
    lod.stepV.assign(std::size_t(nCells) * blocks.nbv, on ? kBlockQuads : 1);
    if (!on) return lod;
    const std::size_t nBlocks = std::size_t(blocks.nbu) * std::size_t(blocks.nbv);
    for (std::size_t copy = 0; copy < copies.size(); ++copy)
        for (int bj = 0; bj < blocks.nbv; ++bj)
            for (int bi = 0; bi < blocks.nbu; ++bi) {
                const std::size_t b = std::size_t(bj) * blocks.nbu + bi;
                if (!visible[copy * nBlocks + b]) continue;
                const int i0 = bi * kBlockQuads, i1 = std::min(mesh.nu - 1, i0 + kBlockQuads);
                const int j0 = bj * kBlockQuads, j1 = std::min(mesh.nv - 1, j0 + kBlockQuads);
                // A block the camera stands over (or next to) keeps full detail.
                const glm::dvec3 lo = blocks.lo[b] + offsets[copy];
                const glm::dvec3 hi = blocks.hi[b] + offsets[copy];
                const glm::dvec3 gap = glm::max(glm::dvec3(0.0), glm::max(lo - eye, eye - hi));
                const bool nearEye = glm::dot(gap, gap) <= glm::dot(hi - lo, hi - lo) * 4.0;
                int& su = lod.stepU[std::size_t(cells[copy].x) * blocks.nbu + bi];
                int& sv = lod.stepV[std::size_t(cells[copy].y) * blocks.nbv + bj];
                if (nearEye) su = sv = 1;
                if (su > 1)
                    su = std::min(su, blockStep(camPts, mesh.nu, copies[copy], i0, i1, j0, j1,
                                                true, P, limit));
                if (sv > 1)
                    sv = std::min(sv, blockStep(camPts, mesh.nu, copies[copy], i0, i1, j0, j1,
                                                false, P, limit));
            }
    return lod;
}

/// The props' triangles in world space, with what their shading and AOVs need: every prop
/// with a mesh, in data.props order, each mesh's triangles in its order.
struct PropScene {
    std::vector<glm::dvec3> world;   ///< vertices, world
    std::vector<glm::dvec3> before;  ///< the same vertices at frame − 1 (motion only)
    std::vector<glm::dvec3> after;   ///< at frame + 1
    std::vector<std::uint32_t> tris;  ///< 3 per triangle, into `world`
    std::vector<glm::vec3> normal;    ///< per triangle, world, unit
    std::vector<glm::vec3> color;     ///< per triangle
    std::vector<std::uint32_t> prop;  ///< per triangle, its index in data.props
    bool empty() const { return tris.empty(); }
};

glm::dvec3 applyXform(const Xform& x, const glm::dmat3& r, const glm::vec3& p) {
    return x.translate + r * glm::dvec3(p);
}

PropScene propScene(const FrameData& data, const ShotMotion* motion) {
    PropScene s;
    for (std::size_t k = 0; k < data.props.size(); ++k) {
        const Prop& prop = data.props[k];
        if (!prop.mesh || prop.mesh->triangles.empty()) continue;
        const AssetMesh& m = *prop.mesh;
        const std::uint32_t base = std::uint32_t(s.world.size());
        const glm::dmat3 r = rotationXYZ(prop.xform.rotateXYZ);
        for (const glm::vec3& p : m.points) s.world.push_back(applyXform(prop.xform, r, p));
        if (motion) {
            auto at = [&](const ScenePose& pose, std::vector<glm::dvec3>& out) {
                const Xform& x = k < pose.props.size() ? pose.props[k] : prop.xform;
                const glm::dmat3 rx = rotationXYZ(x.rotateXYZ);
                for (const glm::vec3& p : m.points) out.push_back(applyXform(x, rx, p));
            };
            at(motion->before, s.before);
            at(motion->after, s.after);
        }
        const std::size_t nt = m.triangles.size() / 3;
        for (std::size_t t = 0; t < nt; ++t) {
            const std::uint32_t* v = &m.triangles[3 * t];
            if (v[0] >= m.points.size() || v[1] >= m.points.size() || v[2] >= m.points.size())
                continue;
            for (int c = 0; c < 3; ++c) s.tris.push_back(base + v[c]);
            const glm::dvec3 a = s.world[base + v[0]], b = s.world[base + v[1]],
                             c = s.world[base + v[2]];
            const glm::dvec3 n = glm::cross(b - a, c - a);
            const double len = glm::length(n);
            s.normal.emplace_back(len > 0.0 ? glm::vec3(n / len) : glm::vec3(0.0f, 1.0f, 0.0f));
            s.color.push_back(t < m.colors.size() ? m.colors[t] : glm::vec3(0.18f));
            s.prop.push_back(std::uint32_t(k));
        }
    }
    return s;
}

glm::dvec3 interpolateProp(const PropScene& s, const std::uint32_t v[3], const glm::vec3& b) {
    return s.world[v[0]] * double(b.x) + s.world[v[1]] * double(b.y) + s.world[v[2]] * double(b.z);
}

/// Sets up the props' triangles into `out` (after every surface chunk: a depth tie keeps the
/// water).
void setupProps(const PropScene& props, const glm::dvec3& eye, const glm::dmat3& viewRot,
                const Projection& P, int binSide, int binsX, Chunk& out) {
    std::vector<glm::dvec3> cam(props.world.size());
    std::vector<ProjVert> proj(props.world.size());
    for (std::size_t i = 0; i < cam.size(); ++i) {
        cam[i] = viewRot * (props.world[i] - eye);
        projectTo(proj[i], cam[i], P);
    }
    for (std::size_t t = 0; t * 3 < props.tris.size(); ++t) {
        const std::uint32_t v[3] = {props.tris[3 * t], props.tris[3 * t + 1], props.tris[3 * t + 2]};
        const ProjVert pv[3] = {proj[v[0]], proj[v[1]], proj[v[2]]};
        const glm::dvec3 pc[3] = {cam[v[0]], cam[v[1]], cam[v[2]]};
        setupTriangle(pv, pc, v, kPropSource | std::uint32_t(t), P, binSide, binsX, out);
    }
}

/// A sampler of channel `channel` of the surface layer `name` (none when either is missing).
Sampler channelSampler(const FrameData& data, const std::string& name, const std::string& channel) {
    Sampler s = foamSampler(data, name);
    if (s.image) {
        const int c = s.image->channelIndex(channel);
        if (c < 0) return Sampler{};
        s.ch[0] = c;
    }
    return s;
}

/// The AOV fragments of the shot renderer's surfaces, props and sky (aov.h), from the shading
/// points of the beauty (the bin task hands over what it computed for the colour).
class ShotFragments {
public:
    ShotFragments(const FrameData& data, const ShotLook& look, const AovLayout& layout,
                  const ShotMotion* motion, const RenderSettings& settings,
                  const PropScene& props, const std::vector<glm::dvec3>& copyOffsets,
                  Shader& sh)
        : mData(data), mLayout(layout), mProps(props), mOffsets(copyOffsets), mShader(sh),
          mBefore(motion ? motion->before.camera : data.camera, settings.width, settings.height),
          mAfter(motion ? motion->after.camera : data.camera, settings.width, settings.height),
          mDt(motion ? motion->dt : 1.0 / (settings.fps > 0.0 ? settings.fps : 24.0)),
          mSky(skyIndex(data)) {
        if (!layout.any()) return;
        const std::vector<std::string> objects = shotObjects(data);
        readMattes(data, layout, objects, sh);
        if (!look.objectLayer.empty()) {
            mSplit = sh.lookup(data, look.objectLayer, look.objectChannel);
            mSplitObject = matteObjects({{"", look.object, "", "", false}}, objects)[0];
        }
        const SurfaceMesh& mesh = data.surface;
        mVelocities = mesh.velocities.size() == mesh.points.size() ? mesh.velocities.data() : nullptr;
        mAccelerations =
            mesh.accelerations.size() == mesh.points.size() ? mesh.accelerations.data() : nullptr;
    }

    /// What no surface covers along d, seen at pixel `now` (x right, y down).
    void sky(const glm::vec3& d, const glm::dvec2& now, AovFragment& f, float* mattes) const {
        f.object = mSky;
        if (mLayout.wantsMotion()) {
            glm::dvec2 then;
            f.forward = pixelMotion(now, then, mAfter.projectDirection(glm::dvec3(d), then));
            f.backward = pixelMotion(now, then, mBefore.projectDirection(glm::dvec3(d), then));
        }
        mattesOf(f.object, nullptr, mattes);
    }

    /// Prop triangle t (PropScene) at barycentrics b of its vertices v, at world point `at`,
    /// seen along d at view depth `depth`, at pixel `now`.
    void prop(std::uint32_t t, const std::uint32_t v[3], const glm::vec3& b, const glm::dvec3& at,
              const glm::vec3& d, float depth, const glm::dvec2& now, AovFragment& f,
              float* mattes) const {
        f.depth = depth;
        f.object = propIndex(mProps.prop[t]);
        f.normal = mProps.normal[t];
        if (glm::dot(f.normal, d) > 0.0f) f.normal = -f.normal;  // facing the camera, as shaded
        f.position = glm::vec3(at);
        if (mLayout.wantsMotion()) {
            const glm::dvec3 p(f.position);
            motionOf(now, mProps.before.empty() ? p : interpolate(mProps.before, v, b),
                     mProps.after.empty() ? p : interpolate(mProps.after, v, b), f);
        }
        mattesOf(f.object, nullptr, mattes);
    }

    /// The surface's triangle v of patch copy `copy` at barycentrics b, shaded as p, at view
    /// depth `depth`, at pixel `now`.
    void surface(const std::uint32_t v[3], std::uint32_t copy, const glm::vec3& b,
                 const Shader::Point& p, float depth, const glm::dvec2& now, AovFragment& f,
                 float* mattes) const {
        const SurfaceMesh& m = mData.surface;
        f.depth = depth;
        f.normal = p.n;
        const glm::dvec3 at = glm::dvec3(m.points[v[0]] * b.x + m.points[v[1]] * b.y +
                                         m.points[v[2]] * b.z) + mOffsets[copy];
        f.position = glm::vec3(at);
        if (mLayout.wantsMotion()) {
            // The mesh moves by its analytic velocities and accelerations over ± one frame.
            glm::dvec3 vel(0.0), acc(0.0);
            if (mVelocities)
                vel = glm::dvec3(mVelocities[v[0]] * b.x + mVelocities[v[1]] * b.y +
                                 mVelocities[v[2]] * b.z);
            if (mAccelerations)
                acc = glm::dvec3(mAccelerations[v[0]] * b.x + mAccelerations[v[1]] * b.y +
                                 mAccelerations[v[2]] * b.z);
            const glm::dvec3 bend = 0.5 * acc * mDt * mDt;
            motionOf(now, at - vel * mDt + bend, at + vel * mDt + bend, f);
        }
        f.object = 0;
        const Shader::Point* point = mShader.st ? &p : nullptr;
        if (point && mSplit.first >= 0 && p.looked[mSplit.first][mSplit.second] >= 0.5f)
            f.object = mSplitObject;
        mattesOf(f.object, point, mattes);
    }

private:
    /// The mattes of data.mattes as filled here: each element's object (its index in
    /// shotObjects(), or none) and where the surface point's lookups hold its mask.
    struct MatteSpec {
        std::uint32_t object = kNoObject;
        bool masked = false;
        bool invert = false;
        bool anySurface = false;
        int lookup = -1;  ///< Shader::lookups index (-1: layer or channel missing, the mask is 0)
        int component = 0;
    };

    void readMattes(const FrameData& data, const AovLayout& layout,
                    const std::vector<std::string>& objects, Shader& sh) {
        const std::vector<std::uint32_t> matteObject = matteObjects(data.mattes, objects);
        for (int k = 0; k < layout.mattes; ++k) {
            const MatteElement& e = data.mattes[std::size_t(k)];
            MatteSpec m;
            m.object = matteObject[std::size_t(k)];
            // No object, a mask: every fragment of the surface (the water and what an effect
            // merged into its render mesh, e.g. the longshore's beach).
            m.anySurface = e.object.empty() && !e.layer.empty();
            m.masked = !e.layer.empty();
            m.invert = e.invert;
            if (m.masked) std::tie(m.lookup, m.component) = sh.lookup(data, e.layer, e.channel);
            mMattes.push_back(m);
        }
        mByObject.resize(objects.size());
        for (std::size_t k = 0; k < mMattes.size(); ++k) {
            const MatteSpec& m = mMattes[k];
            if (m.object < objects.size()) mByObject[m.object].push_back(int(k));
            else if (m.anySurface) mAnySurface.push_back(int(k));
        }
    }

    static glm::dvec3 interpolate(const std::vector<glm::dvec3>& p, const std::uint32_t v[3],
                                  const glm::vec3& b) {
        return p[v[0]] * double(b.x) + p[v[1]] * double(b.y) + p[v[2]] * double(b.z);
    }

    /// The screen motion of a point seen at pixel `now` that is at `before` and `after` at frame
    /// ∓ 1 (world).
    void motionOf(const glm::dvec2& now, const glm::dvec3& before, const glm::dvec3& after,
                  AovFragment& f) const {
        glm::dvec2 then;
        f.forward = pixelMotion(now, then, mAfter.project(after, then));
        f.backward = pixelMotion(now, then, mBefore.project(before, then));
    }

    /// The matte values of a fragment of `object` (at: the surface point with its lookups,
    /// null for a prop or the sky): only the elements that can cover that object are looked at.
    void mattesOf(std::uint32_t object, const Shader::Point* at, float* out) const {
        std::fill(out, out + mMattes.size(), 0.0f);
        const std::vector<int>* lists[2] = {object < mByObject.size() ? &mByObject[object] : nullptr,
                                            at ? &mAnySurface : nullptr};
        for (const std::vector<int>* list : lists) {
            if (!list) continue;
            for (int k : *list) {
                const MatteSpec& m = mMattes[std::size_t(k)];
                float v = 1.0f;
                if (m.masked) {
                    const float mask = at && m.lookup >= 0
                                           ? std::min(1.0f, std::max(0.0f, at->looked[m.lookup][m.component]))
                                           : 0.0f;
                    v = m.invert ? 1.0f - mask : mask;
                }
                out[k] = v;
            }
        }
    }

    const FrameData& mData;
    const AovLayout& mLayout;
    const PropScene& mProps;
    const std::vector<glm::dvec3>& mOffsets;
    const Shader& mShader;
    PixelProjector mBefore, mAfter;
    double mDt;
    std::uint32_t mSky;
    std::vector<MatteSpec> mMattes;
    std::vector<std::vector<int>> mByObject;  ///< per object, the elements of that object
    std::vector<int> mAnySurface;              ///< the elements of every surface fragment
    std::pair<int, int> mSplit{-1, 0};  ///< the lookup of look.objectLayer's channel
    std::uint32_t mSplitObject = 0;
    const glm::vec3* mVelocities = nullptr;
    const glm::vec3* mAccelerations = nullptr;
};

/// Stage 4 of renderShot: one bin rasterised into a local z-buffer, its pixels shaded once per
/// distinct triangle (or every sample) and box-filtered, with their AOVs from the same points.
struct BinShading {
    const Projection& P;
    int ss, binSide, binsX;
    glm::ivec2 origin;  ///< the window's corner in the frame, pixels
    float nearIw, farIw;
    glm::vec3 rayX, rayY, rayZ;  ///< the camera's axes in world space (x, y and the view axis)
    double invF;                 ///< 1 / P.f
    const ShotLook& look;
    const Shader& sh;
    const PropScene& props;
    const ShotFragments& fragments;
    const AovLayout& layout;
    const std::vector<const ScreenTri*>& binList;
    const std::vector<std::size_t>& binStart;
    Image& img;

    /// A worker's buffers, cleared for every bin (so results do not depend on which thread ran
    /// which bin), and the fragment shadeAt() leaves for the AOVs.
    struct Scratch {
        explicit Scratch(const AovLayout& layout) : aovs(layout) {}
        std::vector<float> depth;
        std::vector<std::uint32_t> owner;
        std::vector<glm::vec4> looked;  ///< a surface point's layer lookups (Shader::point)
        PixelAovs aovs;
        AovFragment f;
        float mattes[kMaxMattes];
    };

    void bin(std::size_t bin, Scratch& s) const {
        const int bx = int(bin % std::size_t(binsX)), by = int(bin / std::size_t(binsX));
        const int ox = bx * binSide, oy = by * binSide;
        const std::size_t n2 = std::size_t(binSide) * std::size_t(binSide);
        s.depth.assign(n2, -std::numeric_limits<float>::infinity());
        s.owner.assign(n2, kNoOwner);
        s.looked.resize(sh.lookups.size());
        const ScreenTri* const* list = binList.data() + binStart[bin];
        const std::uint32_t listSize = std::uint32_t(binStart[bin + 1] - binStart[bin]);
        for (std::uint32_t k = 0; k < listSize; ++k) {
            // The list points into every chunk: fetch a triangle ahead, every cache line of it,
            // or each rasterise() starts with a cache miss.
            if (k + kPrefetch < listSize) {
                const char* ahead = reinterpret_cast<const char*>(list[k + kPrefetch]);
                for (std::size_t b = 0; b < sizeof(ScreenTri); b += kCacheLine)
                    __builtin_prefetch(ahead + b);
            }
            rasterise(*list[k], k, ox, oy, binSide, nearIw, farIw, s.depth.data(), s.owner.data());
        }
        const int px0 = ox / ss, py0 = oy / ss;
        const int px1 = std::min(img.width, px0 + kBinPixels);
        const int py1 = std::min(img.height, py0 + kBinPixels);
        for (int py = py0; py < py1; ++py)
            for (int px = px0; px < px1; ++px) pixel(px, py, ox, oy, list, s);
    }

    /// The view ray at sample-space point (fx, fy): unit direction and length of (u, w, -1).
    glm::vec3 rayAt(double fx, double fy, float& rayLen) const {
        const float u = float((fx - P.cx) * invF), w = float((P.cy - fy) * invF);
        const glm::vec3 ray = rayZ + rayX * u + rayY * w;  // camera (u, w, -1) in world
        rayLen = glm::length(ray);
        return ray * (1.0f / rayLen);
    }

    /// Perspective-correct barycentrics of triangle t at (fx, fy), and 1 / view depth.
    static glm::vec3 baryAt(const ScreenTri& t, double fx, double fy, double& rcp) {
        const double iw = t.iw[0] * fx + t.iw[1] * fy + t.iw[2];
        rcp = 1.0 / iw;
        double b0 = (t.bw[0][0] * fx + t.bw[0][1] * fy + t.bw[0][2]) * rcp;
        double b1 = (t.bw[1][0] * fx + t.bw[1][1] * fy + t.bw[1][2]) * rcp;
        b0 = std::min(1.0, std::max(0.0, b0));
        b1 = std::min(1.0 - b0, std::max(0.0, b1));
        return glm::vec3(float(b0), float(b1), float(1.0 - b0 - b1));
    }

    /// Shades at sample-space point (fx, fy) for the triangle `id` of the list (or the sky);
    /// with AOVs, s.f and s.mattes become the fragment there (aov.h), from the same values.
    glm::vec3 shadeAt(std::uint32_t id, double fx, double fy, const ScreenTri* const* list,
                      Scratch& s) const {
        const bool aovs = layout.any();
        if (aovs) s.f = AovFragment();
        float rayLen;
        const glm::vec3 d = rayAt(fx, fy, rayLen);
        // The frame's pixel the AOVs' motion starts from.
        const glm::dvec2 now(fx / ss + origin.x, fy / ss + origin.y);
        if (id == kNoOwner) {
            if (aovs) fragments.sky(d, now, s.f, s.mattes);
            return sh.miss(d);
        }
        const ScreenTri& t = *list[id];
        double rcp;
        const glm::vec3 bary = baryAt(t, fx, fy, rcp);
        const float dist = float(double(rayLen) * rcp);
        if (t.source & kPropSource) {
            const std::uint32_t k = t.source & ~kPropSource;
            const glm::dvec3 at = interpolateProp(props, t.v, bary);
            if (aovs) fragments.prop(k, t.v, bary, at, d, float(rcp), now, s.f, s.mattes);
            return sh.prop(d, dist, props.normal[k], props.color[k], glm::vec3(at));
        }
        const Shader::Point point = sh.point(d, t.v, bary, s.looked.data());
        if (aovs) fragments.surface(t.v, t.source, bary, point, float(rcp), now, s.f, s.mattes);
        return sh.surface(d, dist, point);
    }

    /// Output pixel (px, py) of the bin at sample (ox, oy): its colour, A and AOVs.
    void pixel(int px, int py, int ox, int oy, const ScreenTri* const* list, Scratch& s) const {
        const int perPixel = ss * ss;
        std::uint32_t ids[16];
        for (int sy = 0; sy < ss; ++sy)
            for (int sx = 0; sx < ss; ++sx)
                ids[sy * ss + sx] = s.owner[std::size_t(py * ss + sy - oy) * binSide +
                                            std::size_t(px * ss + sx - ox)];
        bool uniform = true;
        for (int k = 1; k < perPixel; ++k) uniform = uniform && ids[k] == ids[0];
        const bool aovs = layout.any();
        // The fragment shaded last, of the samples of `id` (weight `weight`), for the AOVs.
        auto addFragment = [&](std::uint32_t id, float weight) {
            if (id == kNoOwner && look.transparentSky) return;
            s.f.weight = weight;
            s.aovs.add(s.f, s.mattes);
        };
        float* out = &img.at(px, py, 0);
        glm::vec3 acc(0.0f);
        if (uniform && !look.shadePerSample) {
            const double fx = double(px * ss) + 0.5 * ss, fy = double(py * ss) + 0.5 * ss;
            acc = shadeAt(ids[0], fx, fy, list, s);
            if (aovs && ids[0] == kNoOwner && look.transparentSky) {
                s.aovs.clear();
                s.aovs.write(out);
            } else if (aovs) {
                s.aovs.writeWhole(s.f, s.mattes, out);
            }
        } else if (look.shadePerSample) {
            if (aovs) s.aovs.clear();
            for (int k = 0; k < perPixel; ++k) {
                const double fx = double(px * ss + k % ss) + 0.5;
                const double fy = double(py * ss + k / ss) + 0.5;
                acc += shadeAt(ids[k], fx, fy, list, s);
                if (aovs) addFragment(ids[k], 1.0f / float(perPixel));
            }
            acc /= float(perPixel);
            if (aovs) s.aovs.write(out);
        } else {
            // Once per distinct triangle (or sky) of the pixel, at the centroid of its samples,
            // weighted by their count.
            if (aovs) s.aovs.clear();
            bool done[16] = {};
            for (int k = 0; k < perPixel; ++k) {
                if (done[k]) continue;
                int count = 0;
                double cx = 0.0, cy = 0.0;
                for (int m = k; m < perPixel; ++m) {
                    if (done[m] || ids[m] != ids[k]) continue;
                    done[m] = true;
                    ++count;
                    cx += double(m % ss);
                    cy += double(m / ss);
                }
                const double fx = double(px * ss) + 0.5 + cx / count;
                const double fy = double(py * ss) + 0.5 + cy / count;
                acc += shadeAt(ids[k], fx, fy, list, s) * float(count);
                if (aovs) addFragment(ids[k], float(count) / float(perPixel));
            }
            acc /= float(perPixel);
            if (aovs) s.aovs.write(out);
        }
        out[0] = acc.x;
        out[1] = acc.y;
        out[2] = acc.z;
        int covered = perPixel;
        if (look.transparentSky)
            for (int k = 0; k < perPixel; ++k) covered -= ids[k] == kNoOwner ? 1 : 0;
        out[3] = look.transparentSky ? float(covered) / float(perPixel) : 1.0f;
    }
};

}  // namespace

glm::vec3 skyColor(const ShotLook& L, const SkySun& sun, const glm::vec3& d, bool withSun) {
    const float e = d.y > 0.0f ? std::sqrt(d.y) : 0.0f;
    glm::vec3 c = mix3(L.skyHorizon, L.skyZenith, e);
    if (withSun) {
        const float cs = glm::dot(d, sun.towards);
        if (L.sunDiscIntensity > 0.0f && cs >= sun.cosRadius) c += sun.tint * L.sunDiscIntensity;
        if (L.sunGlow > 0.0f && cs > kGlowCutoff) {
            const float ang = std::sqrt(std::max(0.0f, 2.0f * (1.0f - cs)));
            c += sun.tint * (L.sunGlow * std::exp(-ang / kGlowWidth));
        }
    }
    return c;
}

SkySun skySun(const DistantLight* sun) {
    SkySun s;
    if (!sun) {
        s.towards = kDefaultSun;
        s.cosRadius = std::cos(0.265f * glm::pi<float>() / 180.0f);
        return s;
    }
    s.towards = glm::normalize(glm::vec3(rotationXYZ(sun->xform.rotateXYZ) * glm::dvec3(0, 0, 1)));
    s.tint = sun->color * sun->intensity;
    const float radius = std::max(0.25f, 0.5f * sun->angle);
    s.cosRadius = std::cos(radius * glm::pi<float>() / 180.0f);
    return s;
}

Image skyEnvironment(const ShotLook& look, const SkySun& sun, int width) {
    const int w = std::max(2, width), h = w / 2;
    Image out(w, h, {"R", "G", "B"});
    const LatLongMap map(w, h);  // the layout of the caustics' dome (underwater.h)
    tbb::parallel_for(0, h, [&](int y) {
        const glm::dvec2 lat = map.row(y);
        float* px = &out.pixels[static_cast<std::size_t>(y) * w * 3];
        for (int x = 0; x < w; ++x, px += 3) {
            const glm::vec3 d(map.direction(x, lat));
            const glm::vec3 c = skyColor(look, sun, d, true);
            px[0] = c.r;
            px[1] = c.g;
            px[2] = c.b;
        }
    });
    return out;
}

TextureLayer skyDomeLayer(const ShotLook& look, const DistantLight* sun, int resolution) {
    TextureLayer layer;
    layer.name = "sky";
    layer.hasColor = true;
    layer.repeat = true;
    layer.image = skyEnvironment(look, skySun(sun), std::min(2 * std::max(1, resolution), 1024));
    return layer;
}

SkyLook skyDome(const ShotLook& look, const DistantLight* sun, int resolution,
                TextureLayer* layer) {
    SkyLook sky = skyDomeLook(look);
    if (layer) {
        *layer = skyDomeLayer(look, sun, resolution);
        sky.textureLayer = layer->name;
    }
    return sky;
}

glm::vec3 sunDirection(const FrameData& data) {
    return skySun(data.lights.empty() ? nullptr : &data.lights[0]).towards;
}

MaterialLook calmWaterLook(const ShotLook& look, const DistantLight* sun,
                           const std::string& foamLayer, const std::string& foamChannel) {
    const SkySun s = skySun(sun);
    const glm::vec3 towards = s.towards, tint = s.tint;
    // Shaded as surface() shades a fragment whose normal is +Y, before its Fresnel sky (the
    // material's specular reflects the dome instead).
    const float band = quantize(std::max(0.0f, towards.y), look.celBands);
    MaterialLook m;
    m.color = mix3(look.waterDeep, look.waterShallow * tint, band);
    m.overlayLayer = foamLayer;
    m.overlayChannel = foamChannel;
    m.overlayColor = look.foamColor * mix3(glm::vec3(kFoamShadow), tint, band);
    // GGX α = roughness², α ≈ tan of the half-vector's spread (half the glint's radius).
    const float halfGlint = 0.5f * std::max(0.0f, look.glintSize) * glm::pi<float>() / 180.0f;
    m.roughness = std::sqrt(std::tan(halfGlint));
    m.ior = kWaterIor;
    m.opacity = 1.0f;
    m.emissive = true;
    m.cel = celWaterShading(look);
    if (!foamLayer.empty()) m.cel.foamMasks = {{foamLayer, foamChannel}};
    return m;
}

CelShading celWaterShading(const ShotLook& look) {
    CelShading c;
    c.model = "water";
    c.waterDeep = look.waterDeep;
    c.waterShallow = look.waterShallow;
    c.foam = look.foamColor;
    c.skyZenith = look.skyZenith;
    c.skyHorizon = look.skyHorizon;
    c.bands = look.celBands;
    c.glintSize = look.glintSize;
    c.glintStrength = look.glintStrength;
    c.hazeDistance = look.hazeDistance;
    c.foamShadow = kFoamShadow;
    return c;
}

glm::vec3 premultipliedOverlayGain(const glm::vec3& base, const glm::vec3& target,
                                   const glm::vec3& layerColor) {
    glm::vec3 gain(0.0f);
    for (int c = 0; c < 3; ++c)
        if (layerColor[c] > 0.0f) gain[c] = (target[c] - base[c]) / layerColor[c];
    return gain;
}

SkyLook skyDomeLook(const ShotLook& look) {
    // sky() mixes by e = sqrt(d.y); over the hemisphere d.y is uniform in solid angle: E[e] = 2/3.
    return {mix3(look.skyHorizon, look.skyZenith, 2.0f / 3.0f), 1.0f};
}

ShotWindow clampedWindow(const RenderSettings& settings, const ShotWindow* window) {
    if (!window) return {0, 0, std::max(0, settings.width), std::max(0, settings.height)};
    ShotWindow w;
    w.x0 = std::clamp(window->x0, 0, std::max(0, settings.width));
    w.y0 = std::clamp(window->y0, 0, std::max(0, settings.height));
    w.width = std::clamp(window->x0 + window->width, w.x0, std::max(0, settings.width)) - w.x0;
    w.height = std::clamp(window->y0 + window->height, w.y0, std::max(0, settings.height)) - w.y0;
    return w;
}

ShotWindow propsWindow(const FrameData& data, const RenderSettings& settings) {
    const PixelProjector camera(data.camera, settings.width, settings.height);
    double x0 = std::numeric_limits<double>::max(), y0 = x0, x1 = -x0, y1 = -x0;
    for (const Prop& prop : data.props) {
        if (!prop.mesh || prop.mesh->triangles.empty()) continue;
        const glm::dmat3 r = rotationXYZ(prop.xform.rotateXYZ);
        for (const glm::vec3& p : prop.mesh->points) {
            glm::dvec2 at;
            if (!camera.project(applyXform(prop.xform, r, p), at))
                return clampedWindow(settings, nullptr);
            x0 = std::min(x0, at.x);
            y0 = std::min(y0, at.y);
            x1 = std::max(x1, at.x);
            y1 = std::max(y1, at.y);
        }
    }
    if (!(x0 <= x1 && y0 <= y1)) return ShotWindow{};
    // Limited to the frame before the casts; a pixel of margin each way.
    auto pixel = [](double v, int size) { return int(std::floor(std::clamp(v, -1.0, size + 1.0))); };
    const ShotWindow w{pixel(x0, settings.width) - 1, pixel(y0, settings.height) - 1, 0, 0};
    ShotWindow out = w;
    out.width = pixel(x1, settings.width) + 2 - w.x0;
    out.height = pixel(y1, settings.height) + 2 - w.y0;
    return clampedWindow(settings, &out);
}

Image renderShot(const FrameData& data, const RenderSettings& settings, const ShotLook& look,
                 const ShotMotion* motion) {
    Image img;
    renderShotInto(img, data, settings, look, motion);
    return img;
}

std::shared_ptr<void> keepShot(FrameData& data) {
    if (data.render.pixels.empty()) return nullptr;
    return std::make_shared<Image>(std::move(data.render));
}

Image& shotStorage(FrameData& data) {
    if (data.render.pixels.empty() && data.effectState) {
        data.render = std::move(*std::static_pointer_cast<Image>(data.effectState));
        data.effectState.reset();
    }
    return data.render;
}

void renderShotInto(Image& img, const FrameData& data, const RenderSettings& settings,
                    const ShotLook& look, const ShotMotion* motion, const ShotWindow* window) {
    // W × H: the image drawn, the window's part of the frame from (x0, y0) on.
    const ShotWindow part = clampedWindow(settings, window);
    const int W = part.width, H = part.height, x0 = part.x0, y0 = part.y0;
    if (W <= 0 || H <= 0) {
        img = Image(0, 0, {"R", "G", "B", "A"});
        return;
    }
    const Camera& cam = data.camera;
    if (!(cam.focalLength > 0.0f) || !(cam.horizontalAperture > 0.0f))
        throw std::invalid_argument("renderShot: focal length and horizontal aperture must be > 0");
    const SurfaceMesh& mesh = data.surface;
    const bool haveMesh = !mesh.empty();
    if (haveMesh && mesh.points.size() != std::size_t(mesh.nu) * std::size_t(mesh.nv))
        throw std::invalid_argument(
            "renderShot: surface has " + std::to_string(mesh.points.size()) +
            " points, expected nu*nv = " +
            std::to_string(std::size_t(mesh.nu) * std::size_t(mesh.nv)));

    const int ss = std::max(1, std::min(4, look.supersample));
    Projection P;
    P.sw = W * ss;
    P.sh = H * ss;
    // The frame's projection, its origin moved to the window's corner.
    P.f = double(cam.focalLength) / double(cam.horizontalAperture) * double(settings.width * ss);
    P.cx = 0.5 * double(settings.width * ss) - double(x0 * ss);
    P.cy = 0.5 * double(settings.height * ss) - double(y0 * ss);
    P.nearZ = cam.clippingRange.x > 0.0f ? double(cam.clippingRange.x) : kMinNear;
    P.farZ = std::max(P.nearZ, double(cam.clippingRange.y));
    const float nearIw = float(1.0 / P.nearZ) * 1.0001f;  // tolerate rounding at the near plane
    const float farIw = float(1.0 / P.farZ);

    const glm::dmat3 camRot = rotationXYZ(cam.xform.rotateXYZ);  // world from camera
    const glm::dmat3 viewRot = glm::transpose(camRot);           // camera from world
    const glm::dvec3 eye = cam.xform.translate;

    // Shader set-up.
    Shader sh;
    sh.look = &look;
    const SkySun sun = skySun(data.lights.empty() ? nullptr : &data.lights[0]);
    sh.sun = sun.towards;
    sh.sunTint = sun.tint;
    sh.sunCosRadius = sun.cosRadius;
    sh.glintCos = std::cos(std::max(0.0f, look.glintSize) * glm::pi<float>() / 180.0f);
    std::vector<glm::vec3> ownNormals;
    if (haveMesh) {
        if (mesh.normals.size() == mesh.points.size()) {
            sh.normals = mesh.normals.data();
        } else {
            computeNormals(mesh, ownNormals);
            sh.normals = ownNormals.data();
        }
        if (mesh.st.size() == mesh.points.size()) {
            sh.st = mesh.st.data();
            for (const std::string& name : look.foamLayers)
                if (Sampler f = foamSampler(data, name)) {
                    sh.lookups.push_back(f);
                    sh.lookupLayers.push_back(name);
                    sh.lookupCounts.push_back(1);
                    ++sh.foamCount;
                }
            sh.color = colorSampler(data, look.colorLayer);
        }
    }
    if (!look.propLightLayer.empty())
        sh.propLight = channelSampler(data, look.propLightLayer, look.propLightChannel);

    // 1. Vertices to camera space (relative to the eye in double, then float).
    const std::size_t nVerts = haveMesh ? mesh.points.size() : 0;
    std::vector<glm::vec3> camPts(nVerts);
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, nVerts, 4096),
                      [&](const tbb::blocked_range<std::size_t>& r) {
                          for (std::size_t k = r.begin(); k < r.end(); ++k)
                              camPts[k] = glm::vec3(viewRot * (glm::dvec3(mesh.points[k]) - eye));
                      });

    // Visible copies of the periodic patch, as camera-space offsets.
    std::vector<glm::dvec3> copies;      // camera space
    std::vector<glm::dvec3> copyOffsets;  // world space
    std::vector<glm::ivec2> copyCells;    // (a, b) + tileRepeat
    const int repeat = std::max(0, look.tileRepeat);
    if (haveMesh) {
        const int k = repeat;
        const glm::dvec2 period = surfacePeriod(mesh);
        const double lx = period.x, lz = period.y;
        glm::dvec3 lo(std::numeric_limits<double>::max());
        glm::dvec3 hi(-std::numeric_limits<double>::max());
        for (const glm::vec3& p : mesh.points) {
            lo = glm::min(lo, glm::dvec3(p));
            hi = glm::max(hi, glm::dvec3(p));
        }
        const double right = (double(P.sw) - P.cx) / P.f, left = P.cx / P.f;
        const double top = P.cy / P.f, bottom = (double(P.sh) - P.cy) / P.f;
        for (int b = -k; b <= k; ++b)
            for (int a = -k; a <= k; ++a) {
                const glm::dvec3 off(a * lx, 0.0, b * lz);
                // Cull the copy's box against the near, far and side planes of the frustum.
                bool behind = true, far = true, r = true, l = true, t = true, d = true;
                for (int c = 0; c < 8; ++c) {
                    const glm::dvec3 w((c & 1) ? hi.x : lo.x, (c & 2) ? hi.y : lo.y,
                                       (c & 4) ? hi.z : lo.z);
                    const glm::dvec3 p = viewRot * (w + off - eye);
                    behind = behind && p.z > -P.nearZ;
                    far = far && p.z < -P.farZ;
                    r = r && p.x + right * p.z > 0.0;
                    l = l && -p.x + left * p.z > 0.0;
                    t = t && p.y + top * p.z > 0.0;
                    d = d && -p.y + bottom * p.z > 0.0;
                }
                if (!(behind || far || r || l || t || d)) {
                    copies.push_back(viewRot * off);
                    copyOffsets.push_back(off);
                    copyCells.push_back(glm::ivec2(a + k, b + k));
                }
            }
    }

    // 2. Triangle set-up, copy by copy, one chunk per row of culling blocks. Blocks whose box
    //    lies wholly outside the frustum (or behind the near / beyond the far plane) are skipped:
    //    none of their triangles could cover a sample. The rest are drawn from every su-th
    //    column and sv-th row of the grid (level of detail, see levelOfDetail()).
    const int binSide = kBinPixels * ss;
    const int binsX = (P.sw + binSide - 1) / binSide, binsY = (P.sh + binSide - 1) / binSide;
    const std::size_t nBins = std::size_t(binsX) * std::size_t(binsY);
    const BlockGrid blocks = haveMesh ? blockBoxes(mesh) : BlockGrid{};
    const std::size_t nBlocks = std::size_t(blocks.nbu) * std::size_t(blocks.nbv);
    const std::size_t chunksPerCopy = std::size_t(blocks.nbv);
    const std::size_t nChunks = chunksPerCopy * copies.size();
    PooledChunks pooled(nChunks + 1);  // the last one holds the props
    std::vector<Chunk>& chunks = pooled.chunks;
    std::vector<std::uint8_t> blockVisible(nBlocks * copies.size());
    tbb::parallel_for(std::size_t(0), copies.size(), [&](std::size_t copy) {
        for (std::size_t b = 0; b < nBlocks; ++b)
            blockVisible[copy * nBlocks + b] =
                boxInFrustum(blocks.lo[b] + copyOffsets[copy], blocks.hi[b] + copyOffsets[copy],
                             eye, viewRot, P)
                    ? 1
                    : 0;
    });
    const Lod lod = haveMesh ? levelOfDetail(mesh, blocks, camPts, copies, copyOffsets, eye,
                                             copyCells, blockVisible, 2 * repeat + 1, P,
                                             double(look.lodPixels) * double(ss))
                             : Lod{};
    struct RowScratch {
        std::vector<ProjVert> proj;
    };
    tbb::enumerable_thread_specific<RowScratch> rowScratch;
    const int nu = mesh.nu;
    tbb::parallel_for(std::size_t(0), nChunks, [&](std::size_t chunkIndex) {
        const std::size_t copy = chunkIndex / chunksPerCopy;
        const int bj = int(chunkIndex % chunksPerCopy);
        Chunk& chunk = chunks[chunkIndex];
        const glm::dvec3 off = copies[copy];
        const std::uint8_t* vis =
            blockVisible.data() + copy * nBlocks + std::size_t(bj) * std::size_t(blocks.nbu);
        bool any = false;
        for (int bi = 0; bi < blocks.nbu; ++bi) any = any || vis[bi] != 0;
        if (!any) return;
        const int* stepU = lod.stepU.data() + std::size_t(copyCells[copy].x) * blocks.nbu;
        const int sv = lod.stepV[std::size_t(copyCells[copy].y) * blocks.nbv + bj];
        const int j0 = bj * kBlockQuads, j1 = std::min(mesh.nv - 1, j0 + kBlockQuads);
        const int rows = (j1 - j0 + sv - 1) / sv;  // quad rows; grid row r is min(j0+r·sv, j1)
        // Projected vertices of the rows used (only the columns used by visible blocks).
        std::vector<ProjVert>& proj = rowScratch.local().proj;
        proj.resize(std::size_t(rows + 1) * std::size_t(nu));
        for (int bi = 0; bi < blocks.nbu; ++bi) {
            if (!vis[bi]) continue;
            const int su = stepU[bi];
            const int i0 = bi * kBlockQuads, i1 = std::min(nu - 1, i0 + kBlockQuads);
            for (int r = 0; r <= rows; ++r) {
                const std::size_t row = std::size_t(std::min(j0 + r * sv, j1)) * std::size_t(nu);
                ProjVert* out = proj.data() + std::size_t(r) * std::size_t(nu);
                for (int i = i0;; i = std::min(i + su, i1)) {
                    projectTo(out[i], glm::dvec3(camPts[row + std::size_t(i)]) + off, P);
                    if (i == i1) break;
                }
            }
        }
        for (int r = 0; r < rows; ++r) {
            const std::uint32_t ja = std::uint32_t(std::min(j0 + r * sv, j1));
            const std::uint32_t jb = std::uint32_t(std::min(j0 + (r + 1) * sv, j1));
            const ProjVert* r0 = proj.data() + std::size_t(r) * std::size_t(nu);
            const ProjVert* r1 = r0 + nu;
            for (int bi = 0; bi < blocks.nbu; ++bi) {
                if (!vis[bi]) continue;
                const int su = stepU[bi];
                const int i0 = bi * kBlockQuads, i1 = std::min(nu - 1, i0 + kBlockQuads);
                for (int i = i0; i < i1; i += su) {
                    const int in = std::min(i + su, i1);
                    const std::uint32_t quad[4] = {
                        ja * std::uint32_t(nu) + std::uint32_t(i),
                        ja * std::uint32_t(nu) + std::uint32_t(in),
                        jb * std::uint32_t(nu) + std::uint32_t(in),
                        jb * std::uint32_t(nu) + std::uint32_t(i)};
                    const ProjVert* pq[4] = {&r0[i], &r0[in], &r1[in], &r1[i]};
                    // A quad wholly in front whose box holds no sample centre: neither of its
                    // triangles (each within that box) would be emitted.
                    if (pq[0]->front && pq[1]->front && pq[2]->front && pq[3]->front &&
                        pq[0]->finite && pq[1]->finite && pq[2]->finite && pq[3]->finite &&
                        sampleBox(pq, 4, P).empty())
                        continue;
                    for (int k = 0; k < 2; ++k) {
                        // (i,j)-(i+1,j)-(i+1,j+1), then (i,j)-(i+1,j+1)-(i,j+1).
                        const std::uint32_t v[3] = {quad[0], quad[1 + k], quad[2 + k]};
                        const ProjVert pv[3] = {*pq[0], *pq[1 + k], *pq[2 + k]};
                        if (pv[0].front && pv[1].front && pv[2].front) {
                            setupTriangle(pv, nullptr, v, std::uint32_t(copy), P, binSide,
                                          binsX, chunk);
                        } else {
                            const glm::dvec3 pc[3] = {glm::dvec3(camPts[v[0]]) + off,
                                                      glm::dvec3(camPts[v[1]]) + off,
                                                      glm::dvec3(camPts[v[2]]) + off};
                            setupTriangle(pv, pc, v, std::uint32_t(copy), P, binSide, binsX,
                                          chunk);
                        }
                    }
                }
            }
        }
    });

    const PropScene props = propScene(data, motion);
    if (!props.empty()) setupProps(props, eye, viewRot, P, binSide, binsX, chunks[nChunks]);

    // 3. Per-bin lists in global triangle order: a stable counting sort of the (bin, triangle)
    //    pairs, chunk by chunk (serial: linear in the pairs, a small part of the frame).
    std::vector<std::size_t> binStart(nBins + 1, 0);
    for (const Chunk& chunk : chunks)
        for (const BinRef& ref : chunk.refs) ++binStart[ref.bin + 1];
    for (std::size_t bin = 0; bin < nBins; ++bin) binStart[bin + 1] += binStart[bin];
    std::vector<const ScreenTri*> binList(binStart[nBins]);
    {
        std::vector<std::size_t> cursor(binStart.begin(), binStart.end() - 1);
        for (const Chunk& chunk : chunks)
            for (const BinRef& ref : chunk.refs)
                binList[cursor[ref.bin]++] = &chunk.tris[ref.local];
    }

    // 4. Rasterise, shade and filter each bin.
    const AovLayout layout(settings.aovs, data.mattes, shotObjects(data));
    reuseLargeImage(img, W, H, layout.channels);  // every channel of every pixel is written
    // Before any shading: the mattes add their masks to the shader's lookups.
    const ShotFragments fragments(data, look, layout, motion, settings, props, copyOffsets, sh);
    const BinShading shading{P,
                             ss,
                             binSide,
                             binsX,
                             {x0, y0},
                             nearIw,
                             farIw,
                             glm::vec3(camRot * glm::dvec3(1, 0, 0)),
                             glm::vec3(camRot * glm::dvec3(0, 1, 0)),
                             glm::vec3(camRot * glm::dvec3(0, 0, -1)),
                             1.0 / P.f,
                             look,
                             sh,
                             props,
                             fragments,
                             layout,
                             binList,
                             binStart,
                             img};
    tbb::enumerable_thread_specific<BinShading::Scratch> scratch(layout);
    tbb::parallel_for(std::size_t(0), nBins,
                      [&](std::size_t bin) { shading.bin(bin, scratch.local()); });
}

}  // namespace celwater
