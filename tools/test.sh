#!/usr/bin/env bash
# The test command: installs what is missing, checks formatting, builds with
# -Wall -Wextra -Werror and runs every test through CTest (unit and physics
# tests, CLI tests, the notebooks executed headless).
set -euo pipefail
cd "$(dirname "$0")/.."

bash tools/setup.sh

echo "test: clang-format --dry-run -Werror" >&2
git ls-files -- '*.h' '*.cc' | xargs clang-format --dry-run -Werror

build_dir="${HSD_BUILD_DIR:-build}"
ctest --test-dir "$build_dir" --output-on-failure -j "$(nproc)"
