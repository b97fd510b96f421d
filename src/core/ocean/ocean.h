// celwater — FFT random-wave ocean (Mastin, Watterberg, Mareda 1987; Tessendorf, "Simulating
// Ocean Water", 2001): a periodic square patch of water whose height, choppy horizontal
// displacement, slopes, velocities, accelerations and Jacobian foam are pure functions of time.
//
// Note — the sums. Wave vectors sit on the lattice k = 2π(n, m) / L, |n|, |m| < N/2 (n along +X,
// m along +Z; the Nyquist row and column are left empty so the output is a true real sum).
//   h̃(k, t) = h̃0(k) e^{iωt} + conj(h̃0(−k)) e^{−iωt}                      (Hermitian: real h)
//   h(x, t)  = Σ h̃(k, t) e^{ik·x}
//   D(x, t)  = Σ i (k/|k|) h̃(k, t) e^{ik·x}   rest point x moves to x + λD (λ = choppiness);
//              D points towards the crests, so λ > 0 sharpens crests and flattens troughs.
//   h̃0(k)    = (ξr + iξi) · √S(k) · Δk / 2,  Δk = 2π/L, (ξr, ξi) standard normal,
// so that E|h̃(k)|² = (S(k) + S(−k)) Δk² / 2 and Var h ≈ ∫ S(k) d²k. S is the directional
// wavenumber spectrum in m⁴ (Phillips or JONSWAP, below), times amplitude².
// (ξr, ξi) come from CounterRng(hashKeys(seed, {n, m})): a wave's amplitude and phase depend
// on its integer wave vector and the seed only, never on N. Raising N adds finer waves and keeps
// every coarser one, so a 64² preview predicts the shape of the 2048² final.
// Dispersion: ω² = g k tanh(k d) (finite depth d; deep water ω² = g k when d <= 0). With a loop
// period T, ω is rounded to a non-zero multiple of 2π/T, so the animation repeats exactly.
//
// Details — the patch samples x = (−L/2 + i L/N, −L/2 + j L/N), i, j in [0, N); every field of
// an OceanFrame is row-major `[j * N + i]` (j along +Z). h̃0 and ω are computed once in the
// constructor, as are the FFTW (float, FFTW_ESTIMATE) plans, under a process-wide lock. Each
// inverse FFT is two passes of 1-D plans (columns c2c, then rows c2r) run with the new-array
// execute functions on per-thread buffers, so one Ocean serves any number of threads at once.
// The per-mode time evolution runs in tbb::parallel_for over modes and the inverse FFTs one
// field per task: every value is written by one task in a fixed order, so the results are
// bit-identical for any thread count and evaluation order. sin/cos of the phases use a fixed
// polynomial, not libm.
#ifndef CELWATER_CORE_OCEAN_OCEAN_H
#define CELWATER_CORE_OCEAN_OCEAN_H

#include <celwater/effect.h>

#include <glm/vec2.hpp>

#include <complex>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <new>
#include <stdexcept>
#include <vector>

namespace celwater {
namespace ocean {

/// Standard gravity, m/s².
constexpr double kGravity = 9.81;
/// Phillips' constant α of the equilibrium range (Phillips 1958), dimensionless.
constexpr double kPhillipsAlpha = 0.0081;

enum class SpectrumType { Phillips, Jonswap };

/// Everything that defines the water. Units: meters, seconds, degrees.
struct OceanSettings {
    int grid = 256;                 ///< N, samples per side, a power of two in [8, 4096]
    double patchSize = 200.0;       ///< L, side of the periodic patch, m
    double windSpeed = 12.0;        ///< U, m/s (10 m above the sea)
    double windDirection = 90.0;    ///< degrees from +X towards +Z (90 = wind blowing to +Z)
    SpectrumType spectrum = SpectrumType::Phillips;
    double jonswapGamma = 3.3;      ///< JONSWAP peak enhancement γ, >= 1
    double fetch = 100000.0;        ///< JONSWAP fetch F, m
    double smallWaveCutoff = 0.1;   ///< l, m: S is multiplied by exp(−k² l²)
    double choppiness = 1.3;        ///< λ, horizontal displacement scale, >= 0
    double depth = 0.0;             ///< d, m; <= 0 means deep water
    double amplitude = 1.0;         ///< scale on every wave height (spectrum × amplitude²)
    double loopPeriod = 0.0;        ///< T, s; 0 = no looping
    double foamThreshold = 0.75;    ///< foam where the Jacobian J falls below this
    double foamGain = 3.0;          ///< foam = clamp((threshold − J) · gain, 0, 1)
    double gravity = kGravity;      ///< g, m/s²
    std::uint64_t seed = 0;
    /// FFTW's SIMD codelets: ~2.4× faster FFTs, but the last bits of a frame then depend on the
    /// CPU features of the machine (AVX2+FMA round differently from SSE2). Off: the same bytes
    /// on every x86-64 node.
    bool simdFft = false;
};

/// Angular frequency ω(k) = √(g k tanh(k d)), rad/s, for wavenumber k (rad/m) and depth d (m);
/// d <= 0 gives deep water √(g k). k <= 0 gives 0.
double dispersion(double k, double depth, double gravity = kGravity);

/// dω/dk, m/s (group velocity) for the same dispersion relation. k <= 0 gives the shallow limit.
double dispersionDerivative(double k, double depth, double gravity = kGravity);

/// ω rounded to the nearest multiple of 2π/T, at least one multiple when ω > 0
/// (Tessendorf §4.2, "looping in time"). T <= 0 returns ω unchanged.
double quantiseFrequency(double omega, double loopPeriod);

/// Tessendorf's Phillips spectrum, m⁴:
///   P(k) = A · exp(−1/(k Lw)²) / k⁴ · |k̂·ŵ|² · exp(−k² l²),  A = α / (2π), Lw = U²/g,
/// whose omnidirectional form (α/2) k⁻³ is Phillips' equilibrium range. 0 at k = 0.
/// `k` is the wave vector (kx, kz) in rad/m; ŵ from settings.windDirection; l = smallWaveCutoff.
double phillipsSpectrum(const glm::dvec2& k, const OceanSettings& settings);

/// JONSWAP peak angular frequency ωp = 22 (g² / (U F))^(1/3), rad/s (Hasselmann et al. 1973).
double jonswapPeakFrequency(double windSpeed, double fetch, double gravity = kGravity);
/// JONSWAP α = 0.076 (U² / (F g))^0.22, dimensionless.
double jonswapAlpha(double windSpeed, double fetch, double gravity = kGravity);
/// JONSWAP frequency spectrum, m² s:
///   S(ω) = α g² ω⁻⁵ exp(−5/4 (ωp/ω)⁴) γ^r,  r = exp(−(ω − ωp)² / (2 σ² ωp²)),
///   σ = 0.07 for ω <= ωp, 0.09 above. 0 for ω <= 0.
double jonswapFrequencySpectrum(double omega, double windSpeed, double fetch, double gamma,
                                double gravity = kGravity);
/// JONSWAP as a directional wavenumber spectrum, m⁴:
///   S(k) = S(ω(k)) · dω/dk / k · cos²(θ − θw) / π · exp(−k² l²)
/// (ω through the finite-depth dispersion; the same cos² spreading as Phillips).
double jonswapSpectrum(const glm::dvec2& k, const OceanSettings& settings);

/// The spectrum selected by settings (without amplitude), m⁴.
double spectrumDensity(const glm::dvec2& k, const OceanSettings& settings);

/// h̃0 of the integer wave vector (n, m), i.e. k = 2π(n, m)/L, meters: a pure function of
/// (n, m), the seed and the spectrum settings — independent of settings.grid. (0, 0) gives 0.
std::complex<double> waveAmplitude(int n, int m, const OceanSettings& settings);

/// Float buffer aligned to 64 bytes, so FFTW may write into it with the plan's SIMD alignment.
template <typename T>
struct AlignedAllocator {
    using value_type = T;
    AlignedAllocator() = default;
    template <typename U>
    AlignedAllocator(const AlignedAllocator<U>&) {}
    T* allocate(std::size_t n) {
        return static_cast<T*>(::operator new(n * sizeof(T), std::align_val_t(64)));
    }
    void deallocate(T* p, std::size_t) { ::operator delete(p, std::align_val_t(64)); }
    template <typename U>
    bool operator==(const AlignedAllocator<U>&) const { return true; }
    template <typename U>
    bool operator!=(const AlignedAllocator<U>&) const { return false; }
};
using Field = std::vector<float, AlignedAllocator<float>>;

/// What `Ocean::evaluate` computes (bit flags). Each costs the inverse FFTs in brackets.
enum OceanOutput : unsigned {
    kDisplacement = 1u << 0,  ///< height, dispX, dispZ [3]
    kNormals = 1u << 1,       ///< slopeX, slopeZ and the displacement derivatives [2 + 3]
    kFoam = 1u << 2,          ///< jacobian, foam (shares the displacement derivatives) [3]
    kVelocity = 1u << 3,      ///< velX, velY, velZ [3]
    kAcceleration = 1u << 4,  ///< accX, accY, accZ [3]
    kAllOutputs = 0x1fu
};

/// One instant of the patch, sampled at rest points (see the file comment for the layout).
/// Fields not requested are empty. Displacements and their derivatives include λ.
struct OceanFrame {
    int n = 0;               ///< N
    double patchSize = 0.0;  ///< L, m
    double time = 0.0;       ///< t, s
    Field height;            ///< h, m
    Field dispX, dispZ;      ///< λDx, λDz, m
    Field slopeX, slopeZ;    ///< ∂h/∂x, ∂h/∂z (rest space)
    Field dDxdx, dDzdz, dDxdz;  ///< λ∂Dx/∂x, λ∂Dz/∂z, λ∂Dx/∂z (= λ∂Dz/∂x)
    Field jacobian;          ///< J = (1 + λ∂Dx/∂x)(1 + λ∂Dz/∂z) − (λ∂Dx/∂z)²
    Field foam;              ///< clamp((threshold − J) · gain, 0, 1)
    Field velX, velY, velZ;  ///< d/dt of the displaced rest point, m/s
    Field accX, accY, accZ;  ///< d²/dt², m/s²

    std::size_t size() const { return static_cast<std::size_t>(n) * static_cast<std::size_t>(n); }
    double spacing() const { return patchSize / n; }
};

/// The patch: spectrum and FFT plans made once; then any number of frames, from any thread.
class Ocean {
public:
    /// Throws std::invalid_argument for a grid that is not a power of two in [8, 4096], or a
    /// non-positive patch size or wind speed.
    explicit Ocean(const OceanSettings& settings);
    ~Ocean();
    Ocean(const Ocean&) = delete;
    Ocean& operator=(const Ocean&) = delete;

    /// The fields at time t (s). A pure function of (settings, t, outputs); thread-safe.
    /// Polls `interrupt` between stages and throws std::runtime_error when it says stop.
    OceanFrame evaluate(double time, unsigned outputs = kAllOutputs,
                        const Interrupter* interrupt = nullptr) const;
    /// The same into `frame`, reusing its memory (a per-thread frame saves ~15 page-faulting
    /// allocations per call at 1024²). Fields not requested are cleared.
    void evaluateInto(double time, OceanFrame& frame, unsigned outputs = kAllOutputs,
                      const Interrupter* interrupt = nullptr) const;

    const OceanSettings& settings() const { return mSettings; }
    /// The angular frequency used for wave vector (n, m) (after loop quantisation), rad/s.
    double omega(int n, int m) const;

private:
    void evaluateIsolated(double time, OceanFrame& frame, unsigned outputs,
                          const Interrupter* interrupt) const;

    struct Impl;
    OceanSettings mSettings;
    std::unique_ptr<Impl> mImpl;
};

/// Bilinear sample of a periodic N×N field at sample coordinates (u, v) (u along i, v along j;
/// any real value, wrapped).
float samplePeriodic(const Field& field, int n, double u, double v);

}  // namespace ocean
}  // namespace celwater

#endif  // CELWATER_CORE_OCEAN_OCEAN_H
