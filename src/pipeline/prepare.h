// celwater — everything checked before any work starts: job document, overrides, schema, effect
// plugin, effect params, colour config, the images the params name. Throws job::JobError (bad
// input) with every problem found. Shared by every front-end (the command, the Python module).
#ifndef CELWATER_PIPELINE_PREPARE_H
#define CELWATER_PIPELINE_PREPARE_H

#include "io/color/color.h"
#include "job/job.h"
#include "job/plugin_loader.h"

#include <nlohmann/json.hpp>

#include <filesystem>
#include <map>
#include <memory>
#include <string>
#include <vector>

namespace celwater::pipeline {

/// A job as its front-end has it: the document (a file's, or one built in memory) and the folder
/// its relative paths (prop assets, images) are relative to.
struct JobSource {
    nlohmann::json document;
    std::filesystem::path baseDir;  ///< absolute
    std::string label;              ///< names the job in messages: its file, or "<dict>"

    /// Reads `path` (job::readJobFile's checks); its folder is the base.
    static JobSource fromFile(const std::string& path);
    /// A document from memory; `baseDir` "" = the current folder.
    static JobSource fromDocument(nlohmann::json document, const std::filesystem::path& baseDir,
                                  std::string label);
};

struct PreparedJob {
    job::Job job;
    std::filesystem::path baseDir;  ///< JobSource::baseDir
    std::string label;              ///< JobSource::label
    std::shared_ptr<job::EffectPlugin> plugin;
    std::shared_ptr<io::ColorManager> color;
    /// The images the params name (EffectContext::images), read and colour converted.
    std::map<std::string, std::shared_ptr<const Image>> images;
    /// The prop assets the params name (EffectContext::assets), read once per job.
    std::map<std::string, std::shared_ptr<const AssetMesh>> assets;
    /// What the run should report before it starts: one line per asset it could not read.
    std::vector<std::string> warnings;
    double prepareSeconds = 0.0;  ///< what prepareJob took (job, plugin, colour config, images)
};

/// Applies `overrides` (--set KEY=VALUE, in order), validates, loads the effect and the colour
/// config (`ocioConfig`, else $OCIO, else the built-in one). Throws job::JobError.
PreparedJob prepareJob(JobSource source, const std::vector<std::string>& overrides,
                       const std::string& ocioConfig);

/// The effect's context from a prepared job.
EffectContext makeContext(const PreparedJob& prepared);

/// The effect, created from its context: problems it finds in its params are bad input
/// (job::JobError with its message).
std::unique_ptr<Effect> createEffect(const PreparedJob& prepared);

/// Bad input that lies in a front-end's arguments rather than in the job (--frames, --out):
/// reported without the job's name.
class ArgumentError : public job::JobError {
public:
    using job::JobError::JobError;
};

/// The lines a front-end shows for bad input, one per problem: after the job's label
/// ("shot.json: frames.step: expected ...") unless the problem lies in the arguments (an
/// ArgumentError: "--frames: ..."). `celwater` prints each after "celwater: error: "; the
/// Python module's JobError says them.
std::vector<std::string> badInputLines(const job::JobError& error, const std::string& label);

/// The frames a --frames SPEC selects of the job's, sorted, each once ("" = all of them);
/// OpenJD's stepped chunks ("1001-1009:2") are taken too. Throws ArgumentError naming --frames
/// for a spec that does not parse or names a frame outside the job.
std::vector<int> selectFrames(const std::string& spec, const std::vector<int>& jobFrames);

/// $CELWATER_PLUGIN_PATH's folders, then the installation's.
std::vector<std::filesystem::path> effectSearchPath();

/// This build's version ("0.1.0"): the manifest's and `--version`'s.
const char* version();

}  // namespace celwater::pipeline

#endif
