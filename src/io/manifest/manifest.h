// celwater — manifest.json: what a run wrote (job identity, frames, every file with its size and
// content hash). It is the record of completed frames that `--resume` trusts: a frame is skipped
// only if every file listed for it still exists with the recorded size and hash.
#ifndef CELWATER_IO_MANIFEST_MANIFEST_H
#define CELWATER_IO_MANIFEST_MANIFEST_H

#include <cstdint>
#include <filesystem>
#include <map>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

namespace celwater::io {

struct FileRecord {
    std::uint64_t size = 0;
    std::string hash;  ///< XXH3-128 of the content, hex
};

/// Size and hash of a file on disk. Throws std::runtime_error if it cannot be read.
FileRecord recordFile(const std::filesystem::path& path);

class Manifest {
public:
    Manifest(std::filesystem::path outDir, std::string jobName, std::string effect,
             std::string jobHash, std::string version);

    /// Loads OUT/manifest.json if it exists and belongs to the same job (same hash); entries of
    /// another job are ignored. Returns whether a matching manifest was found.
    bool loadExisting();

    /// Whether frame `frame` is recorded and all its files are on disk unchanged.
    bool frameComplete(int frame) const;

    /// Records a finished frame and its files (paths relative to the output folder), hashing
    /// them, then rewrites manifest.json atomically. Thread-safe.
    void addFrame(int frame, const std::vector<std::string>& files);
    /// Records files that belong to the whole job (USD wiring layers), then rewrites. Thread-safe.
    void addJobFiles(const std::vector<std::string>& files);

    /// Total bytes of all recorded files.
    std::uint64_t totalBytes() const;
    std::size_t fileCount() const;

    /// Writes manifest.json atomically. Byte-identical for identical content, whatever the
    /// order in which frames were added.
    void save() const;

private:
    void saveLocked() const;

    std::filesystem::path mOut;
    std::string mJobName, mEffect, mJobHash, mVersion;
    std::map<int, std::vector<std::string>> mFrameFiles;
    std::vector<std::string> mJobFiles;
    std::map<std::string, FileRecord> mFiles;
    mutable std::mutex mMutex;
};

}  // namespace celwater::io

#endif
