// celwater — what a render wrote, per frame and for the whole job.
//
// Each frame's task writes the frame's own record, `OUT/.frames/<frame>.json` (job hash, its
// files with size and content hash, the USD small samples), atomically, after the frame's
// files: the record is the frame's commit point, and no two tasks ever write the same record.
// `manifest.json` (job hash, frame list, every file with size and hash) is written by the step
// that completes the job, which merges the records into it and then removes them; no task
// rewrites a shared file while frames are rendered, so a task's cost does not grow with the job
// and no task waits for another. `--resume` trusts a frame only if every file of its record (or
// of its manifest.json entry) is on disk unchanged.
#ifndef CELWATER_IO_MANIFEST_MANIFEST_H
#define CELWATER_IO_MANIFEST_MANIFEST_H

#include "io/paths.h"

#include <chrono>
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
    bool operator==(const FileRecord& o) const { return size == o.size && hash == o.hash; }
};

/// Size and hash of a file on disk. Throws std::runtime_error if it cannot be read.
FileRecord recordFile(const std::filesystem::path& path);

/// What one frame wrote.
struct FrameRecord {
    std::map<std::string, FileRecord> files;  ///< relative to the output folder
    std::string samples;                       ///< USD small samples, JSON text ("" = none)
};

/// An exclusive advisory lock on OUT/.manifest.lock, for the steps that write manifest.json.
/// Released by the kernel when its holder dies, so a killed task never blocks the others.
class OutputLock {
public:
    /// Waits at most `timeout` for the lock; locked() says whether it was had.
    OutputLock(const std::filesystem::path& outDir, std::chrono::milliseconds timeout);
    ~OutputLock();
    OutputLock(const OutputLock&) = delete;
    OutputLock& operator=(const OutputLock&) = delete;
    bool locked() const { return mLocked; }

private:
    int mFd = -1;
    bool mLocked = false;
};

class Manifest {
public:
    Manifest(OutputPaths paths, std::string effect, std::string jobHash, std::string version);

    /// Reads what is known of `frames` (for --resume): their records, and manifest.json for
    /// frames without one. Entries of another job (another hash) are ignored. O(frames) when
    /// every frame has a record or none has a manifest entry.
    void loadFrames(const std::vector<int>& frames);
    /// Reads manifest.json and every record (the step that completes the job).
    void loadAll();

    /// Whether `frame` is recorded and all its files are on disk unchanged (hashing them).
    bool frameComplete(int frame) const;
    /// Whether `frame` is recorded (files not checked).
    bool hasFrame(int frame) const;
    const FrameRecord* frame(int frame) const;
    /// Frames of `frames` with no record.
    std::vector<int> missing(const std::vector<int>& frames) const;
    /// Files of `frames` and of the job that are absent, of another size or another hash, as
    /// "path (frame F)" / "path (job)"; hashed in parallel.
    std::vector<std::string> verify(const std::vector<int>& frames) const;

    /// Records a finished frame: hashes its files and writes its record atomically. Thread-safe.
    void addFrame(int frame, const std::vector<std::string>& files, const std::string& samples);
    /// Records files that belong to the whole job (USD layers that span the frames). Thread-safe.
    void addJobFiles(const std::vector<std::string>& files);
    /// The job files recorded (manifest.json's `job_files`), with their records.
    const std::map<std::string, FileRecord>& jobFiles() const { return mJobFiles; }

    /// Writes manifest.json atomically from what is loaded and added. Byte-identical for
    /// identical content, whatever the order frames were added in. Callers hold OutputLock.
    void save() const;
    /// save() if the time since the last save is at least ten times what that save took: a
    /// long single-process run keeps a current manifest.json at a bounded (<= 10%) cost.
    void checkpoint();
    /// Removes the records of the frames now in manifest.json (after save()), and the records
    /// folder if it is empty.
    void removeRecords() const;
    /// Frames that have a record on disk (one directory listing: no file is read).
    std::vector<int> recordedFramesOnDisk() const;

    std::uint64_t totalBytes() const;
    std::size_t fileCount() const;
    std::size_t frameCount() const;

private:
    std::optional<FrameRecord> readRecord(int frame) const;
    void readManifestJson(const std::vector<int>* only);
    void saveLocked() const;

    OutputPaths mPaths;
    std::string mEffect, mJobHash, mVersion;
    std::map<int, FrameRecord> mFrames;
    std::map<std::string, FileRecord> mJobFiles;
    std::chrono::steady_clock::time_point mLastSave{};
    std::chrono::steady_clock::duration mLastSaveTook{};
    bool mSaved = false;
    mutable std::mutex mMutex;
};

}  // namespace celwater::io

#endif
