cmake_minimum_required(VERSION 3.22)
project(celwater VERSION 0.1.0 LANGUAGES C CXX
        DESCRIPTION "Procedural cel-look water caches (USD, EXR, OpenVDB) for VFX pipelines")

# Each option guards one part; core builds with all of them off.
option(CELWATER_BUILD_CLI "Build the celwater command-line tool (needs USD, EXR, VDB, OCIO)" ON)
option(CELWATER_BUILD_PLUGINS "Build the effect plugins in plugins/" ON)
option(CELWATER_BUILD_TESTS "Build the unit tests" ON)
option(CELWATER_BUILD_BENCH "Build the benchmarks in bench/" ON)
option(CELWATER_FUZZ "Build the libFuzzer targets in tests/fuzz (needs clang; scripts/fuzz.sh)" OFF)
# `pip install .` (scikit-build-core, which defines SKBUILD): the install is the Python package's
# folder site-packages/celwater, found relative to the pxr-sdf-dev it depends on (README, "Python").
if(SKBUILD)
  set(CELWATER_WHEEL ON)
endif()
option(CELWATER_WHEEL "Lay the install out as the Python package (pip install . sets it)" OFF)
option(CELWATER_BUILD_PYTHON "Build the Python module celwater._celwater (needs pybind11)" ${CELWATER_WHEEL})

set(CMAKE_CXX_STANDARD 17)  # OpenVDB 10 needs 17
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
# Results must not depend on the CPU: no -ffast-math, no FMA contraction across machines.
add_compile_options(-ffp-contract=off)

# Build-tree layout mirrors the installed one, so the binary finds plugins the same way in both.
include(GNUInstallDirs)
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/${CMAKE_INSTALL_BINDIR})
set(CMAKE_LIBRARY_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/${CMAKE_INSTALL_LIBDIR})
set(CELWATER_PLUGIN_SUBDIR ${CMAKE_INSTALL_LIBDIR}/celwater/plugins)

list(APPEND CMAKE_MODULE_PATH ${PROJECT_SOURCE_DIR}/cmake)
include(CelwaterDependencies)
include(CelwaterEmbed)
include(CelwaterEffect)

add_subdirectory(src/core)
if(CELWATER_BUILD_CLI)
  add_subdirectory(src/io)
  add_subdirectory(src/job)
  add_subdirectory(src/pipeline)
  add_subdirectory(src/cli)
  if(CELWATER_BUILD_PYTHON)
    add_subdirectory(src/python)
  endif()
endif()
if(CELWATER_BUILD_PLUGINS)
  # Globbed: a new effect touches only its own folder.
  file(GLOB _effect_dirs LIST_DIRECTORIES true ${PROJECT_SOURCE_DIR}/plugins/*)
  foreach(_dir ${_effect_dirs})
    if(EXISTS ${_dir}/CMakeLists.txt)
      add_subdirectory(${_dir})
    endif()
  endforeach()
endif()
if(CELWATER_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(CELWATER_FUZZ AND NOT CELWATER_BUILD_TESTS)
  add_subdirectory(tests/fuzz)  # with the tests, tests/CMakeLists.txt adds it
endif()
if(CELWATER_BUILD_BENCH)
  add_subdirectory(bench)
endif()

include(CelwaterInstall)
