#!/usr/bin/env bash
# The frames of a run file end to end, on a small honeycomb strip run at 1 and 2 ranks:
# - compact layout: bonds once, float32 positions, one int8 broken flag per bond and frame, the
#   frame fields (velocity, stress, kinetic_energy) as H5MD time-dependent elements, the same at
#   1 and 2 ranks; deflate (frame_compression) at 2 ranks stores the same values in fewer bytes;
# - the XDMF companion: one bond topology, a per-frame broken cell attribute, the fields as point data;
# - crnfrac resistance RUN.h5 --frame K equals the run's own R(t) at that step (1e-10), at 1 and 2 ranks;
# - crnfrac export RUN.h5 --frame K / --all writes LAMMPS dumps that LAMMPS's read_dump reads back
#   onto the strip exported as a data file (positions and velocities compared);
# - bad frame keys and frames exit 2 with one line.
set -euo pipefail
: "${CRNFRAC:?set CRNFRAC to the crnfrac binary}"
mpirun=(mpirun -n 2 --oversubscribe)
py=/usr/bin/python3
failures=0
fail() { echo "FAIL $1"; failures=$((failures + 1)); }

"$CRNFRAC" lattice --width 22 --length 32 -o strip.h5 >/dev/null
common=(--set sample=strip.h5 --set delta_ratio=3 --set steps=600 --set snapshot_every=100 --set resistance_every=200
        --set progress_every=0 --set checkpoint_every=0)
fields='frame_fields=["velocity","stress","kinetic_energy"]'
"$CRNFRAC" fracture "${common[@]}" --set "$fields" -o run1.h5 2>/dev/null >/dev/null
"${mpirun[@]}" "$CRNFRAC" fracture "${common[@]}" --set "$fields" -o run2.h5 2>/dev/null >/dev/null
"${mpirun[@]}" "$CRNFRAC" fracture "${common[@]}" --set "$fields" --set frame_compression=6 -o runz.h5 2>/dev/null >/dev/null
"$CRNFRAC" fracture "${common[@]}" -o plain.h5 2>/dev/null >/dev/null

if $py - <<'PY'
import h5py, numpy as np
one, two, packed, plain = (h5py.File(f) for f in ("run1.h5", "run2.h5", "runz.h5", "plain.h5"))
n, m = one["/particles/network/grip"].shape[0], one["/connectivity/bonds"].shape[0]
assert "/connectivity/intact_bonds" not in one
position = one["/particles/network/position/value"]
assert position.dtype == np.float32 and position.shape == (7, n, 2), (position.dtype, position.shape)
assert one["/connectivity/broken/value"].dtype == np.int8 and one["/connectivity/broken/value"].shape == (7, m)
frame_values = ["/particles/network/position/value", "/connectivity/broken/value", "/particles/network/velocity/value",
                "/particles/network/stress/value", "/particles/network/kinetic_energy/value"]
for name in frame_values:
    group = name.rsplit("/", 1)[0]
    assert list(one[group + "/step"][:]) == list(range(0, 700, 100)), name
    assert np.array_equal(one[name][:], two[name][:]), f"{name}: 1 and 2 ranks differ"
    assert np.array_equal(one[name][:], packed[name][:]), f"{name}: compressed values differ"
    assert packed[name].compression == "gzip" and one[name].compression is None, name
stored = lambda f: sum(f[name].id.get_storage_size() for name in frame_values)
assert stored(packed) < 0.8 * stored(one), (stored(packed), stored(one))
assert np.array_equal(plain["/particles/network/position/value"][:], position[:]), "fields changed the trajectory"
assert "/particles/network/velocity" not in plain and "/particles/network/stress" not in plain
stress = one["/particles/network/stress"]
assert [c.decode() for c in stress.attrs["components"]] == ["xx", "yy", "xy"]
assert stress["value"][-1][:, 1].mean() > 0, "a stretched strip is in tension (sigma_yy > 0)"
ke, v = one["/particles/network/kinetic_energy/value"][-1], one["/particles/network/velocity/value"][-1]
assert np.allclose(ke, 0.5 * (v.astype(float) ** 2).sum(axis=1), rtol=1e-6, atol=1e-12)
assert one["/connectivity/broken/value"][-1].sum() > one["/connectivity/broken/value"][0].sum(), "the crack should grow"
print(f"ok   layout: {n} atoms, {m} bonds, 7 frames, the same at 1 and 2 ranks; deflate stores "
      f"{stored(packed) / stored(one):.2f} of the bytes")
PY
then :; else fail "layout"; fi

if grep -q 'Name="broken" Center="Cell"' run1.xmf && grep -q 'run1.h5:/connectivity/bonds<' run1.xmf &&
   [[ $(grep -c 'Center="Node"' run1.xmf) == $((7 * 5)) ]] && ! grep -q intact_bonds run1.xmf; then
  echo "ok   XDMF: one bond topology, broken cell data, 5 point arrays per frame"
else fail "XDMF companion"; fi

# A run with fields stopped after its checkpoint at step 400 and restarted ends with the same frames;
# a restart asking for other fields is refused.
with_checkpoints=(--set "$fields" --set checkpoint_every=200)
"${mpirun[@]}" "$CRNFRAC" fracture "${common[@]}" "${with_checkpoints[@]}" --set steps=500 -o resumed.h5 2>/dev/null >/dev/null
"${mpirun[@]}" "$CRNFRAC" fracture "${common[@]}" "${with_checkpoints[@]}" -o resumed.h5 --restart 2>/dev/null >/dev/null
if $py - <<'PY'
import h5py, numpy as np
whole, resumed = h5py.File("run2.h5"), h5py.File("resumed.h5")
for name in ("/particles/network/position/value", "/particles/network/stress/value", "/particles/network/velocity/value",
             "/particles/network/kinetic_energy/value", "/connectivity/broken/value", "/particles/network/stress/step"):
    assert np.array_equal(whole[name][:], resumed[name][:]), name
print("ok   restart: the frames and fields of the resumed run equal the uninterrupted run's")
PY
then :; else fail "restart with frame fields"; fi
status=0
"$CRNFRAC" fracture "${common[@]}" --set checkpoint_every=200 --set 'frame_fields=["velocity"]' -o resumed.h5 --restart \
  2>restart_fields.txt >/dev/null || status=$?
[[ $status == 2 ]] && grep -q "frame_fields: the interrupted run resumed.h5 stores 'stress'" restart_fields.txt ||
  fail "restart with other fields: exit $status, $(tail -1 restart_fields.txt)"
[[ -e resumed.h5 && ! -e resumed.h5.partial ]] || fail "a refused restart moved the finished run file"
$py -c 'import h5py; f = h5py.File("resumed.h5"); assert "observables/resistance" in f and f["connectivity/break_time"].size' ||
  fail "a refused restart damaged the finished run file"

# R of frames 2 (step 200) and 6 (step 600, the default: the last) against the run's R(t).
"$CRNFRAC" resistance run1.h5 --frame 2 --json >r_frame2.json
"${mpirun[@]}" "$CRNFRAC" resistance run1.h5 --frame 2 --json >r_frame2_np2.json
"${mpirun[@]}" "$CRNFRAC" resistance run2.h5 --json >r_last_np2.json
"$CRNFRAC" resistance run2.h5 >r_last.txt
if $py - <<'PY'
import h5py, json
series = h5py.File("run1.h5")["/observables/resistance"]
by_step = dict(zip(series["step"][:], series["value"][:]))
for name, step, ranks in (("r_frame2.json", 200, 1), ("r_frame2_np2.json", 200, 2), ("r_last_np2.json", 600, 2)):
    r = json.load(open(name))
    assert r["step"] == step and r["ranks"] == ranks, r
    assert abs(r["R"] / by_step[step] - 1) < 1e-10, (name, r["R"], by_step[step])
assert by_step[600] > by_step[0], "the crack should raise R"
print(f"ok   resistance --frame: R(200) = {by_step[200]:.10g}, R(600) = {by_step[600]:.10g} as in R(t), 1 and 2 ranks")
PY
then :; else fail "resistance of a frame"; fi
grep -q "^R/R0" r_last.txt || fail "resistance text output"

# LAMMPS reads the dumps back onto the strip's data file.
"$CRNFRAC" export run1.h5 -o strip.data >/dev/null
"$CRNFRAC" export run1.h5 --frame 3 -o frame3.dump >/dev/null
"$CRNFRAC" export run1.h5 --all -o all.dump >/dev/null
if [[ $(grep -c "ITEM: TIMESTEP" all.dump) == 7 && $(head -9 frame3.dump | tail -1) == "ITEM: ATOMS id type x y z vx vy vz ke sxx syy sxy" ]]; then
  echo "ok   dump: 7 frames in --all, the columns of the stored fields"
else fail "dump layout"; head -9 frame3.dump; fi
cat >read.lmp <<'EOF'
units lj
dimension 2
boundary s s p
atom_style angle
read_data strip.data
read_dump frame3.dump 300 x y vx vy box yes
write_dump all custom lammps3.dump id x y vx vy modify sort id format float %.17g
read_dump all.dump 600 x y box yes
write_dump all custom lammps6.dump id x y modify sort id format float %.17g
EOF
if ! command -v lmp >/dev/null; then
  fail "LAMMPS (lmp) is not installed: tools/setup installs it"
elif lmp -in read.lmp -log none -screen none && $py - <<'PY'
import h5py, numpy as np
f = h5py.File("run1.h5")
def lammps(name, columns):
    rows = np.loadtxt(name, skiprows=9)
    assert np.array_equal(rows[:, 0], np.arange(1, len(rows) + 1))
    return rows[:, 1:1 + columns]
for name, frame, columns in (("lammps3.dump", 3, 4), ("lammps6.dump", 6, 2)):
    got = lammps(name, columns)
    x = f["/particles/network/position/value"][frame]
    assert np.abs(got[:, :2] - x).max() < 1e-5 * np.abs(x).max(), name
    if columns == 4:
        v = f["/particles/network/velocity/value"][frame]
        assert np.abs(got[:, 2:] - v).max() <= 1e-6 * np.abs(v).max(), name
print(f"ok   LAMMPS read_dump: frame 3 (positions, velocities) and frame 6 of --all, {len(got)} atoms")
PY
then :; else fail "LAMMPS read_dump"; fi

source "$(dirname "$0")/../cli_support.bash"  # expect_bad
expect_bad "unknown field" 'frame_fields: unknown field '"'"'pressure'"'"' (allowed: an array of "velocity", "stress", "kinetic_energy")' -- \
  fracture "${common[@]}" --set 'frame_fields=["velocity","pressure"]' -o bad.h5
expect_bad "fields not an array" "frame_fields: must be an array" -- fracture "${common[@]}" --set frame_fields=velocity -o bad.h5
expect_bad "compression level" "frame_compression: must be a deflate level 0 (off) .. 9" -- \
  fracture "${common[@]}" --set frame_compression=12 -o bad.h5
expect_bad "precision" "frame_precision" -- fracture "${common[@]}" --set frame_precision=half -o bad.h5
expect_bad "no such frame" "--frame 9: run1.h5 holds frames 0..6" -- resistance run1.h5 --frame 9
expect_bad "frame of a sample" "--frame: strip.h5 is not a run file" -- resistance strip.h5 --frame 1
expect_bad "run file and --cut-length" "a run file takes only --frame" -- resistance run1.h5 --cut-length 3
expect_bad "dump of a sample" "strip.h5 is a sample, not a run file" -- export strip.h5 --frame 0 -o s.dump
[[ ! -e bad.h5 && ! -e bad.h5.partial ]] || fail "a refused deck left a run file"
exit $((failures > 0))
