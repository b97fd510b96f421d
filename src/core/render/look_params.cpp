// The sun and water colours of a job (see look_params.h).
#include "core/render/look_params.h"

#include "core/math/srgb.h"
#include "core/math/xform.h"
#include "core/ocean/ocean_frame.h"

namespace celwater {

glm::vec3 toWorkingColor(const EffectContext& context, const glm::dvec3& srgb) {
    const glm::vec3 c(srgb);
    return context.srgbToWorking ? context.srgbToWorking(c) : srgbToLinear(c);
}

DistantLight readSun(const EffectContext& context, const Params& sun) {
    DistantLight light;
    light.name = "Sun";
    const glm::dvec3 towards =
        ocean::sunDirection(sun.get<double>("elevation"), sun.get<double>("azimuth"));
    // The light shines along its local −Z: from the sun towards the scene.
    light.xform.rotateXYZ = rotateXYZLookingAlong(-towards);
    light.color = toWorkingColor(context, sun.getVec3("color"));
    light.intensity = static_cast<float>(sun.get<double>("intensity"));
    return light;
}

void readWaterColors(const EffectContext& context, const Params& look, ShotLook& out) {
    out.waterDeep = toWorkingColor(context, look.getVec3("water_deep"));
    out.waterShallow = toWorkingColor(context, look.getVec3("water_shallow"));
    out.foamColor = toWorkingColor(context, look.getVec3("foam"));
    out.skyZenith = toWorkingColor(context, look.getVec3("sky_zenith"));
    out.skyHorizon = toWorkingColor(context, look.getVec3("sky_horizon"));
    out.celBands = look.get<int>("cel_bands");
}

}  // namespace celwater
