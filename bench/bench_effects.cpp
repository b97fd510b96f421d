// celwater_bench — times the effect plugins in-process, with no file I/O: `Effect::evaluate`
// alone, and `evaluate` + `render` (the whole frame the CLI hands to its writers).
//
// Each effect is set up the way the CLI sets it up: the example job file is read, `--set`-style
// overrides applied, the job parsed, the plugin loaded from the plugin search path
// (<exe>/../lib/celwater/plugins, after $CELWATER_PLUGIN_PATH), its params checked against its
// schema (defaults filled) and the effect created from an EffectContext. Only the colour
// conversion differs: a plain sRGB decode instead of OCIO, which the bench does not need.
//
// One benchmark iteration is one frame; iterations walk the job's frames (1001..1024 in the
// examples) in order and wrap, so a run of N iterations covers N distinct frames when N <= 24.
// Setup (plugin load, effect construction, one untimed warm-up frame) is outside the timing.
// As in `celwater render`, each frame is evaluated into the previous frame's FrameData
// (Effect::evaluateInto), whose buffers the effect may reuse; an evaluate-only case tells the
// effect that no shot will be rendered (EffectContext::needs.render), as a textures-only job does.
//
// Options of its own (the rest go to Google Benchmark, e.g. --benchmark_repetitions=3):
//   --frames=N        iterations per run (default 24: the examples' whole frame range)
//   --jobs-dir=DIR    where ocean.json, caustics.json, wake.json and longshore.json are
//                     (default: the source examples/)
//   --only=SUBSTRING  register only the cases whose name contains SUBSTRING (repeatable)
//   --threads=N       run on N threads (default: every core)
// An effect that is not installed is skipped with a message; a job that does not validate is
// an error (exit 1) after the other cases have run.
#include "core/math/srgb.h"
#include "core/ocean/ocean.h"
#include "io/color/color.h"
#include "io/install/install_dirs.h"
#include "io/preview/preview_writer.h"
#include "job/job.h"
#include "job/plugin_loader.h"

#include <celwater/effect.h>

#include <benchmark/benchmark.h>
#include <tbb/global_control.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#ifndef CELWATER_BENCH_EXAMPLES_DIR
#define CELWATER_BENCH_EXAMPLES_DIR "examples"
#endif

namespace {

using celwater::EffectContext;
namespace job = celwater::job;

struct Options {
    int frames = 24;
    std::filesystem::path jobsDir = CELWATER_BENCH_EXAMPLES_DIR;
    std::vector<std::string> only;
    int threads = 0;  ///< 0: every core
};

/// One benchmark case: an example job, its overrides, and whether the frame is also rendered.
struct Case {
    std::string name;
    std::string jobFile;  ///< file name in the jobs folder
    std::vector<std::string> overrides;
    bool render = false;
    /// Time the shot render alone (evaluate runs untimed before it), with these AOV groups
    /// (RenderSettings::aovs, the job's output.render_aovs).
    bool shotOnly = false;
    unsigned aovs = 0;
};

/// A ready-to-run effect. `plugin` is declared first so that it outlives `effect`.
struct Prepared {
    std::shared_ptr<job::EffectPlugin> plugin;
    std::unique_ptr<celwater::Effect> effect;
    EffectContext context;
    celwater::RenderSettings renderSettings;
    std::vector<int> frames;
    celwater::FrameData data;  ///< the frame buffers, reused from frame to frame
};

/// Reads, overrides, validates and loads; does not create the effect (that may be heavy).
/// Throws job::PluginError when the effect is not installed, job::JobError for a bad job.
Prepared prepare(const Case& c, const Options& options) {
    nlohmann::json doc = job::readJobFile(options.jobsDir / c.jobFile);
    for (const auto& o : c.overrides) job::applyOverride(doc, o);
    job::Job parsed = job::parseJob(std::move(doc));

    Prepared p;
    p.plugin = job::loadEffect(parsed.effect, job::pluginSearchPath("", celwater::io::installedPluginDir()));
    job::checkParams(parsed, p.plugin->paramsSchema());

    p.context = job::effectContext(parsed, "Linear Rec.709 (sRGB)",
                                   [](const glm::vec3& v) { return celwater::srgbToLinear(v); });
    p.renderSettings.width = parsed.output.renderWidth;
    p.renderSettings.height = parsed.output.renderHeight;
    p.renderSettings.fps = parsed.frames.fps;
    p.frames = parsed.frameList();
    if (p.frames.empty()) throw job::JobError({"frames: the job has no frames"});
    return p;
}

/// The effect of the case being run. Google Benchmark runs a case's repetitions back to back,
/// so one effect is alive at a time and is built once per case, not once per repetition.
struct Current {
    std::string name;
    std::unique_ptr<Prepared> prepared;
};
Current& current() {
    static Current c;
    return c;
}

Prepared& effectFor(const Case& c, const Prepared& loaded) {
    Current& cur = current();
    if (cur.name != c.name || !cur.prepared) {
        cur.prepared.reset();
        cur.name.clear();
        auto p = std::make_unique<Prepared>();
        p->plugin = loaded.plugin;
        p->context = loaded.context;
        p->context.needs.render = c.render;
        p->renderSettings = loaded.renderSettings;
        p->renderSettings.aovs = c.aovs;
        p->frames = loaded.frames;
        p->effect = p->plugin->create(p->context);
        // Warm-up: first-touch page faults and lazily built tables stay out of the timing.
        p->effect->evaluateInto(p->frames.front(), p->data);
        if (c.render) p->effect->render(p->data, p->renderSettings);
        cur.prepared = std::move(p);
        cur.name = c.name;
    }
    return *cur.prepared;
}

void runCase(benchmark::State& state, const Case& c, const Prepared& loaded) {
    Prepared* p = nullptr;
    try {
        p = &effectFor(c, loaded);
    } catch (const std::exception& e) {
        state.SkipWithError(e.what());
        return;
    }
    const std::size_t count = p->frames.size();
    std::size_t i = 0;
    for (auto _ : state) {
        const double frame = p->frames[i++ % count];
        celwater::FrameData& data = p->data;
        if (c.shotOnly) state.PauseTiming();
        p->effect->evaluateInto(frame, data);
        if (c.shotOnly) state.ResumeTiming();
        if (c.render) p->effect->render(data, p->renderSettings);
        benchmark::DoNotOptimize(data);
        benchmark::ClobberMemory();
    }
    state.counters["frames"] = static_cast<double>(std::min(i, count));
}

/// The FFT synthesis alone (core Ocean::evaluateInto: the 11 fields the mesh and the maps are made
/// of), without the mesh, maps and height fields built from it: the paper's "random waves" step.
void runOceanFft(benchmark::State& state, int grid, int frames, bool simd) {
    celwater::ocean::OceanSettings settings;
    settings.grid = grid;
    settings.simdFft = simd;
    settings.seed = 7;
    const celwater::ocean::Ocean ocean(settings);
    celwater::ocean::OceanFrame frame;
    const unsigned outputs = celwater::ocean::kDisplacement | celwater::ocean::kNormals |
                             celwater::ocean::kFoam | celwater::ocean::kVelocity;
    ocean.evaluateInto(1000.0 / 24.0, frame, outputs);  // warm-up: first-touch of the buffers
    int i = 0;
    for (auto _ : state) {
        ocean.evaluateInto((1001 + i++ % frames) / 24.0, frame, outputs);
        benchmark::DoNotOptimize(frame.height.data());
        benchmark::ClobberMemory();
    }
}

/// An effect next to its baseline, the ocean alone at the same FFT grid and map size (2048²),
/// shot at the same 1280×720: evaluate only and evaluate + render (bench/run_bench.py's
/// VS_OCEAN). The wake (issue 11) at grid 512; the longshore (issue 12) at its example's grid
/// 128 and frames 125-148 (a wave washing back while the next comes in, as in its integration
/// test), not the job's first frames, where the first wave is only just triggered.
void appendVsOceanCases(std::vector<Case>& cases, const std::string& name, int grid,
                        std::vector<std::string> overrides) {
    const std::vector<std::string> shot = {"output.resolution=2048",
                                           "output.render_resolution=[1280,720]"};
    overrides.insert(overrides.end(), shot.begin(), shot.end());
    std::vector<std::string> ocean = {"params.grid=" + std::to_string(grid)};
    ocean.insert(ocean.end(), shot.begin(), shot.end());
    for (bool render : {false, true}) {
        const std::string what = render ? "frame" : "eval";
        cases.push_back({name + "_" + what + "_2048", name + ".json", overrides, render});
        cases.push_back({name + "_base_ocean_" + what + "_2048/grid:" + std::to_string(grid),
                         "ocean.json", ocean, render});
    }
}

/// The shot render alone (evaluate untimed) of each example as it stands, beauty only and with
/// every AOV (issue 21: at most 1.3x): `E_shot/aovs:none`, `E_shot/aovs:all`. The longshore
/// from frame 125 (a wave washing back while the next comes in).
void appendAovCases(std::vector<Case>& cases) {
    for (const char* e : {"ocean", "caustics", "wake", "longshore"}) {
        std::vector<std::string> overrides;
        if (std::string(e) == "longshore") overrides = {"frames.start=125", "frames.end=148"};
        for (unsigned aovs : {0u, unsigned(celwater::kAovAll)})
            cases.push_back({std::string(e) + "_shot/aovs:" + (aovs ? "all" : "none"),
                             std::string(e) + ".json", overrides, true, true, aovs});
    }
}

std::vector<Case> allCases() {
    std::vector<Case> cases;
    for (int grid : {256, 1024}) {
        const std::string n = std::to_string(grid);
        cases.push_back({"ocean_eval/grid:" + n, "ocean.json",
                         {"params.grid=" + n, "output.resolution=" + n}, false});
        cases.push_back({"ocean_eval_simd/grid:" + n, "ocean.json",
                         {"params.grid=" + n, "output.resolution=" + n, "params.simd_fft=true"},
                         false});
    }
    // The Python module's evaluate() is measured against this one (bench/python_bench.py).
    cases.push_back({"ocean_eval/grid:512", "ocean.json", {"params.grid=512", "output.resolution=512"}, false});
    // Evaluate + the shot (1280×720, supersample 2) at grid 1024: the renderer's share of the
    // issue-8 export, which is its largest stage.
    cases.push_back({"ocean_frame/grid:1024", "ocean.json",
                     {"params.grid=1024", "output.resolution=1024"}, true});
    for (int cells : {50, 100, 500, 5000}) {
        const std::string n = std::to_string(cells);
        cases.push_back({"caustics_texture_2048/cells:" + n, "caustics.json",
                         {"params.cells=" + n, "output.resolution=2048"}, false});
    }
    for (int cells : {100, 500}) {
        const std::string n = std::to_string(cells);
        cases.push_back({"caustics_frame_1920x1080/cells:" + n, "caustics.json",
                         {"params.cells=" + n, "output.resolution=2048",
                          "output.render_resolution=[1920,1080]"},
                         true});
    }
    appendVsOceanCases(cases, "wake", 512, {"params.ocean.grid=512"});
    appendAovCases(cases);
    appendVsOceanCases(cases, "longshore", 128, {"frames.start=125", "frames.end=148"});
    return cases;
}

/// Takes this binary's own options out of argv, leaving Google Benchmark's.
Options parseOptions(int& argc, char** argv) {
    Options o;
    int out = 1;
    for (int i = 1; i < argc; ++i) {
        const std::string a = argv[i];
        if (a.rfind("--frames=", 0) == 0) {
            o.frames = std::max(1, std::atoi(a.c_str() + 9));
        } else if (a.rfind("--jobs-dir=", 0) == 0) {
            o.jobsDir = a.substr(11);
        } else if (a.rfind("--only=", 0) == 0) {
            o.only.push_back(a.substr(7));
        } else if (a.rfind("--threads=", 0) == 0) {
            o.threads = std::max(0, std::atoi(a.c_str() + 10));
        } else {
            argv[out++] = argv[i];
        }
    }
    argc = out;
    return o;
}

bool selected(const Case& c, const Options& o) {
    if (o.only.empty()) return true;
    for (const auto& s : o.only)
        if (c.name.find(s) != std::string::npos) return true;
    return false;
}

/// The preview's display transform (issue 8: <= 60 ms for a 1920x1080 frame on one core) next
/// to its baseline, the exact OCIO transform (ColorManager::toDisplay), on one core: the shot of
/// an example's first frame at 1920x1080, rendered untimed in the working space (ACEScg, the
/// built-in config) as `celwater render` renders it. `preview_pixels` is the whole of
/// io::previewPixels (R, G, B copied out, the transform, the 8-bit rounding).
struct DisplayInput {
    celwater::io::ColorManager color;
    celwater::Image shot;
};

std::shared_ptr<DisplayInput> displayInput(const std::string& jobFile, const Options& options) {
    nlohmann::json doc = job::readJobFile(options.jobsDir / jobFile);
    job::applyOverride(doc, "output.render_resolution=[1920,1080]");
    job::Job parsed = job::parseJob(std::move(doc));
    auto plugin = job::loadEffect(parsed.effect, job::pluginSearchPath("", celwater::io::installedPluginDir()));
    job::checkParams(parsed, plugin->paramsSchema());
    auto in = std::make_shared<DisplayInput>();
    const celwater::io::ColorManager& cm = in->color;
    EffectContext context = job::effectContext(
        parsed, cm.workingSpace(), [&cm](const glm::vec3& c) { return cm.srgbToWorking(c); });
    {
        auto effect = plugin->create(context);
        celwater::FrameData data;
        effect->evaluateInto(parsed.frameList().front(), data);
        effect->render(data, {parsed.output.renderWidth, parsed.output.renderHeight});
        in->shot = std::move(data.render);
    }
    // Built on first use: bake the preview's LUT outside the timing.
    celwater::Image one(1, 1, {"R", "G", "B"}, 0.18f);
    in->color.toDisplayPreview(one);
    return in;
}

void runDisplay(benchmark::State& state, const DisplayInput& in, int what) {
    const tbb::global_control oneCore(tbb::global_control::max_allowed_parallelism, 1);
    celwater::Image work = in.shot;
    for (auto _ : state) {
        if (what == 2) {
            auto bytes = celwater::io::previewPixels(in.shot, in.color);
            benchmark::DoNotOptimize(bytes.data());
        } else {
            state.PauseTiming();
            work.pixels = in.shot.pixels;
            state.ResumeTiming();
            if (what == 0) in.color.toDisplay(work);
            else in.color.toDisplayPreview(work);
            benchmark::DoNotOptimize(work.pixels.data());
        }
        benchmark::ClobberMemory();
    }
    state.counters["ns_per_pixel"] = benchmark::Counter(
        static_cast<double>(in.shot.width) * in.shot.height * static_cast<double>(state.iterations()),
        benchmark::Counter::kIsRate | benchmark::Counter::kInvert);
}

void registerDisplayCases(const Options& options, bool& badJob) {
    const char* const kinds[] = {"display_exact", "display_preview", "preview_pixels"};
    for (const char* effect : {"caustics", "ocean"}) {
        bool any = false;
        for (const char* k : kinds)
            any = any || selected(Case{std::string(k) + "/" + effect + "_1920x1080", "", {}, false}, options);
        if (!any) continue;
        std::shared_ptr<DisplayInput> in;
        try {
            in = displayInput(std::string(effect) + ".json", options);
        } catch (const std::exception& e) {
            std::fprintf(stderr, "celwater_bench: skipping the display cases of %s: %s\n", effect, e.what());
            badJob = badJob || dynamic_cast<const job::JobError*>(&e) != nullptr;
            continue;
        }
        for (int what = 0; what < 3; ++what) {
            const std::string name = std::string(kinds[what]) + "/" + effect + "_1920x1080";
            if (!selected(Case{name, "", {}, false}, options)) continue;
            benchmark::RegisterBenchmark(name.c_str(), [in, what](benchmark::State& s) {
                runDisplay(s, *in, what);
            })->Iterations(what == 0 ? 3 : 20)->Unit(benchmark::kMillisecond)->UseRealTime();
        }
    }
}

}  // namespace

int main(int argc, char** argv) {
    const Options options = parseOptions(argc, argv);
    std::unique_ptr<tbb::global_control> threads;
    if (options.threads > 0)
        threads = std::make_unique<tbb::global_control>(
            tbb::global_control::max_allowed_parallelism, std::size_t(options.threads));
    benchmark::Initialize(&argc, argv);
    if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 2;
    benchmark::AddCustomContext("celwater_frames_per_run", std::to_string(options.frames));
    benchmark::AddCustomContext("hardware_threads",
                                std::to_string(std::thread::hardware_concurrency()));

    bool badJob = false;
    for (const Case& c : allCases()) {
        if (!selected(c, options)) continue;
        std::shared_ptr<Prepared> loaded;
        try {
            loaded = std::make_shared<Prepared>(prepare(c, options));
        } catch (const job::PluginError& e) {
            std::fprintf(stderr, "celwater_bench: skipping %s: effect not available: %s\n",
                         c.name.c_str(), e.what());
            continue;
        } catch (const job::JobError& e) {
            const bool missingFile = !std::filesystem::exists(options.jobsDir / c.jobFile);
            std::fprintf(stderr, "celwater_bench: %s %s:\n", missingFile ? "skipping" : "error in",
                         c.name.c_str());
            for (const auto& line : e.problems()) std::fprintf(stderr, "  %s\n", line.c_str());
            badJob = badJob || !missingFile;
            continue;
        }
        benchmark::RegisterBenchmark(c.name.c_str(),
                                     [c, loaded](benchmark::State& s) { runCase(s, c, *loaded); })
            ->Iterations(options.frames)
            ->Unit(benchmark::kMillisecond)
            ->UseRealTime();
    }
    for (bool simd : {false, true})
        for (int grid : {256, 1024}) {
            const std::string name =
                std::string(simd ? "ocean_fft_simd/grid:" : "ocean_fft/grid:") + std::to_string(grid);
            if (!options.only.empty() && !selected(Case{name, "", {}, false}, options)) continue;
            const int frames = options.frames;
            benchmark::RegisterBenchmark(name.c_str(), [grid, frames, simd](benchmark::State& s) {
                runOceanFft(s, grid, frames, simd);
            })->Iterations(options.frames)->Unit(benchmark::kMillisecond)->UseRealTime();
        }
    registerDisplayCases(options, badJob);
    benchmark::RunSpecifiedBenchmarks();
    benchmark::Shutdown();
    current().prepared.reset();
    return badJob ? 1 : 0;
}
