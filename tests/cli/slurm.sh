#!/usr/bin/env bash
# The cluster path on a real Slurm: starts a one-node cluster here (munged, slurmctld, slurmd; no
# systemd, everything but munge's socket in a scratch folder), runs jobs/submit-ensemble on a
# tiny honeycomb (2 ratios x 2 repeats, the sample made by a sample job, tasks launched with
# srun --mpi=pmix), requeues a running task and checks that it resumes from its checkpoint to the
# summary of an unrequeued run of the same task (jobs/fracture-array.sbatch submitted on its own,
# mpirun inside sbatch, default log in the submit directory), that every job COMPLETED, and that
# the aggregate and the figure hold the ensemble. Skips (exit 77) when the daemons cannot be
# started: not root, or Slurm or munge not installed (tools/setup installs them).
set -euo pipefail
: "${CRNFRAC:?}" "${CRNFRAC_SOURCE_DIR:?}"
started=$SECONDS
PATH=$PATH:/usr/sbin:/sbin  # munged and the Slurm daemons live there
skip() { echo "SKIP: $*"; exit 77; }
[ "$(id -u)" -eq 0 ] || skip "starting munged and slurmd needs root"
for tool in munged mungekey setpriv slurmctld slurmd sbatch squeue scontrol scancel srun; do
  command -v "$tool" >/dev/null || skip "$tool not found (tools/setup installs slurm-wlm and munge)"
done
id munge >/dev/null 2>&1 || skip "no munge user (the munge package makes it)"

# A cluster of our own beside any other: private ports, munge socket, state and configuration.
for variable in $(compgen -e | grep -E '^(SLURM|SBATCH|SQUEUE)_' || true); do unset "$variable"; done
scratch=$(mktemp -d "${TMPDIR:-/tmp}/crnfrac-slurm.XXXXXX")
chmod 755 "$scratch"  # the munge user reaches its folder inside
mkdir -p "$scratch"/{munge,state,spool,log} /run/munge
chown munge:munge "$scratch/munge" /run/munge
chmod 700 "$scratch/munge"
socket=/run/munge/crnfrac-test-$$.socket
pids=()
stop() {
  status=$?
  if [ "${#pids[@]}" -gt 0 ]; then
    [ "$status" -eq 0 ] || { echo "--- daemon logs"; tail -n 15 "$scratch"/log/* 2>/dev/null; }
    scancel --quiet "${jobs_to_cancel[@]}" 2>/dev/null || true
    for _ in $(seq 50); do [ -z "$(squeue -h 2>/dev/null)" ] && break; sleep 0.1; done
    kill "${pids[@]}" 2>/dev/null || true
    wait "${pids[@]}" 2>/dev/null || true
  fi
  rm -rf "$scratch" "$socket" "$socket.lock"
  exit "$status"
}
jobs_to_cancel=()
trap stop EXIT
fail() { echo "FAIL: $*"; exit 1; }
free_port() { /usr/bin/python3 -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])'; }

[ -e /etc/munge/munge.key ] || setpriv --reuid=munge --regid=munge --init-groups mungekey --create --keyfile=/etc/munge/munge.key
setpriv --reuid=munge --regid=munge --init-groups munged --foreground --socket="$socket" --pid-file="$scratch/munge/munged.pid" \
  --seed-file="$scratch/munge/munged.seed" --log-file="$scratch/munge/munged.log" > "$scratch/log/munged.out" 2>&1 &
pids+=($!)
cat > "$scratch/slurm.conf" <<EOF
ClusterName=crnfrac-test
SlurmctldHost=localhost
SlurmctldPort=$(free_port)
SlurmdPort=$(free_port)
SlurmUser=root
AuthType=auth/munge
AuthInfo=socket=$socket
CredType=cred/munge
StateSaveLocation=$scratch/state
SlurmdSpoolDir=$scratch/spool
SlurmctldPidFile=$scratch/slurmctld.pid
SlurmdPidFile=$scratch/slurmd.pid
SlurmctldLogFile=$scratch/log/slurmctld.log
SlurmdLogFile=$scratch/log/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
JobCompType=jobcomp/none
SchedulerType=sched/builtin
SchedulerParameters=batch_sched_delay=0
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
MailProg=/bin/true
ReturnToService=2
NodeName=localhost NodeAddr=127.0.0.1 CPUs=$(nproc) RealMemory=500 State=UNKNOWN
PartitionName=test Nodes=localhost Default=YES MaxTime=INFINITE State=UP
EOF
export SLURM_CONF=$scratch/slurm.conf
for _ in $(seq 50); do [ -S "$socket" ] && break; sleep 0.1; done
[ -S "$socket" ] || fail "munged did not start: $(cat "$scratch/log/munged.out")"
slurmctld -D -f "$SLURM_CONF" > "$scratch/log/slurmctld.out" 2>&1 &
pids+=($!)
slurmd -D -N localhost -f "$SLURM_CONF" > "$scratch/log/slurmd.out" 2>&1 &
pids+=($!)
for _ in $(seq 150); do [ "$(sinfo -h -o %T 2>/dev/null)" = idle ] && break; sleep 0.1; done
[ "$(sinfo -h -o %T 2>/dev/null)" = idle ] || fail "the node is not idle 15 s after starting the daemons: $(sinfo 2>&1)"
echo "daemons up in $((SECONDS - started)) s"

# The ensemble: 4 tasks of ~2 s (1,056 atoms, 40,000 steps) checkpointing every 1,000 steps.
printf 'sample = "strip.h5"\neta = 1.5\nsteps = 40000\narrest_time = 40\ndrive_speed = 1.0\ndrive_length = 40.0\nsnapshot_every = 0\ncheckpoint_every = 1000\n' > deck.toml
rm -rf ens ref strip.h5 slurm-*.out
submitted=$SECONDS
log=$("$CRNFRAC_SOURCE_DIR/jobs/submit-ensemble" --deck deck.toml --ratios "2.5 3" --repeats 2 --dt0 0.005 --out ens \
  --launcher srun --time 00:05:00 --sample-command "crnfrac lattice --width 22 --length 48 -o strip.h5") || fail "submit-ensemble: $log"
echo "$log"
job() { awk -v kind="$1" '$1 == kind && $2 == "job" { sub(":", "", $3); print $3 }' <<< "$log"; }
sample=$(job sample) array=$(job array) aggregate=$(job aggregate)
[ -n "$sample" ] && [ -n "$array" ] && [ -n "$aggregate" ] || fail "job ids not printed"
[ -d ens/logs ] || fail "submit-ensemble did not make ens/logs"
# The reference: task 0 unrequeued, the template alone (its log folder is the submit directory).
ref=$(DECK=deck.toml RATIOS="2.5 3" REPEATS=2 DT0=0.005 OUT=ref CRNFRAC="$CRNFRAC" \
  sbatch --parsable --array=0 --ntasks=1 --time=00:05:00 --dependency=afterok:"$sample" "$CRNFRAC_SOURCE_DIR/jobs/fracture-array.sbatch")
jobs_to_cancel=("$sample" "$array" "$aggregate" "$ref")

# Requeue task 0 once it runs and has written a checkpoint; Slurm holds a requeued job back for
# two minutes (BeginTime), so release it at once.
deadline=$((SECONDS + 100))
task0=${array}_0
until [ "$(squeue -h -j "$task0" -o %T 2>/dev/null)" = RUNNING ] && ls ens/ratio2.5_rep00.h5.ckpt? >/dev/null 2>&1; do
  [ "$SECONDS" -lt "$deadline" ] || fail "task 0 never ran with a checkpoint: $(squeue 2>&1)"
  sleep 0.05
done
[ ! -e ens/ratio2.5_rep00.json ] || fail "task 0 finished before it could be requeued"
scontrol requeue "$task0"
until [ "$(squeue -h -j "$task0" -o %T 2>/dev/null)" = PENDING ] && scontrol update JobId="$task0" StartTime=now 2>/dev/null; do
  [ "$SECONDS" -lt "$deadline" ] || fail "requeued task 0 never came back to PENDING"
  sleep 0.1
done
echo "requeued task $task0 at $((SECONDS - submitted)) s after submitting"

while [ -n "$(squeue -h -j "$sample,$array,$aggregate,$ref" 2>/dev/null)" ]; do
  [ "$SECONDS" -lt "$deadline" ] || fail "jobs still queued after 100 s: $(squeue 2>&1)"
  sleep 0.2
done
echo "all jobs left the queue $((SECONDS - submitted)) s after submitting"

states=$(for id in "$sample" "$array" "$aggregate" "$ref"; do scontrol show job -o "$id"; done | awk '{
  for (i = 1; i <= NF; i++) { n = index($i, "="); field[substr($i, 1, n - 1)] = substr($i, n + 1) }
  id = field["ArrayTaskId"] == "" ? field["JobId"] : field["ArrayJobId"] "_" field["ArrayTaskId"]
  print id, field["JobName"], field["JobState"], "restarts=" field["Restarts"]; delete field }' | sort -V)
echo "job states:"
echo "$states"
[ "$(wc -l <<< "$states")" -eq 7 ] || fail "expected 7 jobs (sample, 4 tasks, aggregate, reference)"
! grep -v " COMPLETED " <<< "$states" || fail "not every job COMPLETED"
scontrol show job -o "$task0" | grep -q "Restarts=1 " || fail "task 0 was not restarted once"
grep -q "task 0: resuming ens/ratio2.5_rep00.h5 from its checkpoint" "ens/logs/task-${array}_0.out" ||
  fail "requeued task 0 did not resume: $(cat "ens/logs/task-${array}_0.out")"
[ -e "slurm-${ref}_0.out" ] || fail "the template alone did not log to the submit directory"

/usr/bin/python3 - <<'PY' || fail "the requeued task, the reference or the aggregate"
import json
def load(path):
    with open(path) as f:
        return json.load(f)
resumed, reference = load("ens/ratio2.5_rep00.json"), load("ref/ratio2.5_rep00.json")
run = load("ens/ratio2.5_rep00.run.json")
assert 0 < run["steps_run"] < run["steps"], ("the requeued run did not start from a checkpoint", run["steps_run"])
for s in (resumed, reference):
    del s["input"]  # the run file's path
assert resumed == reference, {k: (resumed[k], reference[k]) for k in resumed if resumed[k] != reference.get(k)}
rows = load("ens/ensemble.json")["rows"]
assert [r["delta_ratio"] for r in rows] == [2.5, 3.0], rows
for r in rows:
    assert r["runs"] == 2 and sum(r["outcomes"].values()) == 2, r
with open("ens/curves.png", "rb") as f:
    assert f.read(8) == b"\x89PNG\r\n\x1a\n", "ens/curves.png is not a PNG"
PY
[ -s ens/ensemble.csv ] || fail "no ens/ensemble.csv"
echo "whole test $((SECONDS - started)) s"
echo "slurm: 1 passed, 0 failed"
