// `celwater shipb ASSET`: the ship's waterline as ShipB control points (the wake effect's
// shipb.points), sliced from the asset's hull with the water plane, printed as JSON to paste
// into a job. The paper picks these points by hand (5.1); this finds them from the mesh.
#include "cli/commands.h"

#include "core/geometry/slice.h"
#include "io/usd/usd_asset.h"

#include <nlohmann/json.hpp>

#include <cmath>
#include <cstdio>
#include <exception>

namespace celwater::cli {

int runShipB(const ShipBOptions& o) {
    PolyMesh mesh;
    try {
        mesh = io::readAssetMeshes(o.asset);
    } catch (const std::exception& e) {
        printErrors({e.what()});
        return kExitBadInput;
    }
    const std::vector<glm::dvec2> points = waterline(sliceAtHeight(mesh, o.height), o.points);
    if (points.empty()) {
        printErrors({o.asset + ": no closed waterline at y = " + std::to_string(o.height) +
                     ": the plane misses the hull"});
        return kExitBadInput;
    }
    nlohmann::json list = nlohmann::json::array();
    // Millimetres are plenty for a waterline and keep the job file readable.
    for (const glm::dvec2& p : points)
        list.push_back({std::round(p.x * 1000.0) / 1000.0, std::round(p.y * 1000.0) / 1000.0});
    const nlohmann::json out = {{"shipb", {{"points", list}}}};
    std::printf("%s\n", out.dump().c_str());
    return kExitOk;
}

}  // namespace celwater::cli
