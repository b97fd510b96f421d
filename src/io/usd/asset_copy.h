// celwater — a cache folder that travels whole: the USD assets a job names (a ship, fish), and
// every file they compose in turn, copied into the output folder with their asset paths
// rewritten to the copies, through Sdf's own asset dependencies (no layer is parsed by hand).
#ifndef CELWATER_IO_USD_ASSET_COPY_H
#define CELWATER_IO_USD_ASSET_COPY_H

#include "io/paths.h"

#include <filesystem>
#include <map>
#include <stdexcept>
#include <string>
#include <vector>

namespace celwater::io {

/// Copies assets into `OUT/assets/` (OutputPaths::assets()). Each file is copied once under a
/// name carrying its content's hash, `<stem>.<hash>.<ext>` (16 hex digits of XXH3-128 of the
/// bytes written), so every process that copies the same asset writes the same file (a farm's
/// tasks and a --resume agree by its name and keep it), each written atomically.
///
/// What a copied USD layer composes is copied too, depth first, and the copy refers to those
/// copies as siblings (`./name`): its composition dependencies (sublayers, references, payloads:
/// SdfLayer::GetCompositionAssetDependencies, rewritten with UpdateCompositionAssetDependency)
/// and the asset values of its attributes (textures: defaults and time samples). A layer's name
/// hashes the rewritten layer, so it changes when anything it composes does. Packages (usdz)
/// and other files are copied as they are.
class AssetCopier {
public:
    explicit AssetCopier(OutputPaths paths) : mPaths(std::move(paths)) {}

    /// The asset itself cannot be found or opened as a USD layer (what it composes can).
    struct Unreadable : std::runtime_error {
        using std::runtime_error::runtime_error;
    };

    /// Copies the asset at `source` (absolute, or relative to the working folder) and what it
    /// composes; returns the copy's path relative to the output folder. Throws Unreadable for
    /// the asset itself, std::runtime_error naming the file that cannot be found, read or
    /// written among what it composes, an asset path with a `<UDIM>` token, and assets that
    /// compose each other in a cycle.
    std::string copy(const std::filesystem::path& source);

    /// Every file copied or found in place so far, relative to the output folder, sorted.
    std::vector<std::string> files() const;

    /// Throws as copy() would for the asset at `source` and what it composes, writing nothing:
    /// for the host to refuse a job whose assets cannot be copied whole before anything starts.
    static void check(const std::filesystem::path& source);

private:
    std::string copyFile(const std::filesystem::path& source, std::vector<std::string>& chain);
    std::string copyLayer(const std::filesystem::path& source, std::vector<std::string>& chain);
    std::string place(const std::filesystem::path& temp, const std::filesystem::path& source);

    OutputPaths mPaths;
    std::map<std::string, std::string> mCopied;  ///< canonical source -> relative copy
};

}  // namespace celwater::io

#endif  // CELWATER_IO_USD_ASSET_COPY_H
