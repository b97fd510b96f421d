// The default Effect::render: the core shot renderer with the default look.
#include <celwater/effect.h>

#include "core/render/shot.h"

namespace celwater {

void Effect::render(FrameData& data, const RenderSettings& settings) const {
    data.render = renderShot(data, settings, ShotLook{});
}

}  // namespace celwater
