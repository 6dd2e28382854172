#pragma once
// The topology of a 3-coordinated network on a torus as a planar map, kept up to date under
// Stone-Wales bond transpositions (docs/crn.md, Algorithm): neighbours of every atom in
// counter-clockwise order (the rotation system) and the rings (faces) it defines, with the ring
// of every half-edge, so that checking and applying a switch costs O(ring size), not O(N).
#include <array>
#include <cstdint>
#include <span>
#include <vector>

#include "crnfrac/network.hpp"

namespace crnfrac {

struct SwitchRules {
  int min_ring = 5;   // no ring may shrink below this (>= 4: 3-rings are never allowed)
  int max_ring = 11;  // no ring may grow above this (the CRN default deck uses 8)
};

// A transposition of bond b-c: bonds a-b and c-d become a-c and b-d, where a (neighbour of b)
// and d (neighbour of c) lie on opposite sides of b-c (the "trans" pair). `left` says which of
// the two trans pairs: a is the neighbour after c counter-clockwise around b, or the one before.
struct Switch {
  std::int32_t a = -1, b = -1, c = -1, d = -1;
  bool left = true;
};

// Crystalline hexagons (6-rings whose neighbours are all 6-rings) and crystallite rings
// (crystalline, or a 6-ring beside a crystalline one), as in rings.hpp.
struct CrystalliteCount {
  std::int64_t crystalline = 0, rings = 0;
};

enum class SwitchVerdict { ok, small_ring, large_ring, duplicate_bond, adjacent_far_rings, degenerate };

class SwitchNetwork {
public:
  // Throws InputError unless every atom has exactly 3 bonds and the box is periodic in x and y.
  // The rotation system is read from the geometry (neighbours sorted by bond angle).
  explicit SwitchNetwork(const Network& torus);
  // Restores a saved topology (e.g. a checkpoint): neighbours already in counter-clockwise order.
  SwitchNetwork(Box box, std::vector<Vec2> positions, std::vector<std::array<std::int32_t, 3>> neighbours);

  std::size_t atom_count() const { return position_.size(); }
  const Box& box() const { return box_; }
  std::vector<Vec2>& positions() { return position_; }
  const std::vector<Vec2>& positions() const { return position_; }
  const std::array<std::int32_t, 3>& neighbours(std::int32_t atom) const { return neighbour_[atom]; }
  const std::vector<std::array<std::int32_t, 3>>& all_neighbours() const { return neighbour_; }
  int slot_of(std::int32_t atom, std::int32_t neighbour) const;

  // The network with bonds i < j in atom order, then counter-clockwise order; no grips.
  Network network() const;

  std::size_t ring_count() const { return ring_.size(); }
  std::span<const std::int32_t> ring(std::int32_t id) const { return ring_[id]; }
  // Ring to the left of the half-edge atom -> neighbours(atom)[slot].
  std::int32_t ring_left_of(std::int32_t atom, int slot) const { return half_edge_ring_[3 * atom + slot]; }
  // histogram()[n] = number of n-rings.
  const std::vector<std::int64_t>& histogram() const { return histogram_; }
  bool rings_adjacent(std::int32_t r1, std::int32_t r2) const;
  // The ring across each edge of ring `id`, in its traversal order.
  void ring_neighbours(std::int32_t id, std::vector<std::int32_t>& out) const;
  // The crystallite counts among the rings within two rings of the rings around atoms b and c.
  // A switch of bond b-c changes the sizes of the four rings around b and c and the adjacency
  // among them only, so it changes no other ring's status, and that set of rings is the same
  // before and after it: the change of these counts is the whole network's change.
  CrystalliteCount crystallites_near(std::int32_t b, std::int32_t c) const;

  // Topological checks (docs/crn.md, Algorithm) for the switch of the bond atom -> neighbours(atom)[slot].
  SwitchVerdict check(std::int32_t atom, int slot, bool left, const SwitchRules& rules, Switch& out) const;
  // Applies a switch that passed check(): neighbours and the four changed rings. Positions untouched.
  void apply(const Switch& s);
  // Restores the topology from before the last apply(), exactly.
  void undo();

private:
  void build_rings();
  void trace_ring(std::int32_t atom, int slot, std::int32_t id);
  void count_ring(std::size_t size, int sign);

  Box box_;
  std::vector<Vec2> position_;
  std::vector<std::array<std::int32_t, 3>> neighbour_;
  std::vector<std::vector<std::int32_t>> ring_;  // atoms in traversal order (ring to the left)
  std::vector<std::int32_t> half_edge_ring_;     // 3 per atom
  std::vector<std::int64_t> histogram_;

  struct Undo {
    std::array<std::int32_t, 4> atoms{};
    std::array<std::array<std::int32_t, 3>, 4> neighbours{};
    std::array<std::int32_t, 4> ring_ids{};
    std::array<std::vector<std::int32_t>, 4> rings;
    std::vector<std::pair<std::int32_t, std::int32_t>> half_edges;  // (index, old ring)
    bool valid = false;
  } undo_;
};

}  // namespace crnfrac
