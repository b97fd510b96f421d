// FFT ocean: spectrum, per-mode time evolution, inverse FFTs. See ocean.h for the equations.
#include "core/ocean/ocean.h"

#include "core/math/random.h"

#include <fftw3.h>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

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

// Spectrum layout: FFTW's half-complex N × (N/2 + 1), row j (m = j or j − N along Z), column i
// (n = i along X). Every coefficient carries the factor (−1)^(n+m), which moves the samples'
// origin from the patch corner to its centre (sample i sits at −L/2 + i L/N).
struct Ocean::Impl {
    int n = 0;
    int half = 0;
    float lambda = 0.0f;
    fftwf_plan plan = nullptr;
    std::vector<float> a0, b0;   // interleaved complex: s·h̃0(k), s·conj(h̃0(−k))
    std::vector<double> omega;   // ω per mode (quantised), rad/s
    std::vector<float> omega2;   // ω² per mode
    std::vector<float> invK;     // 1/|k| per mode (0 for the empty modes)
    std::vector<float> kx, kz;   // per column, per row, rad/m

    std::size_t modes() const { return static_cast<std::size_t>(n) * half; }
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

    tbb::parallel_for(tbb::blocked_range<int>(0, n), [&](const tbb::blocked_range<int>& r) {
        for (int j = r.begin(); j != r.end(); ++j) {
            const int mz = j < n / 2 ? j : j - n;
            for (int i = 0; i < m.half; ++i) {
                const int nx = i;
                if (i == n / 2 || j == n / 2 || (nx == 0 && mz == 0)) continue;
                const std::size_t q = static_cast<std::size_t>(j) * m.half + i;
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

    // One plan, made up front on FFTW-allocated arrays; evaluate() passes its own buffers of
    // the same alignment to fftwf_execute_dft_c2r.
    std::lock_guard<std::mutex> lock(plannerMutex());
    fftwf_complex* in = fftwf_alloc_complex(count);
    float* out = fftwf_alloc_real(static_cast<std::size_t>(n) * n);
    m.plan = fftwf_plan_dft_c2r_2d(n, n, in, out, FFTW_ESTIMATE | FFTW_DESTROY_INPUT);
    fftwf_free(in);
    fftwf_free(out);
    if (!m.plan) throw std::runtime_error("ocean: FFTW could not plan a c2r transform");
}

Ocean::~Ocean() {
    if (mImpl && mImpl->plan) {
        std::lock_guard<std::mutex> lock(plannerMutex());
        fftwf_destroy_plan(mImpl->plan);
    }
}

double Ocean::omega(int n, int m) const {
    // Same ω as the stored modes: only |k| and the settings matter.
    const double dk = kTwoPi / mSettings.patchSize;
    const double k1 = dk * std::sqrt(static_cast<double>(n) * n + static_cast<double>(m) * m);
    return quantiseFrequency(dispersion(k1, mSettings.depth, mSettings.gravity),
                             mSettings.loopPeriod);
}

namespace {

// Fills one row of a field's spectrum from the time-evolved h̃ (src = H) or ∂h̃/∂t (src = Ht).
template <FieldKind K>
void fillRow(float* dst, const float* h, const float* ht, const float* invK, const float* omega2,
             const float* kx, float kz, float lambda, int half) {
    for (int i = 0; i < half; ++i) {
        const bool fromHt = K == kKindVelX || K == kKindVelY || K == kKindVelZ;
        const float sr = fromHt ? ht[2 * i] : h[2 * i];
        const float si = fromHt ? ht[2 * i + 1] : h[2 * i + 1];
        float f = 1.0f;
        bool timesI = false;
        switch (K) {
            case kKindHeight: case kKindVelY: break;
            case kKindDispX: case kKindVelX: f = lambda * kx[i] * invK[i]; timesI = true; break;
            case kKindDispZ: case kKindVelZ: f = lambda * kz * invK[i]; timesI = true; break;
            case kKindSlopeX: f = kx[i]; timesI = true; break;
            case kKindSlopeZ: f = kz; timesI = true; break;
            case kKindDxx: f = -lambda * kx[i] * kx[i] * invK[i]; break;
            case kKindDzz: f = -lambda * kz * kz * invK[i]; break;
            case kKindDxz: f = -lambda * kx[i] * kz * invK[i]; break;
            case kKindAccY: f = -omega2[i]; break;
            case kKindAccX: f = -omega2[i] * lambda * kx[i] * invK[i]; timesI = true; break;
            case kKindAccZ: f = -omega2[i] * lambda * kz * invK[i]; timesI = true; break;
        }
        if (timesI) {
            dst[2 * i] = -f * si;
            dst[2 * i + 1] = f * sr;
        } else {
            dst[2 * i] = f * sr;
            dst[2 * i + 1] = f * si;
        }
    }
}

using FillFn = void (*)(float*, const float*, const float*, const float*, const float*,
                        const float*, float, float, int);

FillFn fillFunction(FieldKind k) {
    switch (k) {
        case kKindHeight: return fillRow<kKindHeight>;
        case kKindDispX: return fillRow<kKindDispX>;
        case kKindDispZ: return fillRow<kKindDispZ>;
        case kKindSlopeX: return fillRow<kKindSlopeX>;
        case kKindSlopeZ: return fillRow<kKindSlopeZ>;
        case kKindDxx: return fillRow<kKindDxx>;
        case kKindDzz: return fillRow<kKindDzz>;
        case kKindDxz: return fillRow<kKindDxz>;
        case kKindVelY: return fillRow<kKindVelY>;
        case kKindVelX: return fillRow<kKindVelX>;
        case kKindVelZ: return fillRow<kKindVelZ>;
        case kKindAccY: return fillRow<kKindAccY>;
        case kKindAccX: return fillRow<kKindAccX>;
        case kKindAccZ: return fillRow<kKindAccZ>;
    }
    return fillRow<kKindHeight>;
}

void checkInterrupt(const Interrupter* interrupt) {
    if (interrupt && interrupt->wasInterrupted()) throw std::runtime_error("ocean: interrupted");
}

}  // namespace

OceanFrame Ocean::evaluate(double time, unsigned outputs, const Interrupter* interrupt) const {
    const Impl& m = *mImpl;
    const int n = m.n;
    const int half = m.half;
    const std::size_t count = m.modes();
    const std::size_t samples = static_cast<std::size_t>(n) * n;
    const bool wantVel = (outputs & kVelocity) != 0;
    checkInterrupt(interrupt);

    OceanFrame frame;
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
    std::vector<float> h(2 * count), ht(wantVel ? 2 * count : 0);
    tbb::parallel_for(tbb::blocked_range<int>(0, n), [&](const tbb::blocked_range<int>& r) {
        for (int j = r.begin(); j != r.end(); ++j) {
            for (int i = 0; i < half; ++i) {
                const std::size_t q = static_cast<std::size_t>(j) * half + i;
                const double w = m.omega[q];
                double ph = w * tau;
                ph -= kTwoPi * std::floor(ph / kTwoPi);
                const float c = std::cos(static_cast<float>(ph));
                const float sn = std::sin(static_cast<float>(ph));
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
        }
    });
    checkInterrupt(interrupt);

    std::vector<FieldJob> jobs;
    auto add = [&](FieldKind kind, Field& f) {
        f.resize(samples);
        jobs.push_back({kind, &f});
    };
    if (outputs & kDisplacement) {
        add(kKindHeight, frame.height);
        add(kKindDispX, frame.dispX);
        add(kKindDispZ, frame.dispZ);
    }
    if (outputs & kNormals) {
        add(kKindSlopeX, frame.slopeX);
        add(kKindSlopeZ, frame.slopeZ);
    }
    if (outputs & (kNormals | kFoam)) {
        add(kKindDxx, frame.dDxdx);
        add(kKindDzz, frame.dDzdz);
        add(kKindDxz, frame.dDxdz);
    }
    if (wantVel) {
        add(kKindVelY, frame.velY);
        add(kKindVelX, frame.velX);
        add(kKindVelZ, frame.velZ);
    }
    if (outputs & kAcceleration) {
        add(kKindAccY, frame.accY);
        add(kKindAccX, frame.accX);
        add(kKindAccZ, frame.accZ);
    }

    // One task per field: fill its spectrum, inverse FFT into the frame (deterministic: each
    // output is written by exactly one task, with FFTW's one fixed plan).
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, jobs.size(), 1),
                      [&](const tbb::blocked_range<std::size_t>& r) {
        for (std::size_t t = r.begin(); t != r.end(); ++t) {
            const FieldJob& job = jobs[t];
            fftwf_complex* buf = fftwf_alloc_complex(count);
            if (!buf) throw std::bad_alloc();
            float* dst = reinterpret_cast<float*>(buf);
            const FillFn fill = fillFunction(job.kind);
            for (int j = 0; j < n; ++j) {
                const std::size_t q = static_cast<std::size_t>(j) * half;
                fill(dst + 2 * q, h.data() + 2 * q, wantVel ? ht.data() + 2 * q : nullptr,
                     m.invK.data() + q, m.omega2.data() + q, m.kx.data(), m.kz[j], m.lambda,
                     half);
            }
            fftwf_execute_dft_c2r(m.plan, buf, job.out->data());
            fftwf_free(buf);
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
    }
    return frame;
}

}  // namespace ocean
}  // namespace celwater
