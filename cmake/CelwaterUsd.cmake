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
# files; the binary registers this folder. Each becomes a "resource" plugin without a
# LibraryPath: libPxrSdf and libPxrAr are linked, so their types are defined when Plug looks, and
# Plug has no library to open. (Opening one through TfDlopen would, inside a Python process — the
# Python module — import the libraries' Python bindings: another USD's `pxr` if one is installed,
# else a warning per library.) Nothing in the files names a folder, so the build tree, an
# installation and the Python package use the same copy.
set(CELWATER_USD_PLUGINFO_DIR "${PROJECT_BINARY_DIR}/${CMAKE_INSTALL_DATADIR}/celwater/usd-plugins")
foreach(_lib sdf ar)
  file(READ "${_site}/pxr-${_lib}/pluginfo/${_lib}/resources/plugInfo.json" _info)
  string(REGEX REPLACE "\"LibraryPath\"[ ]*:[ ]*\"[^\"]*\",?[ ]*" "" _info "${_info}")
  string(REGEX REPLACE "\"Type\"[ ]*:[ ]*\"library\"" "\"Type\": \"resource\"" _info "${_info}")
  file(WRITE "${CELWATER_USD_PLUGINFO_DIR}/${_lib}/resources/plugInfo.json" "${_info}")
endforeach()

# RPATH (not RUNPATH) so that indirect libPxr* dependencies resolve too.
file(GLOB _pxr_libdirs LIST_DIRECTORIES true "${_site}/pxr-*/lib")
set(CELWATER_USD_RPATH "${CELWATER_TBB_SHIM_DIR};${_pxr_libdirs};${_site}/TBB/lib")
set(_pxr_site_libdirs "")  # the same folders relative to site-packages (the Python package's)
foreach(_dir ${_pxr_libdirs} "${_site}/TBB/lib")
  file(RELATIVE_PATH _rel "${_site}" "${_dir}")
  list(APPEND _pxr_site_libdirs "${_rel}")
endforeach()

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

# celwater_use_usd_rpath(target [FROM dir]): the build and install RPATH of a binary that loads
# Sdf, installed in `dir` of the prefix (default bin). Installed, it finds the installation's
# lib/ relatively, and OpenUSD's libraries where this build found them — or, in the Python
# package (CELWATER_WHEEL: the prefix is site-packages/celwater), in the same site-packages,
# where pip installs the pxr-sdf-dev it depends on.
function(celwater_use_usd_rpath target)
  cmake_parse_arguments(ARG "" "FROM" "" ${ARGN})
  if(NOT ARG_FROM)
    set(ARG_FROM ${CMAKE_INSTALL_BINDIR})
  endif()
  file(RELATIVE_PATH _to_prefix "/prefix/${ARG_FROM}" "/prefix")
  set(_origin "$ORIGIN")
  if(_to_prefix)
    set(_origin "$ORIGIN/${_to_prefix}")
  endif()
  set(_rpath "${_origin}/${CMAKE_INSTALL_LIBDIR}/celwater/tbb;${_origin}/${CMAKE_INSTALL_LIBDIR}")
  if(CELWATER_WHEEL)
    foreach(_dir ${_pxr_site_libdirs})
      list(APPEND _rpath "${_origin}/../${_dir}")
    endforeach()
  else()
    list(APPEND _rpath ${_pxr_libdirs} "${_site}/TBB/lib")
  endif()
  set_target_properties(${target} PROPERTIES
    BUILD_RPATH "${CELWATER_USD_RPATH};${PROJECT_BINARY_DIR}/${CMAKE_INSTALL_LIBDIR}"
    INSTALL_RPATH "${_rpath}")
endfunction()
