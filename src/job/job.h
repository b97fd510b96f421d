// celwater — the job file: read, apply `--set` overrides, validate against schemas/job.schema.json
// (and the effect's own params schema), fill defaults, and expose typed settings.
#ifndef CELWATER_JOB_JOB_H
#define CELWATER_JOB_JOB_H

#include <celwater/effect.h>

#include <nlohmann/json.hpp>

#include <cstdint>
#include <filesystem>
#include <functional>
#include <stdexcept>
#include <string>
#include <vector>

namespace celwater::job {

/// Bad input: one line per problem (JSON path, expected, found). The CLI prints them and exits 2.
class JobError : public std::runtime_error {
public:
    explicit JobError(std::vector<std::string> problems);
    const std::vector<std::string>& problems() const { return mProblems; }

private:
    std::vector<std::string> mProblems;
};

struct OutputSettings {
    int resolution = 1024;
    int renderWidth = 1280;
    int renderHeight = 720;
    std::string compression = "piz";
    std::string colorspace;  ///< "" = the config's scene_linear role
    std::string display;
    std::string view;
    bool writeUsd = true, writeTextures = true, writeVdb = true, writeRender = true, writePreview = true;
    int padding = 4;
    std::string usdMode = "single";
};

struct Job {
    nlohmann::json document;  ///< the whole job after overrides and defaults (params included)
    std::string name;
    std::string effect;
    FrameRange frames;
    OutputSettings output;
    std::uint64_t seed = 0;

    std::vector<int> frameList() const;  ///< start..end by step
    /// A stable hash of `document` (hex): the manifest's job identity for --resume.
    std::string hash() const;
};

/// The job schema compiled into the binary.
const nlohmann::json& jobSchema();

/// Reads and parses a job file. Throws JobError (file missing, JSON syntax error with line/column).
nlohmann::json readJobFile(const std::filesystem::path& path);

/// Applies one `--set KEY=VALUE`: KEY a dotted path (`params.grid`, `output.render_resolution.0`),
/// VALUE read as JSON, else taken as a string. Creates missing objects. Throws JobError.
void applyOverride(nlohmann::json& document, const std::string& assignment);

/// Validates the job part (not params) and fills its defaults. Throws JobError with every problem.
Job parseJob(nlohmann::json document);

/// The effect's context of a checked job (params, frames, resolution, seed, and which outputs the
/// job writes), with the colour conversion of the caller's colour manager.
EffectContext effectContext(const Job& job, std::string workingSpace,
                            std::function<glm::vec3(const glm::vec3&)> srgbToWorking);

/// Validates `job.document["params"]` against an effect's schema and fills its defaults in place.
/// Throws JobError naming paths as `params.<key>`.
void checkParams(Job& job, const nlohmann::json& paramsSchema);

}  // namespace celwater::job

#endif
