// What every subcommand shares: error lines, the job prepared or its problems printed, and the
// stop signals.
#include "cli/commands.h"
#include "cli/stop.h"

#include <atomic>
#include <csignal>
#include <cstdio>

namespace celwater::cli {

namespace {
std::atomic<bool> gStopRequested{false};
extern "C" void onStopSignal(int) { gStopRequested.store(true); }
}  // namespace

void installStopSignals() {
    std::signal(SIGINT, onStopSignal);
    std::signal(SIGTERM, onStopSignal);
}

bool stopRequested() { return gStopRequested.load(); }

void printErrors(const std::vector<std::string>& lines, const std::string& context) {
    for (const auto& line : lines) {
        if (context.empty())
            std::fprintf(stderr, "celwater: error: %s\n", line.c_str());
        else
            std::fprintf(stderr, "celwater: error: %s: %s\n", context.c_str(), line.c_str());
    }
}

void printBadInput(const job::JobError& e, const std::string& jobFile) {
    printErrors(pipeline::badInputLines(e, jobFile));
}

std::optional<pipeline::PreparedJob> prepareOrReport(const CommonOptions& common) {
    try {
        return pipeline::prepareJob(pipeline::JobSource::fromFile(common.jobFile), common.overrides,
                                    common.ocioConfig);
    } catch (const job::JobError& e) {
        printBadInput(e, common.jobFile);
        return std::nullopt;
    }
}

}  // namespace celwater::cli
