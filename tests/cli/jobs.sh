#!/usr/bin/env bash
# The Slurm array template: valid bash, task -> (Delta/Delta_G, dt) mapping with dt varied by 3%
# per repeat, tasks past the ensemble do nothing, and a real task runs and summarises a run.
set -euo pipefail
: "${CRNFRAC:?}" "${CRNFRAC_SOURCE_DIR:?}"
job=$CRNFRAC_SOURCE_DIR/jobs/fracture-array.sbatch
bash -n "$job"
fail() { echo "FAIL: $*"; exit 1; }

plan=$(DRY_RUN=1 SLURM_ARRAY_TASK_ID=23 RATIOS="1.5 2 3" REPEATS=10 DT0=0.02 bash "$job")
# task 23 = ratio index 2 (3), repeat 3: dt = 0.02 (1 + 0.03 (3 - 4.5)) = 0.0191
grep -q -- "--set delta_ratio=3 --set dt=0.0191 " <<< "$plan" || fail "task 23 maps to: $plan"
grep -q "ratio3_rep03.h5" <<< "$plan" || fail "task 23 output name: $plan"
last=$(DRY_RUN=1 SLURM_ARRAY_TASK_ID=30 RATIOS="1.5 2 3" REPEATS=10 bash "$job")
grep -q "nothing to do" <<< "$last" || fail "task 30 of 3 x 10 should do nothing: $last"

"$CRNFRAC" lattice --width 22 --length 48 -o strip.h5 >/dev/null
printf 'sample = "strip.h5"\neta = 1.5\nsteps = 4000\narrest_time = 40\nsnapshot_every = 0\ncheckpoint_every = 0\n' > deck.toml
SLURM_ARRAY_TASK_ID=1 DECK=deck.toml RATIOS="3" REPEATS=2 OUT=ens CRNFRAC="$CRNFRAC" MPIRUN="mpirun -n 2 --oversubscribe" \
  bash "$job" >/dev/null 2>&1 || fail "array task 1 did not run"
/usr/bin/python3 - ens/ratio3_rep01.json <<'PY' || fail "summary of the array task"
import json, sys
s = json.load(open(sys.argv[1]))
assert s["delta_ratio"] == 3.0 and abs(s["dt"] - 0.0203) < 1e-12, s
assert s["outcome"] in ("arrested", "through", "branched"), s
PY
echo "jobs: 1 passed, 0 failed"
