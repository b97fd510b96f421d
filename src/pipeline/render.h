// celwater — a render: evaluate the effect frame by frame (in parallel), hand each FrameData to
// the writers, record each frame (io/manifest), then write what spans the frames. The one
// implementation behind every front-end: `celwater render` and the Python module's render().
//
// What a run computes and writes is a function of its own frames: a chunk of a long job costs
// the same as a chunk of a short one. Clips mode: each frame writes its files, its clip and its
// record; the run that completes the job (the last task, or `celwater farm --finish`) writes the
// stage and manifest.json from the records, evaluating nothing. Single mode: one process writes
// one stage with the samples of the frames it renders (all the job's by default).
#ifndef CELWATER_PIPELINE_RENDER_H
#define CELWATER_PIPELINE_RENDER_H

#include "pipeline/prepare.h"

#include <cstdint>
#include <filesystem>
#include <map>
#include <optional>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

namespace celwater::pipeline {

struct RenderOptions {
    std::filesystem::path outDir;  ///< "" = ./out/<job name>
    std::string frames;            ///< a --frames spec; "" = the job's range
    int threads = 0;               ///< 0 = all cores
    bool resume = false;           ///< skip frames whose files match the manifest
    std::string usdMode;           ///< "single" or "clips"; "" = the job's output.usd_mode
};

/// One frame finished (or skipped by resume).
struct FrameReport {
    int frame = 0;
    bool skipped = false;
    std::size_t files = 0;
    std::uint64_t bytes = 0;
    double seconds = 0.0;
    std::string stagesText;                               ///< StageClock::text()
    std::vector<std::pair<std::string, double>> stages;  ///< StageClock::laps()
};

/// What a front-end hears while a render runs. Every method may be called from several worker
/// threads at once (the front-end serialises what it needs), and must not throw.
class RenderObserver {
public:
    virtual ~RenderObserver() = default;
    /// Frames are about to render (after the start-up).
    virtual void started(std::size_t frames, const std::string& jobName) {}
    virtual void frameDone(const FrameReport& report) {}
    /// Detail on where time went (the command shows it with -v).
    virtual void note(const std::string& line) {}
    /// Something the user should know that does not stop the render.
    virtual void warning(const std::string& line) {}
    /// Polled often (from every thread): true stops the render as soon as the frames in flight
    /// have finished or stopped; nothing is left half written and `resume` continues.
    virtual bool stopRequested() const { return false; }
};

/// A failure while rendering (the command's exit 1). Frames finished before it are kept.
class RenderError : public std::runtime_error {
public:
    RenderError(const std::string& message, std::optional<int> frame, int framesKept, std::string hint = "",
                std::string cause = "")
        : std::runtime_error(message), mFrame(frame), mFramesKept(framesKept), mHint(std::move(hint)),
          mCause(cause.empty() ? message : std::move(cause)) {}
    /// The frame that failed, if the failure belongs to one.
    std::optional<int> frame() const { return mFrame; }
    int framesKept() const { return mFramesKept; }
    /// What to do about it ("" = nothing to add), e.g. that finished frames are kept.
    const std::string& hint() const { return mHint; }
    /// What failed, in its own words (the effect's or the writer's exception), without the
    /// frame and effect the message adds.
    const std::string& cause() const { return mCause; }

private:
    std::optional<int> mFrame;
    int mFramesKept = 0;
    std::string mHint;
    std::string mCause;
};

struct RenderSummary {
    enum class Status {
        Complete,     ///< every frame of this run written, and the stage and manifest (or nothing left)
        Pending,      ///< this run's frames written; the stage waits for other tasks' (pendingNote)
        Interrupted,  ///< stopRequested(): run again with resume
    };
    Status status = Status::Complete;
    std::string jobName;
    std::filesystem::path outDir;
    std::vector<int> frames;  ///< this run's, sorted
    int rendered = 0;
    int skipped = 0;
    std::size_t files = 0;      ///< in manifest.json (Complete only)
    std::uint64_t bytes = 0;    ///< of those files
    std::string pendingNote;    ///< Pending: what is missing and how to finish
    double seconds = 0.0;       ///< the whole call
    /// Seconds spent in each stage, summed over the frames rendered ("evaluate", "textures",
    /// "vdb", "render", "render exr", "preview", "usd", "record"), plus "start-up" (job
    /// checks and set-up before the first frame) and "stage and manifest" (the end).
    std::map<std::string, double> stageSeconds;
};

/// Renders `prepared` as `options` say. Throws job::JobError (ArgumentError for options) for bad
/// input before anything is written, std::filesystem::filesystem_error when the output folder
/// cannot be made or written, RenderError for any other failure while rendering.
RenderSummary render(const PreparedJob& prepared, const RenderOptions& options,
                     RenderObserver& observer);

}  // namespace celwater::pipeline

#endif
