// celwater validate --estimate: how many frames, tasks and bytes a job will make, from one frame
// rendered the way a farm task renders it (clips mode) into a private temporary folder that is
// removed afterwards, whatever happens. Nothing is written anywhere else.
#ifndef CELWATER_CLI_ESTIMATE_H
#define CELWATER_CLI_ESTIMATE_H

#include "cli/commands.h"

#include <celwater/effect.h>

#include <vector>

namespace celwater::cli {

/// Renders the first of `frames` (checked: the job's, sorted) and prints the estimate on stdout.
/// Returns an exit code: 0, 1 (the frame failed to render or be written), 130 (interrupted).
int runEstimate(const pipeline::PreparedJob& prepared, const Effect& effect, const std::vector<int>& frames,
                const ValidateOptions& options);

}  // namespace celwater::cli

#endif
