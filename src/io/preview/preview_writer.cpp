#include "io/preview/preview_writer.h"

#include "io/atomic_file.h"

#include <OpenImageIO/imageio.h>

#include <cmath>
#include <stdexcept>

namespace celwater::io {

namespace fs = std::filesystem;

std::uint8_t toDisplayByte(float v) {
    if (!(v > 0.0f)) return 0;  // also NaN
    if (v >= 1.0f) return 255;
    return static_cast<std::uint8_t>(std::floor(v * 255.0f + 0.5f));
}

std::vector<std::uint8_t> previewPixels(const Image& sceneLinear, const ColorManager& color) {
    const int r = sceneLinear.channelIndex("R"), g = sceneLinear.channelIndex("G"),
              b = sceneLinear.channelIndex("B");
    if (r < 0 || g < 0 || b < 0)
        throw std::runtime_error("preview: the image has no R, G, B channels");
    // Only R, G, B travel to the display transform.
    Image rgb(sceneLinear.width, sceneLinear.height, {"R", "G", "B"});
    const std::size_t n = static_cast<std::size_t>(sceneLinear.width) * sceneLinear.height;
    const std::size_t nch = sceneLinear.channels.size();
    for (std::size_t p = 0; p < n; ++p) {
        rgb.pixels[3 * p + 0] = sceneLinear.pixels[p * nch + r];
        rgb.pixels[3 * p + 1] = sceneLinear.pixels[p * nch + g];
        rgb.pixels[3 * p + 2] = sceneLinear.pixels[p * nch + b];
    }
    color.toDisplayPreview(rgb);  // within a code value of toDisplay(): see ColorManager
    std::vector<std::uint8_t> bytes(rgb.pixels.size());
    for (std::size_t i = 0; i < bytes.size(); ++i) bytes[i] = toDisplayByte(rgb.pixels[i]);
    return bytes;
}

void writePreviewPng(const fs::path& finalPath, const Image& sceneLinear,
                     const ColorManager& color) {
    if (sceneLinear.empty())
        throw std::runtime_error("PNG " + finalPath.string() + ": image is empty");
    if (sceneLinear.pixels.size() !=
        static_cast<std::size_t>(sceneLinear.width) * sceneLinear.height *
            sceneLinear.channels.size())
        throw std::runtime_error("PNG " + finalPath.string() + ": pixel buffer size mismatch");
    const std::vector<std::uint8_t> bytes = previewPixels(sceneLinear, color);

    OIIO::ImageSpec spec(sceneLinear.width, sceneLinear.height, 3, OIIO::TypeDesc::UINT8);
    // zlib level 3 instead of OIIO's 6: half the time for a 1920x1080 preview (~210 against
    // ~420 ms on one busy core), 11 % more bytes; the pixels are the same (lossless).
    spec.attribute("png:compressionLevel", 3);
    AtomicPath out(finalPath);
    {
        auto output = OIIO::ImageOutput::create("png");
        if (!output)
            throw std::runtime_error("PNG " + finalPath.string() + ": " + OIIO::geterror());
        if (!output->open(out.temp().string(), spec) ||
            !output->write_image(OIIO::TypeDesc::UINT8, bytes.data()) || !output->close())
            throw std::runtime_error("PNG " + finalPath.string() + ": " + output->geterror());
    }
    out.commit();
}

}  // namespace celwater::io
