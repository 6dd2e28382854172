#pragma once
// Helpers shared by the statics tests (test_forces, test_relax).
#include <random>

#include "crnfrac/network.hpp"

namespace crnfrac::testing {

// Moves every atom by a uniform random offset in [-amplitude, amplitude)^2, seeded.
inline void perturb(Network& net, double amplitude, unsigned seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-amplitude, amplitude);
  for (Vec2& p : net.position) p += Vec2{u(rng), u(rng)};
}

}  // namespace crnfrac::testing
