// celwater validate / celwater effects.
#include "cli/commands.h"
#include "cli/estimate.h"

#include "pipeline/effects.h"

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

int runEffects(const std::optional<std::string>& name, Verbosity verbosity) {
    if (!name) {
        const pipeline::EffectList list = pipeline::listEffects();
        // A broken module elsewhere on the path must not stop the listing: warn, name it.
        for (const auto& [skipped, why] : list.skipped)
            std::fprintf(stderr, "celwater: warning: effect module '%s' skipped: %s\n", skipped.c_str(), why.c_str());
        for (const pipeline::EffectInfo& e : list.effects) {
            std::printf("%-12s %s\n", e.name.c_str(), e.summary.c_str());
            if (verbosity == Verbosity::Verbose) std::printf("%-12s   %s\n", "", e.file.c_str());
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
        const pipeline::EffectInfo e = pipeline::describeEffect(*job::loadEffect(*name, pipeline::effectSearchPath()));
        std::printf("%s - %s\n", e.name.c_str(), e.summary.c_str());
        if (verbosity == Verbosity::Verbose) std::printf("module: %s\n", e.file.c_str());
        std::printf("\n  %-34s %-18s %-10s %-22s %-12s %s\n", "parameter", "type", "units", "default", "range",
                    "description");
        for (const pipeline::EffectParameter& p : e.parameters)
            std::printf("  %-34s %-18s %-10s %-22s %-12s %s\n", p.path.c_str(), p.type.c_str(), p.units.c_str(),
                        p.required ? "(required)" : p.defaultValue.dump().c_str(), p.range.c_str(),
                        p.description.c_str());
        return kExitOk;
    } catch (const job::PluginError& e) {
        printErrors({e.what()});
        return kExitBadInput;
    }
}

}  // namespace celwater::cli
