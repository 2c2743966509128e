#!/usr/bin/env bash
# Writes tests/ctest_costs/{release,sanitize}.txt from the last CTest runs in
# build/ and build-asan/: one "test seconds" line per test that exists now.
# tools/test.sh seeds a fresh build folder with them so that CTest starts the
# longest tests first (on a fresh clone it has no history, and a long test
# started last leaves a core idle at the end of each pass). A stale figure
# only changes the order, never what runs.
set -euo pipefail
cd "$(dirname "$0")/.."
write() {  # build folder, output file, CTest arguments selecting the tests
  local dir="$1" out="$2"
  shift 2
  local data="$dir/Testing/Temporary/CTestCostData.txt"
  [ -f "$data" ] || { echo "test_costs: no $data; run ctest there first" >&2; exit 1; }
  local names
  names="$(ctest --test-dir "$dir" -N "$@" | sed -n 's/^ *Test *#[0-9]*: //p')"
  {
    echo "# test seconds (written by tools/test_costs.sh; only orders the run)"
    sed '/^---$/,$d' "$data" |
      awk 'NR == FNR { keep[$1] = 1; next }
           NF == 3 && ($1 in keep) { cost[$1] = $3 }
           END { for (t in cost) print t, cost[t] }' \
        <(printf '%s\n' "$names") - |
      sort -k2,2gr -k1,1
  } > "$out"
  echo "test_costs: $out ($(($(wc -l < "$out") - 1)) tests)" >&2
}
exclude="$(sed -e 's/#.*//' -e 's/[[:space:]]*$//' tests/sanitizer_excluded.txt |
           grep -v '^$' | paste -sd '|' -)"
write build tests/ctest_costs/release.txt
write build-asan tests/ctest_costs/sanitize.txt -E "$exclude"
