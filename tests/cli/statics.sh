#!/usr/bin/env bash
# crnfrac elastic and griffith end to end on honeycombs: the measured constants match the closed
# forms (docs/model.md, Elastic constants), Delta_G (total grip displacement) of the 82-level strip is 9.186
# with the continuum value within 1%, the strained Rayleigh speed (--strain-yy) is the closed-form
# c_R at zero strain and larger when stretched, and the moduli source rules of `griffith` hold.
set -euo pipefail
: "${CRNFRAC:?set CRNFRAC to the crnfrac binary}"
py=/usr/bin/python3

"$CRNFRAC" lattice --width 16 --length 6 --periodic-y -o torus.h5 >/dev/null
"$CRNFRAC" lattice --width 82 --length 8 -o strip.h5 >/dev/null
"$CRNFRAC" elastic torus.h5 --k-theta 1 --json >elastic.json
"$CRNFRAC" griffith strip.h5 --json >griffith.json
"$py" - <<'PY'
import json
e = json.load(open("elastic.json"))
for key, want in {"B": 0.288675, "mu": 0.126735, "mu_simple": 0.126735, "C11": 0.415410, "C22": 0.415410,
                  "c_l": 2.9384, "c_t": 1.6230, "c_R": 1.5002}.items():
    assert abs(e[key] / want - 1) < 2e-4, (key, e[key], want)
    assert abs(e["relative_deviation"][key]) < 1e-4, (key, e["relative_deviation"][key])
assert abs(e["density"] - 1 / (0.75 * 3 ** 0.5 * 16)) < 1e-12
g = json.load(open("griffith.json"))
assert abs(g["W"] - 244) < 1e-9, g["W"]
assert abs(g["n_b"] - 1 / (3 ** 0.5 * 4)) < 1e-12, g["n_b"]
assert abs(g["delta_G_discrete"] / 9.186 - 1) < 5e-3, g["delta_G_discrete"]
assert abs(g["delta_G_continuum"] / g["delta_G_discrete"] - 1) < 1e-2
assert g["delta_G"] == g["delta_G_discrete"]
print("ok   elastic and griffith JSON: B %.6f mu %.6f c_R %.5f, Delta_G %.4f / %.4f" %
      (e["B"], e["mu"], e["c_R"], g["delta_G_discrete"], g["delta_G_continuum"]))
PY

"$CRNFRAC" elastic torus.h5 --strain-yy 0 --json >strained0.json
"$CRNFRAC" elastic torus.h5 --strain-yy 0.0753 --json >strained2.json  # 2 Delta_G over W = 244
"$CRNFRAC" elastic torus.h5 --strain-yy 0.0753 >strained2.txt
grep -q "c_R_strained" strained2.txt
"$py" - <<'PY'
import json
z, s = (json.load(open(f)) for f in ("strained0.json", "strained2.json"))
assert abs(z["strained"]["c_R"] / z["closed_form"]["c_R"] - 1) < 1e-6, z["strained"]
assert abs(z["strained"]["c_limit"] / z["closed_form"]["c_t"] - 1) < 1e-6, z["strained"]
t = s["strained"]
A = t["A"]
assert abs(A["A1212"] - A["A1221"] - t["sigma"]["yy"]) < 1e-6 and t["sigma"]["yy"] > 0.01, t
assert 1.03 < t["c_R_over_unstrained"] < 1.15 and t["c_R"] < t["c_limit"], t
print("ok   strained Rayleigh speed: %.6f at zero strain (closed form %.6f), %.4f c_R at strain_yy 0.0753" %
      (z["strained"]["c_R"], z["closed_form"]["c_R"], t["c_R_over_unstrained"]))
PY

# expect_status STATUS NEEDLE -- ARGS...: crnfrac ARGS exits with STATUS and stderr names NEEDLE.
expect_status() {
  local want=$1 needle=$2
  shift 3
  local status=0
  "$CRNFRAC" "$@" >stdout.txt 2>stderr.txt || status=$?
  if [[ $status != "$want" ]] || { [[ -n $needle ]] && ! grep -qF -- "$needle" stderr.txt; }; then
    echo "FAIL crnfrac $*: exit $status (want $want), stderr: $(cat stderr.txt)"
    exit 1
  fi
  echo "ok   crnfrac $*: exit $status ${needle:+($(cat stderr.txt))}"
}

# A strip that is not a honeycomb by its /parameters (round trip through LAMMPS) needs moduli.
"$CRNFRAC" export strip.h5 -o strip.data >/dev/null
"$CRNFRAC" import strip.data -o imported.h5 >/dev/null
expect_status 2 "--B and --mu" -- griffith imported.h5
expect_status 2 "--B" -- griffith imported.h5 --B 0.3
expect_status 0 "" -- griffith imported.h5 --B 0.2886751345948129 --mu 0.1267354249440642 --json
"$py" -c "import json; g = json.load(open('stdout.txt')); assert abs(g['delta_G_discrete'] / 9.186 - 1) < 5e-3, g"
expect_status 2 "strip.h5" -- elastic strip.h5
expect_status 2 "torus.h5" -- griffith torus.h5
