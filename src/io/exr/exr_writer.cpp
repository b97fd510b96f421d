#include "io/exr/exr_writer.h"

#include "io/atomic_file.h"
#include "io/exr/half_convert.h"

#include <OpenEXR/ImfChannelList.h>
#include <OpenEXR/ImfFrameBuffer.h>
#include <OpenEXR/ImfHeader.h>
#include <OpenEXR/ImfFloatAttribute.h>
#include <OpenEXR/ImfIntAttribute.h>
#include <OpenEXR/ImfMatrixAttribute.h>
#include <OpenEXR/ImfOutputFile.h>
#include <OpenEXR/ImfStandardAttributes.h>
#include <OpenEXR/ImfStringAttribute.h>
#include <OpenEXR/ImfThreading.h>
#include <Imath/half.h>

#include <tbb/parallel_for.h>

#include <algorithm>
#include <atomic>
#include <map>
#include <set>
#include <stdexcept>
#include <thread>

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

namespace {

Imf::Compression compressionOf(const std::string& name) {
    static const std::map<std::string, Imf::Compression> byName = {
        {"none", Imf::NO_COMPRESSION}, {"rle", Imf::RLE_COMPRESSION},
        {"zips", Imf::ZIPS_COMPRESSION}, {"zip", Imf::ZIP_COMPRESSION},
        {"piz", Imf::PIZ_COMPRESSION},  {"pxr24", Imf::PXR24_COMPRESSION},
        {"b44", Imf::B44_COMPRESSION},  {"b44a", Imf::B44A_COMPRESSION},
        {"dwaa", Imf::DWAA_COMPRESSION}, {"dwab", Imf::DWAB_COMPRESSION}};
    return byName.at(name);  // validated before
}

std::atomic<bool> gThreadsSet{false};

int allCores() { return static_cast<int>(std::max(1u, std::thread::hardware_concurrency())); }

Imf::Header headerFor(const Image& img, const ExrOptions& options) {
    Imf::Header header(img.width, img.height);  // windows [0, w-1] x [0, h-1], increasing y
    header.compression() = compressionOf(options.compression);
    if (options.zipLevel >= 0) header.zipCompressionLevel() = options.zipLevel;
    for (const auto& name : img.channels) {
        const bool full = std::find(options.floatChannels.begin(), options.floatChannels.end(),
                                    name) != options.floatChannels.end();
        header.channels().insert(name, Imf::Channel(full ? Imf::FLOAT : Imf::HALF));
    }
    header.insert("colorspace", Imf::StringAttribute(options.colorSpace.empty()
                                                         ? std::string("Raw")
                                                         : options.colorSpace));
    if (auto c = exrChromaticities(options.chromaticitiesOf.empty() ? options.colorSpace
                                                                     : options.chromaticitiesOf))
        Imf::addChromaticities(header, Imf::Chromaticities({(*c)[0], (*c)[1]}, {(*c)[2], (*c)[3]},
                                                           {(*c)[4], (*c)[5]}, {(*c)[6], (*c)[7]}));
    if (!options.layerName.empty())
        header.insert("celwater/layer", Imf::StringAttribute(options.layerName));
    if (options.frame) header.insert("celwater/frame", Imf::IntAttribute(*options.frame));
    if (!options.dataChannels.empty())
        header.insert("celwater/dataChannels",
                      Imf::StringAttribute(joined(options.dataChannels, ",")));
    // Only a date the caller gives (reproducible, e.g. from SOURCE_DATE_EPOCH): no wall clock.
    if (!options.captureDate.empty()) Imf::addCapDate(header, options.captureDate);
    for (const auto& [name, value] : options.strings) header.insert(name, Imf::StringAttribute(value));
    for (const auto& [name, value] : options.floats) header.insert(name, Imf::FloatAttribute(value));
    for (const auto& [name, m] : options.matrices)
        header.insert(name, Imf::M44fAttribute(Imath::M44f(m[0], m[1], m[2], m[3], m[4], m[5], m[6],
                                                           m[7], m[8], m[9], m[10], m[11], m[12],
                                                           m[13], m[14], m[15])));
    return header;
}

/// The pixels in strips of kStrip scanlines (a multiple of every compression's block: 1, 16,
/// 32, 256 lines): OpenEXR takes each channel in its file type, so half channels are converted
/// a strip at a time (a whole 4096² 10-channel map in half would be another 335 MB in flight);
/// float channels are read from the image itself. Each strip still holds several blocks for
/// OpenEXR's threads to compress at once.
void writeStrips(Imf::OutputFile& file, const Imf::Header& header, const Image& img) {
    constexpr int kStrip = 256;
    const int nch = img.channelCount();
    std::vector<int> halfIndex(nch, -1);  // channel → its slot in the strip, or -1 (float)
    int halves = 0;
    for (int c = 0; c < nch; ++c)
        if (header.channels().findChannel(img.channels[c])->type == Imf::HALF) halfIndex[c] = halves++;
    const std::size_t width = static_cast<std::size_t>(img.width);
    std::vector<Imath::half> strip(width * kStrip * static_cast<std::size_t>(halves));
    for (int y0 = 0; y0 < img.height; y0 += kStrip) {
        const int rows = std::min(kStrip, img.height - y0);
        tbb::parallel_for(0, rows, [&](int r) {
            const float* src = img.pixels.data() + (y0 + r) * width * nch;
            Imath::half* dst = strip.data() + r * width * halves;
            if (halves == nch) {  // every channel half: the row converts as it lies
                floatsToHalves(src, width * nch, dst);
                return;
            }
            // Else the half channels gathered first, then converted all at once.
            thread_local std::vector<float> gathered;
            gathered.resize(width * static_cast<std::size_t>(halves));
            for (std::size_t x = 0; x < width; ++x)
                for (int c = 0; c < nch; ++c)
                    if (halfIndex[c] >= 0) gathered[x * halves + halfIndex[c]] = src[x * nch + c];
            floatsToHalves(gathered.data(), gathered.size(), dst);
        });
        // Slices address pixel (0, 0): the strip's base is offset back by its first row.
        Imf::FrameBuffer fb;
        for (int c = 0; c < nch; ++c) {
            if (halfIndex[c] >= 0) {
                const std::size_t xs = sizeof(Imath::half) * halves, ys = xs * width;
                char* base = reinterpret_cast<char*>(strip.data() + halfIndex[c]) -
                             static_cast<std::ptrdiff_t>(y0) * static_cast<std::ptrdiff_t>(ys);
                fb.insert(img.channels[c], Imf::Slice(Imf::HALF, base, xs, ys));
            } else {
                const std::size_t xs = sizeof(float) * nch, ys = xs * width;
                char* base = reinterpret_cast<char*>(const_cast<float*>(img.pixels.data() + c));
                fb.insert(img.channels[c], Imf::Slice(Imf::FLOAT, base, xs, ys));
            }
        }
        file.setFrameBuffer(fb);
        file.writePixels(rows);
    }
}

}  // namespace

void setExrThreads(int threads) {
    Imf::setGlobalThreadCount(threads > 0 ? threads : allCores());
    gThreadsSet = true;
}

void writeExr(const fs::path& finalPath, const Image& img, const ExrOptions& options) {
    // Everything that can be refused is refused before a file exists.
    validateExrCompression(options.compression);
    checkImage(finalPath, img);
    // OpenEXR's pool starts empty (serial compression); without a caller's choice, every core.
    if (!gThreadsSet.exchange(true)) Imf::setGlobalThreadCount(allCores());

    AtomicPath out(finalPath);
    try {
        const Imf::Header header = headerFor(img, options);
        Imf::OutputFile file(out.temp().c_str(), header);
        writeStrips(file, header, img);
    } catch (const std::exception& e) {
        throw std::runtime_error("EXR " + finalPath.string() + ": " + e.what());
    }
    out.commit();
}

void writeLayerExr(const fs::path& finalPath, const TextureLayer& layer,
                   const std::string& workingSpace, const ExrOptions& options) {
    ExrOptions o = options;
    if (o.compression == kAutoCompression) {
        // Measured per layer on the examples' maps (docs/TEXTURES.md): piz wins on continuous
        // tone, zip at level 1 everywhere else (smaller and faster than piz and than zip's 6).
        o.compression = layer.continuousTone ? "piz" : "zip";
        o.zipLevel = layer.continuousTone ? -1 : 1;
    }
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
