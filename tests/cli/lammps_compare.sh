#!/usr/bin/env bash
# crnfrac's energy and forces equal LAMMPS's (bond harmonic K = k_r/2, angle cosine/squared
# K = k_theta/2) to 1e-10 relative on perturbed honeycombs: a torus at non-default stiffnesses
# and a gripped strip (free y, shrink-wrapped in LAMMPS). tools/dev/lammps-compare exits 1 otherwise.
set -euo pipefail
compare=$CRNFRAC_SOURCE_DIR/tools/dev/lammps-compare
export CRNFRAC
"$compare" --seed 11 --k-r 1.3 --k-theta 1.7 --tolerance 1e-10
"$compare" --strip --seed 12 --tolerance 1e-10
