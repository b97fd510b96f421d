// celwater — float images, the currency between effects, the renderer and the writers.
#ifndef CELWATER_IMAGE_H
#define CELWATER_IMAGE_H

#include <cstddef>
#include <string>
#include <vector>

namespace celwater {

/// A float image with named, interleaved channels. Row 0 is the top of the image (as EXR and PNG
/// store it); pixel (x, y) covers [x, x+1) × [y, y+1) with its centre at (x+0.5, y+0.5).
/// Values are scene-linear in the working colour space (colour channels) or plain data.
struct Image {
    int width = 0;
    int height = 0;
    std::vector<std::string> channels;  ///< e.g. {"R","G","B","A"} or {"dx","dy","dz"}
    std::vector<float> pixels;          ///< width * height * channels.size(), row-major

    Image() = default;
    Image(int w, int h, std::vector<std::string> names, float fill = 0.0f)
        : width(w), height(h), channels(std::move(names)),
          pixels(static_cast<std::size_t>(w) * static_cast<std::size_t>(h) * channels.size(), fill) {}

    int channelCount() const { return static_cast<int>(channels.size()); }
    bool empty() const { return width <= 0 || height <= 0 || channels.empty(); }
    /// Index of a channel by name, or -1.
    int channelIndex(const std::string& name) const {
        for (std::size_t i = 0; i < channels.size(); ++i)
            if (channels[i] == name) return static_cast<int>(i);
        return -1;
    }
    float& at(int x, int y, int c) {
        return pixels[(static_cast<std::size_t>(y) * width + x) * channels.size() + c];
    }
    float at(int x, int y, int c) const {
        return pixels[(static_cast<std::size_t>(y) * width + x) * channels.size() + c];
    }
};

}  // namespace celwater

#endif  // CELWATER_IMAGE_H
