// celwater — the USD stage of a job, authored with OpenUSD's Sdf only (layout: USD_LAYOUT.md).
#ifndef CELWATER_IO_USD_USD_WRITER_H
#define CELWATER_IO_USD_USD_WRITER_H

#include "io/paths.h"

#include <celwater/framedata.h>

#include <memory>
#include <string>
#include <vector>

namespace celwater::io {

/// Single: one `layers/water_mesh.usdc` holds every mesh sample (written by finish()).
/// Clips: one value clip `layers/clips/water_mesh.####.usdc` per frame (written by addFrame()),
/// stitched by explicit `clips` metadata; for frames rendered by independent farm tasks.
enum class UsdMode { Single, Clips };

struct UsdStageInfo {
    OutputPaths paths;        ///< output folder, job name, frame padding
    std::vector<int> frames;  ///< ALL frames of the job, even those this process does not render
    double fps = 24.0;        ///< timeCodesPerSecond = framesPerSecond
    UsdMode mode = UsdMode::Single;
    std::string workingSpace;  ///< `colorSpace` metadata on colour textures ("" = none)
    std::string assetBase;     ///< folder that relative prop assets are relative to (the job's)
};

/// Writes the stage of one job:
///
///   NAME.usda                        root: stage metadata + subLayers (strongest first) of
///   layers/camera.usda               /World/Cameras/ShotCam (sampled xform ops, lens)
///   layers/lights.usda               /World/Lights/<name> DistantLights (only if any light)
///   layers/props.usda                /World/<prop.path> Xforms referencing their assets, sampled
///                                    xform ops (only if FrameData::props)
///   layers/water_height.usda         /World/FX/WaterHeight/HeightVolume + one OpenVDBAsset per
///                                    field (only if the frames have fields)
///   layers/water_look.usda           /World/FX/Water/Looks/WaterMat (only if texture layers)
///   layers/water_mesh.usda           anchor of /World/FX/Water/Geom/WaterSurface (if a mesh):
///     Single: subLayers water_mesh.usdc (statics + all samples)
///     Clips:  `clips` metadata + subLayers water_mesh.topology.usdc (statics),
///             water_mesh.manifest.usdc, clips/water_mesh.####.usdc (samples at t = frame)
///   layers/<mesh>_mesh.usdc          each FrameData::meshes entry N: /World/FX/N/Geom/NSurface,
///   layers/<mesh>_look.usda          static, and its material /World/FX/N/Looks/NMat
///
/// Every layer carries the stage metadata and `def`s its ancestors, so it opens alone. Asset
/// paths are relative to the layer that holds them. Texture and VDB paths are authored for every
/// frame of `UsdStageInfo::frames`; camera, ship and light samples for the frames given to
/// addFrame() or addTransforms(). Output bytes depend only on the inputs, not on call order or
/// thread count. Every file is written atomically. Errors throw std::runtime_error.
/// initUsdRuntime() is called by the constructor.
class UsdStageWriter {
public:
    /// `structure` is any evaluated frame of the job: it gives the topology, st, layer and field
    /// names, light names, props, static meshes (all constant over a job).
    UsdStageWriter(UsdStageInfo info, const FrameData& structure);
    ~UsdStageWriter();
    UsdStageWriter(const UsdStageWriter&) = delete;
    UsdStageWriter& operator=(const UsdStageWriter&) = delete;

    /// Thread-safe, any order; a frame added again replaces its samples. Single mode keeps the
    /// mesh samples in memory; Clips mode writes the frame's clip now. Both keep the small
    /// samples (transforms, lens, extents). Returns the paths (relative to the output folder)
    /// written now.
    std::vector<std::string> addFrame(const FrameData& frame);

    /// Records only the small samples of a frame (camera, ship, lights, extents), as a set-up
    /// task of a farm job does for frames whose clips other tasks write. Thread-safe.
    void addTransforms(const FrameData& frame);

    /// Writes every other layer (the root last). Single mode needs a mesh sample for each job
    /// frame. Returns the relative paths written.
    std::vector<std::string> finish();

private:
    struct Impl;
    std::unique_ptr<Impl> mImpl;
};

}  // namespace celwater::io

#endif  // CELWATER_IO_USD_USD_WRITER_H
