#!/usr/bin/env bash
# The readers' fuzz harness: valid inputs made here, then $1 (fuzz_readers) mutates and reads
# ${FUZZ_CASES:-500} of each, seeded (FUZZ_SEED, default 1) so that a failure can be replayed.
set -euo pipefail
: "${CRNFRAC:?set CRNFRAC to the crnfrac binary}"
harness=$1
"$CRNFRAC" lattice --width 8 --length 16 --periodic-y -o sample.h5 >/dev/null
"$CRNFRAC" lattice --width 16 --length 16 -o strip.h5 >/dev/null
"$CRNFRAC" export sample.h5 -o sample.data >/dev/null
cat >fracture.toml <<'TOML'
sample = "strip.h5"
delta = 3.0
steps = 4
snapshot_every = 2
resistance_every = 2
crack_length = 10.0
TOML
"$CRNFRAC" fracture fracture.toml -o run.h5 2>/dev/null
cp "${CRNFRAC_SOURCE_DIR:?}/input/crn_small.toml" crn.toml
"$harness" "${FUZZ_CASES:-500}" sample.h5 run.h5 fracture.toml crn.toml sample.data "${FUZZ_SEED:-1}"
