#!/usr/bin/env bash
# The Slurm array template: valid bash, task -> (Delta/Delta_G, dt) mapping with dt varied by 3%
# per repeat, tasks past the ensemble do nothing, and a real task runs and summarises a run.
set -euo pipefail
: "${CRNFRAC:?}" "${CRNFRAC_SOURCE_DIR:?}"
job=$CRNFRAC_SOURCE_DIR/jobs/fracture-array.sbatch
bash -n "$job"
fail() { echo "FAIL: $*"; exit 1; }
rm -rf ens dry curves.png  # the scratch directory outlives a test run: start clean

plan=$(DRY_RUN=1 SLURM_ARRAY_TASK_ID=23 RATIOS="1.5 2 3" REPEATS=10 DT0=0.02 bash "$job")
# task 23 = ratio index 2 (3), repeat 3: dt = 0.02 (1 + 0.03 (3 - 4.5)) = 0.0191
grep -q -- "--set delta_ratio=3 --set dt=0.0191 " <<< "$plan" || fail "task 23 maps to: $plan"
grep -q "ratio3_rep03.h5" <<< "$plan" || fail "task 23 output name: $plan"
last=$(DRY_RUN=1 SLURM_ARRAY_TASK_ID=30 RATIOS="1.5 2 3" REPEATS=10 bash "$job")
grep -q "nothing to do" <<< "$last" || fail "task 30 of 3 x 10 should do nothing: $last"

"$CRNFRAC" lattice --width 22 --length 48 -o strip.h5 >/dev/null
printf 'sample = "strip.h5"\neta = 1.5\nsteps = 20000\narrest_time = 40\ndrive_speed = 1.0\ndrive_length = 40.0\nsnapshot_every = 0\ncheckpoint_every = 0\n' > deck.toml
SLURM_ARRAY_TASK_ID=1 DECK=deck.toml RATIOS="3" REPEATS=2 OUT=ens CRNFRAC="$CRNFRAC" MPIRUN="mpirun -n 2 --oversubscribe" \
  bash "$job" >/dev/null 2>&1 || fail "array task 1 did not run"
/usr/bin/python3 - ens/ratio3_rep01.json <<'PY' || fail "summary of the array task"
import json, sys
s = json.load(open(sys.argv[1]))
assert s["delta_ratio"] == 3.0 and abs(s["dt"] - 0.0203) < 1e-12, s
assert s["outcome"] == "through" and s["broken_bonds"] > 0, s  # 3 Delta_G with a driven start runs through
PY
# The local runner: the same tasks; task 1 is done already and is skipped, task 0 runs; then the
# aggregate holds both repeats, its means are the means of the records, and the figure is drawn.
log=$("$CRNFRAC_SOURCE_DIR/tools/ensemble" --deck deck.toml --ratios 3 --repeats 2 --out ens --jobs 1 --ranks 1) ||
  fail "tools/ensemble did not run"
grep -q "task 1: ens/ratio3_rep01.json exists, done" <<< "$log" || fail "finished task not skipped: $log"
[ -e ens/ratio3_rep00.json ] || fail "task 0 left no summary"
! ls ens/*.tmp >/dev/null 2>&1 || fail "temporary files left in ens/"
/usr/bin/python3 - ens <<'PY' || fail "aggregate of the ensemble"
import json, math, sys
d = sys.argv[1]
runs = [json.load(open(f"{d}/ratio3_rep0{k}.json")) for k in (0, 1)]
row, = json.load(open(f"{d}/ensemble.json"))["rows"]
assert row["runs"] == 2 and row["delta_ratio"] == 3.0, row
assert row["dt"] == sorted(r["dt"] for r in runs) and abs(row["dt"][0] - 0.0197) < 1e-12, row["dt"]
assert all(r["outcome"] == "through" for r in runs), [r["outcome"] for r in runs]
rms = [r["dLdt_rms_over_cR"] for r in runs]
assert math.isclose(row["dLdt_rms_over_cR"], sum(rms) / 2, rel_tol=1e-12), (row, rms)
assert math.isclose(row["dLdt_rms_over_cR_sem"], abs(rms[0] - rms[1]) / 2, rel_tol=1e-9, abs_tol=1e-15), row
assert sum(row["outcomes"].values()) == 2, row
PY
/usr/bin/python3 "$CRNFRAC_SOURCE_DIR/tools/plot-ensemble" ens:strip -o curves.png >/dev/null || fail "plot-ensemble"
[ -s curves.png ] || fail "no figure"
bad=$("$CRNFRAC_SOURCE_DIR/tools/ensemble" --deck deck.toml --repeats 0 2>&1) && fail "--repeats 0 accepted"
grep -q "repeats 0: must be a positive integer" <<< "$bad" || fail "bad --repeats message: $bad"
# jobs/submit-ensemble (tests/cli/slurm.sh runs it on a real Slurm): the dry run chains the three
# jobs, sizes the array, picks the launcher and creates nothing; bad options exit 2.
submit=$CRNFRAC_SOURCE_DIR/jobs/submit-ensemble
"$submit" --help | grep -q -- "--sample-command" || fail "submit-ensemble --help"
plan=$(RANKS=3 "$submit" --deck deck.toml --ratios "2 3" --repeats 5 --out dry --launcher srun \
  --sample-command "crnfrac lattice -o strip.h5" --sample-ranks 4 --sbatch "--qos=long" --dry-run) || fail "submit-ensemble --dry-run: $plan"
[ "$(grep -c "sbatch --parsable" <<< "$plan")" -eq 3 ] || fail "three sbatch commands expected: $plan"
grep "^sample=" <<< "$plan" | grep -q -- "--job-name=crnfrac-sample --ntasks=4 " || fail "sample job of 4 tasks: $plan"
grep "^array=" <<< "$plan" | grep -q -- "MPIRUN='srun --mpi=pmix' .*--array=0-9 --ntasks=3 .*--output=dry/logs/task-%A_%a.out --dependency=afterok:\$sample .*--qos=long .*fracture-array.sbatch)$" ||
  fail "array command: $plan"
grep "^aggregate=" <<< "$plan" | grep -q -- "--dependency=afterok:\$array .*tools/aggregate dry .*-o dry/curves.png" || fail "aggregate command: $plan"
[ ! -e dry ] || fail "--dry-run created dry/"
bad=$("$submit" --deck deck.toml --ratios 3 --repeats 2 --out dry --launcher pmi2 2>&1) && fail "--launcher pmi2 accepted"
grep -q "launcher pmi2: must be mpirun or srun" <<< "$bad" || fail "bad --launcher message: $bad"
echo "jobs: 1 passed, 0 failed"
