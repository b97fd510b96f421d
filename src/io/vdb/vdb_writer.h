// celwater — height fields as OpenVDB FloatGrid slabs (vdb/height.####.vdb).
//
// Layout: sample (i, k) of a HeightField is voxel (i, 0, k), so the one-voxel-thick slab lies in
// the X/Z plane of the Y-up scene; the transform is linear (uniform voxel size, meters) plus a
// translation putting voxel (0, 0, 0)'s centre at world (origin.x, 0, origin.y). A reader thus
// finds each sample at its world position with no axis convention to know. (Houdini's own
// height fields are 2D volumes in index X/Y rotated onto world X/Z by their primitive transform;
// a VDB has no such rotation, so a Houdini user converts with a rotated VDB-to-HeightField or
// samples it in world space.) Grid class is "unknown": neither level set nor fog (a fog tag would
// make renderers treat a height as density).
#ifndef CELWATER_IO_VDB_VDB_WRITER_H
#define CELWATER_IO_VDB_VDB_WRITER_H

#include <celwater/framedata.h>

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

namespace celwater::io {

struct VdbOptions {
    std::optional<int> frame;  ///< `celwater:frame` in the file and grid metadata
    /// Saves values as half (about half the size, max error ~1.2e-4 for heights of a few meters).
    /// Off by default: heights are written exactly.
    bool halfFloat = false;
};

/// Writes one FloatGrid per field (names from HeightField::name, e.g. "height", "mask"), every
/// sample an active voxel, saved with active-mask + Blosc compression. The file's header UUID
/// (random in OpenVDB) is replaced with a name-based one derived from the rest of the content,
/// so the same fields give the same bytes. Through AtomicPath. Throws std::runtime_error.
void writeHeightVdb(const std::filesystem::path& finalPath, const std::vector<HeightField>& fields,
                    const VdbOptions& options = {});

/// Calls openvdb::initialize() once per process (thread-safe); writeHeightVdb calls it itself.
void initializeVdb();

}  // namespace celwater::io

#endif  // CELWATER_IO_VDB_VDB_WRITER_H
