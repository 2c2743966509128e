#!/usr/bin/env bash
# Regenerates every emulated rig log in datasets/ with `hsd generate`, byte
# for byte. Each log's command is also in its folder's README and in the
# log's .meta.json sidecar ("command").
#
#   tools/make_datasets.sh [--hsd PATH]          rewrite the logs in datasets/
#   tools/make_datasets.sh --check [--hsd PATH]  regenerate into a temporary
#       copy and compare with datasets/: exit 1 when any byte differs or a
#       README lacks the exact command of one of its logs
#
# PATH defaults to build/app/hsd. The commands run from the repository root
# (or the temporary copy's root) with relative paths, so the sidecars record
# the same command wherever the checkout lives.
set -euo pipefail

hsd=""
check=0
while [ $# -gt 0 ]; do
  case "$1" in
    --check) check=1 ;;
    # Made absolute here: the commands run from another folder.
    --hsd) hsd="$(realpath "$2")"; shift ;;
    *) echo "make_datasets: unknown argument '$1'" >&2; exit 2 ;;
  esac
  shift
done
cd "$(dirname "$0")/.."
root=$(pwd)
if [ -z "$hsd" ]; then hsd="$root/build/app/hsd"; fi
if [ ! -x "$hsd" ]; then
  echo "make_datasets: no hsd executable at $hsd (build first or give --hsd)" >&2
  exit 2
fi

# Every log and the truth file it is made from.
logs=(rig_a/train.csv rig_a/validate.csv rig_b/m20.csv rig_b/m125.csv
      rig_c/bench_log.csv)
truths=(rig_a/truth.toml rig_b/truth_20kg.toml rig_b/truth_125kg.toml)

generate() {
  # rig_a: the worn rig. train: every excitation identification needs, in
  # one 39 s run; force steps fall into both holds (bulk modulus) and into
  # moving segments.
  "$hsd" generate --quiet --params datasets/rig_a/truth.toml \
    --excitation "p2p:from=0.05,to=0.1,move_time=1 for 1.5 then hold for 2.5 then multisine:amplitude=0.03,offset=0.1,f_min=0.2,f_max=6,count=16,seed=11,crest=2.5 for 8 then triangle:amplitude=0.03,period=6,offset=0.1 for 6 then hold for 2 then aprbs:low=0.05,high=0.15,hold_min=0.4,hold_max=1.2,rise=0.3,seed=5 for 6 then p2p:to=0.1,move_time=0.6 for 1 then triangle:amplitude=0.015,period=12,offset=0.1 for 6 then chirp:amplitude=0.01,offset=0.1,f0=0.2,f1=8 for 6" \
    --force "steps:times=2.5;3.3;8;14;18.8;19.5;24;30,levels=1500;0;800;-800;1200;0;1000;0" \
    --extra force --seed 1 --out datasets/rig_a/train.csv
  "$hsd" generate --quiet --params datasets/rig_a/truth.toml \
    --excitation "p2p:from=0.05,to=0.12,move_time=1.2 for 2 then multisine:amplitude=0.025,offset=0.12,f_min=0.3,f_max=4,count=10,seed=23 for 6 then hold for 2 then triangle:amplitude=0.04,period=8,offset=0.12 for 8 then aprbs:low=0.07,high=0.16,hold_min=0.5,hold_max=1.5,rise=0.35,seed=9 for 6" \
    --force "steps:times=3;9;16;21,levels=700;-1000;400;0" \
    --extra force --seed 2 --out datasets/rig_a/validate.csv

  # rig_b: the nominal drive at both ends of the paper's mass range, the
  # same excitation for both.
  local rig_b_excitation="p2p:from=0.05,to=0.1,move_time=1 for 1.5 then multisine:amplitude=0.025,offset=0.1,f_min=0.3,f_max=5,count=12,seed=31 for 6 then hold for 1.5 then triangle:amplitude=0.025,period=5,offset=0.1 for 5 then aprbs:low=0.06,high=0.14,hold_min=0.4,hold_max=1,rise=0.3,seed=8 for 4"
  local rig_b_force="steps:times=2.2;3;8;8.6;10;14,levels=1200;0;1500;0;-800;0"
  "$hsd" generate --quiet --params datasets/rig_b/truth_20kg.toml \
    --excitation "$rig_b_excitation" --force "$rig_b_force" \
    --extra force --seed 3 --out datasets/rig_b/m20.csv
  "$hsd" generate --quiet --params datasets/rig_b/truth_125kg.toml \
    --excitation "$rig_b_excitation" --force "$rig_b_force" \
    --extra force --seed 4 --out datasets/rig_b/m125.csv

  # rig_c: the worn rig of rig_a logged the way its bench software writes:
  # ms, V, mm, bar, its own column names, ';' and decimal commas, a '#'
  # header, and a few dropped samples.
  "$hsd" generate --quiet --params datasets/rig_a/truth.toml \
    --excitation "p2p:from=0.05,to=0.08,move_time=0.8 for 1.5 then p2p:to=0.15,move_time=1 for 2 then hold for 2 then p2p:to=0.1,move_time=0.8 for 1.5 then triangle:amplitude=0.03,period=5,offset=0.1 for 5 then sine:amplitude=0.01,frequency=2,offset=0.1 for 3" \
    --extra x_ref --seed 7 --drop 0.0005 \
    --column "t=time[ms]:ms" --column "u=valve_cmd[V]:V" \
    --column "x_p=pos[mm]:mm" --column "p1=pA[bar]:bar" \
    --column "p2=pB[bar]:bar" --column "x_ref=pos_set[mm]:mm" \
    --separator ";" --decimal-comma \
    --comment "RigLogger 4.1 export, bench HSD-2 (cylinder 40/33 x 200)" \
    --comment "channels: time[ms]; valve_cmd[V]; pos[mm]; pA[bar]; pB[bar]; pos_set[mm]" \
    --comment "sample rate 1000 Hz; emulated by hsd generate, see README.md" \
    --out datasets/rig_c/bench_log.csv
}

if [ "$check" -eq 0 ]; then
  generate
  echo "make_datasets: wrote ${logs[*]} in datasets/" >&2
  exit 0
fi

tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
mkdir -p "$tmp/datasets/rig_a" "$tmp/datasets/rig_b" "$tmp/datasets/rig_c"
for t in "${truths[@]}"; do cp "datasets/$t" "$tmp/datasets/$t"; done
(cd "$tmp" && generate)

status=0
for log in "${logs[@]}"; do
  for f in "$log" "$log.meta.json"; do
    if ! cmp -s "datasets/$f" "$tmp/datasets/$f"; then
      echo "make_datasets: datasets/$f differs from its regeneration" >&2
      status=1
    fi
  done
  readme="datasets/$(dirname "$log")/README.md"
  command=$(/usr/bin/python3 -c 'import json, sys; print(json.load(open(sys.argv[1]))["command"])' \
            "$tmp/datasets/$log.meta.json")
  if ! grep -qF -- "$command" "$readme"; then
    echo "make_datasets: $readme lacks the command of $log: $command" >&2
    status=1
  fi
done
if [ "$status" -eq 0 ]; then
  echo "make_datasets: every log regenerates byte for byte" >&2
fi
exit "$status"
