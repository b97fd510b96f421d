#include "io/usd/usd_runtime.h"

#include "io/install/install_dirs.h"

#include <pxr/plug/registry.h>

#include <cstdlib>
#include <filesystem>
#include <mutex>
#include <stdexcept>

#include <unistd.h>

namespace celwater::io {

namespace fs = std::filesystem;

std::string usdPluginInfoDir() { return installedUsdPluginInfoDir().string(); }

void initUsdRuntime() {
    static std::once_flag once;
    static std::string error;
    std::call_once(once, [] {
        const std::string dir = usdPluginInfoDir();
        if (dir.empty() || !fs::exists(fs::path(dir) / "sdf" / "resources" / "plugInfo.json")) {
            error = "USD plug-in resources not found in '" + dir + "' (is the installation complete?)";
            return;
        }
        // Plug reads the variable once, at its first look-up of plugins (GetAllPlugins here).
        // It is put back afterwards: in a host with a USD of its own (Blender) the process's
        // environment is the host's, and its USD has not necessarily looked yet.
        const char* before = std::getenv("PXR_DISABLE_STANDARD_PLUG_SEARCH_PATH");
        const std::string saved = before ? before : "";
        ::setenv("PXR_DISABLE_STANDARD_PLUG_SEARCH_PATH", "1", 1);
        pxr::PlugRegistry& registry = pxr::PlugRegistry::GetInstance();
        registry.RegisterPlugins(dir + "/*/resources/");
        registry.GetAllPlugins();
        if (before) ::setenv("PXR_DISABLE_STANDARD_PLUG_SEARCH_PATH", saved.c_str(), 1);
        else ::unsetenv("PXR_DISABLE_STANDARD_PLUG_SEARCH_PATH");
    });
    if (!error.empty()) throw std::runtime_error(error);
}

}  // namespace celwater::io
