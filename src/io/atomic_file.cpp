#include "io/atomic_file.h"

#include <atomic>
#include <cstdio>
#include <fstream>
#include <stdexcept>
#include <system_error>

#include <unistd.h>

namespace celwater::io {

namespace fs = std::filesystem;

AtomicPath::AtomicPath(fs::path finalPath) : mFinal(std::move(finalPath)) {
    static std::atomic<unsigned> counter{0};
    fs::create_directories(mFinal.parent_path().empty() ? fs::path(".") : mFinal.parent_path());
    std::string name = "." + mFinal.stem().string() + ".tmp-" + std::to_string(::getpid()) + "-" +
                       std::to_string(counter.fetch_add(1)) + mFinal.extension().string();
    mTemp = mFinal.parent_path() / name;
}

AtomicPath::~AtomicPath() {
    if (!mCommitted) {
        std::error_code ec;
        fs::remove(mTemp, ec);
    }
}

void AtomicPath::commit() {
    std::error_code ec;
    fs::rename(mTemp, mFinal, ec);
    if (ec) throw std::runtime_error("cannot move " + mTemp.string() + " to " + mFinal.string() + ": " + ec.message());
    mCommitted = true;
}

void writeFileAtomic(const fs::path& path, std::string_view bytes) {
    AtomicPath out(path);
    {
        std::ofstream f(out.temp(), std::ios::binary | std::ios::trunc);
        if (!f) throw std::runtime_error("cannot write " + out.temp().string());
        f.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
        f.flush();
        if (!f) throw std::runtime_error("cannot write " + out.temp().string());
    }
    out.commit();
}

void removeStaleTemporaries(const fs::path& dir) {
    std::error_code ec;
    if (!fs::is_directory(dir, ec)) return;
    for (const auto& entry : fs::directory_iterator(dir, ec)) {
        const std::string name = entry.path().filename().string();
        if (name.size() > 1 && name[0] == '.' && name.find(".tmp-") != std::string::npos)
            fs::remove(entry.path(), ec);
    }
}

}  // namespace celwater::io
