#!/usr/bin/env bash
# The one command for celwater's benchmarks:
#   bash bench/run.sh [--with-blender] [--quick] [--only=NAME]
# Builds (scripts/build.sh), runs celwater_bench (in-process effect timings), times whole
# `celwater render` runs, and with --with-blender installs Debian's blender (if missing) and runs
# the Blender peers. Prints a table and writes bench/results/latest.md and latest.json.
# --only=NAME runs only the figures whose name contains NAME (e.g. --only=longshore).
# BUILD_DIR overrides the build folder (as for scripts/build.sh).
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="${BUILD_DIR:-$here/build}"

with_blender=0
py_args=()
for arg in "$@"; do
  case "$arg" in
    --with-blender) with_blender=1; py_args+=(--with-blender) ;;
    --quick) py_args+=(--quick) ;;
    --only=*) py_args+=(--only "${arg#--only=}") ;;
    -h|--help) sed -n '2,8p' "${BASH_SOURCE[0]}" | sed 's/^# \{0,1\}//'; exit 0 ;;
    *) echo "bench/run.sh: unknown option '$arg' (try --help)" >&2; exit 2 ;;
  esac
done

BUILD_DIR="$build" bash "$here/scripts/build.sh"
# A build folder configured with CELWATER_BUILD_BENCH=OFF has no celwater_bench: turn it on.
if [ ! -x "$build/bin/celwater_bench" ]; then
  echo "bench: configuring $build with CELWATER_BUILD_BENCH=ON"
  cmake -S "$here" -B "$build" -DCELWATER_BUILD_BENCH=ON >/dev/null
  cmake --build "$build" -j "$(nproc)" --target celwater_bench
fi

if [ "$with_blender" -eq 1 ] && ! command -v blender >/dev/null 2>&1; then
  SUDO=""; [ "$(id -u)" -ne 0 ] && SUDO="sudo"
  if ! apt-cache policy blender 2>/dev/null | grep -q 'Candidate: [0-9]'; then
    echo "bench: apt-get update (blender is unknown to apt)"
    $SUDO apt-get update -qq
  fi
  echo "bench: installing Debian's blender (a few minutes)"
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq blender
fi

python="$here/.venv/bin/python"
[ -x "$python" ] || python=python3
exec "$python" "$here/bench/run_bench.py" --build-dir "$build" "${py_args[@]}"
