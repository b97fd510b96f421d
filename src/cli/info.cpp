// celwater validate / celwater effects.
#include "cli/commands.h"
#include "cli/estimate.h"

#include "core/framespec/framespec.h"

#include <fmt/format.h>

#include <algorithm>
#include <cstdio>

namespace celwater::cli {

int runValidate(const ValidateOptions& v) {
    const CommonOptions& o = v.common;
    try {
        pipeline::PreparedJob p =
            pipeline::prepareJob(pipeline::JobSource::fromFile(o.jobFile), o.overrides, o.ocioConfig);
        // Let the effect read its params too: problems it finds are bad input as well.
        std::unique_ptr<Effect> effect = pipeline::createEffect(p);
        // The frames are checked before anything is said to be ok.
        const std::vector<int> frames = pipeline::selectFrames(v.frames, p.job.frameList());
        if (o.verbosity != Verbosity::Quiet)
            std::printf("%s: ok: job '%s', effect %s, frames %s (%zu), working space %s\n", o.jobFile.c_str(),
                        p.job.name.c_str(), p.job.effect.c_str(), formatFrameList(p.job.frameList()).c_str(),
                        p.job.frameList().size(), p.color->workingSpace().c_str());
        if (o.verbosity == Verbosity::Verbose) std::printf("%s\n", p.job.document.dump(2).c_str());
        if (v.estimate) {
            std::fflush(stdout);
            return runEstimate(p, *effect, frames, v);
        }
        return kExitOk;
    } catch (const job::JobError& e) {
        printBadInput(e, o.jobFile);
    } catch (const job::PluginError& e) {
        printErrors({e.what()}, o.jobFile);
    }
    return kExitBadInput;
}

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

void printTable(const nlohmann::json& schema, const std::string& prefix) {
    if (!schema.contains("properties")) return;
    for (auto it = schema["properties"].begin(); it != schema["properties"].end(); ++it) {
        const auto& s = it.value();
        const std::string name = prefix + it.key();
        if (s.value("type", "") == "object" && s.contains("properties")) {
            printTable(s, name + ".");
            continue;
        }
        std::string def = s.contains("default") ? s["default"].dump() : "(required)";
        std::string units = s.value("x-units", "");
        std::printf("  %-34s %-18s %-10s %-22s %-12s %s\n", name.c_str(), typeOf(s).c_str(), units.c_str(),
                    def.c_str(), rangeOf(s).c_str(), s.value("description", "").c_str());
    }
}

}  // namespace

int runEffects(const std::optional<std::string>& name, Verbosity verbosity) {
    const auto searchPath = pipeline::effectSearchPath();
    if (!name) {
        for (const auto& n : job::availableEffects(searchPath)) {
            try {
                auto plugin = job::loadEffect(n, searchPath);
                std::printf("%-12s %s\n", n.c_str(), plugin->summary().c_str());
                if (verbosity == Verbosity::Verbose) std::printf("%-12s   %s\n", "", plugin->file().c_str());
            } catch (const std::exception& e) {
                // A broken module elsewhere on the path must not stop the listing: warn, name it.
                std::fprintf(stderr, "celwater: warning: effect module '%s' skipped: %s\n", n.c_str(), e.what());
            }
        }
        return kExitOk;
    }
    // The same rule as a job's `effect`: a name, not a path (no "../", no "/").
    const bool plainName = !name->empty() && name->size() <= 64 &&
                           std::all_of(name->begin(), name->end(), [](char c) {
                               return (c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '_';
                           });
    if (!plainName) {
        printErrors({fmt::format("effects {}: expected an effect name (at most 64 letters, digits or '_')",
                                 job::printableText(*name, 60))});
        return kExitBadInput;
    }
    try {
        auto plugin = job::loadEffect(*name, searchPath);
        std::printf("%s - %s\n", plugin->name().c_str(), plugin->summary().c_str());
        if (verbosity == Verbosity::Verbose) std::printf("module: %s\n", plugin->file().c_str());
        std::printf("\n  %-34s %-18s %-10s %-22s %-12s %s\n", "parameter", "type", "units", "default", "range",
                    "description");
        printTable(plugin->paramsSchema(), "params.");
        return kExitOk;
    } catch (const job::PluginError& e) {
        printErrors({e.what()});
        return kExitBadInput;
    }
}

}  // namespace celwater::cli
