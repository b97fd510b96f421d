// Tests of the FFT ocean (src/core/ocean): closed-form spectrum and dispersion values, the
// resolution-stable spectrum, loop period, determinism, analytic velocities, foam, mesh tiling.
#include "core/ocean/ocean.h"
#include "core/ocean/ocean_frame.h"

#include "core/math/xform.h"

#include <gtest/gtest.h>

#include <glm/geometric.hpp>
#include <nlohmann/json.hpp>
#include <tbb/task_arena.h>

#include <algorithm>
#include <cmath>
#include <complex>
#include <cstring>
#include <fstream>
#include <thread>
#include <vector>

using namespace celwater;
using namespace celwater::ocean;

namespace {

constexpr double kPi = 3.14159265358979323846;

OceanSettings smallSettings(int grid = 64) {
    OceanSettings s;
    s.grid = grid;
    s.seed = 11;
    return s;
}

bool sameBytes(const Field& a, const Field& b) {
    return a.size() == b.size() &&
           (a.empty() || std::memcmp(a.data(), b.data(), a.size() * sizeof(float)) == 0);
}

float maxAbs(const Field& f) {
    float m = 0.0f;
    for (float v : f) m = std::max(m, std::fabs(v));
    return m;
}

std::vector<const Field*> allFields(const OceanFrame& f) {
    return {&f.height, &f.dispX, &f.dispZ, &f.slopeX, &f.slopeZ, &f.dDxdx, &f.dDzdz,
            &f.dDxdz, &f.jacobian, &f.foam, &f.velX, &f.velY, &f.velZ, &f.accX, &f.accY,
            &f.accZ};
}

}  // namespace

class TestOcean : public ::testing::Test {};

TEST_F(TestOcean, DispersionDeepAndFiniteDepth) {
    const double g = kGravity;
    for (double k : {0.01, 0.1, 1.0, 10.0}) {
        EXPECT_DOUBLE_EQ(dispersion(k, 0.0), std::sqrt(g * k));
        EXPECT_DOUBLE_EQ(dispersion(k, 5.0), std::sqrt(g * k * std::tanh(k * 5.0)));
        EXPECT_DOUBLE_EQ(dispersionDerivative(k, 0.0), 0.5 * std::sqrt(g / k));
        // dω/dk against a central difference.
        const double h = 1e-6 * k;
        const double fd = (dispersion(k + h, 5.0) - dispersion(k - h, 5.0)) / (2.0 * h);
        EXPECT_NEAR(dispersionDerivative(k, 5.0), fd, 1e-6 * fd);
    }
    // Deep limit (k d >> 1) and shallow limit ω ≈ k √(g d) (k d << 1).
    EXPECT_NEAR(dispersion(1.0, 1000.0), std::sqrt(g), 1e-12);
    EXPECT_NEAR(dispersion(1e-4, 1.0), 1e-4 * std::sqrt(g), 1e-9);
    EXPECT_EQ(dispersion(0.0, 0.0), 0.0);
}

TEST_F(TestOcean, PhillipsMatchesFormula) {
    OceanSettings s;
    s.windSpeed = 12.0;
    s.windDirection = 30.0;
    s.smallWaveCutoff = 0.5;
    const glm::dvec2 k(0.1, 0.05);
    const double k1 = std::sqrt(0.1 * 0.1 + 0.05 * 0.05);
    const double lw = 144.0 / kGravity;
    const double kw = (0.1 * std::cos(kPi / 6.0) + 0.05 * std::sin(kPi / 6.0)) / k1;
    const double expected = kPhillipsAlpha / (2.0 * kPi) * std::exp(-1.0 / (k1 * k1 * lw * lw)) /
                            std::pow(k1, 4.0) * kw * kw * std::exp(-k1 * k1 * 0.25);
    EXPECT_NEAR(phillipsSpectrum(k, s), expected, 1e-12 * expected);
    EXPECT_EQ(phillipsSpectrum(glm::dvec2(0.0), s), 0.0);
}

TEST_F(TestOcean, PhillipsZeroAcrossTheWindAndCutOff) {
    OceanSettings s;
    s.windDirection = 30.0;
    const double a = 30.0 * kPi / 180.0;
    const glm::dvec2 across(-std::sin(a) * 0.2, std::cos(a) * 0.2);
    const glm::dvec2 along(std::cos(a) * 0.2, std::sin(a) * 0.2);
    EXPECT_LT(phillipsSpectrum(across, s), 1e-12 * phillipsSpectrum(along, s));
    // Up- and down-wind alike (|k̂·ŵ|²).
    EXPECT_DOUBLE_EQ(phillipsSpectrum(-along, s), phillipsSpectrum(along, s));
    // Small-wave cutoff: the ratio with and without is exp(−k² l²).
    OceanSettings c = s;
    s.smallWaveCutoff = 0.0;
    c.smallWaveCutoff = 0.3;
    const glm::dvec2 k(3.0, 1.0);
    EXPECT_NEAR(phillipsSpectrum(k, c) / phillipsSpectrum(k, s), std::exp(-10.0 * 0.09), 1e-12);
    // Waves much longer than U²/g are suppressed by exp(−1/(k Lw)²).
    const glm::dvec2 tiny = along * 0.01;
    EXPECT_LT(phillipsSpectrum(tiny, s), 1e-10 * phillipsSpectrum(along, s));
}

TEST_F(TestOcean, JonswapPeakFrequency) {
    const double u = 10.0, fetch = 1e5, g = kGravity;
    const double wp = jonswapPeakFrequency(u, fetch, g);
    EXPECT_NEAR(wp, 22.0 * std::cbrt(g * g / (u * fetch)), 1e-12);
    // The spectrum peaks at ωp.
    double best = 0.0, bestW = 0.0;
    for (double w = 0.2; w < 4.0; w += 1e-4) {
        const double v = jonswapFrequencySpectrum(w, u, fetch, 3.3, g);
        if (v > best) best = v, bestW = w;
    }
    EXPECT_NEAR(bestW, wp, 2e-3 * wp);
    // At the peak the enhancement is exactly γ (r = 1).
    EXPECT_NEAR(jonswapFrequencySpectrum(wp, u, fetch, 3.3, g) /
                    jonswapFrequencySpectrum(wp, u, fetch, 1.0, g),
                3.3, 1e-12);
    const double alpha = 0.076 * std::pow(u * u / (fetch * g), 0.22);
    EXPECT_NEAR(jonswapAlpha(u, fetch, g), alpha, 1e-15);
    EXPECT_NEAR(jonswapFrequencySpectrum(wp, u, fetch, 1.0, g),
                alpha * g * g * std::pow(wp, -5.0) * std::exp(-1.25), 1e-12);
    // The wavenumber form peaks near kp = ωp²/g (deep water), along the wind.
    OceanSettings s;
    s.spectrum = SpectrumType::Jonswap;
    s.windSpeed = u;
    s.fetch = fetch;
    s.windDirection = 0.0;
    s.smallWaveCutoff = 0.0;
    double bestK = 0.0;
    best = 0.0;
    for (double k = 0.005; k < 1.0; k += 1e-5) {
        // k·S(k) is the omnidirectional spectrum in k, whose peak maps to ωp.
        const double v = k * spectrumDensity(glm::dvec2(k, 0.0), s) / dispersionDerivative(k, 0.0);
        if (v > best) best = v, bestK = k;
    }
    EXPECT_NEAR(bestK, wp * wp / g, 2e-3 * bestK);
}

TEST_F(TestOcean, MatchesDirectSum) {
    // h(x) = Σ [h̃0(k) e^{iωt} + conj(h̃0(−k)) e^{−iωt}] e^{ik·x} over |n|, |m| < N/2, and
    // λD = Σ i λ k̂ h̃ e^{ik·x}, summed naively at a few samples x = (−L/2 + i L/N, ...).
    OceanSettings s = smallSettings(16);
    s.patchSize = 60.0;
    s.depth = 12.0;
    const Ocean ocean(s);
    const double t = 7.25;
    const OceanFrame f = ocean.evaluate(t);
    const double dk = 2.0 * kPi / s.patchSize;
    for (int sample : {0, 5, 77, 255}) {
        const int i = sample % 16, j = sample / 16;
        const double x = -0.5 * s.patchSize + i * s.patchSize / 16;
        const double z = -0.5 * s.patchSize + j * s.patchSize / 16;
        std::complex<double> h(0.0), dx(0.0), vy(0.0);
        for (int m = -7; m <= 7; ++m)
            for (int n = -7; n <= 7; ++n) {
                if (n == 0 && m == 0) continue;
                const double w = ocean.omega(n, m);
                const std::complex<double> a = waveAmplitude(n, m, s) * std::polar(1.0, w * t);
                const std::complex<double> b =
                    std::conj(waveAmplitude(-n, -m, s)) * std::polar(1.0, -w * t);
                const std::complex<double> e = std::polar(1.0, dk * (n * x + m * z));
                const double k = dk * std::sqrt(static_cast<double>(n * n + m * m));
                h += (a + b) * e;
                dx += std::complex<double>(0.0, s.choppiness * dk * n / k) * (a + b) * e;
                vy += std::complex<double>(0.0, w) * (a - b) * e;
            }
        const float scale = maxAbs(f.height);
        EXPECT_NEAR(h.imag(), 0.0, 1e-9);
        EXPECT_NEAR(f.height[sample], h.real(), 1e-5 * scale) << sample;
        EXPECT_NEAR(f.dispX[sample], dx.real(), 1e-5 * scale) << sample;
        EXPECT_NEAR(f.velY[sample], vy.real(), 1e-5 * maxAbs(f.velY)) << sample;
    }
}

TEST_F(TestOcean, LoopPeriodRepeats) {
    OceanSettings s = smallSettings();
    s.loopPeriod = 8.0;
    const Ocean ocean(s);
    const double w0 = 2.0 * kPi / 8.0;
    for (int n : {1, 3, 17})
        for (int m : {0, -5, 30}) {
            const double q = ocean.omega(n, m) / w0;
            EXPECT_NEAR(q, std::round(q), 1e-9);
            EXPECT_GE(q, 1.0);
        }
    const OceanFrame a = ocean.evaluate(1.3);
    const OceanFrame b = ocean.evaluate(1.3 + 8.0);
    const OceanFrame c = ocean.evaluate(1.3 + 5.0 * 8.0);
    const auto fa = allFields(a), fb = allFields(b), fc = allFields(c);
    for (std::size_t f = 0; f < fa.size(); ++f) {
        const float tol = 4e-6f * std::max(1.0f, maxAbs(*fa[f]));
        for (std::size_t q = 0; q < fa[f]->size(); ++q) {
            ASSERT_NEAR((*fa[f])[q], (*fb[f])[q], tol) << "field " << f << " sample " << q;
            ASSERT_NEAR((*fa[f])[q], (*fc[f])[q], tol) << "field " << f << " sample " << q;
        }
    }
    // And it does move in between.
    const OceanFrame mid = ocean.evaluate(1.3 + 4.0);
    EXPECT_GT(std::fabs(mid.height[100] - a.height[100]) +
                  std::fabs(mid.height[900] - a.height[900]),
              1e-3f);
}

TEST_F(TestOcean, SpectrumIsResolutionStable) {
    OceanSettings lo = smallSettings(64);
    OceanSettings hi = smallSettings(128);
    // Wave amplitudes are a function of the wave vector only.
    for (int n = -31; n < 32; n += 5)
        for (int m = -31; m < 32; m += 3) {
            EXPECT_EQ(waveAmplitude(n, m, lo), waveAmplitude(n, m, hi));
        }
    // The heights: with the waves above the 64-grid's Nyquist cut away, the 128 grid's even
    // samples equal the 64 grid's samples (same points, same waves).
    lo.smallWaveCutoff = hi.smallWaveCutoff = 4.0;
    const Ocean oceanLo(lo), oceanHi(hi);
    EXPECT_EQ(oceanLo.omega(7, -3), oceanHi.omega(7, -3));
    const OceanFrame a = oceanLo.evaluate(3.0, kDisplacement);
    const OceanFrame b = oceanHi.evaluate(3.0, kDisplacement);
    const float scale = maxAbs(a.height);
    ASSERT_GT(scale, 0.05f);
    double worst = 0.0;
    for (int j = 0; j < 64; ++j)
        for (int i = 0; i < 64; ++i) {
            const std::size_t qa = static_cast<std::size_t>(j) * 64 + i;
            const std::size_t qb = static_cast<std::size_t>(2 * j) * 128 + 2 * i;
            worst = std::max(worst, static_cast<double>(std::fabs(a.height[qa] - b.height[qb])));
            worst = std::max(worst, static_cast<double>(std::fabs(a.dispX[qa] - b.dispX[qb])));
        }
    EXPECT_LT(worst, 1e-4 * scale);
    // A different patch of the same seed still differs (the test is not vacuous).
    EXPECT_GT(std::fabs(a.height[0] - a.height[1000]), 1e-4f);
}

TEST_F(TestOcean, DeterministicAndSeeded) {
    const OceanSettings s = smallSettings(128);
    const Ocean one(s), two(s);
    const OceanFrame a = one.evaluate(41.7);
    const OceanFrame b = two.evaluate(41.7);
    OceanFrame c;
    tbb::task_arena single(1);
    single.execute([&] { c = one.evaluate(41.7); });
    const auto fa = allFields(a), fb = allFields(b), fc = allFields(c);
    for (std::size_t f = 0; f < fa.size(); ++f) {
        EXPECT_TRUE(sameBytes(*fa[f], *fb[f])) << "field " << f;
        EXPECT_TRUE(sameBytes(*fa[f], *fc[f])) << "field " << f << " (one thread)";
    }
    // Concurrent calls on one Ocean give the same bytes as sequential ones.
    std::vector<OceanFrame> frames(4);
    std::vector<std::thread> threads;
    for (int t = 0; t < 4; ++t)
        threads.emplace_back([&, t] { frames[t] = one.evaluate(t == 2 ? 41.7 : 10.0 + t); });
    for (auto& th : threads) th.join();
    EXPECT_TRUE(sameBytes(frames[2].height, a.height));
    EXPECT_TRUE(sameBytes(frames[0].foam, one.evaluate(10.0).foam));

    OceanSettings other = s;
    other.seed = 12;
    const OceanFrame d = Ocean(other).evaluate(41.7);
    EXPECT_FALSE(sameBytes(a.height, d.height));
}

TEST_F(TestOcean, VelocityAndAccelerationAreTimeDerivatives) {
    OceanSettings s = smallSettings(64);
    s.depth = 30.0;
    const Ocean ocean(s);
    const double t = 12.5, h = 1e-2;
    const OceanFrame f = ocean.evaluate(t);
    const OceanFrame p = ocean.evaluate(t + h, kDisplacement | kVelocity);
    const OceanFrame m = ocean.evaluate(t - h, kDisplacement | kVelocity);
    const float vs = maxAbs(f.velY), as = maxAbs(f.accY);
    ASSERT_GT(vs, 0.1f);
    for (std::size_t q = 0; q < f.size(); q += 7) {
        auto d = [&](const Field& a, const Field& b) { return (a[q] - b[q]) / (2.0 * h); };
        EXPECT_NEAR(f.velY[q], d(p.height, m.height), 2e-3 * vs) << q;
        EXPECT_NEAR(f.velX[q], d(p.dispX, m.dispX), 2e-3 * vs) << q;
        EXPECT_NEAR(f.velZ[q], d(p.dispZ, m.dispZ), 2e-3 * vs) << q;
        EXPECT_NEAR(f.accY[q], d(p.velY, m.velY), 2e-3 * as) << q;
        EXPECT_NEAR(f.accX[q], d(p.velX, m.velX), 2e-3 * as) << q;
    }
    // The mesh carries the same analytic values.
    const SurfaceMesh mesh = buildSurfaceMesh(f);
    EXPECT_EQ(mesh.velocities[5 * 65 + 3].y, f.velY[5 * 64 + 3]);
    EXPECT_EQ(mesh.accelerations[5 * 65 + 3].x, f.accX[5 * 64 + 3]);
}

TEST_F(TestOcean, SlopesAndNormals) {
    OceanSettings s = smallSettings(128);
    s.smallWaveCutoff = 6.0;  // smooth waves, so grid differences approximate derivatives
    s.choppiness = 0.0;
    const OceanFrame f = Ocean(s).evaluate(5.0);
    const double dx = f.spacing();
    const float ss = std::max(maxAbs(f.slopeX), maxAbs(f.slopeZ));
    ASSERT_GT(ss, 1e-3f);
    for (int j = 1; j < 127; j += 9)
        for (int i = 1; i < 127; i += 7) {
            const std::size_t q = static_cast<std::size_t>(j) * 128 + i;
            EXPECT_NEAR(f.slopeX[q], (f.height[q + 1] - f.height[q - 1]) / (2 * dx), 0.03 * ss);
            EXPECT_NEAR(f.slopeZ[q], (f.height[q + 128] - f.height[q - 128]) / (2 * dx),
                        0.03 * ss);
        }
    // Without choppiness the normal is (−∂h/∂x, 1, −∂h/∂z) normalised.
    const SurfaceMesh mesh = buildSurfaceMesh(f);
    const std::size_t q = 40 * 128 + 17;
    const glm::vec3 expected = glm::normalize(glm::vec3(-f.slopeX[q], 1.0f, -f.slopeZ[q]));
    const glm::vec3 got = mesh.normals[40 * 129 + 17];
    EXPECT_NEAR(got.x, expected.x, 1e-6);
    EXPECT_NEAR(got.y, expected.y, 1e-6);
    EXPECT_NEAR(got.z, expected.z, 1e-6);
}

TEST_F(TestOcean, FoamInRangeOnCompressedCrests) {
    const OceanSettings s = smallSettings(128);
    const OceanFrame f = Ocean(s).evaluate(41.7);
    std::size_t foamy = 0;
    double hFoam = 0.0, hAll = 0.0;
    for (std::size_t q = 0; q < f.size(); ++q) {
        ASSERT_GE(f.foam[q], 0.0f);
        ASSERT_LE(f.foam[q], 1.0f);
        const float raw = static_cast<float>((s.foamThreshold - f.jacobian[q]) * s.foamGain);
        const float expected = std::min(1.0f, std::max(0.0f, raw));
        ASSERT_NEAR(f.foam[q], expected, 1e-6f);
        hAll += f.height[q];
        if (f.foam[q] > 0.0f) ++foamy, hFoam += f.height[q];
    }
    // Some whitecaps, not a white sea; they sit high (λ > 0 compresses the crests).
    EXPECT_GT(foamy, f.size() / 200);
    EXPECT_LT(foamy, f.size() / 4);
    EXPECT_GT(hFoam / foamy, hAll / f.size() + 0.3);
}

TEST_F(TestOcean, MeshTilesSeamlessly) {
    const OceanSettings s = smallSettings(64);
    const OceanFrame f = Ocean(s).evaluate(2.0);
    const double lp = s.patchSize;
    for (int meshGrid : {0, 48}) {
        const SurfaceMesh mesh = buildSurfaceMesh(f, meshGrid);
        const int m = meshGrid > 0 ? meshGrid : 64;
        ASSERT_EQ(mesh.nu, m + 1);
        ASSERT_EQ(mesh.nv, m + 1);
        ASSERT_EQ(mesh.points.size(), static_cast<std::size_t>((m + 1) * (m + 1)));
        for (int j = 0; j <= m; ++j) {
            const glm::vec3 first = mesh.points[static_cast<std::size_t>(j) * (m + 1)];
            const glm::vec3 last = mesh.points[static_cast<std::size_t>(j) * (m + 1) + m];
            EXPECT_NEAR(last.x - first.x, lp, 1e-4);
            EXPECT_EQ(last.y, first.y);
            EXPECT_NEAR(last.z, first.z, 1e-5);
        }
        for (int i = 0; i <= m; ++i) {
            const glm::vec3 first = mesh.points[i];
            const glm::vec3 last = mesh.points[static_cast<std::size_t>(m) * (m + 1) + i];
            EXPECT_NEAR(last.z - first.z, lp, 1e-4);
            EXPECT_EQ(last.y, first.y);
        }
        EXPECT_EQ(mesh.st.front(), glm::vec2(0.0f, 0.0f));
        EXPECT_EQ(mesh.st.back(), glm::vec2(1.0f, 1.0f));
        for (const glm::vec2& st : mesh.st) {
            ASSERT_GE(std::min(st.x, st.y), 0.0f);
            ASSERT_LE(std::max(st.x, st.y), 1.0f);
        }
        for (const glm::vec3& n : mesh.normals) ASSERT_NEAR(glm::length(n), 1.0f, 1e-5f);
    }
    // Rest positions cover [−L/2, L/2]: vertex (0, 0) is displaced from (−L/2, −L/2).
    const SurfaceMesh mesh = buildSurfaceMesh(f);
    EXPECT_NEAR(mesh.points[0].x, -0.5 * lp + f.dispX[0], 1e-4);
    EXPECT_NEAR(mesh.points[0].z, -0.5 * lp + f.dispZ[0], 1e-4);
}

TEST_F(TestOcean, TextureLayersAreStSpace) {
    const OceanFrame f = Ocean(smallSettings(64)).evaluate(2.0);
    const int r = 32;
    const TextureLayer d = displacementLayer(f, r);
    const TextureLayer foam = foamLayer(f, r);
    EXPECT_EQ(d.name, "displacement");
    EXPECT_EQ(d.materialInput, "displacement");
    EXPECT_FALSE(d.hasColor);
    EXPECT_EQ(d.image.channels, (std::vector<std::string>{"dx", "dy", "dz"}));
    EXPECT_EQ(foam.materialInput, "diffuse");
    EXPECT_EQ(foam.image.channels, std::vector<std::string>{"foam"});
    ASSERT_EQ(d.image.width, r);
    ASSERT_EQ(d.image.height, r);
    // Bottom-left texel is near st (0, 0), i.e. rest (−L/2, −L/2); the top row is st.y ≈ 1.
    const double n = 64;
    EXPECT_EQ(d.image.at(0, r - 1, 1), samplePeriodic(f.height, 64, 0.5 / r * n, 0.5 / r * n));
    EXPECT_EQ(d.image.at(3, 0, 0), samplePeriodic(f.dispX, 64, 3.5 / r * n, (1 - 0.5 / r) * n));
    EXPECT_EQ(foam.image.at(7, 9, 0),
              samplePeriodic(f.foam, 64, 7.5 / r * n, (1 - 9.5 / r) * n));
    // Periodic bilinear sampling: integer coordinates hit samples, wrap-around is seamless.
    EXPECT_EQ(samplePeriodic(f.height, 64, 5.0, 7.0), f.height[7 * 64 + 5]);
    EXPECT_EQ(samplePeriodic(f.height, 64, 5.0 + 64.0, 7.0 - 128.0), f.height[7 * 64 + 5]);
}

TEST_F(TestOcean, WorldHeightFields) {
    OceanSettings s = smallSettings(64);
    s.choppiness = 0.0;
    const OceanFrame flat = Ocean(s).evaluate(2.0);
    const auto plain = worldHeightFields(flat);
    ASSERT_EQ(plain.size(), 2u);
    EXPECT_EQ(plain[0].name, "height");
    EXPECT_EQ(plain[1].name, "mask");
    EXPECT_EQ(plain[0].nx, 64);
    EXPECT_DOUBLE_EQ(plain[0].voxelSize, s.patchSize / 64);
    EXPECT_DOUBLE_EQ(plain[0].origin.x, -0.5 * s.patchSize);
    // Without choppiness the world height is the rest height.
    for (std::size_t q = 0; q < flat.size(); ++q) ASSERT_EQ(plain[0].values[q], flat.height[q]);
    // With choppiness the sample over world X is h at the rest point that moved to X.
    s.choppiness = 1.0;
    const OceanFrame f = Ocean(s).evaluate(2.0);
    const auto hf = worldHeightFields(f, 8);
    const double toSamples = 64 / s.patchSize;
    double worst = 0.0;
    for (std::size_t q = 0; q < f.size(); q += 13) {
        const int i = static_cast<int>(q % 64), k = static_cast<int>(q / 64);
        if (f.jacobian[q] < 0.3f) continue;  // near folds the inverse is not unique
        // Converge the rest point with many more steps and compare heights.
        double u = i, v = k;
        for (int it = 0; it < 50; ++it) {
            u = i - samplePeriodic(f.dispX, 64, u, v) * toSamples;
            v = k - samplePeriodic(f.dispZ, 64, u, v) * toSamples;
        }
        const double x = u + samplePeriodic(f.dispX, 64, u, v) * toSamples;
        ASSERT_NEAR(x, i, 1e-3);
        const float want = samplePeriodic(f.height, 64, u, v);
        worst = std::max(worst, static_cast<double>(std::fabs(hf[0].values[q] - want)));
    }
    EXPECT_LT(worst, 2e-2);
}

TEST_F(TestOcean, FastPathsMatchTheSampler) {
    // Texture maps at resolution = grid, the mesh at mesh_grid = grid and the height fields
    // skip the general sampler; their values are still exactly its values.
    OceanSettings s = smallSettings(64);
    s.choppiness = 1.6;
    const OceanFrame f = Ocean(s).evaluate(9.0);
    const int n = 64;
    const TextureLayer d = displacementLayer(f, n);
    for (int py = 0; py < n; ++py)
        for (int px = 0; px < n; ++px) {
            const double u = (px + 0.5) / n * n, v = (1.0 - (py + 0.5) / n) * n;
            ASSERT_EQ(d.image.at(px, py, 0), samplePeriodic(f.dispX, n, u, v)) << px << " " << py;
            ASSERT_EQ(d.image.at(px, py, 1), samplePeriodic(f.height, n, u, v));
            ASSERT_EQ(d.image.at(px, py, 2), samplePeriodic(f.dispZ, n, u, v));
        }
    const double toSamples = n / s.patchSize;
    for (int steps : {0, 1, 4}) {
        const auto hf = worldHeightFields(f, steps);
        for (int k = 0; k < n; k += 3)
            for (int i = 0; i < n; i += 5) {
                double u = i, v = k;
                for (int it = 0; it < steps; ++it) {
                    const double du = samplePeriodic(f.dispX, n, u, v) * toSamples;
                    const double dv = samplePeriodic(f.dispZ, n, u, v) * toSamples;
                    u = i - du;
                    v = k - dv;
                }
                const std::size_t q = static_cast<std::size_t>(k) * n + i;
                ASSERT_EQ(hf[0].values[q], samplePeriodic(f.height, n, u, v)) << steps << " " << q;
                ASSERT_EQ(hf[1].values[q], samplePeriodic(f.foam, n, u, v)) << steps << " " << q;
            }
    }
    const SurfaceMesh mesh = buildSurfaceMesh(f, 40);
    const glm::vec3 p = mesh.points[7 * 41 + 40];
    EXPECT_EQ(p.y, samplePeriodic(f.height, n, 40 * (64.0 / 40), 7 * (64.0 / 40)));
}

TEST_F(TestOcean, LookAtRotation) {
    // rotateXYZ (X first, then Y, then Z) applied to the camera's −Z.
    auto forward = [](const glm::vec3& r) {
        const double p = r.x * kPi / 180.0, y = r.y * kPi / 180.0;
        return glm::dvec3(-std::cos(p) * std::sin(y), std::sin(p), -std::cos(p) * std::cos(y));
    };
    const glm::vec3 r = rotateXYZLookAt({0, 10, 0}, {0, 0, -120});
    EXPECT_NEAR(r.x, std::atan2(-10.0, 120.0) * 180.0 / kPi, 1e-4);
    EXPECT_NEAR(r.y, 0.0, 1e-6);
    EXPECT_EQ(r.z, 0.0f);
    for (const glm::dvec3& d :
         {glm::dvec3(1, 0, 0), glm::dvec3(-2, -1, 3), glm::dvec3(0.3, 2, -1)}) {
        const glm::dvec3 got = forward(rotateXYZLookingAlong(d));
        const glm::dvec3 want = glm::normalize(d);
        EXPECT_NEAR(got.x, want.x, 1e-6);
        EXPECT_NEAR(got.y, want.y, 1e-6);
        EXPECT_NEAR(got.z, want.z, 1e-6);
    }
    const glm::dvec3 sun = sunDirection(90.0, 0.0);
    EXPECT_NEAR(sun.y, 1.0, 1e-12);
    const glm::dvec3 east = sunDirection(0.0, 90.0);
    EXPECT_NEAR(east.x, 1.0, 1e-12);
    EXPECT_NEAR(sunDirection(0.0, 0.0).z, -1.0, 1e-12);
}

TEST_F(TestOcean, SchemaDefaultsMatchCore) {
    std::ifstream in(std::string(CELWATER_SOURCE_DIR) + "/schemas/effects/ocean.schema.json");
    ASSERT_TRUE(in.good());
    const nlohmann::json schema = nlohmann::json::parse(in);
    EXPECT_EQ(schema.at("additionalProperties"), false);
    // The wave parameters are the shared fragment every effect on the ocean includes.
    EXPECT_EQ(schema.at("x-include-properties").at(0), "shared/ocean_waves.json");
    std::ifstream waves(std::string(CELWATER_SOURCE_DIR) + "/schemas/shared/ocean_waves.json");
    ASSERT_TRUE(waves.good());
    const nlohmann::json shared = nlohmann::json::parse(waves);
    const auto& p = shared.at("properties");
    for (auto it = p.begin(); it != p.end(); ++it) {
        EXPECT_TRUE(it.value().contains("description")) << it.key();
        EXPECT_TRUE(it.value().contains("default")) << it.key();
    }
    const OceanSettings d;
    EXPECT_EQ(p.at("grid").at("default").get<int>(), d.grid);
    EXPECT_EQ(p.at("patch_size").at("default").get<double>(), d.patchSize);
    EXPECT_EQ(p.at("wind_speed").at("default").get<double>(), d.windSpeed);
    EXPECT_EQ(p.at("wind_direction").at("default").get<double>(), d.windDirection);
    EXPECT_EQ(p.at("spectrum").at("default").get<std::string>(), "phillips");
    EXPECT_EQ(p.at("jonswap_gamma").at("default").get<double>(), d.jonswapGamma);
    EXPECT_EQ(p.at("fetch").at("default").get<double>(), d.fetch);
    EXPECT_EQ(p.at("small_wave_cutoff").at("default").get<double>(), d.smallWaveCutoff);
    EXPECT_EQ(p.at("choppiness").at("default").get<double>(), d.choppiness);
    EXPECT_EQ(p.at("depth").at("default").get<double>(), d.depth);
    EXPECT_EQ(p.at("amplitude").at("default").get<double>(), d.amplitude);
    EXPECT_EQ(p.at("loop_period").at("default").get<double>(), d.loopPeriod);
    EXPECT_EQ(p.at("foam_threshold").at("default").get<double>(), d.foamThreshold);
    EXPECT_EQ(p.at("foam_gain").at("default").get<double>(), d.foamGain);
}

TEST_F(TestOcean, RejectsBadGrid) {
    OceanSettings s;
    s.grid = 100;
    EXPECT_THROW(Ocean{s}, std::invalid_argument);
    s.grid = 64;
    s.patchSize = 0.0;
    EXPECT_THROW(Ocean{s}, std::invalid_argument);
}

TEST_F(TestOcean, SimdFftAgreesWithTheScalarOneToRoundOff) {
    OceanSettings s;
    s.grid = 128;
    s.seed = 5;
    OceanSettings fast = s;
    fast.simdFft = true;
    const OceanFrame a = Ocean(s).evaluate(3.25);
    const OceanFrame b = Ocean(fast).evaluate(3.25);
    ASSERT_EQ(a.height.size(), b.height.size());
    float scale = 0.0f, worst = 0.0f;
    for (std::size_t i = 0; i < a.height.size(); ++i) {
        scale = std::max(scale, std::abs(a.height[i]));
        worst = std::max(worst, std::abs(a.height[i] - b.height[i]));
    }
    EXPECT_GT(scale, 0.1f);
    EXPECT_LT(worst, 1e-5f * scale);  // the same waves; only the summation order differs
}

// A world region on the patch's own lattice, larger than the patch (the wake's height square),
// is copied from the N² world samples; shifted off the lattice by 10⁻⁵ samples it takes the
// general path, sample by sample. Both give the same heights and masks (within what the shift
// moves them), so the copy is indexed right, including its wrap and a negative origin.
TEST_F(TestOcean, RegionOnTheLatticeEqualsTheRegionSampledPointByPoint) {
    OceanSettings s = smallSettings(32);
    s.patchSize = 64.0;
    const Ocean ocean(s);
    const OceanFrame f = ocean.evaluate(3.5);
    const double spacing = s.patchSize / 32;
    const glm::dvec2 origin = glm::dvec2(-0.5 * s.patchSize) + glm::dvec2(-7.0, 12.0) * spacing;
    const auto onLattice = regionHeightFields(f, origin, spacing, 41, 37);
    const auto general = regionHeightFields(f, origin + 1e-5 * spacing, spacing, 41, 37);
    ASSERT_EQ(onLattice.size(), 2u);
    ASSERT_EQ(general.size(), 2u);
    for (std::size_t g = 0; g < 2; ++g) {
        ASSERT_EQ(onLattice[g].values.size(), general[g].values.size());
        double worst = 0.0;
        for (std::size_t q = 0; q < general[g].values.size(); ++q)
            worst = std::max(worst, double(std::abs(onLattice[g].values[q] - general[g].values[q])));
        EXPECT_LT(worst, 1e-3) << onLattice[g].name;
    }
    // Not vacuous: one sample over, the heights differ by far more.
    const auto shifted = regionHeightFields(f, origin + glm::dvec2(spacing, 0.0), spacing, 41, 37);
    double moved = 0.0;
    for (std::size_t q = 0; q < shifted[0].values.size(); ++q)
        moved = std::max(moved, double(std::abs(shifted[0].values[q] - general[0].values[q])));
    EXPECT_GT(moved, 1e-2);
}

TEST_F(TestOcean, MapsLargerThanTheGridAreTheSamplersValuesAndReuseOverwritesWhole) {
    // Maps finer than the grid lerp each texel row between two grid rows lerped once (the
    // wake's 2048² maps from a 512² grid): still exactly samplePeriodic at every texel, at a
    // power-of-two ratio and at one that is not; written into an image holding other values.
    OceanSettings s = smallSettings(32);
    s.choppiness = 1.6;
    const OceanFrame f = Ocean(s).evaluate(5.0);
    const int n = 32;
    for (int r : {128, 80}) {
        TextureLayer d;
        d.image = Image(r, r, {"dx", "dy", "dz"}, 7.0f);  // same size: reused, must be overwritten
        displacementLayerInto(f, r, d);
        TextureLayer foam;
        foam.image = Image(3, 5, {"x"}, 1.0f);  // another size: made anew
        foamLayerInto(f, r, foam);
        EXPECT_EQ(d.name, "displacement");
        EXPECT_EQ(foam.image.channels, std::vector<std::string>{"foam"});
        ASSERT_EQ(d.image.pixels.size(), static_cast<std::size_t>(r) * r * 3);
        for (int py = 0; py < r; ++py)
            for (int px = 0; px < r; ++px) {
                const double u = (px + 0.5) / r * n, v = (1.0 - (py + 0.5) / r) * n;
                ASSERT_EQ(d.image.at(px, py, 0), samplePeriodic(f.dispX, n, u, v)) << r << " " << px << " " << py;
                ASSERT_EQ(d.image.at(px, py, 1), samplePeriodic(f.height, n, u, v));
                ASSERT_EQ(d.image.at(px, py, 2), samplePeriodic(f.dispZ, n, u, v));
                ASSERT_EQ(foam.image.at(px, py, 0), samplePeriodic(f.foam, n, u, v));
            }
        // A layer without the field: that channel is 0, even in a reused image.
        OceanFrame flat = f;
        flat.dispZ.clear();
        displacementLayerInto(flat, r, d);
        for (int q = 0; q < r * r; q += 17) ASSERT_EQ(d.image.pixels[q * 3 + 2], 0.0f);
    }
}

TEST_F(TestOcean, RowSamplesAreTheSamplersValues) {
    // Along rotated lines of small steps (floors followed along the line) and of large ones,
    // through the foam's zeros and non-zeros, negative coordinates included.
    OceanSettings s = smallSettings(32);
    s.choppiness = 2.5;  // plenty of foam
    const OceanFrame f = Ocean(s).evaluate(3.0);
    const int n = 32;
    ASSERT_GT(*std::max_element(f.foam.begin(), f.foam.end()), 0.0f);
    ASSERT_EQ(*std::min_element(f.foam.begin(), f.foam.end()), 0.0f);
    std::vector<float> out(700);
    for (double du : {0.137, -0.91, 1.0, 3.7})
        for (double dv : {0.05, -0.33, 2.2}) {
            samplePeriodicRow(f.foam, n, -40.3, 17.9, du, dv, 700, out.data());
            for (int k = 0; k < 700; ++k)
                ASSERT_EQ(out[k], samplePeriodic(f.foam, n, -40.3 + k * du, 17.9 + k * dv))
                    << du << " " << dv << " " << k;
            samplePeriodicRow(f.height, n, 3.0, -5.0, du, dv, 200, out.data(), 3);
            for (int k = 0; k < 200; ++k)
                ASSERT_EQ(out[k * 3], samplePeriodic(f.height, n, 3.0 + k * du, -5.0 + k * dv));
        }
}

TEST_F(TestOcean, RegionMeshOnTheSamplesIsTheLerpedMeshAndReuseOverwritesWhole) {
    // A region with more vertices than the patch has samples, its vertices on the samples
    // (normals from the samples' normals) and one off them, into a mesh holding another frame.
    OceanSettings s = smallSettings(16);
    s.patchSize = 64.0;  // sample coordinates exact in binary: the vertices fall on the samples
    const OceanFrame f = Ocean(s).evaluate(2.0);
    const double spacing = f.spacing(), toSamples = 16 / f.patchSize;
    const glm::dvec2 lo(-3 * spacing - 0.5 * f.patchSize, 5 * spacing - 0.5 * f.patchSize);
    for (const glm::dvec2 shift : {glm::dvec2(0.0), glm::dvec2(0.3 * spacing, 0.0)}) {
        const glm::dvec2 a = lo + shift, b = a + 39.0 * spacing;
        SurfaceMesh reused = buildRegionMesh(Ocean(s).evaluate(7.0), a, b, 40, 40);
        buildRegionMeshInto(f, a, b, 40, 40, reused);
        ASSERT_EQ(reused.points.size(), 1600u);
        for (int j = 0; j < 40; ++j)
            for (int i = 0; i < 40; ++i) {
                const std::size_t q = static_cast<std::size_t>(j) * 40 + i;
                const double x = a.x + (b.x - a.x) * i / 39, z = a.y + (b.y - a.y) * j / 39;
                const double u = (x + 0.5 * f.patchSize) * toSamples;
                const double v = (z + 0.5 * f.patchSize) * toSamples;
                ASSERT_EQ(reused.points[q].y, samplePeriodic(f.height, 16, u, v)) << q;
                ASSERT_EQ(reused.velocities[q].y, samplePeriodic(f.velY, 16, u, v)) << q;
                const float hx = samplePeriodic(f.slopeX, 16, u, v), hz = samplePeriodic(f.slopeZ, 16, u, v);
                const float dxx = samplePeriodic(f.dDxdx, 16, u, v), dzz = samplePeriodic(f.dDzdz, 16, u, v);
                const float dxz = samplePeriodic(f.dDxdz, 16, u, v);
                const glm::vec3 nrm = glm::cross(glm::vec3(dxz, hz, 1.0f + dzz), glm::vec3(1.0f + dxx, hx, dxz));
                ASSERT_EQ(reused.normals[q], nrm / glm::length(nrm)) << q;
            }
    }
}
