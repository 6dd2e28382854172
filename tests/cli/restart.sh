#!/usr/bin/env bash
# --restart refuses, in one line, what it cannot continue: a sample edited in place under the same
# name (the checkpoint fingerprints the sample's content, not its name), other physics (the
# message names the keys that differ), and fewer steps than the checkpoint has run. A matching
# restart continues and rewrites /parameters with the new step limit.
source "$(dirname "$0")/expect.bash"
py=/usr/bin/python3

"$CRNFRAC" lattice --width 42 --length 64 -o strip.h5 >/dev/null
printf 'sample = "strip.h5"\ndelta = 10.0\nsteps = 12\ncheckpoint_every = 5\nsnapshot_every = 4\n' >deck.toml
"$CRNFRAC" fracture deck.toml -o run.h5 2>/dev/null
check "the first run leaves checkpoints" test -e run.h5.ckpt0 -a -e run.h5.ckpt1

expect_bad "restart with fewer steps than the checkpoint" "give steps >= 10" - -- \
  "$CRNFRAC" fracture deck.toml --set steps=3 --restart -o run.h5
expect_bad "restart with other physics (one line, the key named)" "eta 1.5 (checkpoint) vs 0.5 (now)" - -- \
  "$CRNFRAC" fracture deck.toml --set eta=0.5 --restart -o run.h5
cp strip.h5 strip_original.h5
"$py" - <<'PY'
import h5py
with h5py.File("strip.h5", "a") as f:
    f["/particles/network/position"][5, 0] += 0.01
PY
expect_bad "restart on a sample edited in place" "the sample is not the one the run started from" - -- \
  "$CRNFRAC" fracture deck.toml --restart -o run.h5
cp strip_original.h5 strip.h5

status=0
"$CRNFRAC" fracture deck.toml --set steps=16 --restart -o run.h5 >stdout.txt 2>stderr.txt || status=$?
check "a matching restart continues" test "$status" == 0
steps=$("$py" -c 'import h5py; print(h5py.File("run.h5")["/parameters"].attrs["steps"])')
check "the restarted run's /parameters has steps = 16 (got $steps)" test "$steps" == 16
finish
