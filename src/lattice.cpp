#include "crnfrac/lattice.hpp"

#include <fmt/format.h>

#include <cmath>

#include "crnfrac/error.hpp"

namespace crnfrac {

namespace {

const double kSqrt3 = std::sqrt(3.0);

// Zigzag rows along x: level j is sub-level j % 2 of zigzag row j / 2. Going up, the gaps
// alternate a (the vertical bond from sub-level 0 to 1) and a/2 (the zigzag to the next row),
// so a strip starts and ends on a vertical bond and its midline cuts vertical bonds.
void build_zigzag(const HoneycombSpec& s, Network& net) {
  const int W = s.width, L = s.length;
  const double a = s.a, dx = kSqrt3 * a;
  auto id = [L](int level, int i) { return level * L + ((i % L) + L) % L; };
  for (int j = 0; j < W; ++j) {
    const int row = j / 2, sub = j % 2;
    for (int i = 0; i < L; ++i)
      net.position.push_back({(i + 0.5 * (row % 2)) * dx, row * 1.5 * a + sub * a});
  }
  for (int j = 0; j < W; ++j) {
    const int row = j / 2, sub = j % 2;
    const bool top = j + 1 == W;
    if (top && !s.periodic_y) break;
    const int up = top ? 0 : j + 1;
    for (int i = 0; i < L; ++i) {
      if (sub == 0) {
        net.bonds.push_back({id(j, i), id(up, i)});
      } else {
        const int other = row % 2 == 0 ? i - 1 : i + 1;
        net.bonds.push_back({id(j, i), id(up, i)});
        net.bonds.push_back({id(j, i), id(up, other)});
      }
    }
  }
  net.box.length = {L * dx, s.periodic_y ? W / 2 * 1.5 * a : net.position.back().y};
}

// Armchair along x: levels sqrt(3)a/2 apart, each a chain of horizontal bonds in pairs
// (p, q = 0, 1) with period 3a; every atom has one horizontal bond and one diagonal up and down.
void build_armchair(const HoneycombSpec& s, Network& net) {
  const int W = s.width, pairs = s.length / 2;
  const double a = s.a, dy = 0.5 * kSqrt3 * a;
  auto id = [pairs](int level, int p, int q) { return level * 2 * pairs + 2 * (((p % pairs) + pairs) % pairs) + q; };
  for (int j = 0; j < W; ++j)
    for (int p = 0; p < pairs; ++p)
      for (int q = 0; q < 2; ++q) net.position.push_back({3 * a * p + (j % 2) * 1.5 * a + q * a, j * dy});
  for (int j = 0; j < W; ++j) {
    const bool top = j + 1 == W;
    const int up = top ? 0 : j + 1;
    for (int p = 0; p < pairs; ++p) {
      net.bonds.push_back({id(j, p, 0), id(j, p, 1)});
      if (top && !s.periodic_y) continue;
      if (j % 2 == 0) {
        net.bonds.push_back({id(j, p, 0), id(up, p - 1, 1)});
        net.bonds.push_back({id(j, p, 1), id(up, p, 0)});
      } else {
        net.bonds.push_back({id(j, p, 0), id(up, p, 1)});
        net.bonds.push_back({id(j, p, 1), id(up, p + 1, 0)});
      }
    }
  }
  net.box.length = {3 * a * pairs, s.periodic_y ? W * dy : (W - 1) * dy};
}

}  // namespace

void validate(const HoneycombSpec& s) {
  const bool zigzag = s.orientation == Orientation::zigzag;
  if (!(s.a > 0.0)) throw InputError(fmt::format("honeycomb: bond length a = {} must be > 0", s.a));
  if (zigzag && s.length < 3)
    throw InputError(fmt::format("honeycomb: --length {} is too small: zigzag needs >= 3 atoms per level", s.length));
  if (!zigzag && (s.length < 4 || s.length % 2 != 0))
    throw InputError(fmt::format("honeycomb: --length {} invalid: armchair needs an even number >= 4", s.length));
  if (s.periodic_y) {
    if (zigzag && (s.width < 8 || s.width % 4 != 0))
      throw InputError(fmt::format("honeycomb: --width {} invalid with --periodic-y: zigzag rows close up only for a multiple of 4, >= 8", s.width));
    if (!zigzag && (s.width < 4 || s.width % 2 != 0))
      throw InputError(fmt::format("honeycomb: --width {} invalid with --periodic-y: armchair needs an even number >= 4", s.width));
  } else if (s.width < 2) {
    throw InputError(fmt::format("honeycomb: --width {} is too small: a strip needs >= 2 levels", s.width));
  }
}

Network make_honeycomb(const HoneycombSpec& spec) {
  validate(spec);
  Network net;
  net.box.periodic = {true, spec.periodic_y};
  if (spec.orientation == Orientation::zigzag)
    build_zigzag(spec, net);
  else
    build_armchair(spec, net);
  net.grip.assign(net.atom_count(), Grip::none);
  if (!spec.periodic_y) {
    const std::size_t per_level = net.atom_count() / spec.width;
    for (std::size_t i = 0; i < per_level; ++i) {
      net.grip[i] = Grip::bottom;
      net.grip[net.atom_count() - 1 - i] = Grip::top;
    }
  }
  return net;
}

double honeycomb_cut_density(Orientation orientation, double a) {
  return orientation == Orientation::zigzag ? 1.0 / (kSqrt3 * a) : 2.0 / (3.0 * a);
}

}  // namespace crnfrac
