// celwater — one evaluated frame's files, as a render writes them: texture EXRs, the height VDB,
// the shot render and its preview, the USD clip and small samples. Shared with `celwater
// validate --estimate`, which renders one frame the same way into a folder of its own to measure
// what a frame costs on disk.
#ifndef CELWATER_PIPELINE_FRAME_OUTPUT_H
#define CELWATER_PIPELINE_FRAME_OUTPUT_H

#include "io/color/color.h"
#include "io/paths.h"
#include "io/usd/usd_writer.h"
#include "job/job.h"

#include <celwater/effect.h>

#include <chrono>
#include <string>
#include <utility>
#include <vector>

namespace celwater::pipeline {

/// Per-frame stage times: where a frame's seconds go (evaluate, textures, vdb, ...).
class StageClock {
public:
    void lap(const char* stage);
    double total() const { return std::chrono::duration<double>(mLast - mStart).count(); }
    /// "evaluate 12 ms, textures 30 ms, ..." (the command's -v line).
    const std::string& text() const { return mText; }
    /// (stage, seconds) in the order lapped.
    const std::vector<std::pair<std::string, double>>& laps() const { return mLaps; }

private:
    std::chrono::steady_clock::time_point mStart = std::chrono::steady_clock::now();
    std::chrono::steady_clock::time_point mLast = mStart;
    std::string mText;
    std::vector<std::pair<std::string, double>> mLaps;
};

/// The stage references only files the job writes: layers kept for the shot render but not
/// written as EXRs, and fields not written as VDBs, are dropped before the USD writer sees them.
FrameData& forStage(FrameData& data, const job::OutputSettings& out);

/// The stage writer's structure frame: a copy of an evaluated frame without texels, as forStage.
FrameData stageStructure(const FrameData& frame, const job::OutputSettings& out);

/// The bytes of a frame's buffers: texture layers, height fields, meshes and the shot (the one
/// `out` asks for, with its AOVs, when the frame is not rendered yet).
std::size_t frameBytes(const FrameData& data, const job::OutputSettings& out);

/// Frames in flight at once are kept to about this many bytes of frame buffers (the renderer and
/// writers need as much again). With 4096² maps a caustics frame holds 0.65 GB, an ocean frame
/// at grid 1024 0.32 GB: one at a time, peak RSS on 2 threads 1.74 -> 0.96 GB and 1.55 -> 0.86
/// GB, no slower (the other thread helps the frame's parallel loops). Smaller jobs keep one
/// frame per thread.
constexpr std::size_t kFrameBudgetBytes = std::size_t(512) << 20;

/// How many frames of `bytes` each to render at once on `threads` threads: as many as threads,
/// as long as they fit kFrameBudgetBytes, at least one. `bytes` 0 (unknown): threads.
std::size_t framesInFlight(std::size_t bytes, std::size_t threads);

/// The shot's render settings as a render writes it (the render EXR's AOVs, the preview).
RenderSettings shotSettings(const job::Job& job);

struct FrameOutputContext {
    const job::Job& job;
    const io::OutputPaths& paths;
    const io::ColorManager& color;
    const Effect* effect = nullptr;  ///< renders the shot (null: no frame to write)
    io::UsdStageWriter* usd = nullptr;  ///< null: no USD
    bool clips = false;
    int jobFirstFrame = 0;  ///< the job's first frame (it writes the clip set's structure layers)
};

/// What a written file is, for `validate --estimate`'s bytes per kind.
enum class FileKind { Texture, Vdb, Render, Preview, UsdClip, UsdStructure };

struct FrameFiles {
    std::vector<std::string> files;  ///< relative to the output folder, in the order written
    std::vector<FileKind> kinds;     ///< of each of files
    std::string samples;             ///< the frame's USD small samples for its record ("" = none)
};

/// Writes the files of `data` (an evaluated frame: rendered here when the job writes a render
/// or preview, then reduced by forStage) and adds the frame to the stage. The clip set's
/// frame-independent layers go with the job's first frame: one task writes them, and --resume
/// redoes them with that frame. Throws std::runtime_error.
FrameFiles writeFrameFiles(FrameData& data, const FrameOutputContext& c, StageClock& clock);

}  // namespace celwater::pipeline

#endif
