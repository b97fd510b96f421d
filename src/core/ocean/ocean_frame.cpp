// OceanFrame → mesh, texture layers, height fields. See ocean_frame.h.
#include "core/ocean/ocean_frame.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_invoke.h>

#include <glm/common.hpp>
#include <glm/geometric.hpp>
#include <glm/vector_relational.hpp>

#include <cmath>
#include <cstdint>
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
// in every column, so they are found once (`columns`) and once per row: the same arithmetic as
// tapsAt per texel, without its floors and masks in the inner loop.
void fillTextureRows(Image& img, int py0, int py1, int n, const std::vector<const Field*>& fields,
                     const std::vector<Taps>& columns) {
    const int resolution = img.width;
    const int nc = static_cast<int>(fields.size());
    const std::size_t stride = static_cast<std::size_t>(nc);
    for (int py = py0; py != py1; ++py) {
        float* row = &img.pixels[static_cast<std::size_t>(py) * resolution * stride];
        if (resolution == n && !columns.empty()) {
            const std::size_t r0 = static_cast<std::size_t>(n - 1 - py) * n;
            const std::size_t r1 = static_cast<std::size_t>((n - py) & (n - 1)) * n;
            for (int c = 0; c < nc; ++c) {
                if (fields[c]->empty()) continue;  // the image is zero-filled
                const float* a = fields[c]->data() + r0;
                const float* b = fields[c]->data() + r1;
                float* out = row + c;
                for (int px = 0; px + 1 < n; ++px)
                    out[px * stride] = lerpHalf(a[px], a[px + 1], b[px], b[px + 1]);
                out[(n - 1) * stride] = lerpHalf(a[n - 1], a[0], b[n - 1], b[0]);
            }
            continue;
        }
        const double t = 1.0 - (py + 0.5) / resolution;
        if (!columns.empty()) {
            // Texel by texel, its channels side by side: the row is written once, in order.
            const Taps rowTaps = tapsAt(n, 0.0, t * n);
            const float* f0[8];
            const float* f1[8];
            int used[8], nu = 0;
            for (int c = 0; c < nc && nu < 8; ++c)
                if (!fields[c]->empty()) {
                    f0[nu] = fields[c]->data() + rowTaps.r0;
                    f1[nu] = fields[c]->data() + rowTaps.r1;
                    used[nu++] = c;
                }
            for (int px = 0; px < resolution; ++px) {
                const Taps& col = columns[px];
                float* out = row + px * stride;
                for (int k = 0; k < nu; ++k) {
                    const double a = f0[k][col.c0] + (double(f0[k][col.c1]) - f0[k][col.c0]) * col.au;
                    const double b = f1[k][col.c0] + (double(f1[k][col.c1]) - f1[k][col.c0]) * col.au;
                    out[used[k]] = static_cast<float>(a + (b - a) * rowTaps.av);
                }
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

TextureLayer textureLayer(const OceanFrame& frame, int resolution, const char* name,
                          const char* input, std::vector<std::string> channels,
                          std::vector<const Field*> fields) {
    if (resolution <= 0) throw std::invalid_argument("ocean: texture resolution must be > 0");
    TextureLayer layer;
    layer.name = name;
    layer.hasColor = false;
    layer.materialInput = input;
    Image& img = layer.image;
    img.width = resolution;
    img.height = resolution;
    img.channels = std::move(channels);
    resizeFresh(img.pixels,
                static_cast<std::size_t>(resolution) * resolution * img.channels.size());
    std::vector<Taps> columns;  // a power-of-two grid's column taps (see fillTextureRows)
    if (isPowerOfTwo(frame.n) && fields.size() <= 8)
        for (int px = 0; px < resolution; ++px)
            columns.push_back(tapsAt(frame.n, (px + 0.5) / resolution * frame.n, 0.0));
    tbb::parallel_for(tbb::blocked_range<int>(0, resolution, 16),
                      [&](const tbb::blocked_range<int>& r) {
        fillTextureRows(img, r.begin(), r.end(), frame.n, fields, columns);
    });
    return layer;
}

}  // namespace

SurfaceMesh buildSurfaceMesh(const OceanFrame& frame, int meshGrid) {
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

    SurfaceMesh mesh;
    mesh.nu = m + 1;
    mesh.nv = m + 1;
    const std::size_t count = static_cast<std::size_t>(m + 1) * (m + 1);
    // The zero-filling allocations run side by side (first touch is most of their cost).
    tbb::parallel_invoke([&] { resizeFresh(mesh.points, count); },
                         [&] { resizeFresh(mesh.normals, count); },
                         [&] { resizeFresh(mesh.st, count); },
                         [&] { if (hasVel) resizeFresh(mesh.velocities, count); },
                         [&] { if (hasAcc) resizeFresh(mesh.accelerations, count); });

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
    return mesh;
}

TextureLayer displacementLayer(const OceanFrame& frame, int resolution) {
    return textureLayer(frame, resolution, "displacement", "displacement", {"dx", "dy", "dz"},
                        {&frame.dispX, &frame.height, &frame.dispZ});
}

TextureLayer foamLayer(const OceanFrame& frame, int resolution) {
    return textureLayer(frame, resolution, "foam", "diffuse", {"foam"}, {&frame.foam});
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
    if (nu < 2 || nv < 2 || !(hi.x > lo.x) || !(hi.y > lo.y))
        throw std::invalid_argument("ocean: a region mesh needs nu, nv >= 2 and hi > lo");
    const int n = frame.n;
    const double lp = frame.patchSize;
    const double toSamples = n / lp;
    const bool hasDisp = !frame.height.empty();
    const bool hasNormals = !frame.slopeX.empty() && !frame.dDxdx.empty();
    const bool hasVel = !frame.velY.empty();
    const bool hasAcc = !frame.accY.empty();
    const bool powerOfTwo = isPowerOfTwo(n);

    SurfaceMesh mesh;
    mesh.nu = nu;
    mesh.nv = nv;
    const std::size_t count = static_cast<std::size_t>(nu) * nv;
    tbb::parallel_invoke([&] { resizeFresh(mesh.points, count); },
                         [&] { resizeFresh(mesh.normals, count); },
                         [&] { resizeFresh(mesh.st, count); },
                         [&] { if (hasVel) resizeFresh(mesh.velocities, count); },
                         [&] { if (hasAcc) resizeFresh(mesh.accelerations, count); });
    tbb::parallel_for(tbb::blocked_range<int>(0, nv, 8), [&](const tbb::blocked_range<int>& r) {
        for (int j = r.begin(); j != r.end(); ++j) {
            const double z = lo.y + (hi.y - lo.y) * j / (nv - 1);
            for (int i = 0; i < nu; ++i) {
                const double x = lo.x + (hi.x - lo.x) * i / (nu - 1);
                // Sample coordinates of the rest point: sample (0, 0) sits at (−L/2, −L/2).
                const double u = (x + 0.5 * lp) * toSamples, v = (z + 0.5 * lp) * toSamples;
                const Taps taps = powerOfTwo ? tapsAt(n, u, v) : Taps{};
                auto at = [&](const Field& f) {
                    return powerOfTwo ? lerpTaps(f.data(), taps) : samplePeriodic(f, n, u, v);
                };
                const std::size_t q = static_cast<std::size_t>(j) * nu + i;
                mesh.points[q] = hasDisp ? glm::vec3(static_cast<float>(x + at(frame.dispX)),
                                                     at(frame.height),
                                                     static_cast<float>(z + at(frame.dispZ)))
                                         : glm::vec3(static_cast<float>(x), 0.0f,
                                                     static_cast<float>(z));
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
    return mesh;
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
    const float* f = field.data();
    for (int k = 0; k < count; ++k) out[k * stride] = lerpTaps(f, tapsAt(n, u0 + k * du, v0 + k * dv));
}

}  // namespace ocean
}  // namespace celwater
