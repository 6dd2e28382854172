#include "crnfrac/rings.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

#include "crnfrac/disjoint_sets.hpp"
#include "crnfrac/forces.hpp"

namespace crnfrac {

namespace {

double orientation(Vec2 a, Vec2 b, Vec2 c) { return cross(b - a, c - a); }

// Crystalline hexagons, their edge-connected clusters, and the largest cluster counted with the
// hexagons that border it (a ring bordering two clusters joins them: it is one crystal region).
void largest_crystallite(const Rings& rings, RingStatistics& s) {
  const std::size_t nr = rings.atoms.size();
  auto hexagon = [&](std::int32_t r) { return rings.atoms[r].size() == 6 && !rings.open[r]; };
  std::vector<std::uint8_t> crystalline(nr, 0);
  for (std::size_t r = 0; r < nr; ++r) {
    const auto& around = rings.neighbours[r];
    crystalline[r] = hexagon(static_cast<std::int32_t>(r)) && std::all_of(around.begin(), around.end(), hexagon);
    s.crystalline_hexagons += crystalline[r];
  }
  DisjointSets<std::int32_t> crystals(nr);
  for (std::size_t r = 0; r < nr; ++r)
    if (crystalline[r])
      for (std::int32_t q : rings.neighbours[r]) crystals.unite(static_cast<std::int32_t>(r), q);
  std::map<std::int32_t, int> rings_in;
  for (std::size_t r = 0; r < nr; ++r) {
    const auto& around = rings.neighbours[r];
    const bool member = crystalline[r] || (hexagon(static_cast<std::int32_t>(r)) &&
                                           std::any_of(around.begin(), around.end(), [&](std::int32_t q) { return crystalline[q] != 0; }));
    if (member) s.largest_crystallite = std::max(s.largest_crystallite, ++rings_in[crystals.find(static_cast<std::int32_t>(r))]);
  }
}

}  // namespace

Rings find_rings(const Network& net) {
  Adjacency adj = build_adjacency(net);
  const auto n = static_cast<std::int32_t>(net.atom_count());
  // Sort every atom's neighbour entries counter-clockwise (ties cannot occur in an embedding).
  for (std::int32_t i = 0; i < n; ++i) {
    std::vector<std::pair<double, std::int32_t>> by_angle;
    for (std::int32_t p = adj.offset[i]; p < adj.offset[i + 1]; ++p) {
      const Vec2 d = net.box.minimum_image(net.position[adj.neighbour[p]] - net.position[i]);
      by_angle.emplace_back(std::atan2(d.y, d.x), adj.neighbour[p]);
    }
    std::sort(by_angle.begin(), by_angle.end());
    for (std::size_t k = 0; k < by_angle.size(); ++k) adj.neighbour[adj.offset[i] + k] = by_angle[k].second;
  }
  auto entry_of = [&](std::int32_t atom, std::int32_t nb) {
    for (std::int32_t p = adj.offset[atom]; p < adj.offset[atom + 1]; ++p)
      if (adj.neighbour[p] == nb) return p;
    return -1;
  };
  Rings rings;
  std::vector<std::int32_t> ring_of(adj.neighbour.size(), -1);
  for (std::int32_t i = 0; i < n; ++i)
    for (std::int32_t start = adj.offset[i]; start < adj.offset[i + 1]; ++start) {
      if (ring_of[start] >= 0) continue;
      const auto id = static_cast<std::int32_t>(rings.atoms.size());
      std::vector<std::int32_t> ring;
      bool open = false;
      std::int32_t u = i, h = start;
      do {
        ring.push_back(u);
        open = open || adj.degree(u) < 3;
        ring_of[h] = id;
        const std::int32_t v = adj.neighbour[h];
        const std::int32_t back = entry_of(v, u) - adj.offset[v];
        const std::int32_t deg = adj.degree(v);
        h = adj.offset[v] + (back + deg - 1) % deg;
        u = v;
      } while (h != start);
      rings.atoms.push_back(std::move(ring));
      rings.open.push_back(open);
    }
  // Across each edge u -> v of a ring lies the ring of v -> u.
  rings.neighbours.resize(rings.atoms.size());
  for (std::size_t r = 0; r < rings.atoms.size(); ++r) {
    const auto& ring = rings.atoms[r];
    for (std::size_t k = 0; k < ring.size(); ++k) {
      const std::int32_t u = ring[k], v = ring[(k + 1) % ring.size()];
      rings.neighbours[r].push_back(ring_of[entry_of(v, u)]);
    }
  }
  return rings;
}

double RingStatistics::fraction(int n) const {
  const auto it = count.find(n);
  return it == count.end() || closed == 0 ? 0.0 : static_cast<double>(it->second) / closed;
}

RingStatistics ring_statistics(const Network& net, const Model& model) {
  RingStatistics s;
  const Rings rings = find_rings(net);
  const std::size_t nr = rings.atoms.size();
  auto size = [&](std::size_t r) { return static_cast<int>(rings.atoms[r].size()); };

  double sum_n = 0.0, sum_n2 = 0.0;
  for (std::size_t r = 0; r < nr; ++r) {
    if (rings.open[r]) { ++s.open; continue; }
    ++s.closed;
    ++s.count[size(r)];
    sum_n += size(r);
    sum_n2 += static_cast<double>(size(r)) * size(r);
  }
  if (s.closed > 0) {
    s.mean = sum_n / s.closed;
    s.mu2 = sum_n2 / s.closed - s.mean * s.mean;
  }

  // m(n) over closed rings whose neighbours are all closed (every ring on a torus).
  std::map<int, double> neighbour_sum;
  std::map<int, std::int64_t> interior;
  DisjointSets<std::int32_t> hexagons(nr);
  for (std::size_t r = 0; r < nr; ++r) {
    if (rings.open[r]) continue;
    bool all_closed = true;
    double sum = 0.0;
    for (std::int32_t q : rings.neighbours[r]) {
      all_closed = all_closed && !rings.open[q];
      sum += size(q);
      if (size(r) == 6 && size(q) == 6 && !rings.open[q]) hexagons.unite(static_cast<std::int32_t>(r), q);
    }
    if (!all_closed) continue;
    neighbour_sum[size(r)] += sum / size(r);
    ++interior[size(r)];
  }
  double w = 0.0, wx = 0.0, wy = 0.0, wxx = 0.0, wxy = 0.0;
  std::int64_t interior_total = 0;
  for (const auto& [n, k] : interior) interior_total += k;
  for (const auto& [n, k] : interior) {
    const double m = neighbour_sum[n] / k;
    s.neighbour_mean[n] = m;
    s.weaire_sum += static_cast<double>(k) / interior_total * n * m;
    const double y = n * m;
    w += k; wx += k * n; wy += k * y; wxx += k * double(n) * n; wxy += k * n * y;
  }
  const double det = w * wxx - wx * wx;
  if (interior.size() >= 2 && det > 0.0) {
    s.aboav_slope = (w * wxy - wx * wy) / det;
    s.aboav_intercept = (wy - s.aboav_slope * wx) / w;
    s.aboav_A = 6.0 - s.aboav_slope;
    s.aboav_alpha = s.aboav_A / 6.0;
  }
  std::map<std::int32_t, int> patch;
  for (std::size_t r = 0; r < nr; ++r)
    if (!rings.open[r] && size(r) == 6)
      s.largest_hexagon_patch = std::max(s.largest_hexagon_patch, ++patch[hexagons.find(static_cast<std::int32_t>(r))]);
  largest_crystallite(rings, s);

  const std::vector<Angle> angles = derive_angles(net);
  double dev2 = 0.0;
  for (const Angle& ang : angles) {
    const Vec2 u = net.box.minimum_image(net.position[ang.end1] - net.position[ang.vertex]);
    const Vec2 v = net.box.minimum_image(net.position[ang.end2] - net.position[ang.vertex]);
    const double c = std::clamp(dot(u, v) / (norm(u) * norm(v)), -1.0, 1.0);
    const double dev = std::acos(c) * 180.0 / std::numbers::pi - 120.0;
    dev2 += dev * dev;
  }
  if (!angles.empty()) s.rms_angle_deviation_deg = std::sqrt(dev2 / angles.size());
  double bond2 = 0.0;
  for (std::size_t b = 0; b < net.bond_count(); ++b) {
    const double d = norm(net.bond_vector(b)) - model.a;
    bond2 += d * d;
  }
  if (net.bond_count() > 0) s.rms_bond_deviation = std::sqrt(bond2 / net.bond_count()) / model.a;
  if (net.atom_count() > 0) s.energy_per_atom = evaluate(net, angles, model, {}).energy.total() / net.atom_count();

  const Adjacency adj = build_adjacency(net);
  for (std::int32_t i = 0; i + 1 < static_cast<std::int32_t>(adj.offset.size()); ++i) ++s.coordination[std::min(adj.degree(i), 4)];
  s.crossing_bonds = count_crossing_bonds(net);
  return s;
}

bool segments_cross(Vec2 p0, Vec2 p1, Vec2 q0, Vec2 q1) {
  const double o1 = orientation(p0, p1, q0), o2 = orientation(p0, p1, q1);
  const double o3 = orientation(q0, q1, p0), o4 = orientation(q0, q1, p1);
  return o1 * o2 < 0.0 && o3 * o4 < 0.0;
}

std::int64_t count_crossing_bonds(const Network& net) {
  const std::size_t nb = net.bond_count();
  if (nb == 0) return 0;
  std::vector<Vec2> mid(nb), half(nb);
  double longest = 0.0;
  Vec2 lo{1e300, 1e300}, hi{-1e300, -1e300};
  for (std::size_t b = 0; b < nb; ++b) {
    const Vec2 d = net.bond_vector(b);
    half[b] = 0.5 * d;
    mid[b] = net.position[net.bonds[b][0]] + half[b];
    longest = std::max(longest, norm(d));
    lo = {std::min(lo.x, mid[b].x), std::min(lo.y, mid[b].y)};
    hi = {std::max(hi.x, mid[b].x), std::max(hi.y, mid[b].y)};
  }
  // Crossing bonds have midpoints closer than the longest bond: bin by midpoint, scan 3x3 cells.
  const double cell = longest * 1.0001;
  std::array<int, 2> cells{};
  std::array<double, 2> origin{}, extent{};
  for (int axis = 0; axis < 2; ++axis) {
    const bool periodic = net.box.periodic[axis];
    const double length = axis == 0 ? net.box.length.x : net.box.length.y;
    origin[axis] = periodic ? 0.0 : (axis == 0 ? lo.x : lo.y);
    extent[axis] = periodic ? length : (axis == 0 ? hi.x - lo.x : hi.y - lo.y) + cell;
    cells[axis] = std::max(1, static_cast<int>(extent[axis] / cell));
  }
  auto cell_index = [&](Vec2 p, int axis) {
    const double coord = axis == 0 ? p.x : p.y;
    double t = (coord - origin[axis]) / extent[axis];
    if (net.box.periodic[axis]) t -= std::floor(t);
    return std::clamp(static_cast<int>(t * cells[axis]), 0, cells[axis] - 1);
  };
  std::vector<std::vector<std::int32_t>> bins(static_cast<std::size_t>(cells[0]) * cells[1]);
  for (std::size_t b = 0; b < nb; ++b)
    bins[static_cast<std::size_t>(cell_index(mid[b], 1)) * cells[0] + cell_index(mid[b], 0)].push_back(static_cast<std::int32_t>(b));

  std::int64_t crossings = 0;
  auto test = [&](std::int32_t b1, std::int32_t b2) {
    const auto [i, j] = net.bonds[b1];
    const auto [k, l] = net.bonds[b2];
    if (i == k || i == l || j == k || j == l) return;
    const Vec2 m2 = mid[b1] + net.box.minimum_image(mid[b2] - mid[b1]);
    if (segments_cross(mid[b1] - half[b1], mid[b1] + half[b1], m2 - half[b2], m2 + half[b2])) ++crossings;
  };
  for (int cy = 0; cy < cells[1]; ++cy)
    for (int cx = 0; cx < cells[0]; ++cx) {
      // Distinct neighbour cells (fewer than 3 cells along an axis wrap onto themselves).
      std::vector<std::size_t> around;
      for (int dy = -1; dy <= 1; ++dy)
        for (int dx = -1; dx <= 1; ++dx) {
          int x = cx + dx, y = cy + dy;
          if (net.box.periodic[0]) x = (x + cells[0]) % cells[0];
          if (net.box.periodic[1]) y = (y + cells[1]) % cells[1];
          if (x < 0 || y < 0 || x >= cells[0] || y >= cells[1]) continue;
          around.push_back(static_cast<std::size_t>(y) * cells[0] + x);
        }
      std::sort(around.begin(), around.end());
      around.erase(std::unique(around.begin(), around.end()), around.end());
      const std::size_t here = static_cast<std::size_t>(cy) * cells[0] + cx;
      for (std::int32_t b1 : bins[here])
        for (std::size_t other : around)
          for (std::int32_t b2 : bins[other])
            if (b1 < b2) test(b1, b2);
    }
  return crossings;
}

}  // namespace crnfrac
