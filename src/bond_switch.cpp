#include "crnfrac/bond_switch.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>

#include "crnfrac/error.hpp"

namespace crnfrac {

SwitchNetwork::SwitchNetwork(const Network& torus) : box_(torus.box), position_(torus.position) {
  if (!box_.periodic[0] || !box_.periodic[1])
    throw InputError("bond switching needs a network periodic in x and y (a torus)");
  const Adjacency adj = build_adjacency(torus);
  const auto n = static_cast<std::int32_t>(torus.atom_count());
  neighbour_.resize(n);
  for (std::int32_t i = 0; i < n; ++i) {
    if (adj.degree(i) != 3)
      throw InputError(fmt::format("bond switching needs every atom 3-coordinated; atom {} has {} bonds", i, adj.degree(i)));
    std::array<std::pair<double, std::int32_t>, 3> by_angle;
    for (int k = 0; k < 3; ++k) {
      const std::int32_t j = adj.neighbour[adj.offset[i] + k];
      const Vec2 d = box_.minimum_image(position_[j] - position_[i]);
      by_angle[k] = {std::atan2(d.y, d.x), j};
    }
    std::sort(by_angle.begin(), by_angle.end());
    for (int k = 0; k < 3; ++k) neighbour_[i][k] = by_angle[k].second;
  }
  build_rings();
}

SwitchNetwork::SwitchNetwork(Box box, std::vector<Vec2> positions, std::vector<std::array<std::int32_t, 3>> neighbours)
    : box_(box), position_(std::move(positions)), neighbour_(std::move(neighbours)) {
  build_rings();
}

int SwitchNetwork::slot_of(std::int32_t atom, std::int32_t neighbour) const {
  const auto& nb = neighbour_[atom];
  for (int k = 0; k < 3; ++k)
    if (nb[k] == neighbour) return k;
  return -1;
}

Network SwitchNetwork::network() const {
  Network net;
  net.box = box_;
  net.position = position_;
  net.grip.assign(atom_count(), Grip::none);
  for (std::int32_t i = 0; i < static_cast<std::int32_t>(atom_count()); ++i)
    for (std::int32_t j : neighbour_[i])
      if (i < j) net.bonds.push_back({i, j});
  return net;
}

void SwitchNetwork::count_ring(std::size_t size, int sign) {
  if (histogram_.size() <= size) histogram_.resize(size + 1, 0);
  histogram_[size] += sign;
}

// Walks the ring to the left of a half-edge: arriving at v from u, leave along the neighbour
// that precedes u counter-clockwise around v.
void SwitchNetwork::trace_ring(std::int32_t atom, int slot, std::int32_t id) {
  std::vector<std::int32_t>& ring = ring_[id];
  ring.clear();
  std::int32_t u = atom;
  int s = slot;
  do {
    ring.push_back(u);
    const std::size_t h = 3 * static_cast<std::size_t>(u) + s;
    if (undo_.valid) undo_.half_edges.emplace_back(static_cast<std::int32_t>(h), half_edge_ring_[h]);
    half_edge_ring_[h] = id;
    const std::int32_t v = neighbour_[u][s];
    s = (slot_of(v, u) + 2) % 3;
    u = v;
    if (ring.size() > 3 * atom_count()) throw std::logic_error("ring tracing does not close: broken rotation system");
  } while (u != atom || s != slot);
}

void SwitchNetwork::build_rings() {
  undo_.valid = false;
  half_edge_ring_.assign(3 * atom_count(), -1);
  ring_.clear();
  histogram_.clear();
  for (std::int32_t i = 0; i < static_cast<std::int32_t>(atom_count()); ++i)
    for (int k = 0; k < 3; ++k)
      if (half_edge_ring_[3 * i + k] < 0) {
        ring_.emplace_back();
        trace_ring(i, k, static_cast<std::int32_t>(ring_.size() - 1));
        count_ring(ring_.back().size(), +1);
      }
}

bool SwitchNetwork::rings_adjacent(std::int32_t r1, std::int32_t r2) const {
  const auto& ring = ring_[r1];
  for (std::size_t i = 0; i < ring.size(); ++i) {
    const std::int32_t u = ring[i], v = ring[(i + 1) % ring.size()];
    if (ring_left_of(v, slot_of(v, u)) == r2) return true;
  }
  return false;
}

void SwitchNetwork::ring_neighbours(std::int32_t id, std::vector<std::int32_t>& out) const {
  const auto& ring = ring_[id];
  out.clear();
  for (std::size_t i = 0; i < ring.size(); ++i) {
    const std::int32_t u = ring[i], v = ring[(i + 1) % ring.size()];
    out.push_back(ring_left_of(v, slot_of(v, u)));
  }
}

CrystalliteCount SwitchNetwork::crystallites_near(std::int32_t b, std::int32_t c) const {
  std::vector<std::int32_t> near, around, across;
  auto add = [&](std::int32_t r) {
    if (std::find(near.begin(), near.end(), r) == near.end()) near.push_back(r);
  };
  for (std::int32_t atom : {b, c})
    for (int slot = 0; slot < 3; ++slot) add(ring_left_of(atom, slot));
  for (int level = 0, begin = 0; level < 2; ++level) {
    const int end = static_cast<int>(near.size());
    for (int k = begin; k < end; ++k) {
      ring_neighbours(near[k], around);
      for (std::int32_t q : around) add(q);
    }
    begin = end;
  }
  auto hexagon = [&](std::int32_t r) { return ring_[r].size() == 6; };
  auto crystalline = [&](std::int32_t r) {
    if (!hexagon(r)) return false;
    ring_neighbours(r, across);
    return std::all_of(across.begin(), across.end(), hexagon);
  };
  CrystalliteCount count;
  for (std::int32_t r : near) {
    if (!hexagon(r)) continue;
    const bool centre = crystalline(r);
    ring_neighbours(r, around);
    count.crystalline += centre;
    count.rings += centre || std::any_of(around.begin(), around.end(), crystalline);
  }
  return count;
}

SwitchVerdict SwitchNetwork::check(std::int32_t atom, int slot, bool left, const SwitchRules& rules, Switch& out) const {
  const std::int32_t b = atom, c = neighbour_[b][slot];
  const int sb = slot, sc = slot_of(c, b);
  const int turn = left ? 1 : 2;
  out = {neighbour_[b][(sb + turn) % 3], b, c, neighbour_[c][(sc + turn) % 3], left};
  // Rings beside b-c shrink, the rings at the far ends of b and c grow.
  const std::int32_t p = ring_left_of(b, sb), q = ring_left_of(c, sc);
  const std::int32_t rb = ring_left_of(b, (sb + 1) % 3), rc = ring_left_of(c, (sc + 1) % 3);
  if (out.a == out.d || p == q || p == rb || p == rc || q == rb || q == rc || rb == rc) return SwitchVerdict::degenerate;
  const auto size = [&](std::int32_t r) { return static_cast<int>(ring_[r].size()); };
  if (size(p) - 1 < rules.min_ring || size(q) - 1 < rules.min_ring) return SwitchVerdict::small_ring;
  if (size(rb) + 1 > rules.max_ring || size(rc) + 1 > rules.max_ring) return SwitchVerdict::large_ring;
  if (slot_of(c, out.a) >= 0 || slot_of(b, out.d) >= 0) return SwitchVerdict::duplicate_bond;
  if (rings_adjacent(rb, rc)) return SwitchVerdict::adjacent_far_rings;
  return SwitchVerdict::ok;
}

void SwitchNetwork::apply(const Switch& s) {
  const auto [a, b, c, d, left] = s;
  const int sb = slot_of(b, c), sc = slot_of(c, b);
  undo_.valid = true;
  undo_.half_edges.clear();
  undo_.atoms = {a, b, c, d};
  for (int k = 0; k < 4; ++k) undo_.neighbours[k] = neighbour_[undo_.atoms[k]];
  undo_.ring_ids = {ring_left_of(b, sb), ring_left_of(c, sc), ring_left_of(b, (sb + 1) % 3), ring_left_of(c, (sc + 1) % 3)};
  for (int k = 0; k < 4; ++k) {
    undo_.rings[k] = ring_[undo_.ring_ids[k]];
    count_ring(undo_.rings[k].size(), -1);
  }

  // Counter-clockwise orders after b-c turns by 90 degrees (x, y: the neighbours that stay).
  const std::int32_t x = neighbour_[b][(sb + (left ? 2 : 1)) % 3];
  const std::int32_t y = neighbour_[c][(sc + (left ? 2 : 1)) % 3];
  neighbour_[b] = left ? std::array{c, x, d} : std::array{c, d, x};
  neighbour_[c] = left ? std::array{b, y, a} : std::array{b, a, y};
  neighbour_[a][slot_of(a, b)] = c;
  neighbour_[d][slot_of(d, c)] = b;

  for (std::int32_t atom : {b, c})
    for (int k = 0; k < 3; ++k) {
      const std::size_t h = 3 * static_cast<std::size_t>(atom) + k;
      undo_.half_edges.emplace_back(static_cast<std::int32_t>(h), half_edge_ring_[h]);
      half_edge_ring_[h] = -1;
    }
  int traced = 0;
  for (std::int32_t atom : {b, c})
    for (int k = 0; k < 3; ++k)
      if (half_edge_ring_[3 * atom + k] < 0) {
        if (traced == 4) throw std::logic_error("bond switch changed more than four rings");
        trace_ring(atom, k, undo_.ring_ids[traced]);
        count_ring(ring_[undo_.ring_ids[traced]].size(), +1);
        ++traced;
      }
  if (traced != 4) throw std::logic_error("bond switch changed fewer than four rings");
}

void SwitchNetwork::undo() {
  if (!undo_.valid) throw std::logic_error("SwitchNetwork::undo without a switch to undo");
  for (int k = 0; k < 4; ++k) {
    count_ring(ring_[undo_.ring_ids[k]].size(), -1);
    ring_[undo_.ring_ids[k]] = undo_.rings[k];
    count_ring(undo_.rings[k].size(), +1);
    neighbour_[undo_.atoms[k]] = undo_.neighbours[k];
  }
  for (auto it = undo_.half_edges.rbegin(); it != undo_.half_edges.rend(); ++it) half_edge_ring_[it->first] = it->second;
  undo_.valid = false;
}

}  // namespace crnfrac
