#include "io/atomic_file.h"

#include <atomic>
#include <cstdio>
#include <fstream>
#include <stdexcept>
#include <system_error>

#include <cerrno>
#include <csignal>

#include <unistd.h>

namespace celwater::io {

namespace fs = std::filesystem;

namespace {

std::string hostName() {
    char buffer[256] = {};
    if (::gethostname(buffer, sizeof(buffer) - 1) != 0) return "host";
    std::string h(buffer);
    for (char& c : h)
        if (c == '-' || c == '/' || c == '.') c = '_';  // keep "-" as the field separator
    return h.empty() ? "host" : h;
}

/// Whether the writer of a temporary `.name.tmp-<host>-<pid>-<n>...` may still be running: any
/// other host's, or a live process of this host.
bool writerMayBeAlive(const std::string& name) {
    const std::size_t at = name.find(".tmp-");
    if (at == std::string::npos) return true;
    const std::string rest = name.substr(at + 5);
    const std::size_t dash = rest.find('-');
    if (dash == std::string::npos) return true;
    if (rest.substr(0, dash) != hostName()) return true;
    const long pid = std::strtol(rest.c_str() + dash + 1, nullptr, 10);
    if (pid <= 0) return true;
    return ::kill(static_cast<pid_t>(pid), 0) == 0 || errno == EPERM;
}

}  // namespace

AtomicPath::AtomicPath(fs::path finalPath) : mFinal(std::move(finalPath)) {
    static std::atomic<unsigned> counter{0};
    fs::create_directories(mFinal.parent_path().empty() ? fs::path(".") : mFinal.parent_path());
    // Host and pid in the name: a later run may remove it only once its writer is gone.
    std::string name = "." + mFinal.stem().string() + ".tmp-" + hostName() + "-" +
                       std::to_string(::getpid()) + "-" + std::to_string(counter.fetch_add(1)) +
                       mFinal.extension().string();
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
        if (name.size() > 1 && name[0] == '.' && name.find(".tmp-") != std::string::npos &&
            !writerMayBeAlive(name))
            fs::remove(entry.path(), ec);
    }
}

}  // namespace celwater::io
