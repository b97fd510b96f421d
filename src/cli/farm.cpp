// celwater farm: the job as an Open Job Description template (the format AWS Deadline Cloud
// runs; openjd-cli runs it locally), and its last step (--finish).
#include "cli/commands.h"

#include "pipeline/farm_template.h"
#include "pipeline/finish.h"

#include "core/framespec/framespec.h"

#include <fmt/format.h>

#include <cstdio>
#include <filesystem>
#include <set>
#include <string>
#include <vector>

namespace celwater::cli {

int runFarm(const FarmOptions& o) {
    std::optional<pipeline::PreparedJob> prepared = prepareOrReport(o.common);
    if (!prepared) return kExitBadInput;
    pipeline::PreparedJob& p = *prepared;
    const job::Job& job = p.job;
    const std::vector<int> jobFrames = job.frameList();
    if (o.outDir.empty()) {
        printErrors({"--out: expected the shared output folder of the farm tasks, found none"});
        return kExitBadInput;
    }
    if (o.finish) {
        pipeline::FinishOptions fo;
        fo.outDir = o.outDir;
        fo.workingSpace = p.color->workingSpace();
        fo.assetBase = p.baseDir.string();
        fo.verify = true;
        pipeline::FinishResult r;
        try {
            r = pipeline::finishJob(job, fo);
        } catch (const std::exception& e) {
            printErrors({fmt::format("{}: writing the stage and manifest: {}", o.outDir, e.what())});
            return kExitFailure;
        }
        switch (r.status) {
            case pipeline::FinishResult::Incomplete:
                printErrors({fmt::format("{}: {} of the job's {} frames missing: {} (render them, e.g. with "
                                         "celwater render {} --out {} --usd-mode clips --resume --frames {})",
                                         o.outDir, r.missing.size(), jobFrames.size(), formatFrameList(r.missing),
                                         o.common.jobFile, o.outDir, formatFrameList(r.missing))});
                return kExitFailure;
            case pipeline::FinishResult::Damaged: {
                std::set<std::string> frames;
                std::vector<std::string> lines{fmt::format("{}: {} files do not match their frame's record "
                                                           "(size or hash); run those frames again with --resume:",
                                                           o.outDir, r.damaged.size())};
                for (const auto& d : r.damaged) lines.push_back("  " + d);
                printErrors(lines);
                return kExitFailure;
            }
            case pipeline::FinishResult::Busy:
                printErrors({fmt::format("{}: another process holds .manifest.lock", o.outDir)});
                return kExitFailure;
            case pipeline::FinishResult::AlreadyComplete:
                if (o.common.verbosity != Verbosity::Quiet)
                    std::fprintf(stderr, "celwater: %s: %zu frames and %zu files checked (%s): complete, nothing to write\n",
                                 job.name.c_str(), jobFrames.size(), r.files, humanBytes(r.bytes).c_str());
                return kExitOk;
            case pipeline::FinishResult::Written:
                if (o.common.verbosity != Verbosity::Quiet)
                    std::fprintf(stderr, "celwater: %s: %zu frames checked; wrote %zu job files; %zu files (%s) -> %s\n",
                                 job.name.c_str(), jobFrames.size(), r.written.size(), r.files,
                                 humanBytes(r.bytes).c_str(), o.outDir.c_str());
                return kExitOk;
        }
        return kExitFailure;
    }

    pipeline::FarmTemplateOptions fo;
    fo.celwater = o.celwater;
    fo.jobFile = o.common.jobFile;
    fo.outDir = o.outDir;
    fo.frames = o.frames;
    fo.chunk = o.chunk;
    fo.overrides = o.common.overrides;
    pipeline::FarmTemplate farm;
    try {
        farm = pipeline::makeFarmTemplate(job, fo);
    } catch (const job::JobError& e) {
        printErrors(e.problems());
        return kExitBadInput;
    }
    const std::string text = pipeline::toYaml(farm);
    std::fwrite(text.data(), 1, text.size(), stdout);
    if (o.common.verbosity != Verbosity::Quiet)
        std::fprintf(stderr, "celwater: %s: %zu frames in %zu tasks of up to %d frames, then Finish; "
                             "`celwater validate --estimate` says the bytes\n",
                     job.name.c_str(), farm.frames.size(), farm.tasks, o.chunk);
    return kExitOk;
}

}  // namespace celwater::cli
