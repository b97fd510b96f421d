// celwater — finds and loads effect plugins: `<dir>/<effect>.so` in each folder of
// $CELWATER_PLUGIN_PATH (colon-separated, searched first), then the installation's plugin folder
// (<prefix>/lib/celwater/plugins, io/install). A module that is missing,
// lacks the entry point, was built for another interface version, or throws, gives a clear error.
#ifndef CELWATER_JOB_PLUGIN_LOADER_H
#define CELWATER_JOB_PLUGIN_LOADER_H

#include <celwater/effect.h>

#include <nlohmann/json.hpp>

#include <filesystem>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

namespace celwater::job {

class PluginError : public std::runtime_error {
public:
    using std::runtime_error::runtime_error;
};

/// A loaded module. Keeps the shared object open for as long as it (or an Effect it made) lives.
class EffectPlugin {
public:
    ~EffectPlugin();
    EffectPlugin(const EffectPlugin&) = delete;
    EffectPlugin& operator=(const EffectPlugin&) = delete;

    const std::string& name() const { return mName; }
    const std::string& summary() const { return mSummary; }
    const std::string& version() const { return mVersion; }  ///< "" = unversioned
    const std::filesystem::path& file() const { return mFile; }
    const nlohmann::json& paramsSchema() const { return mSchema; }

    /// Calls the module's factory; an exception inside becomes a PluginError naming the effect.
    std::unique_ptr<Effect> create(const EffectContext& context) const;

    /// Loads one module file. Throws PluginError.
    static std::shared_ptr<EffectPlugin> load(const std::filesystem::path& file);

private:
    EffectPlugin() = default;
    void* mHandle = nullptr;
    const EffectModule* mModule = nullptr;
    std::string mName;
    std::string mSummary;
    std::string mVersion;
    std::filesystem::path mFile;
    nlohmann::json mSchema;
};

/// The folders searched, in order: $CELWATER_PLUGIN_PATH's entries (given here), then the
/// installation's plugin folder (given here too; "" = none).
std::vector<std::filesystem::path> pluginSearchPath(const std::string& envPluginPath,
                                                    const std::filesystem::path& installedDir);

/// Loads `file` in a child process first (fork, then EffectPlugin::load there): a module that
/// crashes, aborts or hangs (more than `timeoutSeconds`) while loading takes only the child down.
/// Returns "" if it loads, else why not (the PluginError's text, or "crashed while loading
/// (signal 11)", "did not finish loading within 10 s").
std::string probeModule(const std::filesystem::path& file, int timeoutSeconds = 10);

/// Loads the effect `name` from the first folder that has `<name>.so`, after probeModule() said
/// it loads; a module file loaded before in this process is answered from memory (a long-lived
/// host renders many jobs: no probe and no second load each time). Throws PluginError listing the folders searched and the effects found there, or
/// naming the module that cannot load.
std::shared_ptr<EffectPlugin> loadEffect(const std::string& name,
                                         const std::vector<std::filesystem::path>& searchPath);

/// Names of all effects found (first folder wins for duplicates), sorted.
std::vector<std::string> availableEffects(const std::vector<std::filesystem::path>& searchPath);

}  // namespace celwater::job

#endif
