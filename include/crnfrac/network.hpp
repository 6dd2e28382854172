#pragma once
// The bonded network: atom positions in a 2D box, bonds as pairs of 0-based atom indices, and
// the 3-body angles derived from them. Everything else (lattices, CRNs, fracture) builds on it.
#include <array>
#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

#include "crnfrac/vec2.hpp"

namespace crnfrac {

// x moved into [0, length) by whole periods.
inline double wrap(double x, double length) { return x - length * std::floor(x / length); }

struct Box {
  Vec2 length{0.0, 0.0};
  std::array<bool, 2> periodic{true, false};
  // x offset of the +y periodic image: a sheared cell with edges (Lx, 0) and (tilt, Ly). Only
  // statics (simple-shear elastic constants, box relaxation) set it; samples keep tilt = 0.
  double tilt = 0.0;

  // Shortest image of a separation vector along the periodic axes.
  Vec2 minimum_image(Vec2 d) const;
  double area() const { return length.x * length.y; }
};

using Bond = std::array<std::int32_t, 2>;

// Which boundary row an atom belongs to: the grips of a fracture strip.
enum class Grip : std::int8_t { bottom = -1, none = 0, top = 1 };

struct Network {
  Box box;
  std::vector<Vec2> position;
  std::vector<Bond> bonds;
  std::vector<Grip> grip;  // one per atom; all Grip::none for a torus

  std::size_t atom_count() const { return position.size(); }
  std::size_t bond_count() const { return bonds.size(); }
  Vec2 bond_vector(std::size_t b) const {  // from bonds[b][0] to bonds[b][1], minimum image
    return box.minimum_image(position[bonds[b][1]] - position[bonds[b][0]]);
  }
};

// Bond-bending term at `vertex` between the bonds to `end1` and `end2`.
struct Angle {
  std::int32_t vertex;
  std::int32_t end1;
  std::int32_t end2;
  std::int32_t bond1;  // index of bond vertex-end1
  std::int32_t bond2;  // index of bond vertex-end2
};

// Neighbour lists in compressed rows, neighbours of each atom in bond order.
struct Adjacency {
  std::vector<std::int32_t> offset;     // size N+1
  std::vector<std::int32_t> neighbour;  // size 2M
  std::vector<std::int32_t> bond;       // bond index of each neighbour entry

  std::int32_t degree(std::int32_t atom) const { return offset[atom + 1] - offset[atom]; }
};

Adjacency build_adjacency(const Network& net);

double mean_bond_length(const Network& net);  // minimum-image lengths; 0 without bonds

// Every pair of bonds at an atom, ordered by vertex and then by bond order at the vertex,
// so the order (and hence every sum over angles) is a pure function of the network.
std::vector<Angle> derive_angles(const Network& net);

// Throws InputError naming `source` if an index is out of range, a bond joins an atom to itself
// or repeats, an atom has more than `max_degree` bonds, or the box is not positive.
void validate(const Network& net, const std::string& source, int max_degree = 3);

// A 64-bit hash (FNV-1a) of everything a run depends on: positions, box, bonds and grips. Two
// files with the same content hash alike whatever their names.
std::uint64_t content_hash(const Network& net);

}  // namespace crnfrac
