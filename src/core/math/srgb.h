// celwater — the sRGB transfer function (IEC 61966-2-1), for code that has no colour manager:
// the fallback of effects created without EffectContext::srgbToWorking, and the benchmarks;
// and to hand a linear Rec.709 colour (a USD asset's) to ColorManager::srgbToWorking.
// Everything else converts job colours through OCIO (io/color).
#ifndef CELWATER_CORE_MATH_SRGB_H
#define CELWATER_CORE_MATH_SRGB_H

#include <glm/vec3.hpp>

#include <cmath>

namespace celwater {

/// sRGB-encoded value to linear (per channel, no clamping).
inline float srgbToLinear(float c) {
    return c <= 0.04045f ? c / 12.92f : static_cast<float>(std::pow((c + 0.055) / 1.055, 2.4));
}

inline glm::vec3 srgbToLinear(const glm::vec3& c) {
    return {srgbToLinear(c.r), srgbToLinear(c.g), srgbToLinear(c.b)};
}

/// Linear value to sRGB-encoded (the inverse of srgbToLinear).
inline float linearToSrgb(float c) {
    return c <= 0.0031308f ? 12.92f * c : 1.055f * std::pow(c, 1.0f / 2.4f) - 0.055f;
}

inline glm::vec3 linearToSrgb(const glm::vec3& c) {
    return {linearToSrgb(c.r), linearToSrgb(c.g), linearToSrgb(c.b)};
}

}  // namespace celwater

#endif  // CELWATER_CORE_MATH_SRGB_H
