// celwater — progress for people and for farm logs: a bar that redraws in place on a terminal,
// plain lines otherwise (one per finished frame), nothing with -q.
#ifndef CELWATER_CLI_PROGRESS_H
#define CELWATER_CLI_PROGRESS_H

#include <chrono>
#include <cstdint>
#include <mutex>
#include <string>

namespace celwater::cli {

enum class Verbosity { Quiet, Normal, Verbose };

class Progress {
public:
    Progress(Verbosity verbosity, bool terminal);
    void start(std::size_t total, const std::string& what);
    /// A frame finished (or was skipped by --resume).
    void frameDone(int frame, std::size_t files, std::uint64_t bytes, bool skipped, double seconds);
    void note(const std::string& line);  ///< shown with -v only
    void finish();
    double elapsed() const;

private:
    void drawBar();

    Verbosity mVerbosity;
    bool mTerminal;
    std::size_t mTotal = 0;
    std::size_t mDone = 0;
    std::string mWhat;
    std::chrono::steady_clock::time_point mStart;
    std::mutex mMutex;
};

/// "12.3 MB" style.
std::string humanBytes(std::uint64_t bytes);

}  // namespace celwater::cli

#endif
