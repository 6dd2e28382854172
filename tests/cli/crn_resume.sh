#!/usr/bin/env bash
# crnfrac generate: the same deck and seed give the same file byte for byte, and a run killed
# after a checkpoint and resumed with --resume gives that same file too (a run that cannot be
# killed in time is a failure, not a pass).
set -u
fail() { echo "FAIL: $*" >&2; exit 1; }
deck="$CRNFRAC_SOURCE_DIR/input/crn_small.toml"
"$CRNFRAC" generate "$deck" --no-elastic -q -o a.h5 2>/dev/null || fail "first run"
"$CRNFRAC" generate "$deck" --no-elastic -q -o b.h5 2>/dev/null || fail "second run"
cmp -s a.h5 b.h5 || fail "same deck and seed gave different files"
"$CRNFRAC" generate "$deck" --no-elastic -q --seed 2 -o c.h5 2>/dev/null || fail "other seed"
cmp -s a.h5 c.h5 && fail "another seed gave the same file"

# Kill a run as soon as it has written a checkpoint, then resume it. If the run finishes before
# it can be killed, try again on a larger network (slower); losing the race every time fails.
interrupted=0
for size in "" "--width 80 --length 64" "--width 160 --length 128"; do
  # shellcheck disable=SC2086  # $size is a list of options
  [ -z "$size" ] || "$CRNFRAC" generate "$deck" $size --no-elastic -q -o a.h5 2>/dev/null || fail "run at $size"
  rm -f cut.ckpt r.h5
  # shellcheck disable=SC2086
  "$CRNFRAC" generate "$deck" $size --no-elastic -q --checkpoint-seconds 0.001 --checkpoint cut.ckpt -o r.h5 2>/dev/null &
  pid=$!
  for _ in $(seq 1 3000); do [ -e cut.ckpt ] && break; sleep 0.01; done
  kill -9 $pid 2>/dev/null
  wait $pid 2>/dev/null
  [ -e r.h5 ] || { interrupted=1; break; }
  echo "note: the run (${size:-deck size}) finished before it could be killed; trying a larger one"
done
[ $interrupted = 1 ] || fail "every run finished before it could be killed: resume not exercised"
[ -e cut.ckpt ] || fail "no checkpoint was written"
# shellcheck disable=SC2086
"$CRNFRAC" generate "$deck" $size --no-elastic -q --checkpoint cut.ckpt --resume -o r.h5 2>/dev/null || fail "resume"
cmp -s a.h5 r.h5 || fail "resumed run differs from the uninterrupted one"
[ ! -e cut.ckpt ] || fail "checkpoint left behind after a successful run"
exit 0
