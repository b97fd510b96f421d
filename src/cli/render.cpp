// celwater render: evaluate the effect frame by frame (in parallel), hand each FrameData to the
// writers, record each frame (io/manifest), then write what spans the frames.
//
// What a run computes and writes is a function of its own frames: a chunk of a long job costs
// the same as a chunk of a short one. Clips mode: each frame writes its files, its clip and its
// record; the run that completes the job (the last task, or `celwater farm --finish`) writes the
// stage and manifest.json from the records, evaluating nothing. Single mode: one process writes
// one stage with the samples of the frames it renders (all the job's by default).
#include "cli/commands.h"
#include "cli/finish.h"
#include "cli/frame_output.h"
#include "cli/prepare.h"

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
#include <filesystem>
#include <chrono>
#include <cstdio>
#include <mutex>
#include <set>

#include <unistd.h>

#ifndef CELWATER_VERSION
#define CELWATER_VERSION "0.0.0"
#endif

namespace celwater::cli {

namespace fs = std::filesystem;

namespace {

}  // namespace

void printErrors(const std::vector<std::string>& lines, const std::string& context) {
    for (const auto& line : lines) {
        if (context.empty())
            std::fprintf(stderr, "celwater: error: %s\n", line.c_str());
        else
            std::fprintf(stderr, "celwater: error: %s: %s\n", context.c_str(), line.c_str());
    }
}

int runRender(const RenderOptions& o) {
    using Clock = std::chrono::steady_clock;
    const auto t0 = Clock::now();
    auto msSince = [](Clock::time_point t) { return std::chrono::duration<double, std::milli>(Clock::now() - t).count(); };
    // ---- 1. Everything that can be wrong with the input, before anything is written. ----
    std::optional<PreparedJob> prepared = prepareOrReport(o.common);
    if (!prepared) return kExitBadInput;
    PreparedJob& p = *prepared;
    const double prepareMs = msSince(t0);
    const job::Job& job = p.job;
    const std::vector<int> jobFrames = job.frameList();
    std::vector<int> frames;
    try {
        frames = selectFrames(o.frames, jobFrames);
    } catch (const job::JobError& e) {
        printErrors(e.problems());
        return kExitBadInput;
    }
    const bool wholeJob = frames == jobFrames;
    const std::string usdMode = o.usdMode.empty() ? job.output.usdMode : o.usdMode;
    const bool clips = usdMode == "clips";
    const fs::path outDir = o.outDir.empty() ? fs::path("out") / job.name : fs::path(o.outDir);
    {
        std::error_code ec;
        if (fs::exists(outDir, ec) && !fs::is_directory(outDir, ec)) {
            printErrors({fmt::format("--out: expected a folder, found a file: {}", outDir.string())});
            return kExitBadInput;
        }
    }
    std::unique_ptr<tbb::global_control> threadLimit;
    if (o.threads > 0)
        threadLimit = std::make_unique<tbb::global_control>(tbb::global_control::max_allowed_parallelism,
                                                            static_cast<std::size_t>(o.threads));
    io::setExrThreads(o.threads);  // --threads bounds OpenEXR's compression threads too
    // The effect's set-up is checked (bad params are bad input) before anything is written,
    // but only when there is a frame to evaluate: see below.
    std::unique_ptr<Effect> effect;
    auto createEffect = [&]() -> bool {
        try {
            effect = p.plugin->create(makeContext(p));
            return true;
        } catch (const std::exception& e) {
            printErrors({e.what()}, o.common.jobFile);
            return false;
        }
    };

    // ---- 2. What is already done (--resume): this run's frames only. ----
    installStopSignals();
    const SignalInterrupter interrupter;
    Progress progress(o.common.verbosity, ::isatty(STDERR_FILENO) == 1);
    const io::OutputPaths paths(outDir, job.name, job.output.padding);
    io::Manifest manifest(paths, job.effect, job.hash(), CELWATER_VERSION);
    std::vector<char> done(frames.size(), 0);
    const auto tResume = Clock::now();
    if (o.resume && fs::is_directory(outDir)) {
        manifest.loadFrames(frames);
        tbb::parallel_for(std::size_t(0), frames.size(),
                          [&](std::size_t i) { done[i] = manifest.frameComplete(frames[i]); });
    }
    const double resumeMs = msSince(tResume);
    const std::size_t todo = static_cast<std::size_t>(std::count(done.begin(), done.end(), 0));
    const bool singleStage = job.output.writeUsd && !clips;
    // Single mode puts every frame's mesh samples in one file: frames already done are
    // evaluated again for their samples (not written).
    const bool evaluates = todo > 0 || singleStage;
    const auto tCreate = Clock::now();
    if (evaluates && !createEffect()) return kExitBadInput;
    const double createMs = msSince(tCreate);

    // ---- 3. Render. From here on files are written, each whole or not at all. ----
    fs::create_directories(outDir);
    for (const char* sub : {"", "textures", "vdb", "render", "preview", "layers", "layers/clips", ".frames"})
        io::removeStaleTemporaries(outDir / sub);
    if (singleStage && !wholeJob && o.common.verbosity != Verbosity::Quiet)
        std::fprintf(stderr, "celwater: %s\n", fmt::format("single USD mode: the stage holds the {} frames rendered ({}), not the job's {}; "
                                  "use --usd-mode clips to render chunks of one stage",
                                  frames.size(), formatFrameList(frames), jobFrames.size()).c_str());

    const std::string effectName = job.effect;
    auto evaluateInto = [&](int frame, FrameData& data) {
        try {
            effect->evaluateInto(static_cast<double>(frame), data, &interrupter);
        } catch (const std::exception& e) {
            throw std::runtime_error(fmt::format("effect '{}' failed at frame {}: {}", effectName, frame, e.what()));
        }
    };
    // Frame buffers kept between frames: a frame takes an earlier frame's FrameData (or a fresh
    // one) and gives it back when written, so that an effect's evaluateInto / render can reuse
    // its tens of MB of images. Declared after `effect`, so its buffers (and any effect state
    // in them) go first.
    Pool<FrameData> pool;

    auto forStage = [&](FrameData& data) -> FrameData& { return cli::forStage(data, job.output); };
    // The stage's frames: clips, the job's (the clip set spans them; this run writes its own
    // clips); single, the frames of this run (all their samples in one file).
    const std::vector<int>& stageFrames = clips ? jobFrames : frames;
    std::unique_ptr<io::UsdStageWriter> usd;
    std::unique_ptr<FrameData> first;  // the structure frame, already evaluated
    std::mutex firstMutex;
    int firstFrame = 0;
    auto frameData = [&](int frame) {
        if (frame == firstFrame) {
            std::lock_guard<std::mutex> lock(firstMutex);
            if (first) return std::move(first);
        }
        std::unique_ptr<FrameData> data = pool.take();
        evaluateInto(frame, *data);
        return data;
    };
    const auto tUsd = Clock::now();
    double structureMs = 0;
    if (job.output.writeUsd && evaluates) {
        io::UsdStageInfo info{paths, stageFrames, job.frames.fps,
                              clips ? io::UsdMode::Clips : io::UsdMode::Single,
                              p.color->workingSpace(),
                              // Relative prop assets are relative to the job file.
                              std::filesystem::absolute(o.common.jobFile).parent_path().string(),
                              job.output.usdShaderDisplacement,
                              job.output.copyAssets ? io::AssetMode::Copy : io::AssetMode::Reference,
                              p.color->workingToLinearRec709()};
        // A frame this run evaluates anyway gives the stage its structure (constant over the
        // job), then goes on to be that frame. The writer sees a copy without texels.
        firstFrame = frames.front();
        if (clips)
            for (std::size_t i = 0; i < frames.size(); ++i)
                if (!done[i]) {
                    firstFrame = frames[i];
                    break;
                }
        const auto tStructure = Clock::now();
        first = pool.take();
        try {
            evaluateInto(firstFrame, *first);
        } catch (const std::exception& e) {
            printErrors({e.what()});
            return kExitFailure;
        }
        structureMs = msSince(tStructure);
        usd = std::make_unique<io::UsdStageWriter>(info, stageStructure(*first, job.output));
    }
    const double usdMs = msSince(tUsd) - structureMs;
    progress.note(fmt::format("start-up: job, plugin and colour config {:.0f} ms, --resume check {:.0f} ms, "
                              "effect set-up {:.0f} ms, USD set-up {:.0f} ms (+ first frame {:.0f} ms)",
                              prepareMs, resumeMs, createMs, usdMs, structureMs));
    const FrameOutputContext output{job, paths, *p.color, effect.get(), usd.get(), clips, jobFrames.front()};

    std::mutex errorMutex;
    std::string firstError;
    std::atomic<bool> failed{false};
    std::atomic<int> rendered{0}, skipped{0};
    std::mutex checkpointMutex;

    progress.start(frames.size(), job.name);
    // Frames in flight: one per thread, unless their buffers would pass kFrameBudgetBytes (the
    // first frame's size tells): then fewer, the idle threads helping their parallel loops.
    const std::size_t threads = std::min<std::size_t>(
        static_cast<std::size_t>(tbb::this_task_arena::max_concurrency()),
        tbb::global_control::active_value(tbb::global_control::max_allowed_parallelism));
    const std::size_t firstBytes = first ? frameBytes(*first) : 0;
    const std::size_t inFlight = framesInFlight(firstBytes, threads);
    if (inFlight < threads)
        progress.note(fmt::format("{} frame(s) at a time: a frame holds {:.0f} MB", inFlight,
                                  firstBytes / 1e6));
    std::size_t nextFrame = 0;
    // Each frame isolated: a thread waiting inside a frame's parallel loops (the effect's, the
    // renderer's, the writers') helps only that frame and never starts another, which would hold
    // one more frame's buffers at once (~0.35 GB at 4096² maps).
    tbb::parallel_pipeline(inFlight,
        tbb::make_filter<void, std::size_t>(tbb::filter_mode::serial_in_order, [&](tbb::flow_control& fc) {
            if (nextFrame == frames.size()) fc.stop();
            return nextFrame < frames.size() ? nextFrame++ : nextFrame;
        }) &
        tbb::make_filter<std::size_t, void>(tbb::filter_mode::parallel, [&](std::size_t i) { tbb::this_task_arena::isolate([&] {
        if (failed.load() || stopRequested()) return;
        const int frame = frames[i];
        StageClock clock;
        try {
            if (done[i]) {
                if (singleStage) {
                    const Pool<FrameData>::Lease data(pool, frameData(frame));
                    usd->addFrame(forStage(*data));
                }
                ++skipped;
                progress.frameDone(frame, 0, 0, true, 0.0);
                return;
            }
            // Given back to the pool when this frame is done (or has failed).
            const Pool<FrameData>::Lease taken(pool, frameData(frame));
            FrameData& data = *taken;
            clock.lap("evaluate");
            if (stopRequested()) return;
            FrameFiles written = writeFrameFiles(data, output, clock);
            const std::vector<std::string>& files = written.files;
            // The frame's record, written after its files: the frame's commit point.
            manifest.addFrame(frame, files, written.samples);
            if (wholeJob) {
                // One process rendering the whole job keeps manifest.json current (amortised).
                std::unique_lock<std::mutex> one(checkpointMutex, std::try_to_lock);
                if (one.owns_lock()) {
                    io::OutputLock lock(outDir, std::chrono::milliseconds(0));
                    if (lock.locked()) manifest.checkpoint();
                }
            }
            clock.lap("record");
            std::uint64_t bytes = 0;
            for (const auto& f : files) bytes += fs::file_size(paths.absolute(f));
            ++rendered;
            progress.frameDone(frame, files.size(), bytes, false, clock.total());
            progress.note(fmt::format("frame {}: {}", frame, clock.text()));
        } catch (const std::exception& e) {
            if (stopRequested()) return;  // the effect stopped because we asked it to
            std::lock_guard<std::mutex> lock(errorMutex);
            if (!failed.exchange(true)) firstError = e.what();
        }
    }); }));
    progress.finish();

    if (failed.load()) {
        printErrors({firstError, fmt::format("{} frames finished before the failure are kept; "
                                             "fix the cause and run again with --resume", rendered.load())});
        return kExitFailure;
    }
    if (stopRequested()) {
        std::fprintf(stderr, "celwater: interrupted: %d of %zu frames done; run again with --resume\n",
                     rendered.load() + skipped.load(), frames.size());
        return kExitInterrupted;
    }

    // ---- 4. What spans the frames. ----
    const auto tFinish = Clock::now();
    std::size_t files = 0;
    std::uint64_t bytes = 0;
    std::string pendingNote;
    try {
        if (singleStage) {
            const std::vector<std::string> stage = usd->finish();
            io::OutputLock lock(outDir, std::chrono::minutes(10));
            manifest.loadAll();  // with what other runs recorded in this folder
            manifest.addJobFiles(stage);
            manifest.save();
            manifest.removeRecords();
            files = manifest.fileCount();
            bytes = manifest.totalBytes();
        } else {
            // The run that completes the job (the last farm task, or one process) writes the
            // stage and manifest.json from the records; the others only say what is missing.
            FinishOptions fo;
            fo.outDir = outDir;
            fo.workingSpace = p.color->workingSpace();
            fo.assetBase = std::filesystem::absolute(o.common.jobFile).parent_path().string();
            const FinishResult r = finishJob(job, fo);
            files = r.files;
            bytes = r.bytes;
            if (r.status == FinishResult::Incomplete)
                pendingNote = fmt::format("{} of the job's {} frames still to render (the stage and manifest.json "
                                          "are written when all are; or run: celwater farm {} --out {} --finish)",
                                          r.missing.size(), jobFrames.size(), o.common.jobFile, outDir.string());
            else if (r.status == FinishResult::Busy)
                pendingNote = "another task holds .manifest.lock: the stage is left to it (or to celwater farm --finish)";
        }
    } catch (const std::exception& e) {
        printErrors({fmt::format("writing the stage and manifest: {}", e.what())});
        return kExitFailure;
    }
    progress.note(fmt::format("stage and manifest: {:.0f} ms", msSince(tFinish)));
    if (o.common.verbosity != Verbosity::Quiet) {
        if (!pendingNote.empty())
            std::fprintf(stderr, "celwater: %s: %d frames rendered, %d skipped in %.1f s -> %s; %s\n",
                         job.name.c_str(), rendered.load(), skipped.load(), progress.elapsed(),
                         outDir.string().c_str(), pendingNote.c_str());
        else
            std::fprintf(stderr, "celwater: %s: %d frames rendered, %d skipped, %zu files, %s in %.1f s -> %s\n",
                         job.name.c_str(), rendered.load(), skipped.load(), files, humanBytes(bytes).c_str(),
                         progress.elapsed(), outDir.string().c_str());
    }
    return kExitOk;
}

}  // namespace celwater::cli
