#!/usr/bin/env bash
# The thruster lag envelope through the firmware over CAN (docs/firmware.md, "Thruster lag
# model"): the plant's thruster time constant from 25 to 200 ms while the firmware's prior stays
# at 50 ms, for GSTA+TDE and nominal GSTA, with ESC telemetry and without it (the lag then comes
# from the measured acceleration). One markdown row per plant time constant: RMS over CAN in m,
# (ratio to the law's direct loop, and the time constant the firmware found, heave / horizontal).
#
# usage: tools/lag_over_can.sh [BUILD_DIR]     (BUILD_DIR defaults to build/default)
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
build=${1:-$root/build/default}
sim=$build/sim_host/auv-sim
scenario=$root/sim_host/scenarios/spiral_disturbed_ts50.toml
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT

run() {  # law telemetry tau -> "rms (ratio, heave / horizontal ms)"
  "$sim" can "$scenario" --set "node.thrusters.time_constant_s=$3" \
    --set "fw.allocation.use_telemetry=$2" --set "fw.controller.kind=$1" --out "$tmp/run" |
    awk '/^position_rms_m:/ {rms = $2} /^can_over_direct_ratio:/ {ratio = $2}
         /^thruster_lag_heave:/ {h = $3} /^thruster_lag_horizontal:/ {x = $3}
         END {printf "%s (%s, %.0f / %.0f ms)", rms, ratio, h, x}'
}

echo "| plant tau | gsta_tde, telemetry | gsta_tde, no telemetry | nominal_gsta, telemetry | nominal_gsta, no telemetry |"
echo "|---|---|---|---|---|"
for tau in 0.025 0.03 0.035 0.05 0.075 0.1 0.13 0.15 0.2; do
  row="| $(awk -v t="$tau" 'BEGIN {printf "%g ms", t * 1000}')"
  for law in gsta_tde nominal_gsta; do
    for tel in true false; do
      row="$row | $(run "$law" "$tel" "$tau")"
    done
  done
  echo "$row |"
done
