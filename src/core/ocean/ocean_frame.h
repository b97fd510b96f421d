// celwater — turns an OceanFrame (rest-space FFT samples) into the FrameData pieces writers
// and the renderer take: the displaced mesh, the displacement and foam texture layers, and
// world-space height fields. Shared by the ocean, wake and longshore effects.
//
// Note — foam is carried by the displacement: a foam value belongs to a rest point and moves
// with it. Mesh `st` and texture layers are rest-space (st = (x + L/2, z + L/2) / L), so a foam
// texel mapped through st lands where its rest point was displaced to. Height fields are
// world-space grids, so they are resampled at the displaced positions: for each world sample X
// the rest point x0 with x0 + λD(x0) = X is found by fixed-point steps x0 ← X − λD(x0) (exact
// where the surface does not fold, J > 0; under a fold, one of the overlapping sheets).
#ifndef CELWATER_CORE_OCEAN_OCEAN_FRAME_H
#define CELWATER_CORE_OCEAN_OCEAN_FRAME_H

#include "core/ocean/ocean.h"

#include <celwater/framedata.h>

#include <glm/vec3.hpp>

#include <string>
#include <vector>

namespace celwater {
namespace ocean {

/// The displaced mesh: (M+1)×(M+1) vertices, rest positions (−L/2 + i L/M, 0, −L/2 + j L/M),
/// i along +X, j along +Z, Y up; M = meshGrid, or N when meshGrid <= 0. With M ≠ N the FFT
/// fields are resampled bilinearly (periodic). The last row and column repeat the first sample
/// shifted by L, so patches tile seamlessly. Points, normals and st are always filled;
/// velocities and accelerations when the frame has them. Normals are the analytic normals of
/// the displaced surface (from slopes and displacement derivatives), or +Y without them.
SurfaceMesh buildSurfaceMesh(const OceanFrame& frame, int meshGrid = 0);
/// The same into `mesh` (overwritten whole), reusing its arrays' storage when they have the
/// right size (a frame's mesh is MBs of fresh pages otherwise).
void buildSurfaceMeshInto(const OceanFrame& frame, int meshGrid, SurfaceMesh& mesh);

/// "displacement" layer: channels dx, dy, dz (λDx, h, λDz, m; data) at resolution² texels.
/// Texel (px, py) holds the bilinear periodic sample at its centre, st = ((px + 0.5) / R,
/// 1 − (py + 0.5) / R): image row 0 is the top, st.y = 0 the bottom row (USD / OpenGL).
TextureLayer displacementLayer(const OceanFrame& frame, int resolution);

/// "foam" layer: channel foam in [0, 1] (data, materialInput "diffuse"), texels as above.
TextureLayer foamLayer(const OceanFrame& frame, int resolution);

/// The same layers written into `layer` (overwritten whole), reusing its image's storage when
/// it has the same size: fresh pages for a 2048² map cost more than filling it.
void displacementLayerInto(const OceanFrame& frame, int resolution, TextureLayer& layer);
void foamLayerInto(const OceanFrame& frame, int resolution, TextureLayer& layer);

/// World-space height fields of the displaced surface: "height" (h, m) and, when the frame has
/// foam, "mask" (foam, 0..1), sharing one inversion of the displacement. N × N samples,
/// voxelSize L/N, origin (−L/2, −L/2): sample (i, k) at world (−L/2 + i L/N, −L/2 + k L/N);
/// periodic (the next patch repeats it, so there is no N+1-th row). A frame without
/// displacement samples the rest point itself; one without height gives an empty vector.
std::vector<HeightField> worldHeightFields(const OceanFrame& frame, int fixedPointSteps = 4);

/// A grid mesh over the world rectangle [lo, hi] of rest positions (x, z), nu × nv vertices
/// (nu, nv >= 2), sampling the periodic patch bilinearly (wrapping), so one patch tiles a region
/// of any size: the ocean under a ship's whole path or off a beach. st = rest / L + ½ (beyond
/// [0, 1]: the patch's layers repeat). Points, normals, st always; velocities and accelerations
/// when the frame has them.
SurfaceMesh buildRegionMesh(const OceanFrame& frame, glm::dvec2 lo, glm::dvec2 hi, int nu, int nv);
/// The same into `mesh` (overwritten whole), reusing its arrays as buildSurfaceMeshInto does.
void buildRegionMeshInto(const OceanFrame& frame, glm::dvec2 lo, glm::dvec2 hi, int nu, int nv,
                         SurfaceMesh& mesh);

/// A grid mesh on the lines xs × zs of rest positions (ascending; vertex (i, j) at rest
/// (xs[i], zs[j])), sampled as buildRegionMesh samples: the waves at full strength inside the
/// rectangle [lo, hi] and fading out beyond it (smoothstep of the distance from it, over `fade`
/// metres: displacement, normals' tilt and motion), calm flat water farther out. With the far
/// field's lines (core/geometry/far_field.h) it is the region's water reaching the horizon.
void buildLinesMeshInto(const OceanFrame& frame, const std::vector<double>& xs,
                        const std::vector<double>& zs, glm::dvec2 lo, glm::dvec2 hi, double fade,
                        SurfaceMesh& mesh);

/// worldHeightFields over any world grid: nx × nz samples, sample (i, k) at world
/// origin + (i, k) · voxelSize, the patch repeating periodically.
std::vector<HeightField> regionHeightFields(const OceanFrame& frame, glm::dvec2 origin,
                                            double voxelSize, int nx, int nz,
                                            int fixedPointSteps = 4);

/// `count` bilinear periodic samples of `field` (an N × N FFT field) along a line of sample
/// coordinates (u0 + k du, v0 + k dv), k = 0 … count − 1, into out[k · stride]: the same values
/// as samplePeriodic, a row at a time.
void samplePeriodicRow(const Field& field, int n, double u0, double v0, double du, double dv,
                       int count, float* out, std::size_t stride = 1);

/// Unit vector towards the sun: elevation above the horizon and azimuth in degrees, azimuth 0
/// towards −Z, 90 towards +X: (cos e sin a, sin e, −cos e cos a).
glm::dvec3 sunDirection(double elevationDeg, double azimuthDeg);

}  // namespace ocean
}  // namespace celwater

#endif  // CELWATER_CORE_OCEAN_OCEAN_FRAME_H
