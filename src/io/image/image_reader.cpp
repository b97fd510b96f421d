#include "io/image/image_reader.h"

#include <OpenImageIO/imageio.h>

#include <fmt/format.h>

#include <stdexcept>
#include <system_error>

namespace celwater::io {

namespace fs = std::filesystem;

ReadImage readImageRgb(const fs::path& path) {
    std::error_code ec;
    const fs::file_status st = fs::status(path, ec);
    if (ec || !fs::exists(st)) throw std::runtime_error("expected an image file, found nothing there");
    if (!fs::is_regular_file(st))
        throw std::runtime_error("expected an image file, found a folder or a special file");
    auto in = OIIO::ImageInput::open(path.string());
    if (!in) {
        std::string why = OIIO::geterror();
        throw std::runtime_error(fmt::format("expected an image OpenImageIO reads, found: {}",
                                             why.empty() ? "an unknown format" : why));
    }
    const OIIO::ImageSpec& spec = in->spec();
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
    out.image = Image(spec.width, spec.height, {"R", "G", "B"});
    const std::size_t count = static_cast<std::size_t>(spec.width) * spec.height;
    for (std::size_t i = 0; i < count; ++i)
        for (int c = 0; c < 3; ++c)
            out.image.pixels[i * 3 + c] = all[i * nc + (nc >= 3 ? c : 0)];
    return out;
}

}  // namespace celwater::io
