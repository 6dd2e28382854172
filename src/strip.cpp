#include "crnfrac/strip.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>

#include "crnfrac/error.hpp"

namespace crnfrac {

GripRows grip_rows(const Network& net) {
  double sum[2] = {0, 0};
  std::int64_t count[2] = {0, 0};
  for (std::size_t i = 0; i < net.atom_count() && i < net.grip.size(); ++i) {
    if (net.grip[i] == Grip::none) continue;
    const int k = net.grip[i] == Grip::bottom ? 0 : 1;
    sum[k] += net.position[i].y;
    ++count[k];
  }
  GripRows rows;
  rows.bottom_atoms = count[0], rows.top_atoms = count[1];
  if (count[0]) rows.bottom = sum[0] / count[0];
  if (count[1]) rows.top = sum[1] / count[1];
  return rows;
}

std::pair<double, double> grip_levels(const Network& net, const std::string& source) {
  const GripRows rows = grip_rows(net);
  if (!rows.complete())
    throw InputError(fmt::format("{}: the sample has no {} grip row: fracture needs a strip with top and bottom grips "
                                 "(crnfrac lattice without --periodic-y)", source, rows.bottom_atoms == 0 ? "bottom" : "top"));
  return {rows.bottom, rows.top};
}
void apply_affine_strain(Network& net, double delta) {
  const auto [bottom, top] = grip_levels(net, "sample");
  const double mid = 0.5 * (bottom + top), width = top - bottom;
  for (auto& p : net.position) p.y += delta * (p.y - mid) / width;
}

std::vector<std::uint8_t> seed_crack(const Network& net, double crack_length) {
  const auto [bottom, top] = grip_levels(net, "sample");
  const double mid = 0.5 * (bottom + top);
  std::vector<std::uint8_t> broken(net.bond_count(), 0);
  for (std::size_t b = 0; b < net.bond_count(); ++b) {
    const Vec2 p0 = net.position[net.bonds[b][0]];
    const Vec2 d = net.bond_vector(b);
    const double y_lo = std::min(p0.y, p0.y + d.y), y_hi = std::max(p0.y, p0.y + d.y);
    if (y_lo < mid && y_hi > mid && wrap(p0.x + 0.5 * d.x, net.box.length.x) < crack_length) broken[b] = 1;
  }
  return broken;
}

Network wrapped_into_box(const Network& periodic) {
  Network net = periodic;
  for (auto& p : net.position) p.x = wrap(p.x, net.box.length.x);
  return net;
}

int x_image(const Network& wrapped, std::size_t b) {
  const double half = 0.5 * wrapped.box.length.x;
  const double dx = wrapped.position[wrapped.bonds[b][1]].x - wrapped.position[wrapped.bonds[b][0]].x;
  return dx > half ? -1 : (dx < -half ? 1 : 0);
}

Network open_ends(const Network& periodic) {
  Network net = wrapped_into_box(periodic);
  std::vector<Bond> inner;
  for (std::size_t b = 0; b < net.bond_count(); ++b)
    if (x_image(net, b) == 0) inner.push_back(net.bonds[b]);
  net.bonds = std::move(inner);
  net.box.periodic[0] = false;
  return net;
}

std::vector<std::uint8_t> grip_mask(const Network& net) {
  std::vector<std::uint8_t> mask(net.atom_count(), 0);
  for (std::size_t i = 0; i < net.grip.size(); ++i) mask[i] = net.grip[i] != Grip::none;
  return mask;
}

double max_stretch(const Network& net, const Model& model, std::span<const std::uint8_t> broken) {
  double worst = 0.0;
  for (std::size_t b = 0; b < net.bond_count(); ++b)
    if (broken.empty() || !broken[b]) worst = std::max(worst, norm(net.bond_vector(b)) / model.eps());
  return worst;
}

}  // namespace crnfrac
