#!/usr/bin/env bash
# crnfrac fracture bad input under mpirun -n 2: every case exits non-zero on every rank (mpirun
# reports status 2), rank 0 prints exactly one "crnfrac: error:" line naming the key or file, and
# no run file is left behind that looks complete.
set -euo pipefail
: "${CRNFRAC:?set CRNFRAC to the crnfrac binary}"
mpirun=(mpirun -n 2 --oversubscribe)
failures=0

"$CRNFRAC" lattice --width 42 --length 64 -o strip.h5 >/dev/null
"$CRNFRAC" lattice --width 8 --length 16 --periodic-y -o torus.h5 >/dev/null
"$CRNFRAC" lattice --width 2 --length 8 -o tiny.h5 >/dev/null
"$CRNFRAC" generate "${CRNFRAC_SOURCE_DIR:?}/input/crn_small.toml" --width 24 --length 16 -q -o crn.h5 >/dev/null
cat >deck.toml <<'TOML'
sample = "strip.h5"
delta = 10.0
steps = 10
TOML
cat >unknown.toml <<'TOML'
sample = "strip.h5"
delta = 10.0
viscosity = 1.5
TOML

# expect_bad NAME NEEDLE -- ARGS...
expect_bad() {
  local name=$1 needle=$2
  shift 3
  local status=0
  rm -f run.h5 run.xmf
  "${mpirun[@]}" "$CRNFRAC" fracture "$@" -o run.h5 >stdout.txt 2>stderr.txt || status=$?
  local problem="" errors
  errors=$(grep -c '^crnfrac: error:' stderr.txt || true)
  [[ $status != 0 ]] || problem+=" exit status 0;"
  [[ $errors == 1 ]] || problem+=" $errors error lines (want 1);"
  grep -qF -- "$needle" stderr.txt || problem+=" stderr does not name '$needle';"
  [[ ! -e run.h5 && ! -e run.xmf ]] || problem+=" run file left behind;"
  if compgen -G "*.tmp*" >/dev/null; then problem+=" temporary file left;"; fi
  if [[ -n $problem ]]; then
    echo "FAIL $name:$problem"
    sed 's/^/    stderr: /' stderr.txt
    failures=$((failures + 1))
  else
    echo "ok   $name: $(grep '^crnfrac: error:' stderr.txt)"
  fi
}

expect_bad "unknown deck key" "unknown key 'viscosity'" -- unknown.toml
expect_bad "unknown --set key" "unknown key 'stepz'" -- deck.toml --set stepz=5
expect_bad "malformed --set" "expected key=value" -- deck.toml --set steps
expect_bad "wrong type" "steps: must be an integer" -- deck.toml --set steps=1.5
expect_bad "negative dt" "dt: -0.01 must be > 0" -- deck.toml --set dt=-0.01
expect_bad "negative balance_every" "balance_every: -5 must be >= 0" -- deck.toml --set balance_every=-5
expect_bad "unstable dt" "exceeds the stability estimate" -- deck.toml --set dt=0.5
expect_bad "delta and delta_ratio" "exactly one of 'delta'" -- deck.toml --set delta_ratio=2
expect_bad "delta too large" "stretches the uniformly strained sample" -- deck.toml --set delta=40
expect_bad "no grip rows" "no bottom grip row" -- deck.toml --set sample=torus.h5
expect_bad "missing sample" "nothere.h5" -- deck.toml --set sample=nothere.h5
expect_bad "too many ranks" "strips" -- deck.toml --set sample=tiny.h5 --set delta=0.1
expect_bad "CRN moduli of another model" "measured with k_theta = 1" -- deck.toml --set sample=crn.h5 --set k_theta=0.5
expect_bad "restart without checkpoint" "no readable checkpoint" -- deck.toml --restart
expect_bad "negative window" "window_length: -1 must be >= 0" -- deck.toml --set window_length=-1
expect_bad "window shorter than the strip" "window_length: 300 must be >= the strip length" -- deck.toml --set window_length=300
expect_bad "window ahead too far" "window_ahead: 400 must be in" -- deck.toml --set window_length=1000 --set window_ahead=400
expect_bad "window with R(t)" "resistance_every: 10 with a moving window" -- deck.toml --set window_length=1000 --set resistance_every=10
expect_bad "window with periodic x" "window_length: a moving window needs free ends" -- deck.toml --set window_length=1000 --set periodic_x=true

# A good run for contrast: exit 0, the run file and its XDMF companion, no .partial left.
rm -f run.h5 run.xmf
if "${mpirun[@]}" "$CRNFRAC" fracture deck.toml -o run.h5 >stdout.txt 2>stderr.txt && [[ -e run.h5 && -e run.xmf && ! -e run.h5.partial ]]; then
  echo "ok   good run"
else
  echo "FAIL good run"; sed 's/^/    stderr: /' stderr.txt; failures=$((failures + 1))
fi
exit $((failures > 0))
