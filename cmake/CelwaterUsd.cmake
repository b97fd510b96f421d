# OpenUSD's C++ Sdf from PyPI's pxr-sdf-dev wheels (recipe in DEPS.md "USD: OpenUSD's Sdf from PyPI").
# Provides the target celwater::usd_runtime that a USD-writing executable links, and
#   CELWATER_USD_PLUGINFO_DIR   build-tree folder of Plug resources (registered at run time)
#   CELWATER_TBB_SHIM_DIR       build-tree folder with libtbb.so.12 -> pxr-tbb's libtbb.so
find_package(pxr-sdf CONFIG REQUIRED)
find_package(Python 3.11 REQUIRED COMPONENTS Development)  # Sdf calls Py* without linking libpython

set(_site "${CELWATER_SITE_PACKAGES}")
if(NOT _site)
  message(FATAL_ERROR "pxr-sdf-dev's site-packages not found under ${CELWATER_VENV}: run scripts/setup-deps.sh")
endif()

# One TBB runtime: Debian's libopenvdb needs libtbb.so.12, pxr-tbb ships libtbb.so (2023.1,
# binary compatible). A symlink first in the RPATH makes both resolve to pxr-tbb's.
set(CELWATER_TBB_SHIM_DIR "${PROJECT_BINARY_DIR}/${CMAKE_INSTALL_LIBDIR}/celwater/tbb")
file(MAKE_DIRECTORY "${CELWATER_TBB_SHIM_DIR}")
file(CREATE_LINK "${_site}/TBB/lib/libtbb.so" "${CELWATER_TBB_SHIM_DIR}/libtbb.so.12" SYMBOLIC)

# Plug resources: the -dev wheels lack the layout Plug searches, so copy the two plugInfo.json
# files with "LibraryPath" pointing at the real libraries; the binary registers this folder.
set(CELWATER_USD_PLUGINFO_DIR "${PROJECT_BINARY_DIR}/${CMAKE_INSTALL_DATADIR}/celwater/usd-plugins")
foreach(_lib sdf ar)
  set(_libname "Sdf")
  if(_lib STREQUAL "ar")
    set(_libname "Ar")
  endif()
  file(READ "${_site}/pxr-${_lib}/pluginfo/${_lib}/resources/plugInfo.json" _info)
  string(REGEX REPLACE "\"LibraryPath\"[ ]*:[ ]*\"[^\"]*\""
         "\"LibraryPath\": \"${_site}/pxr-${_lib}/lib/libPxr${_libname}.so\"" _info "${_info}")
  file(WRITE "${CELWATER_USD_PLUGINFO_DIR}/${_lib}/resources/plugInfo.json" "${_info}")
endforeach()

# RPATH (not RUNPATH) so that indirect libPxr* dependencies resolve too.
file(GLOB _pxr_libdirs LIST_DIRECTORIES true "${_site}/pxr-*/lib")
set(CELWATER_USD_RPATH "${CELWATER_TBB_SHIM_DIR};${_pxr_libdirs};${_site}/TBB/lib")

# celwater::usd: Sdf and what it needs, for the code that writes USD (io). celwater::usd_runtime
# adds libpython, which an executable must link; the Python module must not (its Py* symbols are
# the interpreter's: a second libpython in the process would be a second interpreter).
add_library(celwater_usd INTERFACE)
add_library(celwater::usd ALIAS celwater_usd)
target_link_libraries(celwater_usd INTERFACE pxr::sdf pxr::plug pxr::tf TBB::tbb)
target_link_options(celwater_usd INTERFACE -Wl,--disable-new-dtags)
# pxr/tf includes <ext/hash_set>, which warns on every TU.
target_compile_options(celwater_usd INTERFACE -Wno-deprecated)
add_library(celwater_usd_runtime INTERFACE)
add_library(celwater::usd_runtime ALIAS celwater_usd_runtime)
target_link_libraries(celwater_usd_runtime INTERFACE celwater::usd Python::Python)

# celwater_use_usd_rpath(target): the build and install RPATH of an executable that loads Sdf.
function(celwater_use_usd_rpath target)
  set_target_properties(${target} PROPERTIES
    BUILD_RPATH "${CELWATER_USD_RPATH};${PROJECT_BINARY_DIR}/${CMAKE_INSTALL_LIBDIR}"
    INSTALL_RPATH "$ORIGIN/../${CMAKE_INSTALL_LIBDIR}/celwater/tbb;$ORIGIN/../${CMAKE_INSTALL_LIBDIR};${_pxr_libdirs};${_site}/TBB/lib")
endfunction()
