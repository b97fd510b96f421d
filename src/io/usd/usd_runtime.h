// celwater — one-time set-up of OpenUSD's plugin system before the first Sdf call.
#ifndef CELWATER_IO_USD_USD_RUNTIME_H
#define CELWATER_IO_USD_USD_RUNTIME_H

#include <string>

namespace celwater::io {

/// Registers the Sdf/Ar plugInfo resources of the installation (share/celwater/usd-plugins,
/// io/install) and turns off Plug's standard search so that whatever else is installed (usd-core
/// in the same environment) cannot change what celwater writes.
/// Idempotent and thread-safe. Throws std::runtime_error if the resources are missing.
void initUsdRuntime();

/// The folder that initUsdRuntime registers (for error messages and tests).
std::string usdPluginInfoDir();

}  // namespace celwater::io

#endif
