// DisplayLut::apply eight pixels at a time, with AVX2 (chosen at run time: the binary stays
// x86-64 baseline). Each step is the one-pixel path's (display_lut.cpp), in the same order and
// without fused multiply-adds (the project builds with -ffp-contract=off), so the bits are the
// same; a unit test holds the two paths to that.
//
// Why not AVX2's gather instruction: on the Xeons we measured it on it costs ~4× eight plain
// loads (13.7 against 3.2 ns; microcoded, presumably the gather-data-sampling mitigation).
// Table entries are loaded one by one into the vectors instead, and a cube corner's R, G, B, 0
// as one 16-byte load, transposed.
#include "io/color/display_lut.h"

#include <algorithm>

#if defined(__x86_64__) && defined(__GNUC__)
#include <immintrin.h>

namespace celwater::io {

namespace {

#define CELWATER_AVX2 __attribute__((target("avx2")))

// Eight pixels, channel by channel, and which of them are still inside every table.
struct Px8 {
    __m256 c[3];
    __m256 ok;  // all bits set: inside
};

CELWATER_AVX2 inline __m256 sel(__m256 mask, __m256 whenTrue, __m256 whenFalse) {
    return _mm256_blendv_ps(whenFalse, whenTrue, mask);
}

CELWATER_AVX2 inline __m256i sel(__m256 mask, __m256i whenTrue, __m256i whenFalse) {
    return _mm256_castps_si256(_mm256_blendv_ps(_mm256_castsi256_ps(whenFalse),
                                                _mm256_castsi256_ps(whenTrue), mask));
}

// The eight lanes' indices, for the loads one by one.
CELWATER_AVX2 inline void lanes(__m256i index, std::int32_t i[8]) {
    _mm256_storeu_si256(reinterpret_cast<__m256i*>(i), index);
}

// The pairs base[index[j]], base[index[j] + 1] of eight lanes, as two vectors.
CELWATER_AVX2 inline void pairs8(const float* base, __m256i index, __m256& first,
                                 __m256& second) {
    alignas(32) std::int32_t i[8];
    lanes(index, i);
    auto two = [](const float* a, const float* b) {  // a[0], a[1], b[0], b[1]
        return _mm_loadh_pi(_mm_castpd_ps(_mm_load_sd(reinterpret_cast<const double*>(a))),
                            reinterpret_cast<const __m64*>(b));
    };
    const __m256 a = _mm256_insertf128_ps(_mm256_castps128_ps256(two(base + i[0], base + i[1])),
                                          two(base + i[4], base + i[5]), 1);
    const __m256 b = _mm256_insertf128_ps(_mm256_castps128_ps256(two(base + i[2], base + i[3])),
                                          two(base + i[6], base + i[7]), 1);
    first = _mm256_shuffle_ps(a, b, 0x88);
    second = _mm256_shuffle_ps(a, b, 0xDD);
}

// Two 16-byte corners in the low and high halves.
CELWATER_AVX2 inline __m256 pair(const float* lo, const float* hi) {
    return _mm256_insertf128_ps(_mm256_castps128_ps256(_mm_loadu_ps(lo)), _mm_loadu_ps(hi), 1);
}

// The corners nodes[index[j]] (R, G, B, 0 each) of eight lanes, as R, G and B vectors.
CELWATER_AVX2 inline void corners8(const float* nodes, __m256i index, __m256 rgb[3]) {
    alignas(32) std::int32_t i[8];
    lanes(index, i);
    const float* n = nodes;
    const __m256 a0 = pair(n + i[0], n + i[4]), a1 = pair(n + i[1], n + i[5]),
                 a2 = pair(n + i[2], n + i[6]), a3 = pair(n + i[3], n + i[7]);
    const __m256 t0 = _mm256_unpacklo_ps(a0, a1), t1 = _mm256_unpackhi_ps(a0, a1);
    const __m256 t2 = _mm256_unpacklo_ps(a2, a3), t3 = _mm256_unpackhi_ps(a2, a3);
    rgb[0] = _mm256_shuffle_ps(t0, t2, 0x44);
    rgb[1] = _mm256_shuffle_ps(t0, t2, 0xEE);
    rgb[2] = _mm256_shuffle_ps(t1, t3, 0x44);
}

// Eight interleaved RGB pixels (24 floats) to R, G, B vectors and back: three loads or stores,
// blends and one permute a channel. Lane l of a blend of the three loads holds float 8 m + l
// of load m; a channel takes from each load the lanes where its own floats are, and the
// permute puts them in pixel order.
CELWATER_AVX2 inline void load24(const float* in, __m256 c[3]) {
    const __m256 m0 = _mm256_loadu_ps(in), m1 = _mm256_loadu_ps(in + 8),
                 m2 = _mm256_loadu_ps(in + 16);
    c[0] = _mm256_permutevar8x32_ps(_mm256_blend_ps(_mm256_blend_ps(m0, m1, 0x92), m2, 0x24),
                                    _mm256_setr_epi32(0, 3, 6, 1, 4, 7, 2, 5));
    c[1] = _mm256_permutevar8x32_ps(_mm256_blend_ps(_mm256_blend_ps(m0, m1, 0x24), m2, 0x49),
                                    _mm256_setr_epi32(1, 4, 7, 2, 5, 0, 3, 6));
    c[2] = _mm256_permutevar8x32_ps(_mm256_blend_ps(_mm256_blend_ps(m0, m1, 0x49), m2, 0x92),
                                    _mm256_setr_epi32(2, 5, 0, 3, 6, 1, 4, 7));
}

CELWATER_AVX2 inline void store24(const __m256 c[3], float* out) {
    const __m256 r = _mm256_permutevar8x32_ps(c[0], _mm256_setr_epi32(0, 3, 6, 1, 4, 7, 2, 5)),
                 g = _mm256_permutevar8x32_ps(c[1], _mm256_setr_epi32(5, 0, 3, 6, 1, 4, 7, 2)),
                 b = _mm256_permutevar8x32_ps(c[2], _mm256_setr_epi32(2, 5, 0, 3, 6, 1, 4, 7));
    _mm256_storeu_ps(out, _mm256_blend_ps(_mm256_blend_ps(r, g, 0x92), b, 0x24));
    _mm256_storeu_ps(out + 8, _mm256_blend_ps(_mm256_blend_ps(r, g, 0x24), b, 0x49));
    _mm256_storeu_ps(out + 16, _mm256_blend_ps(_mm256_blend_ps(r, g, 0x49), b, 0x92));
}

struct CubeView {
    const float* nodes;
    int size;
    std::uint32_t lowBits;
    float low, invLow, top;
};

// Cube::apply on eight pixels.
CELWATER_AVX2 void cube8(const CubeView& c, Px8& p) {
    const __m256 zero = _mm256_setzero_ps(), top = _mm256_set1_ps(c.top);
    for (__m256 x : p.c)
        p.ok = _mm256_and_ps(p.ok, _mm256_and_ps(_mm256_cmp_ps(x, zero, _CMP_GE_OQ),
                                                 _mm256_cmp_ps(x, top, _CMP_LE_OQ)));
    constexpr int kShift = DisplayLut::kCellShift;
    const __m256 low = _mm256_set1_ps(c.low), invLow = _mm256_set1_ps(c.invLow),
                 one = _mm256_set1_ps(1.0f);
    const __m256i lastNode = _mm256_set1_epi32(c.size - 1);
    __m256i cell[3];
    __m256 f[3];
    for (int ch = 0; ch < 3; ++ch) {
        const __m256 x = _mm256_and_ps(p.c[ch], p.ok);  // a lane outside indexes node 0
        const __m256i d = _mm256_sub_epi32(_mm256_castps_si256(x), _mm256_set1_epi32(c.lowBits));
        __m256i k = _mm256_add_epi32(_mm256_set1_epi32(1), _mm256_srli_epi32(d, kShift));
        __m256 t = _mm256_mul_ps(
            _mm256_cvtepi32_ps(_mm256_and_si256(d, _mm256_set1_epi32((1 << kShift) - 1))),
            _mm256_set1_ps(1.0f / (1u << kShift)));
        const __m256 below = _mm256_cmp_ps(x, low, _CMP_LT_OQ);
        k = sel(below, _mm256_setzero_si256(), k);
        t = sel(below, _mm256_mul_ps(x, invLow), t);
        const __m256 atTop = _mm256_castsi256_ps(_mm256_cmpeq_epi32(k, lastNode));
        cell[ch] = sel(atTop, _mm256_sub_epi32(k, _mm256_set1_epi32(1)), k);
        f[ch] = sel(atTop, one, t);
    }
    const __m256i sr = _mm256_set1_epi32(4), sg = _mm256_set1_epi32(c.size * 4),
                  sb = _mm256_set1_epi32(c.size * c.size * 4);
    const __m256i c000 = _mm256_add_epi32(
        _mm256_add_epi32(_mm256_mullo_epi32(cell[0], sr), _mm256_mullo_epi32(cell[1], sg)),
        _mm256_mullo_epi32(cell[2], sb));
    const __m256i c111 = _mm256_add_epi32(c000, _mm256_add_epi32(sr, _mm256_add_epi32(sg, sb)));
    // The sorted fractions and the axes of the largest and smallest, as Cube::apply takes them.
    const __m256 hi01 = _mm256_max_ps(f[0], f[1]), lo01 = _mm256_min_ps(f[0], f[1]);
    const __m256 fa = _mm256_max_ps(hi01, f[2]), fc = _mm256_min_ps(lo01, f[2]);
    const __m256 fb = _mm256_max_ps(lo01, _mm256_min_ps(hi01, f[2]));
    const __m256 first0 = _mm256_and_ps(_mm256_cmp_ps(f[0], f[1], _CMP_GE_OQ),
                                        _mm256_cmp_ps(f[0], f[2], _CMP_GE_OQ));
    const __m256 last2 = _mm256_and_ps(_mm256_cmp_ps(f[2], f[1], _CMP_LE_OQ),
                                       _mm256_cmp_ps(f[2], f[0], _CMP_LE_OQ));
    const __m256i first = sel(first0, sr, sel(_mm256_cmp_ps(f[1], f[2], _CMP_GE_OQ), sg, sb));
    const __m256i last = sel(last2, sb, sel(_mm256_cmp_ps(f[1], f[0], _CMP_LE_OQ), sg, sr));
    const __m256i ca = _mm256_add_epi32(c000, first), cb = _mm256_sub_epi32(c111, last);
    const __m256 w[4] = {_mm256_sub_ps(one, fa), _mm256_sub_ps(fa, fb), _mm256_sub_ps(fb, fc),
                         fc};
    const __m256i corner[4] = {c000, ca, cb, c111};
    __m256 v[4][3];
    for (int k = 0; k < 4; ++k) corners8(c.nodes, corner[k], v[k]);
    for (int ch = 0; ch < 3; ++ch) {
        __m256 sum = _mm256_mul_ps(v[0][ch], w[0]);
        for (int k = 1; k < 4; ++k) sum = _mm256_add_ps(sum, _mm256_mul_ps(v[k][ch], w[k]));
        p.c[ch] = sum;
    }
}

// Curve::apply on eight pixels.
CELWATER_AVX2 void curve8(const float* table, Px8& p) {
    const __m256i limit = _mm256_set1_epi32(static_cast<int>(DisplayLut::kCurveLimitBits)),
                  magnitude = _mm256_set1_epi32(0x7FFFFFFF);
    for (__m256 x : p.c) {
        const __m256i m = _mm256_and_si256(_mm256_castps_si256(x), magnitude);
        p.ok = _mm256_and_ps(p.ok, _mm256_castsi256_ps(_mm256_cmpgt_epi32(limit, m)));
    }
    for (int ch = 0; ch < 3; ++ch) {
        const __m256i b = _mm256_castps_si256(_mm256_and_ps(p.c[ch], p.ok));
        const __m256 t = _mm256_mul_ps(
            _mm256_cvtepi32_ps(_mm256_and_si256(b, _mm256_set1_epi32(0xFFFF))),
            _mm256_set1_ps(1.0f / 65536.0f));
        const __m256i at = _mm256_slli_epi32(
            _mm256_add_epi32(_mm256_mullo_epi32(_mm256_srli_epi32(b, 16), _mm256_set1_epi32(3)),
                             _mm256_set1_epi32(ch)),
            1);
        __m256 lo, hi;
        pairs8(table, at, lo, hi);
        p.c[ch] = _mm256_add_ps(lo, _mm256_mul_ps(t, _mm256_sub_ps(hi, lo)));
    }
}

}  // namespace

CELWATER_AVX2 void DisplayLut::applyWide(float* rgb, std::size_t count,
                                         std::vector<std::size_t>& outside) const {
    // Eight blocks of eight go through each stage together: within a block every stage waits
    // for the one before (its lookups for its index arithmetic), the blocks are independent,
    // and the CPU overlaps them.
    constexpr std::size_t kBlocks = 8;
    for (std::size_t p0 = 0; p0 < count; p0 += 8 * kBlocks) {
        const std::size_t blocks = std::min(kBlocks, (count - p0) / 8);
        Px8 p[kBlocks];
        for (std::size_t k = 0; k < blocks; ++k) {
            load24(rgb + 3 * (p0 + 8 * k), p[k].c);
            p[k].ok = _mm256_castsi256_ps(_mm256_set1_epi32(-1));
        }
        for (const Stage& s : mStages) {
            const CubeView cube{s.cube.nodes.data(), s.cube.size, s.cube.lowBits, s.cube.low,
                                s.cube.invLow, s.cube.top};
            for (std::size_t k = 0; k < blocks; ++k) {
                if (s.isCube)
                    cube8(cube, p[k]);
                else
                    curve8(s.curve.table.data(), p[k]);
            }
        }
        for (std::size_t k = 0; k < blocks; ++k) {
            float* out = rgb + 3 * (p0 + 8 * k);
            const int ok = _mm256_movemask_ps(p[k].ok);
            if (ok == 0xFF) {
                store24(p[k].c, out);
                continue;
            }
            // Some lanes outside: those keep their input for the exact transform.
            alignas(32) float v[3][8];
            for (int ch = 0; ch < 3; ++ch) _mm256_store_ps(v[ch], p[k].c[ch]);
            for (int j = 0; j < 8; ++j) {
                if (!(ok >> j & 1)) {
                    outside.push_back(p0 + 8 * k + j);
                    continue;
                }
                for (int ch = 0; ch < 3; ++ch) out[3 * j + ch] = v[ch][j];
            }
        }
    }
}

bool DisplayLut::wideAvailable() {
    static const bool avx2 = __builtin_cpu_supports("avx2");
    return avx2;
}

}  // namespace celwater::io

#else  // not x86-64: one pixel at a time only

namespace celwater::io {
void DisplayLut::applyWide(float*, std::size_t, std::vector<std::size_t>&) const {}
bool DisplayLut::wideAvailable() { return false; }
}  // namespace celwater::io

#endif
