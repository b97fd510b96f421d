// celwater render: pipeline::render with the command's progress, messages and exit codes.
#include "cli/commands.h"
#include "cli/stop.h"

#include "pipeline/render.h"

#include <fmt/format.h>

#include <cstdio>

#include <unistd.h>

namespace celwater::cli {

namespace {

/// The render's progress on stderr: a bar on a terminal, a line per frame otherwise, the
/// details with -v; SIGINT / SIGTERM stop it.
class CommandObserver : public pipeline::RenderObserver {
public:
    CommandObserver(Progress& progress, Verbosity verbosity) : mProgress(progress), mVerbosity(verbosity) {}
    void started(std::size_t frames, const std::string& jobName) override { mProgress.start(frames, jobName); }
    void frameDone(const pipeline::FrameReport& r) override {
        mProgress.frameDone(r.frame, r.files, r.bytes, r.skipped, r.seconds);
        if (!r.skipped) mProgress.note(fmt::format("frame {}: {}", r.frame, r.stagesText));
    }
    void note(const std::string& line) override { mProgress.note(line); }
    void warning(const std::string& line) override {
        if (mVerbosity != Verbosity::Quiet) std::fprintf(stderr, "celwater: %s\n", line.c_str());
    }
    bool stopRequested() const override { return cli::stopRequested(); }

private:
    Progress& mProgress;
    Verbosity mVerbosity;
};

void printSummary(const pipeline::RenderSummary& s, double seconds) {
    if (!s.pendingNote.empty())
        std::fprintf(stderr, "celwater: %s: %d frames rendered, %d skipped in %.1f s -> %s; %s\n", s.jobName.c_str(),
                     s.rendered, s.skipped, seconds, s.outDir.string().c_str(), s.pendingNote.c_str());
    else
        std::fprintf(stderr, "celwater: %s: %d frames rendered, %d skipped, %zu files, %s in %.1f s -> %s\n",
                     s.jobName.c_str(), s.rendered, s.skipped, s.files, humanBytes(s.bytes).c_str(), seconds,
                     s.outDir.string().c_str());
}

}  // namespace

int runRender(const RenderOptions& o) {
    std::optional<pipeline::PreparedJob> prepared = prepareOrReport(o.common);
    if (!prepared) return kExitBadInput;
    installStopSignals();
    Progress progress(o.common.verbosity, ::isatty(STDERR_FILENO) == 1);
    CommandObserver observer(progress, o.common.verbosity);
    pipeline::RenderOptions options;
    options.outDir = o.outDir;
    options.frames = o.frames;
    options.threads = o.threads;
    options.resume = o.resume;
    options.usdMode = o.usdMode;
    pipeline::RenderSummary summary;
    try {
        summary = pipeline::render(*prepared, options, observer);
    } catch (const job::JobError& e) {
        printBadInput(e, o.common.jobFile);
        return kExitBadInput;
    } catch (const pipeline::RenderError& e) {
        progress.finish();
        printErrors({e.what()});
        if (!e.hint().empty()) printErrors({e.hint()});
        return kExitFailure;
    }
    progress.finish();
    if (summary.status == pipeline::RenderSummary::Status::Interrupted) {
        std::fprintf(stderr, "celwater: interrupted: %d of %zu frames done; run again with --resume\n",
                     summary.rendered + summary.skipped, summary.frames.size());
        return kExitInterrupted;
    }
    if (o.common.verbosity != Verbosity::Quiet) printSummary(summary, progress.elapsed());
    return kExitOk;
}

}  // namespace celwater::cli
