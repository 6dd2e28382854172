#!/usr/bin/env bash
# crnfrac fracture + summary end to end at 2 ranks: a crack running at 3 Delta_G in a 42 x 64
# honeycomb strip runs through, straight, at dL/dt = 0.722 v; a driven start at Delta_G arrests
# (a record, exit 0); the run stores the Rayleigh speed of the uniformly strained strip, the same
# from the built-in honeycomb torus and from a torus given by the deck key 'torus', and a run file
# without it summarises as unknown (null), never NaN; bad input (not a run file, no seed, a window shorter than the transient, a
# run cut short while the crack still ran) gives one "crnfrac: error:" line and exit status 2;
# tools/dev/tip-bonds reads the arrested crack's tip.
set -euo pipefail
: "${CRNFRAC:?set CRNFRAC to the crnfrac binary}"
mpirun=(mpirun -n 2 --oversubscribe)
py=/usr/bin/python3
failures=0
fail() { echo "FAIL $1"; failures=$((failures + 1)); }

"$CRNFRAC" lattice --width 42 --length 64 -o strip.h5 >/dev/null
common=(--set sample=strip.h5 --set eta=1.5 --set dt=0.02 --set progress_every=0 --set snapshot_every=0 --set checkpoint_every=0)

"${mpirun[@]}" "$CRNFRAC" fracture "${common[@]}" --set delta_ratio=3 --set steps=20000 -o run.h5 2>fracture.txt >/dev/null
"$CRNFRAC" summary run.h5 --json >summary.json
"$CRNFRAC" summary run.h5 >summary.txt || fail "text summary"
if grep -qi nan summary.json summary.txt; then fail "NaN printed"; fi
if $py - summary.json <<'PY'
import json, sys
r = json.load(open(sys.argv[1]))
for key in ("delta_ratio", "eta", "dt", "v_over_cR", "v_over_cR_err", "dLdt_over_v", "dLdt_rms_over_cR", "branches", "outcome"):
    assert key in r, key
print(f"  v/c_R = {r['v_over_cR']:.4f} +- {r['v_over_cR_err']:.4f}, (dL/dt)/v = {r['dLdt_over_v']:.4f}, "
      f"dL/dt RMS/c_R = {r['dLdt_rms_over_cR']:.4f}, outcome {r['outcome']}")
assert r["outcome"] == "through", r["outcome"]
assert abs(r["delta_ratio"] - 3) < 1e-12
# Measured 0.974 +- 0.001 (docs/fracture.md, Crack measurements); the straight lattice crack is
# deterministic, so a band of 0.5% catches a change in the dynamics or the measurement.
assert abs(r["v_over_cR"] - 0.974) < 0.005, r["v_over_cR"]
assert abs(r["dLdt_over_v"] / 0.7217 - 1) < 0.1
assert r["off_midline_bonds"] == 0 and r["branches"]["count"] == 0
# Stretched by strain_yy = Delta/W the lattice is stiffer: c_R_strained > c_R, and v/c_R_strained = v/c_R_strained.
print(f"  strain_yy = {r['strain_yy']:.4f}: c_R_strained / c_R = {r['c_R_strained'] / r['c_R']:.4f}, "
      f"v/c_R_strained = {r['v_over_cR_strained']:.4f}")
assert abs(r["strain_yy"] - 3 * r["delta_G"] / 124) < 1e-12  # W = 124 for 42 levels
assert 1.05 < r["c_R_strained"] / r["c_R"] < 1.3
assert abs(r["v_over_cR_strained"] - r["v"] / r["c_R_strained"]) < 1e-12
PY
then echo "ok   running crack"; else fail "running crack summary"; cat summary.json; fi

# The deck key 'torus' (here a honeycomb torus file) gives the same c_R_strained as the built-in one.
"$CRNFRAC" lattice --width 8 --length 4 --periodic-y -o torus.h5 >/dev/null
"${mpirun[@]}" "$CRNFRAC" fracture "${common[@]}" --set delta_ratio=3 --set steps=0 --set torus=torus.h5 -o torus_run.h5 \
  2>/dev/null >/dev/null
if $py - run.h5 torus_run.h5 <<'PY'
import h5py, sys
a, b = (h5py.File(f)["parameters"].attrs for f in sys.argv[1:])
assert abs(a["c_R_strained"] / b["c_R_strained"] - 1) < 1e-9, (a["c_R_strained"], b["c_R_strained"])
PY
then echo "ok   torus key"; else fail "torus key"; fi

# A strip that is neither a honeycomb by its /parameters nor given a torus: c_R_strained unknown (NaN in /parameters).
"$CRNFRAC" export strip.h5 -o strip.data >/dev/null
"$CRNFRAC" import strip.data -o imported.h5 >/dev/null
"${mpirun[@]}" "$CRNFRAC" fracture "${common[@]}" --set sample=imported.h5 --set delta=10 --set steps=0 -o imported_run.h5 \
  2>imported.txt >/dev/null
if grep -q "c_R_strained unknown" imported.txt &&
   $py -c "import h5py, math; assert math.isnan(h5py.File('imported_run.h5')['parameters'].attrs['c_R_strained'])"
then echo "ok   no torus: c_R_strained unknown"; else fail "no torus"; cat imported.txt; fi

# A run file from before c_R_strained was stored: unknown in the text, null in JSON, no NaN.
cp run.h5 old.h5
$py -c "import h5py; f = h5py.File('old.h5', 'r+'); [f['parameters'].attrs.__delitem__(k) for k in ('c_R_strained', 'strain_yy')]"
if "$CRNFRAC" summary old.h5 --json >old.json && "$CRNFRAC" summary old.h5 >old.txt && ! grep -qi nan old.json old.txt &&
   grep -q "c_R_strained = unknown" old.txt && $py - old.json <<'PY'
import json, sys
r = json.load(open(sys.argv[1]))
assert r["v_over_cR_strained"] is None and r["c_R_strained"] is None and r["v_over_cR"] > 0, r
PY
then echo "ok   old run file without c_R_strained"; else fail "old run file without c_R_strained"; fi

# A driven start at Delta_G: the crack is cut 40 ahead, then stops: outcome arrested, v = 0.
"${mpirun[@]}" "$CRNFRAC" fracture "${common[@]}" --set delta_ratio=1 --set steps=5000 --set drive_speed=1 \
  --set drive_length=40 -o arrested.h5 2>/dev/null >/dev/null
if "$CRNFRAC" summary arrested.h5 --json >arrested.json && $py - arrested.json <<'PY'
import json, sys
r = json.load(open(sys.argv[1]))
assert r["outcome"] == "arrested" and r["v_over_cR"] == 0 and r["dLdt_over_v"] is None, r
PY
then echo "ok   arrested crack"; else fail "arrested crack"; cat arrested.json; fi

# tools/dev/tip-bonds on cracks driven 40 ahead at 0.5, 1 and 1.5 Delta_G, which all stop at the same
# tip: its bonds are intact (stretch below 1), and the static thresholds extrapolated linearly from
# the three agree within 10%, falling slightly with the driving (the tip field stiffens).
for ratio in 0.5 1.5; do
  "${mpirun[@]}" "$CRNFRAC" fracture "${common[@]}" --set delta_ratio=$ratio --set steps=5000 --set drive_speed=1 \
    --set drive_length=40 -o arrested$ratio.h5 2>/dev/null >/dev/null
done
if "$CRNFRAC_SOURCE_DIR/tools/dev/tip-bonds" arrested0.5.h5 arrested.h5 arrested1.5.h5 >tip.txt && $py - tip.txt <<'PY'
import re, sys
lines = open(sys.argv[1]).read().splitlines()
assert len(lines) == 3, lines
tips, thresholds = [], []
for line, ratio in zip(lines, (0.5, 1.0, 1.5)):
    print("  " + line)
    tips.append(float(re.search(r"tip x ([0-9.]+),", line).group(1)))
    stretch = float(re.search(r"near the tip: ([0-9.]+) at", line).group(1))
    thresholds.append(float(re.search(r"threshold ([0-9.]+) Delta_G", line).group(1)))
    assert 0.05 < stretch < 1.0 and thresholds[-1] > ratio, (stretch, thresholds[-1])
assert max(tips) - min(tips) < 1.0, tips
assert thresholds[0] >= thresholds[1] >= thresholds[2] and thresholds[0] / thresholds[2] < 1.1, thresholds
PY
then echo "ok   tip bonds of arrested cracks"; else fail "tip bonds"; cat tip.txt; fi

# expect_bad NAME NEEDLE FILE [OPTIONS...]
expect_bad() {
  local name=$1 needle=$2
  shift 2
  local status=0
  "$CRNFRAC" summary "$@" >stdout.txt 2>stderr.txt || status=$?
  local problem="" errors
  errors=$(grep -c '^crnfrac: error:' stderr.txt || true)
  [[ $status == 2 ]] || problem+=" exit status $status (want 2);"
  [[ $errors == 1 ]] || problem+=" $errors error lines (want 1);"
  grep -qF -- "$needle" stderr.txt || problem+=" stderr does not name '$needle';"
  if grep -qi nan stdout.txt; then problem+=" NaN printed;"; fi
  if [[ -n $problem ]]; then fail "$name:$problem"; sed 's/^/    stderr: /' stderr.txt; else echo "ok   $name: $(cat stderr.txt)"; fi
}

"${mpirun[@]}" "$CRNFRAC" fracture "${common[@]}" --set delta_ratio=3 --set steps=200 --set crack_length=0 -o noseed.h5 2>/dev/null >/dev/null
"${mpirun[@]}" "$CRNFRAC" fracture "${common[@]}" --set delta_ratio=3 --set steps=3000 -o cut_short.h5 2>/dev/null >/dev/null

expect_bad "missing file" "nothere.h5" nothere.h5
expect_bad "a sample, not a run" "not the run file of a finished crnfrac fracture run" strip.h5
expect_bad "no seed crack" "no seed crack" noseed.h5
expect_bad "window shorter than the transient" "the sample is too short" run.h5 --transient 1000
expect_bad "crack still running at the end" "still advancing" cut_short.h5
exit $((failures > 0))
