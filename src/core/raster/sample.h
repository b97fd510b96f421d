// celwater — bilinear lookup of an Image in texture coordinates with repeat wrap: st in any
// range, st.y = 0 the bottom row, texel centres at (x + ½) / width. The shot renderer samples
// its texture layers with it, the longshore its beach texture.
#ifndef CELWATER_CORE_RASTER_SAMPLE_H
#define CELWATER_CORE_RASTER_SAMPLE_H

#include <celwater/image.h>

#include <glm/vec2.hpp>
#include <glm/vec4.hpp>

#include <cstddef>

namespace celwater {

namespace sample_detail {
/// floor() for values well inside int's range, without a libm call.
inline int floorInt(float x) {
    const int i = int(x);
    return x < float(i) ? i - 1 : i;
}
}  // namespace sample_detail

/// Channels ch[0 .. count) of `image` at st (−1 = the constant 1), bilinear, the image repeating
/// in both directions; NaN and infinities read as 0. The result's other components are 1.
inline glm::vec4 sampleRepeat(const Image& image, const int* ch, int count, glm::vec2 st) {
    using sample_detail::floorInt;
    const int w = image.width, h = image.height, nc = image.channelCount();
    // Wrap into [0, 1) first, then find the texels.
    auto frac = [](float v) {
        if (!(v > -1e6f && v < 1e6f)) return 0.0f;
        const float f = v - float(floorInt(v));
        return f >= 0.0f && f < 1.0f ? f : 0.0f;
    };
    const float fx = frac(st.x) * float(w) - 0.5f;
    const float fy = (1.0f - frac(st.y)) * float(h) - 0.5f;
    int x0 = floorInt(fx), y0 = floorInt(fy);  // in [-1, w] and [-1, h]
    const float tx = fx - float(x0), ty = fy - float(y0);
    x0 = x0 < 0 ? x0 + w : (x0 >= w ? x0 - w : x0);
    y0 = y0 < 0 ? y0 + h : (y0 >= h ? y0 - h : y0);
    const int x1 = x0 + 1 >= w ? 0 : x0 + 1, y1 = y0 + 1 >= h ? 0 : y0 + 1;
    const float* px = image.pixels.data();
    auto at = [&](int x, int y, int c) {
        return px[(std::size_t(y) * std::size_t(w) + std::size_t(x)) * std::size_t(nc) +
                  std::size_t(c)];
    };
    glm::vec4 out(1.0f);
    for (int k = 0; k < count; ++k) {
        const int c = ch[k];
        if (c < 0) continue;
        const float a = at(x0, y0, c) + (at(x1, y0, c) - at(x0, y0, c)) * tx;
        const float b = at(x0, y1, c) + (at(x1, y1, c) - at(x0, y1, c)) * tx;
        out[k] = a + (b - a) * ty;
    }
    return out;
}

}  // namespace celwater

#endif  // CELWATER_CORE_RASTER_SAMPLE_H
