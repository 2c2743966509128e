#!/usr/bin/env bash
# Runs every libFuzzer target of build-fuzz/ for SECONDS (default 30) over
# its checked-in seed corpus (tests/fuzz/corpus/<target>/, read only; new
# inputs go to a scratch folder). Fails on any crash, leak, timeout or
# sanitizer report; the input that caused it is left in build-fuzz/artifacts/
# and belongs in the corpus as a regression file. A longer run:
#   bash tools/fuzz.sh 3600
set -euo pipefail
cd "$(dirname "$0")/.."
seconds="${1:-30}"
status=0
mkdir -p build-fuzz/artifacts
for corpus in tests/fuzz/corpus/*/; do
  target="$(basename "$corpus")"
  bin="build-fuzz/tests/fuzz/fuzz_$target"
  [ -x "$bin" ] || { echo "fuzz: $bin missing" >&2; exit 1; }
  scratch="$(mktemp -d)"
  if "$bin" -max_total_time="$seconds" -timeout=10 -rss_limit_mb=2048 \
      -print_final_stats=1 -artifact_prefix="build-fuzz/artifacts/$target-" \
      "$scratch" "$corpus" > "build-fuzz/fuzz_$target.log" 2>&1; then
    echo "fuzz: $target ok ($(grep -o 'stat::number_of_executed_units: *[0-9]*' "build-fuzz/fuzz_$target.log" | grep -o '[0-9]*$') runs)" >&2
  else
    echo "fuzz: $target FAILED; see build-fuzz/fuzz_$target.log" >&2
    tail -40 "build-fuzz/fuzz_$target.log" >&2
    status=1
  fi
  rm -rf "$scratch"
done
exit $status
