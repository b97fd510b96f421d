// celwater — the preview's display transform baked into lookup tables
// (ColorManager::toDisplayPreview).
//
// The exact OCIO display transform of the built-in config (ACES 1.0 SDR) costs ~0.5 µs a pixel
// on one core: about a second for a 1920×1080 preview. Baked, it is a few table lookups.
// The transform's ops are cut into runs, each baked on its own:
//   - per-channel curves (logs, exponents, grading curves: the tone scale, the display
//     encoding) → a Curve: a 1D table indexed by a float's top 16 bits (sign, exponent and 7
//     mantissa bits: 1/128 of an octave), linear in between;
//   - everything else (matrices, the ACES glow, red modifier and surround, clamps) → a Cube: a
//     3D table over nodes spaced kPerOctave to the octave from kLow to its top (and 0, linear
//     below kLow), tetrahedral interpolation, linear in each cell: matrices come out exact.
// Cutting at the curves leaves each table a gentle function to interpolate. Four nodes to the
// octave (82³ nodes, 8.8 MB a cube): with two, the red modifier put a longshore shot's sand 2 and
// more code values off on 6 % of its pixels. Pixels outside a table's domain (a channel below 0
// or above a cube's top, NaN, infinity) go through the exact processor: rare in a render, and
// never off. A pixel is one SIMD register in each stage, and with AVX2 eight pixels go through
// the stages at a time (display_lut_wide.cpp), bit for bit the same.
#ifndef CELWATER_IO_COLOR_DISPLAY_LUT_H
#define CELWATER_IO_COLOR_DISPLAY_LUT_H

#include <cstddef>
#include <cstdint>
#include <functional>
#include <vector>

namespace celwater::io {

class DisplayLut {
public:
    /// A transform of `count` interleaved RGB triples in place.
    using Apply = std::function<void(float* rgb, std::size_t count)>;

    /// One run of ops: a callable transform and whether it acts on each channel alone.
    struct Run {
        Apply apply;
        bool perChannel = false;
    };

    /// Bakes the runs in order; `exact` (the whole transform) serves the pixels outside the
    /// tables' domain. The first cube spans [0, 2^kTopExp] (scene values); a later cube the
    /// range its input takes on the first cube's nodes.
    DisplayLut(const std::vector<Run>& runs, Apply exact);

    static constexpr int kPerOctave = 4;
    static constexpr int kTopExp = 8;     // the first cube's top: 2^8 = 256
    static constexpr int kOctaves = 20;   // octaves from a cube's kLow to its top
    static constexpr int kCellShift = 21;  // 23 - log2(kPerOctave): mantissa bits in a cell
    static_assert(kPerOctave == 1 << (23 - kCellShift), "kCellShift follows kPerOctave");
    // A curve's domain: magnitudes below 2^20 (display and scene values are far below).
    static constexpr std::uint32_t kCurveLimitBits = 0x49800000u;

    /// Transforms `count` interleaved RGB triples in place. Thread-safe; each pixel on its own,
    /// so the result does not depend on how the caller splits the work. `wide`: eight pixels at
    /// a time where the CPU has AVX2 (display_lut_wide.cpp: the same arithmetic in the same
    /// order, so the same bits as one at a time, which `wide = false` forces, for tests).
    void apply(float* rgb, std::size_t count, bool wide = true) const;

    /// Whether `apply` can take eight pixels at a time on this CPU.
    static bool wideAvailable();

    /// Scene values between the first cube's nodes, where its interpolation errs most: the
    /// cell centres and thirds of every other cell (for the bake's own check).
    static std::vector<float> probePoints();

private:
    // A pixel (R, G, B, 0) in one SIMD register (GCC/Clang vector extensions: SSE on x86-64,
    // NEON on ARM): a cube corner is one load, the interpolation four multiply-adds.
    using Vec4 = float __attribute__((vector_size(16)));

    struct Cube {
        int size = 0;               // nodes per axis
        std::uint32_t lowBits = 0;  // float bits of kLow, the second node
        float low = 0.0f, invLow = 0.0f, top = 0.0f;
        std::vector<float> nodes;   // size³ × 4 floats (R, G, B, 0), red fastest
        float node(int i) const;
        bool apply(Vec4& px) const;  // false: outside the domain
    };
    struct Curve {
        // 65536 × 3 pairs: channel c at float bits (i << 16) and at the next entry's bits
        // ((i + 1) << 16), at [2 (3 i + c)] and the float after: one load gives both ends.
        std::vector<float> table;
        bool apply(Vec4& px) const;
    };
    struct Stage {
        bool isCube = false;
        Cube cube;
        Curve curve;
    };

    // `apply` without looking for repeated pixels: each pixel through the stages.
    void applyEach(float* rgb, std::size_t count, bool wide) const;
    // Pixels [0, count) eight at a time (count a multiple of 8): those outside the tables'
    // domain are appended to `outside` and left as they were.
    void applyWide(float* rgb, std::size_t count, std::vector<std::size_t>& outside) const;

    // A cube's node spacing for a top of 2^topExp, without its nodes' values.
    static Cube cubeNodes(int topExp);
    static Cube makeCube(int topExp, const Apply& f);
    static Curve makeCurve(const Apply& f);

    std::vector<Stage> mStages;
    Apply mExact;
};

}  // namespace celwater::io

#endif  // CELWATER_IO_COLOR_DISPLAY_LUT_H
