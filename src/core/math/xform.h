// celwater — orientation in USD's convention, shared by every effect and the shot renderer.
//
// A prim's xformOpOrder ["xformOp:translate", "xformOp:rotateXYZ"] means world = T · R · local,
// with R = Rz · Ry · Rx (column vectors): "the first axis named is the most local", so a point
// turns about X first, then Y, then Z (UsdGeomXformOp). Angles are degrees. Cameras look down
// their local −Z with +Y up; a DistantLight shines along its local −Z.
#ifndef CELWATER_CORE_MATH_XFORM_H
#define CELWATER_CORE_MATH_XFORM_H

#include <glm/mat3x3.hpp>
#include <glm/vec3.hpp>

namespace celwater {

/// R = Rz · Ry · Rx of rotateXYZ angles in degrees.
glm::dmat3 rotationXYZ(const glm::vec3& degrees);

/// rotateXYZ (degrees, no roll: Z = 0) that turns local −Z onto `forward` with +Y kept up.
/// A zero vector gives no rotation; straight up or down gives yaw 0.
glm::vec3 rotateXYZLookingAlong(const glm::dvec3& forward);

/// rotateXYZ of a camera at `position` looking at `target` (no roll).
glm::vec3 rotateXYZLookAt(const glm::dvec3& position, const glm::dvec3& target);

}  // namespace celwater

#endif  // CELWATER_CORE_MATH_XFORM_H
