// celwater — EXR texture maps and renders through OpenEXR itself (not OIIO, whose ~260 shared
// libraries cost every process ~0.45 s to load): half float, named channels, the colour space
// recorded in the header. Same Image and options → same bytes, whatever the thread count.
#ifndef CELWATER_IO_EXR_EXR_WRITER_H
#define CELWATER_IO_EXR_EXR_WRITER_H

#include <celwater/framedata.h>
#include <celwater/image.h>

#include <array>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

namespace celwater::io {

struct ExrOptions {
    /// none, rle, zips, zip, piz, pxr24, b44, b44a, dwaa, dwab (lossless: none rle zips zip piz;
    /// pxr24 is lossless for half).
    std::string compression = "piz";
    /// zlib level for zip and zips (1 fastest … 9 smallest); -1 = OpenEXR's default (6).
    int zipLevel = -1;
    /// Header `colorspace`: the working-space name for colour layers, "Raw" for data-only ones.
    std::string colorSpace = "Raw";
    /// Colour space whose primaries go into `chromaticities`; "" = `colorSpace`. Data layers
    /// carry the working space's, as the output contract promises a compositor (the data
    /// channels themselves are never converted).
    std::string chromaticitiesOf;
    std::string layerName;                  ///< `celwater/layer`, omitted if empty
    std::optional<int> frame;               ///< `celwater/frame`, omitted if unset
    std::vector<std::string> dataChannels;  ///< `celwater/dataChannels` (comma-separated)
    std::vector<std::string> floatChannels;  ///< written as 32-bit float; the rest as half
    /// `capDate` ("YYYY:MM:DD hh:mm:ss"), omitted if empty (the default): the same Image must
    /// give the same bytes, so give a reproducible date only, never the wall clock.
    std::string captureDate;
    /// Further header attributes, by name: strings, floats and 4×4 matrices (Imath M44f,
    /// row-major m[row][col]), e.g. the render's camera and Cryptomatte manifest.
    std::vector<std::pair<std::string, std::string>> strings;
    std::vector<std::pair<std::string, float>> floats;
    std::vector<std::pair<std::string, std::array<float, 16>>> matrices;
};

/// The compression names writeExr accepts.
const std::vector<std::string>& exrCompressions();
/// Throws std::runtime_error naming `name` and the accepted ones if it is not one of them.
void validateExrCompression(const std::string& name);

/// EXR `chromaticities` (red, green, blue, white xy) for the colour spaces we know by name
/// (ACEScg/AP1 and ACES2065-1/AP0 with the ACES white, Rec.709 linear and sRGB with D65, and
/// their ACES CG config aliases); nullopt for any other space and for data ("Raw"), where the
/// attribute is omitted rather than guessed.
std::optional<std::array<float, 8>> exrChromaticities(const std::string& colorSpace);

/// Writes `img` as a half-float scanline EXR, channels in the Image's order, row 0 = first
/// scanline. Through AtomicPath: the final file appears whole or not at all. Throws
/// std::runtime_error (bad image, unknown compression, OpenEXR failure).
void writeExr(const std::filesystem::path& finalPath, const Image& img, const ExrOptions& options);

/// OpenEXR's compression threads for every later write (process-wide; 0 = every core, the
/// default when this is never called). The bytes do not depend on it.
void setExrThreads(int threads);

/// The maps' compression that picks per layer: piz for continuous tone
/// (TextureLayer::continuousTone), zip at zlib level 1 for the rest.
inline const char* const kAutoCompression = "auto";

/// A texture layer: colorspace = `workingSpace` if layer.hasColor (R, G, B), else "Raw"; every
/// channel but R, G, B is listed as data. `options` supplies compression (also
/// kAutoCompression) and frame.
void writeLayerExr(const std::filesystem::path& finalPath, const TextureLayer& layer,
                   const std::string& workingSpace, const ExrOptions& options = {});

}  // namespace celwater::io

#endif  // CELWATER_IO_EXR_EXR_WRITER_H
