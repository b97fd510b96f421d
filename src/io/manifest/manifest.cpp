#include "io/manifest/manifest.h"

#include "io/atomic_file.h"

#include <nlohmann/json.hpp>
#include <xxhash.h>

#include <fmt/format.h>

#include <tbb/parallel_for.h>

#include <algorithm>
#include <fstream>
#include <set>
#include <sstream>
#include <stdexcept>
#include <thread>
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

OutputLock::OutputLock(const fs::path& outDir, std::chrono::milliseconds timeout) {
    mFd = ::open((outDir / ".manifest.lock").c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
    if (mFd < 0) return;
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    for (;;) {
        if (::flock(mFd, LOCK_EX | LOCK_NB) == 0) {
            mLocked = true;
            return;
        }
        if (std::chrono::steady_clock::now() >= deadline) return;
        std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
}

OutputLock::~OutputLock() {
    if (mFd >= 0) {
        if (mLocked) ::flock(mFd, LOCK_UN);
        ::close(mFd);
    }
}

Manifest::Manifest(OutputPaths paths, std::string effect, std::string jobHash, std::string version)
    : mPaths(std::move(paths)), mEffect(std::move(effect)), mJobHash(std::move(jobHash)),
      mVersion(std::move(version)) {}

namespace {

json filesJson(const std::map<std::string, FileRecord>& files) {
    json j = json::object();
    for (const auto& [path, rec] : files) j[path] = {{"size", rec.size}, {"xxh3", rec.hash}};
    return j;
}

std::map<std::string, FileRecord> filesFrom(const json& j) {
    std::map<std::string, FileRecord> files;
    for (auto& [path, rec] : j.items())
        files[path] = FileRecord{rec.at("size").get<std::uint64_t>(), rec.at("xxh3").get<std::string>()};
    return files;
}

std::optional<std::string> readText(const fs::path& file) {
    std::ifstream in(file, std::ios::binary);
    if (!in) return std::nullopt;
    std::ostringstream s;
    s << in.rdbuf();
    return s.str();
}

}  // namespace

std::optional<FrameRecord> Manifest::readRecord(int frame) const {
    auto text = readText(mPaths.absolute(mPaths.record(frame)));
    if (!text) return std::nullopt;
    try {
        const json doc = json::parse(*text);
        if (doc.at("job").get<std::string>() != mJobHash || doc.at("frame").get<int>() != frame)
            return std::nullopt;
        FrameRecord r;
        r.files = filesFrom(doc.at("files"));
        if (!doc.at("usd").is_null()) r.samples = doc.at("usd").dump();
        return r;
    } catch (const std::exception&) {
        return std::nullopt;  // a damaged record counts as none: the frame is rendered again
    }
}

// manifest.json's entries (of this job) for `only` frames, or all; records already loaded win.
void Manifest::readManifestJson(const std::vector<int>* only) {
    auto text = readText(mPaths.absolute(mPaths.manifest()));
    if (!text) return;
    try {
        const json doc = json::parse(*text);
        if (doc.at("job").at("hash").get<std::string>() != mJobHash) return;
        const auto files = filesFrom(doc.at("files"));
        const json& samples = doc.value("usd_samples", json::object());
        std::set<int> wanted;
        if (only) wanted.insert(only->begin(), only->end());
        std::lock_guard<std::mutex> lock(mMutex);
        for (auto& [key, list] : doc.at("frame_files").items()) {
            const int frame = std::stoi(key);
            if ((only && !wanted.count(frame)) || mFrames.count(frame)) continue;
            FrameRecord r;
            for (const auto& f : list) {
                const std::string path = f.get<std::string>();
                if (files.count(path)) r.files[path] = files.at(path);
            }
            if (samples.contains(key)) r.samples = samples.at(key).dump();
            mFrames[frame] = std::move(r);
        }
        for (const auto& f : doc.value("job_files", std::vector<std::string>{}))
            if (files.count(f) && !mJobFiles.count(f)) mJobFiles[f] = files.at(f);
    } catch (const std::exception&) {
        // a damaged manifest.json counts as none
    }
}

void Manifest::loadFrames(const std::vector<int>& frames) {
    std::vector<int> without;
    for (int f : frames) {
        if (auto r = readRecord(f)) {
            std::lock_guard<std::mutex> lock(mMutex);
            mFrames[f] = std::move(*r);
        } else {
            without.push_back(f);
        }
    }
    if (!without.empty()) readManifestJson(&without);
}

std::vector<int> Manifest::recordedFramesOnDisk() const {
    std::vector<int> frames;
    std::error_code ec;
    for (fs::directory_iterator it(mPaths.absolute(mPaths.recordsDir()), ec), end; !ec && it != end;
         it.increment(ec)) {
        const std::string name = it->path().filename().string();
        if (name.size() < 6 || name.compare(name.size() - 5, 5, ".json") != 0 || name[0] == '.') continue;
        try {
            std::size_t used = 0;
            const std::string stem = name.substr(0, name.size() - 5);
            const int f = std::stoi(stem, &used);
            if (used == stem.size() && mPaths.frameToken(f) == stem) frames.push_back(f);
        } catch (const std::exception&) {
        }
    }
    std::sort(frames.begin(), frames.end());
    return frames;
}

void Manifest::loadAll() {
    const std::vector<int> recorded = recordedFramesOnDisk();
    std::vector<std::optional<FrameRecord>> records(recorded.size());
    tbb::parallel_for(std::size_t(0), recorded.size(), [&](std::size_t i) { records[i] = readRecord(recorded[i]); });
    {
        std::lock_guard<std::mutex> lock(mMutex);
        for (std::size_t i = 0; i < recorded.size(); ++i)
            if (records[i]) mFrames[recorded[i]] = std::move(*records[i]);
    }
    readManifestJson(nullptr);
}

bool Manifest::hasFrame(int frame) const {
    std::lock_guard<std::mutex> lock(mMutex);
    return mFrames.count(frame) > 0;
}

const FrameRecord* Manifest::frame(int frame) const {
    std::lock_guard<std::mutex> lock(mMutex);
    auto it = mFrames.find(frame);
    return it == mFrames.end() ? nullptr : &it->second;
}

namespace {
bool fileMatches(const fs::path& full, const FileRecord& rec) {
    std::error_code ec;
    if (!fs::is_regular_file(full, ec) || fs::file_size(full, ec) != rec.size || ec) return false;
    try {
        return recordFile(full).hash == rec.hash;
    } catch (const std::exception&) {
        return false;
    }
}
}  // namespace

bool Manifest::frameComplete(int frame) const {
    std::map<std::string, FileRecord> files;
    {
        std::lock_guard<std::mutex> lock(mMutex);
        auto it = mFrames.find(frame);
        if (it == mFrames.end()) return false;
        files = it->second.files;
    }
    for (const auto& [path, rec] : files)
        if (!fileMatches(mPaths.absolute(path), rec)) return false;
    return true;
}

std::vector<int> Manifest::missing(const std::vector<int>& frames) const {
    std::lock_guard<std::mutex> lock(mMutex);
    std::vector<int> out;
    for (int f : frames)
        if (!mFrames.count(f)) out.push_back(f);
    return out;
}

std::vector<std::string> Manifest::verify(const std::vector<int>& frames) const {
    struct Item {
        std::string path, owner;
        FileRecord rec;
    };
    std::vector<Item> items;
    {
        std::lock_guard<std::mutex> lock(mMutex);
        for (int f : frames) {
            auto it = mFrames.find(f);
            if (it == mFrames.end()) continue;
            for (const auto& [path, rec] : it->second.files)
                items.push_back({path, fmt::format("frame {}", f), rec});
        }
        for (const auto& [path, rec] : mJobFiles) items.push_back({path, "job", rec});
    }
    std::vector<char> bad(items.size(), 0);
    tbb::parallel_for(std::size_t(0), items.size(), [&](std::size_t i) {
        bad[i] = !fileMatches(mPaths.absolute(items[i].path), items[i].rec);
    });
    std::vector<std::string> out;
    for (std::size_t i = 0; i < items.size(); ++i)
        if (bad[i]) out.push_back(items[i].path + " (" + items[i].owner + ")");
    return out;
}

void Manifest::addFrame(int frame, const std::vector<std::string>& files, const std::string& samples) {
    FrameRecord r;
    for (const auto& f : files) r.files[f] = recordFile(mPaths.absolute(f));
    r.samples = samples;
    json doc;
    doc["job"] = mJobHash;
    doc["frame"] = frame;
    doc["files"] = filesJson(r.files);
    doc["usd"] = samples.empty() ? json(nullptr) : json::parse(samples);
    writeFileAtomic(mPaths.absolute(mPaths.record(frame)), doc.dump(1) + "\n");
    std::lock_guard<std::mutex> lock(mMutex);
    mFrames[frame] = std::move(r);
}

void Manifest::addJobFiles(const std::vector<std::string>& files) {
    std::vector<std::pair<std::string, FileRecord>> records;
    for (const auto& f : files) records.emplace_back(f, recordFile(mPaths.absolute(f)));
    std::lock_guard<std::mutex> lock(mMutex);
    for (auto& [f, rec] : records) mJobFiles[f] = rec;
}

std::uint64_t Manifest::totalBytes() const {
    std::lock_guard<std::mutex> lock(mMutex);
    std::uint64_t total = 0;
    std::set<std::string> seen;
    for (const auto& [frame, r] : mFrames)
        for (const auto& [f, rec] : r.files)
            if (seen.insert(f).second) total += rec.size;
    for (const auto& [f, rec] : mJobFiles)
        if (seen.insert(f).second) total += rec.size;
    return total;
}

std::size_t Manifest::fileCount() const {
    std::lock_guard<std::mutex> lock(mMutex);
    std::set<std::string> seen;
    for (const auto& [frame, r] : mFrames)
        for (const auto& [f, rec] : r.files) seen.insert(f);
    for (const auto& [f, rec] : mJobFiles) seen.insert(f);
    return seen.size();
}

std::size_t Manifest::frameCount() const {
    std::lock_guard<std::mutex> lock(mMutex);
    return mFrames.size();
}

void Manifest::save() const {
    std::lock_guard<std::mutex> lock(mMutex);
    saveLocked();
}

void Manifest::checkpoint() {
    const auto now = std::chrono::steady_clock::now();
    {
        std::lock_guard<std::mutex> lock(mMutex);
        if (mSaved && now - mLastSave < 10 * mLastSaveTook) return;
        mSaved = true;
        mLastSave = now;
        saveLocked();
        mLastSaveTook = std::chrono::steady_clock::now() - now;
    }
}

void Manifest::saveLocked() const {
    json doc;
    doc["celwater_version"] = mVersion;
    doc["job"] = {{"name", mPaths.jobName()}, {"effect", mEffect}, {"hash", mJobHash}};
    json frames = json::array();
    json frameMap = json::object();
    json samples = json::object();
    std::map<std::string, FileRecord> files = mJobFiles;
    for (const auto& [frame, r] : mFrames) {
        frames.push_back(frame);
        json list = json::array();
        for (const auto& [f, rec] : r.files) {
            list.push_back(f);
            files[f] = rec;
        }
        frameMap[std::to_string(frame)] = list;
        if (!r.samples.empty()) samples[std::to_string(frame)] = json::parse(r.samples);
    }
    doc["frames"] = frames;
    doc["frame_files"] = frameMap;
    json jobFiles = json::array();
    for (const auto& [f, rec] : mJobFiles) jobFiles.push_back(f);
    doc["job_files"] = jobFiles;
    doc["files"] = filesJson(files);
    doc["usd_samples"] = samples;
    writeFileAtomic(mPaths.absolute(mPaths.manifest()), doc.dump(2) + "\n");
}

void Manifest::removeRecords() const {
    // Only records whose content is what manifest.json now holds: one a task wrote meanwhile
    // (a frame rendered again) stays, for the next merge.
    std::error_code ec;
    for (int f : recordedFramesOnDisk()) {
        const auto disk = readRecord(f);
        bool merged = false;
        {
            std::lock_guard<std::mutex> lock(mMutex);
            auto it = mFrames.find(f);
            merged = disk && it != mFrames.end() && it->second.files == disk->files &&
                     it->second.samples == disk->samples;
        }
        if (merged) fs::remove(mPaths.absolute(mPaths.record(f)), ec);
    }
    fs::remove(mPaths.absolute(mPaths.recordsDir()), ec);  // only if empty
}

}  // namespace celwater::io
