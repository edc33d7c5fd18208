#!/usr/bin/env bash
# Every selectable law through the firmware over CAN against its direct loop (docs/firmware.md,
# "Every law over CAN"). For each law, Ts (spiral_disturbed_ts50, spiral_disturbed_ts100_h200)
# and sensor set (the shipped sensors_default.toml; sensors_ideal.toml with the firmware's
# thruster lag model off for its 1 ms plant), it writes a copy of firmware/config/auv-fw.toml
# with [controller] kind, [loop] period_ms, tde_delay_s and, at Ts = 100 ms, the TDC gains of the
# ts100 scenarios (w = 0.75 / Ts), runs `auv-sim can` and prints one markdown table row.
#
# usage: tools/laws_over_can.sh [SATURATION] [BUILD_DIR]
#   SATURATION: the [allocation] saturation to run ("group_scale", the shipped one, "scale" or
#   "clip"); BUILD_DIR defaults to build/default. Scratch files go to a mktemp directory.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
saturation=${1:-group_scale}
build=${2:-$root/build/default}
sim=$build/sim_host/auv-sim
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT

echo "| law | Ts, h | sensors | saturation | CAN RMS (m) | direct RMS (m) | ratio | estimate error (m) | note |"
echo "|---|---|---|---|---|---|---|---|---|"
for ts in 50 100; do
  if [ "$ts" = 50 ]; then
    scenario=$root/sim_host/scenarios/spiral_disturbed_ts50.toml
    period=50.0 h=0.2 kp=225.0 kd=30.0
  else
    scenario=$root/sim_host/scenarios/spiral_disturbed_ts100_h200.toml
    period=100.0 h=0.2 kp=56.25 kd=15.0
  fi
  for sensors in default ideal; do
    node=$root/sim_host/can_node/config/sensors_$sensors.toml
    # Ideal sensors: the 1 ms plant lag is below the identification's [25, 200] ms, so the
    # firmware models none (0, identification off) and declares the fastest thruster the loader
    # admits (2 ms) with the AhrsMotion rate limit that follows (2 x 17.3 m/s^2 / 2 ms: the
    # shipped 1500 m/s^3 is for 25 ms thrusters and refuses the 1 ms plant's real jerks);
    # default sensors: the shipped prior, identified.
    tau=0.05 ident=true taumin=0.025 jerk=1500.0
    [ "$sensors" = ideal ] && tau=0.0 ident=false taumin=0.002 jerk=20000.0
    for law in full_model nominal_gsta gsta_tde pid gsta_known_inertia tdc; do
      fw=$tmp/fw.toml
      sed -e "s/^kind = \"gsta_tde\"/kind = \"$law\"/" \
        -e "s/^period_ms = 50.0 /period_ms = $period /" \
        -e "s/^tde_delay_s = 0.2 /tde_delay_s = $h /" \
        -e "s/^kp = \[225.0, 225.0, 225.0, 225.0\]/kp = [$kp, $kp, $kp, $kp]/" \
        -e "s/^kd = \[30.0, 30.0, 30.0, 30.0\]/kd = [$kd, $kd, $kd, $kd]/" \
        -e "s/^thruster_time_constant_s = 0.05 /thruster_time_constant_s = $tau /" \
        -e "s/^lag_identification = true /lag_identification = $ident /" \
        -e "s/^thruster_time_constant_min_s = 0.025 /thruster_time_constant_min_s = $taumin /" \
        -e "s/^jerk_max_m_s3 = 1500.0 /jerk_max_m_s3 = $jerk /" \
        -e "s/^saturation = \"group_scale\"/saturation = \"$saturation\"/" \
        "$root/firmware/config/auv-fw.toml" >"$fw"
      out=$("$sim" can "$scenario" --fw-config "$fw" --node-config "$node" --out "$tmp/out" 2>&1 || true)
      get() { echo "$out" | awk -v k="$1:" '$1 == k { print $2; exit }'; }
      note=$(echo "$out" | grep -q '^note:' && echo "yes" || echo "")
      tracked=$(get tracking_steps)
      can=$(get position_rms_m)
      if echo "$out" | grep -q "auv-sim can: the firmware never tracked"; then
        can="lost ($tracked tracking steps)"
      fi
      echo "| $law | $ts ms, $h s | $sensors | $saturation | $can | $(get direct_loop_position_rms_m) | $(get can_over_direct_ratio) | $(get estimate_position_rms_m) | $note |"
    done
  done
done
