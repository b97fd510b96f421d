// celwater — the image reader module: the one piece of celwater that links OpenImageIO. Loaded
// (dlopen) only when a job names an image file, so that a task without one does not pay for
// OIIO's ~260 shared libraries at start-up (see image_reader.cpp, which calls it).
#include "io/image/image_reader.h"

#include <OpenImageIO/imageio.h>

#include <fmt/format.h>

#include <exception>
#include <string>
#include <vector>

namespace {

using celwater::io::ReadImage;

ReadImage readWithOiio(const std::string& path) {
    auto in = OIIO::ImageInput::open(path);
    if (!in) {
        std::string why = OIIO::geterror();
        throw std::runtime_error(fmt::format("expected an image OpenImageIO reads, found: {}",
                                             why.empty() ? "an unknown format" : why));
    }
    const OIIO::ImageSpec& spec = in->spec();
    using celwater::io::kMaxImagePixels;
    using celwater::io::kMaxImageSide;
    if (spec.width <= 0 || spec.height <= 0 || spec.width > kMaxImageSide ||
        spec.height > kMaxImageSide ||
        static_cast<long long>(spec.width) * spec.height > kMaxImagePixels)
        throw std::runtime_error(fmt::format(
            "expected an image of at most {0}×{0} pixels and {1} pixels in all, found {2}×{3}",
            kMaxImageSide, kMaxImagePixels, spec.width, spec.height));
    if (spec.nchannels < 1) throw std::runtime_error("expected an image with channels, found none");
    ReadImage out;
    out.colorSpace = spec.get_string_attribute("oiio:ColorSpace");
    out.floatingPoint = spec.format.is_floating_point();
    const int nc = spec.nchannels;
    std::vector<float> all(static_cast<std::size_t>(spec.width) * spec.height * nc);
    // The first subimage, mip level 0, every channel as float; OIIO converts integer formats to
    // [0, 1].
    if (!in->read_image(0, 0, 0, nc, OIIO::TypeDesc::FLOAT, all.data()))
        throw std::runtime_error(fmt::format("could not read its pixels: {}", in->geterror()));
    in->close();
    out.image = celwater::Image(spec.width, spec.height, {"R", "G", "B"});
    const std::size_t count = static_cast<std::size_t>(spec.width) * spec.height;
    for (std::size_t i = 0; i < count; ++i)
        for (int c = 0; c < 3; ++c)
            out.image.pixels[i * 3 + c] = all[i * nc + (nc >= 3 ? c : 0)];
    return out;
}

}  // namespace

/// The module's one entry point, looked up by this name in image_reader.cpp: no exception
/// crosses it.
extern "C" __attribute__((visibility("default"))) bool celwater_read_image_rgb(
    const char* path, ReadImage* out, std::string* error) {
    try {
        *out = readWithOiio(path);
        return true;
    } catch (const std::exception& e) {
        *error = e.what();
    } catch (...) {
        *error = "unknown error";
    }
    return false;
}
