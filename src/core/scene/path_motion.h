// celwater — things that travel along a path on the water plane: the wake's ship and the props
// of any effect (a ship, fish under the caustics). A path is a cardinal spline through points
// [x, z] (meters, Y up); the traveller is at arc length offset + speed · (t − t0) and faces
// along the path. Past either end it goes on straight along the end tangent, so a shot longer
// than its path never stops dead. Everything is a closed-form function of time.
//
// Heading: the traveller's local +X (its bow, or a fish's nose) points along the path tangent
// (tx, tz); USD's rotateXYZ about Y is then atan2(−tz, tx) degrees, and its local +Z maps to
// (−tz, tx) (PathPose::side): with x forward and y up that is its starboard (right) side.
// Ship space in this project: x forward, z to that side, 2-D vectors as (x, z).
#ifndef CELWATER_CORE_SCENE_PATH_MOTION_H
#define CELWATER_CORE_SCENE_PATH_MOTION_H

#include "core/geometry/spline.h"

#include <celwater/framedata.h>
#include <celwater/params.h>

#include <glm/vec2.hpp>

#include <map>
#include <memory>
#include <string>
#include <vector>

namespace celwater {

/// Where a traveller is at one time.
struct PathPose {
    glm::dvec2 position{0.0};  ///< (x, z), meters
    glm::dvec2 forward{1.0, 0.0};  ///< unit tangent (x, z)
    double s = 0.0;            ///< arc length along the path (may be < 0 or > length)

    /// The local +Z axis in the plane: forward turned towards +Z, (−fz, fx).
    glm::dvec2 side() const { return {-forward.y, forward.x}; }
    /// Ship-space point (x forward, z side) to world (x, z), and back.
    glm::dvec2 toWorld(glm::dvec2 local) const {
        return position + local.x * forward + local.y * side();
    }
    glm::dvec2 toLocal(glm::dvec2 world) const {
        const glm::dvec2 d = world - position;
        return {d.x * forward.x + d.y * forward.y, d.x * side().x + d.y * side().y};
    }
    /// USD rotateXYZ about Y (degrees) that turns local +X onto `forward`.
    double headingDegrees() const;
};

class PathMotion {
public:
    PathMotion() = default;
    /// `points` (>= 2 distinct), speed m/s, offset m of arc length at t = t0.
    PathMotion(std::vector<glm::dvec2> points, double speed, double offset, double t0);

    /// Pose at arc length s (extrapolated straight past the ends).
    PathPose poseAt(double s) const;
    /// Pose at time t: s = offset + speed · (t − t0).
    PathPose pose(double t) const { return poseAt(arcLengthAt(t)); }
    double arcLengthAt(double t) const { return mOffset + mSpeed * (t - mT0); }
    double length() const { return mSpline.length(); }
    double speed() const { return mSpeed; }

private:
    CardinalSpline mSpline;
    double mSpeed = 0.0;
    double mOffset = 0.0;
    double mT0 = 0.0;
};

/// One entry of an effect's `props` list (schemas/shared/props.json): an asset moved along a
/// path, at a height, bobbing.
struct PropTrack {
    std::string name;   ///< prim name below /World/Props
    std::string asset;  ///< as the job gives it
    PathMotion motion;
    double height = 0.0;      ///< y of the asset's origin, meters
    double bob = 0.0;         ///< vertical bobbing amplitude, meters
    double bobPeriod = 1.0;   ///< seconds
    double bobPhase = 0.0;    ///< radians, from the seed and the entry's index
    std::shared_ptr<const AssetMesh> mesh;  ///< the asset's geometry (null: not drawn)

    /// The prop at time t: translate (x, height + bob, z), heading about Y.
    Prop at(double t) const;
};

/// Reads `props` (an array of objects: name, asset, path, speed, offset, height, bob,
/// bob_period) of validated params; t0 is the job's first frame's time. Throws ParamError
/// naming the entry for a path without two distinct points or a repeated name. Each track's
/// mesh is `assets` at its asset field's path (EffectContext::assets), if there.
std::vector<PropTrack> readPropTracks(
    const Params& params, double t0, std::uint64_t seed,
    const std::map<std::string, std::shared_ptr<const AssetMesh>>& assets);

}  // namespace celwater

#endif  // CELWATER_CORE_SCENE_PATH_MOTION_H
