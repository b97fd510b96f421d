#!/usr/bin/env bash
# README command 2 (and what CI runs): installs what is needed, builds (the command and the Python
# package), runs every test — the GoogleTest unit tests through ctest, then the integration, CLI
# and Python tests with pytest, which read every output with its own library's reader (usd-core,
# vdb_print, OpenEXR, OIIO, OpenColorIO).
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
export BUILD_DIR="${BUILD_DIR:-$here/build}"
bash "$here/scripts/build-python.sh"   # build.sh, then the Python package into .venv
(cd "$BUILD_DIR" && ctest --output-on-failure)
export CELWATER_BUILD_DIR="$BUILD_DIR"
cd "$here"
"$here/.venv/bin/python" -m pytest -q tests plugins "$@"
