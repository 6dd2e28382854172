#!/usr/bin/env bash
# Sample -> LAMMPS data -> sample keeps everything crnfrac stores: positions bit for bit, bonds,
# grips, box and boundary; so energies agree to round-off. Checked on a zigzag strip, an armchair
# torus and a perturbed torus (non-zero energy, so "equal energy" is not trivially 0 = 0).
set -euo pipefail
: "${CRNFRAC:?set CRNFRAC to the crnfrac binary}"
py=/usr/bin/python3
helper=$CRNFRAC_SOURCE_DIR/tools/lammps_input.py

"$CRNFRAC" lattice --width 10 --length 6 -o strip.h5 >/dev/null
"$CRNFRAC" lattice --width 12 --length 8 --orientation armchair --periodic-y -o torus.h5 >/dev/null
"$CRNFRAC" export torus.h5 -o torus.data >/dev/null
"$py" "$helper" perturb torus.data perturbed.data --sigma 0.2 --seed 7 --max-length 4.9 >/dev/null
"$CRNFRAC" import perturbed.data -o perturbed.h5 >/dev/null

for name in strip torus perturbed; do
  "$CRNFRAC" export $name.h5 -o $name.rt.data >/dev/null
  "$CRNFRAC" import $name.rt.data -o $name.rt.h5 >/dev/null
  "$CRNFRAC" energy $name.h5 --k-theta 0.7 --json >$name.json
  "$CRNFRAC" energy $name.rt.h5 --k-theta 0.7 --json >$name.rt.json
  "$py" - $name <<'EOF'
import json, sys
import h5py, numpy as np
name = sys.argv[1]
def load(path):
    with h5py.File(path) as f:
        g = f["/particles/network"]
        return {"position": g["position"][:], "bonds": f["/connectivity/bonds"][:],
                "grip": g["grip"][:] if "grip" in g else np.zeros(len(g["position"]), np.int8),
                "edges": g["box/edges"][:], "boundary": [b.decode() if isinstance(b, bytes) else b
                                                         for b in g["box"].attrs["boundary"]]}
a, b = load(f"{name}.h5"), load(f"{name}.rt.h5")
for key in ("position", "bonds", "grip", "edges"):
    assert np.array_equal(a[key], b[key]), f"{name}: {key} changed in the round trip"
assert a["boundary"] == b["boundary"], f"{name}: boundary {a['boundary']} became {b['boundary']}"
with h5py.File(f"{name}.rt.h5") as f:
    p = f["/parameters"].attrs
    assert p["generator"] in ("lammps-import", b"lammps-import") and "source" in p, f"{name}: provenance missing"
ea, eb = json.load(open(f"{name}.json")), json.load(open(f"{name}.rt.json"))
for key in ("E_bond", "E_angle", "E_total"):
    assert abs(ea[key] - eb[key]) <= 1e-14 * max(abs(ea[key]), 1e-300), f"{name}: {key} {ea[key]} != {eb[key]}"
print(f"ok {name}: {len(a['position'])} atoms, boundary {a['boundary']}, E_total {ea['E_total']:.17g}")
EOF
done
grep -q '"E_total": 0' perturbed.json && { echo "FAIL: the perturbed sample has zero energy"; exit 1; }
echo "round trips pass"
