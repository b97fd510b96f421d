// celwater — reading an image a job names (e.g. a beach texture) through OIIO: any format OIIO
// reads (EXR, PNG, JPEG, TIFF, ...), its first three channels as R, G, B (a grey image gives
// the same value in all three), as float, top row first. OIIO lives in a module of its own
// (celwater_image_input.so, beside the plugins' folder), loaded on the first read: a process
// that reads no image never loads OIIO's ~260 libraries (~0.45 s of start-up).
#ifndef CELWATER_IO_IMAGE_IMAGE_READER_H
#define CELWATER_IO_IMAGE_IMAGE_READER_H

#include <celwater/image.h>

#include <filesystem>
#include <string>

namespace celwater::io {

/// The largest image read: each side at most this many pixels ...
constexpr int kMaxImageSide = 16384;
/// ... and at most this many pixels in all (32 Mpx: 384 MB of float RGB).
constexpr long long kMaxImagePixels = 1ll << 25;

struct ReadImage {
    Image image;             ///< channels R, G, B; values as stored (not colour converted)
    std::string colorSpace;  ///< the file's own tag (OIIO's oiio:ColorSpace), or ""
    bool floatingPoint = false;  ///< stored as half or float (scene-linear by convention)
};

/// Reads `path`. Checks before reading pixels: a regular file (not a folder, FIFO or device),
/// a format OIIO knows, a size within kMaxImageSide / kMaxImagePixels. Throws
/// std::runtime_error with a message that says what was expected and found (without the path:
/// the caller names the field and the file), or that the module could not be loaded.
ReadImage readImageRgb(const std::filesystem::path& path);

}  // namespace celwater::io

#endif  // CELWATER_IO_IMAGE_IMAGE_READER_H
