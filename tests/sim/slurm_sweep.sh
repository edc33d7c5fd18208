#!/usr/bin/env bash
# A sweep's job list on a real (single-node) Slurm cluster and under GNU parallel, against the
# in-process sweep: both assembled results.csv must equal the in-process one byte for byte.
#
# Brings up, in a fresh temporary folder and on loopback ports of its own: munged with its own key
# and socket, slurmctld and slurmd (as root, state, spool, pid and log files in that folder), a
# minimal slurm.conf (the one docs/simulator.md "Sweeps on a real cluster" gives), SLURM_CONF
# pointing at it. Then, as the docs say, on a share that does not exist yet:
#   auv-sim sweep SPEC --out SHARE/sw --emit-jobs SHARE/sw/jobs.txt
#   sbatch --wait --array=0-$((N - 1)) sim_host/sweeps/sweep_array.sbatch SHARE/sw/jobs.txt
#   auv-sim sweep SPEC --out SHARE/sw        # assembles results.csv
# Everything it started is stopped by PID at exit; nothing of the machine's own munge or Slurm is
# touched. Skipped (exit 77, with the reason) only when it cannot run here: not root (slurmd must
# start jobs as their user), or the packages missing (toolchain/setup-host.sh installs them).
# Usage: slurm_sweep.sh AUV_SIM_EXE SOURCE_DIR
set -euo pipefail
exe=${1:?usage: slurm_sweep.sh AUV_SIM_EXE SOURCE_DIR}
src=${2:?usage: slurm_sweep.sh AUV_SIM_EXE SOURCE_DIR}
skip() { echo "SKIPPED: $*"; exit 77; }

[ "$(id -u)" -eq 0 ] || skip "needs root: slurmd runs the array's tasks as their submitting user"
for c in munged slurmctld slurmd sbatch sinfo scontrol parallel; do
  command -v "$c" >/dev/null 2>&1 ||
    skip "$c is missing: run toolchain/setup-host.sh (Debian packages slurm-wlm, munge, parallel)"
done

work=$(mktemp -d /tmp/auv_slurm_XXXXXX)
pids=()
cleanup() {
  local rc=$? p
  for p in "${pids[@]}"; do kill "$p" 2>/dev/null || true; done
  for p in "${pids[@]}"; do wait "$p" 2>/dev/null || true; done
  if [ "$rc" -ne 0 ] && [ "$rc" -ne 77 ]; then
    echo "--- logs in $work (kept) ---"
    tail -n 20 "$work"/log/* 2>/dev/null || true
  else
    rm -rf "$work"
  fi
  exit "$rc"
}
trap cleanup EXIT
chmod 755 "$work"  # munged (as the munge user) must reach its folder
mkdir -p "$work"/{munge,state,spool,log,run}

# munge: its own key and socket, run as the munge user as Debian's service does.
dd if=/dev/urandom of="$work/munge/munge.key" bs=1024 count=1 status=none
chown -R munge:munge "$work/munge"
chmod 755 "$work/munge"  # the socket needs execute for all on its folder
chmod 400 "$work/munge/munge.key"
socket="$work/munge/munge.socket"
runuser -u munge -- munged --foreground --key-file="$work/munge/munge.key" --socket="$socket" \
  --pid-file="$work/munge/munged.pid" --log-file="$work/munge/munged.log" \
  --seed-file="$work/munge/munged.seed" --num-threads=2 >"$work/log/munged.log" 2>&1 &
pids+=($!)
for _ in $(seq 50); do [ -S "$socket" ] && break; sleep 0.1; done
[ -S "$socket" ] || { echo "munged did not start"; exit 1; }

# Ports of our own (two consecutive), so that no other cluster on this machine is disturbed.
port=$((20000 + $$ % 20000))
host=$(hostname -s)
conf="$work/slurm.conf"
cat >"$conf" <<EOF
ClusterName=auvtest
SlurmctldHost=${host}(127.0.0.1)
SlurmctldPort=${port}
SlurmdPort=$((port + 1))
AuthType=auth/munge
CredType=cred/munge
AuthInfo=socket=${socket}
SlurmUser=root
SlurmdUser=root
StateSaveLocation=${work}/state
SlurmdSpoolDir=${work}/spool
SlurmctldPidFile=${work}/run/slurmctld.pid
SlurmdPidFile=${work}/run/slurmd.pid
SlurmctldLogFile=${work}/log/slurmctld.log
SlurmdLogFile=${work}/log/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
SchedulerParameters=sched_interval=1
MinJobAge=2
ReturnToService=2
NodeName=${host} NodeAddr=127.0.0.1 CPUs=$(nproc) State=UNKNOWN
PartitionName=debug Nodes=${host} Default=YES MaxTime=INFINITE State=UP
EOF
export SLURM_CONF="$conf"
slurmctld -D -i -f "$conf" >"$work/log/slurmctld.out" 2>&1 &
pids+=($!)
slurmd -D -f "$conf" -N "$host" >"$work/log/slurmd.out" 2>&1 &
pids+=($!)
state=""
for _ in $(seq 150); do
  state=$(sinfo -h -o %T 2>/dev/null | head -n 1 || true)
  [ "$state" = idle ] && break
  sleep 0.2
done
[ "$state" = idle ] || { echo "the node is '$state', not idle, after 30 s"; exit 1; }
echo "single-node Slurm up: $(sinfo -h -o '%P %D %T %c')"

# A small grid (4 cases x 2 laws, 8 s each) on the disturbed spiral.
spec="$work/spec.toml"
cat >"$spec" <<EOF
scenario = "${src}/sim_host/scenarios/spiral_disturbed_ts50.toml"
controllers = ["gsta_tde", "nominal_gsta"]
[set]
"sim.duration_s" = 8.0
"disturbance.start_s" = 4.0
[grid]
"gains.tde_delay_s" = [0.05, 0.2]
"gains.delta" = [0.1, 0.4]
EOF
"$exe" sweep "$spec" --out "$work/inproc" --quiet --jobs 2 >/dev/null

share="$work/shared"  # does not exist yet: --emit-jobs creates it
"$exe" sweep "$spec" --out "$share/sw" --emit-jobs "$share/sw/jobs.txt"
n=$(wc -l <"$share/sw/jobs.txt")
[ "$n" -eq 4 ] || { echo "expected 4 jobs, the list has $n"; exit 1; }
(cd "$work" && sbatch --wait --array=0-$((n - 1)) --output="$work/log/task-%A_%a.log" \
  "$src/sim_host/sweeps/sweep_array.sbatch" "$share/sw/jobs.txt")
"$exe" sweep "$spec" --out "$share/sw" | tee "$work/assemble.txt"
grep -q "4 cases (0 run now, 4 already complete)" "$work/assemble.txt" ||
  { echo "the Slurm array did not complete every case"; exit 1; }
cmp "$work/inproc/results.csv" "$share/sw/results.csv"
echo "slurm: results.csv equals the in-process run ($(wc -l <"$share/sw/results.csv") lines)"

# GNU parallel, the same way.
"$exe" sweep "$spec" --out "$share/par" --emit-jobs "$share/par/jobs.txt" >/dev/null
(cd / && parallel --will-cite -j2 <"$share/par/jobs.txt")
"$exe" sweep "$spec" --out "$share/par" >/dev/null
cmp "$work/inproc/results.csv" "$share/par/results.csv"
echo "parallel: results.csv equals the in-process run"
