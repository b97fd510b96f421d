// celwater — the faces of a SurfaceMesh grid (framedata.h), as every consumer authors them: the
// USD stage's faceVertexCounts / faceVertexIndices and the Python module's evaluate().
#ifndef CELWATER_CORE_GEOMETRY_GRID_MESH_H
#define CELWATER_CORE_GEOMETRY_GRID_MESH_H

#include <vector>

namespace celwater {

/// The (nu-1)·(nv-1) quads of an nu × nv grid, four vertex indices each, row by row. Vertex
/// (i, j) sits at +X i, +Z j, so (i,j) (i+1,j) (i+1,j+1) (i,j+1) winds clockwise seen from +Y:
/// the quads list the reverse order, which faces +Y under USD's rightHanded orientation.
/// Empty for a grid with fewer than 2 vertices a side.
std::vector<int> gridFaceVertexIndices(int nu, int nv);

}  // namespace celwater

#endif
