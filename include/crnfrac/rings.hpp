#pragma once
// Ring (face) statistics of a 2D network from its planar embedding: the quality measures of a
// continuous random network (docs/crn.md, Ring analysis).
#include <array>
#include <cstdint>
#include <map>
#include <vector>

#include "crnfrac/model.hpp"
#include "crnfrac/network.hpp"

namespace crnfrac {

struct Rings {
  std::vector<std::vector<std::int32_t>> atoms;  // each ring's atoms in traversal order
  std::vector<std::uint8_t> open;                // 1: touches an under-coordinated atom (a cut or free edge)
  // neighbours[r]: the ring across each edge of ring r (one entry per edge, so an n-ring has n).
  std::vector<std::vector<std::int32_t>> neighbours;
};

// Faces of the embedding: neighbours of every atom ordered by the angle of the minimum-image
// bond vector; the face to the left of u -> v continues along the neighbour preceding u
// counter-clockwise around v.
Rings find_rings(const Network& net);

struct RingStatistics {
  std::map<int, std::int64_t> count;  // n -> closed rings of size n
  std::int64_t closed = 0, open = 0;  // rings counted, rings excluded (cut by a seam or edge)
  double mean = 0.0;                  // <n>
  double mu2 = 0.0;                   // <n^2> - <n>^2
  std::map<int, double> neighbour_mean;  // m(n): mean size of the rings adjacent to an n-ring
  double weaire_sum = 0.0;               // sum_n P(n) n m(n); = <n^2> exactly on a torus
  // Classical Aboav-Weaire m(n) = 6 - A + (6A + mu2)/n, fitted as n m(n) = slope n + intercept by
  // regression weighted by the number of n-rings: A = 6 - slope. alpha = A/6 is the Wilson-group form.
  double aboav_A = 0.0, aboav_alpha = 0.0, aboav_slope = 0.0, aboav_intercept = 0.0;
  int largest_hexagon_patch = 0;  // most 6-rings in one edge-connected cluster of 6-rings
  // Crystallites: a "crystalline" hexagon is a closed 6-ring whose neighbours are all closed
  // 6-rings (the centre of a 7-hexagon coronene patch of honeycomb). A crystallite is an
  // edge-connected cluster of crystalline hexagons together with the hexagons around them.
  std::int64_t crystalline_hexagons = 0;
  int largest_crystallite = 0;  // rings in the largest crystallite (0 if no hexagon is crystalline)
  double rms_angle_deviation_deg = 0.0;  // sqrt<(theta - 120 deg)^2> over all bond angles
  double rms_bond_deviation = 0.0;       // sqrt<(r - a)^2> / a over all bonds
  double energy_per_atom = 0.0;
  std::array<std::int64_t, 5> coordination{};  // atoms with 0, 1, 2, 3, >3 bonds
  std::int64_t crossing_bonds = 0;             // pairs of bonds that cross (0 for a planar embedding)

  double fraction(int n) const;  // P(n) among closed rings
};

RingStatistics ring_statistics(const Network& net, const Model& model);

// True if the open segments p0-p1 and q0-q1 cross at a single interior point.
bool segments_cross(Vec2 p0, Vec2 p1, Vec2 q0, Vec2 q1);

// Pairs of bonds without a common atom that cross (minimum images; cell list, O(N)).
std::int64_t count_crossing_bonds(const Network& net);

}  // namespace crnfrac
