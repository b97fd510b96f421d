#include "io/usd/usd_runtime.h"

#include <pxr/plug/registry.h>

#include <cstdlib>
#include <filesystem>
#include <mutex>
#include <stdexcept>

#include <unistd.h>

namespace celwater::io {

namespace fs = std::filesystem;

std::string usdPluginInfoDir() {
    // <prefix>/bin/celwater -> <prefix>/share/celwater/usd-plugins (same in the build tree).
    std::error_code ec;
    fs::path exe = fs::read_symlink("/proc/self/exe", ec);
    if (ec) return {};
    return (exe.parent_path().parent_path() / CELWATER_PLUGINFO_SUBDIR).string();
}

void initUsdRuntime() {
    static std::once_flag once;
    static std::string error;
    std::call_once(once, [] {
        ::setenv("PXR_DISABLE_STANDARD_PLUG_SEARCH_PATH", "1", 1);
        const std::string dir = usdPluginInfoDir();
        if (dir.empty() || !fs::exists(fs::path(dir) / "sdf" / "resources" / "plugInfo.json")) {
            error = "USD plug-in resources not found in '" + dir + "' (is the installation complete?)";
            return;
        }
        pxr::PlugRegistry::GetInstance().RegisterPlugins(dir + "/*/resources/");
    });
    if (!error.empty()) throw std::runtime_error(error);
}

}  // namespace celwater::io
