#!/usr/bin/env bash
# Numbers that are not finite or out of range, in sample files, LAMMPS data, decks and options:
# each is refused at once with one line naming the file, key or option (no misleading error
# later, no silent wrap-around of integers, no run of a sample without bonds).
source "$(dirname "$0")/expect.bash"
py=/usr/bin/python3

"$CRNFRAC" lattice --width 42 --length 64 -o strip.h5 >/dev/null
"$CRNFRAC" lattice --width 8 --length 16 --periodic-y -o torus.h5 >/dev/null
"$py" - <<'PY'
import shutil, h5py, numpy as np
def edited(name, source, edit):
    shutil.copy(source, name)
    with h5py.File(name, "a") as f:
        edit(f)
def position(value):
    def edit(f):
        p = f["/particles/network/position"][...]
        p[3, 0] = value
        f["/particles/network/position"][...] = p
    return edit
def edges(value):
    def edit(f):
        f["/particles/network/box/edges"][0] = value
    return edit
def no_bonds(f):
    del f["/connectivity/bonds"]
    f["/connectivity/bonds"] = np.zeros((0, 2), dtype=np.int32)
edited("nan_position.h5", "torus.h5", position(np.nan))
edited("inf_position.h5", "torus.h5", position(np.inf))
edited("far_position.h5", "torus.h5", position(1e300))
edited("inf_box.h5", "torus.h5", edges(np.inf))
edited("tiny_box.h5", "strip.h5", edges(1e-3))
edited("no_bonds.h5", "strip.h5", no_bonds)
def shrunk(f):  # the whole strip scaled into a box edge of 1e-3
    scale = 1e-3 / f["/particles/network/box/edges"][0]
    f["/particles/network/box/edges"][...] *= scale
    f["/particles/network/position"][...] *= scale
edited("shrunk.h5", "strip.h5", shrunk)
PY
printf 'sample = "strip.h5"\ndelta = 10.0\nsteps = 4\n' >deck.toml

# Sample files.
expect_bad "NaN position" "nan_position.h5: atom 3 at (nan," - -- "$CRNFRAC" energy nan_position.h5
expect_bad "infinite position" "inf_position.h5: atom 3 at (inf," - -- "$CRNFRAC" rings inf_position.h5
expect_bad "position 1e300" "far_position.h5: atom 3 at (1e+300," - -- "$CRNFRAC" energy far_position.h5
expect_bad "infinite box" "inf_box.h5: box lengths must be finite and positive" - -- "$CRNFRAC" energy inf_box.h5
expect_bad "box edge 1e-3 (griffith)" "tiny_box.h5: atom 1 at (6.9" - -- "$CRNFRAC" griffith tiny_box.h5
expect_bad "box edge 1e-3 (fracture)" "tiny_box.h5: atom 1 at (6.9" - -- \
  "${mpirun2[@]}" "$CRNFRAC" fracture deck.toml --set sample=tiny_box.h5 -o run.h5
expect_bad "strip shrunk to a box edge of 1e-3 (griffith)" "shrunk.h5: the mean bond length" - -- "$CRNFRAC" griffith shrunk.h5
expect_bad "strip shrunk to a box edge of 1e-3 (fracture)" "the mean bond length" - -- \
  "${mpirun2[@]}" "$CRNFRAC" fracture deck.toml --set sample=shrunk.h5 -o run.h5
expect_bad "a sample without bonds (fracture)" "no_bonds.h5: the sample has no bonds" - -- \
  "$CRNFRAC" fracture deck.toml --set sample=no_bonds.h5 -o run.h5
expect_bad "a sample without bonds (energy)" "no_bonds.h5: the sample has no bonds" - -- "$CRNFRAC" energy no_bonds.h5

# LAMMPS data.
printf 'test\n\n2 atoms\n1 bonds\n0 10 xlo xhi\n0 10 ylo yhi\n-0.5 0.5 zlo zhi\n\nAtoms # angle\n\n1 1 1 1 1 0\n2 1 1 1e308 2 0\n\nBonds\n\n1 1 1 2\n' >far.data
expect_bad "import an atom at x = 1e308" "far.data:12: atom 2 at (1e+308" out.h5 -- "$CRNFRAC" import far.data -o out.h5

# Options.
expect_bad "lattice --a inf" "--a: must be a finite number > 0, got 'inf'" out.h5 -- "$CRNFRAC" lattice --a inf -o out.h5
expect_bad "rings --a -1" "--a: must be > 0, got -1" - -- "$CRNFRAC" rings torus.h5 --a -1
expect_bad "bench --dt nan" "--dt: must be a finite number > 0, got 'nan'" - -- "$CRNFRAC" bench --dt nan
expect_bad "bench --steps 0" "--steps: must be > 0, got 0" - -- "$CRNFRAC" bench --steps 0
expect_bad "bench --kernel fast" "--kernel: fast not in {per-atom,bond-once}" - -- "$CRNFRAC" bench --kernel fast
kernel=$("$CRNFRAC" bench --width 8 --length 16 --steps 10 --kernel bond-once --json | "$py" -c 'import json, sys; print(json.load(sys.stdin)["kernel"])')
check "bench --kernel bond-once runs it and says so in its JSON (got $kernel)" test "$kernel" == bond-once
expect_bad "resistance --cut-length nan" "--cut-length: must be a finite number >= 0, got 'nan'" - -- \
  "$CRNFRAC" resistance strip.h5 --cut-length nan
expect_bad "elastic --strain-xx inf" "--strain-xx: must be a finite number, got 'inf'" - -- \
  "$CRNFRAC" elastic torus.h5 --strain-xx inf
strained=$("$CRNFRAC" elastic torus.h5 --strain-xx 0.01 --json | "$py" -c 'import json, sys; s = json.load(sys.stdin)["strained"]; print(s["strain_xx"], s["strain_yy"])')
check "elastic --strain-xx alone is used, strain_yy 0 (got $strained)" test "$strained" == "0.01 0.0"
expect_bad "generate --width 2^32+24" "--width" out.h5 -- "$CRNFRAC" generate --width 4294967320 -q -o out.h5

# Deck keys.
expect_bad "--set eta=inf" "eta: must be a finite number, got inf" - -- "$CRNFRAC" fracture deck.toml --set eta=inf -o run.h5
expect_bad "--set crack_length=nan" "crack_length: must be a finite number, got nan" - -- \
  "$CRNFRAC" fracture deck.toml --set crack_length=nan -o run.h5
expect_bad "--set stop_margin=nan" "stop_margin: must be a finite number, got nan" - -- \
  "$CRNFRAC" fracture deck.toml --set stop_margin=nan -o run.h5
expect_bad "--set relax_steps=2^32+5" "relax_steps = 4294967301 must be in [0, 2147483647]" - -- \
  "$CRNFRAC" fracture deck.toml --set relax_steps=4294967301 -o run.h5
printf '[lattice]\nwidth = 4294967320\nlength = 16\n' >wide.toml
expect_bad "deck width 2^32+24" "lattice.width: 4294967320 must be in [0, 2147483647]" out.h5 -- "$CRNFRAC" generate wide.toml -q -o out.h5
printf '[lattice]\nwidth = 3000000000\n' >wider.toml
expect_bad "deck width 3e9" "lattice.width: 3000000000 must be in [0, 2147483647]" out.h5 -- "$CRNFRAC" generate wider.toml -q -o out.h5
printf '[schedule]\nstage_attempts = 1e18\n' >attempts.toml
expect_bad "deck stage_attempts 1e18" "schedule.stage_attempts = 1e+18: must be <= 1e6 per atom" out.h5 -- \
  "$CRNFRAC" generate attempts.toml -q -o out.h5
printf '[schedule]\nkT_final = nan\n' >nan.toml
expect_bad "deck kT_final nan" "schedule.kT_final: must be a finite number, got nan" out.h5 -- "$CRNFRAC" generate nan.toml -q -o out.h5
printf '[switch]\nmin_ring = 6\nmax_ring = 7\n' >rings.toml
expect_bad "min_ring 6, max_ring 7 (no switch possible)" "min_ring = 6: must be <= 5" out.h5 -- \
  "$CRNFRAC" generate rings.toml -q -o out.h5
finish
