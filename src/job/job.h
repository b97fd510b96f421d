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

/// One problem with the input: where it is (a JSON path such as `params.ocean.grid`, or an
/// argument such as `--frames`), what was expected and what was found, and the line that says so
/// — most often "<path>: expected <expected>, found <found>", the form every front-end prints.
struct Problem {
    std::string path;
    std::string expected;
    std::string found;
    std::string line;
};

/// The usual problem: its line is "<path>: expected <expected>, found <found><note>".
Problem problem(std::string path, std::string expected, std::string found, const std::string& note = "");
/// A problem from a line made elsewhere (an effect's own message): the three parts read off the
/// usual form; else the path is what precedes the first ": " and the rest is what was found.
Problem problemFromLine(std::string line);

/// Bad input: one problem per line. The CLI prints the lines and exits 2; the Python module
/// raises them (celwater.JobError, its .problems the triples).
class JobError : public std::runtime_error {
public:
    explicit JobError(std::vector<Problem> problems);
    /// Lines made elsewhere, each read by problemFromLine().
    explicit JobError(const std::vector<std::string>& lines);
    /// The lines, in order.
    const std::vector<std::string>& problems() const { return mLines; }
    const std::vector<Problem>& details() const { return mProblems; }

private:
    std::vector<Problem> mProblems;
    std::vector<std::string> mLines;
};

struct OutputSettings {
    int resolution = 1024;
    int renderWidth = 1280;
    int renderHeight = 720;
    std::string compression = "piz";        ///< output.compression: the texture maps
    std::string renderCompression;          ///< output.render_compression: the shot renders
    unsigned renderAovs = kAovAll;          ///< output.render_aovs as AovGroup bits
    std::string colorspace;  ///< "" = the config's scene_linear role
    std::string display;
    std::string view;
    bool writeUsd = true, writeTextures = true, writeVdb = true, writeRender = true, writePreview = true;
    int padding = 4;
    std::string usdMode = "single";
    int usdShaderDisplacement = 0;  ///< output.usd_shader_displacement (io::UsdStageInfo)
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

/// The largest job file read (16 MiB): a job is a few kilobytes; anything near this is a mistake.
constexpr std::uint64_t kMaxJobFileBytes = 16u << 20;
/// The deepest nesting of objects and arrays accepted in a job or a `--set` value.
constexpr std::size_t kMaxJsonDepth = 64;
/// The longest file name (one path component) the file systems celwater writes to accept.
constexpr std::size_t kMaxFileNameBytes = 255;

/// Reads and parses a job file. Throws JobError: missing or unreadable, not a regular file (a
/// folder, a FIFO, /dev/zero: never read), larger than kMaxJobFileBytes, JSON syntax error (with
/// line:column), duplicate keys, numbers beyond a double (1e400), nesting deeper than
/// kMaxJsonDepth — each naming the JSON path.
nlohmann::json readJobFile(const std::filesystem::path& path);
/// The two halves of readJobFile(): the bytes of a regular file, and their parse (`where` names
/// the source in messages). The fuzz targets call parseJobText() directly.
std::string readJobText(const std::filesystem::path& path);
nlohmann::json parseJobText(const std::string& text, const std::string& where);
/// Parses JSON text with the checks of readJobFile(); problem paths start with `root`.
nlohmann::json parseJsonText(const std::string& text, const std::string& where, const std::string& root);
/// `s` safe to print in a message: bytes that are not well-formed UTF-8, and control
/// characters, become `\xHH`; at most `max` bytes of it (then "...").
std::string printableText(const std::string& s, std::size_t max = 200);
/// Whether `s` is well-formed UTF-8 (no overlong forms, surrogates or code points past U+10FFFF).
bool isValidUtf8(const std::string& s);

/// The longest file name (bytes of one path component) a render of this job may write, with an
/// example: `<job name>.<frame>` stems plus the longest fixed suffix, including the temporary
/// name of an atomic write (".<stem>.tmp-<host>-<pid>-<n>.<ext>", counted with the longest host
/// name and the largest pid and counter). A conservative bound: layer names of effects are not
/// counted (they do not depend on the job and are short).
std::size_t longestFileName(const std::string& jobName, int padding, int firstFrame, int lastFrame,
                            std::string* example = nullptr);

/// Applies one `--set KEY=VALUE`: KEY a dotted path (`params.grid`, `output.render_resolution.0`),
/// VALUE read as JSON, else taken as a string. Creates missing objects. Throws JobError.
void applyOverride(nlohmann::json& document, const std::string& assignment);

/// The value at a dotted KEY as `--set` names it (`params.ocean.grid`, `output.render_resolution.0`),
/// or null when the document has none there.
const nlohmann::json* valueAt(const nlohmann::json& document, const std::string& key);

/// `document` with the job schema's defaults filled in, and the params schema's in `params` when
/// one is given: what a render reads, without validating anything.
nlohmann::json withDefaults(nlohmann::json document, const nlohmann::json* paramsSchema);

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
