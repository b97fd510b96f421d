#!/usr/bin/env bash
# Builds the libFuzzer targets of tests/fuzz with clang (installed here if missing: the normal
# build does not need it) in build-fuzz/, then runs each target for FUZZ_SECONDS (default 600),
# one after another, starting from the checked-in corpus. New inputs go to
# build-fuzz/fuzz/corpus-<target>/, crashes, hangs and leaks to build-fuzz/fuzz/findings-<target>/,
# the log to build-fuzz/fuzz/<target>.log.
#   bash scripts/fuzz.sh                 # all targets: job framespec ocio
#   FUZZ_SECONDS=60 bash scripts/fuzz.sh framespec
# BUILD_DIR overrides the folder. A finding worth keeping goes into tests/fuzz/corpus/<target>/
# (small files), so the normal test suite replays it (ctest -R fuzz_corpus).
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
build="${BUILD_DIR:-$here/build-fuzz}"
seconds="${FUZZ_SECONDS:-600}"
bash "$here/scripts/setup-deps.sh"

fuzz_packages=(clang-14 libclang-rt-14-dev llvm-14)
bash "$here/scripts/apt-install-missing.sh" fuzz "${fuzz_packages[@]}"

if [ ! -f "$build/CMakeCache.txt" ]; then
  cmake -S "$here" -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=Release \
    -DCMAKE_C_COMPILER=clang-14 -DCMAKE_CXX_COMPILER=clang++-14 -DCELWATER_FUZZ=ON \
    -DCELWATER_BUILD_TESTS=OFF -DCELWATER_BUILD_PLUGINS=OFF -DCELWATER_BUILD_BENCH=OFF \
    -DPython_EXECUTABLE=/usr/bin/python3
fi
targets=("$@")
[ ${#targets[@]} -eq 0 ] && targets=(job framespec ocio)
build_targets=()
for t in "${targets[@]}"; do build_targets+=("celwater_fuzz_$t"); done
cmake --build "$build" -j "$(nproc)" --target "${build_targets[@]}"

export ASAN_OPTIONS="${ASAN_OPTIONS:-detect_leaks=1:abort_on_error=1}"
export UBSAN_OPTIONS="${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}"
status=0
for t in "${targets[@]}"; do
  out="$build/fuzz"
  mkdir -p "$out/corpus-$t" "$out/findings-$t"
  echo "fuzz: $t for ${seconds}s"
  # -timeout: an input taking longer than 25 s counts as a hang (the machine may be shared);
  # -max_len: job files are small.
  if ! "$out/celwater_fuzz_$t" -max_total_time="$seconds" -timeout=25 -rss_limit_mb=2048 \
      -max_len=16384 -print_final_stats=1 -artifact_prefix="$out/findings-$t/" \
      "$out/corpus-$t" "$here/tests/fuzz/corpus/$t" > "$out/$t.log" 2>&1; then
    echo "fuzz: $t found a problem: see $out/$t.log and $out/findings-$t/"
    status=1
  fi
  grep -E "^stat::number_of_executed_units|^stat::new_units_added|^Done|ERROR" "$out/$t.log" || true
done
exit $status
