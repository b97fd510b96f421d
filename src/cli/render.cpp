// celwater render: evaluate the effect frame by frame (in parallel), hand each FrameData to the
// writers, keep the manifest, then write the USD stage that ties the frames together.
#include "cli/commands.h"
#include "cli/prepare.h"

#include "core/framespec/framespec.h"
#include "core/memory/pool.h"
#include "io/atomic_file.h"
#include "io/exr/exr_writer.h"
#include "io/manifest/manifest.h"
#include "io/paths.h"
#include "io/preview/preview_writer.h"
#include "io/usd/usd_writer.h"
#include "io/vdb/vdb_writer.h"

#include <fmt/format.h>

#include <tbb/global_control.h>
#include <tbb/parallel_for.h>

#include <atomic>
#include <filesystem>
#include <chrono>
#include <csignal>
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

std::atomic<bool> gInterrupted{false};

extern "C" void onSignal(int) { gInterrupted.store(true); }

/// Per-frame stage times for -v: where a frame's seconds go (evaluate, textures, vdb, ...).
class StageClock {
public:
    void lap(const char* stage) {
        const auto now = std::chrono::steady_clock::now();
        mText += fmt::format("{}{} {:.0f} ms", mText.empty() ? "" : ", ", stage,
                             std::chrono::duration<double, std::milli>(now - mLast).count());
        mLast = now;
    }
    double total() const { return std::chrono::duration<double>(mLast - mStart).count(); }
    const std::string& text() const { return mText; }

private:
    std::chrono::steady_clock::time_point mStart = std::chrono::steady_clock::now();
    std::chrono::steady_clock::time_point mLast = mStart;
    std::string mText;
};

class SignalInterrupter : public Interrupter {
public:
    bool wasInterrupted() const override { return gInterrupted.load(); }
};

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
    // ---- 1. Everything that can be wrong with the input, before anything is written. ----
    PreparedJob p;
    try {
        p = prepareJob(o.common.jobFile, o.common.overrides, o.common.ocioConfig);
    } catch (const job::JobError& e) {
        printErrors(e.problems(), o.common.jobFile);
        return kExitBadInput;
    }
    const job::Job& job = p.job;
    const std::vector<int> jobFrames = job.frameList();
    std::vector<int> frames = jobFrames;
    if (!o.frames.empty()) {
        try {
            frames = uniqueSorted(parseFrameSpec(o.frames));
        } catch (const std::exception& e) {
            printErrors({fmt::format("--frames: {}", e.what())});
            return kExitBadInput;
        }
        const std::set<int> inJob(jobFrames.begin(), jobFrames.end());
        for (int f : frames)
            if (!inJob.count(f)) {
                printErrors({fmt::format("--frames: expected frames of the job ({}), found {}",
                                         formatFrameList(jobFrames), f)});
                return kExitBadInput;
            }
    }
    const std::string usdMode = o.usdMode.empty() ? job.output.usdMode : o.usdMode;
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
    std::unique_ptr<Effect> effect;
    try {
        effect = p.plugin->create(makeContext(p));
    } catch (const std::exception& e) {
        printErrors({e.what()}, o.common.jobFile);
        return kExitBadInput;
    }

    // ---- 2. Render. From here on files are written, each whole or not at all. ----
    std::signal(SIGINT, onSignal);
    std::signal(SIGTERM, onSignal);
    const SignalInterrupter interrupter;
    Progress progress(o.common.verbosity, ::isatty(STDERR_FILENO) == 1);
    const io::OutputPaths paths(outDir, job.name, job.output.padding);
    fs::create_directories(outDir);
    for (const char* sub : {"", "textures", "vdb", "render", "preview", "layers", "layers/clips"})
        io::removeStaleTemporaries(outDir / sub);

    io::Manifest manifest(outDir, job.name, job.effect, job.hash(), CELWATER_VERSION);
    if (o.resume && !manifest.loadExisting())
        progress.note("--resume: no manifest of this job in " + outDir.string() + ", rendering all frames");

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

    // The stage references only files this job writes: layers kept for the shot render but not
    // written as EXRs, or fields not written as VDBs, are dropped before the USD writer sees them.
    auto forStage = [&](FrameData& data) -> FrameData& {
        if (!job.output.writeTextures) data.layers.clear();
        if (!job.output.writeVdb) data.fields.clear();
        return data;
    };
    std::unique_ptr<io::UsdStageWriter> usd;
    std::unique_ptr<FrameData> first;  // jobFrames.front(), already evaluated
    std::mutex firstMutex;
    // A frame's data: the one evaluated up front, or an earlier frame's buffers re-evaluated.
    auto frameData = [&](int frame) {
        if (frame == jobFrames.front()) {
            std::lock_guard<std::mutex> lock(firstMutex);
            if (first) return std::move(first);
        }
        std::unique_ptr<FrameData> data = pool.take();
        evaluateInto(frame, *data);
        return data;
    };
    if (job.output.writeUsd) {
        io::UsdStageInfo info{paths, jobFrames, job.frames.fps,
                              usdMode == "clips" ? io::UsdMode::Clips : io::UsdMode::Single,
                              p.color->workingSpace(),
                              // Relative prop assets are relative to the job file.
                              std::filesystem::absolute(o.common.jobFile).parent_path().string()};
        // The job's first frame gives the stage its structure, then goes on to be that frame
        // (not evaluated twice). The writer sees a copy without texels: it reads only names.
        first = pool.take();
        evaluateInto(jobFrames.front(), *first);
        FrameData structure;
        structure.frame = first->frame;
        structure.surface = first->surface;
        structure.camera = first->camera;
        structure.props = first->props;
        structure.meshes = first->meshes;
        structure.lights = first->lights;
        structure.fields = first->fields;
        for (const TextureLayer& layer : first->layers) {
            TextureLayer named;
            named.name = layer.name;
            named.hasColor = layer.hasColor;
            named.materialInput = layer.materialInput;
            named.floatChannels = layer.floatChannels;
            named.repeat = layer.repeat;
            named.target = layer.target;
            structure.layers.push_back(std::move(named));
        }
        usd = std::make_unique<io::UsdStageWriter>(info, forStage(structure));
    }
    io::ExrOptions exrOptions;
    exrOptions.compression = job.output.compression;
    const RenderSettings renderSettings{job.output.renderWidth, job.output.renderHeight};
    const bool needRender = job.output.writeRender || job.output.writePreview;

    std::mutex errorMutex;
    std::string firstError;
    std::atomic<bool> failed{false};
    std::atomic<int> rendered{0}, skipped{0};

    // The stage covers every frame of the job: frames this run does not write (another task's
    // chunk, or complete by --resume) still give their samples, without files.
    const std::set<int> selected(frames.begin(), frames.end());
    const bool clips = usdMode == "clips";
    auto recordSamplesOnly = [&](int frame) {
        const Pool<FrameData>::Lease data(pool, frameData(frame));
        if (clips)
            usd->addTransforms(forStage(*data));
        else
            usd->addFrame(forStage(*data));
    };

    progress.start(frames.size(), job.name);
    tbb::parallel_for(std::size_t(0), jobFrames.size(), [&](std::size_t i) {
        if (failed.load() || gInterrupted.load()) return;
        const int frame = jobFrames[i];
        StageClock clock;
        try {
            if (!selected.count(frame)) {
                if (usd) recordSamplesOnly(frame);
                return;
            }
            if (o.resume && manifest.frameComplete(frame)) {
                if (usd) recordSamplesOnly(frame);
                ++skipped;
                progress.frameDone(frame, 0, 0, true, 0.0);
                return;
            }
            // Given back to the pool when this frame is done (or has failed).
            const Pool<FrameData>::Lease taken(pool, frameData(frame));
            FrameData& data = *taken;
            clock.lap("evaluate");
            if (gInterrupted.load()) return;
            std::vector<std::string> files;
            if (job.output.writeTextures)
                for (const TextureLayer& layer : data.layers) {
                    const std::string rel = paths.texture(layer.name, frame);
                    io::ExrOptions lo = exrOptions;
                    lo.frame = frame;
                    io::writeLayerExr(paths.absolute(rel), layer, p.color->workingSpace(), lo);
                    files.push_back(rel);
                }
            if (job.output.writeTextures) clock.lap("textures");
            if (job.output.writeVdb && !data.fields.empty()) {
                const std::string rel = paths.vdb(frame);
                io::VdbOptions vo;
                vo.frame = frame;
                io::writeHeightVdb(paths.absolute(rel), data.fields, vo);
                files.push_back(rel);
                clock.lap("vdb");
            }
            if (needRender) {
                try {
                    effect->render(data, renderSettings);
                } catch (const std::exception& e) {
                    throw std::runtime_error(fmt::format("effect '{}' failed to render frame {}: {}",
                                                         effectName, frame, e.what()));
                }
                clock.lap("render");
                if (job.output.writeRender) {
                    const std::string rel = paths.render(frame);
                    io::ExrOptions ro = exrOptions;
                    ro.colorSpace = p.color->workingSpace();
                    ro.layerName = "render";
                    ro.frame = frame;
                    io::writeExr(paths.absolute(rel), data.render, ro);
                    files.push_back(rel);
                    clock.lap("render exr");
                }
                if (job.output.writePreview) {
                    const std::string rel = paths.preview(frame);
                    io::writePreviewPng(paths.absolute(rel), data.render, *p.color);
                    files.push_back(rel);
                    clock.lap("preview");
                }
            }
            if (usd) {
                for (auto& f : usd->addFrame(forStage(data))) files.push_back(f);
                clock.lap("usd");
            }
            manifest.addFrame(frame, files);
            clock.lap("manifest");
            std::uint64_t bytes = 0;
            for (const auto& f : files) bytes += fs::file_size(paths.absolute(f));
            ++rendered;
            progress.frameDone(frame, files.size(), bytes, false, clock.total());
            progress.note(fmt::format("frame {}: {}", frame, clock.text()));
        } catch (const std::exception& e) {
            if (gInterrupted.load()) return;  // the effect stopped because we asked it to
            std::lock_guard<std::mutex> lock(errorMutex);
            if (!failed.exchange(true)) firstError = e.what();
        }
    });
    progress.finish();

    if (failed.load()) {
        printErrors({firstError, fmt::format("{} frames finished before the failure are kept; "
                                             "fix the cause and run again with --resume", rendered.load())});
        return kExitFailure;
    }
    if (gInterrupted.load()) {
        std::fprintf(stderr, "celwater: interrupted: %d of %zu frames done; run again with --resume\n",
                     rendered.load() + skipped.load(), frames.size());
        return kExitInterrupted;
    }
    if (usd) {
        try {
            manifest.addJobFiles(usd->finish());
        } catch (const std::exception& e) {
            printErrors({fmt::format("writing the USD stage: {}", e.what())});
            return kExitFailure;
        }
    }
    manifest.save();
    if (o.common.verbosity != Verbosity::Quiet)
        std::fprintf(stderr, "celwater: %s: %d frames rendered, %d skipped, %zu files, %s in %.1f s -> %s\n",
                     job.name.c_str(), rendered.load(), skipped.load(), manifest.fileCount(),
                     humanBytes(manifest.totalBytes()).c_str(), progress.elapsed(), outDir.string().c_str());
    return kExitOk;
}

}  // namespace celwater::cli
