#!/usr/bin/env bash
# The main job on the bundled data: installs what is missing, builds, then
#  1. simulates the paper's Fig. 2 case (nominal drive, 100 kg) into
#     out/figure2/ (figure2.csv and figure2.png), and
#  2. runs `hsd calibrate` on the emulated worn rig datasets/rig_a (train,
#     validate, and its truth) into out/rig_a/: calibrated.toml, gains.toml,
#     gains_nominal.toml, report.json, compare.csv, closed_loop.*.csv,
#     summary.txt and the PNGs, and prints the summary table.
set -euo pipefail
cd "$(dirname "$0")/.."

bash tools/setup.sh
build_dir="${HSD_BUILD_DIR:-build}"
hsd="$build_dir/app/hsd"

out=out/figure2
mkdir -p "$out"
"$hsd" simulate --params datasets/nominal.toml \
  --signal "square:amplitude=1.5,frequency=1,start=0.05" \
  --duration 1 --rate 1000 --out "$out/figure2.csv"
if /usr/bin/python3 -c "import matplotlib, pandas" 2>/dev/null; then
  /usr/bin/python3 tools/plot.py figure2 "$out/figure2.csv" "$out/figure2.png"
  echo "main job: wrote $out/figure2.csv and $out/figure2.png"
else
  echo "main job: wrote $out/figure2.csv; no picture (python3-matplotlib or python3-pandas missing)" >&2
fi

# The calibrated design robust over 16 draws of the fit's uncertainty,
# both designs checked on 100 fresh ones; evaluation limits with room in
# the time limits, so that the designs do not depend on the machine's
# speed.
"$hsd" calibrate --params datasets/nominal.toml \
  --data datasets/rig_a/train.csv --validate datasets/rig_a/validate.csv \
  --truth datasets/rig_a/truth.toml --out out/rig_a \
  --uncertainty 16 --verify-draws 100 --global-evals 200 --local-evals 100 \
  --global-time 300 --local-time 150
echo "main job: wrote out/rig_a (see out/rig_a/summary.txt)"
