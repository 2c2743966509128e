#!/usr/bin/env bash
# The test command: installs what is missing, checks formatting, builds with
# -Wall -Wextra -Werror and runs every test through CTest (unit and physics
# tests, CLI tests, the notebooks executed headless); then runs the unit
# tests again under AddressSanitizer + UndefinedBehaviorSanitizer, and each
# libFuzzer target for a bounded time. Any failure, sanitizer report or
# fuzzer crash fails the run.
#   HSD_FUZZ_SECONDS  seconds per fuzz target (default 30)
#   HSD_SKIP_SANITIZERS=1, HSD_SKIP_FUZZ=1  skip those passes (local use)
set -euo pipefail
cd "$(dirname "$0")/.."
jobs="$(nproc)"

bash tools/setup.sh

echo "test: clang-format --dry-run -Werror" >&2
git ls-files -- '*.h' '*.cc' | xargs clang-format --dry-run -Werror

# CTest starts the longest tests first when it knows their cost; a fresh
# build folder gets the checked-in figures (tools/test_costs.sh).
seed_costs() {  # build folder, tests/ctest_costs/ file
  local data="$1/Testing/Temporary/CTestCostData.txt"
  if [ ! -f "$data" ]; then
    mkdir -p "$(dirname "$data")"
    awk '!/^#/ { print $1, 1, $2 }' "$2" > "$data"
  fi
}

build_dir="${HSD_BUILD_DIR:-build}"
seed_costs "$build_dir" tests/ctest_costs/release.txt
ctest --test-dir "$build_dir" --output-on-failure -j "$jobs"

if [ "${HSD_SKIP_SANITIZERS:-0}" != 1 ]; then
  echo "test: AddressSanitizer + UndefinedBehaviorSanitizer build" >&2
  cmake -S . -B build-asan -DCMAKE_BUILD_TYPE=Debug -DHSD_SANITIZE=ON \
    -DHSD_BUILD_BENCH=OFF >/dev/null
  cmake --build build-asan -j "$jobs"
  exclude="$(sed -e 's/#.*//' -e 's/[[:space:]]*$//' tests/sanitizer_excluded.txt |
             grep -v '^$' | paste -sd '|' -)"
  seed_costs build-asan tests/ctest_costs/sanitize.txt
  ASAN_OPTIONS=detect_leaks=1:abort_on_error=1:halt_on_error=1 \
  UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 \
    ctest --test-dir build-asan --output-on-failure -j "$jobs" -E "$exclude"
fi

if [ "${HSD_SKIP_FUZZ:-0}" != 1 ]; then
  echo "test: libFuzzer targets, ${HSD_FUZZ_SECONDS:-30} s each" >&2
  CXX=clang++ cmake -S . -B build-fuzz -DCMAKE_BUILD_TYPE=Debug -DHSD_FUZZ=ON \
    -DHSD_WERROR=OFF >/dev/null
  cmake --build build-fuzz -j "$jobs"
  bash tools/fuzz.sh "${HSD_FUZZ_SECONDS:-30}"
fi
echo "test: all passes green" >&2
