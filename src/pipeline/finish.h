// celwater — the step that completes a job rendered by several tasks: it merges the frames'
// records (io/manifest) into manifest.json and, in clips mode, writes the USD layers that span
// the frames (root, clip set, camera, lights, props, looks) from the records alone. No frame is
// evaluated, so its cost is a few small reads per frame.
#ifndef CELWATER_PIPELINE_FINISH_H
#define CELWATER_PIPELINE_FINISH_H

#include "job/job.h"

#include <chrono>
#include <filesystem>
#include <string>
#include <vector>

namespace celwater::pipeline {

struct FinishOptions {
    std::filesystem::path outDir;
    std::string workingSpace;  ///< colorSpace metadata of colour textures
    std::string assetBase;     ///< folder of the job file (relative prop assets)
    bool verify = false;       ///< hash every file of every frame (the farm's last step)
    std::chrono::milliseconds lockTimeout{60000};
};

struct FinishResult {
    enum Status { Written, AlreadyComplete, Incomplete, Damaged, Busy } status = Incomplete;
    std::vector<int> missing;          ///< job frames without a record
    std::vector<std::string> damaged;  ///< "path (frame F)" that do not match their record
    std::vector<std::string> written;  ///< job-spanning files written (relative)
    std::size_t files = 0;
    std::uint64_t bytes = 0;
};

/// Completes the job in `outDir` if every frame is recorded: writes the stage (clips mode, when
/// the job writes USD) and manifest.json, removes the merged records. With `verify`, every
/// file is checked by size and hash first. A quick no-op (one folder listing) while frames are
/// missing and no manifest.json exists. Throws std::runtime_error on a write failure.
FinishResult finishJob(const job::Job& job, const FinishOptions& options);

}  // namespace celwater::pipeline

#endif
