// Travellers on paths (see path_motion.h).
#include "core/scene/path_motion.h"

#include "core/math/random.h"

#include <glm/geometric.hpp>

#include <cmath>
#include <set>
#include <stdexcept>

namespace celwater {

namespace {
constexpr double kPi = 3.14159265358979323846;
}

double PathPose::headingDegrees() const {
    return std::atan2(-forward.y, forward.x) * 180.0 / kPi;
}

PathMotion::PathMotion(std::vector<glm::dvec2> points, double speed, double offset, double t0)
    : mSpline(std::move(points)), mSpeed(speed), mOffset(offset), mT0(t0) {
    if (!(mSpline.length() > 0.0))
        throw std::invalid_argument("a path needs at least two distinct points");
}

PathPose PathMotion::poseAt(double s) const {
    PathPose pose;
    pose.s = s;
    const double length = mSpline.length();
    const double clamped = std::min(std::max(s, 0.0), length);
    const double t = mSpline.parameterAt(clamped);
    glm::dvec2 tangent = mSpline.tangent(t);
    // A zero tangent (tension 1 at a point) borrows the direction to the next point.
    if (glm::dot(tangent, tangent) <= 1e-24)
        tangent = mSpline.point(std::min(t + 1e-3, double(mSpline.segmentCount()))) -
                  mSpline.point(std::max(t - 1e-3, 0.0));
    pose.forward = glm::normalize(tangent);
    pose.position = mSpline.point(t) + (s - clamped) * pose.forward;
    return pose;
}

Prop PropTrack::at(double t) const {
    const PathPose p = motion.pose(t);
    Prop prop;
    prop.path = "Props/" + name;
    prop.asset = asset;
    prop.mesh = mesh;
    const double y = height + bob * std::sin(2.0 * kPi * t / bobPeriod + bobPhase);
    prop.xform.translate = glm::dvec3(p.position.x, y, p.position.y);
    prop.xform.rotateXYZ = glm::vec3(0.0f, static_cast<float>(p.headingDegrees()), 0.0f);
    return prop;
}

std::vector<PropTrack> readPropTracks(
    const Params& params, double t0, std::uint64_t seed,
    const std::map<std::string, std::shared_ptr<const AssetMesh>>& assets) {
    std::vector<PropTrack> out;
    const nlohmann::json& list = params.json().at("props");
    std::set<std::string> names;
    for (std::size_t i = 0; i < list.size(); ++i) {
        const Params e(list[i], params.path() + ".props[" + std::to_string(i) + "]");
        PropTrack track;
        track.name = e.get<std::string>("name");
        if (!names.insert(track.name).second)
            throw ParamError(e.path() + ".name: \"" + track.name + "\" is used twice");
        track.asset = e.get<std::string>("asset");
        if (auto found = assets.find(e.path() + ".asset"); found != assets.end())
            track.mesh = found->second;
        try {
            track.motion = PathMotion(e.getPoints2("path"), e.get<double>("speed"), e.get<double>("offset"), t0);
        } catch (const std::invalid_argument&) {
            throw ParamError(e.path() + ".path: expected at least two distinct points");
        }
        track.height = e.get<double>("height");
        track.bob = e.get<double>("bob");
        track.bobPeriod = e.get<double>("bob_period");
        track.bobPhase = 2.0 * kPi * toUniform(hashKeys(seed, {0xb0b, static_cast<int>(i)}));
        out.push_back(std::move(track));
    }
    return out;
}

}  // namespace celwater
