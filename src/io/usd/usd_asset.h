// celwater — reading an asset's geometry with Sdf (no composition): the meshes under a layer's
// defaultPrim, in the space the layer's referencing prim sees them in. For tools that look at an
// asset the job names (the ship's waterline), never for effect content.
#ifndef CELWATER_IO_USD_USD_ASSET_H
#define CELWATER_IO_USD_USD_ASSET_H

#include "core/geometry/slice.h"

#include <glm/vec3.hpp>

#include <string>
#include <vector>

namespace celwater::io {

/// Every Mesh prim below (and at) the defaultPrim of the layer at `path` (usda, usdc), points
/// transformed by the translate / rotateXYZ / scale ops of the prim and its ancestors up to the
/// defaultPrim (included), merged into one PolyMesh. Throws std::runtime_error naming the file
/// when it cannot be read, has no defaultPrim or no mesh. Sublayers and references inside the
/// asset are not followed.
PolyMesh readAssetMeshes(const std::string& path);

/// readAssetMeshes() with each face's flat colour, as authored (linear, the asset's Rec.709
/// primaries by USD's convention): the mesh's `primvars:displayColor` (its first value), else
/// the `inputs:diffuseColor` of a UsdPreviewSurface in the Material its `material:binding`
/// targets (inside the same layer), else 0.18 grey. Same errors.
struct AssetGeometry {
    PolyMesh mesh;
    std::vector<glm::dvec3> faceColors;  ///< one per face of `mesh`
};
AssetGeometry readAssetGeometry(const std::string& path);

}  // namespace celwater::io

#endif  // CELWATER_IO_USD_USD_ASSET_H
