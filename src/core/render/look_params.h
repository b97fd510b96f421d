// celwater — the sun and the cel colours of water seen from above, as the effects on the open
// sea take them (ocean, wake, longshore): the keys of schemas/shared/sun.json and
// schemas/shared/water_colors.json, validated with defaults by the host, read in one place.
#ifndef CELWATER_CORE_RENDER_LOOK_PARAMS_H
#define CELWATER_CORE_RENDER_LOOK_PARAMS_H

#include "core/render/shot.h"

#include <celwater/effect.h>
#include <celwater/params.h>

namespace celwater {

/// Job colours (sRGB texture values) to the working space: the context's converter, or linear
/// sRGB without a colour manager.
glm::vec3 toWorkingColor(const EffectContext& context, const glm::dvec3& srgb);

/// The distant light "Sun" of `sun` (elevation, azimuth, color, intensity).
DistantLight readSun(const EffectContext& context, const Params& sun);

/// water_deep, water_shallow, foam, sky_zenith, sky_horizon and cel_bands of `look` into `out`.
void readWaterColors(const EffectContext& context, const Params& look, ShotLook& out);

}  // namespace celwater

#endif  // CELWATER_CORE_RENDER_LOOK_PARAMS_H
