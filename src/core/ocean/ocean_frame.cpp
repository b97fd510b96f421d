// OceanFrame → mesh, texture layers, height fields. See ocean_frame.h.
#include "core/ocean/ocean_frame.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <glm/geometric.hpp>

#include <cmath>
#include <stdexcept>

namespace celwater {
namespace ocean {

namespace {

constexpr double kPi = 3.14159265358979323846;

// Reads a field at vertex (i, j) of an M-grid: the sample itself when M == N, else bilinear.
struct GridSampler {
    int n;
    int m;
    double scale;  // samples per mesh step, N / M

    float operator()(const Field& f, int i, int j) const {
        if (m == n) {
            const int ii = i == n ? 0 : i;
            const int jj = j == n ? 0 : j;
            return f[static_cast<std::size_t>(jj) * n + ii];
        }
        return samplePeriodic(f, n, i * scale, j * scale);
    }
};

glm::vec3 surfaceNormal(float hx, float hz, float dxx, float dzz, float dxz) {
    // Tangents of the displaced surface P(x0) = x0 + (λDx, h, λDz) along rest x and z.
    const glm::vec3 tx(1.0f + dxx, hx, dxz);
    const glm::vec3 tz(dxz, hz, 1.0f + dzz);
    const glm::vec3 nrm = glm::cross(tz, tx);
    const float len = glm::length(nrm);
    return len > 0.0f ? nrm / len : glm::vec3(0.0f, 1.0f, 0.0f);
}

TextureLayer textureLayer(const OceanFrame& frame, int resolution, const char* name,
                          const char* input, std::vector<std::string> channels,
                          std::vector<const Field*> fields) {
    if (resolution <= 0) throw std::invalid_argument("ocean: texture resolution must be > 0");
    TextureLayer layer;
    layer.name = name;
    layer.hasColor = false;
    layer.materialInput = input;
    layer.image = Image(resolution, resolution, std::move(channels), 0.0f);
    const int n = frame.n;
    const int nc = static_cast<int>(fields.size());
    Image& img = layer.image;
    tbb::parallel_for(tbb::blocked_range<int>(0, resolution),
                      [&](const tbb::blocked_range<int>& r) {
        for (int py = r.begin(); py != r.end(); ++py) {
            const double t = 1.0 - (py + 0.5) / resolution;
            for (int px = 0; px < resolution; ++px) {
                const double s = (px + 0.5) / resolution;
                for (int c = 0; c < nc; ++c)
                    img.at(px, py, c) =
                        fields[c]->empty() ? 0.0f : samplePeriodic(*fields[c], n, s * n, t * n);
            }
        }
    });
    return layer;
}

}  // namespace

SurfaceMesh buildSurfaceMesh(const OceanFrame& frame, int meshGrid) {
    const int n = frame.n;
    const int m = meshGrid > 0 ? meshGrid : n;
    const double lp = frame.patchSize;
    const GridSampler at{n, m, static_cast<double>(n) / m};
    const bool hasDisp = !frame.height.empty();
    const bool hasNormals = !frame.slopeX.empty() && !frame.dDxdx.empty();
    const bool hasVel = !frame.velY.empty();
    const bool hasAcc = !frame.accY.empty();

    SurfaceMesh mesh;
    mesh.nu = m + 1;
    mesh.nv = m + 1;
    const std::size_t count = static_cast<std::size_t>(m + 1) * (m + 1);
    mesh.points.resize(count);
    mesh.normals.resize(count);
    mesh.st.resize(count);
    if (hasVel) mesh.velocities.resize(count);
    if (hasAcc) mesh.accelerations.resize(count);

    tbb::parallel_for(tbb::blocked_range<int>(0, m + 1), [&](const tbb::blocked_range<int>& r) {
        for (int j = r.begin(); j != r.end(); ++j) {
            const double z = -0.5 * lp + lp * j / m;
            for (int i = 0; i <= m; ++i) {
                const std::size_t q = static_cast<std::size_t>(j) * (m + 1) + i;
                const double x = -0.5 * lp + lp * i / m;
                if (hasDisp) {
                    mesh.points[q] = glm::vec3(static_cast<float>(x + at(frame.dispX, i, j)),
                                               at(frame.height, i, j),
                                               static_cast<float>(z + at(frame.dispZ, i, j)));
                } else {
                    mesh.points[q] = glm::vec3(static_cast<float>(x), 0.0f, static_cast<float>(z));
                }
                mesh.normals[q] =
                    hasNormals ? surfaceNormal(at(frame.slopeX, i, j), at(frame.slopeZ, i, j),
                                               at(frame.dDxdx, i, j), at(frame.dDzdz, i, j),
                                               at(frame.dDxdz, i, j))
                               : glm::vec3(0.0f, 1.0f, 0.0f);
                mesh.st[q] = glm::vec2(static_cast<float>(static_cast<double>(i) / m),
                                       static_cast<float>(static_cast<double>(j) / m));
                if (hasVel)
                    mesh.velocities[q] = glm::vec3(at(frame.velX, i, j), at(frame.velY, i, j),
                                                   at(frame.velZ, i, j));
                if (hasAcc)
                    mesh.accelerations[q] = glm::vec3(at(frame.accX, i, j), at(frame.accY, i, j),
                                                      at(frame.accZ, i, j));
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
        hf.values.assign(static_cast<std::size_t>(n) * n, 0.0f);
        return hf;
    };
    out.push_back(makeField("height"));
    if (withMask) out.push_back(makeField("mask"));
    const bool displaced = !frame.dispX.empty() && !frame.dispZ.empty();
    const double toSamples = n / frame.patchSize;
    tbb::parallel_for(tbb::blocked_range<int>(0, n), [&](const tbb::blocked_range<int>& r) {
        for (int k = r.begin(); k != r.end(); ++k) {
            for (int i = 0; i < n; ++i) {
                // In sample units world sample (i, k) sits over rest sample (i, k).
                double u = i, v = k;
                if (displaced) {
                    for (int s = 0; s < fixedPointSteps; ++s) {
                        const double du = samplePeriodic(frame.dispX, n, u, v) * toSamples;
                        const double dv = samplePeriodic(frame.dispZ, n, u, v) * toSamples;
                        u = i - du;
                        v = k - dv;
                    }
                }
                const std::size_t q = static_cast<std::size_t>(k) * n + i;
                out[0].values[q] = samplePeriodic(frame.height, n, u, v);
                if (withMask) out[1].values[q] = samplePeriodic(frame.foam, n, u, v);
            }
        }
    });
    return out;
}

glm::vec3 rotateXYZLookingAlong(const glm::dvec3& forward) {
    const double len = glm::length(forward);
    if (!(len > 0.0)) return glm::vec3(0.0f);
    const glm::dvec3 f = forward / len;
    // R = Ry(yaw) · Rx(pitch) maps −Z to (−cos p sin y, sin p, −cos p cos y).
    const double pitch = std::asin(std::max(-1.0, std::min(1.0, f.y)));
    const double horiz = std::sqrt(f.x * f.x + f.z * f.z);
    const double yaw = horiz > 1e-12 ? std::atan2(-f.x, -f.z) : 0.0;
    return glm::vec3(static_cast<float>(pitch * 180.0 / kPi), static_cast<float>(yaw * 180.0 / kPi),
                     0.0f);
}

glm::vec3 rotateXYZLookAt(const glm::dvec3& position, const glm::dvec3& target) {
    return rotateXYZLookingAlong(target - position);
}

glm::dvec3 sunDirection(double elevationDeg, double azimuthDeg) {
    const double e = elevationDeg * kPi / 180.0;
    const double a = azimuthDeg * kPi / 180.0;
    return {std::cos(e) * std::sin(a), std::sin(e), -std::cos(e) * std::cos(a)};
}

}  // namespace ocean
}  // namespace celwater
