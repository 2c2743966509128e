#!/usr/bin/env bash
# The done-when table of the real-rig extensions (docs/model.md section 8):
# for each effect alone, and for all of them with +30 % hose volume and 1 %
# pressure-sensor gain errors, an emulated rig_a-like train/validate pair
# (rig_a's truth, excitations, noise, seeds and 1 kHz P loop, from
# tools/make_datasets.sh) is calibrated with `hsd calibrate`'s defaults,
# the true plant given as --truth. Prints a markdown table (effect, exit
# code, verdict, its reasons, the findings of the fit's and the
# validation's mismatch diagnostics, reduced chi-square against its band,
# validation fit calibrated / nominal per channel, whether the calibrated
# design limit-cycles on the truth) and writes it to DIR/table.md.
#
#   tools/real_rig_table.sh [--hsd PATH] [--out DIR] [--rows NAME,NAME]
#                           [--tabulate]
#
# PATH defaults to build/app/hsd, DIR to /tmp/hsd_real_rig; NAME is a row's
# effect (none, overlap, asymmetry, air, sag, offsets, all); default: all
# rows. Each row takes a few minutes on 2 cores. --tabulate only writes the
# table from the calibrations already in DIR.
set -euo pipefail

hsd=""
out=/tmp/hsd_real_rig
rows="none,overlap,asymmetry,air,sag,offsets,all"
tabulate=0
while [ $# -gt 0 ]; do
  case "$1" in
    --hsd) hsd="$(realpath "$2")"; shift ;;
    --out) out="$2"; shift ;;
    --rows) rows="$2"; shift ;;
    --tabulate) tabulate=1 ;;
    *) echo "real_rig_table: unknown argument '$1'" >&2; exit 2 ;;
  esac
  shift
done
cd "$(dirname "$0")/.."
root=$(pwd)
if [ -z "$hsd" ]; then hsd="$root/build/app/hsd"; fi
if [ "$tabulate" -eq 0 ] && [ ! -x "$hsd" ]; then
  echo "real_rig_table: no hsd executable at $hsd (build first or give --hsd)" >&2
  exit 2
fi
mkdir -p "$out"

# 8 bar at the valve's full flow: C_q pi d x_s,max sqrt(2 p_s / rho) with
# the 1 mm opening at 10 V is 1.508e-3 m^3/s on rig_a.
sag_resistance=5.305e8

# The truth's keys (section.key=value, replacing or adding to rig_a's
# truth) and the sensors' extra errors (generate --bias / --gain) of a row.
keys_of() {
  case "$1" in
    none) ;;
    overlap) echo "valve.overlap=2.5e-5" ;;
    asymmetry) echo "valve.gain_extend=1.04 valve.gain_retract=0.96" ;;
    air) echo "fluid.air_fraction=0.01" ;;
    sag) echo "supply.sag_resistance=$sag_resistance" ;;
    offsets) echo "sensor.p1_offset=3e4 sensor.p2_offset=-3e4" ;;
    all)
      echo "valve.overlap=2.5e-5 valve.gain_extend=1.04" \
           "valve.gain_retract=0.96 fluid.air_fraction=0.01" \
           "supply.sag_resistance=$sag_resistance" \
           "sensor.p1_offset=3e4 sensor.p2_offset=-3e4" \
           "cylinder.dead_volume_1=6.5e-5 cylinder.dead_volume_2=6.5e-5" ;;
    *) echo "real_rig_table: unknown row '$1'" >&2; exit 2 ;;
  esac
}
# The offsets are the sensors' (they never enter the plant), so the log
# gets them through generate's --bias; the truth file names them too, so
# calibrate checks the fitted offsets against them.
sensors_of() {
  case "$1" in
    offsets) echo "--bias p1=3e4 --bias p2=-3e4" ;;
    all) echo "--bias p1=3e4 --bias p2=-3e4 --gain p1=0.01 --gain p2=-0.01" ;;
  esac
}
label_of() {
  case "$1" in
    none) echo "none (rig_a's model)" ;;
    overlap) echo "valve overlap 2.5 %" ;;
    asymmetry) echo "flow asymmetry 8 %" ;;
    air) echo "1 % air" ;;
    sag) echo "8 bar supply sag at full flow" ;;
    offsets) echo "+-0.3 bar pressure offsets" ;;
    all) echo "all, +30 % hose volume, 1 % sensor gains" ;;
  esac
}

# rig_a's truth with the keys set (a TOML of the same layout).
write_truth() {
  /usr/bin/python3 - "$root/datasets/rig_a/truth.toml" "$@" <<'EOF'
import re, sys
lines = open(sys.argv[1]).read().split("\n")
for item in sys.argv[2:]:
    key, value = item.split("=", 1)
    section, name = key.split(".", 1)
    header = "[" + section + "]"
    if header not in lines:
        lines += ["", header]
    start = lines.index(header)
    end = next((i for i in range(start + 1, len(lines))
                if lines[i].startswith("[")), len(lines))
    for i in range(start + 1, end):
        if re.match(re.escape(name) + r"\s*=", lines[i]):
            lines[i] = name + " = " + value
            break
    else:
        lines.insert(start + 1, name + " = " + value)
print("\n".join(lines))
EOF
}

train_excitation="p2p:from=0.05,to=0.1,move_time=1 for 1.5 then hold for 2.5 then multisine:amplitude=0.03,offset=0.1,f_min=0.2,f_max=6,count=16,seed=11,crest=2.5 for 8 then triangle:amplitude=0.03,period=6,offset=0.1 for 6 then hold for 2 then aprbs:low=0.05,high=0.15,hold_min=0.4,hold_max=1.2,rise=0.3,seed=5 for 6 then p2p:to=0.1,move_time=0.6 for 1 then triangle:amplitude=0.015,period=12,offset=0.1 for 6 then chirp:amplitude=0.01,offset=0.1,f0=0.2,f1=8 for 6"
train_force="steps:times=2.5;3.3;8;14;18.8;19.5;24;30,levels=1500;0;800;-800;1200;0;1000;0"
validate_excitation="p2p:from=0.05,to=0.12,move_time=1.2 for 2 then multisine:amplitude=0.025,offset=0.12,f_min=0.3,f_max=4,count=10,seed=23 for 6 then hold for 2 then triangle:amplitude=0.04,period=8,offset=0.12 for 8 then aprbs:low=0.07,high=0.16,hold_min=0.5,hold_max=1.5,rise=0.35,seed=9 for 6"
validate_force="steps:times=3;9;16;21,levels=700;-1000;400;0"

# One table row from a calibration's report.json.
table_row() {
  /usr/bin/python3 - "$@" <<'EOF'
import json, re, sys
label, code, path = sys.argv[1], sys.argv[2], sys.argv[3]
try:
    r = json.load(open(path))
except (OSError, ValueError):
    print(f"| {label} | {code} | (no report) | | | | | |")
    sys.exit(0)
v = r.get("verdict", {})
level = v.get("level", "(no verdict)")
# The reasons of a calibration not to be used, in short.
reasons, worse = [], []
for x in v.get("reasons", []) if level == "not to be used" else []:
    m = re.match(r"validation (\S+) fit", x)
    if m:
        worse.append(m.group(1))
    elif x.startswith("reduced chi-square"):
        reasons.append("chi-square")
    elif "did not converge" in x:
        reasons.append("iteration limit")
    elif "ended on its" in x:
        reasons.append(x.split(" ended on its ")[0] + " on a bound")
    elif "limit-cycles on the truth" in x:
        reasons.append("limit cycle on the truth")
    else:
        reasons.append(x)
if worse:
    reasons.insert(0, "validation worse on " + ", ".join(worse))
# The findings of the fit's and of the validation's diagnostics, strongest
# first, each id once.
def ids(d):
    out = []
    for f in (d or {}).get("findings", []):
        if f["id"] not in out:
            out.append(f["id"])
    return ", ".join(out) or "none"
fit = ids(r.get("identification", {}).get("diagnostics"))
val = "-"
for s in r.get("compare", {}).get("sets", []):
    if s.get("label") == "calibrated":
        val = ids(s.get("segments", {}).get("diagnostics"))
chi2, band = v.get("reduced_chi2"), v.get("reduced_chi2_band")
chi = (f"{chi2:.3g} (1 +- {band:.2g})"
       if chi2 is not None and band is not None else "-")
fits = ", ".join(f"{c['channel']} {c['calibrated_fit_percent']:.1f} / "
                 f"{c['nominal_fit_percent']:.1f}"
                 for c in v.get("validation", []))
cycle = "-"
for s in r.get("verify", {}).get("summary", []):
    if s["plant"] == "truth" and s["design"] == "calibrated":
        w = s["worst_over_masses"]
        hold = any("hold" in x for x in s["violations"])
        cycle = "yes" if w["limit_cycle"] or hold else "no"
        cycle += f" ({w['hold_peak_to_peak'] * 1e3:.3g} mm)"
print(f"| {label} | {code} | {level} | {'; '.join(reasons) or '-'} | "
      f"fit: {fit}; validation: {val} | {chi} | {fits} | {cycle} |")
EOF
}

header="| effect | exit | verdict | reasons | findings named | reduced chi-square | validation fit % calibrated / nominal | limit cycle on truth (hold p-p) |
|---|---|---|---|---|---|---|---|"
table="$header"
IFS=, read -ra names <<< "$rows"
for name in "${names[@]}"; do
  dir="$out/$name"
  mkdir -p "$dir"
  if [ "$tabulate" -eq 0 ]; then
    # shellcheck disable=SC2046
    write_truth $(keys_of "$name") > "$dir/truth.toml"
    # shellcheck disable=SC2046
    "$hsd" generate --quiet --params "$dir/truth.toml" \
      --excitation "$train_excitation" --force "$train_force" \
      --extra force --seed 1 $(sensors_of "$name") --out "$dir/train.csv"
    # shellcheck disable=SC2046
    "$hsd" generate --quiet --params "$dir/truth.toml" \
      --excitation "$validate_excitation" --force "$validate_force" \
      --extra force --seed 2 $(sensors_of "$name") --out "$dir/validate.csv"
    code=0
    "$hsd" calibrate --quiet --no-plots --data "$dir/train.csv" \
      --validate "$dir/validate.csv" --truth "$dir/truth.toml" \
      --out "$dir/calibration" > "$dir/stdout.txt" 2> "$dir/stderr.txt" ||
      code=$?
    echo "$code" > "$dir/exit_code"
  fi
  code=$(cat "$dir/exit_code" 2>/dev/null || echo "-")
  row=$(table_row "$(label_of "$name")" "$code" "$dir/calibration/report.json")
  echo "real_rig_table: $row" >&2
  table+=$'\n'"$row"
done
printf '%s\n' "$table" | tee "$out/table.md"
