// celwater — the USD stage of a job, authored with OpenUSD's Sdf only (layout: USD_LAYOUT.md).
#ifndef CELWATER_IO_USD_USD_WRITER_H
#define CELWATER_IO_USD_USD_WRITER_H

#include "io/paths.h"

#include <celwater/framedata.h>

#include <glm/mat3x3.hpp>

#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace celwater::io {

/// Single: one `layers/water_mesh.usdc` holds every mesh sample (written by finish()).
/// Clips: one value clip `layers/clips/water_mesh.####.usdc` per frame (written by addFrame()),
/// stitched by explicit `clips` metadata; for frames rendered by independent farm tasks.
enum class UsdMode { Single, Clips };

/// How the stage refers to the assets the frames' props name (the job's output.assets).
/// Copy: copies of them and of everything they compose, in OUT/assets/ (io/usd/asset_copy.h),
/// referenced relative to the layer, so the folder composes whole wherever it is moved (an
/// asset that cannot be found or opened itself is referenced where it is, as Reference does).
/// Reference: the asset's own file, by its absolute path (for a studio's asset resolver).
enum class AssetMode { Copy, Reference };

struct UsdStageInfo {
    OutputPaths paths;        ///< output folder, job name, frame padding
    /// The frames the stage covers: clips mode, every frame of the job (tasks render chunks of
    /// them); single mode, the frames this process renders (their samples are in one file).
    std::vector<int> frames;
    double fps = 24.0;        ///< timeCodesPerSecond = framesPerSecond
    UsdMode mode = UsdMode::Single;
    std::string workingSpace;  ///< `colorSpace` metadata on colour textures ("" = none)
    std::string assetBase;     ///< folder that relative prop assets are relative to (the job's)
    /// 0: the water mesh carries the displacement (no shader displacement). N >= 1 (1 counts as 2), with a
    /// water layer whose materialInput is "displacement": the mesh is written flat (y = 0,
    /// normals +Y, no vertical velocity) on every k-th row and column of the effect's grid (at
    /// most N vertices a side, the last row and column kept), and that layer drives the
    /// UsdPreviewSurface displacement, for a coarse-mesh set-up (docs/LOOK.md). Carried in the
    /// first frame's record, so the last step of a farm job needs no setting.
    int shaderDisplacement = 0;
    AssetMode assets = AssetMode::Copy;
    /// The working space's colours in linear Rec.709 (Blender's scene-linear space), by the
    /// colour config: rec709 = toLinearRec709 · working. For DCC helpers, in the facts file
    /// beside the stage (NAME.dcc.json); unset when the config has no linear Rec.709. Carried in
    /// the first frame's record, so the last step of a farm job needs no colour config.
    std::optional<glm::mat3> toLinearRec709;
};

/// Writes the stage of one job:
///
///   NAME.usda                        root: stage metadata + subLayers (strongest first) of
///   layers/camera.usda               /World/Cameras/ShotCam (xform ops, lens: one default
///                                    value when the same in every frame, else time samples)
///   layers/lights.usda               /World/Lights/<name> DistantLights (only if any light)
///   layers/props.usda                /World/<prop.path> Xforms referencing their assets, sampled
///                                    xform ops (only if FrameData::props)
///   layers/water_height.usda         /World/FX/WaterHeight/HeightVolume + one OpenVDBAsset per
///                                    field (only if the frames have fields)
///   layers/water_look.usda           /World/FX/Water/Looks/WaterMat (only if texture layers)
///   layers/water_mesh.usda           anchor of /World/FX/Water/Geom/WaterSurface (if a mesh):
///     Single: subLayers water_mesh.usdc (statics + all samples)
///     Clips:  `clips` metadata + subLayers water_mesh.extent.usda (the extent default:
///             union of every frame's), water_mesh.topology.usdc (statics),
///             water_mesh.manifest.usdc, clips/water_mesh.####.usdc (samples at t = frame)
///   layers/water_tiles.usda          /World/FX/Water/Tiles, a PointInstancer of the patch's
///                                    copies (only if FrameData::surfaceRepeat > 0): its
///                                    prototype references /World/FX/Water/Geom
///   layers/<mesh>_mesh.usdc          each FrameData::meshes entry N: /World/FX/N/Geom/NSurface,
///   layers/<mesh>_look.usda          static, and its material /World/FX/N/Looks/NMat
///   assets/<name>.<hash>.<ext>       copies of the props' assets (AssetMode::Copy)
///   NAME.dcc.json                    facts for DCC helpers: what the stage's colours, textures
///                                    and placements are, and the preview's cel shading of each
///                                    material (io/usd/dcc_facts.h)
///
/// Every layer carries the stage metadata and `def`s its ancestors, so it opens alone. Asset
/// paths are relative to the layer that holds them. Output bytes depend only on the inputs, not
/// on call order, thread count or how the frames were split between processes. Every file is
/// written atomically. Errors throw std::runtime_error. initUsdRuntime() is called by the
/// constructors.
///
/// Farm tasks (clips mode) write only what is a function of their own frames: addFrame() writes
/// the frame's clip, samplesRecord() gives its small samples (camera, props, lights,
/// placements, extents) as JSON for the frame's manifest record, and the task that renders the
/// job's first frame also writes the structure layers (writeStructureLayers: topology, clip
/// manifest, static scene meshes). What spans the job is written by finish() in a last step,
/// from the records alone: no frame is evaluated there.
class UsdStageWriter {
public:
    /// `structure` is any evaluated frame of the job: it gives the topology, st, layer and field
    /// names, light names, props, static meshes (all constant over a job).
    UsdStageWriter(UsdStageInfo info, const FrameData& structure);
    /// The writer of the job-spanning layers from the record of the stage's first frame (its
    /// samplesRecord(), which then carries the structure): nothing is evaluated. Clips mode only.
    UsdStageWriter(UsdStageInfo info, const std::string& firstFrameRecord);
    ~UsdStageWriter();
    UsdStageWriter(const UsdStageWriter&) = delete;
    UsdStageWriter& operator=(const UsdStageWriter&) = delete;

    /// Thread-safe, any order; a frame added again replaces its samples. Single mode keeps the
    /// mesh samples in memory; Clips mode writes the frame's clip now. Both keep the small
    /// samples. Returns the paths (relative to the output folder) written now.
    std::vector<std::string> addFrame(const FrameData& frame);

    /// The frame's small samples as JSON text (a few hundred bytes), with the job's structure
    /// (names, flags) when the frame is the stage's first. Deterministic.
    std::string samplesRecord(const FrameData& frame) const;
    /// Takes the small samples of a frame from its record (a frame another task rendered).
    /// Throws std::runtime_error on a record that does not parse.
    void addSamplesRecord(int frame, const std::string& record);

    /// Clips mode: the layers that are the same for every frame (topology, the clip manifest,
    /// static scene meshes' geometry), from the stage's first frame. The mesh's extent default,
    /// the union of every frame's, is finish()'s. Returns the relative paths written.
    std::vector<std::string> writeStructureLayers(const FrameData& firstFrame);

    /// Writes every layer that spans the frames (the root last): Single mode all of them (it
    /// needs a mesh sample for each frame); Clips mode all but the structure layers and clips
    /// (it needs the small samples of each frame). Returns the relative paths written.
    std::vector<std::string> finish();

private:
    struct Impl;
    std::unique_ptr<Impl> mImpl;
};

}  // namespace celwater::io

#endif  // CELWATER_IO_USD_USD_WRITER_H
