#include "pipeline/prepare.h"

#include "core/framespec/framespec.h"
#include "core/math/srgb.h"
#include "io/image/image_reader.h"
#include "io/install/install_dirs.h"
#include "io/usd/asset_copy.h"
#include "io/usd/usd_asset.h"
#include "job/schema_check.h"

#include <fmt/format.h>

#include <chrono>
#include <functional>
#include <cstdlib>
#include <set>

#ifndef CELWATER_VERSION
#define CELWATER_VERSION "0.0.0"
#endif

namespace celwater::pipeline {

const char* version() { return CELWATER_VERSION; }

JobSource JobSource::fromFile(const std::string& path) {
    JobSource source;
    source.document = job::readJobFile(path);
    source.baseDir = std::filesystem::absolute(path).parent_path();
    source.label = path;
    return source;
}

JobSource JobSource::fromDocument(nlohmann::json document, const std::filesystem::path& baseDir,
                                  std::string label) {
    JobSource source;
    source.document = std::move(document);
    source.baseDir = std::filesystem::absolute(baseDir.empty() ? std::filesystem::current_path() : baseDir);
    source.label = std::move(label);
    return source;
}

std::vector<std::filesystem::path> effectSearchPath() {
    const char* env = std::getenv("CELWATER_PLUGIN_PATH");
    return job::pluginSearchPath(env ? env : "", io::installedPluginDir());
}

namespace {

namespace fs = std::filesystem;

/// The colour space an image is read from: the job's choice, else the file's own tag when the
/// config knows it, else sRGB for integer files (PNG, JPEG: sRGB-encoded by convention) and the
/// working space for floating-point ones (EXR: scene-linear).
std::string imageColorSpace(const std::string& chosen, const io::ReadImage& read,
                            const io::ColorManager& color) {
    if (!chosen.empty()) return chosen;
    if (!read.colorSpace.empty() && color.hasColorSpace(read.colorSpace)) return read.colorSpace;
    if (read.floatingPoint || color.srgbSpace().empty()) return color.workingSpace();
    return color.srgbSpace();
}

/// One image field: read `file` (relative to the job's folder) into the working space.
std::shared_ptr<const Image> loadImage(const std::string& where, const std::string& file,
                                       const std::string& space, const fs::path& jobDir,
                                       const io::ColorManager& color) {
    const fs::path path = fs::path(file).is_absolute() ? fs::path(file) : jobDir / file;
    io::ReadImage read;
    try {
        read = io::readImageRgb(path);
    } catch (const std::exception& e) {
        const job::Problem why = job::problemFromLine(e.what());
        throw job::JobError({job::Problem{where, why.expected, fmt::format("'{}': {}", file, why.found),
                                          fmt::format("{}: '{}': {}", where, file, e.what())}});
    }
    const std::string from = imageColorSpace(space, read, color);
    try {
        color.toWorking(read.image, from);
    } catch (const std::exception& e) {
        throw job::JobError({fmt::format("{}: colour space: {}", where, e.what())});
    }
    return std::make_shared<const Image>(std::move(read.image));
}

/// Calls fn(where, value, parent) for every non-empty string field of `params` whose schema has
/// `marker`, walking objects through "properties" and arrays through "items" (where = its JSON
/// path, parent = the object holding it).
using MarkedField = std::function<void(const std::string&, const nlohmann::json& sub,
                                       const nlohmann::json& value, const nlohmann::json& parent)>;
void forEachMarked(const nlohmann::json& schema, const nlohmann::json& params,
                   const std::string& path, const char* marker, const MarkedField& fn) {
    if (params.is_array() && schema.contains("items")) {
        for (std::size_t i = 0; i < params.size(); ++i)
            forEachMarked(schema.at("items"), params[i], fmt::format("{}[{}]", path, i), marker, fn);
        return;
    }
    if (!params.is_object() || !schema.contains("properties")) return;
    for (const auto& [key, sub] : schema.at("properties").items()) {
        if (!params.contains(key)) continue;
        const nlohmann::json& value = params.at(key);
        const std::string where = path + "." + key;
        if (sub.contains(marker) && value.is_string() && !value.get<std::string>().empty())
            fn(where, sub, value, params);
        forEachMarked(sub, value, where, marker, fn);
    }
}

/// Every image field ("x-image": {"colorspace": sibling field naming the file's colour space,
/// "" = automatic}).
void loadParamImages(const nlohmann::json& schema, const nlohmann::json& params,
                     const fs::path& jobDir, const io::ColorManager& color,
                     std::map<std::string, std::shared_ptr<const Image>>& out) {
    forEachMarked(schema, params, "params", "x-image",
                  [&](const std::string& where, const nlohmann::json& sub,
                      const nlohmann::json& value, const nlohmann::json& parent) {
                      const std::string spaceKey = sub.at("x-image").value("colorspace", "");
                      const std::string space = spaceKey.empty() || !parent.contains(spaceKey)
                                                    ? std::string()
                                                    : parent.at(spaceKey).get<std::string>();
                      out[where] = loadImage(where, value.get<std::string>(), space, jobDir, color);
                  });
}

/// An asset's meshes as the shot draws them: faces fan-triangulated, colours (linear Rec.709,
/// USD's convention) to the working space through the sRGB texture space (the same primaries).
std::shared_ptr<const AssetMesh> assetMesh(const io::AssetGeometry& g, const io::ColorManager& color) {
    auto mesh = std::make_shared<AssetMesh>();
    for (const glm::dvec3& p : g.mesh.points) mesh->points.emplace_back(p);
    std::size_t at = 0;
    for (std::size_t f = 0; f < g.mesh.faceCounts.size(); ++f) {
        const int n = g.mesh.faceCounts[f];
        const glm::dvec3 c = g.faceColors[f];
        const glm::vec3 working = color.srgbToWorking(linearToSrgb(glm::vec3(c)));
        for (int k = 1; k + 1 < n; ++k) {
            const int idx[3] = {g.mesh.faceIndices[at], g.mesh.faceIndices[at + k],
                                g.mesh.faceIndices[at + k + 1]};
            bool valid = true;
            for (int i : idx) valid = valid && i >= 0 && std::size_t(i) < g.mesh.points.size();
            if (!valid) continue;
            for (int i : idx) mesh->triangles.push_back(std::uint32_t(i));
            mesh->colors.push_back(working);
        }
        at += std::size_t(std::max(n, 0));
        if (at > g.mesh.faceIndices.size()) break;
    }
    return mesh;
}

/// Every prop asset field ("x-asset": true): read once, whatever the number of fields naming
/// it; one that cannot be read is a warning (the stage still references it). With
/// output.assets "copy", one whose copy could not be whole (a file it composes is missing) is
/// bad input, before anything is written.
void loadParamAssets(const nlohmann::json& schema, const nlohmann::json& params,
                     const fs::path& jobDir, const io::ColorManager& color, PreparedJob& out) {
    std::map<std::string, std::shared_ptr<const AssetMesh>> byFile;
    std::set<std::string> failed;
    std::vector<std::string> problems;
    forEachMarked(schema, params, "params", "x-asset",
                  [&](const std::string& where, const nlohmann::json&, const nlohmann::json& value,
                      const nlohmann::json&) {
                      const std::string file = value.get<std::string>();
                      if (failed.count(file)) return;
                      auto found = byFile.find(file);
                      if (found == byFile.end()) {
                          const fs::path path = fs::path(file).is_absolute() ? fs::path(file) : jobDir / file;
                          if (out.job.output.copyAssets) {
                              try {
                                  io::AssetCopier::check(path);
                              } catch (const io::AssetCopier::Unreadable&) {
                                  // The warning below says it; the stage references it where it is.
                              } catch (const std::exception& e) {
                                  failed.insert(file);
                                  problems.push_back(fmt::format(
                                      "{}: '{}' cannot be copied whole into the output folder "
                                      "(output.assets \"copy\"): {}; fix the asset, or set "
                                      "output.assets to \"reference\"", where, file, e.what()));
                                  return;
                              }
                          }
                          try {
                              found = byFile.emplace(file, assetMesh(io::readAssetGeometry(path.string()), color)).first;
                          } catch (const std::exception& e) {
                              failed.insert(file);
                              out.warnings.push_back(fmt::format(
                                  "{}: asset '{}' left out of the shot (the stage still references it): {}",
                                  where, file, e.what()));
                              return;
                          }
                      }
                      out.assets[where] = found->second;
                  });
    if (!problems.empty()) throw job::JobError(problems);
}

}  // namespace

PreparedJob prepareJob(JobSource source, const std::vector<std::string>& overrides,
                       const std::string& ocioConfig) {
    const auto start = std::chrono::steady_clock::now();
    for (const auto& o : overrides) job::applyOverride(source.document, o);

    PreparedJob prepared;
    prepared.job = job::parseJob(std::move(source.document));
    prepared.baseDir = std::move(source.baseDir);
    prepared.label = std::move(source.label);

    const auto searchPath = effectSearchPath();
    try {
        prepared.plugin = job::loadEffect(prepared.job.effect, searchPath);
    } catch (const job::PluginError& e) {
        std::string line = e.what();
        std::string guess = job::closestMatch(prepared.job.effect, job::availableEffects(searchPath));
        if (!guess.empty() && guess != prepared.job.effect) line += fmt::format(" (did you mean '{}'?)", guess);
        throw job::JobError({line});
    }
    job::checkParams(prepared.job, prepared.plugin->paramsSchema());

    const char* envOcio = std::getenv("OCIO");
    try {
        prepared.color = std::make_shared<io::ColorManager>(
            ocioConfig.empty() ? std::nullopt : std::optional<std::string>(ocioConfig),
            envOcio && *envOcio ? std::optional<std::string>(envOcio) : std::nullopt);
    } catch (const std::exception& e) {
        throw job::JobError({fmt::format("colour config: {}", e.what())});
    }
    std::vector<std::string> problems;
    const auto& out = prepared.job.output;
    try {
        prepared.color->setWorkingSpace(out.colorspace);
    } catch (const std::exception& e) {
        problems.push_back(fmt::format("output.colorspace: {}", e.what()));
    }
    try {
        if (!out.display.empty() || !out.view.empty()) prepared.color->setDisplayView(out.display, out.view);
    } catch (const std::exception& e) {
        problems.push_back(fmt::format("output.display/view: {}", e.what()));
    }
    if (!problems.empty()) throw job::JobError(problems);
    loadParamImages(prepared.plugin->paramsSchema(), prepared.job.document.at("params"),
                    prepared.baseDir, *prepared.color, prepared.images);
    loadParamAssets(prepared.plugin->paramsSchema(), prepared.job.document.at("params"),
                    prepared.baseDir, *prepared.color, prepared);
    prepared.prepareSeconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    return prepared;
}

EffectContext makeContext(const PreparedJob& prepared) {
    auto color = prepared.color;
    EffectContext ctx = job::effectContext(prepared.job, color->workingSpace(),
                                           [color](const glm::vec3& c) { return color->srgbToWorking(c); });
    ctx.images = prepared.images;
    ctx.assets = prepared.assets;
    return ctx;
}

std::unique_ptr<Effect> createEffect(const PreparedJob& prepared) {
    try {
        return prepared.plugin->create(makeContext(prepared));
    } catch (const job::JobError&) {
        throw;
    } catch (const std::exception& e) {
        throw job::JobError({e.what()});
    }
}

std::vector<std::string> badInputLines(const job::JobError& error, const std::string& label) {
    const bool arguments = dynamic_cast<const ArgumentError*>(&error) != nullptr;
    std::vector<std::string> lines;
    for (const std::string& line : error.problems()) lines.push_back(arguments ? line : label + ": " + line);
    return lines;
}

std::vector<int> selectFrames(const std::string& spec, const std::vector<int>& jobFrames) {
    if (spec.empty()) return jobFrames;
    std::string grammar = spec;  // OpenJD says "1001-1009:2" where celwater says "1001-1009x2"
    for (char& c : grammar)
        if (c == ':') c = 'x';
    std::vector<int> frames;
    try {
        frames = uniqueSorted(parseFrameSpec(grammar));
    } catch (const std::exception& e) {
        throw ArgumentError({fmt::format("--frames: {}", e.what())});
    }
    const std::set<int> inJob(jobFrames.begin(), jobFrames.end());
    for (int f : frames)
        if (!inJob.count(f))
            throw ArgumentError({fmt::format("--frames: expected frames of the job ({}), found {}",
                                             formatFrameList(jobFrames), f)});
    return frames;
}

}  // namespace celwater::pipeline
