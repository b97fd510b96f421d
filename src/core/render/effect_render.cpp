// The default Effect::render (the core shot renderer with the default look) and Effect::pose.
#include <celwater/effect.h>

#include "core/render/aov.h"
#include "core/render/shot.h"

namespace celwater {

void Effect::render(FrameData& data, const RenderSettings& settings) const {
    const ShotMotion motion = shotMotion(*this, data, settings);
    renderShotInto(data.render, data, settings, ShotLook{}, &motion);
}

ScenePose Effect::pose(double frame) const {
    const FrameData data = evaluate(frame);
    ScenePose pose;
    pose.camera = data.camera;
    for (const Prop& p : data.props) pose.props.push_back(p.xform);
    return pose;
}

}  // namespace celwater
