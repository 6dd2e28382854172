#pragma once
// LAMMPS data files (https://docs.lammps.org/read_data.html) in and out: the bridge to LAMMPS
// for cross-checks and benchmarks and to OVITO for viewing. Conventions in docs/lammps.md.
#include <array>
#include <optional>
#include <string>

#include "crnfrac/network.hpp"

namespace crnfrac {

// What a data file does not say: which axes are periodic (the input script decides that in
// LAMMPS) and how many bonds an atom may have.
struct LammpsReadOptions {
  // nullopt: periodic, except that a file written by crnfrac says which of its axes are.
  std::array<std::optional<bool>, 2> periodic{};
  int max_degree = 3;
};

// Reads header counts, box bounds (orthogonal only), Atoms (styles angle, bond, molecular, full,
// charge, atomic: from the "Atoms # style" hint, else from the column count) and Bonds; skips
// every other section. LAMMPS IDs map to 0-based indices in increasing ID order; image flags,
// when present, unwrap the positions; positions are shifted so the box starts at the origin.
// Grips come from the atom types only in files written by crnfrac (type 2 bottom, 3 top).
// Throws InputError naming the file and line for anything malformed or inconsistent.
Network read_lammps_data(const std::string& path, const LammpsReadOptions& options = {});

// Writes atom style `angle`: Masses, Atoms (id mol type x y z, type 1 free, 2 bottom grip,
// 3 top grip), Bonds (type 1) and Angles (type 1, end1 vertex end2, from derive_angles), the box
// [0, L_x] x [0, L_y] x [-0.5, 0.5], a free axis widened to enclose atoms outside it. IDs are
// index + 1; a tilted (sheared) box gets an xy tilt line. The title names the boundary of each
// axis. Atomic: temporary file, then rename.
void write_lammps_data(const std::string& path, const Network& net, double mass = 1.0);

}  // namespace crnfrac
