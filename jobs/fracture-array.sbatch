#!/usr/bin/env bash
#SBATCH --job-name=crnfrac-ensemble
#SBATCH --array=0-119
#SBATCH --ntasks=4
#SBATCH --time=04:00:00
#SBATCH --output=slurm-%A_%a.out
# An ensemble of fracture runs as a Slurm job array: one array task per (Delta/Delta_G, repeat)
# pair, task = ratio_index * REPEATS + repeat. Repeat k of REPEATS runs with
# dt = DT0 (1 + 0.03 (k - (REPEATS - 1)/2)): the paper repeats each driving ~20 times with dt
# changed by 3% each time and averages. A task that finds its checkpoint continues it, so a
# requeued or timed-out task resumes; a task whose summary exists is done. Settings come from the
# environment (sbatch --export):
#   DECK (input/fracture_crn.toml), RATIOS ("1.5 2 2.5 3 3.5 4"), REPEATS (20), DT0 (0.02),
#   OUT (ensemble), CRNFRAC (build/crnfrac), MPIRUN (mpirun), DRY_RUN (1: print, run nothing),
#   EXTRA_SETTINGS (space-separated key=value deck overrides for every task).
# Slurm does not create the folder of --output: the default log goes to the submit directory;
# jobs/submit-ensemble makes OUT/logs and passes --output there (and chains sample, array and
# aggregate jobs). tools/ensemble runs the same tasks on a workstation; tools/aggregate collects
# the summaries.
# The default --array covers 6 ratios x 20 repeats; adjust it with RATIOS and REPEATS.
set -euo pipefail

deck=${DECK:-input/fracture_crn.toml}
read -ra ratios <<< "${RATIOS:-1.5 2 2.5 3 3.5 4}"
repeats=${REPEATS:-20}
dt0=${DT0:-0.02}
out=${OUT:-ensemble}
crnfrac=${CRNFRAC:-build/crnfrac}
read -ra mpirun <<< "${MPIRUN:-mpirun}"  # may carry options, e.g. "mpirun -n 4"
task=${SLURM_ARRAY_TASK_ID:?run as a Slurm array task (or set SLURM_ARRAY_TASK_ID)}

index=$((task / repeats))
repeat=$((task % repeats))
if [ "$index" -ge "${#ratios[@]}" ]; then
  echo "task $task: beyond ${#ratios[@]} ratios x $repeats repeats, nothing to do"
  exit 0
fi
ratio=${ratios[$index]}
dt=$(awk -v d="$dt0" -v k="$repeat" -v n="$repeats" 'BEGIN { printf "%.6g", d * (1 + 0.03 * (k - (n - 1) / 2)) }')
name=$(printf "ratio%s_rep%02d" "$ratio" "$repeat")
if [ -e "$out/$name.json" ]; then
  echo "task $task: $out/$name.json exists, done"
  exit 0
fi
settings=()
for s in ${EXTRA_SETTINGS:-}; do settings+=(--set "$s"); done
run=("${mpirun[@]}" "$crnfrac" fracture "$deck" --set "delta_ratio=$ratio" --set "dt=$dt" --set progress_every=0
     "${settings[@]}" -o "$out/$name.h5" --json)
resume=""
if [ -e "$out/$name.h5.ckpt0" ] || [ -e "$out/$name.h5.ckpt1" ]; then
  run+=(--restart)
  resume="resuming $out/$name.h5 from its checkpoint"
fi
summary=("$crnfrac" summary "$out/$name.h5" --json)

if [ "${DRY_RUN:-0}" = 1 ]; then
  echo "${run[*]}"
  echo "${summary[*]}"
  exit 0
fi
mkdir -p "$out"
[ -z "$resume" ] || echo "task $task: $resume"
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
# Written under a temporary name first, so a killed task never leaves a summary that looks done.
# The run's progress and timing table go to $out/$name.log.
if ! "${run[@]}" > "$out/$name.run.json.tmp" 2> "$out/$name.log"; then
  rm -f "$out/$name.run.json.tmp"
  echo "task $task: Delta/Delta_G $ratio, dt $dt: failed: $(grep -m 1 '^crnfrac' "$out/$name.log" || tail -n 1 "$out/$name.log")" >&2
  exit 1
fi
mv "$out/$name.run.json.tmp" "$out/$name.run.json"
"${summary[@]}" > "$out/$name.json.tmp"
mv "$out/$name.json.tmp" "$out/$name.json"
echo "task $task: Delta/Delta_G $ratio, dt $dt: $(sed -n 's/.*"outcome": "\([a-z]*\)".*/\1/p' "$out/$name.json")"
