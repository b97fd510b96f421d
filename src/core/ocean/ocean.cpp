// FFT ocean: spectrum, per-mode time evolution, inverse FFTs. See ocean.h for the equations.
#include "core/ocean/ocean.h"

#include "core/math/random.h"

#include <fftw3.h>
#include <tbb/blocked_range.h>
#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <cmath>
#include <mutex>
#include <string>

namespace celwater {
namespace ocean {

namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kTwoPi = 2.0 * kPi;

// FFTW's planner (and plan destruction) is not thread-safe, even across different plans.
std::mutex& plannerMutex() {
    static std::mutex m;
    return m;
}

double directionalCos2(const glm::dvec2& k, double k1, double windDirectionDeg) {
    const double a = windDirectionDeg * kPi / 180.0;
    const double c = (k.x * std::cos(a) + k.y * std::sin(a)) / k1;
    return c * c;
}

bool isPowerOfTwo(int n) { return n > 0 && (n & (n - 1)) == 0; }

// sin and cos of a phase in radians, to ~1 float ulp: reduction to the nearest quarter turn
// in double, then Cephes' sinf/cosf minimax polynomials on [−π/4, π/4] in float. Plain
// arithmetic (no libm), so the bytes do not depend on the C library and the loop stays cheap.
inline void phaseSinCos(double phase, float& sinOut, float& cosOut) {
    constexpr double kTwoOverPi = 0.63661977236758134308;
    constexpr double kHalfPi = 1.57079632679489661923;
    const double x = phase * kTwoOverPi;
    const long long k = static_cast<long long>(x < 0.0 ? x - 0.5 : x + 0.5);
    const float r = static_cast<float>(phase - static_cast<double>(k) * kHalfPi);
    const float z = r * r;
    const float sr =
        ((-1.9515295891e-4f * z + 8.3321608736e-3f) * z - 1.6666654611e-1f) * z * r + r;
    const float cr = ((2.443315711809948e-5f * z - 1.388731625493765e-3f) * z +
                      4.166664568298827e-2f) * z * z - 0.5f * z + 1.0f;
    // Quadrant k mod 4: (sr, cr), (cr, −sr), (−sr, −cr), (−cr, sr), without a branch (the
    // quadrants of neighbouring modes are unrelated, so a switch mispredicts half the time).
    const bool odd = (k & 1) != 0;
    const float s = odd ? cr : sr;
    const float c = odd ? sr : cr;
    sinOut = (k & 2) ? -s : s;
    cosOut = ((k + 1) & 2) ? -c : c;
}

// What each inverse FFT is made of: coefficient = factor(mode) · (i if `timesI`) · source.
enum FieldKind {
    kKindHeight, kKindDispX, kKindDispZ, kKindSlopeX, kKindSlopeZ,
    kKindDxx, kKindDzz, kKindDxz, kKindVelY, kKindVelX, kKindVelZ,
    kKindAccY, kKindAccX, kKindAccZ
};

struct FieldJob {
    FieldKind kind;
    Field* out;
};

}  // namespace

double dispersion(double k, double depth, double gravity) {
    if (k <= 0.0) return 0.0;
    if (depth <= 0.0) return std::sqrt(gravity * k);
    return std::sqrt(gravity * k * std::tanh(k * depth));
}

double dispersionDerivative(double k, double depth, double gravity) {
    if (k <= 0.0) return depth > 0.0 ? std::sqrt(gravity * depth) : 0.0;
    const double w = dispersion(k, depth, gravity);
    if (depth <= 0.0) return gravity / (2.0 * w);
    const double kd = k * depth;
    const double sech = 1.0 / std::cosh(kd);
    return gravity * (std::tanh(kd) + kd * sech * sech) / (2.0 * w);
}

double quantiseFrequency(double omega, double loopPeriod) {
    if (loopPeriod <= 0.0) return omega;
    const double w0 = kTwoPi / loopPeriod;
    double q = std::round(omega / w0);
    // A wave frozen at ω = 0 would stand still; keep every moving wave moving.
    if (q < 1.0 && omega > 0.0) q = 1.0;
    return q * w0;
}

double phillipsSpectrum(const glm::dvec2& k, const OceanSettings& s) {
    const double k1 = std::sqrt(k.x * k.x + k.y * k.y);
    if (k1 < 1e-12) return 0.0;
    const double lw = s.windSpeed * s.windSpeed / s.gravity;
    const double a = kPhillipsAlpha / kTwoPi;
    const double k2 = k1 * k1;
    const double l = s.smallWaveCutoff;
    return a * std::exp(-1.0 / (k2 * lw * lw)) / (k2 * k2) *
           directionalCos2(k, k1, s.windDirection) * std::exp(-k2 * l * l);
}

double jonswapPeakFrequency(double windSpeed, double fetch, double gravity) {
    return 22.0 * std::cbrt(gravity * gravity / (windSpeed * fetch));
}

double jonswapAlpha(double windSpeed, double fetch, double gravity) {
    return 0.076 * std::pow(windSpeed * windSpeed / (fetch * gravity), 0.22);
}

double jonswapFrequencySpectrum(double omega, double windSpeed, double fetch, double gamma,
                                double gravity) {
    if (omega <= 0.0) return 0.0;
    const double wp = jonswapPeakFrequency(windSpeed, fetch, gravity);
    const double alpha = jonswapAlpha(windSpeed, fetch, gravity);
    const double sigma = omega <= wp ? 0.07 : 0.09;
    const double d = omega - wp;
    const double r = std::exp(-d * d / (2.0 * sigma * sigma * wp * wp));
    const double x = wp / omega;
    const double w2 = omega * omega;
    return alpha * gravity * gravity / (w2 * w2 * omega) * std::exp(-1.25 * x * x * x * x) *
           std::pow(gamma, r);
}

double jonswapSpectrum(const glm::dvec2& k, const OceanSettings& s) {
    const double k1 = std::sqrt(k.x * k.x + k.y * k.y);
    if (k1 < 1e-12) return 0.0;
    const double w = dispersion(k1, s.depth, s.gravity);
    const double sw =
        jonswapFrequencySpectrum(w, s.windSpeed, s.fetch, s.jonswapGamma, s.gravity);
    const double l = s.smallWaveCutoff;
    return sw * dispersionDerivative(k1, s.depth, s.gravity) / k1 *
           directionalCos2(k, k1, s.windDirection) / kPi * std::exp(-k1 * k1 * l * l);
}

double spectrumDensity(const glm::dvec2& k, const OceanSettings& s) {
    return s.spectrum == SpectrumType::Jonswap ? jonswapSpectrum(k, s) : phillipsSpectrum(k, s);
}

std::complex<double> waveAmplitude(int n, int m, const OceanSettings& s) {
    if (n == 0 && m == 0) return {0.0, 0.0};
    const double dk = kTwoPi / s.patchSize;
    const glm::dvec2 k(dk * n, dk * m);
    CounterRng rng(hashKeys(s.seed, {n, m}));
    const double xr = rng.gaussian();
    const double xi = rng.gaussian();
    const double a = std::sqrt(spectrumDensity(k, s)) * dk * 0.5 * s.amplitude;
    return {xr * a, xi * a};
}

float samplePeriodic(const Field& f, int n, double u, double v) {
    const double fu = std::floor(u);
    const double fv = std::floor(v);
    const double au = u - fu;
    const double av = v - fv;
    const long long nn = n;
    long long i0 = static_cast<long long>(fu);
    long long j0 = static_cast<long long>(fv);
    if ((n & (n - 1)) == 0) {
        // Two's complement: the mask wraps negative indices too.
        i0 &= nn - 1;
        j0 &= nn - 1;
    } else {
        i0 = ((i0 % nn) + nn) % nn;
        j0 = ((j0 % nn) + nn) % nn;
    }
    const long long i1 = i0 + 1 == nn ? 0 : i0 + 1;
    const long long j1 = j0 + 1 == nn ? 0 : j0 + 1;
    const double f00 = f[static_cast<std::size_t>(j0 * nn + i0)];
    const double f10 = f[static_cast<std::size_t>(j0 * nn + i1)];
    const double f01 = f[static_cast<std::size_t>(j1 * nn + i0)];
    const double f11 = f[static_cast<std::size_t>(j1 * nn + i1)];
    const double a = f00 + (f10 - f00) * au;
    const double b = f01 + (f11 - f01) * au;
    return static_cast<float>(a + (b - a) * av);
}

// Spectrum layout: column-major over FFTW's half-complex N × (N/2 + 1) grid. Mode q = i·N + j
// has n = i (along X, 0..N/2) and m = j or j − N (along Z). Every coefficient carries the factor
// (−1)^(n+m), which moves the samples' origin from the patch corner to its centre (sample i sits
// at −L/2 + i L/N).
//
// The inverse 2-D transform runs as two passes of 1-D FFTW plans on a per-thread buffer that
// holds the half spectrum transposed (column i at i·(N + 8), the padding keeps columns off one
// cache set): each field's coefficients stream into it column by column, blocks of columns are
// transformed along Z (c2c, in place, while still in cache), then one batched c2r along X reads
// the rows with stride N + 8 and writes the real rows. Same sums as fftwf_plan_dft_c2r_2d, ~2×
// faster under FFTW_ESTIMATE at 1024², fixed plans, hence deterministic. The Nyquist column
// (n = N/2) is empty and only zeroed.
// FFTW_ESTIMATE: plans made by rules, not by timing candidates (FFTW_MEASURE), so every run
// picks the same algorithm. FFTW_NO_SIMD (unless OceanSettings::simdFft): FFTW would otherwise
// pick SSE/AVX/AVX2+FMA codelets by what the CPU offers at run time, and their different
// rounding would make a frame's bytes depend on the farm node that rendered it. The scalar
// codelets make the FFT synthesis ~2.4× slower (1024²: 58 against 24 ms on 2 cores).
static unsigned planFlags(bool simd) { return FFTW_ESTIMATE | (simd ? 0u : unsigned(FFTW_NO_SIMD)); }

struct Ocean::Impl {
    int n = 0;
    int half = 0;
    int block = 0;               // columns per column-pass block, divides N/2
    int stride = 0;              // complex values between columns of the buffer: N + 8
    float lambda = 0.0f;
    fftwf_plan columnPlan = nullptr;  // `block` contiguous c2c of length N, in place
    fftwf_plan rowPlan = nullptr;     // N c2r of length N reading with stride `stride`
    std::vector<float> a0, b0;   // interleaved complex: s·h̃0(k), s·conj(h̃0(−k))
    std::vector<double> omega;   // ω per mode (quantised), rad/s
    std::vector<float> omega2;   // ω² per mode
    std::vector<float> invK;     // 1/|k| per mode (0 for the empty modes)
    std::vector<float> kx, kz;   // per column i, per row j, rad/m

    // Per-thread FFT buffers, made on first use and kept: no allocation or page fault per
    // frame. A field task never waits inside, so a thread never re-enters its own scratch.
    struct Scratch {
        fftwf_complex* spectrum = nullptr;  // (N/2 + 1) columns of `stride`
        explicit Scratch(std::size_t size) : spectrum(fftwf_alloc_complex(size)) {
            if (!spectrum) throw std::bad_alloc();
        }
        ~Scratch() { fftwf_free(spectrum); }
        Scratch(const Scratch&) = delete;
        Scratch& operator=(const Scratch&) = delete;
    };
    mutable tbb::enumerable_thread_specific<std::unique_ptr<Scratch>> scratch;
    // h̃ and ∂h̃/∂t of one call, kept per calling thread (evaluateInto runs isolated, so the
    // thread cannot start another evaluation while it waits for its own tasks).
    struct Spectrum {
        std::vector<float> h, ht;
    };
    mutable tbb::enumerable_thread_specific<Spectrum> spectra;

    std::size_t modes() const { return static_cast<std::size_t>(n) * half; }
    std::size_t bufferSize() const { return static_cast<std::size_t>(stride) * half; }
    Scratch& localScratch() const {
        std::unique_ptr<Scratch>& s = scratch.local();
        if (!s) s = std::make_unique<Scratch>(bufferSize());
        return *s;
    }
};

Ocean::Ocean(const OceanSettings& settings) : mSettings(settings), mImpl(new Impl) {
    const OceanSettings& s = mSettings;
    if (!isPowerOfTwo(s.grid) || s.grid < 8 || s.grid > 4096)
        throw std::invalid_argument("ocean: grid must be a power of two in [8, 4096], got " +
                                    std::to_string(s.grid));
    if (!(s.patchSize > 0.0))
        throw std::invalid_argument("ocean: patch size must be > 0 m");
    if (!(s.windSpeed > 0.0)) throw std::invalid_argument("ocean: wind speed must be > 0 m/s");
    if (!(s.gravity > 0.0)) throw std::invalid_argument("ocean: gravity must be > 0");
    if (s.spectrum == SpectrumType::Jonswap && (!(s.fetch > 0.0) || !(s.jonswapGamma > 0.0)))
        throw std::invalid_argument("ocean: JONSWAP needs fetch > 0 and gamma > 0");

    Impl& m = *mImpl;
    const int n = s.grid;
    m.n = n;
    m.half = n / 2 + 1;
    m.block = std::min(16, n / 2);
    m.stride = n + 8;
    m.lambda = static_cast<float>(s.choppiness);
    const std::size_t count = m.modes();
    m.a0.assign(2 * count, 0.0f);
    m.b0.assign(2 * count, 0.0f);
    m.omega.assign(count, 0.0);
    m.omega2.assign(count, 0.0f);
    m.invK.assign(count, 0.0f);
    m.kx.resize(m.half);
    m.kz.resize(n);
    const double dk = kTwoPi / s.patchSize;
    for (int i = 0; i < m.half; ++i) m.kx[i] = static_cast<float>(dk * i);
    for (int j = 0; j < n; ++j) m.kz[j] = static_cast<float>(dk * (j < n / 2 ? j : j - n));

    tbb::parallel_for(tbb::blocked_range<int>(0, m.half),
                      [&](const tbb::blocked_range<int>& r) {
        for (int i = r.begin(); i != r.end(); ++i) {
            const int nx = i;
            for (int j = 0; j < n; ++j) {
                const int mz = j < n / 2 ? j : j - n;
                if (i == n / 2 || j == n / 2 || (nx == 0 && mz == 0)) continue;
                const std::size_t q = static_cast<std::size_t>(i) * n + j;
                const double sign = ((nx + mz) & 1) ? -1.0 : 1.0;
                const std::complex<double> hp = waveAmplitude(nx, mz, s);
                const std::complex<double> hm = waveAmplitude(-nx, -mz, s);
                m.a0[2 * q] = static_cast<float>(sign * hp.real());
                m.a0[2 * q + 1] = static_cast<float>(sign * hp.imag());
                m.b0[2 * q] = static_cast<float>(sign * hm.real());
                m.b0[2 * q + 1] = static_cast<float>(-sign * hm.imag());
                const double k1 = dk * std::sqrt(static_cast<double>(nx) * nx +
                                                 static_cast<double>(mz) * mz);
                const double w =
                    quantiseFrequency(dispersion(k1, s.depth, s.gravity), s.loopPeriod);
                m.omega[q] = w;
                m.omega2[q] = static_cast<float>(w * w);
                m.invK[q] = static_cast<float>(1.0 / k1);
            }
        }
    });

    // Plans made once, up front, on FFTW-allocated arrays; evaluate() passes per-thread
    // buffers of the same alignment to the new-array execute functions.
    std::lock_guard<std::mutex> lock(plannerMutex());
    fftwf_complex* buf = fftwf_alloc_complex(m.bufferSize());
    float* out = fftwf_alloc_real(static_cast<std::size_t>(n) * n);
    const int len[1] = {n};
    if (buf && out) {
        m.columnPlan = fftwf_plan_many_dft(1, len, m.block, buf, nullptr, 1, m.stride, buf,
                                           nullptr, 1, m.stride, FFTW_BACKWARD,
                                           planFlags(s.simdFft));
        m.rowPlan = fftwf_plan_many_dft_c2r(1, len, n, buf, nullptr, m.stride, 1, out, nullptr, 1,
                                            n, planFlags(s.simdFft) | FFTW_DESTROY_INPUT);
    }
    if (buf) fftwf_free(buf);
    if (out) fftwf_free(out);
    if (!m.columnPlan || !m.rowPlan) {
        if (m.columnPlan) fftwf_destroy_plan(m.columnPlan);
        if (m.rowPlan) fftwf_destroy_plan(m.rowPlan);
        throw std::runtime_error("ocean: FFTW could not plan the inverse transforms");
    }
}

Ocean::~Ocean() {
    if (!mImpl) return;
    std::lock_guard<std::mutex> lock(plannerMutex());
    if (mImpl->columnPlan) fftwf_destroy_plan(mImpl->columnPlan);
    if (mImpl->rowPlan) fftwf_destroy_plan(mImpl->rowPlan);
}

double Ocean::omega(int n, int m) const {
    // Same ω as the stored modes: only |k| and the settings matter.
    const double dk = kTwoPi / mSettings.patchSize;
    const double k1 = dk * std::sqrt(static_cast<double>(n) * n + static_cast<double>(m) * m);
    return quantiseFrequency(dispersion(k1, mSettings.depth, mSettings.gravity),
                             mSettings.loopPeriod);
}

namespace {

// The spectrum of one field for columns [c0, c0 + nb): column i goes to dst[i * stride ..), N
// values, from the time-evolved h̃ (H) or ∂h̃/∂t (Ht), both column-major like every mode array.
template <FieldKind K>
void fillColumns(float* dst, int c0, int nb, int n, int stride, const float* h, const float* ht,
                 const float* invK, const float* omega2, const float* kxs, const float* kzs,
                 float lambda) {
    constexpr bool kFromHt = K == kKindVelX || K == kKindVelY || K == kKindVelZ;
    const float* src = kFromHt ? ht : h;
    for (int i = c0; i < c0 + nb; ++i) {
        const float kx = kxs[i];
        const std::size_t col = static_cast<std::size_t>(i) * n;
        float* d = dst + 2 * static_cast<std::size_t>(i) * stride;
        for (int j = 0; j < n; ++j) {
            const std::size_t q = col + j;
            const float sr = src[2 * q];
            const float si = src[2 * q + 1];
            const float kz = kzs[j];
            float f = 1.0f;
            bool timesI = false;
            switch (K) {
                case kKindHeight: case kKindVelY: break;
                case kKindDispX: case kKindVelX: f = lambda * kx * invK[q]; timesI = true; break;
                case kKindDispZ: case kKindVelZ: f = lambda * kz * invK[q]; timesI = true; break;
                case kKindSlopeX: f = kx; timesI = true; break;
                case kKindSlopeZ: f = kz; timesI = true; break;
                case kKindDxx: f = -lambda * kx * kx * invK[q]; break;
                case kKindDzz: f = -lambda * kz * kz * invK[q]; break;
                case kKindDxz: f = -lambda * kx * kz * invK[q]; break;
                case kKindAccY: f = -omega2[q]; break;
                case kKindAccX: f = -omega2[q] * lambda * kx * invK[q]; timesI = true; break;
                case kKindAccZ: f = -omega2[q] * lambda * kz * invK[q]; timesI = true; break;
            }
            if (timesI) {
                d[2 * j] = -f * si;
                d[2 * j + 1] = f * sr;
            } else {
                d[2 * j] = f * sr;
                d[2 * j + 1] = f * si;
            }
        }
    }
}

using FillFn = void (*)(float*, int, int, int, int, const float*, const float*, const float*,
                        const float*, const float*, const float*, float);

FillFn fillFunction(FieldKind k) {
    switch (k) {
        case kKindHeight: return fillColumns<kKindHeight>;
        case kKindDispX: return fillColumns<kKindDispX>;
        case kKindDispZ: return fillColumns<kKindDispZ>;
        case kKindSlopeX: return fillColumns<kKindSlopeX>;
        case kKindSlopeZ: return fillColumns<kKindSlopeZ>;
        case kKindDxx: return fillColumns<kKindDxx>;
        case kKindDzz: return fillColumns<kKindDzz>;
        case kKindDxz: return fillColumns<kKindDxz>;
        case kKindVelY: return fillColumns<kKindVelY>;
        case kKindVelX: return fillColumns<kKindVelX>;
        case kKindVelZ: return fillColumns<kKindVelZ>;
        case kKindAccY: return fillColumns<kKindAccY>;
        case kKindAccX: return fillColumns<kKindAccX>;
        case kKindAccZ: return fillColumns<kKindAccZ>;
    }
    return fillColumns<kKindHeight>;
}

void checkInterrupt(const Interrupter* interrupt) {
    if (interrupt && interrupt->wasInterrupted()) throw std::runtime_error("ocean: interrupted");
}

}  // namespace

OceanFrame Ocean::evaluate(double time, unsigned outputs, const Interrupter* interrupt) const {
    OceanFrame frame;
    evaluateInto(time, frame, outputs, interrupt);
    return frame;
}

void Ocean::evaluateInto(double time, OceanFrame& frame, unsigned outputs,
                         const Interrupter* interrupt) const {
    tbb::this_task_arena::isolate([&] { evaluateIsolated(time, frame, outputs, interrupt); });
}

void Ocean::evaluateIsolated(double time, OceanFrame& frame, unsigned outputs,
                             const Interrupter* interrupt) const {
    const Impl& m = *mImpl;
    const int n = m.n;
    const std::size_t count = m.modes();
    const std::size_t samples = static_cast<std::size_t>(n) * n;
    const bool wantVel = (outputs & kVelocity) != 0;
    checkInterrupt(interrupt);

    frame.n = n;
    frame.patchSize = mSettings.patchSize;
    frame.time = time;

    // Phase time: with a loop period, reduce t modulo T first so that t and t + T agree.
    double tau = time;
    const double period = mSettings.loopPeriod;
    if (period > 0.0) {
        tau = std::fmod(time, period);
        if (tau < 0.0) tau += period;
    }

    // h̃(k, t) and ∂h̃/∂t for every stored mode.
    Impl::Spectrum& spectrum = m.spectra.local();
    std::vector<float>& h = spectrum.h;
    std::vector<float>& ht = spectrum.ht;
    h.resize(2 * count);
    if (wantVel) ht.resize(2 * count);
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, count, 4096),
                      [&](const tbb::blocked_range<std::size_t>& r) {
        for (std::size_t q = r.begin(); q != r.end(); ++q) {
            const double w = m.omega[q];
            float sn, c;
            phaseSinCos(w * tau, sn, c);
            const float ar = m.a0[2 * q], ai = m.a0[2 * q + 1];
            const float br = m.b0[2 * q], bi = m.b0[2 * q + 1];
            // A = a0 e^{iωt}, B = b0 e^{−iωt}
            const float xr = ar * c - ai * sn, xi = ar * sn + ai * c;
            const float yr = br * c + bi * sn, yi = bi * c - br * sn;
            h[2 * q] = xr + yr;
            h[2 * q + 1] = xi + yi;
            if (wantVel) {
                // ∂h̃/∂t = iω (A − B)
                const float wf = static_cast<float>(w);
                ht[2 * q] = -wf * (xi - yi);
                ht[2 * q + 1] = wf * (xr - yr);
            }
        }
    });
    checkInterrupt(interrupt);

    std::vector<FieldJob> jobs;
    auto use = [&](bool wanted, FieldKind kind, Field& f) {
        if (!wanted) {
            f.clear();
            return;
        }
        f.resize(samples);
        jobs.push_back({kind, &f});
    };
    const bool disp = (outputs & kDisplacement) != 0;
    const bool nrm = (outputs & kNormals) != 0;
    const bool derivs = (outputs & (kNormals | kFoam)) != 0;
    const bool acc = (outputs & kAcceleration) != 0;
    use(disp, kKindHeight, frame.height);
    use(disp, kKindDispX, frame.dispX);
    use(disp, kKindDispZ, frame.dispZ);
    use(nrm, kKindSlopeX, frame.slopeX);
    use(nrm, kKindSlopeZ, frame.slopeZ);
    use(derivs, kKindDxx, frame.dDxdx);
    use(derivs, kKindDzz, frame.dDzdz);
    use(derivs, kKindDxz, frame.dDxdz);
    use(wantVel, kKindVelY, frame.velY);
    use(wantVel, kKindVelX, frame.velX);
    use(wantVel, kKindVelZ, frame.velZ);
    use(acc, kKindAccY, frame.accY);
    use(acc, kKindAccX, frame.accX);
    use(acc, kKindAccZ, frame.accZ);

    // One task per field: each output is written by exactly one task with fixed plans, so the
    // bytes do not depend on scheduling.
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, jobs.size(), 1),
                      [&](const tbb::blocked_range<std::size_t>& r) {
        Impl::Scratch& scratch = m.localScratch();
        float* buf = reinterpret_cast<float*>(scratch.spectrum);
        for (std::size_t t = r.begin(); t != r.end(); ++t) {
            const FieldJob& job = jobs[t];
            const FillFn fill = fillFunction(job.kind);
            for (int c0 = 0; c0 < n / 2; c0 += m.block) {
                fill(buf, c0, m.block, n, m.stride, h.data(), wantVel ? ht.data() : nullptr,
                     m.invK.data(), m.omega2.data(), m.kx.data(), m.kz.data(), m.lambda);
                fftwf_complex* cols = scratch.spectrum + static_cast<std::size_t>(c0) * m.stride;
                fftwf_execute_dft(m.columnPlan, cols, cols);
            }
            // The empty Nyquist column (the c2r may have overwritten it last time).
            std::fill(buf + 2 * static_cast<std::size_t>(n / 2) * m.stride,
                      buf + 2 * (static_cast<std::size_t>(n / 2) * m.stride + n), 0.0f);
            fftwf_execute_dft_c2r(m.rowPlan, scratch.spectrum, job.out->data());
        }
    });
    checkInterrupt(interrupt);

    if (outputs & kFoam) {
        frame.jacobian.resize(samples);
        frame.foam.resize(samples);
        const float thr = static_cast<float>(mSettings.foamThreshold);
        const float gain = static_cast<float>(mSettings.foamGain);
        tbb::parallel_for(tbb::blocked_range<std::size_t>(0, samples, 4096),
                          [&](const tbb::blocked_range<std::size_t>& r) {
            for (std::size_t q = r.begin(); q != r.end(); ++q) {
                const float jac = (1.0f + frame.dDxdx[q]) * (1.0f + frame.dDzdz[q]) -
                                  frame.dDxdz[q] * frame.dDxdz[q];
                frame.jacobian[q] = jac;
                frame.foam[q] = std::min(1.0f, std::max(0.0f, (thr - jac) * gain));
            }
        });
    } else {
        frame.jacobian.clear();
        frame.foam.clear();
    }
}

}  // namespace ocean
}  // namespace celwater
