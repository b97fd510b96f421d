#include "core/math/xform.h"

#include <glm/geometric.hpp>

#include <algorithm>
#include <cmath>

namespace celwater {

namespace {

constexpr double kDegree = 3.14159265358979323846 / 180.0;

}  // namespace

glm::dmat3 rotationXYZ(const glm::vec3& degrees) {
    const double cx = std::cos(degrees.x * kDegree), sx = std::sin(degrees.x * kDegree);
    const double cy = std::cos(degrees.y * kDegree), sy = std::sin(degrees.y * kDegree);
    const double cz = std::cos(degrees.z * kDegree), sz = std::sin(degrees.z * kDegree);
    // glm is column-major: each glm::dvec3 below is a column.
    const glm::dmat3 rx(glm::dvec3(1, 0, 0), glm::dvec3(0, cx, sx), glm::dvec3(0, -sx, cx));
    const glm::dmat3 ry(glm::dvec3(cy, 0, -sy), glm::dvec3(0, 1, 0), glm::dvec3(sy, 0, cy));
    const glm::dmat3 rz(glm::dvec3(cz, sz, 0), glm::dvec3(-sz, cz, 0), glm::dvec3(0, 0, 1));
    return rz * ry * rx;
}

glm::vec3 rotateXYZLookingAlong(const glm::dvec3& forward) {
    const double len = glm::length(forward);
    if (!(len > 0.0)) return glm::vec3(0.0f);
    const glm::dvec3 f = forward / len;
    // Ry(yaw) · Rx(pitch) maps −Z to (−cos p sin y, sin p, −cos p cos y).
    const double pitch = std::asin(std::clamp(f.y, -1.0, 1.0));
    const double horizontal = std::sqrt(f.x * f.x + f.z * f.z);
    const double yaw = horizontal > 1e-12 ? std::atan2(-f.x, -f.z) : 0.0;
    return glm::vec3(static_cast<float>(pitch / kDegree), static_cast<float>(yaw / kDegree), 0.0f);
}

glm::vec3 rotateXYZLookAt(const glm::dvec3& position, const glm::dvec3& target) {
    return rotateXYZLookingAlong(target - position);
}

}  // namespace celwater
