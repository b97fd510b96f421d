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
# Each venv is (re)filled when its requirements file changed since it was last installed.
install_requirements() {  # VENV REQUIREMENTS
  local stamp="$1/.celwater-requirements"
  if ! cmp -s "$2" "$stamp" 2>/dev/null; then
    echo "setup: installing Python packages into $(basename "$1")"
    "$1/bin/pip" install -q --disable-pip-version-check -r "$2"
    cp "$2" "$stamp"
  fi
}
install_requirements "$venv" "$here/scripts/requirements.txt"

# Blender's Python as a lighter has it (bpy and NumPy, no usd-core): the Blender tests run the
# helper there (scripts/requirements-blender.txt).
blender_venv="$here/.venv-blender"
if [ ! -x "$blender_venv/bin/python" ]; then
  echo "setup: creating $blender_venv from /usr/bin/python3"
  /usr/bin/python3 -m venv "$blender_venv"
fi
install_requirements "$blender_venv" "$here/scripts/requirements-blender.txt"
