#!/usr/bin/env bash
# Builds everything with AddressSanitizer and UndefinedBehaviorSanitizer in build-sanitize/ (its
# own folder; BUILD_DIR overrides it) and runs the whole test suite against it: ctest (unit tests,
# fuzz corpus replay) and the pytest suites. Sanitizer reports are written to
# build-sanitize/sanitizer-logs/ (the CLI tests capture stderr, so reports go to files) and the
# script fails if there is any. Extra arguments go to pytest (e.g. tests/cli -k bad).
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="${BUILD_DIR:-$here/build-sanitize}"
bash "$here/scripts/setup-deps.sh"
flags="-fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer"
if [ ! -f "$build/CMakeCache.txt" ]; then
  # -O1 -g1: line numbers in the reports at a fraction of -O2 -g's compile time (the USD and
  # OpenVDB headers are heavy), and tests still run at a usable speed.
  cmake -S "$here" -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
    -DCMAKE_C_FLAGS_RELWITHDEBINFO="-O1 -g1 -DNDEBUG" -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1 -g1 -DNDEBUG" \
    -DCMAKE_C_FLAGS="$flags" -DCMAKE_CXX_FLAGS="$flags" \
    -DCMAKE_EXE_LINKER_FLAGS="-fsanitize=address,undefined" \
    -DCMAKE_SHARED_LINKER_FLAGS="-fsanitize=address,undefined" \
    -DCMAKE_MODULE_LINKER_FLAGS="-fsanitize=address,undefined" \
    -DCELWATER_BUILD_BENCH=OFF -DPython_EXECUTABLE=/usr/bin/python3
fi
cmake --build "$build" -j "$(nproc)"

logs="$build/sanitizer-logs"
rm -rf "$logs"
mkdir -p "$logs"
# Leaks are not checked: the USD, OCIO and TBB singletons are never freed by design.
export ASAN_OPTIONS="detect_leaks=0:log_path=$logs/asan:exitcode=86"
export UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1:log_path=$logs/ubsan"
status=0
(cd "$build" && ctest --output-on-failure) || status=1
CELWATER_BUILD_DIR="$build" "$here/.venv/bin/python" -m pytest -q "${@:-tests}" || status=1
if compgen -G "$logs/*" > /dev/null; then
  echo "sanitize: sanitizer reports in $logs:"
  head -n 40 "$logs"/* || true
  status=1
else
  echo "sanitize: no sanitizer reports"
fi
exit $status
