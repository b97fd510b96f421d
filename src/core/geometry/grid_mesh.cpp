#include "core/geometry/grid_mesh.h"

#include <cstddef>

namespace celwater {

std::vector<int> gridFaceVertexIndices(int nu, int nv) {
    std::vector<int> indices;
    if (nu < 2 || nv < 2) return indices;
    indices.reserve(static_cast<std::size_t>(nu - 1) * static_cast<std::size_t>(nv - 1) * 4);
    for (int j = 0; j + 1 < nv; ++j) {
        for (int i = 0; i + 1 < nu; ++i) {
            indices.push_back(j * nu + i);
            indices.push_back((j + 1) * nu + i);
            indices.push_back((j + 1) * nu + i + 1);
            indices.push_back(j * nu + i + 1);
        }
    }
    return indices;
}

}  // namespace celwater
