#!/usr/bin/env bash
# crnfrac resistance end to end on a small zigzag strip: the intact layer gives R0 = (ny-1)/nx, a
# crack from the left raises R with the dual rule and not with the literal one (the midline bonds
# are parallel to the current), a crack through gives an open circuit (null), 2 ranks agree with 1,
# and bad input exits 2 with one line.
set -euo pipefail
: "${CRNFRAC:?set CRNFRAC to the crnfrac binary}"
py=/usr/bin/python3

"$CRNFRAC" lattice --width 10 --length 12 -o strip.h5 >/dev/null
"$CRNFRAC" resistance strip.h5 --json >intact.json
"$CRNFRAC" resistance strip.h5 --cut-length 40 --json >dual.json
"$CRNFRAC" resistance strip.h5 --cut-length 40 --rule literal --json >literal.json
"$CRNFRAC" resistance strip.h5 --cut-length 1e6 --json >through.json
mpiexec -n 2 --oversubscribe "$CRNFRAC" resistance strip.h5 --cut-length 40 --json >dual2.json
printf '# two bonds\n0\n\n 1 \n' >broken.txt
"$CRNFRAC" resistance strip.h5 --broken broken.txt --json >listed.json

$py - <<'PY'
import json
load = lambda name: json.load(open(name))
intact, dual, literal, through, dual2, listed = map(load, ["intact.json", "dual.json", "literal.json",
                                                      "through.json", "dual2.json", "listed.json"])
assert abs(intact["R"] / ((intact["ny"] - 1) / intact["nx"]) - 1) < 1e-10, intact
assert abs(intact["R0"] - (intact["ny"] - 1) / intact["nx"]) < 1e-15, intact
assert dual["broken_bonds"] > 0 and dual["R_over_R0"] > 1.05, dual
assert abs(literal["R_over_R0"] - 1) < 1e-9, literal
assert through["R"] is None and through["connected"] is False, through
assert abs(dual2["R"] / dual["R"] - 1) < 1e-10 and dual2["ranks"] == 2, (dual, dual2)
assert listed["broken_bonds"] == 2 and listed["R"] > intact["R"], listed
print("ok   resistance: R0, dual vs literal, open circuit, 2 ranks, bond list")
PY

failures=0
source "$(dirname "$0")/../cli_support.bash"  # expect_bad
printf '3\nseven\n' >bad.txt
printf '99999999\n' >range.txt
expect_bad "bond list syntax" "bad.txt:2" -- resistance strip.h5 --broken bad.txt
expect_bad "bond out of range" "99999999" -- resistance strip.h5 --broken range.txt
expect_bad "negative spacing" "--spacing" -- resistance strip.h5 --spacing -1
expect_bad "unknown rule" "--rule" -- resistance strip.h5 --rule sideways
expect_bad "both crack sources" "--cut-length" -- resistance strip.h5 --broken bad.txt --cut-length 3
exit $((failures > 0))
