#!/bin/bash
# Slurm job array over an `auv-sim sweep --emit-jobs` list: task i runs line i+1 (case i).
# Make the list on a node that sees the same shared folder, then submit one task per line:
#   auv-sim sweep SPEC.toml --out /shared/sweep --emit-jobs /shared/sweep/jobs.txt
#   sbatch --wait --array=0-$(( $(wc -l < /shared/sweep/jobs.txt) - 1 ))%64 \
#          sim_host/sweeps/sweep_array.sbatch /shared/sweep/jobs.txt
#   # --wait returns when every task is done (or use --dependency=afterok:JOBID); then:
#   auv-sim sweep SPEC.toml --out /shared/sweep
# A task whose case is already complete (DIR/cases/K.json) exits 0 at once, so resubmitting the
# whole array after a failure reruns only the missing cases.
#SBATCH --job-name=auv-sweep
#SBATCH --ntasks=1
#SBATCH --cpus-per-task=1
#SBATCH --time=00:10:00
#SBATCH --output=auv-sweep-%A_%a.log
set -euo pipefail
jobs_file=${1:?usage: sbatch --array=0-N-1 sweep_array.sbatch JOBS_FILE}
: "${SLURM_ARRAY_TASK_ID:?run as a Slurm job array (sbatch --array=...)}"
line=$(sed -n "$((SLURM_ARRAY_TASK_ID + 1))p" "$jobs_file")
if [ -z "$line" ]; then
  echo "sweep_array.sbatch: $jobs_file has no line $((SLURM_ARRAY_TASK_ID + 1))" >&2
  exit 2
fi
eval "$line"
