#!/usr/bin/env bash
# tools/scaling on a tiny honeycomb at 1 and 2 ranks: the weak-scaling strips hold P times the
# atoms, a strip edge of a honeycomb has about one ghost atom per level (the halo is one bond
# deep; where the cut meets the zigzag rows sets a few more or fewer), the halo carries x, y, vx,
# vy of those ghosts both ways, the cost model's
# estimate gives efficiencies in (0, 1] falling with the rank count, and the figure is written.
set -euo pipefail
: "${CRNFRAC:?}" "${CRNFRAC_SOURCE_DIR:?}"
rm -rf scaling
CRNFRAC=$CRNFRAC "$CRNFRAC_SOURCE_DIR/tools/scaling" --width 22 --length 48 --steps 50 --ranks 1 2 --out scaling >scaling.log
test -s scaling/scaling.png || { echo "FAIL: no scaling.png"; exit 1; }
/usr/bin/python3 - scaling/scaling.json <<'PY'
import json, sys
d = json.load(open(sys.argv[1]))
rows = {(r["kind"], r["ranks"]): r for r in d["rows"]}
fail = []
if rows[("weak", 2)]["atoms"] != 2 * rows[("weak", 1)]["atoms"]:
    fail.append(f"weak scaling: {rows[('weak', 2)]['atoms']} atoms at 2 ranks for {rows[('weak', 1)]['atoms']} at 1")
for kind in ("strong", "weak"):
    r = rows[(kind, 2)]
    if not 18 <= r["ghosts_per_boundary"] <= 26:
        fail.append(f"{kind}: {r['ghosts_per_boundary']} ghosts per strip edge, expected about 22 (one per level)")
    if r["halo_bytes_per_boundary_step"] != 2 * 4 * 8 * r["ghosts_per_boundary"]:
        fail.append(f"{kind}: {r['halo_bytes_per_boundary_step']} halo bytes per edge and step")
    if r["messages_per_rank_step"] != 2:
        fail.append(f"{kind}: {r['messages_per_rank_step']} messages per rank and step at 2 ranks")
eff = [e["efficiency"] for e in d["cost_model"]["prediction"]]
if not all(0 < e <= 1 for e in eff) or eff != sorted(eff, reverse=True):
    fail.append(f"estimated efficiencies {eff}")
if not d["rows"][0]["machine"]["cpu"]:
    fail.append("no CPU model")
print("\n".join("FAIL: " + f for f in fail) or "scaling: counts and estimate consistent")
sys.exit(1 if fail else 0)
PY
