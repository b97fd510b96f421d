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

constexpr int kShift = 21;  // 23 - log2(kPerOctave): mantissa bits inside a cell
static_assert(DisplayLut::kPerOctave == 1 << (23 - kShift), "kShift follows kPerOctave");
// A curve's domain: magnitudes below 2^20 (display and scene values are far below).
constexpr std::uint32_t kCurveLimitBits = 0x49800000u;

}  // namespace

float DisplayLut::Cube::node(int i) const {
    if (i == 0) return 0.0f;
    return floatOf(lowBits + (static_cast<std::uint32_t>(i - 1) << kShift));
}

DisplayLut::Cube DisplayLut::makeCube(int topExp, const Apply& f) {
    Cube c;
    c.size = 2 + kOctaves * kPerOctave;
    c.low = std::ldexp(1.0f, topExp - kOctaves);
    c.top = std::ldexp(1.0f, topExp);
    c.lowBits = bitsOf(c.low);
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
    Curve c;
    c.table.assign(65536u * 3u, 0.0f);
    // Every float whose low 16 bits are 0; entries outside the domain stay unused.
    for (std::uint32_t i = 0; i < 65536u; ++i) {
        const float x = floatOf(i << 16);
        for (int ch = 0; ch < 3; ++ch) c.table[3 * i + ch] = std::isfinite(x) ? x : 0.0f;
    }
    f(c.table.data(), 65536u);
    return c;
}

bool DisplayLut::Cube::apply(float* px) const {
    if (!(px[0] >= 0.0f && px[0] <= top && px[1] >= 0.0f && px[1] <= top && px[2] >= 0.0f &&
          px[2] <= top))
        return false;  // also NaN
    int i[3];
    float f[3];
    for (int ch = 0; ch < 3; ++ch) {
        const float x = px[ch];
        if (x < low) {
            i[ch] = 0;
            f[ch] = x / low;
            continue;
        }
        const std::uint32_t d = bitsOf(x) - lowBits;
        i[ch] = 1 + static_cast<int>(d >> kShift);
        f[ch] = static_cast<float>(d & ((1u << kShift) - 1u)) * (1.0f / (1u << kShift));
        if (i[ch] == size - 1) {  // x == top, the last node
            i[ch] = size - 2;
            f[ch] = 1.0f;
        }
    }
    const std::size_t sg = static_cast<std::size_t>(size) * 4, sb = sg * size;
    const float* c000 = &nodes[i[2] * sb + i[1] * sg + i[0] * 4];
    // Tetrahedral: from corner 000 to 111 along the axes in the order of decreasing fraction;
    // the weights are the differences of the sorted fractions.
    std::size_t s1, s2;
    float fa, fb, fc;
    if (f[0] > f[1]) {
        if (f[1] > f[2]) { s1 = 4; s2 = sg; fa = f[0]; fb = f[1]; fc = f[2]; }
        else if (f[0] > f[2]) { s1 = 4; s2 = sb; fa = f[0]; fb = f[2]; fc = f[1]; }
        else { s1 = sb; s2 = 4; fa = f[2]; fb = f[0]; fc = f[1]; }
    } else {
        if (f[2] > f[1]) { s1 = sb; s2 = sg; fa = f[2]; fb = f[1]; fc = f[0]; }
        else if (f[2] > f[0]) { s1 = sg; s2 = sb; fa = f[1]; fb = f[2]; fc = f[0]; }
        else { s1 = sg; s2 = 4; fa = f[1]; fb = f[0]; fc = f[2]; }
    }
    const float* ca = c000 + s1;
    const float* cb = ca + s2;
    const float* c111 = c000 + 4 + sg + sb;
    const float w0 = 1.0f - fa, w1 = fa - fb, w2 = fb - fc, w3 = fc;
    for (int ch = 0; ch < 3; ++ch)
        px[ch] = c000[ch] * w0 + ca[ch] * w1 + cb[ch] * w2 + c111[ch] * w3;
    return true;
}

bool DisplayLut::Curve::apply(float* px) const {
    std::uint32_t b[3];
    for (int ch = 0; ch < 3; ++ch) b[ch] = bitsOf(px[ch]);
    if ((b[0] & 0x7FFFFFFFu) >= kCurveLimitBits || (b[1] & 0x7FFFFFFFu) >= kCurveLimitBits ||
        (b[2] & 0x7FFFFFFFu) >= kCurveLimitBits)
        return false;
    for (int ch = 0; ch < 3; ++ch) {
        const std::uint32_t k = b[ch] >> 16;
        const float t = static_cast<float>(b[ch] & 0xFFFFu) * (1.0f / 65536.0f);
        const float lo = table[3 * k + ch], hi = table[3 * (k + 1) + ch];
        px[ch] = lo + t * (hi - lo);
    }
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

bool DisplayLut::applyPixel(float* px) const {
    for (const Stage& s : mStages)
        if (!(s.isCube ? s.cube.apply(px) : s.curve.apply(px))) return false;
    return true;
}

void DisplayLut::apply(float* rgb, std::size_t count) const {
    std::vector<std::size_t> outside;  // pixels left for the exact processor
    for (std::size_t p = 0; p < count; ++p) {
        float px[3] = {rgb[3 * p], rgb[3 * p + 1], rgb[3 * p + 2]};
        if (!applyPixel(px)) {
            outside.push_back(p);
            continue;
        }
        std::memcpy(rgb + 3 * p, px, sizeof px);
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
    const Cube c = [] {
        Cube k;
        k.size = 2 + kOctaves * kPerOctave;
        k.lowBits = bitsOf(std::ldexp(1.0f, kTopExp - kOctaves));
        return k;
    }();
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
