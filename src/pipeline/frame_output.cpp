#include "pipeline/frame_output.h"

#include "core/render/aov.h"
#include "io/exr/exr_writer.h"
#include "io/preview/preview_writer.h"
#include "io/vdb/vdb_writer.h"

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace celwater::pipeline {

void StageClock::lap(const char* stage) {
    const auto now = std::chrono::steady_clock::now();
    const double seconds = std::chrono::duration<double>(now - mLast).count();
    mText += fmt::format("{}{} {:.0f} ms", mText.empty() ? "" : ", ", stage, seconds * 1e3);
    mLaps.emplace_back(stage, seconds);
    mLast = now;
}

namespace {
std::size_t meshBytes(const SurfaceMesh& m) {
    return (m.points.size() + m.normals.size() + m.velocities.size() + m.accelerations.size()) *
               sizeof(glm::vec3) + m.st.size() * sizeof(glm::vec2);
}
}  // namespace

std::size_t frameBytes(const FrameData& data, const job::OutputSettings& out) {
    std::size_t shot = data.render.pixels.size();
    if (shot == 0 && (out.writeRender || out.writePreview)) {
        const AovLayout layout(out.writeRender ? out.renderAovs : 0u, data.mattes, shotObjects(data));
        shot = std::size_t(std::max(0, out.renderWidth)) * std::size_t(std::max(0, out.renderHeight)) *
               std::size_t(layout.channelCount);
    }
    std::size_t bytes = meshBytes(data.surface) + shot * sizeof(float);
    for (const TextureLayer& l : data.layers) bytes += l.image.pixels.size() * sizeof(float);
    for (const HeightField& f : data.fields) bytes += f.values.size() * sizeof(float);
    for (const SceneMesh& m : data.meshes) bytes += meshBytes(m.mesh);
    return bytes;
}

std::size_t framesInFlight(std::size_t bytes, std::size_t threads) {
    const std::size_t n = std::max<std::size_t>(threads, 1);
    if (bytes == 0) return n;
    return std::max<std::size_t>(1, std::min(n, kFrameBudgetBytes / bytes));
}

FrameData& forStage(FrameData& data, const job::OutputSettings& out) {
    if (!out.writeTextures) data.layers.clear();
    if (!out.writeVdb) data.fields.clear();
    return data;
}

FrameData stageStructure(const FrameData& frame, const job::OutputSettings& out) {
    FrameData structure;
    structure.frame = frame.frame;
    structure.surface = frame.surface;
    structure.surfaceRepeat = frame.surfaceRepeat;
    structure.camera = frame.camera;
    structure.props = frame.props;
    structure.meshes = frame.meshes;
    structure.lights = frame.lights;
    structure.looks = frame.looks;
    structure.sky = frame.sky;
    structure.fields = frame.fields;
    for (const TextureLayer& layer : frame.layers) {
        TextureLayer named;
        named.name = layer.name;
        named.hasColor = layer.hasColor;
        named.materialInput = layer.materialInput;
        named.floatChannels = layer.floatChannels;
        named.repeat = layer.repeat;
        named.target = layer.target;
        structure.layers.push_back(std::move(named));
    }
    return std::move(forStage(structure, out));
}

RenderSettings shotSettings(const job::Job& job) {
    const job::OutputSettings& out = job.output;
    RenderSettings settings;
    settings.width = out.renderWidth;
    settings.height = out.renderHeight;
    // The preview alone needs no AOVs.
    settings.aovs = out.writeRender ? out.renderAovs : 0u;
    settings.fps = job.frames.fps;
    return settings;
}

namespace {

void add(FrameFiles& out, std::string file, FileKind kind) {
    out.files.push_back(std::move(file));
    out.kinds.push_back(kind);
}

/// The render EXR's channel types and header (docs/COMPOSITING.md): Z, P and Cryptomatte in
/// float, the camera (OpenEXR's worldToCamera and worldToNDC, the lens in mm), the sky's depth,
/// and the Cryptomatte layer's attributes with its manifest (every object of the shot). Without
/// AOVs (output.render_aovs []) the file is the beauty as before, header included.
void renderHeader(const FrameData& data, io::ExrOptions& o) {
    const Image& img = data.render;
    if (img.channelCount() <= 4) return;  // the beauty alone: the same bytes as ever
    for (const std::string& c : img.channels)
        if (aovFloatChannel(c)) o.floatChannels.push_back(c);
    const Camera& cam = data.camera;
    o.matrices.emplace_back("worldToCamera", worldToCameraMatrix(cam));
    o.matrices.emplace_back("worldToNDC", worldToNdcMatrix(cam, img.width, img.height));
    o.floats.emplace_back("cameraFocalLength", cam.focalLength);
    o.floats.emplace_back("cameraHorizontalAperture", cam.horizontalAperture);
    // The film back the render used: the horizontal aperture fits the width (square pixels).
    o.floats.emplace_back("cameraVerticalAperture",
                          cam.horizontalAperture * float(img.height) / float(std::max(img.width, 1)));
    o.floats.emplace_back("cameraNearClip", cam.clippingRange.x);
    o.floats.emplace_back("cameraFarClip", cam.clippingRange.y);
    if (img.channelIndex("Z") >= 0) o.floats.emplace_back("celwater/skyDepth", kSkyDepth);
    if (img.channelIndex(std::string(kCryptoLayer) + "00.R") >= 0) {
        nlohmann::json manifest = nlohmann::json::object();
        for (const std::string& name : shotObjects(data))
            manifest[name] = fmt::format("{:08x}", cryptomatteHash(name));
        const std::string key = "cryptomatte/" + cryptomatteKey(kCryptoLayer) + "/";
        o.strings.emplace_back(key + "name", kCryptoLayer);
        o.strings.emplace_back(key + "hash", "MurmurHash3_32");
        o.strings.emplace_back(key + "conversion", "uint32_to_float32");
        o.strings.emplace_back(key + "manifest", manifest.dump());
    }
}

void writeShot(FrameData& data, const FrameOutputContext& c, int frame, const io::ExrOptions& exr,
               FrameFiles& files, StageClock& clock) {
    const job::OutputSettings& out = c.job.output;
    try {
        c.effect->render(data, shotSettings(c.job));
    } catch (const std::exception& e) {
        throw std::runtime_error(fmt::format("effect '{}' failed to render frame {}: {}", c.job.effect, frame, e.what()));
    }
    clock.lap("render");
    if (out.writeRender) {
        const std::string rel = c.paths.render(frame);
        io::ExrOptions ro = exr;
        ro.compression = out.renderCompression;
        ro.colorSpace = c.color.workingSpace();
        ro.layerName = "render";
        renderHeader(data, ro);
        io::writeExr(c.paths.absolute(rel), data.render, ro);
        add(files, rel, FileKind::Render);
        clock.lap("render exr");
    }
    if (out.writePreview) {
        const std::string rel = c.paths.preview(frame);
        io::writePreviewPng(c.paths.absolute(rel), data.render, c.color);
        add(files, rel, FileKind::Preview);
        clock.lap("preview");
    }
}

}  // namespace

FrameFiles writeFrameFiles(FrameData& data, const FrameOutputContext& c, StageClock& clock) {
    const job::OutputSettings& out = c.job.output;
    const int frame = static_cast<int>(std::lround(data.frame));
    io::ExrOptions exr;
    exr.compression = out.compression;
    exr.frame = frame;
    FrameFiles result;
    if (out.writeTextures) {
        for (const TextureLayer& layer : data.layers) {
            const std::string rel = c.paths.texture(layer.name, frame);
            io::writeLayerExr(c.paths.absolute(rel), layer, c.color.workingSpace(), exr);
            add(result, rel, FileKind::Texture);
        }
        clock.lap("textures");
    }
    if (out.writeVdb && !data.fields.empty()) {
        const std::string rel = c.paths.vdb(frame);
        io::VdbOptions vo;
        vo.frame = frame;
        io::writeHeightVdb(c.paths.absolute(rel), data.fields, vo);
        add(result, rel, FileKind::Vdb);
        clock.lap("vdb");
    }
    if (out.writeRender || out.writePreview) writeShot(data, c, frame, exr, result, clock);
    if (c.usd) {
        FrameData& staged = forStage(data, out);
        for (auto& f : c.usd->addFrame(staged)) add(result, std::move(f), FileKind::UsdClip);
        if (c.clips && frame == c.jobFirstFrame)
            for (auto& f : c.usd->writeStructureLayers(staged)) add(result, std::move(f), FileKind::UsdStructure);
        result.samples = c.usd->samplesRecord(staged);
        clock.lap("usd");
    }
    return result;
}

}  // namespace celwater::pipeline
