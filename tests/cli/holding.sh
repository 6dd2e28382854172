#!/usr/bin/env bash
# The fracture engine's holding check at 1 and 2 ranks: a honeycomb strip with a planted flaw (5
# midline bonds cut at the centre; every remaining bond keeps its reference vector, so the affine
# state is that of the intact strip) is refused at a driving the intact strip accepts, because
# its relaxed uniform state stretches the bonds at the flaw's tips past eps; exit status 2 on
# every rank, one error line naming the relaxed state and the holding limit, no run file.
set -euo pipefail
: "${CRNFRAC:?set CRNFRAC to the crnfrac binary}"
failures=0
fail() { echo "FAIL $*"; failures=$((failures + 1)); }

"$CRNFRAC" lattice --width 42 --length 32 -o intact.h5 >/dev/null
cp intact.h5 flawed.h5
/usr/bin/python3 - <<'PY'
import h5py
import numpy as np
with h5py.File("flawed.h5", "r+") as f:
    pos = f["/particles/network/position"][...]
    bonds = f["/connectivity/bonds"][...]
    lx = f["/particles/network/box/edges"][0]
    grip = f["/particles/network/grip"][...]
    mid = 0.5 * (pos[grip == -1, 1].mean() + pos[grip == 1, 1].mean())
    y0, y1 = pos[bonds[:, 0], 1], pos[bonds[:, 1], 1]
    crossing = np.flatnonzero((np.minimum(y0, y1) < mid) & (np.maximum(y0, y1) > mid))
    dx = pos[bonds[crossing, 1], 0] - pos[bonds[crossing, 0], 0]
    x = np.mod(pos[bonds[crossing, 0], 0] + 0.5 * (dx - lx * np.round(dx / lx)), lx)
    cut = crossing[np.argsort(np.abs(x - 0.5 * lx))[:5]]
    keep = np.delete(bonds, cut, axis=0)
    del f["/connectivity/bonds"]
    f.create_dataset("/connectivity/bonds", data=keep)
PY

# W = 124: the affine limit is W/4 = 31; drive at 21.7 (0.7 of it).
for ranks in 1 2; do
  launch=("$CRNFRAC")
  [[ $ranks == 1 ]] || launch=(mpirun -n "$ranks" --oversubscribe "$CRNFRAC")
  "${launch[@]}" fracture --set sample=intact.h5 --set delta=21.7 --set steps=10 -o intact_run.h5 \
    >/dev/null 2>intact.txt || fail "$ranks ranks: the intact strip was refused: $(cat intact.txt)"
  status=0
  rm -f flawed_run.h5 flawed_run.xmf
  "${launch[@]}" fracture --set sample=flawed.h5 --set delta=21.7 --set steps=10 -o flawed_run.h5 \
    >/dev/null 2>flawed.txt || status=$?
  [[ $status == 2 ]] || fail "$ranks ranks: flawed strip exit status $status (want 2)"
  [[ $(grep -c '^crnfrac: error:' flawed.txt) == 1 ]] || fail "$ranks ranks: want one error line: $(cat flawed.txt)"
  grep -q 'uniformly strained sample (relaxed)' flawed.txt || fail "$ranks ranks: no relaxed refusal: $(cat flawed.txt)"
  grep -q 'this sample holds about' flawed.txt || fail "$ranks ranks: no holding limit: $(cat flawed.txt)"
  [[ ! -e flawed_run.h5 ]] || fail "$ranks ranks: run file left behind"
done
[[ $failures == 0 ]] && echo "holding: all cases pass"
exit "$failures"
