#pragma once
// Perfect honeycomb lattices: the crystalline reference and the starting point of CRN generation.
#include <cstdint>

#include "crnfrac/model.hpp"
#include "crnfrac/network.hpp"

namespace crnfrac {

enum class Orientation { zigzag, armchair };  // which edge of the hexagons runs along x

struct HoneycombSpec {
  int width = 82;    // atom levels across y (the paper's "atoms in the y direction")
  int length = 136;  // atoms per level along x
  Orientation orientation = Orientation::zigzag;
  bool periodic_y = false;  // torus; otherwise the first and last levels are the grips
  double a = 4.0;           // bond length
};

// Throws InputError for sizes the lattice cannot close up with (docs/file-format.md, Sample files).
void validate(const HoneycombSpec& spec);

// Atoms are numbered level by level from the bottom, left to right within a level. x is
// periodic; in a strip the bottom level is Grip::bottom and the top level Grip::top.
Network make_honeycomb(const HoneycombSpec& spec);

// Bonds cut per unit length by a straight crack along x between two levels (the Griffith n_b):
// 1/(sqrt(3) a) for zigzag rows, 2/(3a) for armchair.
double honeycomb_cut_density(Orientation orientation, double a);

}  // namespace crnfrac
