#include "pipeline/finish.h"
#include "pipeline/prepare.h"

#include "io/manifest/manifest.h"
#include "io/paths.h"
#include "io/usd/usd_writer.h"

#include <algorithm>
#include <set>
#include <stdexcept>

namespace celwater::pipeline {

namespace fs = std::filesystem;

FinishResult finishJob(const job::Job& job, const FinishOptions& o) {
    FinishResult result;
    const std::vector<int> jobFrames = job.frameList();
    const io::OutputPaths paths(o.outDir, job.name, job.output.padding);
    io::Manifest manifest(paths, job.effect, job.hash(), version());

    // While frames are missing and nothing was merged before, one folder listing says so.
    std::error_code ec;
    const bool hasManifest = fs::exists(paths.absolute(paths.manifest()), ec);
    if (!hasManifest && !o.verify) {
        const std::vector<int> recorded = manifest.recordedFramesOnDisk();
        std::vector<int> missing;
        std::set_difference(jobFrames.begin(), jobFrames.end(), recorded.begin(), recorded.end(),
                            std::back_inserter(missing));
        if (!missing.empty()) {
            result.missing = std::move(missing);
            return result;
        }
    }

    io::OutputLock lock(o.outDir, o.lockTimeout);
    if (!lock.locked()) {
        result.status = FinishResult::Busy;
        return result;
    }
    manifest.loadAll();
    result.missing = manifest.missing(jobFrames);
    if (!result.missing.empty()) return result;
    const bool pending = !manifest.recordedFramesOnDisk().empty();
    if (o.verify) {
        result.damaged = manifest.verify(jobFrames);
        // Stage files are rewritten below from the records; only frame files are fatal.
        const std::string tag = " (job)";
        const bool jobOnly = std::all_of(result.damaged.begin(), result.damaged.end(), [&](const std::string& d) {
            return d.size() > tag.size() && d.compare(d.size() - tag.size(), tag.size(), tag) == 0;
        });
        if (!result.damaged.empty() && !jobOnly) {
            result.status = FinishResult::Damaged;
            result.damaged.erase(std::remove_if(result.damaged.begin(), result.damaged.end(),
                                                [&](const std::string& d) {
                                                    return d.compare(d.size() - tag.size(), tag.size(), tag) == 0;
                                                }),
                                 result.damaged.end());
            return result;
        }
        if (!pending && result.damaged.empty() && (!job.output.writeUsd || !manifest.jobFiles().empty())) {
            result.status = FinishResult::AlreadyComplete;
            result.files = manifest.fileCount();
            result.bytes = manifest.totalBytes();
            return result;
        }
        result.damaged.clear();
    } else if (!pending && hasManifest && (!job.output.writeUsd || !manifest.jobFiles().empty())) {
        result.status = FinishResult::AlreadyComplete;
        result.files = manifest.fileCount();
        result.bytes = manifest.totalBytes();
        return result;
    }

    if (job.output.writeUsd) {
        const io::FrameRecord* first = manifest.frame(jobFrames.front());
        if (!first || first->samples.empty())
            throw std::runtime_error(
                "the record of the job's first frame has no USD samples: render the frames with --usd-mode clips");
        io::UsdStageInfo info{paths, jobFrames, job.frames.fps, io::UsdMode::Clips, o.workingSpace, o.assetBase, 0,
                              job.output.copyAssets ? io::AssetMode::Copy : io::AssetMode::Reference};
        io::UsdStageWriter usd(info, first->samples);
        for (int f : jobFrames) usd.addSamplesRecord(f, manifest.frame(f)->samples);
        result.written = usd.finish();
        manifest.addJobFiles(result.written);
    }
    manifest.save();
    manifest.removeRecords();
    result.written.push_back(paths.manifest());
    result.status = FinishResult::Written;
    result.files = manifest.fileCount();
    result.bytes = manifest.totalBytes();
    return result;
}

}  // namespace celwater::pipeline
