// celwater — the installed effects as data: each one's name, version, summary and parameters
// (type, units, default, range, description), as `celwater effects NAME` prints them and the
// Python module's effects() returns them.
#ifndef CELWATER_PIPELINE_EFFECTS_H
#define CELWATER_PIPELINE_EFFECTS_H

#include "job/plugin_loader.h"

#include <nlohmann/json.hpp>

#include <filesystem>
#include <string>
#include <utility>
#include <vector>

namespace celwater::pipeline {

/// One leaf of an effect's params schema (objects are walked into, not listed).
struct EffectParameter {
    std::string path;         ///< "params.ocean.grid"
    std::string type;         ///< "integer", "number[3]", "phillips|jonswap"
    std::string units;        ///< the schema's x-units ("" = none)
    std::string range;        ///< "1..4096", "(0..", "" = unbounded
    std::string description;
    bool required = false;    ///< no default
    nlohmann::json defaultValue;  ///< the schema's default (null when required)
    nlohmann::json schema;        ///< the property's own schema
};

struct EffectInfo {
    std::string name;
    std::string version;  ///< "" = unversioned
    std::string summary;
    std::filesystem::path file;
    nlohmann::json schema;  ///< the params schema, whole
    std::vector<EffectParameter> parameters;
};

EffectInfo describeEffect(const job::EffectPlugin& plugin);

struct EffectList {
    std::vector<EffectInfo> effects;                          ///< sorted by name
    std::vector<std::pair<std::string, std::string>> skipped;  ///< (name, why): modules that did not load
};

/// Every effect on effectSearchPath(): a module that does not load is skipped, with why, and
/// does not stop the listing.
EffectList listEffects();

}  // namespace celwater::pipeline

#endif
