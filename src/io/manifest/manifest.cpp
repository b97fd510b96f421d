#include "io/manifest/manifest.h"

#include "io/atomic_file.h"

#include <nlohmann/json.hpp>
#include <xxhash.h>

#include <fmt/format.h>

#include <algorithm>
#include <fstream>
#include <set>
#include <stdexcept>
#include <vector>

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

namespace celwater::io {

namespace fs = std::filesystem;
using nlohmann::json;

FileRecord recordFile(const fs::path& path) {
    std::ifstream in(path, std::ios::binary);
    if (!in) throw std::runtime_error("cannot read " + path.string());
    XXH3_state_t* state = XXH3_createState();
    XXH3_128bits_reset(state);
    std::vector<char> buffer(1 << 20);
    FileRecord rec;
    while (in) {
        in.read(buffer.data(), static_cast<std::streamsize>(buffer.size()));
        std::streamsize n = in.gcount();
        if (n <= 0) break;
        XXH3_128bits_update(state, buffer.data(), static_cast<std::size_t>(n));
        rec.size += static_cast<std::uint64_t>(n);
    }
    XXH128_hash_t h = XXH3_128bits_digest(state);
    XXH3_freeState(state);
    rec.hash = fmt::format("{:016x}{:016x}", h.high64, h.low64);
    return rec;
}

Manifest::Manifest(fs::path outDir, std::string jobName, std::string effect, std::string jobHash,
                   std::string version)
    : mOut(std::move(outDir)), mJobName(std::move(jobName)), mEffect(std::move(effect)),
      mJobHash(std::move(jobHash)), mVersion(std::move(version)) {}

namespace {

struct OnDisk {
    std::map<int, std::vector<std::string>> frameFiles;
    std::vector<std::string> jobFiles;
    std::map<std::string, FileRecord> files;
};

/// Reads OUT/manifest.json if it belongs to the job `hash`; a damaged one counts as none.
std::optional<OnDisk> readManifest(const fs::path& file, const std::string& hash) {
    std::ifstream in(file);
    if (!in) return std::nullopt;
    try {
        json doc = json::parse(in);
        if (doc.at("job").at("hash").get<std::string>() != hash) return std::nullopt;
        OnDisk d;
        for (auto& [path, rec] : doc.at("files").items())
            d.files[path] = FileRecord{rec.at("size").get<std::uint64_t>(), rec.at("xxh3").get<std::string>()};
        for (auto& [frame, files] : doc.at("frame_files").items())
            d.frameFiles[std::stoi(frame)] = files.get<std::vector<std::string>>();
        d.jobFiles = doc.value("job_files", std::vector<std::string>{});
        return d;
    } catch (const std::exception&) {
        return std::nullopt;
    }
}

/// An exclusive advisory lock on OUT/.manifest.lock: farm tasks rendering chunks of one job into
/// one folder each merge their frames into the same manifest.
class ManifestLock {
public:
    explicit ManifestLock(const fs::path& dir) {
        mFd = ::open((dir / ".manifest.lock").c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
        if (mFd >= 0) ::flock(mFd, LOCK_EX);
    }
    ~ManifestLock() {
        if (mFd >= 0) {
            ::flock(mFd, LOCK_UN);
            ::close(mFd);
        }
    }

private:
    int mFd = -1;
};

}  // namespace

bool Manifest::loadExisting() {
    std::lock_guard<std::mutex> lock(mMutex);
    auto disk = readManifest(mOut / "manifest.json", mJobHash);
    if (!disk) return false;
    mFiles = std::move(disk->files);
    mFrameFiles = std::move(disk->frameFiles);
    mJobFiles = std::move(disk->jobFiles);
    return true;
}

bool Manifest::frameComplete(int frame) const {
    std::vector<std::pair<std::string, FileRecord>> expected;
    {
        std::lock_guard<std::mutex> lock(mMutex);
        auto it = mFrameFiles.find(frame);
        if (it == mFrameFiles.end()) return false;
        for (const auto& f : it->second) {
            auto rec = mFiles.find(f);
            if (rec == mFiles.end()) return false;
            expected.emplace_back(f, rec->second);
        }
    }
    for (const auto& [path, rec] : expected) {
        std::error_code ec;
        fs::path full = mOut / path;
        if (!fs::exists(full, ec) || fs::file_size(full, ec) != rec.size) return false;
        try {
            if (recordFile(full).hash != rec.hash) return false;
        } catch (const std::exception&) {
            return false;
        }
    }
    return true;
}

void Manifest::addFrame(int frame, const std::vector<std::string>& files) {
    std::vector<std::pair<std::string, FileRecord>> records;
    for (const auto& f : files) records.emplace_back(f, recordFile(mOut / f));
    std::lock_guard<std::mutex> lock(mMutex);
    for (auto& [f, rec] : records) mFiles[f] = rec;
    std::vector<std::string> sorted = files;
    std::sort(sorted.begin(), sorted.end());
    mFrameFiles[frame] = sorted;
    saveLocked();
}

void Manifest::addJobFiles(const std::vector<std::string>& files) {
    std::vector<std::pair<std::string, FileRecord>> records;
    for (const auto& f : files) records.emplace_back(f, recordFile(mOut / f));
    std::lock_guard<std::mutex> lock(mMutex);
    for (auto& [f, rec] : records) {
        mFiles[f] = rec;
        if (std::find(mJobFiles.begin(), mJobFiles.end(), f) == mJobFiles.end()) mJobFiles.push_back(f);
    }
    std::sort(mJobFiles.begin(), mJobFiles.end());
    saveLocked();
}

std::uint64_t Manifest::totalBytes() const {
    std::lock_guard<std::mutex> lock(mMutex);
    std::uint64_t total = 0;
    for (const auto& [f, rec] : mFiles) total += rec.size;
    return total;
}

std::size_t Manifest::fileCount() const {
    std::lock_guard<std::mutex> lock(mMutex);
    return mFiles.size();
}

void Manifest::save() const {
    std::lock_guard<std::mutex> lock(mMutex);
    saveLocked();
}

void Manifest::saveLocked() const {
    // Merge what other processes recorded meanwhile (other frames of the same job), then write.
    ManifestLock fileLock(mOut);
    auto frameFiles = mFrameFiles;
    auto files = mFiles;
    auto jobFiles = mJobFiles;
    if (auto disk = readManifest(mOut / "manifest.json", mJobHash)) {
        for (auto& [frame, list] : disk->frameFiles)
            if (!frameFiles.count(frame)) {
                for (const auto& f : list)
                    if (disk->files.count(f) && !files.count(f)) files[f] = disk->files[f];
                frameFiles[frame] = list;
            }
        for (const auto& f : disk->jobFiles)
            if (std::find(jobFiles.begin(), jobFiles.end(), f) == jobFiles.end() && disk->files.count(f)) {
                jobFiles.push_back(f);
                if (!files.count(f)) files[f] = disk->files[f];
            }
        std::sort(jobFiles.begin(), jobFiles.end());
    }
    json doc;
    doc["celwater_version"] = mVersion;
    doc["job"] = {{"name", mJobName}, {"effect", mEffect}, {"hash", mJobHash}};
    json frames = json::array();
    json frameMap = json::object();
    for (const auto& [frame, list] : frameFiles) {
        frames.push_back(frame);
        frameMap[std::to_string(frame)] = list;
    }
    doc["frames"] = frames;
    doc["frame_files"] = frameMap;
    doc["job_files"] = jobFiles;
    json fileMap = json::object();
    for (const auto& [path, rec] : files) fileMap[path] = {{"size", rec.size}, {"xxh3", rec.hash}};
    doc["files"] = fileMap;
    writeFileAtomic(mOut / "manifest.json", doc.dump(2) + "\n");
}

}  // namespace celwater::io
