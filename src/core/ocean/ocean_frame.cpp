// OceanFrame → mesh, texture layers, height fields. See ocean_frame.h.
#include "core/ocean/ocean_frame.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_invoke.h>

#include <glm/common.hpp>
#include <glm/geometric.hpp>
#include <glm/vector_relational.hpp>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <stdexcept>

#if defined(__linux__)
#include <sys/mman.h>
#endif

namespace celwater {
namespace ocean {

namespace {

constexpr double kPi = 3.14159265358979323846;

bool isPowerOfTwo(int n) { return n > 0 && (n & (n - 1)) == 0; }

// v.resize(count) (zero-filled), asking Linux for transparent huge pages on the new storage
// before its first touch: a 1024² frame's outputs are ~60 MB of fresh memory, and faulting
// them in 4 KiB pages costs more than filling them. Advice only; the values are the same.
template <typename T, typename A>
void resizeFresh(std::vector<T, A>& v, std::size_t count) {
    v.clear();
    v.reserve(count);
#if defined(__linux__) && defined(MADV_HUGEPAGE)
    constexpr std::uintptr_t kHuge = std::uintptr_t(1) << 21;
    const std::uintptr_t begin = reinterpret_cast<std::uintptr_t>(v.data());
    const std::uintptr_t end = begin + count * sizeof(T);
    const std::uintptr_t first = (begin + kHuge - 1) & ~(kHuge - 1);
    const std::uintptr_t last = end & ~(kHuge - 1);
    if (last > first) madvise(reinterpret_cast<void*>(first), last - first, MADV_HUGEPAGE);
#endif
    v.resize(count);
}

// A mesh array of `count` elements, every one of which the caller overwrites: an array that
// already has that size (a reused mesh) is kept as it is, else made fresh; `wanted` false
// empties it.
template <typename T>
void meshArray(std::vector<T>& v, std::size_t count, bool wanted = true) {
    if (!wanted) {
        v.clear();
        return;
    }
    if (v.size() != count) resizeFresh(v, count);
}

// The four taps and weights of samplePeriodic at (u, v) on a power-of-two N grid, so several
// fields sampled at one point share them. Same arithmetic as samplePeriodic (double lerps of
// the float samples), inlined; floor by truncation, exact for |u|, |v| < 2^52.
struct Taps {
    std::size_t r0, r1;  // row offsets j0·N, j1·N
    std::size_t c0, c1;  // columns i0, i1
    double au, av;
};

inline long long floorToInt(double x) {
    const long long t = static_cast<long long>(x);
    return static_cast<double>(t) > x ? t - 1 : t;
}

inline Taps tapsAt(int n, double u, double v) {
    const long long mask = n - 1;
    const long long fu = floorToInt(u);
    const long long fv = floorToInt(v);
    Taps t;
    t.au = u - static_cast<double>(fu);
    t.av = v - static_cast<double>(fv);
    // Two's complement: the mask wraps negative indices too.
    const long long i0 = fu & mask, j0 = fv & mask;
    t.c0 = static_cast<std::size_t>(i0);
    t.c1 = static_cast<std::size_t>((i0 + 1) & mask);
    t.r0 = static_cast<std::size_t>(j0 * n);
    t.r1 = static_cast<std::size_t>(((j0 + 1) & mask) * n);
    return t;
}

inline float lerpTaps(const float* f, const Taps& t) {
    const double f00 = f[t.r0 + t.c0];
    const double f10 = f[t.r0 + t.c1];
    const double f01 = f[t.r1 + t.c0];
    const double f11 = f[t.r1 + t.c1];
    const double a = f00 + (f10 - f00) * t.au;
    const double b = f01 + (f11 - f01) * t.au;
    return static_cast<float>(a + (b - a) * t.av);
}

// The same lerp with both weights ½ (texel centres when the texture matches the grid).
inline float lerpHalf(double f00, double f10, double f01, double f11) {
    const double a = f00 + (f10 - f00) * 0.5;
    const double b = f01 + (f11 - f01) * 0.5;
    return static_cast<float>(a + (b - a) * 0.5);
}

glm::vec3 surfaceNormal(float hx, float hz, float dxx, float dzz, float dxz) {
    // Tangents of the displaced surface P(x0) = x0 + (λDx, h, λDz) along rest x and z.
    const glm::vec3 tx(1.0f + dxx, hx, dxz);
    const glm::vec3 tz(dxz, hz, 1.0f + dzz);
    const glm::vec3 nrm = glm::cross(tz, tx);
    const float len = glm::length(nrm);
    return len > 0.0f ? nrm / len : glm::vec3(0.0f, 1.0f, 0.0f);
}

// Texture layer texels: texel (px, py) samples st = ((px + 0.5) / R, 1 − (py + 0.5) / R), i.e.
// sample coordinates (s N, t N). With R = N those are exactly (px + ½, N − py − ½): every texel
// is the lerp of four samples with weights ½, computed here without the general sampler. On a
// power-of-two grid the taps of a column are the same on every row and those of a row the same
// in every column, so they are found once (`columns`) and once per row. The lerp along a row
// of the grid (tapsAt's first two lerps) is then the same for every texel row that reads that
// grid row: it is made once per grid row (`RowCache`) and each texel row is one lerp between
// two such rows, the same arithmetic bit for bit. An image whose storage is reused may hold
// old values: a channel without a field is zeroed.
struct RowCache {
    std::vector<double> values[2];  // per slot: channel k's lerped row at [k * R + px]
    std::ptrdiff_t key[2] = {-1, -1};  // grid row offset r·N in the slot
};

const double* lerpedRow(RowCache& cache, std::size_t rowOffset, std::ptrdiff_t keep,
                        const float* const* fields, int used, const std::vector<Taps>& columns) {
    for (int s = 0; s < 2; ++s)
        if (cache.key[s] == static_cast<std::ptrdiff_t>(rowOffset)) return cache.values[s].data();
    const int slot = cache.key[0] == keep ? 1 : 0;  // never evict the row still needed
    const std::size_t r = columns.size();
    std::vector<double>& v = cache.values[slot];
    v.resize(r * static_cast<std::size_t>(used));
    for (int k = 0; k < used; ++k) {
        const float* f = fields[k] + rowOffset;
        double* out = v.data() + static_cast<std::size_t>(k) * r;
        for (std::size_t px = 0; px < r; ++px) {
            const Taps& col = columns[px];
            out[px] = f[col.c0] + (double(f[col.c1]) - f[col.c0]) * col.au;
        }
    }
    cache.key[slot] = static_cast<std::ptrdiff_t>(rowOffset);
    return v.data();
}

void fillTextureRows(Image& img, int py0, int py1, int n, const std::vector<const Field*>& fields,
                     const std::vector<Taps>& columns) {
    const int resolution = img.width;
    const int nc = static_cast<int>(fields.size());
    const std::size_t stride = static_cast<std::size_t>(nc);
    const float* data[8];
    int used[8], nu = 0;
    for (int c = 0; c < nc && nu < 8; ++c)
        if (!fields[c]->empty()) {
            data[nu] = fields[c]->data();
            used[nu++] = c;
        }
    RowCache cache;
    for (int py = py0; py != py1; ++py) {
        float* row = &img.pixels[static_cast<std::size_t>(py) * resolution * stride];
        for (int c = 0; c < nc; ++c)
            if (fields[c]->empty())
                for (int px = 0; px < resolution; ++px) row[px * stride + c] = 0.0f;
        if (resolution == n && !columns.empty()) {
            const std::size_t r0 = static_cast<std::size_t>(n - 1 - py) * n;
            const std::size_t r1 = static_cast<std::size_t>((n - py) & (n - 1)) * n;
            for (int k = 0; k < nu; ++k) {
                const float* a = data[k] + r0;
                const float* b = data[k] + r1;
                float* out = row + used[k];
                for (int px = 0; px + 1 < n; ++px)
                    out[px * stride] = lerpHalf(a[px], a[px + 1], b[px], b[px + 1]);
                out[(n - 1) * stride] = lerpHalf(a[n - 1], a[0], b[n - 1], b[0]);
            }
            continue;
        }
        const double t = 1.0 - (py + 0.5) / resolution;
        if (!columns.empty()) {
            const Taps rowTaps = tapsAt(n, 0.0, t * n);
            // Each lookup keeps the other row: both stay valid.
            const double* a = lerpedRow(cache, rowTaps.r0, static_cast<std::ptrdiff_t>(rowTaps.r1),
                                        data, nu, columns);
            const double* b = lerpedRow(cache, rowTaps.r1, static_cast<std::ptrdiff_t>(rowTaps.r0),
                                        data, nu, columns);
            const std::size_t r = static_cast<std::size_t>(resolution);
            for (int k = 0; k < nu; ++k) {
                const double* ak = a + k * r;
                const double* bk = b + k * r;
                float* out = row + used[k];
                for (std::size_t px = 0; px < r; ++px)
                    out[px * stride] = static_cast<float>(ak[px] + (bk[px] - ak[px]) * rowTaps.av);
            }
            continue;
        }
        for (int px = 0; px < resolution; ++px) {
            const double s = (px + 0.5) / resolution;
            for (int c = 0; c < nc; ++c)
                if (!fields[c]->empty())
                    row[px * stride + c] = samplePeriodic(*fields[c], n, s * n, t * n);
        }
    }
}

// A layer into `layer`, its image's storage reused when the size is the same (a 2048² layer is
// 16 MB a channel: fresh pages cost more than filling them).
/// Smoothstep from 0 (t <= 0) to 1 (t >= 1; also for t = inf or NaN, a fade of 0 metres).
double fadeStep(double t) {
    if (!(t < 1.0)) return 1.0;
    if (t <= 0.0) return 0.0;
    return t * t * (3.0 - 2.0 * t);
}

void textureLayerInto(const OceanFrame& frame, int resolution, const char* name,
                      const char* input, std::vector<std::string> channels,
                      std::vector<const Field*> fields, TextureLayer& layer) {
    if (resolution <= 0) throw std::invalid_argument("ocean: texture resolution must be > 0");
    Image img = std::move(layer.image);
    layer = TextureLayer();
    layer.name = name;
    layer.hasColor = false;
    layer.materialInput = input;
    const std::size_t size =
        static_cast<std::size_t>(resolution) * resolution * channels.size();
    img.width = resolution;
    img.height = resolution;
    img.channels = std::move(channels);
    if (img.pixels.size() != size) resizeFresh(img.pixels, size);
    std::vector<Taps> columns;  // a power-of-two grid's column taps (see fillTextureRows)
    if (isPowerOfTwo(frame.n) && fields.size() <= 8)
        for (int px = 0; px < resolution; ++px)
            columns.push_back(tapsAt(frame.n, (px + 0.5) / resolution * frame.n, 0.0));
    tbb::parallel_for(tbb::blocked_range<int>(0, resolution, 16),
                      [&](const tbb::blocked_range<int>& r) {
        fillTextureRows(img, r.begin(), r.end(), frame.n, fields, columns);
    });
    layer.image = std::move(img);
}

}  // namespace

SurfaceMesh buildSurfaceMesh(const OceanFrame& frame, int meshGrid) {
    SurfaceMesh mesh;
    buildSurfaceMeshInto(frame, meshGrid, mesh);
    return mesh;
}

void buildSurfaceMeshInto(const OceanFrame& frame, int meshGrid, SurfaceMesh& mesh) {
    const int n = frame.n;
    const int m = meshGrid > 0 ? meshGrid : n;
    const double lp = frame.patchSize;
    const bool hasDisp = !frame.height.empty();
    const bool hasNormals = !frame.slopeX.empty() && !frame.dDxdx.empty();
    const bool hasVel = !frame.velY.empty();
    const bool hasAcc = !frame.accY.empty();
    const bool direct = m == n;  // vertex (i, j) reads sample (i mod N, j mod N)
    const bool powerOfTwo = isPowerOfTwo(n);
    const double scale = static_cast<double>(n) / m;

    mesh.nu = m + 1;
    mesh.nv = m + 1;
    const std::size_t count = static_cast<std::size_t>(m + 1) * (m + 1);
    // The zero-filling allocations run side by side (first touch is most of their cost).
    tbb::parallel_invoke([&] { meshArray(mesh.points, count); },
                         [&] { meshArray(mesh.normals, count); },
                         [&] { meshArray(mesh.st, count); },
                         [&] { meshArray(mesh.velocities, count, hasVel); },
                         [&] { meshArray(mesh.accelerations, count, hasAcc); });

    tbb::parallel_for(tbb::blocked_range<int>(0, m + 1, 8), [&](const tbb::blocked_range<int>& r) {
        for (int j = r.begin(); j != r.end(); ++j) {
            const double z = -0.5 * lp + lp * j / m;
            const std::size_t rowSample = static_cast<std::size_t>(j == n ? 0 : j) * n;
            const float tv = static_cast<float>(static_cast<double>(j) / m);
            for (int i = 0; i <= m; ++i) {
                const std::size_t q = static_cast<std::size_t>(j) * (m + 1) + i;
                const double x = -0.5 * lp + lp * i / m;
                // Fields at this vertex: the sample itself when M == N, else bilinear.
                std::size_t s = 0;
                Taps taps{};
                if (direct) {
                    s = rowSample + static_cast<std::size_t>(i == n ? 0 : i);
                } else if (powerOfTwo) {
                    taps = tapsAt(n, i * scale, j * scale);
                }
                auto at = [&](const Field& f) {
                    if (direct) return f[s];
                    if (powerOfTwo) return lerpTaps(f.data(), taps);
                    return samplePeriodic(f, n, i * scale, j * scale);
                };
                if (hasDisp) {
                    mesh.points[q] = glm::vec3(static_cast<float>(x + at(frame.dispX)),
                                               at(frame.height),
                                               static_cast<float>(z + at(frame.dispZ)));
                } else {
                    mesh.points[q] = glm::vec3(static_cast<float>(x), 0.0f, static_cast<float>(z));
                }
                mesh.normals[q] = hasNormals ? surfaceNormal(at(frame.slopeX), at(frame.slopeZ),
                                                             at(frame.dDxdx), at(frame.dDzdz),
                                                             at(frame.dDxdz))
                                             : glm::vec3(0.0f, 1.0f, 0.0f);
                mesh.st[q] = glm::vec2(static_cast<float>(static_cast<double>(i) / m), tv);
                if (hasVel)
                    mesh.velocities[q] =
                        glm::vec3(at(frame.velX), at(frame.velY), at(frame.velZ));
                if (hasAcc)
                    mesh.accelerations[q] =
                        glm::vec3(at(frame.accX), at(frame.accY), at(frame.accZ));
            }
        }
    });
}

TextureLayer displacementLayer(const OceanFrame& frame, int resolution) {
    TextureLayer layer;
    displacementLayerInto(frame, resolution, layer);
    return layer;
}

TextureLayer foamLayer(const OceanFrame& frame, int resolution) {
    TextureLayer layer;
    foamLayerInto(frame, resolution, layer);
    return layer;
}

void displacementLayerInto(const OceanFrame& frame, int resolution, TextureLayer& layer) {
    textureLayerInto(frame, resolution, "displacement", "displacement", {"dx", "dy", "dz"},
                     {&frame.dispX, &frame.height, &frame.dispZ}, layer);
    layer.continuousTone = true;
}

void foamLayerInto(const OceanFrame& frame, int resolution, TextureLayer& layer) {
    textureLayerInto(frame, resolution, "foam", "diffuse", {"foam"}, {&frame.foam}, layer);
}

std::vector<HeightField> worldHeightFields(const OceanFrame& frame, int fixedPointSteps) {
    std::vector<HeightField> out;
    if (frame.height.empty()) return out;
    const int n = frame.n;
    const bool withMask = !frame.foam.empty();
    auto makeField = [&](const char* name) {
        HeightField hf;
        hf.name = name;
        hf.nx = n;
        hf.nz = n;
        hf.voxelSize = frame.spacing();
        hf.origin = glm::dvec2(-0.5 * frame.patchSize);
        return hf;
    };
    out.push_back(makeField("height"));
    if (withMask) out.push_back(makeField("mask"));
    const std::size_t size = static_cast<std::size_t>(n) * n;
    tbb::parallel_invoke([&] { resizeFresh(out[0].values, size); },
                         [&] { if (withMask) resizeFresh(out[1].values, size); });
    const bool displaced = !frame.dispX.empty() && !frame.dispZ.empty();
    const bool powerOfTwo = isPowerOfTwo(n);
    const double toSamples = n / frame.patchSize;
    const float* dispX = frame.dispX.data();
    const float* dispZ = frame.dispZ.data();
    const float* height = frame.height.data();
    const float* foam = frame.foam.data();
    float* outHeight = out[0].values.data();
    float* outMask = withMask ? out[1].values.data() : nullptr;
    if (!powerOfTwo) {
        tbb::parallel_for(tbb::blocked_range<int>(0, n), [&](const tbb::blocked_range<int>& r) {
            for (int k = r.begin(); k != r.end(); ++k) {
                for (int i = 0; i < n; ++i) {
                    double u = i, v = k;
                    for (int s = 0; displaced && s < fixedPointSteps; ++s) {
                        const double du = samplePeriodic(frame.dispX, n, u, v) * toSamples;
                        const double dv = samplePeriodic(frame.dispZ, n, u, v) * toSamples;
                        u = i - du;
                        v = k - dv;
                    }
                    const std::size_t q = static_cast<std::size_t>(k) * n + i;
                    outHeight[q] = samplePeriodic(frame.height, n, u, v);
                    if (withMask) outMask[q] = samplePeriodic(frame.foam, n, u, v);
                }
            }
        });
        return out;
    }
    // A row at a time, one step for the whole row before the next: the rows' samples are
    // independent, so their dependent chains (taps → loads → lerp → next taps) overlap.
    tbb::parallel_for(tbb::blocked_range<int>(0, n, 4), [&](const tbb::blocked_range<int>& r) {
        std::vector<double> us(n), vs(n);
        for (int k = r.begin(); k != r.end(); ++k) {
            const std::size_t row = static_cast<std::size_t>(k) * n;
            // In sample units world sample (i, k) sits over rest sample (i, k). The first step
            // reads that sample directly (a lerp at integer coordinates is the sample); both
            // fields of a step are read at the same point, so they share the taps.
            if (displaced && fixedPointSteps > 0) {
                for (int i = 0; i < n; ++i) {
                    us[i] = i - static_cast<double>(dispX[row + i]) * toSamples;
                    vs[i] = k - static_cast<double>(dispZ[row + i]) * toSamples;
                }
            } else {
                for (int i = 0; i < n; ++i) {
                    us[i] = i;
                    vs[i] = k;
                }
            }
            for (int s = 1; displaced && s < fixedPointSteps; ++s) {
                for (int i = 0; i < n; ++i) {
                    const Taps t = tapsAt(n, us[i], vs[i]);
                    const double du = lerpTaps(dispX, t) * toSamples;
                    const double dv = lerpTaps(dispZ, t) * toSamples;
                    us[i] = i - du;
                    vs[i] = k - dv;
                }
            }
            for (int i = 0; i < n; ++i) {
                const Taps t = tapsAt(n, us[i], vs[i]);
                outHeight[row + i] = lerpTaps(height, t);
                if (withMask) outMask[row + i] = lerpTaps(foam, t);
            }
        }
    });
    return out;
}

glm::dvec3 sunDirection(double elevationDeg, double azimuthDeg) {
    const double e = elevationDeg * kPi / 180.0;
    const double a = azimuthDeg * kPi / 180.0;
    return {std::cos(e) * std::sin(a), std::sin(e), -std::cos(e) * std::cos(a)};
}

}  // namespace ocean
}  // namespace celwater

namespace celwater {
namespace ocean {

SurfaceMesh buildRegionMesh(const OceanFrame& frame, glm::dvec2 lo, glm::dvec2 hi, int nu,
                            int nv) {
    SurfaceMesh mesh;
    buildRegionMeshInto(frame, lo, hi, nu, nv, mesh);
    return mesh;
}

void buildRegionMeshInto(const OceanFrame& frame, glm::dvec2 lo, glm::dvec2 hi, int nu, int nv,
                         SurfaceMesh& mesh) {
    if (nu < 2 || nv < 2 || !(hi.x > lo.x) || !(hi.y > lo.y))
        throw std::invalid_argument("ocean: a region mesh needs nu, nv >= 2 and hi > lo");
    std::vector<double> xs(static_cast<std::size_t>(nu)), zs(static_cast<std::size_t>(nv));
    for (int i = 0; i < nu; ++i) xs[std::size_t(i)] = lo.x + (hi.x - lo.x) * i / (nu - 1);
    for (int j = 0; j < nv; ++j) zs[std::size_t(j)] = lo.y + (hi.y - lo.y) * j / (nv - 1);
    buildLinesMeshInto(frame, xs, zs, lo, hi, 0.0, mesh);
}

void buildLinesMeshInto(const OceanFrame& frame, const std::vector<double>& xs,
                        const std::vector<double>& zs, glm::dvec2 lo, glm::dvec2 hi, double fade,
                        SurfaceMesh& mesh) {
    const int nu = static_cast<int>(xs.size()), nv = static_cast<int>(zs.size());
    if (nu < 2 || nv < 2) throw std::invalid_argument("ocean: a grid mesh needs two lines each way");
    const int n = frame.n;
    const double lp = frame.patchSize;
    const double toSamples = n / lp;
    const bool hasDisp = !frame.height.empty();
    const bool hasNormals = !frame.slopeX.empty() && !frame.dDxdx.empty();
    const bool hasVel = !frame.velY.empty();
    const bool hasAcc = !frame.accY.empty();
    const bool powerOfTwo = isPowerOfTwo(n);

    mesh.nu = nu;
    mesh.nv = nv;
    const std::size_t count = static_cast<std::size_t>(nu) * nv;
    tbb::parallel_invoke([&] { meshArray(mesh.points, count); },
                         [&] { meshArray(mesh.normals, count); },
                         [&] { meshArray(mesh.st, count); },
                         [&] { meshArray(mesh.velocities, count, hasVel); },
                         [&] { meshArray(mesh.accelerations, count, hasAcc); });
    // A vertex exactly on a sample (both weights 0: the lerp is the sample itself) reads the
    // fields directly, and its normal from the samples' normals, made once when the region has
    // more vertices than the patch has samples (the wake's mesh over a ship's path): the same
    // values as the lerps, bit for bit.
    std::vector<glm::vec3> sampleNormals;
    if (hasNormals && powerOfTwo && count >= static_cast<std::size_t>(n) * n) {
        sampleNormals.resize(static_cast<std::size_t>(n) * n);
        tbb::parallel_for(tbb::blocked_range<std::size_t>(0, sampleNormals.size(), 4096),
                          [&](const tbb::blocked_range<std::size_t>& r) {
            for (std::size_t s = r.begin(); s != r.end(); ++s)
                sampleNormals[s] = surfaceNormal(frame.slopeX[s], frame.slopeZ[s],
                                                 frame.dDxdx[s], frame.dDzdz[s], frame.dDxdz[s]);
        });
    }
    tbb::parallel_for(tbb::blocked_range<int>(0, nv, 8), [&](const tbb::blocked_range<int>& r) {
        for (int j = r.begin(); j != r.end(); ++j) {
            const double z = zs[std::size_t(j)];
            for (int i = 0; i < nu; ++i) {
                const double x = xs[std::size_t(i)];
                // Sample coordinates of the rest point: sample (0, 0) sits at (−L/2, −L/2).
                const double u = (x + 0.5 * lp) * toSamples, v = (z + 0.5 * lp) * toSamples;
                const Taps taps = powerOfTwo ? tapsAt(n, u, v) : Taps{};
                const bool onSample = powerOfTwo && taps.au == 0.0 && taps.av == 0.0;
                const std::size_t s = taps.r0 + taps.c0;
                // Beyond [lo, hi] the waves fade out (w: 1 inside, 0 from `fade` metres out).
                const double dx = std::max({lo.x - x, 0.0, x - hi.x}), dz = std::max({lo.y - z, 0.0, z - hi.y});
                const float w = dx == 0.0 && dz == 0.0
                                    ? 1.0f
                                    : static_cast<float>(1.0 - fadeStep(std::sqrt(dx * dx + dz * dz) / fade));
                auto at = [&](const Field& f) {
                    const float value = onSample ? f[s]
                                        : powerOfTwo ? lerpTaps(f.data(), taps) : samplePeriodic(f, n, u, v);
                    return w == 1.0f ? value : value * w;
                };
                const std::size_t q = static_cast<std::size_t>(j) * nu + i;
                mesh.points[q] = hasDisp ? glm::vec3(static_cast<float>(x + at(frame.dispX)),
                                                     at(frame.height),
                                                     static_cast<float>(z + at(frame.dispZ)))
                                         : glm::vec3(static_cast<float>(x), 0.0f,
                                                     static_cast<float>(z));
                if (onSample && !sampleNormals.empty() && w == 1.0f)
                    mesh.normals[q] = sampleNormals[s];
                else
                    mesh.normals[q] = hasNormals ? surfaceNormal(at(frame.slopeX), at(frame.slopeZ),
                                                                 at(frame.dDxdx), at(frame.dDzdz),
                                                                 at(frame.dDxdz))
                                                 : glm::vec3(0.0f, 1.0f, 0.0f);
                mesh.st[q] = glm::vec2(static_cast<float>(x / lp + 0.5),
                                       static_cast<float>(z / lp + 0.5));
                if (hasVel)
                    mesh.velocities[q] = glm::vec3(at(frame.velX), at(frame.velY), at(frame.velZ));
                if (hasAcc)
                    mesh.accelerations[q] =
                        glm::vec3(at(frame.accX), at(frame.accY), at(frame.accZ));
            }
        }
    });
}

std::vector<HeightField> regionHeightFields(const OceanFrame& frame, glm::dvec2 origin,
                                            double voxelSize, int nx, int nz,
                                            int fixedPointSteps) {
    std::vector<HeightField> out;
    if (frame.height.empty() || nx <= 0 || nz <= 0) return out;
    if (!(voxelSize > 0.0)) throw std::invalid_argument("ocean: voxel size must be > 0");
    const int n = frame.n;
    const bool withMask = !frame.foam.empty();
    const bool displaced = !frame.dispX.empty() && !frame.dispZ.empty();
    const bool powerOfTwo = isPowerOfTwo(n);
    const double toSamples = n / frame.patchSize;
    auto makeField = [&](const char* name) {
        HeightField hf;
        hf.name = name;
        hf.nx = nx;
        hf.nz = nz;
        hf.voxelSize = voxelSize;
        hf.origin = origin;
        resizeFresh(hf.values, static_cast<std::size_t>(nx) * nz);
        return hf;
    };
    // On the patch's own lattice (the wake's square) every sample is one of the N² samples
    // worldHeightFields makes, row by row with its dependent steps overlapped: when the region
    // holds at least as many, make those once and copy them periodically.
    const double spacing = frame.spacing();
    const glm::dvec2 offset = (origin + 0.5 * frame.patchSize) / spacing;
    const bool onLattice = powerOfTwo && std::abs(voxelSize - spacing) <= 1e-9 * spacing &&
                           glm::all(glm::lessThanEqual(glm::abs(offset - glm::round(offset)),
                                                       glm::dvec2(1e-6)));
    if (onLattice && static_cast<long long>(nx) * nz >= static_cast<long long>(n) * n) {
        const std::vector<HeightField> world = worldHeightFields(frame, fixedPointSteps);
        const long long mask = n - 1;
        const long long i0 = std::llround(offset.x), k0 = std::llround(offset.y);
        for (const HeightField& w : world) {
            out.push_back(makeField(w.name.c_str()));
            float* dst = out.back().values.data();
            tbb::parallel_for(0, nz, [&](int k) {
                const float* row = w.values.data() + ((k + k0) & mask) * n;
                for (int i = 0; i < nx; ++i)
                    dst[static_cast<std::size_t>(k) * nx + i] = row[(i + i0) & mask];
            });
        }
        return out;
    }
    out.push_back(makeField("height"));
    if (withMask) out.push_back(makeField("mask"));
    tbb::parallel_for(tbb::blocked_range<int>(0, nz, 4), [&](const tbb::blocked_range<int>& r) {
        for (int k = r.begin(); k != r.end(); ++k) {
            for (int i = 0; i < nx; ++i) {
                // The world sample in sample units; the rest point under it by fixed-point steps.
                const double wu = (origin.x + i * voxelSize + 0.5 * frame.patchSize) * toSamples;
                const double wv = (origin.y + k * voxelSize + 0.5 * frame.patchSize) * toSamples;
                double u = wu, v = wv;
                // Both fields of a step are read at one point: they share the taps.
                auto at = [&](const Field& f, const Taps& t) {
                    return powerOfTwo ? lerpTaps(f.data(), t) : samplePeriodic(f, n, u, v);
                };
                for (int s = 0; displaced && s < fixedPointSteps; ++s) {
                    const Taps t = powerOfTwo ? tapsAt(n, u, v) : Taps{};
                    const double du = at(frame.dispX, t) * toSamples;
                    const double dv = at(frame.dispZ, t) * toSamples;
                    u = wu - du;
                    v = wv - dv;
                }
                const Taps t = powerOfTwo ? tapsAt(n, u, v) : Taps{};
                const std::size_t q = static_cast<std::size_t>(k) * nx + i;
                out[0].values[q] = at(frame.height, t);
                if (withMask) out[1].values[q] = at(frame.foam, t);
            }
        }
    });
    return out;
}

}  // namespace ocean
}  // namespace celwater

namespace celwater {
namespace ocean {

void samplePeriodicRow(const Field& field, int n, double u0, double v0, double du, double dv,
                       int count, float* out, std::size_t stride) {
    if (!isPowerOfTwo(n)) {
        for (int k = 0; k < count; ++k)
            out[k * stride] = samplePeriodic(field, n, u0 + k * du, v0 + k * dv);
        return;
    }
    // Four +0 taps lerp to +0 (0 + (0 − 0) · a): the ocean's foam is 0 on most of the water,
    // so those taps skip the arithmetic. With steps of at most one sample the floors of u and
    // v are followed along the line (one compare each instead of two conversions): floor is
    // floor however it is found, so the taps are tapsAt's and the values lerpTaps', bit for bit.
    const float* f = field.data();
    const double reach = 0x1p52 - count;  // floorToInt's exact range, the whole line inside
    const bool follow = std::abs(du) <= 1.0 && std::abs(dv) <= 1.0 && std::abs(u0) < reach &&
                        std::abs(v0) < reach;  // false for NaN and infinities too
    const long long mask = n - 1;
    long long iu = floorToInt(u0), iv = floorToInt(v0);
    double fu = static_cast<double>(iu), fv = static_cast<double>(iv);
    double kd = 0.0;  // k as a double, exactly
    for (int k = 0; k < count; ++k, kd += 1.0) {
        const double u = u0 + kd * du, v = v0 + kd * dv;
        if (follow) {
            while (u >= fu + 1.0) fu += 1.0, ++iu;
            while (u < fu) fu -= 1.0, --iu;
            while (v >= fv + 1.0) fv += 1.0, ++iv;
            while (v < fv) fv -= 1.0, --iv;
        } else {
            iu = floorToInt(u);
            iv = floorToInt(v);
            fu = static_cast<double>(iu);
            fv = static_cast<double>(iv);
        }
        const long long i0 = iu & mask, j0 = iv & mask;
        const std::size_t c0 = static_cast<std::size_t>(i0);
        const std::size_t c1 = static_cast<std::size_t>((i0 + 1) & mask);
        const std::size_t r0 = static_cast<std::size_t>(j0 * n);
        const std::size_t r1 = static_cast<std::size_t>(((j0 + 1) & mask) * n);
        const float f00 = f[r0 + c0], f10 = f[r0 + c1];
        const float f01 = f[r1 + c0], f11 = f[r1 + c1];
        std::uint32_t b00, b10, b01, b11;
        std::memcpy(&b00, &f00, 4);
        std::memcpy(&b10, &f10, 4);
        std::memcpy(&b01, &f01, 4);
        std::memcpy(&b11, &f11, 4);
        if ((b00 | b10 | b01 | b11) == 0) {
            out[k * stride] = 0.0f;
            continue;
        }
        const double au = u - fu, av = v - fv;
        const double a = f00 + (double(f10) - f00) * au;
        const double b = f01 + (double(f11) - f01) * au;
        out[k * stride] = static_cast<float>(a + (b - a) * av);
    }
}

}  // namespace ocean
}  // namespace celwater
