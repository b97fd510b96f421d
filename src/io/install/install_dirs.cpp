#include "io/install/install_dirs.h"

#include <dlfcn.h>
#include <link.h>

#include <mutex>
#include <system_error>

namespace celwater::io {

namespace fs = std::filesystem;

const fs::path& installLibDir() {
    static std::once_flag once;
    static fs::path dir;
    std::call_once(once, [] {
        // Asked of the loader by soname: whoever loaded the library (the command's RPATH, the
        // Python module's, a test binary's), this is the file it got.
        void* handle = ::dlopen(CELWATER_CORE_SONAME, RTLD_LAZY | RTLD_NOLOAD);
        if (!handle) return;
        const link_map* map = nullptr;
        if (::dlinfo(handle, RTLD_DI_LINKMAP, &map) == 0 && map && map->l_name && *map->l_name) {
            std::error_code ec;
            const fs::path file = fs::weakly_canonical(fs::path(map->l_name), ec);
            if (!ec) dir = file.parent_path();
        }
        ::dlclose(handle);
    });
    return dir;
}

namespace {

fs::path belowLib(const char* relative) {
    const fs::path& lib = installLibDir();
    return lib.empty() ? fs::path() : (lib / relative).lexically_normal();
}

}  // namespace

fs::path installedPluginDir() { return belowLib(CELWATER_LIB_TO_PLUGINS); }
fs::path installedImageModule() { return belowLib(CELWATER_LIB_TO_MODULES "/celwater_image_input.so"); }
fs::path installedUsdPluginInfoDir() { return belowLib(CELWATER_LIB_TO_PLUGINFO); }

fs::path installedCommand() {
    const fs::path command = belowLib(CELWATER_LIB_TO_BIN "/celwater");
    std::error_code ec;
    return !command.empty() && fs::is_regular_file(command, ec) ? command : fs::path();
}

}  // namespace celwater::io
