#include "pipeline/render.h"

#include "pipeline/finish.h"
#include "pipeline/frame_output.h"

#include "core/framespec/framespec.h"
#include "core/memory/pool.h"
#include "io/atomic_file.h"
#include "io/exr/exr_writer.h"
#include "io/manifest/manifest.h"
#include "io/paths.h"
#include "io/usd/usd_writer.h"

#include <fmt/format.h>

#include <tbb/global_control.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_pipeline.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <memory>
#include <mutex>

namespace celwater::pipeline {

namespace fs = std::filesystem;

namespace {

using Clock = std::chrono::steady_clock;

double secondsSince(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

/// The effect's interrupter: the observer's stop request.
class ObserverInterrupter : public Interrupter {
public:
    explicit ObserverInterrupter(const RenderObserver& observer) : mObserver(observer) {}
    bool wasInterrupted() const override { return mObserver.stopRequested(); }

private:
    const RenderObserver& mObserver;
};

/// One call of render(): the state its phases share, each phase a method, in the order run()
/// calls them.
class Run {
public:
    Run(const PreparedJob& prepared, const RenderOptions& options, RenderObserver& observer)
        : mP(prepared), mJob(prepared.job), mObserver(observer), mInterrupter(observer),
          mJobFrames(mJob.frameList()),
          mFrames(selectFrames(options.frames, mJobFrames)),
          mClips((options.usdMode.empty() ? mJob.output.usdMode : options.usdMode) == "clips"),
          mOutDir(options.outDir.empty() ? fs::path("out") / mJob.name : options.outDir),
          mPaths(mOutDir, mJob.name, mJob.output.padding),
          mManifest(mPaths, mJob.effect, mJob.hash(), version()),
          mResume(options.resume), mThreads(options.threads) {}

    RenderSummary run();

private:
    void checkOutDir() const;
    void limitThreads();
    void findDone();
    void startFolder();
    void setUpStage();
    void renderFrames();
    void renderFrame(std::size_t i);
    void finish();
    void evaluateInto(int frame, FrameData& data) const;
    std::unique_ptr<FrameData> frameData(int frame);

    const PreparedJob& mP;
    const job::Job& mJob;
    RenderObserver& mObserver;
    const ObserverInterrupter mInterrupter;
    const std::vector<int> mJobFrames;
    const std::vector<int> mFrames;
    const bool mClips;
    const fs::path mOutDir;
    const io::OutputPaths mPaths;
    io::Manifest mManifest;
    const bool mResume;
    const int mThreads;
    const Clock::time_point mStart = Clock::now();

    std::unique_ptr<tbb::global_control> mThreadLimit;
    std::vector<char> mDone;  ///< per frame of mFrames: complete in the manifest (resume)
    bool mSingleStage = false;
    bool mEvaluates = false;
    std::unique_ptr<Effect> mEffect;
    // Frame buffers kept between frames: a frame takes an earlier frame's FrameData (or a fresh
    // one) and gives it back when written, so that an effect's evaluateInto / render can reuse
    // its tens of MB of images. Declared after mEffect, so its buffers (and any effect state in
    // them) go first.
    Pool<FrameData> mPool;
    std::unique_ptr<io::UsdStageWriter> mUsd;
    std::unique_ptr<FrameData> mFirst;  ///< the structure frame, already evaluated
    std::mutex mFirstMutex;
    int mFirstFrame = 0;
    std::unique_ptr<FrameOutputContext> mOutput;

    std::mutex mErrorMutex;
    std::string mFirstError;
    std::string mFirstCause;
    std::optional<int> mFailedFrame;
    std::atomic<bool> mFailed{false};
    std::atomic<int> mRendered{0}, mSkipped{0};
    std::mutex mCheckpointMutex;
    std::mutex mStageMutex;
    RenderSummary mSummary;
};

void Run::checkOutDir() const {
    std::error_code ec;
    if (fs::exists(mOutDir, ec) && !fs::is_directory(mOutDir, ec))
        throw ArgumentError({fmt::format("--out: expected a folder, found a file: {}", mOutDir.string())});
}

void Run::limitThreads() {
    if (mThreads > 0)
        mThreadLimit = std::make_unique<tbb::global_control>(tbb::global_control::max_allowed_parallelism,
                                                             static_cast<std::size_t>(mThreads));
    io::setExrThreads(mThreads);  // the thread bound holds for OpenEXR's compression threads too
}

// What is already done (resume): this run's frames only.
void Run::findDone() {
    mDone.assign(mFrames.size(), 0);
    const auto t = Clock::now();
    if (mResume && fs::is_directory(mOutDir)) {
        mManifest.loadFrames(mFrames);
        tbb::parallel_for(std::size_t(0), mFrames.size(),
                          [&](std::size_t i) { mDone[i] = mManifest.frameComplete(mFrames[i]); });
    }
    const double resumeMs = secondsSince(t) * 1e3;
    const std::size_t todo = static_cast<std::size_t>(std::count(mDone.begin(), mDone.end(), 0));
    mSingleStage = mJob.output.writeUsd && !mClips;
    // Single mode puts every frame's mesh samples in one file: frames already done are
    // evaluated again for their samples (not written).
    mEvaluates = todo > 0 || mSingleStage;
    mSummary.stageSeconds["resume check"] = resumeMs / 1e3;
}

// From here on files are written, each whole or not at all.
void Run::startFolder() {
    fs::create_directories(mOutDir);
    for (const char* sub : {"", "textures", "vdb", "render", "preview", "layers", "layers/clips", ".frames"})
        io::removeStaleTemporaries(mOutDir / sub);
    for (const std::string& line : mP.warnings) mObserver.warning(line);
    if (mSingleStage && mFrames != mJobFrames)
        mObserver.warning(fmt::format("single USD mode: the stage holds the {} frames rendered ({}), not the job's {}; "
                                      "use --usd-mode clips to render chunks of one stage",
                                      mFrames.size(), formatFrameList(mFrames), mJobFrames.size()));
}

void Run::evaluateInto(int frame, FrameData& data) const {
    try {
        mEffect->evaluateInto(static_cast<double>(frame), data, &mInterrupter);
    } catch (const std::exception& e) {
        throw RenderError(fmt::format("effect '{}' failed at frame {}: {}", mJob.effect, frame, e.what()), frame, 0,
                          "", e.what());
    }
}

std::unique_ptr<FrameData> Run::frameData(int frame) {
    if (frame == mFirstFrame) {
        std::lock_guard<std::mutex> lock(mFirstMutex);
        if (mFirst) return std::move(mFirst);
    }
    std::unique_ptr<FrameData> data = mPool.take();
    evaluateInto(frame, *data);
    return data;
}

// A frame this run evaluates anyway gives the stage its structure (constant over the job), then
// goes on to be that frame. The writer sees a copy without texels. The stage's frames: clips,
// the job's (the clip set spans them; this run writes its own clips); single, this run's (all
// their samples in one file).
void Run::setUpStage() {
    const auto t = Clock::now();
    double structureMs = 0;
    if (mJob.output.writeUsd && mEvaluates) {
        io::UsdStageInfo info{mPaths, mClips ? mJobFrames : mFrames, mJob.frames.fps,
                              mClips ? io::UsdMode::Clips : io::UsdMode::Single,
                              mP.color->workingSpace(), mP.baseDir.string(), mJob.output.usdShaderDisplacement,
                              mJob.output.copyAssets ? io::AssetMode::Copy : io::AssetMode::Reference,
                              mP.color->workingToLinearRec709()};
        mFirstFrame = mFrames.front();
        if (mClips)
            for (std::size_t i = 0; i < mFrames.size(); ++i)
                if (!mDone[i]) {
                    mFirstFrame = mFrames[i];
                    break;
                }
        const auto tStructure = Clock::now();
        mFirst = mPool.take();
        evaluateInto(mFirstFrame, *mFirst);
        structureMs = secondsSince(tStructure) * 1e3;
        mUsd = std::make_unique<io::UsdStageWriter>(info, stageStructure(*mFirst, mJob.output));
    }
    const double usdMs = secondsSince(t) * 1e3 - structureMs;
    mSummary.stageSeconds["usd set-up"] = usdMs / 1e3;
    mSummary.stageSeconds["first frame"] = structureMs / 1e3;
    mOutput = std::make_unique<FrameOutputContext>(FrameOutputContext{
        mJob, mPaths, *mP.color, mEffect.get(), mUsd.get(), mClips, mJobFrames.front()});
}

void Run::renderFrame(std::size_t i) {
    if (mFailed.load() || mObserver.stopRequested()) return;
    const int frame = mFrames[i];
    StageClock clock;
    try {
        if (mDone[i]) {
            if (mSingleStage) {
                const Pool<FrameData>::Lease data(mPool, frameData(frame));
                mUsd->addFrame(forStage(*data, mJob.output));
            }
            ++mSkipped;
            FrameReport report;
            report.frame = frame;
            report.skipped = true;
            mObserver.frameDone(report);
            return;
        }
        // Given back to the pool when this frame is done (or has failed).
        const Pool<FrameData>::Lease taken(mPool, frameData(frame));
        FrameData& data = *taken;
        clock.lap("evaluate");
        if (mObserver.stopRequested()) return;
        FrameFiles written = writeFrameFiles(data, *mOutput, clock);
        const std::vector<std::string>& files = written.files;
        // The frame's record, written after its files: the frame's commit point.
        mManifest.addFrame(frame, files, written.samples);
        if (mFrames == mJobFrames) {
            // One process rendering the whole job keeps manifest.json current (amortised).
            std::unique_lock<std::mutex> one(mCheckpointMutex, std::try_to_lock);
            if (one.owns_lock()) {
                io::OutputLock lock(mOutDir, std::chrono::milliseconds(0));
                if (lock.locked()) mManifest.checkpoint();
            }
        }
        clock.lap("record");
        FrameReport report;
        report.frame = frame;
        report.files = files.size();
        for (const auto& f : files) report.bytes += fs::file_size(mPaths.absolute(f));
        report.seconds = clock.total();
        report.stagesText = clock.text();
        report.stages = clock.laps();
        ++mRendered;
        {
            std::lock_guard<std::mutex> lock(mStageMutex);
            for (const auto& [stage, seconds] : report.stages) mSummary.stageSeconds[stage] += seconds;
        }
        mObserver.frameDone(report);
    } catch (const std::exception& e) {
        if (mObserver.stopRequested()) return;  // the effect stopped because we asked it to
        std::lock_guard<std::mutex> lock(mErrorMutex);
        if (!mFailed.exchange(true)) {
            mFirstError = e.what();
            const auto* failure = dynamic_cast<const RenderError*>(&e);
            mFirstCause = failure ? failure->cause() : e.what();
            mFailedFrame = frame;
        }
    }
}

void Run::renderFrames() {
    mObserver.started(mFrames.size(), mJob.name);
    // Frames in flight: one per thread, unless their buffers would pass kFrameBudgetBytes (the
    // first frame's size tells): then fewer, the idle threads helping their parallel loops.
    const std::size_t threads = std::min<std::size_t>(
        static_cast<std::size_t>(tbb::this_task_arena::max_concurrency()),
        tbb::global_control::active_value(tbb::global_control::max_allowed_parallelism));
    const std::size_t firstBytes = mFirst ? frameBytes(*mFirst, mJob.output) : 0;
    const std::size_t inFlight = framesInFlight(firstBytes, threads);
    if (inFlight < threads)
        mObserver.note(fmt::format("{} frame(s) at a time: a frame holds {:.0f} MB", inFlight, firstBytes / 1e6));
    std::size_t next = 0;
    // Each frame isolated: a thread waiting inside a frame's parallel loops (the effect's, the
    // renderer's, the writers') helps only that frame and never starts another, which would hold
    // one more frame's buffers at once (~0.35 GB at 4096² maps).
    tbb::parallel_pipeline(
        inFlight,
        tbb::make_filter<void, std::size_t>(tbb::filter_mode::serial_in_order,
                                            [&](tbb::flow_control& fc) {
                                                if (next == mFrames.size()) fc.stop();
                                                return next < mFrames.size() ? next++ : next;
                                            }) &
            tbb::make_filter<std::size_t, void>(tbb::filter_mode::parallel, [&](std::size_t i) {
                tbb::this_task_arena::isolate([&] { renderFrame(i); });
            }));
}

// What spans the frames. Single mode: this process's stage and manifest.json. Clips: the run
// that completes the job (the last farm task, or one process) writes the stage and manifest.json
// from the records; the others only say what is missing.
void Run::finish() {
    const auto t = Clock::now();
    try {
        if (mSingleStage) {
            const std::vector<std::string> stage = mUsd->finish();
            io::OutputLock lock(mOutDir, std::chrono::minutes(10));
            mManifest.loadAll();  // with what other runs recorded in this folder
            mManifest.addJobFiles(stage);
            mManifest.save();
            mManifest.removeRecords();
            mSummary.files = mManifest.fileCount();
            mSummary.bytes = mManifest.totalBytes();
        } else {
            FinishOptions fo;
            fo.outDir = mOutDir;
            fo.workingSpace = mP.color->workingSpace();
            fo.assetBase = mP.baseDir.string();
            const FinishResult r = finishJob(mJob, fo);
            mSummary.files = r.files;
            mSummary.bytes = r.bytes;
            if (r.status == FinishResult::Incomplete) {
                mSummary.status = RenderSummary::Status::Pending;
                mSummary.pendingNote = fmt::format(
                    "{} of the job's {} frames still to render (the stage and manifest.json are written when all "
                    "are; or run: celwater farm {} --out {} --finish)",
                    r.missing.size(), mJobFrames.size(), mP.label, mOutDir.string());
            } else if (r.status == FinishResult::Busy) {
                mSummary.status = RenderSummary::Status::Pending;
                mSummary.pendingNote =
                    "another task holds .manifest.lock: the stage is left to it (or to celwater farm --finish)";
            }
        }
    } catch (const std::exception& e) {
        throw RenderError(fmt::format("writing the stage and manifest: {}", e.what()), std::nullopt, mRendered.load(),
                          "", e.what());
    }
    mSummary.stageSeconds["stage and manifest"] = secondsSince(t);
    mObserver.note(fmt::format("stage and manifest: {:.0f} ms", secondsSince(t) * 1e3));
}

RenderSummary Run::run() {
    mSummary.jobName = mJob.name;
    mSummary.outDir = mOutDir;
    mSummary.frames = mFrames;
    // ---- 1. Everything that can be wrong with the input, before anything is written. ----
    checkOutDir();
    limitThreads();
    findDone();
    const auto tCreate = Clock::now();
    // The effect's set-up is checked (bad params are bad input) before anything is written,
    // but only when there is a frame to evaluate.
    if (mEvaluates) mEffect = createEffect(mP);
    mSummary.stageSeconds["effect set-up"] = secondsSince(tCreate);
    // ---- 2. Render. ----
    startFolder();
    setUpStage();
    const double startup = secondsSince(mStart);
    mSummary.stageSeconds["start-up"] = startup;
    mObserver.note(fmt::format("start-up: job, plugin and colour config {:.0f} ms, --resume check {:.0f} ms, "
                               "effect set-up {:.0f} ms, USD set-up {:.0f} ms (+ first frame {:.0f} ms)",
                               mP.prepareSeconds * 1e3, mSummary.stageSeconds["resume check"] * 1e3,
                               mSummary.stageSeconds["effect set-up"] * 1e3,
                               mSummary.stageSeconds["usd set-up"] * 1e3,
                               mSummary.stageSeconds["first frame"] * 1e3));
    renderFrames();
    mSummary.rendered = mRendered.load();
    mSummary.skipped = mSkipped.load();
    if (mFailed.load())
        throw RenderError(mFirstError, mFailedFrame, mRendered.load(),
                          fmt::format("{} frames finished before the failure are kept; fix the cause and run "
                                      "again with --resume", mRendered.load()),
                          mFirstCause);
    if (mObserver.stopRequested()) {
        mSummary.status = RenderSummary::Status::Interrupted;
        mSummary.seconds = secondsSince(mStart);
        return mSummary;
    }
    // ---- 3. What spans the frames. ----
    finish();
    mSummary.seconds = secondsSince(mStart);
    return mSummary;
}

}  // namespace

RenderSummary render(const PreparedJob& prepared, const RenderOptions& options, RenderObserver& observer) {
    Run run(prepared, options, observer);
    try {
        return run.run();
    } catch (const job::JobError&) {
        throw;
    } catch (const RenderError&) {
        throw;
    } catch (const fs::filesystem_error&) {
        throw;
    } catch (const std::exception& e) {
        throw RenderError(e.what(), std::nullopt, 0);
    }
}

}  // namespace celwater::pipeline
