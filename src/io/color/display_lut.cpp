#include "io/color/display_lut.h"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <cstring>

namespace celwater::io {

namespace {

std::uint32_t bitsOf(float x) {
    std::uint32_t b;
    std::memcpy(&b, &x, sizeof b);
    return b;
}

float floatOf(std::uint32_t b) {
    float x;
    std::memcpy(&x, &b, sizeof x);
    return x;
}

constexpr int kShift = DisplayLut::kCellShift;

// How many of the `count` RGB pixels equal their left neighbour bit for bit.
std::size_t countRepeats(const float* rgb, std::size_t count) {
    std::size_t repeats = 0;
    for (std::size_t i = 1; i < count; ++i) {
        const float* p = rgb + 3 * i;
        repeats += (bitsOf(p[0]) == bitsOf(p[-3])) & (bitsOf(p[1]) == bitsOf(p[-2])) &
                   (bitsOf(p[2]) == bitsOf(p[-1]));
    }
    return repeats;
}
constexpr std::uint32_t kCurveLimitBits = DisplayLut::kCurveLimitBits;

}  // namespace

float DisplayLut::Cube::node(int i) const {
    if (i == 0) return 0.0f;
    return floatOf(lowBits + (static_cast<std::uint32_t>(i - 1) << kShift));
}

DisplayLut::Cube DisplayLut::cubeNodes(int topExp) {
    Cube c;
    c.size = 2 + kOctaves * kPerOctave;
    c.low = std::ldexp(1.0f, topExp - kOctaves);
    c.invLow = std::ldexp(1.0f, kOctaves - topExp);
    c.top = std::ldexp(1.0f, topExp);
    c.lowBits = bitsOf(c.low);
    return c;
}

DisplayLut::Cube DisplayLut::makeCube(int topExp, const Apply& f) {
    Cube c = cubeNodes(topExp);
    const std::size_t n = c.size;
    c.nodes.assign(n * n * n * 4, 0.0f);
    // One blue slice per task: every node is computed on its own.
    tbb::parallel_for(0, c.size, [&](int b) {
        std::vector<float> rgb(n * n * 3);
        for (std::size_t g = 0; g < n; ++g)
            for (std::size_t r = 0; r < n; ++r) {
                float* p = &rgb[3 * (g * n + r)];
                p[0] = c.node(static_cast<int>(r));
                p[1] = c.node(static_cast<int>(g));
                p[2] = c.node(b);
            }
        f(rgb.data(), n * n);
        float* slice = &c.nodes[static_cast<std::size_t>(b) * n * n * 4];
        for (std::size_t k = 0; k < n * n; ++k)
            for (int ch = 0; ch < 3; ++ch) slice[4 * k + ch] = rgb[3 * k + ch];
    });
    return c;
}

DisplayLut::Curve DisplayLut::makeCurve(const Apply& f) {
    // Every float whose low 16 bits are 0; entries outside the domain stay unused.
    std::vector<float> at(65536u * 3u);
    for (std::uint32_t i = 0; i < 65536u; ++i) {
        const float x = floatOf(i << 16);
        for (int ch = 0; ch < 3; ++ch) at[3 * i + ch] = std::isfinite(x) ? x : 0.0f;
    }
    f(at.data(), 65536u);
    Curve c;
    c.table.assign(2 * at.size(), 0.0f);
    for (std::size_t k = 0; k < at.size(); ++k) {
        c.table[2 * k] = at[k];
        if (k + 3 < at.size()) c.table[2 * k + 1] = at[k + 3];
    }
    return c;
}

namespace {
using Vec4i = std::int32_t __attribute__((vector_size(16)));
using Vec4u = std::uint32_t __attribute__((vector_size(16)));

// As SSE's maxps and minps (and display_lut_wide.cpp's): the second operand on a tie.
float greater(float a, float b) { return a > b ? a : b; }
float lesser(float a, float b) { return a < b ? a : b; }
}  // namespace

bool DisplayLut::Cube::apply(Vec4& px) const {
    if (!(px[0] >= 0.0f && px[0] <= top && px[1] >= 0.0f && px[1] <= top && px[2] >= 0.0f &&
          px[2] <= top))
        return false;  // also NaN
    // The cell and the fraction inside it, each channel alike and without branches: log-spaced
    // from kLow (the bits above a cell's mantissa), linear from 0 to kLow (1 / kLow is a power
    // of two: the product is exact), the top node folded into the last cell.
    Vec4u bits;
    std::memcpy(&bits, &px, sizeof bits);
    const Vec4u d = bits - lowBits;
    Vec4i cell = 1 + (Vec4i)(d >> kShift);
    Vec4 f = __builtin_convertvector((Vec4i)(d & ((1u << kShift) - 1u)), Vec4) *
             (1.0f / (1u << kShift));
    const Vec4i below = px < low;
    cell = below ? Vec4i{} : cell;
    f = below ? px * invLow : f;
    const Vec4i atTop = cell == size - 1;
    cell = atTop ? cell - 1 : cell;
    f = atTop ? Vec4{} + 1.0f : f;

    // Tetrahedral: from corner 000 to 111, first along the axis of the largest fraction, last
    // along the axis of the smallest; the weights are the differences of the sorted fractions.
    // On a tie either axis will do: the corner it picks gets weight 0.
    const int stride[3] = {4, size * 4, size * size * 4};
    const float f0 = f[0], f1 = f[1], f2 = f[2];
    const float fa = greater(greater(f0, f1), f2), fc = lesser(lesser(f0, f1), f2);
    const float fb = greater(lesser(f0, f1), lesser(greater(f0, f1), f2));
    const int first = f0 >= f1 && f0 >= f2 ? stride[0] : f1 >= f2 ? stride[1] : stride[2];
    const int last = f2 <= f1 && f2 <= f0 ? stride[2] : f1 <= f0 ? stride[1] : stride[0];
    const float* c000 = &nodes[cell[0] * stride[0] + cell[1] * stride[1] + cell[2] * stride[2]];
    const float* c111 = c000 + stride[0] + stride[1] + stride[2];
    Vec4 v000, va, vb, v111;
    std::memcpy(&v000, c000, sizeof v000);
    std::memcpy(&va, c000 + first, sizeof va);
    std::memcpy(&vb, c111 - last, sizeof vb);
    std::memcpy(&v111, c111, sizeof v111);
    px = v000 * (1.0f - fa) + va * (fa - fb) + vb * (fb - fc) + v111 * fc;
    return true;
}

bool DisplayLut::Curve::apply(Vec4& px) const {
    Vec4u bits;
    std::memcpy(&bits, &px, sizeof bits);
    const Vec4u magnitude = bits & 0x7FFFFFFFu;
    if (magnitude[0] >= kCurveLimitBits || magnitude[1] >= kCurveLimitBits ||
        magnitude[2] >= kCurveLimitBits)
        return false;
    const Vec4u k = bits >> 16;
    const Vec4 t = __builtin_convertvector((Vec4i)(bits & 0xFFFFu), Vec4) * (1.0f / 65536.0f);
    const float* at[3] = {&table[2 * (3 * k[0])], &table[2 * (3 * k[1] + 1)],
                          &table[2 * (3 * k[2] + 2)]};
    const Vec4 lo = {at[0][0], at[1][0], at[2][0], 0.0f};
    const Vec4 hi = {at[0][1], at[1][1], at[2][1], 0.0f};
    px = lo + t * (hi - lo);
    return true;
}

DisplayLut::DisplayLut(const std::vector<Run>& runs, Apply exact) : mExact(std::move(exact)) {
    // The first cube's nodes, pushed through the stages baked so far: what a later cube sees.
    std::vector<float> seen;
    for (const Run& run : runs) {
        Stage s;
        s.isCube = !run.perChannel;
        if (!s.isCube) {
            s.curve = makeCurve(run.apply);
        } else if (seen.empty()) {
            s.cube = makeCube(kTopExp, run.apply);
            const int n = s.cube.size;
            for (int b = 0; b < n; ++b)
                for (int g = 0; g < n; ++g)
                    for (int r = 0; r < n; ++r)
                        for (int i : {r, g, b}) seen.push_back(s.cube.node(i));
        } else {
            float top = 0.0f;
            for (float v : seen) top = std::max(top, std::isfinite(v) ? v : 0.0f);
            s.cube = makeCube(std::max(-100, std::ilogb(top) + 1), run.apply);
        }
        if (!seen.empty()) run.apply(seen.data(), seen.size() / 3);
        mStages.push_back(std::move(s));
    }
}

void DisplayLut::apply(float* rgb, std::size_t count, bool wide) const {
    // A cel look is flat: many pixels of a band repeat their left neighbour bit for bit (a third
    // of the caustics example's shot). Each run of equal pixels is then transformed once, in
    // chunks that stay in cache; equal bits in give equal bits out, so the result is what
    // transforming every pixel gives. A chunk with few repeats (a sky gradient, haze) is
    // transformed in place, not copied.
    constexpr std::size_t kChunk = 1024;
    thread_local std::vector<float> distinct;
    thread_local std::vector<std::uint32_t> runs;
    distinct.resize(3 * kChunk);
    runs.resize(kChunk);
    for (std::size_t start = 0; start < count; start += kChunk) {
        float* const px = rgb + 3 * start;
        const std::size_t n = std::min(kChunk, count - start);
        if (8 * countRepeats(px, n) < n) {
            applyEach(px, n, wide);
            continue;
        }
        std::size_t k = 0;
        for (std::size_t i = 0; i < n; ++i) {
            if (i > 0 && std::memcmp(px + 3 * i, px + 3 * i - 3, 3 * sizeof(float)) == 0) {
                ++runs[k - 1];
                continue;
            }
            std::memcpy(&distinct[3 * k], px + 3 * i, 3 * sizeof(float));
            runs[k++] = 1;
        }
        applyEach(distinct.data(), k, wide);
        float* out = px;
        for (std::size_t j = 0; j < k; ++j)
            for (std::uint32_t r = 0; r < runs[j]; ++r, out += 3)
                std::memcpy(out, &distinct[3 * j], 3 * sizeof(float));
    }
}

void DisplayLut::applyEach(float* rgb, std::size_t count, bool wide) const {
    std::vector<std::size_t> outside;  // pixels left for the exact processor
    const std::size_t first = wide && wideAvailable() ? count / 8 * 8 : 0;
    if (first > 0) applyWide(rgb, first, outside);
    for (std::size_t p = first; p < count; ++p) {
        Vec4 px = {rgb[3 * p], rgb[3 * p + 1], rgb[3 * p + 2], 0.0f};
        bool inside = true;
        for (const Stage& s : mStages)
            if (!(inside = s.isCube ? s.cube.apply(px) : s.curve.apply(px))) break;
        if (!inside) {
            outside.push_back(p);
            continue;
        }
        for (int ch = 0; ch < 3; ++ch) rgb[3 * p + ch] = px[ch];
    }
    if (outside.empty()) return;
    std::vector<float> buffer(outside.size() * 3);
    for (std::size_t n = 0; n < outside.size(); ++n)
        std::memcpy(&buffer[3 * n], rgb + 3 * outside[n], 3 * sizeof(float));
    mExact(buffer.data(), outside.size());
    for (std::size_t n = 0; n < outside.size(); ++n)
        std::memcpy(rgb + 3 * outside[n], &buffer[3 * n], 3 * sizeof(float));
}

std::vector<float> DisplayLut::probePoints() {
    const Cube c = cubeNodes(kTopExp);
    std::vector<float> at;
    for (int b = 0; b + 1 < c.size; b += 2)
        for (int g = 0; g + 1 < c.size; g += 2)
            for (int r = 0; r + 1 < c.size; r += 2)
                for (float t : {0.5f, 0.33f}) {
                    const int i[3] = {r, g, b};
                    for (int ch = 0; ch < 3; ++ch) {
                        const float lo = c.node(i[ch]), hi = c.node(i[ch] + 1);
                        at.push_back(lo + (ch == 1 ? 1.0f - t : t) * (hi - lo));
                    }
                }
    return at;
}

}  // namespace celwater::io
