// celwater — the subcommands. main.cpp parses arguments; these do the work and return exit codes:
// 0 success, 1 a failure while rendering, 2 bad input (nothing written), 130 interrupted.
#ifndef CELWATER_CLI_COMMANDS_H
#define CELWATER_CLI_COMMANDS_H

#include "cli/progress.h"
#include "pipeline/prepare.h"

#include <optional>
#include <string>
#include <vector>

namespace celwater::cli {

constexpr int kExitOk = 0;
constexpr int kExitFailure = 1;
constexpr int kExitBadInput = 2;
constexpr int kExitInterrupted = 130;

struct CommonOptions {
    std::string jobFile;
    std::vector<std::string> overrides;  ///< --set KEY=VALUE, in order
    std::string ocioConfig;              ///< --ocio-config, else $OCIO, else the built-in config
    Verbosity verbosity = Verbosity::Normal;
};

struct RenderOptions {
    CommonOptions common;
    std::string outDir;     ///< --out; default ./out/<job name>
    std::string frames;     ///< --frames; default the job's range
    int threads = 0;        ///< 0 = all cores
    bool resume = false;
    std::string usdMode;    ///< "" = the job's output.usd_mode
};

struct FarmOptions {
    CommonOptions common;
    std::string outDir;    ///< --out: the folder every task writes into
    int chunk = 0;         ///< --chunk: frames per task
    std::string frames;    ///< --frames; default the job's range
    std::string celwater;  ///< --celwater: the binary the template runs; default this one
    bool finish = false;   ///< --finish: the template's last step instead of the template
};

struct ShipBOptions {
    std::string asset;    ///< the ship's USD file
    double height = 0.0;  ///< --height: the water plane in the asset's space, meters
    int points = 16;      ///< --points: control points of ShipB
};

/// Renders through pipeline::render, with progress on stderr.
int runRender(const RenderOptions& options);
/// Prints the waterline of a ship asset as the wake's shipb.points (JSON).
int runShipB(const ShipBOptions& options);
/// Prints the job's Open Job Description template, or (--finish) checks every frame and
/// writes what spans the job.
int runFarm(const FarmOptions& options);

struct ValidateOptions {
    CommonOptions common;
    bool estimate = false;  ///< --estimate: render one frame into a private folder and measure it
    std::string frames;     ///< --frames (with --estimate); default the job's range
    int chunk = 0;          ///< --chunk (with --estimate); 0 = suggest one from the measured frame
};

/// Checks the job; with `estimate`, also says how many frames, tasks and bytes to expect.
int runValidate(const ValidateOptions& options);
int runEffects(const std::optional<std::string>& name, Verbosity verbosity);

/// Prints `celwater: error: <line>` for each line to stderr.
void printErrors(const std::vector<std::string>& lines, const std::string& context = "");
/// Prints bad input: the job's problems naming `jobFile`, an ArgumentError's without it.
void printBadInput(const job::JobError& error, const std::string& jobFile);

/// pipeline::prepareJob of the command's job file: on bad input its problems are printed
/// (naming the job file) and the answer is empty, for the command to return kExitBadInput.
std::optional<pipeline::PreparedJob> prepareOrReport(const CommonOptions& common);

}  // namespace celwater::cli

#endif
