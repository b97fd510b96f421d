# Finds every third-party library, working around the Debian 12 packaging traps listed in DEPS.md.
set(CMAKE_FIND_PACKAGE_PREFER_CONFIG ON)  # OpenVDB's find modules would shadow real configs

# The project's virtual environment holds OpenUSD's Sdf (pxr-sdf-dev) and its TBB (pxr-tbb-dev).
set(CELWATER_VENV "${PROJECT_SOURCE_DIR}/.venv" CACHE PATH "Virtual environment with pxr-sdf-dev")
file(GLOB _site "${CELWATER_VENV}/lib/python3*/site-packages")
if(CELWATER_WHEEL AND Python_EXECUTABLE)
  # The Python package builds against the pxr-sdf-dev of the Python building it (pip's build
  # environment, or the venv with --no-build-isolation), and runs against the one pip installs.
  execute_process(COMMAND "${Python_EXECUTABLE}" -c
                  "import importlib.metadata as m; print(m.distribution('pxr-sdf-dev').locate_file(''))"
                  OUTPUT_VARIABLE _site OUTPUT_STRIP_TRAILING_WHITESPACE RESULT_VARIABLE _found)
  if(NOT _found EQUAL 0)
    message(FATAL_ERROR "pxr-sdf-dev is not installed for ${Python_EXECUTABLE} (pyproject.toml lists it)")
  endif()
endif()
if(_site)
  list(APPEND CMAKE_PREFIX_PATH "${_site}" "${_site}/TBB")
  set(CELWATER_SITE_PACKAGES "${_site}" CACHE INTERNAL "")
endif()

# TBB first, so that TBB::tbb is pxr-tbb's everywhere (one TBB runtime in the process).
find_package(TBB CONFIG REQUIRED)
find_package(glm CONFIG REQUIRED)
find_package(nlohmann_json CONFIG REQUIRED)
find_package(fmt CONFIG REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(FFTW3F REQUIRED IMPORTED_TARGET fftw3f)
pkg_check_modules(XXHASH REQUIRED IMPORTED_TARGET libxxhash)
find_package(CGAL CONFIG REQUIRED)

if(CELWATER_BUILD_CLI)
  find_package(CLI11 CONFIG REQUIRED)
  find_package(valijson CONFIG REQUIRED HINTS /usr/share/cmake)
  find_package(Imath CONFIG REQUIRED)
  find_package(OpenEXR CONFIG REQUIRED)
  find_package(OpenImageIO CONFIG REQUIRED)
  # OIIO 2.4.7's target names /usr/include/opencv4, which exists only with libopencv-dev.
  get_target_property(_oiio_inc OpenImageIO::OpenImageIO INTERFACE_INCLUDE_DIRECTORIES)
  list(FILTER _oiio_inc EXCLUDE REGEX "opencv")
  set_target_properties(OpenImageIO::OpenImageIO PROPERTIES INTERFACE_INCLUDE_DIRECTORIES "${_oiio_inc}")
  # OCIO 2.1.2's config sits in /usr/share/cmake and computes its include dir as /include.
  find_package(OpenColorIO CONFIG REQUIRED HINTS /usr/share/cmake)
  set_target_properties(OpenColorIO::OpenColorIO PROPERTIES INTERFACE_INCLUDE_DIRECTORIES /usr/include)
  # OpenVDB ships only a find module.
  find_file(_findvdb FindOpenVDB.cmake PATHS /usr/lib/x86_64-linux-gnu/cmake/OpenVDB /usr/lib/cmake/OpenVDB
            /usr/local/lib/cmake/OpenVDB NO_DEFAULT_PATH)
  if(NOT _findvdb)
    message(FATAL_ERROR "FindOpenVDB.cmake not found: install libopenvdb-dev (scripts/setup-deps.sh)")
  endif()
  get_filename_component(_vdbdir "${_findvdb}" DIRECTORY)
  list(APPEND CMAKE_MODULE_PATH "${_vdbdir}")
  set(CMAKE_FIND_PACKAGE_PREFER_CONFIG OFF)
  find_package(OpenVDB REQUIRED)
  set(CMAKE_FIND_PACKAGE_PREFER_CONFIG ON)
  include(CelwaterUsd)
endif()

if(CELWATER_BUILD_TESTS)
  find_package(GTest CONFIG REQUIRED)
endif()
if(CELWATER_BUILD_BENCH)
  find_package(benchmark CONFIG REQUIRED)
endif()
