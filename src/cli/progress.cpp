#include "cli/progress.h"

#include <fmt/format.h>

#include <cstdio>

namespace celwater::cli {

Progress::Progress(Verbosity verbosity, bool terminal)
    : mVerbosity(verbosity), mTerminal(terminal), mStart(std::chrono::steady_clock::now()) {}

std::string humanBytes(std::uint64_t bytes) {
    const char* units[] = {"B", "KB", "MB", "GB", "TB"};
    double v = static_cast<double>(bytes);
    int u = 0;
    while (v >= 1000.0 && u < 4) {
        v /= 1000.0;
        ++u;
    }
    return u == 0 ? fmt::format("{} B", bytes) : fmt::format("{:.1f} {}", v, units[u]);
}

double Progress::elapsed() const {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - mStart).count();
}

void Progress::start(std::size_t total, const std::string& what) {
    std::lock_guard<std::mutex> lock(mMutex);
    mTotal = total;
    mDone = 0;
    mWhat = what;
    mStart = std::chrono::steady_clock::now();
    if (mVerbosity == Verbosity::Quiet) return;
    if (mTerminal)
        drawBar();
    else
        std::fprintf(stderr, "celwater: %s: %zu frames\n", what.c_str(), total);
}

void Progress::drawBar() {
    const int width = 30;
    int filled = mTotal ? static_cast<int>(width * mDone / mTotal) : width;
    std::string bar(static_cast<std::size_t>(filled), '#');
    bar.append(static_cast<std::size_t>(width - filled), '.');
    std::fprintf(stderr, "\r%s [%s] %zu/%zu frames  %.1f s ", mWhat.c_str(), bar.c_str(), mDone, mTotal, elapsed());
    std::fflush(stderr);
}

void Progress::frameDone(int frame, std::size_t files, std::uint64_t bytes, bool skipped, double seconds) {
    std::lock_guard<std::mutex> lock(mMutex);
    ++mDone;
    if (mVerbosity == Verbosity::Quiet) return;
    if (mTerminal) {
        drawBar();
        return;
    }
    if (skipped)
        std::fprintf(stderr, "celwater: frame %d skipped (complete in manifest) [%zu/%zu]\n", frame, mDone, mTotal);
    else
        std::fprintf(stderr, "celwater: frame %d done: %zu files, %s, %.2f s [%zu/%zu]\n", frame, files,
                     humanBytes(bytes).c_str(), seconds, mDone, mTotal);
}

void Progress::note(const std::string& line) {
    if (mVerbosity != Verbosity::Verbose) return;
    std::lock_guard<std::mutex> lock(mMutex);
    std::fprintf(stderr, "%scelwater: %s\n", mTerminal ? "\r" : "", line.c_str());
}

void Progress::finish() {
    std::lock_guard<std::mutex> lock(mMutex);
    if (mVerbosity != Verbosity::Quiet && mTerminal) std::fprintf(stderr, "\n");
}

}  // namespace celwater::cli
