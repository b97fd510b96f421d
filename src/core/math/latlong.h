// celwater — the texel directions of a latitude-longitude environment map (OpenEXR's layout:
// +Y the top pole, the centre column towards +Z, each texel the direction of its centre), for
// the domes' environment textures (the caustics' and the sea effects' sky).
#ifndef CELWATER_CORE_MATH_LATLONG_H
#define CELWATER_CORE_MATH_LATLONG_H

#include <glm/vec2.hpp>
#include <glm/vec3.hpp>

#include <cmath>
#include <cstddef>
#include <vector>

namespace celwater {

class LatLongMap {
public:
    /// A w × h map; the longitudes repeat on every row, so their sines and cosines are made once.
    LatLongMap(int w, int h) : mH(h), mLonSinCos(static_cast<std::size_t>(w)) {
        for (int x = 0; x < w; ++x) {
            const double lon = kPi - 2.0 * kPi * (x + 0.5) / w;
            mLonSinCos[static_cast<std::size_t>(x)] = {std::sin(lon), std::cos(lon)};
        }
    }
    /// Row y's latitude as (cos, sin).
    glm::dvec2 row(int y) const {
        const double lat = 0.5 * kPi - kPi * (y + 0.5) / mH;
        return {std::cos(lat), std::sin(lat)};
    }
    /// The unit direction of texel (x, y), `lat` = row(y).
    glm::dvec3 direction(int x, const glm::dvec2& lat) const {
        const glm::dvec2 sc = mLonSinCos[static_cast<std::size_t>(x)];
        return {lat.x * sc.x, lat.y, lat.x * sc.y};
    }

private:
    static constexpr double kPi = 3.14159265358979323846;
    int mH;
    std::vector<glm::dvec2> mLonSinCos;
};

}  // namespace celwater

#endif  // CELWATER_CORE_MATH_LATLONG_H
