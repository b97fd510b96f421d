#include "pipeline/effects.h"

#include "pipeline/prepare.h"

namespace celwater::pipeline {

namespace {

std::string typeOf(const nlohmann::json& s) {
    if (s.contains("enum")) {
        std::string e;
        for (const auto& v : s["enum"]) e += (e.empty() ? "" : "|") + (v.is_string() ? v.get<std::string>() : v.dump());
        return e;
    }
    if (!s.contains("type")) return "any";
    if (s["type"] == "array" && s.contains("items") && s["items"].contains("type"))
        return s["items"]["type"].get<std::string>() + "[" +
               (s.contains("minItems") ? s["minItems"].dump() : std::string()) + "]";
    return s["type"].is_string() ? s["type"].get<std::string>() : s["type"].dump();
}

std::string rangeOf(const nlohmann::json& s) {
    const nlohmann::json& b = (s.contains("items") && s["items"].is_object()) ? s["items"] : s;
    std::string lo = b.contains("minimum") ? b["minimum"].dump() : b.contains("exclusiveMinimum") ? "(" + b["exclusiveMinimum"].dump() : "";
    std::string hi = b.contains("maximum") ? b["maximum"].dump() : b.contains("exclusiveMaximum") ? b["exclusiveMaximum"].dump() + ")" : "";
    if (lo.empty() && hi.empty()) return "";
    return lo + ".." + hi;
}

void addParameters(const nlohmann::json& schema, const std::string& prefix, std::vector<EffectParameter>& out) {
    if (!schema.contains("properties")) return;
    for (auto it = schema["properties"].begin(); it != schema["properties"].end(); ++it) {
        const auto& s = it.value();
        const std::string name = prefix + it.key();
        if (s.value("type", "") == "object" && s.contains("properties")) {
            addParameters(s, name + ".", out);
            continue;
        }
        EffectParameter p;
        p.path = name;
        p.type = typeOf(s);
        p.units = s.value("x-units", "");
        p.range = rangeOf(s);
        p.description = s.value("description", "");
        p.required = !s.contains("default");
        if (!p.required) p.defaultValue = s["default"];
        p.schema = s;
        out.push_back(std::move(p));
    }
}

}  // namespace

EffectInfo describeEffect(const job::EffectPlugin& plugin) {
    EffectInfo info;
    info.name = plugin.name();
    info.version = plugin.version();
    info.summary = plugin.summary();
    info.file = plugin.file();
    info.schema = plugin.paramsSchema();
    addParameters(info.schema, "params.", info.parameters);
    return info;
}

EffectList listEffects() {
    const auto searchPath = effectSearchPath();
    EffectList list;
    for (const auto& name : job::availableEffects(searchPath)) {
        try {
            list.effects.push_back(describeEffect(*job::loadEffect(name, searchPath)));
        } catch (const std::exception& e) {
            list.skipped.emplace_back(name, e.what());
        }
    }
    return list;
}

}  // namespace celwater::pipeline
