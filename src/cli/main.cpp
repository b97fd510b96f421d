// celwater — command line. Parses arguments only; the work is in commands.h.
#include "cli/commands.h"

#include <CLI/CLI.hpp>

#include "core/framespec/framespec.h"
#include "job/job.h"
#include "job/schema_check.h"

#include <algorithm>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <iostream>
#include <string>
#include <vector>

#ifndef CELWATER_VERSION
#define CELWATER_VERSION "0.0.0"
#endif

int main(int argc, char** argv) {
    using namespace celwater::cli;
    CLI::App app{"celwater " CELWATER_VERSION
                 " - procedural cel-look water (caustics, wake, longshore) as USD, EXR and VDB caches"};
    app.set_version_flag("--version", std::string("celwater ") + CELWATER_VERSION);
    app.require_subcommand(1);
    app.footer("Exit codes: 0 ok, 1 failed while rendering, 2 bad input (nothing written), 130 interrupted.\n"
               "Examples:\n"
               "  celwater render examples/ocean.json --out out/ocean\n"
               "  celwater render shot.json --frames 1001-1050 --usd-mode clips --set params.grid=512\n"
               "  celwater effects ocean");

    bool verbose = false, quiet = false;
    auto addCommon = [&](CLI::App* cmd, CommonOptions& o) {
        cmd->add_option("JOB", o.jobFile, "Job file (JSON)")->required();
        cmd->add_option("--set", o.overrides,
                        "Override one job value by its dotted path, read as JSON else as a string "
                        "(--set params.grid=512 --set output.compression=zip); repeatable")
            ->type_name("KEY=VALUE")
            ->take_all();
        cmd->add_option("--ocio-config", o.ocioConfig, "OCIO config file (default: $OCIO, else built in)")
            ->type_name("FILE");
        cmd->add_flag("-v,--verbose", verbose, "More detail");
        cmd->add_flag("-q,--quiet", quiet, "Errors only");
    };

    RenderOptions render;
    CLI::App* renderCmd = app.add_subcommand("render", "Render a job: write its USD, EXR, VDB and preview files");
    addCommon(renderCmd, render.common);
    renderCmd->add_option("--out", render.outDir, "Output folder (default: out/<job name>)")->type_name("DIR");
    renderCmd->add_option("--frames", render.frames,
                          "Frames to render, oiiotool style: 1001-1100, 1-10x2, 1-10y2, 1,5,9 "
                          "(default: the job's range)")
        ->type_name("SPEC");
    renderCmd->add_option("--threads", render.threads, "Worker threads (0 = all cores)")
        ->check(CLI::Range(0, 1024));
    renderCmd->add_flag("--resume", render.resume, "Skip frames whose files match the manifest");
    renderCmd->add_option("--usd-mode", render.usdMode,
                          "single: one .usdc with all samples; clips: one value clip per frame")
        ->check(CLI::IsMember({"single", "clips"}));

    ValidateOptions validate;
    CLI::App* validateCmd = app.add_subcommand(
        "validate", "Check a job file (and its effect's params); write nothing. --estimate: also the frames, "
                    "tasks and bytes to expect, from one frame rendered into a temporary folder");
    addCommon(validateCmd, validate.common);
    CLI::Option* estimateFlag = validateCmd->add_flag(
        "--estimate", validate.estimate,
        "Render the first frame (of --frames) into a temporary folder, removed afterwards, and say how many "
        "frames, farm tasks and bytes the job makes");
    validateCmd->add_option("--frames", validate.frames, "Frames to estimate (default: the job's range)")
        ->type_name("SPEC")
        ->needs(estimateFlag);
    validateCmd->add_option("--chunk", validate.chunk,
                            "Frames per farm task, as celwater farm --chunk (default: suggested from the frame)")
        ->check(CLI::Range(1, 10000000))
        ->needs(estimateFlag);

    std::string effectName;
    CLI::App* effectsCmd = app.add_subcommand("effects", "List the effects, or print one effect's parameters");
    effectsCmd->add_option("NAME", effectName, "Effect to describe");
    effectsCmd->add_flag("-v,--verbose", verbose, "Also show where each effect was found");

    ShipBOptions shipb;
    CLI::App* shipbCmd = app.add_subcommand(
        "shipb", "Print a ship asset's waterline as the wake's shipb.points (JSON), sliced with the water plane");
    shipbCmd->add_option("ASSET", shipb.asset, "The ship's USD file (x forward, y up)")->required();
    shipbCmd->add_option("--height", shipb.height, "Height of the water plane in the asset, meters")
        ->check(CLI::Range(-1e5, 1e5));
    shipbCmd->add_option("--points", shipb.points, "Control points of ShipB")->check(CLI::Range(3, 4096));

    FarmOptions farm;
    CLI::App* farmCmd = app.add_subcommand(
        "farm", "Print the job as an Open Job Description template (Deadline Cloud, openjd-cli); "
                "--finish: its last step (check every frame, write the stage and manifest)");
    addCommon(farmCmd, farm.common);
    farmCmd->add_option("--out", farm.outDir, "The output folder every task writes into")->type_name("DIR")->required();
    farmCmd->add_option("--chunk", farm.chunk, "Frames per task")->check(CLI::Range(1, 10000000));
    farmCmd->add_option("--frames", farm.frames, "Frames to render (default: the job's range)")->type_name("SPEC");
    farmCmd->add_option("--celwater", farm.celwater, "The celwater binary the tasks run (default: this one)")
        ->type_name("PATH");
    farmCmd->add_flag("--finish", farm.finish,
                      "Check that every frame is there and whole, then write the stage and manifest.json");

    // CLI11 reports an unknown first word as "A subcommand is required"; name it instead. The
    // list comes from the subcommands defined above, so a new command cannot be forgotten here.
    std::vector<std::string> commands;
    for (const CLI::App* sub : app.get_subcommands([](CLI::App*) { return true; })) commands.push_back(sub->get_name());
    std::string commandList;
    for (std::size_t i = 0; i < commands.size(); ++i)
        commandList += (i == 0 ? "" : (i + 1 == commands.size() ? " or " : ", ")) + commands[i];
    if (argc > 1 && argv[1][0] != '-') {
        const std::string word = argv[1];
        if (std::find(commands.begin(), commands.end(), word) == commands.end()) {
            std::string guess = celwater::job::closestMatch(word, commands);
            std::fprintf(stderr, "celwater: error: unknown command '%s': expected %s%s\n",
                         celwater::job::printableText(word, 60).c_str(), commandList.c_str(),
                         guess.empty() ? "" : (" (did you mean '" + guess + "'?)").c_str());
            std::fprintf(stderr, "Run with --help for more information.\n");
            return kExitBadInput;
        }
    }
    if (argc > 1 && argv[1][0] == '-') {
        const std::string word = argv[1];
        if (word != "-h" && word != "--help" && word != "--version") {
            std::fprintf(stderr, "celwater: error: unknown option '%s': expected a command (%s), --help or "
                         "--version first\n", celwater::job::printableText(word, 60).c_str(), commandList.c_str());
            std::fprintf(stderr, "Run with --help for more information.\n");
            return kExitBadInput;
        }
    }
    try {
        app.parse(argc, argv);
    } catch (const CLI::ParseError& e) {
        if (e.get_exit_code() == 0) return app.exit(e);  // --help, --version
        std::fprintf(stderr, "celwater: error: %s\n", celwater::job::printableText(e.what(), 2000).c_str());
        std::fprintf(stderr, "Run with --help for more information.\n");
        return kExitBadInput;
    }
    if (*renderCmd && !render.frames.empty()) {
        // A spec can be grammatical and still select nothing ("7-7y2"): that renders no frame.
        try {
            if (celwater::parseFrameSpec(render.frames).empty()) {
                std::fprintf(stderr, "celwater: error: --frames %s: expected a spec that selects at least one frame, found none\n",
                             celwater::job::printableText(render.frames).c_str());
                return kExitBadInput;
            }
        } catch (const celwater::FrameSpecError&) {
            // reported by the render command, with the job's frames
        }
    }
    if (*renderCmd && !render.outDir.empty()) {
        // --out must be a folder or become one: neither it nor a parent may be a file.
        namespace fs = std::filesystem;
        std::error_code ec;
        for (const fs::path& part : fs::path(render.outDir)) {
            if (part.native().size() > celwater::job::kMaxFileNameBytes) {
                std::fprintf(stderr, "celwater: error: --out: expected folder names of at most %zu bytes, found one of %zu (%s)\n",
                             celwater::job::kMaxFileNameBytes, part.native().size(),
                             celwater::job::printableText(part.native(), 40).c_str());
                return kExitBadInput;
            }
        }
        for (fs::path p = fs::path(render.outDir); !p.empty(); p = p.parent_path()) {
            const fs::file_status st = fs::status(p, ec);
            if (fs::exists(st)) {
                if (!fs::is_directory(st)) {
                    std::fprintf(stderr, "celwater: error: --out %s: expected a folder, found a file%s\n",
                                 celwater::job::printableText(render.outDir).c_str(),
                                 p == fs::path(render.outDir) ? "" : (" (" + celwater::job::printableText(p.string()) + ")").c_str());
                    return kExitBadInput;
                }
                break;
            }
            if (p == p.parent_path()) break;
        }
    }
    const Verbosity verbosity = quiet ? Verbosity::Quiet : (verbose ? Verbosity::Verbose : Verbosity::Normal);
    render.common.verbosity = verbosity;
    validate.common.verbosity = verbosity;
    try {
        if (*renderCmd) return runRender(render);
        if (*validateCmd) return runValidate(validate);
        if (*farmCmd) {
            farm.common.verbosity = verbosity;
            if (!farm.finish && farm.chunk < 1) {
                std::fprintf(stderr, "celwater: error: farm: expected --chunk N (frames per task) or --finish\n");
                return kExitBadInput;
            }
            return runFarm(farm);
        }
        if (*shipbCmd) return runShipB(shipb);
        if (*effectsCmd)
            return runEffects(effectName.empty() ? std::nullopt : std::optional<std::string>(effectName), verbosity);
    } catch (const std::exception& e) {
        std::fprintf(stderr, "celwater: error: %s\n", e.what());
        return kExitFailure;
    }
    return kExitBadInput;
}
