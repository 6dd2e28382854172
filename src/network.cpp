#include "crnfrac/network.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <set>

#include "crnfrac/error.hpp"

namespace crnfrac {

Vec2 Box::minimum_image(Vec2 d) const {
  if (periodic[1]) {
    const double images = std::nearbyint(d.y / length.y);
    d.y -= length.y * images;
    d.x -= tilt * images;
  }
  if (periodic[0]) d.x -= length.x * std::nearbyint(d.x / length.x);
  return d;
}

double mean_bond_length(const Network& net) {
  double sum = 0.0;
  for (std::size_t b = 0; b < net.bond_count(); ++b) sum += norm(net.bond_vector(b));
  return net.bond_count() ? sum / static_cast<double>(net.bond_count()) : 0.0;
}

Adjacency build_adjacency(const Network& net) {
  const auto n = static_cast<std::int32_t>(net.atom_count());
  Adjacency adj;
  adj.offset.assign(n + 1, 0);
  for (const Bond& b : net.bonds) {
    ++adj.offset[b[0] + 1];
    ++adj.offset[b[1] + 1];
  }
  for (std::int32_t i = 0; i < n; ++i) adj.offset[i + 1] += adj.offset[i];
  adj.neighbour.resize(adj.offset[n]);
  adj.bond.resize(adj.offset[n]);
  std::vector<std::int32_t> fill(adj.offset.begin(), adj.offset.end() - 1);
  for (std::size_t b = 0; b < net.bond_count(); ++b) {
    const auto [i, j] = net.bonds[b];
    adj.neighbour[fill[i]] = j;
    adj.bond[fill[i]++] = static_cast<std::int32_t>(b);
    adj.neighbour[fill[j]] = i;
    adj.bond[fill[j]++] = static_cast<std::int32_t>(b);
  }
  return adj;
}

std::vector<Angle> derive_angles(const Network& net) {
  const Adjacency adj = build_adjacency(net);
  std::vector<Angle> angles;
  angles.reserve(3 * net.atom_count());
  for (std::int32_t v = 0; v + 1 < static_cast<std::int32_t>(adj.offset.size()); ++v)
    for (std::int32_t p = adj.offset[v]; p < adj.offset[v + 1]; ++p)
      for (std::int32_t q = p + 1; q < adj.offset[v + 1]; ++q)
        angles.push_back({v, adj.neighbour[p], adj.neighbour[q], adj.bond[p], adj.bond[q]});
  return angles;
}

void validate(const Network& net, const std::string& source, int max_degree) {
  if (!(net.box.length.x > 0.0) || !(net.box.length.y > 0.0) || !std::isfinite(net.box.length.x) ||
      !std::isfinite(net.box.length.y))
    throw InputError(fmt::format("{}: box lengths must be finite and positive, got {} x {}", source,
                                 net.box.length.x, net.box.length.y));
  // Atoms belong in the box (a free axis may bulge a little past it): a NaN or a far-away atom
  // would only fail later, and misleadingly, in the partition or the physics.
  for (std::size_t i = 0; i < net.atom_count(); ++i) {
    const Vec2 p = net.position[i];
    if (!(p.x >= -net.box.length.x && p.x <= 2 * net.box.length.x && p.y >= -net.box.length.y &&
          p.y <= 2 * net.box.length.y))
      throw InputError(fmt::format("{}: atom {} at ({}, {}) lies outside the box {} x {} (or is not a number)", source,
                                   i, p.x, p.y, net.box.length.x, net.box.length.y));
  }
  if (!net.grip.empty() && net.grip.size() != net.atom_count())
    throw InputError(fmt::format("{}: {} grip labels for {} atoms", source, net.grip.size(),
                                 net.atom_count()));
  const auto n = static_cast<std::int64_t>(net.atom_count());
  std::vector<int> degree(net.atom_count(), 0);
  std::set<std::pair<std::int32_t, std::int32_t>> seen;
  for (std::size_t b = 0; b < net.bond_count(); ++b) {
    const auto [i, j] = net.bonds[b];
    if (i < 0 || j < 0 || i >= n || j >= n)
      throw InputError(fmt::format("{}: bond {} joins atoms {} and {}, but atom indices run 0..{}",
                                   source, b, i, j, n - 1));
    if (i == j) throw InputError(fmt::format("{}: bond {} joins atom {} to itself", source, b, i));
    if (!seen.insert({std::min(i, j), std::max(i, j)}).second)
      throw InputError(fmt::format("{}: bond {} repeats the bond {}-{}", source, b, i, j));
    if (++degree[i] > max_degree || ++degree[j] > max_degree)
      throw InputError(fmt::format("{}: atom {} has more than {} bonds (at bond {})", source,
                                   degree[i] > max_degree ? i : j, max_degree, b));
  }
}

std::uint64_t content_hash(const Network& net) {
  std::uint64_t hash = 0xcbf29ce484222325ULL;
  auto mix = [&hash](const void* data, std::size_t bytes) {
    for (std::size_t k = 0; k < bytes; ++k) hash = (hash ^ static_cast<const unsigned char*>(data)[k]) * 0x100000001b3ULL;
  };
  mix(net.position.data(), net.position.size() * sizeof(Vec2));
  mix(&net.box.length, sizeof net.box.length);
  mix(&net.box.tilt, sizeof net.box.tilt);
  const unsigned char periodic[2] = {net.box.periodic[0], net.box.periodic[1]};
  mix(periodic, 2);
  mix(net.bonds.data(), net.bonds.size() * sizeof(Bond));
  mix(net.grip.data(), net.grip.size() * sizeof(Grip));
  return hash;
}

}  // namespace crnfrac
