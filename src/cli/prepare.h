// celwater — everything checked before any work starts: job file, overrides, schema, effect
// plugin, effect params, colour config. Throws job::JobError (bad input) with every problem found.
#ifndef CELWATER_CLI_PREPARE_H
#define CELWATER_CLI_PREPARE_H

#include "cli/commands.h"
#include "io/color/color.h"
#include "job/job.h"
#include "job/plugin_loader.h"

#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace celwater::cli {

struct PreparedJob {
    job::Job job;
    std::shared_ptr<job::EffectPlugin> plugin;
    std::shared_ptr<io::ColorManager> color;
    /// The images the params name (EffectContext::images), read and colour converted.
    std::map<std::string, std::shared_ptr<const Image>> images;
};

PreparedJob prepareJob(const std::string& jobFile, const std::vector<std::string>& overrides,
                       const std::string& ocioConfig);

/// prepareJob for a subcommand: on bad input its problems are printed (naming the job file) and
/// the answer is empty, for the command to return kExitBadInput.
std::optional<PreparedJob> prepareOrReport(const CommonOptions& common);

/// The effect's context from a prepared job.
EffectContext makeContext(const PreparedJob& prepared);

/// The frames a --frames SPEC selects of the job's, sorted, each once ("" = all of them);
/// OpenJD's stepped chunks ("1001-1009:2") are taken too. Throws job::JobError naming --frames
/// for a spec that does not parse or names a frame outside the job.
std::vector<int> selectFrames(const std::string& spec, const std::vector<int>& jobFrames);

/// $CELWATER_PLUGIN_PATH's folders, then the installation's.
std::vector<std::filesystem::path> effectSearchPath();

}  // namespace celwater::cli

#endif
