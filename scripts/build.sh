#!/usr/bin/env bash
# Configures and builds celwater in build/ (after installing what it needs). Idempotent; a
# no-change rebuild takes seconds. BUILD_DIR overrides the folder.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="${BUILD_DIR:-$here/build}"
bash "$here/scripts/setup-deps.sh"
# A compiler cache when there is one (setup-deps installs ccache): scripts/build-python.sh
# compiles the same sources again for the Python package, which then costs links only.
export CCACHE_BASEDIR="${CCACHE_BASEDIR:-$here}"
launcher=()
if [ -z "${CMAKE_CXX_COMPILER_LAUNCHER:-}" ] && command -v ccache >/dev/null 2>&1; then
  launcher=(-DCMAKE_C_COMPILER_LAUNCHER=ccache -DCMAKE_CXX_COMPILER_LAUNCHER=ccache)
fi
if [ ! -f "$build/CMakeCache.txt" ]; then
  cmake -S "$here" -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=Release -DPython_EXECUTABLE=/usr/bin/python3 \
    "${launcher[@]}"
fi
cmake --build "$build" -j "$(nproc)"
