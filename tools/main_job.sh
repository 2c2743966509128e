#!/usr/bin/env bash
# The main job on the bundled data: installs what is missing, builds, and
# simulates the paper's Fig. 2 case (nominal drive, 100 kg) into out/figure2/
# (figure2.csv and figure2.png).
set -euo pipefail
cd "$(dirname "$0")/.."

bash tools/setup.sh
build_dir="${HSD_BUILD_DIR:-build}"
out=out/figure2
mkdir -p "$out"
"$build_dir/app/hsd" simulate --params datasets/nominal.toml \
  --signal "square:amplitude=1.5,frequency=1,start=0.05" \
  --duration 1 --rate 1000 --out "$out/figure2.csv"
if /usr/bin/python3 -c "import matplotlib, pandas" 2>/dev/null; then
  /usr/bin/python3 tools/plot.py figure2 "$out/figure2.csv" "$out/figure2.png"
  echo "main job: wrote $out/figure2.csv and $out/figure2.png"
else
  echo "main job: wrote $out/figure2.csv; no picture (python3-matplotlib or python3-pandas missing)" >&2
fi
