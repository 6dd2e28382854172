#!/usr/bin/env bash
# crnfrac generate: the same deck and seed give the same file byte for byte, and a run killed
# after a checkpoint and resumed with --resume gives that same file too.
set -u
fail() { echo "FAIL: $*" >&2; exit 1; }
deck="$CRNFRAC_SOURCE_DIR/input/crn_small.toml"
"$CRNFRAC" generate "$deck" --no-elastic -q -o a.h5 2>/dev/null || fail "first run"
"$CRNFRAC" generate "$deck" --no-elastic -q -o b.h5 2>/dev/null || fail "second run"
cmp -s a.h5 b.h5 || fail "same deck and seed gave different files"
"$CRNFRAC" generate "$deck" --no-elastic -q --seed 2 -o c.h5 2>/dev/null || fail "other seed"
cmp -s a.h5 c.h5 && fail "another seed gave the same file"

# Kill a run as soon as it has written a checkpoint, then resume it.
"$CRNFRAC" generate "$deck" --no-elastic -q --checkpoint-seconds 0.001 --checkpoint cut.ckpt -o r.h5 2>/dev/null &
pid=$!
for _ in $(seq 1 600); do [ -e cut.ckpt ] && break; sleep 0.01; done
kill -9 $pid 2>/dev/null
wait $pid 2>/dev/null
if [ -e r.h5 ]; then echo "note: the run finished before it could be killed; resume not exercised"; exit 0; fi
[ -e cut.ckpt ] || fail "no checkpoint was written"
"$CRNFRAC" generate "$deck" --no-elastic -q --checkpoint cut.ckpt --resume -o r.h5 2>/dev/null || fail "resume"
cmp -s a.h5 r.h5 || fail "resumed run differs from the uninterrupted one"
[ ! -e cut.ckpt ] || fail "checkpoint left behind after a successful run"
exit 0
