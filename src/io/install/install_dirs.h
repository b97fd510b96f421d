// celwater — the installation's folders (effect plugins, the image reader module, USD's plug-in
// resources, the command), found relative to the loaded libcelwater_core.so rather than the
// running executable: inside Python the executable is the interpreter. The build tree, an
// installed prefix and the Python package lay these out alike below the library's folder.
#ifndef CELWATER_IO_INSTALL_INSTALL_DIRS_H
#define CELWATER_IO_INSTALL_INSTALL_DIRS_H

#include <filesystem>

namespace celwater::io {

/// The folder holding the loaded libcelwater_core.so (<prefix>/lib), symlinks resolved. Empty
/// if the loader cannot say (the library was not loaded as libcelwater_core.so).
const std::filesystem::path& installLibDir();

/// <lib>/celwater/plugins: the installation's effect plugins.
std::filesystem::path installedPluginDir();
/// <lib>/celwater/celwater_image_input.so: the OpenImageIO reader module.
std::filesystem::path installedImageModule();
/// <prefix>/share/celwater/usd-plugins: the Plug resources of OpenUSD's Sdf and Ar.
std::filesystem::path installedUsdPluginInfoDir();
/// <prefix>/bin/celwater: the command, "" when the installation has none.
std::filesystem::path installedCommand();

}  // namespace celwater::io

#endif
