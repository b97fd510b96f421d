#include "io/exr/exr_writer.h"

#include "io/atomic_file.h"

#include <OpenImageIO/imageio.h>

#include <algorithm>
#include <set>
#include <stdexcept>

namespace celwater::io {

namespace fs = std::filesystem;

namespace {

std::string joined(const std::vector<std::string>& names, const char* sep) {
    std::string out;
    for (const auto& n : names) out += (out.empty() ? "" : sep) + n;
    return out;
}

void checkImage(const fs::path& path, const Image& img) {
    const std::string what = "EXR " + path.string() + ": ";
    if (img.width <= 0 || img.height <= 0)
        throw std::runtime_error(what + "image is empty (" + std::to_string(img.width) + "x" +
                                 std::to_string(img.height) + ")");
    if (img.channels.empty()) throw std::runtime_error(what + "image has no channels");
    std::set<std::string> seen;
    for (const auto& c : img.channels) {
        if (c.empty()) throw std::runtime_error(what + "a channel has an empty name");
        if (!seen.insert(c).second)
            throw std::runtime_error(what + "channel '" + c + "' appears twice");
    }
    const std::size_t expected = static_cast<std::size_t>(img.width) *
                                 static_cast<std::size_t>(img.height) * img.channels.size();
    if (img.pixels.size() != expected)
        throw std::runtime_error(what + "pixel buffer holds " + std::to_string(img.pixels.size()) +
                                 " floats, expected " + std::to_string(expected));
}

}  // namespace

const std::vector<std::string>& exrCompressions() {
    static const std::vector<std::string> names = {"none", "rle",  "zips", "zip",  "piz",
                                                   "pxr24", "b44", "b44a", "dwaa", "dwab"};
    return names;
}

void validateExrCompression(const std::string& name) {
    const auto& names = exrCompressions();
    if (std::find(names.begin(), names.end(), name) == names.end())
        throw std::runtime_error("unknown EXR compression '" + name + "'; expected one of: " +
                                 joined(names, ", "));
}

std::optional<std::array<float, 8>> exrChromaticities(const std::string& cs) {
    // red xy, green xy, blue xy, white xy.
    static const std::array<float, 8> ap1 = {0.713f, 0.293f, 0.165f, 0.830f,
                                             0.128f, 0.044f, 0.32168f, 0.33767f};
    static const std::array<float, 8> ap0 = {0.7347f, 0.2653f, 0.0f, 1.0f,
                                             0.0001f, -0.0770f, 0.32168f, 0.33767f};
    static const std::array<float, 8> rec709 = {0.64f, 0.33f, 0.30f, 0.60f,
                                                0.15f, 0.06f, 0.3127f, 0.3290f};
    for (const char* n : {"ACEScg", "ACES - ACEScg", "lin_ap1", "lin_ap1_scene"})
        if (cs == n) return ap1;
    for (const char* n : {"ACES2065-1", "ACES - ACES2065-1", "aces2065_1", "lin_ap0"})
        if (cs == n) return ap0;
    for (const char* n : {"Linear Rec.709 (sRGB)", "lin_rec709_srgb", "lin_rec709", "lin_srgb",
                          "Utility - Linear - sRGB", "Utility - Linear - Rec.709",
                          "sRGB - Texture", "srgb_tx", "Utility - sRGB - Texture"})
        if (cs == n) return rec709;
    return std::nullopt;
}

void writeExr(const fs::path& finalPath, const Image& img, const ExrOptions& options) {
    // Everything that can be refused is refused before a file exists.
    validateExrCompression(options.compression);
    checkImage(finalPath, img);

    OIIO::ImageSpec spec(img.width, img.height, img.channelCount(), OIIO::TypeDesc::HALF);
    spec.channelnames = img.channels;
    if (!options.floatChannels.empty()) {
        for (const auto& name : img.channels) {
            const bool full = std::find(options.floatChannels.begin(), options.floatChannels.end(),
                                        name) != options.floatChannels.end();
            spec.channelformats.push_back(full ? OIIO::TypeDesc::FLOAT : OIIO::TypeDesc::HALF);
        }
    }
    spec.alpha_channel = img.channelIndex("A");
    spec.z_channel = -1;
    spec.attribute("compression", options.compression);
    // OIIO does not write oiio:ColorSpace into EXR; a plain string attribute is what readers see.
    spec.attribute("colorspace", options.colorSpace.empty() ? "Raw" : options.colorSpace);
    if (auto chroma = exrChromaticities(options.chromaticitiesOf.empty() ? options.colorSpace
                                                                         : options.chromaticitiesOf))
        spec.attribute("chromaticities", OIIO::TypeDesc(OIIO::TypeDesc::FLOAT, 8), chroma->data());
    if (!options.layerName.empty()) spec.attribute("celwater/layer", options.layerName);
    if (options.frame) spec.attribute("celwater/frame", *options.frame);
    if (!options.dataChannels.empty())
        spec.attribute("celwater/dataChannels", joined(options.dataChannels, ","));
    // OIIO's EXR writer stamps the current time into `capDate` unless the spec has "DateTime";
    // a clock in the header would make every run's bytes differ. Every way of suppressing the
    // attribute makes OIIO print a debug line per file, so it holds the caller's reproducible
    // date (e.g. from SOURCE_DATE_EPOCH) or stays empty.
    spec.attribute("DateTime", options.captureDate);

    AtomicPath out(finalPath);
    {
        // By format name: a caller's odd extension must not turn the file into another format.
        auto output = OIIO::ImageOutput::create("openexr");
        if (!output)
            throw std::runtime_error("EXR " + finalPath.string() + ": " + OIIO::geterror());
        if (!output->open(out.temp().string(), spec))
            throw std::runtime_error("EXR " + finalPath.string() + ": " + output->geterror());
        // In strips of 256 scanlines (a multiple of every compression's block: 1, 16, 32,
        // 256 lines), not write_image: OIIO converts what it is given to half in one buffer,
        // which for a whole 4096² 7-channel map is another 235 MB per frame in flight. The
        // file is the same (OpenEXR compresses block by block either way), and each strip
        // still holds several blocks for OpenEXR's threads to compress at once.
        constexpr int kStrip = 256;
        const std::size_t rowFloats = static_cast<std::size_t>(img.width) * img.channelCount();
        for (int y0 = 0; y0 < img.height; y0 += kStrip) {
            const int y1 = std::min(img.height, y0 + kStrip);
            if (!output->write_scanlines(y0, y1, 0, OIIO::TypeDesc::FLOAT,
                                         img.pixels.data() + static_cast<std::size_t>(y0) * rowFloats))
                throw std::runtime_error("EXR " + finalPath.string() + ": " + output->geterror());
        }
        if (!output->close())
            throw std::runtime_error("EXR " + finalPath.string() + ": " + output->geterror());
    }
    out.commit();
}

void writeLayerExr(const fs::path& finalPath, const TextureLayer& layer,
                   const std::string& workingSpace, const ExrOptions& options) {
    ExrOptions o = options;
    o.layerName = layer.name;
    o.colorSpace = layer.hasColor ? workingSpace : std::string("Raw");
    o.chromaticitiesOf = workingSpace;
    o.floatChannels = layer.floatChannels;
    o.dataChannels.clear();
    for (const auto& c : layer.image.channels)
        if (!layer.hasColor || (c != "R" && c != "G" && c != "B")) o.dataChannels.push_back(c);
    writeExr(finalPath, layer.image, o);
}

}  // namespace celwater::io
