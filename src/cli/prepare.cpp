#include "cli/prepare.h"

#include "core/framespec/framespec.h"
#include "job/schema_check.h"

#include <fmt/format.h>

#include <cstdlib>
#include <set>

namespace celwater::cli {

std::vector<std::filesystem::path> effectSearchPath() {
    const char* env = std::getenv("CELWATER_PLUGIN_PATH");
    return job::pluginSearchPath(env ? env : "");
}

PreparedJob prepareJob(const std::string& jobFile, const std::vector<std::string>& overrides,
                       const std::string& ocioConfig) {
    nlohmann::json doc = job::readJobFile(jobFile);
    for (const auto& o : overrides) job::applyOverride(doc, o);

    PreparedJob prepared;
    prepared.job = job::parseJob(std::move(doc));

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
    return prepared;
}

EffectContext makeContext(const PreparedJob& prepared) {
    auto color = prepared.color;
    return job::effectContext(prepared.job, color->workingSpace(),
                              [color](const glm::vec3& c) { return color->srgbToWorking(c); });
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
        throw job::JobError({fmt::format("--frames: {}", e.what())});
    }
    const std::set<int> inJob(jobFrames.begin(), jobFrames.end());
    for (int f : frames)
        if (!inJob.count(f))
            throw job::JobError({fmt::format("--frames: expected frames of the job ({}), found {}",
                                             formatFrameList(jobFrames), f)});
    return frames;
}

}  // namespace celwater::cli
