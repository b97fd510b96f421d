// celwater — everything checked before any work starts: job file, overrides, schema, effect
// plugin, effect params, colour config. Throws job::JobError (bad input) with every problem found.
#ifndef CELWATER_CLI_PREPARE_H
#define CELWATER_CLI_PREPARE_H

#include "io/color/color.h"
#include "job/job.h"
#include "job/plugin_loader.h"

#include <memory>
#include <string>
#include <vector>

namespace celwater::cli {

struct PreparedJob {
    job::Job job;
    std::shared_ptr<job::EffectPlugin> plugin;
    std::shared_ptr<io::ColorManager> color;
};

PreparedJob prepareJob(const std::string& jobFile, const std::vector<std::string>& overrides,
                       const std::string& ocioConfig);

/// The effect's context from a prepared job.
EffectContext makeContext(const PreparedJob& prepared);

/// $CELWATER_PLUGIN_PATH's folders, then the installation's.
std::vector<std::filesystem::path> effectSearchPath();

}  // namespace celwater::cli

#endif
