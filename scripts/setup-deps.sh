#!/usr/bin/env bash
# Installs everything celwater needs to build, run and test on Debian 12:
# Debian packages (apt) and the project's virtual environment (.venv, from Debian's python3).
# Idempotent: a second run only checks, and takes a few seconds.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"

apt_packages=(
  build-essential cmake ninja-build pkg-config git ccache
  python3-venv python3-dev
  libopenvdb-dev libopenvdb-tools libboost-iostreams-dev python3-openvdb
  libopenimageio-dev openimageio-tools
  libopenexr-dev openexr libimath-dev libpng-dev
  libopencolorio-dev opencolorio-tools
  libcgal-dev libglm-dev libfftw3-dev libtbb-dev
  nlohmann-json3-dev libvalijson-dev libre2-dev libcli11-dev libfmt-dev libxxhash-dev
  libgtest-dev libbenchmark-dev
)

bash "$here/scripts/apt-install-missing.sh" setup "${apt_packages[@]}"

# The virtual environment must come from Debian's python3: its libpython3.11 matches the wheels.
venv="$here/.venv"
if [ ! -x "$venv/bin/python" ]; then
  echo "setup: creating $venv from /usr/bin/python3"
  /usr/bin/python3 -m venv "$venv"
fi
stamp="$venv/.celwater-requirements"
if ! cmp -s "$here/scripts/requirements.txt" "$stamp" 2>/dev/null; then
  echo "setup: installing Python packages into .venv"
  "$venv/bin/pip" install -q --disable-pip-version-check -r "$here/scripts/requirements.txt"
  cp "$here/scripts/requirements.txt" "$stamp"
fi
