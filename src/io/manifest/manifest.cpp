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

bool Manifest::loadExisting() {
    std::ifstream in(mOut / "manifest.json");
    if (!in) return false;
    json doc;
    try {
        doc = json::parse(in);
        if (doc.at("job").at("hash").get<std::string>() != mJobHash) return false;
        std::lock_guard<std::mutex> lock(mMutex);
        for (auto& [path, rec] : doc.at("files").items())
            mFiles[path] = FileRecord{rec.at("size").get<std::uint64_t>(), rec.at("xxh3").get<std::string>()};
        for (auto& [frame, files] : doc.at("frame_files").items())
            mFrameFiles[std::stoi(frame)] = files.get<std::vector<std::string>>();
    } catch (const std::exception&) {
        // A damaged manifest is as good as none: every frame is rendered again.
        std::lock_guard<std::mutex> lock(mMutex);
        mFiles.clear();
        mFrameFiles.clear();
        return false;
    }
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
    json doc;
    doc["celwater_version"] = mVersion;
    doc["job"] = {{"name", mJobName}, {"effect", mEffect}, {"hash", mJobHash}};
    json frames = json::array();
    json frameFiles = json::object();
    for (const auto& [frame, files] : mFrameFiles) {
        frames.push_back(frame);
        frameFiles[std::to_string(frame)] = files;
    }
    doc["frames"] = frames;
    doc["frame_files"] = frameFiles;
    doc["job_files"] = mJobFiles;
    json files = json::object();
    for (const auto& [path, rec] : mFiles) files[path] = {{"size", rec.size}, {"xxh3", rec.hash}};
    doc["files"] = files;
    writeFileAtomic(mOut / "manifest.json", doc.dump(2) + "\n");
}

}  // namespace celwater::io
