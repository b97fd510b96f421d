#include "io/preview/preview_writer.h"

#include "io/atomic_file.h"

#include <png.h>
#include <zlib.h>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <string>
#include <stdexcept>

namespace celwater::io {

namespace fs = std::filesystem;

std::vector<std::uint8_t> previewPixels(const Image& sceneLinear, const ColorManager& color) {
    const int r = sceneLinear.channelIndex("R"), g = sceneLinear.channelIndex("G"),
              b = sceneLinear.channelIndex("B");
    if (r < 0 || g < 0 || b < 0)
        throw std::runtime_error("preview: the image has no R, G, B channels");
    // Only R, G, B travel to the display transform, a row at a time, straight into bytes:
    // each pixel on its own, so the split into rows and threads cannot change a byte.
    const std::size_t w = static_cast<std::size_t>(sceneLinear.width);
    const std::size_t nch = sceneLinear.channels.size();
    std::vector<std::uint8_t> bytes(w * static_cast<std::size_t>(sceneLinear.height) * 3);
    tbb::parallel_for(tbb::blocked_range<int>(0, sceneLinear.height, 16),
                      [&](const tbb::blocked_range<int>& rows) {
        std::vector<float> rgb(w * 3);
        for (int y = rows.begin(); y != rows.end(); ++y) {
            packRgb(sceneLinear.pixels.data() + y * w * nch, w, nch, r, g, b, rgb.data());
            color.toDisplayPreview(rgb.data(), w);  // within a code value of toDisplay()
            std::uint8_t* dst = bytes.data() + y * w * 3;
            for (std::size_t i = 0; i < rgb.size(); ++i) dst[i] = toDisplayByte(rgb[i]);
        }
    });
    return bytes;
}

namespace {

// libpng reports errors by longjmp: the message goes to the caller's string first, and the
// frame that calls setjmp holds nothing with a destructor.
void onPngError(png_structp png, png_const_charp message) {
    *static_cast<std::string*>(png_get_error_ptr(png)) = message;
    png_longjmp(png, 1);
}
void onPngWarning(png_structp, png_const_charp) {}

/// 8-bit RGB rows → PNG on `file`; false with `error` set on failure.
bool writePngRgb(std::FILE* file, int width, int height, const std::uint8_t* rgb,
                 std::string& error) {
    png_structp png = png_create_write_struct(PNG_LIBPNG_VER_STRING, &error, onPngError, onPngWarning);
    if (!png) return false;
    png_infop info = png_create_info_struct(png);
    if (!info || setjmp(png_jmpbuf(png))) {
        png_destroy_write_struct(&png, info ? &info : nullptr);
        return false;
    }
    png_init_io(png, file);
    // Lossless either way; how hard to squeeze is a matter of time. zlib's run-length strategy
    // on the "sub" filter (each byte minus its left neighbour: flat cel colours become runs of
    // zeros) instead of level 3 with every filter tried per row: preview stage of the caustics
    // example on one core 142-213 against 247-369 ms (the display transform included), 8 % more
    // bytes (level 6, the default, took twice level 3's time).
    png_set_compression_level(png, 3);
    png_set_compression_strategy(png, Z_RLE);
    png_set_filter(png, PNG_FILTER_TYPE_BASE, PNG_FILTER_SUB);
    png_set_IHDR(png, info, static_cast<png_uint_32>(width), static_cast<png_uint_32>(height), 8,
                 PNG_COLOR_TYPE_RGB, PNG_INTERLACE_NONE, PNG_COMPRESSION_TYPE_DEFAULT,
                 PNG_FILTER_TYPE_DEFAULT);
    png_write_info(png, info);
    const std::size_t stride = static_cast<std::size_t>(width) * 3;
    for (int y = 0; y < height; ++y) png_write_row(png, rgb + stride * static_cast<std::size_t>(y));
    png_write_end(png, nullptr);
    png_destroy_write_struct(&png, &info);
    return true;
}

}  // namespace

void writePreviewPng(const fs::path& finalPath, const Image& sceneLinear,
                     const ColorManager& color) {
    if (sceneLinear.empty())
        throw std::runtime_error("PNG " + finalPath.string() + ": image is empty");
    if (sceneLinear.pixels.size() !=
        static_cast<std::size_t>(sceneLinear.width) * sceneLinear.height *
            sceneLinear.channels.size())
        throw std::runtime_error("PNG " + finalPath.string() + ": pixel buffer size mismatch");
    const std::vector<std::uint8_t> bytes = previewPixels(sceneLinear, color);

    AtomicPath out(finalPath);
    std::FILE* file = std::fopen(out.temp().c_str(), "wb");
    if (!file)
        throw std::runtime_error("PNG " + finalPath.string() + ": " + std::strerror(errno));
    std::string error;
    const bool written = writePngRgb(file, sceneLinear.width, sceneLinear.height, bytes.data(), error);
    const bool closed = std::fclose(file) == 0;
    if (!written || !closed)
        throw std::runtime_error("PNG " + finalPath.string() + ": " +
                                 (error.empty() ? std::string("write failed") : error));
    out.commit();
}

}  // namespace celwater::io
