// The cel shading in the DCC facts and the records (see dcc_facts.h).
#include "io/usd/dcc_facts.h"

namespace celwater::io {

using nlohmann::json;

namespace {

json vec3(const glm::vec3& v) { return {double(v.x), double(v.y), double(v.z)}; }
glm::vec3 vec3(const json& j) {
    return {float(j.at(0).get<double>()), float(j.at(1).get<double>()), float(j.at(2).get<double>())};
}
float num(const json& j) { return float(j.get<double>()); }

}  // namespace

json celToJson(const CelShading& c) {
    json masks = json::array();
    for (const CelMask& m : c.foamMasks) masks.push_back({{"layer", m.layer}, {"channel", m.channel}});
    return {{"model", c.model},
            {"deep", vec3(c.waterDeep)},
            {"shallow", vec3(c.waterShallow)},
            {"foam", vec3(c.foam)},
            {"sky_zenith", vec3(c.skyZenith)},
            {"sky_horizon", vec3(c.skyHorizon)},
            {"bands", c.bands},
            {"glint_size", double(c.glintSize)},
            {"glint_strength", double(c.glintStrength)},
            {"haze_distance", double(c.hazeDistance)},
            {"foam_shadow", double(c.foamShadow)},
            {"foam_masks", masks},
            {"over", c.overLayers},
            {"over_opacity", double(c.overOpacity)},
            {"fog_distance", double(c.fogDistance)},
            {"fade_half_size", double(c.fadeHalfSize)}};
}

CelShading celFromJson(const json& j) {
    CelShading c;
    c.model = j.at("model").get<std::string>();
    c.waterDeep = vec3(j.at("deep"));
    c.waterShallow = vec3(j.at("shallow"));
    c.foam = vec3(j.at("foam"));
    c.skyZenith = vec3(j.at("sky_zenith"));
    c.skyHorizon = vec3(j.at("sky_horizon"));
    c.bands = j.at("bands").get<int>();
    c.glintSize = num(j.at("glint_size"));
    c.glintStrength = num(j.at("glint_strength"));
    c.hazeDistance = num(j.at("haze_distance"));
    c.foamShadow = num(j.at("foam_shadow"));
    for (const json& m : j.at("foam_masks"))
        c.foamMasks.push_back({m.at("layer").get<std::string>(), m.at("channel").get<std::string>()});
    c.overLayers = j.at("over").get<std::vector<std::string>>();
    c.overOpacity = num(j.at("over_opacity"));
    c.fogDistance = num(j.at("fog_distance"));
    c.fadeHalfSize = num(j.at("fade_half_size"));
    return c;
}

}  // namespace celwater::io
