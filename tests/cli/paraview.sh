#!/usr/bin/env bash
# ParaView itself reads a run: pvbatch runs tools/paraview-look.py on the .xmf of a small honeycomb
# run with frame fields, and what ParaView reads (number of time steps, points and cells of the
# atoms and the bonds, broken bonds, the velocity and stress arrays of a frame) must equal the run
# file read with h5py; it also renders a PNG coloured by sigma_yy. Without a usable pvbatch (tools/setup
# installs paraview, python3-paraview, xvfb) the test says why and is skipped (exit 77).
set -euo pipefail
: "${CRNFRAC:?set CRNFRAC to the crnfrac binary}"
: "${CRNFRAC_SOURCE_DIR:?set CRNFRAC_SOURCE_DIR to the source tree}"
py=/usr/bin/python3
skip() { echo "SKIP paraview: $1"; exit 77; }

command -v pvbatch >/dev/null || skip "no pvbatch (Debian packages paraview and python3-paraview; tools/setup installs them)"
# pvbatch renders through X here: under xvfb-run when there is no display.
pv=(pvbatch)
if [[ -z ${DISPLAY:-} ]]; then
  command -v xvfb-run >/dev/null || skip "no display and no xvfb-run (Debian package xvfb)"
  pv=(xvfb-run -a -s "-noreset -screen 0 1600x1200x24" pvbatch)  # -noreset: pvbatch reconnects after its first X client closes
fi
cat >probe.py <<'EOF'
from paraview.simple import GetActiveViewOrCreate, SaveScreenshot, Show, Sphere
Show(Sphere())
SaveScreenshot("probe.png", GetActiveViewOrCreate("RenderView"), ImageResolution=[64, 64])
EOF
"${pv[@]}" probe.py >probe.txt 2>&1 && [[ -s probe.png ]] ||
  { grep -v '^ *[0-9]* *0x' probe.txt | tail -3; skip "pvbatch cannot render here (see above)"; }

"$CRNFRAC" lattice --width 22 --length 32 -o strip.h5 >/dev/null
mpirun -n 2 --oversubscribe "$CRNFRAC" fracture --set sample=strip.h5 --set delta_ratio=3 --set steps=600 \
  --set snapshot_every=100 --set progress_every=0 --set checkpoint_every=0 \
  --set 'frame_fields=["velocity","stress"]' -o run.h5 2>/dev/null >/dev/null
"${pv[@]}" "$CRNFRAC_SOURCE_DIR/tools/paraview-look.py" run.xmf --frame 4 --color stress_yy --png look.png \
  --json look.json >look.txt 2>&1 || { cat look.txt; echo "FAIL paraview-look.py"; exit 1; }
if grep -q "ERR\|Error" look.txt; then cat look.txt; echo "FAIL ParaView printed errors"; exit 1; fi

$py - <<'PY'
import h5py, json, numpy as np
pv = json.load(open("look.json"))
f = h5py.File("run.h5")
frames = f["/particles/network/position/value"].shape[0]
n, m = f["/particles/network/grip"].shape[0], f["/connectivity/bonds"].shape[0]
assert pv["time_steps"] == frames == 7, (pv["time_steps"], frames)
assert pv["frame"] == 4 and pv["time"] == f["/particles/network/position/time"][4], pv["time"]
assert pv["atoms"] == {"points": n, "cells": n}, pv["atoms"]
assert pv["bonds"]["points"] == n and pv["bonds"]["cells"] == m, pv["bonds"]
assert pv["bonds"]["broken"] == f["/connectivity/broken/value"][4].sum() > 0, pv["bonds"]
velocity = np.array(pv["arrays"]["velocity"])  # ParaView pads 2D vectors with z = 0
assert velocity.shape == (n, 3) and not velocity[:, 2].any(), velocity.shape
assert np.array_equal(velocity[:, :2], f["/particles/network/velocity/value"][4]), "velocity"
stress = f["/particles/network/stress/value"][4]
for c, name in enumerate(("stress_xx", "stress_yy", "stress_xy")):
    assert np.array_equal(np.array(pv["arrays"][name]), stress[:, c]), name
assert np.abs(velocity).max() > 0 and stress[:, 1].mean() > 0
png = open("look.png", "rb").read()
width, height = int.from_bytes(png[16:20], "big"), int.from_bytes(png[20:24], "big")
assert png[:8] == b"\x89PNG\r\n\x1a\n" and (width, height) == (1200, 800) and len(png) > 20000, (width, height, len(png))
print(f"ok   ParaView: {frames} time steps, {n} atoms, {m} bonds ({pv['bonds']['broken']} broken at frame 4), "
      f"velocity and stress as in the run file; look.png {width} x {height}")
PY
