// celwater — every output file appears whole or not at all: write to a temporary name in the same
// folder, then rename over the final name (atomic on POSIX within one file system).
#ifndef CELWATER_IO_ATOMIC_FILE_H
#define CELWATER_IO_ATOMIC_FILE_H

#include <filesystem>
#include <string>
#include <string_view>

namespace celwater::io {

/// A temporary sibling of `finalPath`, keeping its extension (libraries pick formats by it):
/// `dir/.name.tmp-<host>-<pid>-<n>.ext`. The destructor removes the temporary unless commit() ran.
class AtomicPath {
public:
    explicit AtomicPath(std::filesystem::path finalPath);
    ~AtomicPath();
    AtomicPath(const AtomicPath&) = delete;
    AtomicPath& operator=(const AtomicPath&) = delete;

    /// Where to write now.
    const std::filesystem::path& temp() const { return mTemp; }
    const std::filesystem::path& final() const { return mFinal; }
    /// Renames the temporary onto the final name (creating nothing else). Throws on failure.
    void commit();

private:
    std::filesystem::path mFinal;
    std::filesystem::path mTemp;
    bool mCommitted = false;
};

/// Writes `bytes` to `path` atomically (creating parent folders). Throws std::runtime_error.
void writeFileAtomic(const std::filesystem::path& path, std::string_view bytes);

/// Removes stale temporaries (`.*.tmp-*`) left in `dir` by a killed run: those of this host whose
/// process is gone. Another live process's (a farm task beside this one) are left alone, and so
/// are other hosts'. Not recursive.
void removeStaleTemporaries(const std::filesystem::path& dir);

}  // namespace celwater::io

#endif  // CELWATER_IO_ATOMIC_FILE_H
