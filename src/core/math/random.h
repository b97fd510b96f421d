// celwater — counter-based random numbers: every value is a pure function of (seed, integer keys),
// so a wave, a Voronoi site or a vertex's phase does not depend on evaluation order, grid index or
// thread. The mixer is SplitMix64's finaliser (Steele, Lea, Flood 2014), applied per key.
#ifndef CELWATER_CORE_MATH_RANDOM_H
#define CELWATER_CORE_MATH_RANDOM_H

#include <cmath>
#include <cstdint>
#include <initializer_list>

namespace celwater {

/// SplitMix64's bijective 64-bit finaliser.
inline std::uint64_t mix64(std::uint64_t x) {
    x += 0x9e3779b97f4a7c15ULL;
    x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ULL;
    x = (x ^ (x >> 27)) * 0x94d049bb133111ebULL;
    return x ^ (x >> 31);
}

/// Hash of a seed and any number of integer keys (order matters).
inline std::uint64_t hashKeys(std::uint64_t seed, std::initializer_list<std::int64_t> keys) {
    std::uint64_t h = mix64(seed ^ 0x5851f42d4c957f2dULL);
    for (std::int64_t k : keys) h = mix64(h ^ static_cast<std::uint64_t>(k));
    return h;
}

/// A uniform double in [0, 1) from the top 53 bits of a hash.
inline double toUniform(std::uint64_t h) { return static_cast<double>(h >> 11) * 0x1.0p-53; }

/// A stream of numbers from one key: `CounterRng rng(hashKeys(seed, {a, b}))`, then uniform()...
class CounterRng {
public:
    explicit CounterRng(std::uint64_t key) : mKey(key) {}
    std::uint64_t next() { return mix64(mKey ^ mix64(++mCounter)); }
    /// Uniform in [0, 1).
    double uniform() { return toUniform(next()); }
    /// Uniform in [lo, hi).
    double uniform(double lo, double hi) { return lo + (hi - lo) * uniform(); }
    /// Standard normal (Box-Muller; uses two draws, no cached second value).
    double gaussian() {
        double u1 = uniform();
        double u2 = uniform();
        if (u1 < 1e-300) u1 = 1e-300;
        return std::sqrt(-2.0 * std::log(u1)) * std::cos(6.283185307179586 * u2);
    }

private:
    std::uint64_t mKey;
    std::uint64_t mCounter = 0;
};

}  // namespace celwater

#endif  // CELWATER_CORE_MATH_RANDOM_H
