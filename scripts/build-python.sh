#!/usr/bin/env bash
# Builds and installs the Python package (pyproject.toml: `pip install .`) into the project's
# .venv, after scripts/build.sh: the same sources and compiler as build/, in build-wheel/ (kept
# between runs, so a second install rebuilds what changed; with ccache, from build/'s objects).
# BUILD_DIR as for build.sh; the package's build folder is BUILD_DIR-wheel.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="${BUILD_DIR:-$here/build}"
BUILD_DIR="$build" bash "$here/scripts/build.sh"
export CCACHE_BASEDIR="${CCACHE_BASEDIR:-$here}"
# The compilers build/ was configured with (scikit-build-core would take Python's, a different
# name of the same compiler, which the compiler cache counts as another).
cache="$build/CMakeCache.txt"
export CC="$(sed -n 's/^CMAKE_C_COMPILER:[A-Z]*=//p' "$cache")"
export CXX="$(sed -n 's/^CMAKE_CXX_COMPILER:[A-Z]*=//p' "$cache")"
defines=()
launcher="$(sed -n 's/^CMAKE_CXX_COMPILER_LAUNCHER:[A-Z]*=//p' "$cache")"
[ -n "$launcher" ] && defines+=(--config-settings=cmake.define.CMAKE_CXX_COMPILER_LAUNCHER="$launcher"
                                --config-settings=cmake.define.CMAKE_C_COMPILER_LAUNCHER="$launcher")
"$here/.venv/bin/pip" install -q --disable-pip-version-check --no-build-isolation --no-deps \
  --config-settings=build-dir="${build%/}-wheel" "${defines[@]}" "$here"
