#!/usr/bin/env bash
# A full disk while writing: samples (lattice, import), text outputs (export, energy --forces), a
# 2-rank fracture run at a frame and at a checkpoint, and a disk full before the file exists. Each
# must end (no hang) with exit 2 on every rank and one error line naming the file and the full
# disk; nothing may appear under the final name and no temporary file may stay. The disk is a
# small tmpfs mounted here (root only); without it the test is skipped (exit 77), never passed.
source "$(dirname "$0")/expect.bash"
disk=$PWD/disk
mkdir -p "$disk"
mountpoint -q "$disk" && umount "$disk"
if ! mount -t tmpfs -o size=256k tmpfs "$disk" 2>mount.txt; then
  echo "SKIP: cannot mount a small tmpfs for the full-disk cases (needs root): $(cat mount.txt)"
  exit 77
fi
trap 'umount "$disk"' EXIT
EXPECT_DIR=$disk

"$CRNFRAC" lattice --width 42 --length 64 -o strip.h5 >/dev/null
"$CRNFRAC" lattice --width 120 --length 120 --periodic-y -o big.h5 >/dev/null
"$CRNFRAC" export big.h5 -o big.data >/dev/null

expect_bad "lattice onto a full disk" "disk/s.h5: cannot write" "$disk/s.h5" -- \
  "$CRNFRAC" lattice --width 120 --length 120 -o "$disk/s.h5"
grep -qF "disk full" stderr.txt || report "lattice: the message says disk full" " no" ""
expect_bad "import onto a full disk" "disk/s.h5: cannot write" "$disk/s.h5" -- \
  "$CRNFRAC" import big.data -o "$disk/s.h5"
expect_bad "export onto a full disk" "disk/big.data: cannot write: disk full" "$disk/big.data" -- \
  "$CRNFRAC" export big.h5 -o "$disk/big.data"
expect_bad "energy --forces onto a full disk" "disk/forces.txt: cannot write: disk full" "$disk/forces.txt" -- \
  "$CRNFRAC" energy big.h5 --forces "$disk/forces.txt"
check "the disk is empty again" test -z "$(ls -A "$disk")"

# 2 ranks, frames: each frame of this strip takes about 80 kB.
printf 'sample = "strip.h5"\ndelta = 10.0\nsteps = 40\nsnapshot_every = 1\n' >frames.toml
expect_bad "2-rank fracture, disk full at a frame" "disk/run.h5.partial: cannot" "$disk/run.h5" -- \
  "${mpirun2[@]}" "$CRNFRAC" fracture frames.toml -o "$disk/run.h5"
grep -qF "disk full" stderr.txt || report "fracture frames: the message says disk full" " no" ""
rm -f "$disk"/*

# 2 ranks, a checkpoint (positions, velocities and reference: larger than what is left).
printf 'sample = "strip.h5"\ndelta = 10.0\nsteps = 40\nsnapshot_every = 0\ncheckpoint_every = 2\n' >ckpt.toml
dd if=/dev/zero of="$disk/filler" bs=1k count=60 status=none
expect_bad "2-rank fracture, disk full at a checkpoint" "disk/run.h5.ckpt" "$disk/run.h5" -- \
  "${mpirun2[@]}" "$CRNFRAC" fracture ckpt.toml -o "$disk/run.h5"
grep -qF "disk full" stderr.txt || report "fracture checkpoint: the message says disk full" " no" ""
rm -f "$disk"/*

# A disk already full: creating the file fails, and says why.
dd if=/dev/zero of="$disk/filler" bs=1k count=1024 status=none 2>/dev/null
expect_bad "lattice onto a disk already full" "disk full" "$disk/s.h5" -- \
  "$CRNFRAC" lattice --width 8 --length 8 -o "$disk/s.h5"
rm -f "$disk"/*
finish
