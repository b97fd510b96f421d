// Placeholder until the renderer lands: a sky gradient only.
#include "core/render/shot.h"

namespace celwater {

Image renderShot(const FrameData&, const RenderSettings& settings, const ShotLook& look) {
    Image img(settings.width, settings.height, {"R", "G", "B", "A"}, 1.0f);
    for (int y = 0; y < img.height; ++y)
        for (int x = 0; x < img.width; ++x) {
            float t = static_cast<float>(y) / static_cast<float>(img.height);
            glm::vec3 c = look.skyZenith * (1.0f - t) + look.skyHorizon * t;
            for (int ch = 0; ch < 3; ++ch) img.at(x, y, ch) = c[ch];
        }
    return img;
}

}  // namespace celwater
