#include "cli/estimate.h"

#include "cli/progress.h"
#include "cli/stop.h"

#include "io/manifest/manifest.h"
#include "pipeline/farm_template.h"
#include "pipeline/frame_output.h"

#include <fmt/format.h>

#include <sys/resource.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <stdexcept>

namespace celwater::cli {

namespace fs = std::filesystem;
using pipeline::FileKind;

namespace {

/// A folder of our own below $TMPDIR, removed with everything in it when this goes out of
/// scope (on success, a failure or an interrupt alike).
class TempFolder {
public:
    TempFolder() {
        std::string name = (fs::temp_directory_path() / "celwater-estimate-XXXXXX").string();
        if (!::mkdtemp(name.data()))
            throw std::runtime_error(fmt::format("cannot make a temporary folder in {}", fs::temp_directory_path().string()));
        mPath = name;
    }
    ~TempFolder() {
        std::error_code ec;
        fs::remove_all(mPath, ec);
    }
    TempFolder(const TempFolder&) = delete;
    TempFolder& operator=(const TempFolder&) = delete;
    const fs::path& path() const { return mPath; }

private:
    fs::path mPath;
};

double cpuSeconds() {
    rusage u{};
    ::getrusage(RUSAGE_SELF, &u);
    return static_cast<double>(u.ru_utime.tv_sec + u.ru_stime.tv_sec) +
           static_cast<double>(u.ru_utime.tv_usec + u.ru_stime.tv_usec) * 1e-6;
}

std::string bytesText(std::uint64_t bytes) { return fmt::format("{} ({} bytes)", humanBytes(bytes), bytes); }

/// What the one frame measured: bytes per kind of file, and the job's own files.
struct Measured {
    std::map<FileKind, std::uint64_t> perFrame;
    std::uint64_t stageLayers = 0;  ///< structure layers + what the last step writes
    std::uint64_t record = 0;       ///< the frame's record: about its share of manifest.json
    double frameSeconds = 0, startupSeconds = 0;
};

std::uint64_t sizeOf(const io::OutputPaths& paths, const std::vector<std::string>& files) {
    std::uint64_t bytes = 0;
    for (const std::string& f : files) bytes += fs::file_size(paths.absolute(f));
    return bytes;
}

/// The layers that span the job, as the last step writes them from the frames' records: this
/// frame's samples stand for every frame's (values that vary over the job are not seen varying,
/// so the camera and lights count as static: rough).
std::uint64_t jobLayers(io::UsdStageWriter& usd, FrameData& staged, int frame, const std::vector<int>& jobFrames,
                        const std::string& samples, const io::OutputPaths& paths) {
    std::uint64_t bytes = 0;
    if (frame != jobFrames.front()) bytes += sizeOf(paths, usd.writeStructureLayers(staged));
    for (int f : jobFrames)
        if (f != frame) usd.addSamplesRecord(f, samples);
    return bytes + sizeOf(paths, usd.finish());
}

Measured measureFrame(const pipeline::PreparedJob& p, const Effect& effect, int frame, const fs::path& dir,
                      const std::string& assetBase) {
    const job::Job& job = p.job;
    const std::vector<int> jobFrames = job.frameList();
    const io::OutputPaths paths(dir, job.name, job.output.padding);
    Measured m;
    m.startupSeconds = cpuSeconds();
    const auto t0 = std::chrono::steady_clock::now();
    const SignalInterrupter interrupter;
    FrameData data = effect.evaluate(static_cast<double>(frame), &interrupter);
    if (stopRequested()) return m;
    std::unique_ptr<io::UsdStageWriter> usd;
    if (job.output.writeUsd)
        usd = std::make_unique<io::UsdStageWriter>(
            io::UsdStageInfo{paths, jobFrames, job.frames.fps, io::UsdMode::Clips, p.color->workingSpace(), assetBase,
                             job.output.usdShaderDisplacement,
                             job.output.copyAssets ? io::AssetMode::Copy : io::AssetMode::Reference,
                             p.color->workingToLinearRec709()},
            pipeline::stageStructure(data, job.output));
    pipeline::StageClock clock;
    const pipeline::FrameOutputContext context{job, paths, *p.color, &effect, usd.get(), true, jobFrames.front()};
    const pipeline::FrameFiles written = pipeline::writeFrameFiles(data, context, clock);
    m.frameSeconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    for (std::size_t i = 0; i < written.files.size(); ++i) {
        const std::uint64_t bytes = fs::file_size(paths.absolute(written.files[i]));
        if (written.kinds[i] == FileKind::UsdStructure) m.stageLayers += bytes;
        else m.perFrame[written.kinds[i]] += bytes;
    }
    io::Manifest manifest(paths, job.effect, job.hash(), pipeline::version());
    manifest.addFrame(frame, written.files, written.samples);
    m.record = fs::file_size(paths.absolute(paths.record(frame)));
    if (usd) m.stageLayers += jobLayers(*usd, data, frame, jobFrames, written.samples, paths);
    return m;
}

/// --chunk N, or the README's rule: the smallest N whose frames cost ten times a task's start-up.
int chunkFor(const ValidateOptions& o, const Measured& m, std::string& why) {
    if (o.chunk > 0) return o.chunk;
    const double n = std::ceil(10.0 * m.startupSeconds / std::max(m.frameSeconds, 1e-3));
    const int chunk = static_cast<int>(std::clamp(n, 1.0, 1e6));
    why = fmt::format(": suggested, so that a task's start-up ({:.2f} s CPU) is at most a tenth of its frames' time "
                      "({} x {:.2f} s); choose with --chunk N",
                      m.startupSeconds, chunk, m.frameSeconds);
    return chunk;
}

void printEstimate(const job::Job& job, const std::vector<int>& frames, const Measured& m,
                   const ValidateOptions& o) {
    static const std::pair<FileKind, const char*> kKinds[] = {
        {FileKind::UsdClip, "usd"}, {FileKind::Texture, "textures"}, {FileKind::Vdb, "vdb"},
        {FileKind::Render, "render"}, {FileKind::Preview, "preview"}};
    std::uint64_t perFrame = 0;
    for (const auto& [kind, bytes] : m.perFrame) perFrame += bytes;
    const std::size_t jobFrameCount = job.frameList().size();
    const std::uint64_t manifest = m.record * jobFrameCount;
    const std::uint64_t framesTotal = perFrame * frames.size();
    std::string why;
    const int chunk = chunkFor(o, m, why);
    std::printf("estimate from frame %d, rendered as a farm task renders it (--usd-mode clips) in %.2f s:\n",
                frames.front(), m.frameSeconds);
    std::printf("  frames        %zu\n", frames.size());
    std::printf("  tasks         %zu (chunks of %d frames%s)\n", pipeline::openJdTaskCount(frames, chunk), chunk, why.c_str());
    std::printf("  per frame     %s\n", bytesText(perFrame).c_str());
    for (const auto& [kind, name] : kKinds)
        if (m.perFrame.count(kind)) std::printf("    %-11s %s\n", name, bytesText(m.perFrame.at(kind)).c_str());
    std::printf("  frames total  %s\n", bytesText(framesTotal).c_str());
    std::printf("  per job       %s, roughly: USD stage layers %s, manifest.json %s (%zu frames x the frame's "
                "record)\n", bytesText(m.stageLayers + manifest).c_str(), humanBytes(m.stageLayers).c_str(),
                humanBytes(manifest).c_str(), jobFrameCount);
    std::printf("  job total     %s\n", bytesText(framesTotal + m.stageLayers + manifest).c_str());
}

}  // namespace

int runEstimate(const pipeline::PreparedJob& p, const Effect& effect, const std::vector<int>& frames,
                const ValidateOptions& o) {
    installStopSignals();
    Measured m;
    try {
        const TempFolder dir;
        m = measureFrame(p, effect, frames.front(), dir.path(), p.baseDir.string());
    } catch (const std::exception& e) {
        if (!stopRequested()) {
            printErrors({fmt::format("estimate: frame {}: {}", frames.front(), e.what())});
            return kExitFailure;
        }
    }
    if (stopRequested()) {
        std::fprintf(stderr, "celwater: interrupted: no estimate\n");
        return kExitInterrupted;
    }
    printEstimate(p.job, frames, m, o);
    return kExitOk;
}

}  // namespace celwater::cli
