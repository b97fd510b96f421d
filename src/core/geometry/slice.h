// celwater — where a horizontal plane cuts a polygon mesh: the waterline of a hull, i.e. the
// paper's ShipB (5.1: "we cut the ship model by a plane parallel to the water surface and take a
// few control points ... from the boundary"), found from the mesh instead of picked by hand.
#ifndef CELWATER_CORE_GEOMETRY_SLICE_H
#define CELWATER_CORE_GEOMETRY_SLICE_H

#include <glm/vec2.hpp>
#include <glm/vec3.hpp>

#include <vector>

namespace celwater {

/// A polygon mesh: points, and faces as vertex counts and indices (USD's layout).
struct PolyMesh {
    std::vector<glm::dvec3> points;
    std::vector<int> faceCounts;
    std::vector<int> faceIndices;
};

/// The closed curves where the plane y = height cuts `mesh` (faces fan-triangulated), each as
/// (x, z) points. A vertex exactly on the plane counts as above it, so curves never pass through
/// vertices. Open chains (a mesh that is not closed) are returned as they are.
std::vector<std::vector<glm::dvec2>> sliceAtHeight(const PolyMesh& mesh, double height);

/// ShipB control points: the curve of `loops` enclosing the largest area, resampled to `count`
/// points equally spaced along it, counter-clockwise in (x, z). Empty when there is no loop.
std::vector<glm::dvec2> waterline(const std::vector<std::vector<glm::dvec2>>& loops, int count);

}  // namespace celwater

#endif  // CELWATER_CORE_GEOMETRY_SLICE_H
